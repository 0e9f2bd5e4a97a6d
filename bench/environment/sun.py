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


import erfa
import numpy as np

from bench.astro.sun_almanac import AU_M, sun_mod_m  # noqa: F401 (AU_M re-exported)
from bench.astro.time import Epoch


def sun_eci_m(epoch: Epoch) -> np.ndarray:
    """Geocentric Sun position (m) in ECI = GCRF: Vallado Algorithm 29 (MOD) rotated by the
    transpose of the IAU 2006 bias-precession matrix ``erfa.pmat06(TT)``.

    Apparent direction to ~0.01 deg (1950-2050), distance to ~1e-4. At the same equinox
    the GCRF declination is -0.14 deg: the equator of date has precessed since J2000.

    >>> r = sun_eci_m(Epoch.from_iso("2026-03-20T14:46:00Z"))
    >>> round(float(np.degrees(np.arcsin(r[2] / np.linalg.norm(r)))), 2)
    -0.14
    """
    P = np.asarray(erfa.pmat06(*epoch.tt()), dtype=float)
    return P.T @ sun_mod_m(epoch)
