"""The onboard GPS navigator (bench/fsw/navigation/gps_nav.py): its compiled propagation equals
the numpy implementation it replaced, and its onboard Earth models the frames functions.

Reference: `propagate_state` of gps_nav.py as of commit 95b8806, kept verbatim below (only as
this test's reference).
"""

import numpy as np
import pytest

from bench.astro import numpy_lapack
from bench.astro.constants import J2_EARTH, MU_EARTH_M3PS2, R_EARTH_M
from bench.astro.frames import ecef_to_eci, ecef_to_eci_gmst, eci_to_ecef, eci_to_ecef_gmst
from bench.astro.time import Epoch
from bench.fsw.navigation.gps_nav import GpsNavConfig, GpsNavigator, propagate_state


def ref_accel(r):
    rn2 = r @ r
    rn = np.sqrt(rn2)
    z2 = r[2] * r[2] / rn2
    k = -1.5 * J2_EARTH * MU_EARTH_M3PS2 * R_EARTH_M**2 / rn**5
    return -MU_EARTH_M3PS2 * r / rn**3 + k * r * np.array([1 - 5 * z2, 1 - 5 * z2, 3 - 5 * z2])


def ref_rk4(r, v, dt):
    k1r, k1v = v, ref_accel(r)
    k2r, k2v = v + 0.5 * dt * k1v, ref_accel(r + 0.5 * dt * k1r)
    k3r, k3v = v + 0.5 * dt * k2v, ref_accel(r + 0.5 * dt * k2r)
    k4r, k4v = v + dt * k3v, ref_accel(r + dt * k3r)
    return (r + dt / 6 * (k1r + 2 * k2r + 2 * k3r + k4r),
            v + dt / 6 * (k1v + 2 * k2v + 2 * k3v + k4v))


def ref_propagate_state(r, v, P, dt_s, config):
    n = max(1, int(np.ceil(abs(dt_s) / config.max_step_s)))
    h = dt_s / n
    q = config.accel_noise_mps2**2
    if P is None:
        for _ in range(n):
            r, v = ref_rk4(r, v, h)
        return r, v, None
    for _ in range(n):
        rn = np.linalg.norm(r)
        u = r / rn
        G = MU_EARTH_M3PS2 / rn**3 * (3 * np.outer(u, u) - np.eye(3))
        F = np.block([[np.zeros((3, 3)), np.eye(3)], [G, np.zeros((3, 3))]])
        Phi = np.eye(6) + F * h + F @ F * (h * h / 2)
        a = abs(h)
        Q = q * np.block([[a**3 / 3 * np.eye(3), a**2 / 2 * np.eye(3)],
                          [a**2 / 2 * np.eye(3), a * np.eye(3)]])
        r, v = ref_rk4(r, v, h)
        P = Phi @ P @ Phi.T + Q
    return r, v, P


def rel_err(a, b):
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


@pytest.mark.parametrize("seed", range(4))
def test_propagation_equals_the_numpy_implementation(seed):
    """Random LEO states, 1 s (one step), 37 s (four steps) and −25 s, with and without P."""
    rng = np.random.default_rng(seed)
    config = GpsNavConfig()
    for dt in (1.0, 37.0, -25.0):
        u = rng.normal(size=3)
        r = 6.9e6 * u / np.linalg.norm(u)
        v = np.cross(r, rng.normal(size=3))
        v *= 7600.0 / np.linalg.norm(v)
        A = rng.normal(size=(6, 6))
        P = A @ A.T + np.eye(6)
        r1, v1, P1 = propagate_state(r, v, P, dt, config)
        r_ref, v_ref, P_ref = ref_propagate_state(r, v, P, dt, config)
        assert rel_err(r1, r_ref) < 1e-14 and rel_err(v1, v_ref) < 1e-13
        assert rel_err(P1, P_ref) < 1e-12
        r2, v2, none = propagate_state(r, v, None, dt, config)
        assert none is None and np.array_equal(r2, r1) and np.array_equal(v2, v1)


@pytest.mark.parametrize("numpy_lapack_in_kernel", [True, False])
def test_fix_update_equals_the_numpy_expressions_bit_for_bit(numpy_lapack_in_kernel,
                                                             monkeypatch):
    """The compiled update (`_predict_and_fuse`, or its fallback `_predict`, numpy's inverse,
    `_fuse`) against the textbook EKF update in numpy, over a run of 60 fixes at 1 s with
    noisy fixes: every state and covariance equal bit for bit (the products are the same BLAS
    calls; the inverse is numpy's dgesv in both)."""
    if numpy_lapack_in_kernel and not numpy_lapack.AVAILABLE:
        pytest.skip("numpy without its bundled OpenBLAS")
    monkeypatch.setattr(numpy_lapack, "AVAILABLE", numpy_lapack_in_kernel)
    epoch = Epoch.from_iso("2026-03-20T12:00:00Z")
    config = GpsNavConfig()
    nav = GpsNavigator(config, epoch)
    R = np.diag([config.sigma_pos_m**2] * 3 + [config.sigma_vel_mps**2] * 3)
    rng = np.random.default_rng(7)
    r, v = np.array([6.9e6, -1.2e5, 3.0e5]), np.array([10.0, 4500.0, 6000.0])
    x_ref = P_ref = None
    for k in range(60):
        r, v, _ = propagate_state(r, v, None, 1.0 if k else 0.0, config)
        r_f, v_f = eci_to_ecef_gmst(epoch.plus_seconds(float(k)), r, v)
        r_f, v_f = r_f + 3.0 * rng.normal(size=3), v_f + 0.01 * rng.normal(size=3)
        nav.update(float(k), r_f, v_f)
        z = np.concatenate(ecef_to_eci_gmst(epoch.plus_seconds(float(k)), r_f, v_f))
        if x_ref is None:
            x_ref, P_ref = z, R.copy()
        else:
            rp, vp, Pp = propagate_state(x_ref[:3], x_ref[3:], P_ref, 1.0, config)
            K = Pp @ np.linalg.inv(Pp + R)
            x = np.concatenate([rp, vp])
            x_ref = x + K @ (z - x)
            I_K = np.eye(6) - K
            P_ref = I_K @ Pp @ I_K.T + K @ R @ K.T
        assert np.array_equal(np.concatenate([nav.r_eci_m, nav.v_eci_mps]), x_ref)
        assert np.array_equal(nav.P, P_ref)


def test_gmst_earth_model_cache_equals_the_frames_functions():
    """The navigator's cached GMST Earth model gives what `frames` gives at that instant,
    bit for bit, whether or not the instant is cached."""
    epoch = Epoch.from_iso("2026-03-20T12:00:00Z")
    nav = GpsNavigator(GpsNavConfig(frame="gmst"), epoch)
    r, v = np.array([6.9e6, -1.2e5, 3.0e5]), np.array([10.0, 4500.0, 6000.0])
    for t in (0.0, 1.0, 0.0, 2.0, 3.0, 4.0, 5.0, 6.0, 1.0):
        e = epoch.plus_seconds(t)
        for got, want in zip(nav.to_ecef(t, r, v), eci_to_ecef_gmst(e, r, v), strict=True):
            assert np.array_equal(got, want)
        for got, want in zip(nav._to_eci(t, r, v), ecef_to_eci_gmst(e, r, v), strict=True):
            assert np.array_equal(got, want)


def test_iau2006_earth_model_between_full_evaluations():
    """The "iau2006" model, ERFA c2t06a in full at whole minutes and turned at the Earth
    rotation angle's rate in between (gps_nav.IAU_HOLD_S), against c2t06a at every instant
    (`frames.eci_to_ecef` / `ecef_to_eci`): within 4e-10 rad over three days, the motion of
    the celestial pole in a minute (IAU 2006 precession 50.3"/yr; the 2000A nutation's
    13.7 d and 183 d terms lead), 3 mm at the orbit's radius and 3 µm/s in velocity.
    Measured: 3.35e-10 rad; holding 600 s instead gives 3.3e-9 and fails. The instants go
    back and forth, as a cycle asks; the two directions invert each other."""
    epoch = Epoch.from_iso("2026-03-20T12:00:00Z")
    nav = GpsNavigator(GpsNavConfig(frame="iau2006"), epoch)
    r, v = np.array([6.9e6, -1.2e5, 3.0e5]), np.array([10.0, 4500.0, 6000.0])
    bound = 4e-10
    times = [0.0, 1.0, 0.0, 59.999, 61.0, 5.0, 130.0, 119.5]
    times += [t0 + dt for t0 in np.arange(0.0, 3 * 86400.0, 613.0) for dt in (0.0, 59.999)]
    for t in times:
        e = epoch.plus_seconds(t)
        r_ecef, v_ecef = nav.to_ecef(t, r, v)
        r_full, v_full = eci_to_ecef(e, r, v)
        assert np.linalg.norm(r_ecef - r_full) < bound * np.linalg.norm(r), t
        assert np.linalg.norm(v_ecef - v_full) < bound * np.linalg.norm(v) + 1e-12, t
        r_back, v_back = nav._to_eci(t, r_ecef, v_ecef)
        assert np.linalg.norm(r_back - r) < 1e-8 and np.linalg.norm(v_back - v) < 1e-11
        r_eci, v_eci = nav._to_eci(t, r, v)  # r, v read as ECEF
        r_full, v_full = ecef_to_eci(e, r, v)
        assert np.linalg.norm(r_eci - r_full) < bound * np.linalg.norm(r), t
        assert np.linalg.norm(v_eci - v_full) < bound * np.linalg.norm(v) + 1e-12, t


@pytest.mark.parametrize("frame", ["gmst", "iau2006"])
def test_estimate_message_is_the_filter_and_navigator_state(frame):
    """`estimate_message` (one compiled call for the copies and sigmas, `ecef_state_at` for
    the position): sqrt(diag P) and the navigator's `to_ecef(state_at)`, bit for bit, and
    copies that do not alias the filter's state."""
    from bench.fsw.estimation.mag_mekf import MagMekf, MagMekfConfig
    from bench.fsw.estimation.message import estimate_message

    nav = GpsNavigator(GpsNavConfig(frame=frame), Epoch.from_iso("2026-03-20T12:00:00Z"))
    r, v = np.array([6.9e6, 1.0e5, 2.0e5]), np.array([-100.0, 7.5e3, 1.0e3])
    for k in range(3):
        nav.update(float(k), r + 10.0 * k, v)
    f = MagMekf(MagMekfConfig(), np.diag([1.0, 2.0, 3.0]))
    f.initialize(np.array([0.6, 0.0, 0.8, 0.0]), np.array([1e-3, 0.0, -2e-3]), 2.0)
    est = estimate_message(f.state, nav, 2.5)
    sd = np.sqrt(np.diag(f.state.P))
    assert np.array_equal(est.sigma_att_rad, sd[:3]) and np.array_equal(est.sigma_w_radps, sd[3:6])
    assert np.array_equal(est.q_eci_body, f.state.q_eci_body)
    assert np.array_equal(est.w_body_radps, f.state.w_body_radps)
    assert est.q_eci_body is not f.state.q_eci_body and est.w_body_radps is not f.state.w_body_radps
    want = nav.to_ecef(2.5, *nav.state_at(2.5))
    assert np.array_equal(est.r_ecef_m, want[0]) and np.array_equal(est.v_ecef_mps, want[1])
