"""The compiled MEKF kernels (bench/fsw/estimation/mekf_kernels.py) equal the numpy
implementation they replaced, to ~1e-12, on random states.

Reference: the numpy propagation, error dynamics, Van Loan discretisation and Kalman
correction of bench/fsw/estimation/mag_mekf.py as of commit 95b8806, kept verbatim below
(only as this test's reference: the package has the compiled version alone). Their own
correctness (finite differences, scipy's expm, closed forms) is tests/test_mag_mekf.py's.
"""

import copy
import math

import numpy as np
import pytest

from bench.astro.constants import MU_EARTH_M3PS2
from bench.astro.quaternion import (
    q_conj,
    q_from_rotvec,
    q_mul,
    q_normalize,
    q_rotate,
    q_to_rotvec,
)
from bench.astro.vector import cross3
from bench.fsw.estimation import mekf_kernels as k
from bench.fsw.estimation.mag_mekf import MagMekf, MagMekfConfig

# --- the numpy reference (mag_mekf.py at 95b8806) ------------------------------------------

def ref_skew(v):
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def ref_error_dynamics_matrix(w_body_radps, inertia_kgm2, h_wheels_body_Nms=None,
                              inertia_inv=None, *, r_body_m=None, b_body_T=None,
                              m_res_body_Am2=None, n_state=6, torque_slice=None,
                              dipole_slice=None, torque_bias_scale=1.0):
    w = np.asarray(w_body_radps, dtype=float)
    J = np.asarray(inertia_kgm2, dtype=float)
    h = np.zeros(3) if h_wheels_body_Nms is None else np.asarray(h_wheels_body_Nms, float)
    Jinv = np.linalg.inv(J) if inertia_inv is None else inertia_inv
    W = ref_skew(w)
    F = np.zeros((n_state, n_state))
    F[0:3, 0:3] = -W
    F[0:3, 3:6] = np.eye(3)
    F[3:6, 3:6] = Jinv @ (ref_skew(J @ w + h) - W @ J)
    dtau = np.zeros((3, 3))
    if r_body_m is not None:
        r = np.asarray(r_body_m, dtype=float)
        kk = 3.0 * MU_EARTH_M3PS2 / float(r @ r) ** 2.5
        R = ref_skew(r)
        dtau += kk * (R @ J - ref_skew(J @ r)) @ R
    if b_body_T is not None and m_res_body_Am2 is not None:
        dtau += ref_skew(np.asarray(m_res_body_Am2, dtype=float)) @ ref_skew(
            np.asarray(b_body_T, float))
    F[3:6, 0:3] = Jinv @ dtau
    if torque_slice is not None:
        F[3:6, torque_slice] = Jinv * torque_bias_scale
    if dipole_slice is not None and b_body_T is not None:
        F[3:6, dipole_slice] = -Jinv @ ref_skew(np.asarray(b_body_T, dtype=float))
    return F


def ref_environment_torque(q_eci_body, inertia_kgm2, r_eci_m, b_eci_T, m_res_body_Am2):
    tau = np.zeros(3)
    qc = q_conj(q_eci_body)
    if r_eci_m is not None:
        r = q_rotate(qc, r_eci_m)
        tau += 3.0 * MU_EARTH_M3PS2 / float(r @ r) ** 2.5 * cross3(r, inertia_kgm2 @ r)
    if b_eci_T is not None and m_res_body_Am2 is not None:
        tau += cross3(m_res_body_Am2, q_rotate(qc, b_eci_T))
    return tau


def ref_expm_taylor(A, order=10):
    norm = float(np.max(np.sum(np.abs(A), axis=0)))
    s = max(0, math.ceil(math.log2(norm / 0.5))) if norm > 0.5 else 0
    X = A / (2.0 ** s)
    E = np.eye(A.shape[0]) + X
    term = X
    for kk in range(2, order + 1):
        term = term @ X / kk
        E = E + term
    for _ in range(s):
        E = E @ E
    return E


def ref_discretize(F, Qc, dt_s):
    n = F.shape[0]
    M = np.zeros((2 * n, 2 * n))
    M[:n, :n] = -F
    M[:n, n:] = Qc
    M[n:, n:] = F.T
    E = ref_expm_taylor(M * dt_s)
    Phi = E[n:, n:].T
    Qd = Phi @ E[:n, n:]
    return Phi, 0.5 * (Qd + Qd.T)


def ref_derivative(q, w, J, Jinv, tau, h, env):
    qdot = 0.5 * q_mul(q, np.array([0.0, w[0], w[1], w[2]]))
    if env is not None:
        tau = tau + ref_environment_torque(q, J, *env)
    wdot = Jinv @ (tau - cross3(w, J @ w + h))
    return qdot, wdot


def ref_rk4_step(q, w, dt, J, Jinv, tau, h, env=None):
    k1q, k1w = ref_derivative(q, w, J, Jinv, tau, h, env)
    k2q, k2w = ref_derivative(q + 0.5 * dt * k1q, w + 0.5 * dt * k1w, J, Jinv, tau, h, env)
    k3q, k3w = ref_derivative(q + 0.5 * dt * k2q, w + 0.5 * dt * k2w, J, Jinv, tau, h, env)
    k4q, k4w = ref_derivative(q + dt * k3q, w + dt * k3w, J, Jinv, tau, h, env)
    q = q + dt / 6.0 * (k1q + 2.0 * k2q + 2.0 * k3q + k4q)
    w = w + dt / 6.0 * (k1w + 2.0 * k2w + 2.0 * k3w + k4w)
    return q_normalize(q), w


def ref_env(r_eci_m, b_eci_T, m_res_body_Am2):
    if r_eci_m is None and (b_eci_T is None or m_res_body_Am2 is None):
        return None
    return r_eci_m, b_eci_T, m_res_body_Am2


def ref_propagate(f: MagMekf, t_s, torque_body_Nm, h_wheels_body_Nms, r_eci_m, b_eci_T,
                  torque_bias_scale):
    """MagMekf.propagate's body at 95b8806 on f's state; returns (q, w, P)."""
    s, c = f.state, f.config
    dt = float(t_s) - s.t_s
    tau, h = np.asarray(torque_body_Nm, float), np.asarray(h_wheels_body_Nms, float)
    n = max(1, math.ceil(dt / c.max_substep_s - 1e-9))
    step = dt / n
    q, w, P = s.q_eci_body, s.w_body_radps, s.P
    ts_, ds_ = c.torque_slice, c.dipole_slice
    m_res = f._m_res
    if ds_ is not None:
        m_res = (np.zeros(3) if m_res is None else m_res) + s.dipole_error_Am2
    env = ref_env(r_eci_m, b_eci_T, m_res)
    if ts_ is not None:
        tau = tau + torque_bias_scale * s.torque_bias_Nm
    for _ in range(n):
        q_next, w_next = ref_rk4_step(q, w, step, f._J, f._Jinv, tau, h, env)
        qc = q_conj(q)
        F = ref_error_dynamics_matrix(
            0.5 * (w + w_next), f._J, h, f._Jinv,
            r_body_m=None if r_eci_m is None else q_rotate(qc, r_eci_m),
            b_body_T=None if b_eci_T is None else q_rotate(qc, b_eci_T),
            m_res_body_Am2=m_res, n_state=c.n_state, torque_slice=ts_, dipole_slice=ds_,
            torque_bias_scale=torque_bias_scale)
        Phi, Qd = ref_discretize(F, f._Qc, step)
        P = Phi @ P @ Phi.T + Qd
        q, w = q_next, w_next
    return q, w, 0.5 * (P + P.T)


def ref_correct(P, nu, H, S, R, gate):
    """MagMekf._correct's linear algebra at 95b8806: (nis, dx or None, P)."""
    nx = P.shape[0]
    nis = float(nu @ np.linalg.solve(S, nu))
    if nis > gate:
        return nis, None, P
    K = np.linalg.solve(S, H @ P).T
    dx = K @ nu
    IKH = np.eye(nx) - K @ H
    P = IKH @ P @ IKH.T + K @ R @ K.T
    G = np.eye(nx)
    G[0:3, 0:3] -= 0.5 * ref_skew(dx[0:3])
    P = G @ P @ G.T
    return nis, dx, 0.5 * (P + P.T)


# --- random states ---------------------------------------------------------------------------

J_FULL = np.array([[3.78, 0.02, -0.01], [0.02, 3.80, 0.03], [-0.01, 0.03, 1.21]])
FINE = MagMekfConfig(rate_noise_radps2_rtHz=1.3e-6, initial_attitude_sigma_rad=0.02,
                     initial_rate_sigma_radps=0.009, residual_dipole_Am2=(0.5, 0.5, 0.5),
                     torque_bias_sigma_Nm=1e-5, dipole_error_sigma_Am2=0.3)  # as FineAdcs
CONFIGS = {"fine": FINE, "coarse": MagMekfConfig(),
           "mag_bias": MagMekfConfig(mag_bias_sigma_T=1e-7, dipole_error_sigma_Am2=0.2)}


def rel_err(a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))


def random_spd(rng, n, scale):
    A = rng.normal(size=(n, n)) * scale
    return A @ A.T + np.diag(np.full(n, 1e-3 * scale**2))


def random_filter(rng, config) -> MagMekf:
    f = MagMekf(config, J_FULL)
    n = config.n_state
    sig = np.sqrt(np.diag(f.initial_covariance()))
    C = rng.normal(size=(n, n)) * 0.3
    P = (C @ C.T + np.eye(n)) * np.outer(sig, sig)
    f.initialize(q_normalize(rng.normal(size=4)), rng.normal(scale=0.02, size=3), 10.0, P=P)
    f.state.torque_bias_Nm = rng.normal(scale=1e-5, size=3)
    f.state.dipole_error_Am2 = rng.normal(scale=0.2, size=3)
    return f


@pytest.mark.parametrize("name", list(CONFIGS))
@pytest.mark.parametrize("seed", range(4))
def test_propagate_equals_the_numpy_implementation(name, seed):
    """MagMekf.propagate (compiled) against the numpy body it replaced: 0.2 s (one
    tracker interval) and 2.7 s (three sub-steps), with and without position and field."""
    rng = np.random.default_rng(seed)
    for dt, with_env in ((0.2, True), (2.7, True), (0.2, False)):
        f = random_filter(rng, CONFIGS[name])
        tau, h = rng.normal(scale=1e-4, size=3), rng.normal(scale=0.05, size=3)
        r = 6.9e6 * q_normalize(rng.normal(size=3)) if with_env else None
        b = 4e-5 * q_normalize(rng.normal(size=3)) if with_env else None
        scale = 1.0 + 0.2 * rng.normal()
        q_ref, w_ref, P_ref = ref_propagate(f, 10.0 + dt, tau, h, r, b, scale)
        s = f.propagate(10.0 + dt, tau, h, r_eci_m=r, b_eci_T=b, torque_bias_scale=scale)
        assert rel_err(s.q_eci_body, q_ref) < 1e-13
        assert rel_err(s.w_body_radps, w_ref) < 1e-12
        assert rel_err(s.P, P_ref) < 1e-12
        assert s.t_s == 10.0 + dt


@pytest.mark.parametrize("name", list(CONFIGS))
@pytest.mark.parametrize("seed", range(3))
def test_update_attitudes_is_the_calls_in_turn(name, seed):
    """`MagMekf.update_attitudes` (one compiled call for a cycle's readings) leaves the state
    that `propagate` and `update_attitude` in turn leave, bit for bit, with and without
    position and field: readings at 5 Hz, the first at the estimate's own time, applied and
    gated out, and a run of large innovations that trips the divergence guard mid-batch."""
    rng = np.random.default_rng(300 + seed)
    R = np.diag([1e-9, 2e-9, 3e-8])
    resets = 0
    for with_env, offsets in ((True, [1e-6] * 5), (False, [1e-6, 1.5, 1e-6, 1e-6]),
                              (True, [1e-6, 1.5] + [3e-4] * 7)):
        f1 = random_filter(rng, CONFIGS[name])
        # at rest and confident: 86 deg is gated out, 0.3 mrad (NIS ~140) trips the fine
        # filter's guard
        f1.state.w_body_radps = np.zeros(3)
        f1.state.P = f1.state.P * 1e-6
        f1.state.recent_nis = [2.0, 3.0]
        f2 = MagMekf(f1.config, J_FULL)
        f2.state = copy.deepcopy(f1.state)
        n = len(offsets)
        times = 10.0 + 0.2 * np.arange(n)
        tau, h = rng.normal(scale=1e-8, size=3), np.zeros(3)
        r = 6.9e6 * np.array([q_normalize(rng.normal(size=3)) for _ in range(n)])
        b = 4e-5 * np.array([q_normalize(rng.normal(size=3)) for _ in range(n)])
        scale = 1.0 + 0.1 * rng.normal(size=n)
        q_meas = np.array([q_mul(f1.state.q_eci_body, q_from_rotvec(rng.normal(scale=o, size=3)))
                           for o in offsets])
        nu1 = []
        for i in range(n):
            env = {"r_eci_m": r[i], "b_eci_T": b[i], "torque_bias_scale": scale[i]} \
                if with_env else {}
            f1.propagate(times[i], tau, h, **env)
            nu1.append(f1.update_attitude(times[i], q_meas[i], R))
        env = {"r_eci_m": r, "b_eci_T": b, "torque_bias_scale": scale} if with_env else {}
        nu2 = f2.update_attitudes(times, q_meas, R, tau, h, **env)
        assert np.array_equal(np.array(nu1), nu2)
        for field in ("t_s", "q_eci_body", "w_body_radps", "P", "torque_bias_Nm",
                      "dipole_error_Am2", "mag_bias_T", "innovation", "nis", "recent_nis",
                      "n_rejected", "n_covariance_resets"):
            assert np.array_equal(getattr(f1.state, field), getattr(f2.state, field)), field
        assert f2.state.n_rejected == sum(o > 1.0 for o in offsets)
        resets += f2.state.n_covariance_resets
    assert resets >= 1 or name != "fine"


@pytest.mark.parametrize("name", [*CONFIGS, "normalized"])
@pytest.mark.parametrize("seed", range(3))
def test_update_mag_at_is_propagate_then_update_mag(name, seed):
    """`MagMekf.update_mag_at` (one compiled call a reading, the coarse ADCS's) leaves the
    state and the score that `propagate` then `update_mag` leave, bit for bit: readings 1 s
    apart and one at the estimate's own time, scored and not, with and without position, an
    outlier gated out, a run of large innovations that trips the divergence guard, and a zero
    field (with normalised fields both raise, the state propagated)."""
    rng = np.random.default_rng(400 + seed)
    config = MagMekfConfig(normalize_field=True) if name == "normalized" else CONFIGS[name]
    f1 = random_filter(rng, config)
    f1.state.P = f1.state.P * 1e-4
    f1.state.recent_nis = [2.0, 3.0]
    f2 = MagMekf(f1.config, J_FULL)
    f2.state = copy.deepcopy(f1.state)
    t, resets = 10.0, 0
    for i in range(24):
        t += 0.0 if i == 3 else 1.0
        tau = rng.normal(scale=1e-6, size=3)
        r = 6.9e6 * q_normalize(rng.normal(size=3)) if i % 5 else None
        b = 4e-5 * q_normalize(rng.normal(size=3))
        b_pred = q_rotate(q_conj(f1.state.q_eci_body), b)
        turn = 0.08 if 12 <= i < 20 else 1e-3  # the guard's run
        b_meas = q_rotate(q_from_rotvec(rng.normal(scale=turn, size=3)), b_pred)
        if i == 7:  # a confident filter and a reversed field: gated out
            for f in (f1, f2):
                f.state.P = f.state.P * 1e-6
            b_meas = -b_pred
        if i == 22:
            b_meas = np.zeros(3)
        score = i % 3 != 0
        results = []
        for f, call in ((f1, "two"), (f2, "one")):
            try:
                if call == "two":
                    f.propagate(t, tau, r_eci_m=r, b_eci_T=b)
                    results.append(f.update_mag(t, b_meas, b, score=score))
                else:
                    results.append(f.update_mag_at(t, b_meas, b, tau, r_eci_m=r, score=score))
            except ValueError as exc:
                results.append(str(exc))
        if i == 22 and config.normalize_field:
            assert results[0] == results[1] == "cannot normalise a zero field vector"
        else:
            assert np.array_equal(results[0], results[1]), i
        for field in ("t_s", "q_eci_body", "w_body_radps", "P", "torque_bias_Nm",
                      "dipole_error_Am2", "mag_bias_T", "innovation", "nis", "recent_nis",
                      "neg_log_likelihood", "n_rejected", "n_covariance_resets"):
            assert np.array_equal(getattr(f1.state, field), getattr(f2.state, field)), (i, field)
        resets = f2.state.n_covariance_resets
    assert f2.state.n_rejected >= 1 and resets >= 1


def test_update_attitudes_checks_its_readings():
    f = random_filter(np.random.default_rng(1), FINE)
    q = np.tile(f.state.q_eci_body, (2, 1))
    with pytest.raises(ValueError, match="time order"):
        f.update_attitudes([10.2, 10.1], q, np.eye(3) * 1e-9)
    with pytest.raises(ValueError, match="time order"):
        f.update_attitudes([9.0, 10.1], q, np.eye(3) * 1e-9)
    with pytest.raises(ValueError, match="both"):
        f.update_attitudes([10.2, 10.4], q, np.eye(3) * 1e-9, r_eci_m=np.ones((2, 3)))


@pytest.mark.parametrize("seed", range(4))
def test_pieces_equal_the_numpy_implementation(seed):
    """F, the environment torque, the Van Loan pair and one RK4 step on random inputs."""
    rng = np.random.default_rng(100 + seed)
    Jinv = np.linalg.inv(J_FULL)
    w, h = rng.normal(scale=0.05, size=3), rng.normal(scale=0.05, size=3)
    r, b = 6.9e6 * q_normalize(rng.normal(size=3)), 4e-5 * q_normalize(rng.normal(size=3))
    m = rng.normal(size=3)
    q = q_normalize(rng.normal(size=4))
    zero = np.zeros(3)
    for use_r, use_b, use_m in ((True, True, True), (False, True, False), (False, False, False)):
        F = k.error_dynamics(w, J_FULL, h, Jinv, r if use_r else zero, b if use_b else zero,
                             m if use_m else zero, use_r, use_b, use_b and use_m, 12, 6, 9, 1.3)
        F_ref = ref_error_dynamics_matrix(
            w, J_FULL, h, Jinv, r_body_m=r if use_r else None, b_body_T=b if use_b else None,
            m_res_body_Am2=m if use_m else None, n_state=12, torque_slice=slice(6, 9),
            dipole_slice=slice(9, 12), torque_bias_scale=1.3)
        assert rel_err(F, F_ref) < 1e-14
        tau = k.environment_torque(q, J_FULL, r, b, m, use_r, use_b and use_m)
        tau_ref = ref_environment_torque(q, J_FULL, r if use_r else None,
                                         b if use_b else None, m if use_m else None)
        assert np.max(np.abs(tau - tau_ref)) < 1e-14 * max(1e-6, np.max(np.abs(tau_ref)))
        env = ref_env(r if use_r else None, b if use_b else None, m if use_m else None)
        q1, w1 = k.rk4_step(q, w, 0.2, J_FULL, Jinv, tau, h, r, b, m, use_r, use_b and use_m)
        q1_ref, w1_ref = ref_rk4_step(q, w, 0.2, J_FULL, Jinv, tau, h, env)
        assert rel_err(q1, q1_ref) < 1e-14 and rel_err(w1, w1_ref) < 1e-14
        Qc = np.diag(rng.uniform(1e-16, 1e-10, 12))
        for dt in (0.2, 1.0, 10.0):
            Phi, Qd = k.discretize(F, Qc, dt)
            Phi_ref, Qd_ref = ref_discretize(F_ref, Qc, dt)
            assert rel_err(Phi, Phi_ref) < 1e-13 and rel_err(Qd, Qd_ref) < 1e-12


def test_sparse_rows_dot_is_the_product_over_the_non_zero_entries():
    """`sparse_rows_dot` against numpy's product (1e-15) and, bit for bit, against the sum
    over each row's non-zero entries in column order, on F-shaped matrices (zero rows, zero
    entries) and a dense one; the pattern of `row_pattern` is numpy's ``nonzero``."""
    rng = np.random.default_rng(7)
    for n_zero_rows, density in ((6, 0.6), (0, 1.0), (11, 0.3)):
        A = rng.normal(size=(12, 12)) * (rng.uniform(size=(12, 12)) < density)
        A[12 - n_zero_rows:] = 0.0
        B = rng.normal(size=(12, 24))
        count, cols = k.row_pattern(A)
        for i in range(12):
            assert cols[i, :count[i]].tolist() == np.nonzero(A[i])[0].tolist()
        out = np.full((12, 24), np.nan)
        k.sparse_rows_dot(A, count, cols, B, out)
        assert np.max(np.abs(out - A @ B)) < 1e-15 * 12 * np.max(np.abs(A)) * np.max(np.abs(B))
        ref = np.zeros((12, 24))
        for i in range(12):
            for c in np.nonzero(A[i])[0]:
                ref[i] = ref[i] + A[i, c] * B[c]
        assert np.array_equal(out, ref)


@pytest.mark.parametrize("seed", range(6))
def test_correct_equals_the_numpy_implementation(seed):
    """The Kalman correction (gain, Joseph form, reset Jacobian) on random P, H, R, and the
    gate."""
    rng = np.random.default_rng(200 + seed)
    n = (6, 9, 12)[seed % 3]
    P = random_spd(rng, n, 1e-3)
    H = np.zeros((3, n))
    H[:, :3] = np.eye(3) if seed % 2 else k.skew(rng.normal(size=3))
    R = random_spd(rng, 3, 1e-4)
    S = H @ P @ H.T + R
    nu = rng.normal(scale=1e-3, size=3)
    nis, applied, dx, P1 = k.correct(P, nu, H, S, R, 1000.0)
    nis_ref, dx_ref, P1_ref = ref_correct(P, nu, H, S, R, 1000.0)
    assert applied and abs(nis - nis_ref) < 1e-12 * nis_ref
    assert rel_err(dx, dx_ref) < 1e-12 and rel_err(P1, P1_ref) < 1e-12
    nis, applied, dx, P1 = k.correct(P, nu, H, S, R, 0.5 * nis_ref)  # gated
    assert not applied and abs(nis - nis_ref) < 1e-12 * nis_ref and np.array_equal(P1, P)


def test_attitude_update_equals_the_numpy_implementation():
    """MagMekf.update_attitude end to end: state after the compiled correction vs the
    reference correction applied by hand."""
    rng = np.random.default_rng(7)
    f = random_filter(rng, FINE)
    s = f.state
    q0, w0, tb0, dm0, P0 = (s.q_eci_body.copy(), s.w_body_radps.copy(),
                            s.torque_bias_Nm.copy(), s.dipole_error_Am2.copy(), s.P.copy())
    q_meas = q_mul(q0, q_from_rotvec(rng.normal(scale=1e-3, size=3)))
    R = np.diag([1e-8, 1e-8, 5e-8])
    nu = f.update_attitude(10.0, q_meas, R)
    H = np.zeros((3, 12))
    H[:, :3] = np.eye(3)
    _, dx, P_ref = ref_correct(P0, nu, H, P0[:3, :3] + R, R, 1000.0)
    assert rel_err(s.q_eci_body, q_normalize(q_mul(q0, q_from_rotvec(dx[:3])))) < 1e-14
    assert rel_err(s.w_body_radps, w0 + dx[3:6]) < 1e-12
    assert rel_err(s.torque_bias_Nm, tb0 + dx[6:9]) < 1e-12
    assert rel_err(s.dipole_error_Am2, dm0 + dx[9:12]) < 1e-12
    assert rel_err(s.P, P_ref) < 1e-12


def test_quaternion_helpers_equal_bench_astro():
    """The kernels' compiled quaternion helpers against `bench.astro.quaternion`, including
    the small-angle branches and a negative scalar part."""
    rng = np.random.default_rng(9)
    for scale in (1.0, 1e-3, 1e-10):
        for _ in range(20):
            a, b = q_normalize(rng.normal(size=4)), q_normalize(rng.normal(size=4))
            v = rng.normal(size=3) * scale
            assert np.array_equal(k._mul(a, b), q_mul(a, b))
            assert np.array_equal(k._rotate(a, v), q_rotate(a, v))
            assert np.array_equal(k._cross(v, b[1:]), cross3(v, b[1:]))
            assert np.array_equal(k._from_rotvec(v), q_from_rotvec(v))
            q_small = q_from_rotvec(v) * (1.0 if rng.random() < 0.5 else -1.0)
            assert np.array_equal(k._to_rotvec(q_small), q_to_rotvec(q_small))
            assert np.array_equal(k._to_rotvec(a), q_to_rotvec(a))


def test_gated_attitude_update_leaves_the_state():
    """An outlier beyond the gate: counted, state unchanged, innovation recorded."""
    rng = np.random.default_rng(8)
    f = random_filter(rng, FINE)
    s = f.state
    q0, P0 = s.q_eci_body.copy(), s.P.copy()
    q_meas = q_mul(q0, q_from_rotvec(np.array([1.5, 0.0, 0.0])))  # 86 deg off
    nu = f.update_attitude(10.0, q_meas, np.diag([1e-8, 1e-8, 5e-8]))
    assert s.n_rejected == 1 and np.array_equal(s.q_eci_body, q0) and np.array_equal(s.P, P0)
    assert np.allclose(nu, [1.5, 0.0, 0.0], rtol=1e-12) and s.nis > FINE.gate_nis


@pytest.mark.parametrize("normalize, bias", [(True, False), (False, False), (False, True)])
def test_mag_innovation_equals_the_numpy_measurement_model_bit_for_bit(normalize, bias):
    """`mag_innovation` against the numpy model it replaced in `MagMekf.update_mag`
    (`predicted_field_body`, `measurement_jacobian`, ``S = H P Hᵀ + r I``, plus the
    linearisation noise, itself held to its numpy definition in tests/test_mag_mekf.py), and
    `reset_attitude` against ``q_normalize(q_mul(q, q_from_rotvec(δθ)))``: the same doubles."""
    from bench.fsw.estimation.mag_mekf import (
        linearization_noise,
        measurement_jacobian,
        predicted_field_body,
    )
    rng = np.random.default_rng(12)
    n = 9 if bias else 6
    sigma = 1.2e-7
    for _ in range(300):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        b_model, b_meas = rng.normal(size=(2, 3)) * 3e-5
        A = rng.normal(size=(n, n))
        P = A @ A.T * 1e-3
        beta = rng.normal(size=3) * 1e-7
        nu, H, S, r, ok = k.mag_innovation(q, b_meas, b_model, P, sigma, normalize,
                                           6 if bias else -1, beta, False, 2.0)
        S_lin = k.mag_innovation(q, b_meas, b_model, P, sigma, normalize, 6 if bias else -1,
                                 beta, True, 2.0)[2]
        b_pred = predicted_field_body(q, b_model)
        if normalize:
            n_meas = math.sqrt(float(b_meas @ b_meas))
            z, h_ref = b_meas / n_meas, b_pred / math.sqrt(float(b_pred @ b_pred))
            r_ref = (sigma / n_meas) ** 2
        else:
            z, h_ref, r_ref = b_meas, b_pred, sigma ** 2
        H_ref = measurement_jacobian(h_ref, n)
        if bias:
            H_ref[:, 6:9] = np.eye(3)
            nu_ref = z - (h_ref + beta)
        else:
            nu_ref = z - h_ref
        assert ok and r == r_ref
        S_ref = H_ref @ P @ H_ref.T + r_ref * np.eye(3)
        for got, want in ((nu, nu_ref), (H, H_ref), (S, S_ref),
                          (S_lin, S_ref + linearization_noise(h_ref, P[0:3, 0:3]))):
            assert np.array_equal(got, want)
        d = rng.normal(size=3) * 1e-3
        assert np.array_equal(k.reset_attitude(q, d), q_normalize(q_mul(q, q_from_rotvec(d))))


@pytest.mark.parametrize("normalize", [False, True])
def test_mag_update_is_its_parts_in_order(normalize):
    """`mag_update` (one call per magnetometer update) against the three kernels it chains,
    each held to the numpy code above: `mag_innovation`, `correct` with R = r I, and the reset
    of q (`reset_attitude`) and ω, bit for bit; gated updates leave the state unchanged and a
    zero field reports not ok."""
    rng = np.random.default_rng(21)
    gated = 0
    zero = np.zeros(3)
    for _ in range(300):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        w = rng.normal(size=3) * 1e-3
        b_model, b_meas = rng.normal(size=(2, 3)) * 3e-5
        A = rng.normal(size=(9, 9))
        P = A @ A.T * 10.0 ** rng.uniform(-6, -2)
        beta = rng.normal(size=3) * 1e-7
        gate = float(rng.choice([1e-9, 1e9]))
        nu, H, S, r, _ = k.mag_innovation(q, b_meas, b_model, P, 1.2e-7, normalize, 6, beta,
                                          True, 2.0)
        nis, applied, dx, P1 = k.correct(P, nu, H, S, r * np.eye(3), gate)
        got = k.mag_update(q, w, P, b_meas, b_model, 1.2e-7, normalize, 6, beta, True, gate,
                           2.0, (zero, zero, beta), (-1, -1, 6))
        assert got[0] and np.array_equal(got[1], nu) and np.array_equal(got[2], S)
        assert got[3] == nis and got[4] == applied and np.array_equal(got[5], dx)
        q1, w1 = (k.reset_attitude(q, dx[0:3]), w + dx[3:6]) if applied else (q, w)
        assert np.array_equal(got[6], q1) and np.array_equal(got[7], w1)
        assert np.array_equal(got[8], P1)
        assert got[9][0] is zero and got[9][1] is zero  # not estimated: left as they are
        assert np.array_equal(got[9][2], beta + dx[6:9] if applied else beta)
        gated += not applied
    assert 0 < gated < 300
    assert not k.mag_update(q, w, P, np.zeros(3), b_model, 1.2e-7, True, -1, beta, False, 5.0,
                            2.0, (zero, zero, zero), (-1, -1, -1))[0]
