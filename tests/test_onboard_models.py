"""Onboard models of the flight software against the truth side's full models.

- The onboard Earth rotation between its once-a-minute full evaluations (R3(ω Δt) R(t0))
  against ERFA's IAU 2006/2000A `c2t06a` at every instant (bench.astro.frames.R_ecef_eci)
  and the paper's GMST rotation.
- The onboard solar ephemeris (the Almanac formula in the mean equator of date, used as is)
  against the truth's GCRF Sun: the difference is the precession since J2000 (IAU 2006
  general precession 50.3"/yr: 0.36 deg in 2026), well inside the keep-out's 5 deg margin.
"""

import math

import numpy as np
import pytest

from bench.astro.frames import R_ecef_eci, R_ecef_eci_gmst
from bench.astro.sun_almanac import sun_mod_m
from bench.astro.time import Epoch
from bench.environment.sun import sun_eci_m
from bench.fsw.onboard_field import OnboardField, OnboardFieldConfig

EPOCH = Epoch.from_iso("2026-03-20T12:00:00Z")


@pytest.mark.parametrize("frame, full, tol", [("iau2006", R_ecef_eci, 2e-10),
                                              ("gmst", R_ecef_eci_gmst, 1e-14)])
def test_onboard_earth_rotation_between_full_evaluations(frame, full, tol):
    f = OnboardField(OnboardFieldConfig(frame=frame), EPOCH)
    for t in np.arange(0.0, 600.0, 7.3):
        assert np.max(np.abs(f.R_ecef_eci(t) - full(EPOCH.plus_seconds(t)))) < tol


def test_onboard_sun_is_the_truth_sun_less_the_precession_since_j2000():
    for days in (0.0, 91.0, 182.0, 273.0):
        e = EPOCH.plus_seconds(days * 86400.0)
        a, b = sun_mod_m(e), sun_eci_m(e)
        angle = math.degrees(math.acos(a @ b / np.linalg.norm(a) / np.linalg.norm(b)))
        years = (e.decimal_year - 2000.0)
        # the precession moves the equinox 50.3"/yr along the ecliptic; the angle between
        # the two directions is at most that (for the Sun on the ecliptic, about it)
        assert angle <= 50.3 / 3600.0 * years * 1.02
        assert angle >= 50.3 / 3600.0 * years * math.cos(math.radians(23.44)) * 0.98
