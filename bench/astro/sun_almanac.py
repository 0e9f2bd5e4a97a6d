"""The Astronomical Almanac's low-precision solar ephemeris in the mean equator and equinox of
date (MOD): Vallado, *Fundamentals of Astrodynamics and Applications*, 4th ed. (2013), §5.1.1,
Algorithm 29 (0.01 deg from 1950 to 2050). A model, shared by the truth side
(`bench.environment.sun` rotates it to GCRF) and the flight software's onboard ephemeris.
"""

import math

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
