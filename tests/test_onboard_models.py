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


def test_onboard_dynamic_pressure_shape_follows_the_truth_atmosphere():
    """The fine filter's torque-bias scale, ρ v_rel² relative to 500 km, against the truth's
    banded exponential atmosphere (Vallado Table 8-4) and its co-rotating wind along a
    circular 51.6° orbit: the 13 km the geodetic height gains from the equator to 51.6° take
    18 % off the density, and the
    single 63.8 km scale height follows the table's bands (60.8 / 71.8 km either side of
    500 km) within 2 %."""
    from bench.astro.constants import MU_EARTH_M3PS2, R_EARTH_M
    from bench.astro.frames import ecef_to_geodetic, eci_to_ecef
    from bench.environment.atmosphere import ExponentialAtmosphereConfig, density_kgpm3
    from bench.environment.disturbances import v_rel_eci_mps
    from bench.fsw.fine import dynamic_pressure_ratio

    a = R_EARTH_M + 500e3
    n = math.sqrt(MU_EARTH_M3PS2 / a ** 3)
    inc = math.radians(51.6)
    ratios, truths = [], []
    for t in np.arange(0.0, 2 * math.pi / n, 60.0):
        u = n * t
        r = a * np.array([math.cos(u), math.sin(u) * math.cos(inc), math.sin(u) * math.sin(inc)])
        v = a * n * np.array([-math.sin(u), math.cos(u) * math.cos(inc),
                              math.cos(u) * math.sin(inc)])
        e = EPOCH.plus_seconds(float(t))
        r_ecef, _ = eci_to_ecef(e, r, v)
        ratios.append(dynamic_pressure_ratio(r_ecef, r, v, 63.8e3))
        _, _, h = ecef_to_geodetic(r_ecef)
        vr = v_rel_eci_mps(r, v)
        truths.append(density_kgpm3(h, ExponentialAtmosphereConfig()) * float(vr @ vr))
    ratios, truths = np.array(ratios), np.array(truths)
    assert ratios.max() / ratios.min() > 1.2  # the shape is there to be followed
    shape = truths / truths.mean() * ratios.mean()
    assert np.max(np.abs(ratios / shape - 1.0)) < 0.02


@pytest.mark.parametrize("frame", ["gmst", "iau2006"])
def test_onboard_field_equals_its_numpy_definition_bit_for_bit(frame):
    """`OnboardField.b_eci_T`, compiled between full Earth-model evaluations, against
    ``R.T @ b_ecef(R @ r)`` with the model's own rotation: the same doubles."""
    f = OnboardField(OnboardFieldConfig(frame=frame), EPOCH)
    rng = np.random.default_rng(2)
    for k in range(200):
        t = 0.7 * k
        r = rng.normal(size=3) * 7e6
        got = f.b_eci_T(t, r)
        R = f.R_ecef_eci(t)
        assert np.array_equal(got, R.T @ f.year.b_ecef_T(R @ r))


@pytest.mark.parametrize("frame", ["gmst", "iau2006"])
def test_onboard_field_repeated_question_gets_the_uncached_answer(frame):
    """The kept last answer (asked again at the same instant and position) equals what the
    field computes when it is not kept: at a full Earth-model evaluation (a fresh field,
    anchored at t by another position first, gives the rotation-about-the-pole path) and in
    between; each answer is the caller's own array."""
    rng = np.random.default_rng(5)
    f = OnboardField(OnboardFieldConfig(frame=frame), EPOCH)
    for t in (0.0, 0.5, 30.0, 61.0, 61.0, 125.0):
        r = rng.normal(size=3) * 7e6
        first = f.b_eci_T(t, r)
        first[:] = 0.0  # the caller's copy: changing it leaves the kept answer alone
        again = f.b_eci_T(t, r.copy())
        fresh = OnboardField(OnboardFieldConfig(frame=frame), EPOCH)
        fresh.b_eci_T(f._anchor[0], rng.normal(size=3) * 7e6)  # the same anchor, not kept
        assert np.array_equal(again, fresh.b_eci_T(t, r))


def test_dynamic_pressure_ratio_is_its_python_expression_bit_for_bit():
    """The compiled ratio against its Python definition (`frames.ecef_to_geodetic`'s height,
    `vector.cross3`, numpy's dot, `math.exp`) over random LEO states; NaN stays NaN."""
    from bench.astro.constants import W_EARTH_ERA_RADPS
    from bench.astro.frames import ecef_to_geodetic
    from bench.astro.vector import cross3
    from bench.fsw.fine import dynamic_pressure_ratio

    rng = np.random.default_rng(8)
    for _ in range(2000):
        r_ecef = rng.normal(size=3) * 6.9e6 / math.sqrt(3.0) * rng.uniform(0.95, 1.1)
        r = rng.normal(size=3) * 4e6
        v = rng.normal(size=3) * 4.4e3
        H = rng.uniform(30e3, 90e3)
        _, _, h = ecef_to_geodetic(r_ecef)
        v_rel = v - cross3((0.0, 0.0, W_EARTH_ERA_RADPS), r)
        want = math.exp(-(h - 500e3) / H) * float(v_rel @ v_rel) / 7600.0 ** 2
        assert dynamic_pressure_ratio(r_ecef, r, v, H) == want
    assert math.isnan(dynamic_pressure_ratio(np.full(3, np.nan), r, v, 63.8e3))
