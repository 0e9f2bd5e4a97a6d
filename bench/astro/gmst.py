"""Greenwich Mean Sidereal Time: the paper's onboard form and the IAU-82 reference."""

import functools
import math

import erfa
import numpy as np

from bench.astro import erfa_kernels
from bench.astro.constants import (
    DAYS_PER_JULIAN_CENTURY,
    JD_J2000,
    SECONDS_PER_DAY,
    W_EARTH_RADPS,
)
from bench.astro.time import Epoch, erfa_call
from bench.jit import njit

_TWO_PI = 2.0 * math.pi
_RAD_PER_SECOND_OF_TIME = _TWO_PI / SECONDS_PER_DAY  # 1 s of time = 15 arcsec


def gmst_paper_rad(epoch: Epoch) -> float:
    """Onboard GMST (rad, in [0, 2π)): the paper's Eqs. 41-43, corrected per DESIGN §5.

    - Eq. 41: ``T0 = (JD_UT1(0h) - 2451545.0) / 36525`` — J2000 is JD 2451545.0 (printed
      2451535) and T0 is taken at 0h UT1 of the date, not at the current instant.
    - Eq. 42: ``θ0 = 24110.54841 + 8640184.812866 T0 + 0.093104 T0² - 6.2e-6 T0³``, in
      *seconds of time* (IAU-82 GMST at 0h UT1, Vallado 4th ed. section 3.5), reduced
      mod 86400 and turned into radians (×2π/86400).
    - Eq. 43: ``θ = θ0 + ω⊕ Δt`` with ω⊕ = 7.2921158553e-5 rad/s (printed 7.29211510e-5)
      and Δt the UT1 seconds since 0h UT1.

    It differs from ``gmst82_rad`` only by the dropped T² terms' variation within a day and
    the 5.9e-11 T term of the rate: below 1e-8 deg over 1950-2050 (tested at Vallado
    Example 3-5). It ignores precession-nutation, so as an Earth-orientation model it is off
    by ~0.36 deg in 2026 (see frames.R_ecef_eci_gmst).

    >>> round(math.degrees(gmst_paper_rad(Epoch.from_utc(1992, 8, 20, 12, 14))), 6)
    152.578788
    """
    u1, u2 = epoch.ut1()
    iy, im, iday, fd = erfa_call("jd2cal", u1, u2)
    dt_s = float(fd) * SECONDS_PER_DAY
    return (_theta0_rad(int(iy), int(im), int(iday)) + W_EARTH_RADPS * dt_s) % _TWO_PI


@functools.lru_cache(maxsize=8)
def _theta0_rad(iy: int, im: int, iday: int) -> float:
    """Eq. 42: GMST at 0h UT1 of the date (rad), once per date."""
    d0a, d0b = erfa_call("cal2jd", iy, im, iday)  # 0h UT1 of the date, as (2400000.5, MJD)
    return _theta0_at(float(d0a), float(d0b))


@njit(cache=True)
def _theta0_at(d0a, d0b):
    """Eq. 42 at the 0h UT1 Julian date (d0a, d0b), rad (compiled: the Python path and the
    compiled `_gmst_after` share it)."""
    t0 = ((d0a - JD_J2000) + d0b) / DAYS_PER_JULIAN_CENTURY
    theta0_s = 24110.54841 + t0 * (8640184.812866 + t0 * (0.093104 - 6.2e-6 * t0))
    return np.fmod(theta0_s, SECONDS_PER_DAY) * _RAD_PER_SECOND_OF_TIME  # C fmod, as math's


def gmst_paper_after_rad(epoch: Epoch, dt_s: float) -> float:
    """``gmst_paper_rad(epoch.plus_seconds(dt_s))`` in one compiled call: the same ERFA
    routines (`erfa_kernels`) and the same arithmetic, so the same double (tested bit for
    bit); the onboard Earth model asks for it at every GPS fix. Outside ERFA's quiet range
    (a dubious year, say) it takes the Python path, which warns or raises as that does."""
    t1, t2 = epoch.tai()
    theta, ok = _gmst_after(t1, t2, float(dt_s), epoch.dut1_s)
    return theta if ok else gmst_paper_rad(epoch.plus_seconds(dt_s))


@njit(cache=True)
def _normalized(jd1, jd2):
    """`bench.astro.time._normalize`, compiled."""
    base = math.floor(jd1 - 0.5) + 0.5
    jd2 = (jd1 - base) + jd2
    n = math.floor(jd2)
    return base + n, jd2 - n


@njit(cache=True)
def _gmst_after(tai1, tai2, dt_s, dut1_s):
    """(GMST, ok) at TAI (tai1, tai2) + dt_s: `Epoch.plus_seconds` then `gmst_paper_rad`."""
    t1, t2 = _normalized(tai1, tai2 + dt_s / SECONDS_PER_DAY)
    u1, u2, s1 = erfa_kernels.taiutc(t1, t2)
    j1, j2 = _normalized(u1, u2)
    b1, b2, s2 = erfa_kernels.utcut1(j1, j2, dut1_s)
    iy, im, iday, fd, s3 = erfa_kernels.jd2cal(b1, b2)
    d0a, d0b, s4 = erfa_kernels.cal2jd(iy, im, iday)
    ok = s1 == 0 and s2 == 0 and s3 == 0 and s4 == 0 and math.isfinite(j1 + j2)
    return (_theta0_at(d0a, d0b) + W_EARTH_RADPS * (fd * SECONDS_PER_DAY)) % _TWO_PI, ok


def gmst82_rad(epoch: Epoch) -> float:
    """IAU-1982 GMST (rad, in [0, 2π)) at the epoch's UT1: SOFA ``iauGmst82``, the same
    expression as Vallado 4th ed. Eq. 3-47 (``67310.54841 + (876600 h + 8640184.812866) T
    + 0.093104 T² - 6.2e-6 T³`` seconds, T in UT1 Julian centuries from J2000)."""
    return float(erfa.gmst82(*epoch.ut1()))
