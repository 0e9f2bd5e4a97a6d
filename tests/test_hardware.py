"""Sensor and actuator models (bench/hardware) against their specifications.

References for expected values:
- Paper tables: IV (VF-ST: σX,Y 15", σZ 70", ≥ 5 Hz, ready ≤ 30 s, first attitude ≤ 5 s),
  V (GPS-12-V1: 10 m, 0.03 m/s "2σ", read as 95 % of the 3-D error; TTFF 60 s), VII (MAG-3
  ±1 G), VIII (10 A m², 1 W per rod), X (wheels; rotor numbers from the model card).
- Chi distribution with 3 dof: 95th percentile sqrt(χ²₃⁻¹(0.95)) (scipy.stats.chi2).
- Point-dipole field: Jackson, Classical Electrodynamics 3rd ed., Eq. 5.56; on the axis
  B = μ0/4π · 2m/r³, in the equatorial plane −μ0/4π · m/r³; and B = −∇ψ with the scalar
  potential ψ = μ0/4π · m·r/r³ (Jackson Eq. 5.55), differentiated numerically here.
- First-order lag: m(t) = m_cmd + (m0 − m_cmd) e^{−t/τ}.
- Wheel coast-down: J dω/dt = −b ω − c sign(ω) has ω(t) = (ω0 + c/b) e^{−bt/J} − c/b until it
  stops at t* = (J/b) ln(1 + b ω0 / c); integrated here with scipy DOP853.
- Frames: bench.astro.frames.eci_to_ecef (checked against Vallado Example 3-14).

Statistical tolerances: with N = 10,000 samples the standard error of a sample standard
deviation is σ/sqrt(2N) = 0.7 %, so the 5 % bound is ~7 standard errors (seeded: no flakes).
"""

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad, solve_ivp
from scipy.stats import chi2

from bench.astro.constants import R_EARTH_M
from bench.astro.frames import R_ecef_eci, eci_to_ecef
from bench.astro.quaternion import (
    q_conj,
    q_from_axis_angle,
    q_mul,
    q_rotate,
    q_to_rotvec,
)
from bench.astro.time import Epoch
from bench.hardware import (
    Gps,
    GpsConfig,
    Magnetometer,
    MagnetometerConfig,
    ReactionWheelConfig,
    ReactionWheels,
    RodGeometry,
    Saturation,
    StarTracker,
    StarTrackerConfig,
    Status,
    SunSensor,
    SunSensorConfig,
    TargetLos,
    TargetLosConfig,
    TorqueRodConfig,
    TorqueRods,
    Truth,
    WheelTach,
    WheelTachConfig,
    dipole_field_T,
    rod_geometry_from_model,
)
from bench.hardware.common import (
    ARCSEC_RAD,
    DEG_RAD,
    NORMAL_BLOCK,
    RPM_RADPS,
    DelayLine,
    angle_between,
    default_mount,
)
from bench.hardware.gps import CHI3_P95
from bench.hardware.magnetometer import MU0_OVER_4PI, rod_field_body_T
from bench.hardware.truth import TruthRows
from bench.sim import names

N = 10_000
AU_M = 1.495978707e11
R0_M = 6_878_137.0  # 500 km altitude
V0_MPS = 7612.608
EPOCH = Epoch.from_iso("2026-03-20T12:00:00Z")
X, Y, Z = np.eye(3)


def truth(**kw) -> Truth:
    base = dict(
        t_s=1000.0,
        r_eci_m=np.array([R0_M, 0.0, 0.0]),
        v_eci_mps=np.array([0.0, V0_MPS, 0.0]),
        q_eci_body=np.array([1.0, 0.0, 0.0, 0.0]),
        w_body_radps=np.zeros(3),
        wheel_speed_radps=np.array([100.0, -50.0, 0.0]),
        b_eci_T=np.array([20e-6, -10e-6, 30e-6]),
        sun_eci_m=np.array([0.0, 0.0, AU_M]),
        sunlit=1.0,
        r_cubesat_eci_m=None,
        rod_moment_body_Am2=np.zeros(3),
        R_ecef_eci=np.eye(3),
    )
    base.update(kw)
    return Truth(**base)


def q_align(v_from: np.ndarray, v_to: np.ndarray) -> np.ndarray:
    """The smallest rotation q with q_rotate(q, v_from) ∥ v_to."""
    a, b = v_from / np.linalg.norm(v_from), v_to / np.linalg.norm(v_to)
    axis = np.cross(a, b)
    if np.linalg.norm(axis) < 1e-12:
        if a @ b > 0:
            return np.array([1.0, 0.0, 0.0, 0.0])
        axis = np.cross(a, X if abs(a[0]) < 0.9 else Y)
    return q_from_axis_angle(axis, angle_between(a, b))


def rng(seed=1):
    return np.random.default_rng(seed)


# ---- magnetometer --------------------------------------------------------------------------


def test_magnetometer_noise_std_and_bias_match_the_specification():
    cfg = MagnetometerConfig(rod_contamination=False)
    mag = Magnetometer(cfg, rng())
    tr = truth()
    out = np.array([mag.sample(tr.replace(t_s=float(k))).b_sensor_T for k in range(N)])
    np.testing.assert_allclose(out.std(axis=0), cfg.noise_T, rtol=0.05)
    np.testing.assert_allclose(out.mean(axis=0), tr.b_eci_T + np.array(cfg.bias_T),
                               atol=5 * cfg.noise_T / math.sqrt(N))


def test_magnetometer_clips_at_the_range_and_quantises_to_16_bits():
    cfg = MagnetometerConfig(noise_T=0.0, bias_T=(0.0, 0.0, 0.0), rod_contamination=False)
    lsb = cfg.lsb_T
    assert lsb == pytest.approx(200e-6 / 65536)  # 3.05 nT
    mag = Magnetometer(cfg, rng())
    mag.sample(truth(b_eci_T=np.array([150e-6, -150e-6, 10e-6])))
    rec = mag.truth_and_measured()
    np.testing.assert_allclose(rec.measured.b_sensor_T[:2], [32767 * lsb, -32768 * lsb])
    assert rec.truth["saturated"] and rec.measured.valid  # no saturation flag on the MAG-3
    r = rng(7)
    for _ in range(200):
        b = r.uniform(-90e-6, 90e-6, 3)
        m = mag.sample(truth(b_eci_T=b)).b_sensor_T
        np.testing.assert_allclose(m / lsb, np.round(m / lsb), atol=1e-9)
        assert np.all(np.abs(m - b) <= lsb / 2 + 1e-18)


def test_dipole_field_on_axis_and_equator_is_the_closed_form_and_tens_of_uT():
    m, r = 10.0, 0.3
    b_axis = dipole_field_T(m * X, r * X)
    np.testing.assert_allclose(b_axis, [MU0_OVER_4PI * 2 * m / r**3, 0, 0], rtol=1e-14)
    assert 70e-6 < b_axis[0] < 80e-6  # 74.1 µT
    np.testing.assert_allclose(dipole_field_T(m * X, r * Y), [-MU0_OVER_4PI * m / r**3, 0, 0],
                               rtol=1e-14)


def test_dipole_field_is_minus_the_gradient_of_the_scalar_potential():
    m = np.array([3.0, -7.0, 5.0])

    def psi(r):
        return MU0_OVER_4PI * (m @ r) / np.linalg.norm(r) ** 3

    r0 = np.array([0.1, 0.2, -0.25])
    h = 1e-6
    grad = np.array([(psi(r0 + h * e) - psi(r0 - h * e)) / (2 * h) for e in np.eye(3)])
    np.testing.assert_allclose(dipole_field_T(m, r0), -grad, rtol=1e-7)


def test_rod_geometry_comes_from_the_model_sites():
    g = rod_geometry_from_model()
    np.testing.assert_allclose(g.rod_pos_body_m, [[0, -0.10, -0.05], [-0.10, 0, -0.05],
                                                  [-0.10, -0.10, 0.10]], atol=1e-12)
    np.testing.assert_allclose(g.rod_axis_body, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(g.magnetometer_pos_body_m, [0.10, 0.10, -0.30], atol=1e-12)
    for i in range(3):  # each rod at full dipole: tens of µT at the magnetometer (~0.3 m)
        m = np.zeros(3)
        m[i] = 10.0
        assert 10e-6 < np.linalg.norm(rod_field_body_T(g, m)) < 100e-6


def test_magnetometer_measures_the_rod_field_and_the_coupling_matrix():
    ideal = dict(noise_T=0.0, bias_T=(0.0, 0.0, 0.0), adc_bits=0)
    g = rod_geometry_from_model()
    rods = np.array([10.0, -4.0, 2.0])
    base = Magnetometer(MagnetometerConfig(**ideal), rng()).sample(truth()).b_sensor_T
    mag = Magnetometer(MagnetometerConfig(**ideal), rng())
    got = mag.sample(truth(rod_moment_body_Am2=rods)).b_sensor_T
    expected = sum(dipole_field_T(rods[i] * g.rod_axis_body[i],
                                  g.magnetometer_pos_body_m - g.rod_pos_body_m[i])
                   for i in range(3))
    np.testing.assert_allclose(got - base, expected, rtol=1e-12, atol=1e-18)
    off = Magnetometer(MagnetometerConfig(**ideal, rod_contamination=False), rng())
    np.testing.assert_array_equal(off.sample(truth(rod_moment_body_Am2=rods)).b_sensor_T, base)
    C = ((1e-7, 0, 0), (0, 2e-7, 0), (0, 0, 0))
    coupled = Magnetometer(MagnetometerConfig(**ideal, coupling_T_per_Am2=C), rng())
    got_c = coupled.sample(truth(rod_moment_body_Am2=rods)).b_sensor_T
    np.testing.assert_allclose(got_c - got, np.array(C) @ rods, rtol=1e-12, atol=1e-18)


def test_magnetometer_frame_is_body_and_applies_scale_misalignment():
    M = ((1.01, 0.002, 0.0), (0.0, 0.99, 0.0), (0.0, 0.0, 1.0))
    cfg = MagnetometerConfig(noise_T=0.0, bias_T=(0.0, 0.0, 0.0), adc_bits=0,
                             scale_misalignment=M)
    q = q_from_axis_angle(np.array([1.0, 2.0, 3.0]), 0.7)
    tr = truth(q_eci_body=q)
    got = Magnetometer(cfg, rng()).sample(tr).b_sensor_T
    np.testing.assert_allclose(got, np.array(M) @ q_rotate(q_conj(q), tr.b_eci_T), rtol=1e-14)


# ---- star tracker --------------------------------------------------------------------------


def tracker_truth(tracker: StarTracker, direction_eci=X, **kw) -> Truth:
    """Attitude putting the tracker boresight along `direction_eci` (zenith by default)."""
    return truth(q_eci_body=q_align(tracker.mount.boresight_body, direction_eci), **kw)


def test_star_tracker_mount_is_the_model_site():
    st_ = StarTracker(StarTrackerConfig(), rng())
    np.testing.assert_allclose(st_.mount.boresight_body, [0, -0.5, -math.sqrt(3) / 2],
                               atol=1e-9)


def test_star_tracker_noise_per_sensor_axis_is_15_15_70_arcsec():
    cfg = StarTrackerConfig()
    tracker = StarTracker(cfg, rng())
    tr = tracker_truth(tracker)
    q_true = q_mul(tr.q_eci_body, tracker.q_body_sensor)
    err = []
    for k in range(N):
        msg = tracker.sample(tr.replace(t_s=1000.0 + 0.2 * k))
        assert msg.valid
        err.append(q_to_rotvec(q_mul(q_conj(q_true), msg.q_eci_sensor)))
    err = np.array(err) / ARCSEC_RAD
    np.testing.assert_allclose(err.std(axis=0), [15.0, 15.0, 70.0], rtol=0.05)
    assert np.all(np.abs(err.mean(axis=0)) < 5 * np.array([15, 15, 70]) / math.sqrt(N))
    assert tracker.truth_and_measured().truth["q_eci_sensor"] == pytest.approx(q_true)


def test_star_tracker_is_invalid_until_ready_plus_first_attitude():
    tracker = StarTracker(StarTrackerConfig(), rng())
    tr = tracker_truth(tracker)
    valid = {}
    for k in range(0, 201):  # 0 .. 40 s at 5 Hz
        t = k / 5.0
        valid[t] = tracker.sample(tr.replace(t_s=t)).valid
        status = tracker.truth_and_measured().status
        assert status == (Status.WARMING_UP if t < 30 else
                          Status.ACQUIRING if t < 35 else Status.OK)
    assert min(t for t, v in valid.items() if v) == 35.0
    late = StarTracker(StarTrackerConfig(t_on_s=None), rng())
    assert not late.sample(tr.replace(t_s=50.0)).valid
    assert late.truth_and_measured().status is Status.OFF
    late.power_on(100.0)
    late.sample(tr.replace(t_s=99.0))
    assert late.truth_and_measured().status is Status.OFF
    late.sample(tr.replace(t_s=100.0))
    assert late.truth_and_measured().status is Status.WARMING_UP
    assert not late.sample(tr.replace(t_s=134.8)).valid
    assert late.sample(tr.replace(t_s=135.0)).valid


@pytest.mark.parametrize("sun_deg, sunlit, valid", [(29.0, 1.0, False), (31.0, 1.0, True),
                                                    (29.0, 0.0, True), (5.0, 0.3, False)])
def test_star_tracker_sun_exclusion(sun_deg, sunlit, valid):
    tracker = StarTracker(StarTrackerConfig(), rng())
    a = math.radians(sun_deg)
    tr = tracker_truth(tracker, sun_eci_m=AU_M * np.array([math.cos(a), 0.0, math.sin(a)]),
                       sunlit=sunlit)
    assert tracker.sample(tr).valid is valid
    assert tracker.truth_and_measured().status is (Status.OK if valid else Status.SUN)


@pytest.mark.parametrize("margin_deg, valid", [(19.0, False), (21.0, True), (-5.0, False)])
def test_star_tracker_earth_limb_exclusion(margin_deg, valid):
    tracker = StarTracker(StarTrackerConfig(), rng())
    rho = math.asin(R_EARTH_M / R0_M)  # Earth's angular radius, 68.0 deg at 500 km
    eta = rho + math.radians(margin_deg)  # boresight angle from nadir (-x)
    tr = tracker_truth(tracker, direction_eci=np.array([-math.cos(eta), math.sin(eta), 0.0]))
    assert tracker.sample(tr).valid is valid
    assert tracker.truth_and_measured().status is (Status.OK if valid else Status.EARTH)


def test_star_tracker_rate_limit_and_reacquisition():
    tracker = StarTracker(StarTrackerConfig(), rng())
    tr = tracker_truth(tracker)
    assert tracker.sample(tr.replace(w_body_radps=0.9 * DEG_RAD * X)).valid
    assert not tracker.sample(tr.replace(t_s=1000.2, w_body_radps=1.1 * DEG_RAD * Y)).valid
    assert tracker.truth_and_measured().status is Status.RATE
    # back under the limit at 1000.4: a new lost-in-space solve of first_attitude_s = 5 s
    for k in range(2, 28):
        t = 1000.0 + 0.2 * k
        assert tracker.sample(tr.replace(t_s=t)).valid is (t >= 1005.4 - 1e-9), t


def test_star_tracker_misalignment_is_a_fixed_attitude_error():
    mis = np.array([20.0, -10.0, 40.0]) * ARCSEC_RAD
    cfg = StarTrackerConfig(sigma_cross_rad=0.0, sigma_about_rad=0.0,
                            misalignment_rad=tuple(mis))
    tracker = StarTracker(cfg, rng())
    tr = tracker_truth(tracker)
    msg = tracker.sample(tr)
    q_nominal = q_mul(tr.q_eci_body, tracker.q_body_sensor)
    np.testing.assert_allclose(q_to_rotvec(q_mul(q_conj(q_nominal), msg.q_eci_sensor)), mis,
                               atol=1e-12)


# ---- GPS ------------------------------------------------------------------------------------


def test_gps_sigma_is_derived_from_the_95th_percentile_of_the_3d_error():
    assert CHI3_P95 == pytest.approx(math.sqrt(chi2.ppf(0.95, 3)), rel=1e-12)
    cfg = GpsConfig()
    assert cfg.sigma_position_m == pytest.approx(3.577, abs=5e-4)
    assert cfg.sigma_velocity_mps == pytest.approx(0.01073, abs=5e-6)


def gps_truth(t_s=100.0):
    return truth(t_s=t_s, R_ecef_eci=R_ecef_eci(EPOCH))


def test_gps_output_is_truth_ecef_with_the_specified_errors():
    ideal = Gps(GpsConfig(position_95_m=0.0, velocity_95_mps=0.0), rng())
    tr = gps_truth()
    fix = ideal.sample(tr)
    r_ref, v_ref = eci_to_ecef(EPOCH, tr.r_eci_m, tr.v_eci_mps)
    np.testing.assert_allclose(fix.r_ecef_m, r_ref, atol=1e-6)
    np.testing.assert_allclose(fix.v_ecef_mps, v_ref, atol=1e-9)
    assert fix.t_s == tr.t_s and fix.valid

    cfg = GpsConfig()
    gps = Gps(cfg, rng())
    fixes = [gps.sample(tr.replace(t_s=100.0 + k)) for k in range(N)]
    er = np.array([f.r_ecef_m for f in fixes]) - r_ref
    ev = np.array([f.v_ecef_mps for f in fixes]) - v_ref
    np.testing.assert_allclose(er.std(axis=0), cfg.sigma_position_m, rtol=0.05)
    np.testing.assert_allclose(ev.std(axis=0), cfg.sigma_velocity_mps, rtol=0.05)
    # and the specification as read: 95 % of 3-D errors within 10 m and 0.03 m/s
    assert np.percentile(np.linalg.norm(er, axis=1), 95) == pytest.approx(10.0, rel=0.03)
    assert np.percentile(np.linalg.norm(ev, axis=1), 95) == pytest.approx(0.03, rel=0.03)


def test_gps_cold_start_60_s_to_first_fix():
    gps = Gps(GpsConfig(), rng())
    for t in np.arange(0.0, 70.0, 1.0):
        fix = gps.sample(gps_truth(float(t)))
        assert fix.valid is bool(t >= 60.0)
        if not fix.valid:
            assert np.all(np.isnan(fix.r_ecef_m))
            assert gps.truth_and_measured().status is Status.NO_FIX
    gps.power_on(200.0)
    gps.sample(gps_truth(199.0))
    assert gps.truth_and_measured().status is Status.OFF
    assert not gps.sample(gps_truth(259.0)).valid
    assert gps.sample(gps_truth(260.0)).valid


def test_gps_gauss_markov_errors_keep_sigma_and_correlate():
    cfg = GpsConfig(correlation_time_s=2.0)
    gps = Gps(cfg, rng())
    tr = gps_truth()
    r_ref = tr.R_ecef_eci @ tr.r_eci_m
    e = np.array([gps.sample(tr.replace(t_s=100.0 + k)).r_ecef_m for k in range(N)]) - r_ref
    np.testing.assert_allclose(e.std(axis=0), cfg.sigma_position_m, rtol=0.05)
    lag1 = np.mean([np.corrcoef(e[:-1, i], e[1:, i])[0, 1] for i in range(3)])
    assert lag1 == pytest.approx(math.exp(-0.5), abs=0.03)


# ---- sun sensor -----------------------------------------------------------------------------


def sun_truth(sun_angle_deg: float, sunlit=1.0) -> Truth:
    """Body +z (sensor normal) along ECI +z; the sun at `sun_angle_deg` from it toward -x
    (away from the Earth, so the albedo term is 0: the sub-satellite point is at the
    terminator or in the night)."""
    a = math.radians(sun_angle_deg)
    return truth(sun_eci_m=AU_M * np.array([-math.sin(a), 0.0, math.cos(a)]), sunlit=sunlit)


@pytest.mark.parametrize("angle, sunlit, expected, valid", [
    (0.0, 1.0, 1.0, True), (40.0, 1.0, math.cos(math.radians(40.0)), True),
    (59.0, 1.0, math.cos(math.radians(59.0)), True), (61.0, 1.0, 0.0, False),
    (0.0, 0.0, 0.0, False), (0.0, 0.5, 0.5, True)])
def test_sun_sensor_cosine_response_fov_and_eclipse(angle, sunlit, expected, valid):
    s = SunSensor(SunSensorConfig(noise=0.0), rng())
    tr = sun_truth(angle, sunlit)
    msg = s.sample(tr)
    # the sun's direction from the spacecraft differs from the Earth's by up to r/AU = 9.5"
    parallax = angle_between(Z, tr.sun_eci_m - tr.r_eci_m) - math.radians(angle)
    assert abs(parallax) < 5e-5
    assert msg.cos_angle == pytest.approx(
        expected * math.cos(math.radians(angle) + parallax) / math.cos(math.radians(angle)),
        rel=1e-12, abs=1e-15)
    assert msg.valid is valid
    assert s.truth_and_measured().truth["albedo"] == 0.0


def test_sun_sensor_sees_the_lit_earth_as_a_false_reading():
    s = SunSensor(SunSensorConfig(noise=0.0), rng())
    # sub-satellite point at local noon: Sun along +x beyond the spacecraft, sensor looking down
    nadir = truth(sun_eci_m=AU_M * X, q_eci_body=q_align(Z, -X))
    msg = s.sample(nadir)
    expected = 0.3 * (R_EARTH_M / R0_M) ** 2
    assert msg.cos_angle == pytest.approx(expected, rel=1e-12)  # ~0.26, direct sun behind
    assert msg.valid and s.truth_and_measured().truth["direct"] == 0.0
    tilted = s.sample(nadir.replace(q_eci_body=q_align(Z, np.array([-0.5, 0.0,
                                                                     math.sqrt(3) / 2]))))
    assert tilted.cos_angle == pytest.approx(expected * 0.5, rel=1e-12)
    # sun 60 deg from the local zenith of the sub-satellite point: half the lit fraction
    a = math.radians(60.0)
    slant = s.sample(nadir.replace(sun_eci_m=AU_M * np.array([math.cos(a), math.sin(a), 0])))
    assert slant.cos_angle == pytest.approx(expected * 0.5, rel=1e-9)
    off = SunSensor(SunSensorConfig(noise=0.0, albedo=0.0), rng())
    assert not off.sample(nadir).valid


def test_sun_sensor_noise_std():
    cfg = SunSensorConfig()
    s = SunSensor(cfg, rng())
    out = np.array([s.sample(sun_truth(50.0)).cos_angle for _ in range(N)])
    assert out.std() == pytest.approx(cfg.noise, rel=0.05)
    assert out.mean() == pytest.approx(math.cos(math.radians(50.0)), abs=5e-4)


# ---- wheel tachometers ----------------------------------------------------------------------


def test_wheel_tach_noise_and_quantisation():
    cfg = WheelTachConfig(quantum_radps=0.0)
    tach = WheelTach(cfg, rng())
    tr = truth()
    out = np.array([tach.sample(tr).speed_radps for _ in range(N)])
    np.testing.assert_allclose(out.std(axis=0), cfg.noise_radps, rtol=0.05)
    q = 0.1 * RPM_RADPS
    ideal = WheelTach(WheelTachConfig(noise_radps=0.0), rng())
    for w in rng(3).uniform(-600.0, 600.0, (200, 3)):
        m = ideal.sample(truth(wheel_speed_radps=w)).speed_radps
        np.testing.assert_allclose(m / q, np.round(m / q), atol=1e-6)
        assert np.all(np.abs(m - w) <= q / 2 + 1e-12)



def test_wheel_tach_is_its_formula_bit_for_bit():
    """The compiled implementation is the docstring's array formula, quantize(ω + bias +
    bias_jump + σ n, quantum), with the same noise stream: bit for bit, signed zeros
    included, with and without a bias jump (np.round, the reference, rounds half to even)."""
    cfg = WheelTachConfig(bias_radps=0.003)
    tach, noise = WheelTach(cfg, rng(7)), rng(7)
    speeds = np.vstack([rng(8).uniform(-600.0, 600.0, (300, 3)),
                        rng(9).normal(0.0, 0.02, (300, 3)),  # near rest: -0.0 readings
                        np.full((4, 3), 0.5 * cfg.quantum_radps)])  # exact halves
    jump = np.zeros(3)
    for k, w in enumerate(speeds):
        if k == 400:
            tach.inject_fault("bias_jump", bias=np.array([0.01, -0.02, 0.0]))
            jump = np.array([0.01, -0.02, 0.0])
        got = tach.sample(truth(wheel_speed_radps=w, t_s=float(k))).speed_radps
        want = np.round((w + cfg.bias_radps + jump + cfg.noise_radps * noise.standard_normal(3))
                        / cfg.quantum_radps) * cfg.quantum_radps
        assert got.tobytes() == want.tobytes(), k


def test_truth_reads_its_environment_sample_when_asked():
    """A Truth given the environment sample of its instant evaluates the field and the
    Earth rotation from that sample on first use, whatever the stage did since."""
    from bench.sim.environment_stage import EnvironmentSample
    R0 = np.eye(3)
    sample = EnvironmentSample(t_s=10.0, R_ecef_eci=R0, b_eci_T=np.array([1e-5, 0.0, 0.0]),
                               b_next_eci_T=np.array([3e-5, 0.0, 0.0]), sun_eci_m=np.ones(3),
                               sunlit=1.0, disturbances=None, period_s=1.0)
    tr = truth(t_s=10.25, environment=sample, b_eci_T=None, R_ecef_eci=None)
    np.testing.assert_allclose(tr.b_eci_T, [1.5e-5, 0.0, 0.0], rtol=1e-15)
    angle = 2.0 * math.pi * 1.00273781191135448 / 86400.0 * 0.25  # ERA rate (IERS 2010) x 0.25 s
    np.testing.assert_allclose(tr.R_ecef_eci[0, :2], [math.cos(angle), math.sin(angle)],
                               rtol=1e-15)
    assert tr.replace(t_s=10.5).b_eci_T is tr.b_eci_T  # evaluated once, kept by replace
    with pytest.raises(TypeError, match="environment"):
        truth(b_eci_T=None)

# ---- target line of sight -------------------------------------------------------------------

IMAGER_POS = np.array([-0.05, 0.0, 0.372])  # model card, imager_vis


def los_truth(offset_deg=0.0, range_m=100.0, **kw) -> Truth:
    a = math.radians(offset_deg)
    d = range_m * np.array([math.sin(a), 0.0, math.cos(a)])
    r = np.array([R0_M, 0.0, 0.0])
    kw.setdefault("sun_eci_m", AU_M * Y)  # 90 deg from the boresight
    return truth(r_eci_m=r, r_cubesat_eci_m=r + IMAGER_POS + d, **kw)


def test_los_is_the_unit_vector_from_the_imager_with_its_noise():
    ideal = TargetLos(TargetLosConfig(noise_rad=0.0), rng())
    np.testing.assert_allclose(ideal.mount.pos_body_m, IMAGER_POS, atol=1e-12)
    msg = ideal.sample(los_truth(5.0, 80.0))
    a = math.radians(5.0)
    np.testing.assert_allclose(msg.u_body, [math.sin(a), 0.0, math.cos(a)], atol=1e-12)
    cfg = TargetLosConfig()
    los = TargetLos(cfg, rng())
    u = np.array([los.sample(los_truth()).u_body for _ in range(N)])
    np.testing.assert_allclose(np.linalg.norm(u, axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(u[:, :2].std(axis=0), cfg.noise_rad, rtol=0.05)


@pytest.mark.parametrize("offset, rng_m, sun_deg, status", [
    (9.9, 100.0, 90.0, Status.OK), (10.1, 100.0, 90.0, Status.FOV),
    (0.0, 9.0, 90.0, Status.RANGE), (0.0, 501.0, 90.0, Status.RANGE),
    (0.0, 499.0, 90.0, Status.OK), (0.0, 100.0, 9.0, Status.SUN),
    (0.0, 100.0, 11.0, Status.OK)])
def test_los_validity_fov_range_and_sun(offset, rng_m, sun_deg, status):
    s = math.radians(sun_deg)
    los = TargetLos(TargetLosConfig(), rng())
    msg = los.sample(los_truth(offset, rng_m,
                               sun_eci_m=AU_M * np.array([0.0, math.sin(s), math.cos(s)])))
    assert msg.valid is (status is Status.OK)
    assert los.truth_and_measured().status is status


def test_los_without_a_cubesat_is_invalid():
    los = TargetLos(TargetLosConfig(), rng())
    msg = los.sample(truth())
    assert not msg.valid and los.truth_and_measured().status is Status.NO_TARGET


# ---- fault hooks, latency, determinism (all sensors) ----------------------------------------


def _mag():
    return Magnetometer(MagnetometerConfig(noise_T=0.0, adc_bits=0), rng()), truth()


def _tracker():
    t = StarTracker(StarTrackerConfig(sigma_cross_rad=0.0, sigma_about_rad=0.0), rng())
    return t, tracker_truth(t)


def _gps():
    return Gps(GpsConfig(position_95_m=0.0, velocity_95_mps=0.0), rng()), gps_truth()


def _sun():
    return SunSensor(SunSensorConfig(noise=0.0), rng()), sun_truth(30.0)


def _tach():
    return WheelTach(WheelTachConfig(noise_radps=0.0, quantum_radps=0.0), rng()), truth()


def _los():
    return TargetLos(TargetLosConfig(noise_rad=0.0), rng()), los_truth(2.0)


SENSORS = {"magnetometer": _mag, "star_tracker": _tracker, "gps": _gps, "sun_sensor": _sun,
           "wheel_tach": _tach, "target_los": _los}
VALUE = {"magnetometer": "b_sensor_T", "star_tracker": "q_eci_sensor", "gps": "r_ecef_m",
         "sun_sensor": "cos_angle", "wheel_tach": "speed_radps", "target_los": "u_body"}


def moved(name: str, tr: Truth) -> Truth:
    """A different truth, later, that changes every sensor's output."""
    q = q_mul(tr.q_eci_body, q_from_axis_angle(np.array([0.3, 0.2, 1.0]), math.radians(3)))
    return tr.replace(t_s=tr.t_s + 1.0, q_eci_body=q, b_eci_T=1.1 * tr.b_eci_T,
                   r_eci_m=tr.r_eci_m + np.array([0.0, 50.0, 0.0]),
                   r_cubesat_eci_m=None if tr.r_cubesat_eci_m is None
                   else tr.r_cubesat_eci_m + np.array([0.0, 52.0, 0.0]),
                   wheel_speed_radps=tr.wheel_speed_radps + 10.0)


@pytest.mark.parametrize("name", SENSORS)
def test_fault_dropout_stuck_and_clear(name):
    sensor, tr = SENSORS[name]()
    first = sensor.sample(tr)
    assert getattr(first, "valid", True)
    sensor.inject_fault("dropout")
    msg = sensor.sample(moved(name, tr))
    if name == "wheel_tach":
        assert msg is None  # no validity flag in WheelTachReading: no message
    else:
        assert not msg.valid
    assert sensor.truth_and_measured().status is Status.DROPOUT
    sensor.inject_fault("clear")
    assert sensor.faults == {}
    again = sensor.sample(tr)
    np.testing.assert_allclose(getattr(again, VALUE[name]), getattr(first, VALUE[name]))
    sensor.inject_fault("stuck")
    later = moved(name, tr)
    stuck = sensor.sample(later)
    assert stuck.t_s == later.t_s
    np.testing.assert_array_equal(getattr(stuck, VALUE[name]), getattr(first, VALUE[name]))
    sensor.inject_fault("clear")
    free = sensor.sample(later)
    assert not np.allclose(getattr(free, VALUE[name]), getattr(first, VALUE[name]))


@pytest.mark.parametrize("name", SENSORS)
def test_fault_kinds_are_checked(name):
    sensor, _ = SENSORS[name]()
    with pytest.raises(ValueError, match="unknown fault kind"):
        sensor.inject_fault("melted")
    with pytest.raises(ValueError):
        sensor.inject_fault("bias_jump")  # needs bias=
    with pytest.raises(ValueError):
        sensor.inject_fault("dropout", bias=1.0)


def test_bias_jumps_add_in_each_sensors_units():
    mag, tr = _mag()
    b0 = mag.sample(tr).b_sensor_T
    mag.inject_fault("bias_jump", bias=[1e-6, 0.0, -2e-6])
    mag.inject_fault("bias_jump", bias=[1e-6, 0.0, 0.0])
    np.testing.assert_allclose(mag.sample(tr).b_sensor_T - b0, [2e-6, 0, -2e-6], atol=1e-15)

    gps, tr = _gps()
    f0 = gps.sample(tr)
    gps.inject_fault("bias_jump", bias=[100.0, 0, 0], velocity_bias=[0, 0.5, 0])
    f1 = gps.sample(tr)
    np.testing.assert_allclose(f1.r_ecef_m - f0.r_ecef_m, [100.0, 0, 0], atol=1e-6)
    np.testing.assert_allclose(f1.v_ecef_mps - f0.v_ecef_mps, [0, 0.5, 0], atol=1e-9)

    sun, tr = _sun()
    c0 = sun.sample(tr).cos_angle
    sun.inject_fault("bias_jump", bias=0.05)
    assert sun.sample(tr).cos_angle == pytest.approx(c0 + 0.05)

    tach, tr = _tach()
    w0 = tach.sample(tr).speed_radps
    tach.inject_fault("bias_jump", bias=[0.0, 1.0, 0.0])
    np.testing.assert_allclose(tach.sample(tr).speed_radps - w0, [0, 1.0, 0])
    with pytest.raises(ValueError):
        tach.inject_fault("bias_jump", bias=[[1.0]])

    for make, field in ((_tracker, "q_eci_sensor"), (_los, "u_body")):
        sensor, tr = make()
        v0 = getattr(sensor.sample(tr), field)
        jump = np.array([0.0, 0.0, 0.0])
        jump[0] = 100 * ARCSEC_RAD
        sensor.inject_fault("bias_jump", bias=jump)
        v1 = getattr(sensor.sample(tr), field)
        if field == "q_eci_sensor":  # a rotation about sensor x
            np.testing.assert_allclose(q_to_rotvec(q_mul(q_conj(v0), v1)), jump, atol=1e-12)
        else:  # a rotation of the line of sight by 100"
            assert angle_between(v0, v1) == pytest.approx(100 * ARCSEC_RAD, rel=0.05)
        with pytest.raises(ValueError):
            sensor.inject_fault("bias_jump", bias=[1.0, 2.0])


def test_latency_delivers_each_message_when_due_with_its_time_tag():
    mag = Magnetometer(MagnetometerConfig(latency_s=0.25), rng())
    got = {}
    for k in range(10):
        t = 0.1 * k
        msg = mag.sample(truth(t_s=t))
        got[round(t, 9)] = None if msg is None else round(msg.t_s, 9)
    assert got == {0.0: None, 0.1: None, 0.2: None, 0.3: 0.0, 0.4: 0.1, 0.5: 0.2, 0.6: 0.3,
                   0.7: 0.4, 0.8: 0.5, 0.9: 0.6}
    # latency a whole number of periods: each sample delivers the one made latency_s ago
    tracker = StarTracker(StarTrackerConfig(latency_s=0.4), rng())
    tr = tracker_truth(tracker)
    tags = [tracker.sample(tr.replace(t_s=100.0 + 0.2 * k)) for k in range(6)]
    assert tags[:2] == [None, None]
    assert [m.t_s for m in tags[2:]] == pytest.approx([100.0, 100.2, 100.4, 100.6])
    # poll() delivers between samples; the newest due message wins
    gps = Gps(GpsConfig(latency_s=0.5), rng())
    assert gps.sample(gps_truth(100.0)) is None
    assert gps.poll(100.4) is None
    assert gps.poll(100.5).t_s == 100.0
    assert gps.poll(100.6) is None
    gps.sample(gps_truth(101.0))
    gps.sample(gps_truth(101.1))
    assert gps.poll(102.0).t_s == pytest.approx(101.1)


@pytest.mark.parametrize("latency", [0.0, 0.25])
def test_delay_line_deliver_is_push_then_pop(latency):
    """`DelayLine.deliver` (with its no-latency shortcut) against push-then-pop, on a run of
    messages and gaps (None) at 10 Hz, and a late sample after an early one."""
    a, b = DelayLine(latency), DelayLine(latency)
    for k, msg in enumerate([1, None, 2, 3, None, None, 4] * 3 + [5]):
        t = 0.1 * k if k < 21 else 0.5
        if msg is not None:
            b.push(t, msg)
        assert a.deliver(t, msg) == b.pop(t)


def test_noise_drawn_ahead_is_the_generator_s_stream():
    """`SensorModel._normals` hands out the numbers successive ``rng.standard_normal(n)``
    calls give, across its blocks (numpy's own stream is the reference), read-only; a model
    that changed its size would shift the stream, so it raises."""
    sensor = WheelTach(WheelTachConfig(), np.random.default_rng(5))
    ref = np.random.default_rng(5)
    for _ in range(3 * NORMAL_BLOCK + 7):
        row = sensor._normals(3)
        assert np.array_equal(row, ref.standard_normal(3)) and not row.flags.writeable
    with pytest.raises(ValueError, match="one size"):
        sensor._normals(2)


@pytest.mark.parametrize("name", SENSORS)
def test_same_seed_same_samples(name):
    def run(seed):
        sensor, tr = SENSORS[name]()
        sensor = type(sensor)(type(sensor.config)(), np.random.default_rng(seed))
        out = []
        for k in range(50):
            m = sensor.sample(tr.replace(t_s=tr.t_s + k))
            out.append(np.atleast_1d(np.asarray(getattr(m, VALUE[name]), dtype=float)))
        return np.array(out)

    np.testing.assert_array_equal(run(42), run(42))
    assert not np.array_equal(run(42), run(43))


class _Environment:
    """What a `Truth` between stops reads its field and Earth rotation from (the test's)."""

    def __init__(self, tr: Truth):
        self._b, self._R = tr.b_eci_T, tr.R_ecef_eci

    def b_eci_at(self, t_s):
        return self._b * (1.0 + 1e-3 * t_s)

    def R_ecef_eci_at(self, t_s):
        return self._R


def _rows(name: str, t0_s: float, n: int, sun_ahead=False, earth_ahead=False) -> TruthRows:
    """n instants at 10 Hz from t0_s around the sensor's test truth, every field moving:
    the attitude turning at 0.9 deg/s (1.5 deg/s, over the tracker's limit, in 50.0-50.5 s
    of each minute) about a tilted axis; the orbit, wheels, rods and CubeSat moving too.
    ``sun_ahead``: the Sun 10 deg from the tracker's boresight at t0_s; ``earth_ahead``: the
    position reversed, so that the boresight looks at the Earth."""
    _, tr = SENSORS[name]()
    t = t0_s + 0.1 * np.arange(n)
    fast = (t % 60.0 >= 50.0) & (t % 60.0 < 50.5)
    rate = np.where(fast, 1.5, 0.9) * DEG_RAD
    axis = np.array([0.3, -0.4, 0.866]) / np.linalg.norm([0.3, -0.4, 0.866])
    q = np.array([q_mul(tr.q_eci_body, q_from_axis_angle(axis, a)) for a in rate * t])
    nu = V0_MPS / R0_M * t
    orbit = np.stack([np.cos(nu), np.sin(nu), 0.2 * np.sin(nu)], axis=1)
    r = -R0_M * orbit if earth_ahead else R0_M * orbit
    cube = None if tr.r_cubesat_eci_m is None else \
        r + (tr.r_cubesat_eci_m - tr.r_eci_m) + np.outer(t - t0_s, [0.0, 0.3, 0.1])
    sun = tr.sun_eci_m
    if sun_ahead:
        boresight = q_rotate(q[0], default_mount(names.STAR_TRACKER_SITE).boresight_body)
        sun = r[0] + AU_M * q_rotate(q_from_axis_angle(Y, math.radians(10.0)), boresight)
    return TruthRows(
        t_s=t.tolist(), r_eci_m=r, v_eci_mps=V0_MPS * np.stack([-orbit[:, 1], orbit[:, 0],
                                                               orbit[:, 2]], axis=1),
        q_eci_body=q, w_body_radps=np.outer(rate, axis),
        wheel_speed_radps=tr.wheel_speed_radps + np.outer(t, [3.0, -2.0, 0.5]),
        rod_moment_body_Am2=np.outer(np.sin(t), [1.0, 2.0, -1.0]), r_cubesat_eci_m=cube,
        sun_eci_m=sun, sunlit=tr.sunlit, environment=_Environment(tr))


def _same(a, b) -> bool:
    """Equal bit for bit, NaN equal to NaN (messages, records and their fields)."""
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if hasattr(a, "__dataclass_fields__"):
        return type(a) is type(b) and _same(vars(a), vars(b))
    if isinstance(a, (np.ndarray, float)) or isinstance(b, (np.ndarray, float)):
        return np.array_equal(np.asarray(a), np.asarray(b), equal_nan=True)
    return a == b


@pytest.mark.parametrize("latency", [0.0, 0.2])
@pytest.mark.parametrize("name", SENSORS)
def test_sample_rows_is_sample_at_each_row_bit_for_bit(name, latency):
    """`SensorModel.sample_rows` (the loop's call between its stops; the tachometers' and
    tracker's in one compiled call) against `sample` at each row, on two sensors of one
    seed: 50 runs of 9 instants (past a block of drawn noise; the tracker through warm-up,
    acquisition, rate, sun and Earth exclusion and reacquisition), with a dropout, a stuck
    spell and a bias jump on the way; each message and each run's last record equal bit for
    bit. With latency every row goes through the delay line."""
    def make():
        sensor, _ = SENSORS[name]()
        return type(sensor)(replace(type(sensor.config)(), latency_s=latency),
                            np.random.default_rng(11))

    one, rows_at_once = make(), make()
    statuses = set()
    for run in range(50):
        rows = _rows(name, 20.0 + 0.9 * run, 9, sun_ahead=run in (38, 39),
                     earth_ahead=run in (42, 43))
        if run in (10, 15, 20, 30):
            for s in (one, rows_at_once):
                s.inject_fault({10: "dropout", 15: "clear", 20: "stuck", 30: "clear"}[run])
        if run == 35:
            bias = 0.01 if name == "sun_sensor" else np.full(3, 1e-4)
            for s in (one, rows_at_once):
                s.inject_fault("bias_jump", **({"bias": bias} if name != "gps" else
                                               {"bias": np.full(3, 10.0)}))
        expected = []
        for i in range(len(rows)):
            expected.append(one.sample(rows.at(i)))
            statuses.add(one.truth_and_measured().status)
        expected = [m for m in expected if m is not None]
        got = rows_at_once.sample_rows(rows)
        assert len(got) == len(expected) and all(map(_same, got, expected)), (name, run)
        assert _same(rows_at_once.truth_and_measured(), one.truth_and_measured()), (name, run)
    empty = _rows(name, 100.0, 0)
    assert rows_at_once.sample_rows(empty) == [] and one.sample_rows(empty) == []
    if name == "star_tracker" and latency == 0.0:  # the rows went through every state
        assert {Status.WARMING_UP, Status.ACQUIRING, Status.OK, Status.RATE, Status.SUN,
                Status.EARTH, Status.DROPOUT, Status.STUCK} <= statuses


def test_constructor_checks():
    with pytest.raises(TypeError, match="Generator"):
        Magnetometer(MagnetometerConfig(), 42)
    with pytest.raises(ValueError, match="rate_hz"):
        Gps(GpsConfig(rate_hz=0.0), rng())
    with pytest.raises(ValueError, match="latency_s"):
        SunSensor(SunSensorConfig(latency_s=-1.0), rng())
    with pytest.raises(ValueError, match="bias_T"):
        MagnetometerConfig(bias_T=(1.0, 2.0))
    assert StarTracker(StarTrackerConfig(), rng()).period_s == pytest.approx(0.2)


# ---- torque rods ----------------------------------------------------------------------------

finite = st.floats(-1e3, 1e3, allow_nan=False)
# field components 1 nT .. 100 µT of either sign, or 0 (|B|² of 1e-163 T would underflow)
field = st.one_of(st.just(0.0), st.floats(1e-9, 1e-4), st.floats(-1e-4, -1e-9))


@settings(max_examples=300, deadline=None)
@given(cmd=st.tuples(finite, finite, finite), m0=st.tuples(*[st.floats(-10, 10)] * 3),
       b=st.tuples(field, field, field), dt=st.floats(0.0, 1.0))
def test_rod_torque_is_m_cross_b_within_the_saturated_dipole(cmd, m0, b, dt):
    rods = TorqueRods(TorqueRodConfig(), moment_body_Am2=np.array(m0))
    cmd = np.array(cmd)
    target = rods.command(cmd)
    assert np.max(np.abs(target)) <= 10.0 * (1 + 1e-15)
    if np.max(np.abs(cmd)) <= 10.0:
        np.testing.assert_array_equal(target, cmd)
    else:  # scaled: direction kept, largest axis at the limit
        assert np.max(np.abs(target)) == pytest.approx(10.0, rel=1e-15)
        np.testing.assert_allclose(np.cross(cmd, target), 0.0, atol=1e-9 * np.abs(cmd).max())
        assert target @ cmd > 0
    m = rods.advance(dt)
    assert np.max(np.abs(m)) <= 10.0 * (1 + 1e-15)
    tau = rods.torque_body_Nm(np.array(b))
    np.testing.assert_allclose(tau, np.cross(m, b), rtol=1e-15, atol=1e-30)
    assert np.linalg.norm(tau) <= math.sqrt(3) * 10.0 * np.linalg.norm(b) * (1 + 1e-12)


def test_rod_clip_option_clips_each_axis():
    rods = TorqueRods(TorqueRodConfig(saturation="clip"))
    assert rods.config.saturation is Saturation.CLIP
    np.testing.assert_array_equal(rods.command(np.array([20.0, 5.0, -30.0])), [10, 5, -10])


def test_rod_moment_follows_a_first_order_lag():
    cfg = TorqueRodConfig(time_constant_s=0.05)
    rods = TorqueRods(cfg)
    rods.command(np.array([10.0, -5.0, 0.0]))
    for k in range(1, 41):
        m = rods.advance(0.01)
        t = 0.01 * k
        np.testing.assert_allclose(m, np.array([10.0, -5.0, 0.0]) * (1 - math.exp(-t / 0.05)),
                                   rtol=1e-12, atol=1e-14)
    # decay, and two steps equal one step of the sum
    rods.command(np.zeros(3))
    m_one = rods.moment_after(0.07)
    m_start = rods.moment_body_Am2
    np.testing.assert_allclose(m_one, m_start * math.exp(-0.07 / 0.05), rtol=1e-14)
    rods.advance(0.03)
    np.testing.assert_allclose(rods.advance(0.04), m_one, rtol=1e-13)
    # the step average is the integral of the closed form
    rods = TorqueRods(cfg)
    rods.command(np.array([10.0, 0.0, 0.0]))
    avg = quad(lambda t: rods.moment_after(t)[0], 0.0, 0.1, epsabs=1e-13)[0] / 0.1
    assert rods.mean_moment_over(0.1)[0] == pytest.approx(avg, rel=1e-12)


def test_rod_power_and_pwm_average():
    rods = TorqueRods(TorqueRodConfig(time_constant_s=0.0))
    rods.command(np.array([10.0, 0.0, 0.0]))
    rods.advance(0.1)
    assert rods.power_W() == pytest.approx(1.0)  # Table VIII: 1 W at full dipole
    rods.command(np.array([5.0, -5.0, 5.0]))
    rods.advance(0.1)
    assert rods.power_W() == pytest.approx(3 * 0.25)  # I^2 R
    pwm = TorqueRods(TorqueRodConfig(pwm_period_s=1e-3, pwm_levels=100))
    np.testing.assert_allclose(pwm.command(np.array([5.0, -2.004, 0.0])), [5.0, -2.0, 0.0])
    np.testing.assert_allclose(pwm.duty, [0.5, 0.2, 0.0])
    assert pwm.power_W() == pytest.approx(0.7)  # full current while on


def test_rod_faults():
    rods = TorqueRods(TorqueRodConfig())
    rods.inject_fault("dead", axis=0)
    rods.inject_fault("reversed", axis=1)
    np.testing.assert_array_equal(rods.command(np.array([4.0, 3.0, 2.0])), [0.0, -3.0, 2.0])
    rods.inject_fault("stuck", axis=2)
    np.testing.assert_array_equal(rods.command(np.array([4.0, 3.0, -7.0])), [0.0, -3.0, 2.0])
    rods.inject_fault("clear", axis=1)
    np.testing.assert_array_equal(rods.command(np.array([4.0, 3.0, -7.0])), [0.0, 3.0, 2.0])
    rods.inject_fault("clear")
    assert rods.faults == {"dead": [], "reversed": [], "stuck": []}
    with pytest.raises(ValueError):
        rods.inject_fault("dead")
    with pytest.raises(ValueError):
        rods.inject_fault("melted", axis=0)


# ---- reaction wheels ------------------------------------------------------------------------


def test_wheel_limits_torque_and_speed():
    cfg = ReactionWheelConfig()
    assert cfg.capacity_Nms == pytest.approx(0.1, rel=1e-8)  # Table X
    rw = ReactionWheels(cfg)
    w_max = cfg.max_speed_radps
    rw.command(np.array([1.0, -1.0, 2e-3]))
    np.testing.assert_allclose(rw.motor_torque_Nm(np.zeros(3)), [5e-3, -5e-3, 2e-3])
    rw.command(np.array([2e-3, 2e-3, -2e-3]))
    speeds = np.array([w_max, -w_max, w_max + 1.0])
    np.testing.assert_array_equal(rw.motor_torque_Nm(speeds), [0.0, 2e-3, -2e-3])
    rw.command(np.array([5e-3, -5e-3, 5e-3]))
    mid = w_max - cfg.speed_taper_radps / 2
    np.testing.assert_allclose(rw.motor_torque_Nm(np.array([mid, -mid, -mid])),
                               [2.5e-3, -2.5e-3, 5e-3])


def test_a_wheel_at_max_speed_cannot_be_driven_further():
    cfg = ReactionWheelConfig()
    rw = ReactionWheels(cfg, n_wheels=1)
    rw.command(np.array([5e-3]))
    w, dt = np.array([600.0]), 0.1
    history = []
    for _ in range(2000):  # explicit steps of the wheel alone, as the plant would hold it
        w = w + dt * rw.hinge_torque_Nm(w) / cfg.spin_inertia_kgm2
        history.append(w[0])
    assert max(history) <= cfg.max_speed_radps
    assert history[-1] == pytest.approx(cfg.max_speed_radps, abs=cfg.speed_taper_radps)
    stepped = ReactionWheels(replace(cfg, speed_taper_radps=0.0), n_wheels=1)
    stepped.command(np.array([5e-3]))
    assert stepped.motor_torque_Nm(np.array([cfg.max_speed_radps]))[0] == 0.0
    assert stepped.motor_torque_Nm(np.array([cfg.max_speed_radps - 1e-6]))[0] == 5e-3


@pytest.mark.parametrize("w0", [600.0, -300.0])
def test_free_wheel_coasts_down_as_the_friction_law_says(w0):
    cfg = ReactionWheelConfig()
    J, b, c = cfg.spin_inertia_kgm2, cfg.viscous_Nms_per_rad, cfg.coulomb_Nm
    rw = ReactionWheels(cfg, n_wheels=1)  # no command: friction only

    def rhs(_, w):
        return rw.hinge_torque_Nm(w) / J

    t_stop = (J / b) * math.log(1.0 + b * abs(w0) / c)  # 3096 s from 600 rad/s
    ts = np.linspace(0.0, 0.999 * t_stop, 200)
    sol = solve_ivp(rhs, (0.0, ts[-1]), [w0], method="DOP853", t_eval=ts, rtol=1e-11,
                    atol=1e-9)
    s = math.copysign(1.0, w0)
    closed = s * ((abs(w0) + c / b) * np.exp(-b * ts / J) - c / b)
    np.testing.assert_allclose(sol.y[0], closed, rtol=1e-7, atol=1e-6)
    end = solve_ivp(rhs, (0.0, t_stop + 5.0), [w0], method="DOP853", rtol=1e-10, atol=1e-9)
    assert abs(end.y[0, -1]) < cfg.coulomb_smoothing_radps  # stopped, no reversal
    assert end.y[0, -1] * w0 >= 0.0


def test_wheel_faults_momentum_and_power():
    cfg = ReactionWheelConfig()
    rw = ReactionWheels(cfg)
    w = np.array([100.0, -200.0, 300.0])
    rw.command(np.array([1e-3, 1e-3, 1e-3]))
    fric = cfg.viscous_Nms_per_rad * w + cfg.coulomb_Nm * np.sign(w)
    np.testing.assert_allclose(rw.hinge_torque_Nm(w), 1e-3 - fric, rtol=1e-14)
    rw.inject_fault("unpowered", wheel=0)
    rw.inject_fault("stuck", wheel=2)
    h = rw.hinge_torque_Nm(w)
    assert h[0] == pytest.approx(-fric[0]) and h[1] == pytest.approx(1e-3 - fric[1])
    assert h[2] == 0.0 and list(rw.stuck) == [False, False, True]
    rw.inject_fault("clear")
    assert not rw.stuck.any() and not rw.unpowered.any()
    np.testing.assert_allclose(rw.momentum_Nms(w), cfg.spin_inertia_kgm2 * w)
    np.testing.assert_allclose(rw.power_W(w), cfg.quiescent_W + np.abs(1e-3 * w) / 0.5)
    with pytest.raises(ValueError):
        rw.inject_fault("stuck")
    with pytest.raises(ValueError):
        rw.inject_fault("exploded", wheel=0)


def test_rod_geometry_can_be_given_explicitly():
    g = RodGeometry(rod_pos_body_m=np.zeros((1, 3)), rod_axis_body=np.array([X]),
                    magnetometer_pos_body_m=0.3 * X)
    np.testing.assert_allclose(rod_field_body_T(g, [10.0]), dipole_field_T(10.0 * X, 0.3 * X))


def test_star_tracker_geometry_and_reading_equal_their_python_definitions_bit_for_bit():
    """The tracker's compiled views and reading (`star_tracker._views`, `_reading`) against
    the Python expressions they replaced: the same doubles, so the closed loop is unchanged."""
    from bench.astro.quaternion import q_from_rotvec as py_from_rotvec
    from bench.astro.quaternion import q_mul as py_mul
    from bench.astro.quaternion import q_rotate as py_rotate
    from bench.hardware import star_tracker as stm
    rng = np.random.default_rng(5)
    for _ in range(500):
        q, qs, qa = (x / np.linalg.norm(x) for x in rng.normal(size=(3, 4)))
        w, r = rng.normal(size=3) * 0.01, rng.normal(size=3) * 7e6
        sun = rng.normal(size=3) * 1.5e11
        got = stm._views(q, qs, qa, w, r, sun)
        q_act = py_mul(q, qa)
        bore = py_rotate(q_act, np.array([0.0, 0.0, 1.0]))
        want = (py_mul(q, qs), q_act, float(np.linalg.norm(w)), angle_between(bore, sun - r),
                float(np.linalg.norm(r)), angle_between(bore, -r))
        for g, x in zip(got, want, strict=True):
            assert np.array_equal(g, x)
        bias, noise = rng.normal(size=3) * 1e-5, rng.normal(size=3) * 1e-4
        ref = py_mul(py_mul(q_act, py_from_rotvec(bias)), py_from_rotvec(noise))
        assert np.array_equal(stm._reading(q_act, bias, noise), -ref if ref[0] < 0 else ref)


def test_magnetometer_field_chain_equals_its_python_definition_bit_for_bit():
    """The magnetometer's compiled field chain (`magnetometer._sensed`) against the Python
    expressions it replaced (Earth field rotated into the body, the rods' dipole fields,
    coupling, scale/misalignment, bias, bias jump): the same doubles; and the one-call
    sample (`_reading`) against `_sensed`, the noise and `_digitised`."""
    from bench.astro.quaternion import q_conj, q_rotate
    from bench.hardware import magnetometer as mm
    geometry = mm.rod_geometry_from_model()
    rng = np.random.default_rng(8)

    def dipole(m, r):
        d = math.sqrt(float(r @ r))
        rh = r / d
        return MU0_OVER_4PI * (3.0 * float(m @ rh) * rh - m) / d**3

    for k in range(500):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        b_eci = rng.normal(size=3) * 3e-5
        moments = rng.uniform(-10, 10, size=3) * (rng.uniform(size=3) < 0.8)
        C = rng.normal(size=(3, 3)) * 1e-7 * (k % 2)
        M = np.eye(3) + rng.normal(size=(3, 3)) * 1e-3
        bias, jump = rng.normal(size=3) * 1e-7, rng.normal(size=3) * 1e-7 * (k % 3 == 0)
        earth = q_rotate(q_conj(q), b_eci)
        b_rods = np.zeros(3)
        for p, a, m in zip(geometry.rod_pos_body_m, geometry.rod_axis_body, moments,
                           strict=True):
            if m != 0.0:
                b_rods = b_rods + dipole(m * a, geometry.magnetometer_pos_body_m - p)
        if k % 2:
            b_rods = b_rods + C @ moments
        b_true = earth + b_rods
        got = mm._sensed(q, b_eci, moments, geometry.rod_pos_body_m, geometry.rod_axis_body,
                         geometry.magnetometer_pos_body_m, C, bool(k % 2), True, M, bias, jump)
        for g, w in zip(got, (earth, b_true, M @ b_true + bias + jump), strict=True):
            assert np.array_equal(g, w)
        # the one-call sample: `_sensed`, noise, `_digitised`, the same doubles
        noise, normals = (50e-9, rng.normal(size=3)) if k % 4 else (0.0, np.zeros(3))
        sample = mm._reading(q, b_eci, moments, geometry.rod_pos_body_m,
                             geometry.rod_axis_body, geometry.magnetometer_pos_body_m, C,
                             bool(k % 2), True, M, bias, jump, noise, normals, 1e-4, 16,
                             2e-4 / 2**16)
        b = got[2] + noise * normals if noise > 0.0 else got[2]
        want = (*got[:2], *mm._digitised(b, 1e-4, 16, 2e-4 / 2**16))
        assert all(np.array_equal(g, w) for g, w in zip(sample, want, strict=True))


def test_gps_arithmetic_equals_its_numpy_definition_bit_for_bit():
    """The GPS model's compiled pieces (`gps._ecef_state`, `_gauss_markov`, `_fix`) against
    the numpy expressions they replaced, and `_sample` against the pieces: the same doubles."""
    from bench.astro.frames import w_ecef_eci_radps
    from bench.hardware import gps as gm
    rng = np.random.default_rng(9)
    for _ in range(500):
        R = R_ecef_eci(Epoch.from_iso("2026-03-20T12:00:00Z").plus_seconds(rng.uniform(0, 1e5)))
        r_eci, v_eci = rng.normal(size=3) * 7e6, rng.normal(size=3) * 7.6e3
        r, v = gm._ecef_state(R, r_eci, v_eci, gm._W_ECEF)
        wx, wy, wz = w_ecef_eci_radps
        r_ref = R @ r_eci
        v_ref = R @ v_eci - np.array([wy * r_ref[2] - wz * r_ref[1],
                                      wz * r_ref[0] - wx * r_ref[2],
                                      wx * r_ref[1] - wy * r_ref[0]])
        assert np.array_equal(r, r_ref) and np.array_equal(v, v_ref)
        e, sigma, w = rng.normal(size=6), rng.uniform(0.01, 5, size=6), rng.normal(size=6)
        phi = rng.uniform()
        assert np.array_equal(gm._gauss_markov(e, phi, sigma, w),
                              phi * e + math.sqrt(1.0 - phi * phi) * sigma * w)
        b = rng.normal(size=(4, 3))
        rf, vf = gm._fix(r, v, b[0], b[1], b[2], b[3], e)
        assert np.array_equal(rf, r + b[0] + b[1] + e[:3])
        assert np.array_equal(vf, v + b[2] + b[3] + e[3:])
        # the one-call sample: the same doubles as the pieces, white and Gauss-Markov
        for white in (True, False):
            got = gm._sample(R, r_eci, v_eci, gm._W_ECEF, e, white, phi, sigma, w, *b)
            e_ref = sigma * w if white else gm._gauss_markov(e, phi, sigma, w)
            want = (r, v, e_ref, *gm._fix(r, v, *b, e_ref))
            assert all(np.array_equal(g, x) for g, x in zip(got, want, strict=True))


def test_magnetometer_digitisation_equals_numpy_clip_and_round_bit_for_bit():
    """`magnetometer._digitised` against ``np.clip(np.round(b / lsb), -half, half - 1) lsb``
    (and ``np.clip(b, ±range)`` without an ADC): the same doubles, exact ties, saturation and
    NaN included."""
    from bench.hardware import magnetometer as mm
    cfg = MagnetometerConfig()
    lsb, half, rng_T = cfg.lsb_T, 2 ** (cfg.adc_bits - 1), cfg.range_T
    rng = np.random.default_rng(15)
    cases = list(rng.normal(size=(2000, 3)) * 6e-5)  # some beyond ±100 µT
    cases += [np.array([0.5, -1.5, 2.5]) * lsb, np.array([np.nan, 0.0, -0.0])]
    for b in cases:
        out, sat = mm._digitised(b, rng_T, cfg.adc_bits, lsb)
        want = np.clip(np.round(b / lsb), -half, half - 1) * lsb
        assert out.tobytes() == want.tobytes() and sat == bool(np.any(np.abs(b) > rng_T))
        out, _ = mm._digitised(b, rng_T, 0, 0.0)
        assert out.tobytes() == np.clip(b, -rng_T, rng_T).tobytes()


def test_rod_target_equals_its_numpy_definition_bit_for_bit():
    """`torque_rods._target` (saturation, PWM resolution, reversed and dead rods) against the
    numpy code it replaced: the same doubles."""
    from bench.hardware import torque_rods as tr
    rng = np.random.default_rng(16)
    for k in range(2000):
        m_cmd = rng.normal(size=3) * 10.0 ** rng.uniform(-1, 2)
        m_max, clip, pwm, levels = 10.0, k % 2 == 0, k % 3 != 0, (0, 8, 100)[k % 3]
        rev, dead = rng.uniform(size=3) < 0.2, rng.uniform(size=3) < 0.2
        if clip:
            m = np.clip(m_cmd, -m_max, m_max)
        else:
            peak = float(np.max(np.abs(m_cmd)))
            m = m_cmd * (m_max / peak) if peak > m_max else m_cmd.copy()
        if pwm:
            d = np.abs(m) / m_max
            if levels:
                d = np.round(d * levels) / levels
            m = np.sign(m) * d * m_max
        want = np.where(dead, 0.0, np.where(rev, -m, m))
        got = tr._target(m_cmd, m_max, clip, pwm, levels, rev, dead)
        assert got.tobytes() == want.tobytes()
