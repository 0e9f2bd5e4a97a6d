"""Low-precision solar ephemeris (truth side): the geocentric position of the Sun.

Algorithm: Vallado, *Fundamentals of Astrodynamics and Applications*, 4th ed. (2013),
§5.1.1, Algorithm 29 "SUN", which is the Astronomical Almanac's low-precision formula for
the Sun (stated precision 0.01 deg from 1950 to 2050)::

    T   = (JD_UT1 - 2451545.0) / 36525          (Vallado sets T_TDB ~ T_UT1)
    λ_M = 280.460° + 36000.771° T               mean longitude
    M   = 357.5291092° + 35999.05034° T         mean anomaly
    λ   = λ_M + 1.914666471° sin M + 0.019994643° sin 2M      ecliptic longitude
    r   = 1.000140612 - 0.016708617 cos M - 0.000139589 cos 2M   (AU)
    ε   = 23.439291° - 0.0130042° T             mean obliquity
    r_MOD = r [cos λ, cos ε sin λ, sin ε sin λ]

Frame. λ is referred to the mean equinox of date and ε is the mean obliquity, so ``r_MOD``
is in the **mean equator and equinox of date (MOD)** — Vallado's Example 5-1 labels its
result so. λ_M includes the annual aberration (-20.5"), so the direction is the *apparent*
one; nutation (≤ 17" in longitude) is not included.

The bench's ECI is GCRF (docs/conventions.md). MOD and GCRF differ by the precession since
J2000.0 (general precession 50.3"/yr: 0.36 deg by 2026, 0.70 deg by 2050) plus the 23 mas
frame bias, far more than the model's 0.01 deg, so ``sun_eci_m`` rotates the result to
GCRF with the IAU 2006 bias-precession matrix ``erfa.pmat06`` (SOFA iauPmat06:
``r_MOD = P r_GCRS``, hence ``r_GCRS = Pᵀ r_MOD``). Checked against ERFA ``epv00`` (the
Earth's heliocentric position; the Sun from the Earth is its negative): ≤ 0.011 deg from
the aberrated direction and ≤ 0.015 deg from the geometric one over 1950-2050, 1e-4 in
distance (tests/test_environment.py).
"""

import math

import erfa
import numpy as np

from bench.astro.constants import DAYS_PER_JULIAN_CENTURY, JD_J2000
from bench.astro.time import Epoch

# Astronomical unit, m (IAU 2012 Resolution B2; Vallado 4th ed. uses 149 597 870.7 km).
AU_M = 149_597_870_700.0

_DEG = math.pi / 180.0


def sun_mod_au(T_ut1: float) -> np.ndarray:
    """Vallado Algorithm 29 itself: geocentric Sun position in AU, MOD frame, for ``T_ut1``
    Julian centuries of UT1 from J2000.0 (Vallado takes T_TDB ≈ T_UT1; the 69 s between
    them move the Sun by 3", inside the model's 36" precision).

    >>> np.round(sun_mod_au((2453827.5 - 2451545.0) / 36525.0), 5)  # Vallado Example 5-1
    array([0.97719, 0.19244, 0.08343])
    """
    lam_m_deg = 280.460 + 36000.771 * T_ut1
    M = (357.5291092 + 35999.05034 * T_ut1) * _DEG
    lam = (lam_m_deg + 1.914666471 * math.sin(M) + 0.019994643 * math.sin(2.0 * M)) * _DEG
    r_au = 1.000140612 - 0.016708617 * math.cos(M) - 0.000139589 * math.cos(2.0 * M)
    eps = (23.439291 - 0.0130042 * T_ut1) * _DEG
    sl = math.sin(lam)
    return r_au * np.array([math.cos(lam), math.cos(eps) * sl, math.sin(eps) * sl])


def _T_ut1(epoch: Epoch) -> float:
    u1, u2 = epoch.ut1()
    return ((u1 - JD_J2000) + u2) / DAYS_PER_JULIAN_CENTURY


def sun_mod_m(epoch: Epoch) -> np.ndarray:
    """Geocentric Sun position (m) in the mean equator and equinox of date (MOD), Vallado
    Algorithm 29. Not the bench's ECI: use ``sun_eci_m`` for GCRF.

    At the March equinox of 2026 (USNO: 03-20 14:46 UTC) the Sun is on the equator *of date*:

    >>> r = sun_mod_m(Epoch.from_iso("2026-03-20T14:46:00Z"))
    >>> round(math.degrees(math.asin(r[2] / np.linalg.norm(r))), 2) + 0.0
    0.0
    """
    return AU_M * sun_mod_au(_T_ut1(epoch))


def sun_eci_m(epoch: Epoch) -> np.ndarray:
    """Geocentric Sun position (m) in ECI = GCRF: Vallado Algorithm 29 (MOD) rotated by the
    transpose of the IAU 2006 bias-precession matrix ``erfa.pmat06(TT)``.

    Apparent direction to ~0.01 deg (1950-2050), distance to ~1e-4. At the same equinox
    the GCRF declination is -0.14 deg: the equator of date has precessed since J2000.

    >>> r = sun_eci_m(Epoch.from_iso("2026-03-20T14:46:00Z"))
    >>> round(math.degrees(math.asin(r[2] / np.linalg.norm(r))), 2)
    -0.14
    """
    P = np.asarray(erfa.pmat06(*epoch.tt()), dtype=float)
    return P.T @ sun_mod_m(epoch)
