"""The periodic LQR hold law (bench/fsw/control/periodic_lqr.py) against independent
references: scipy's algebraic Riccati solver for a constant field, and Floquet theory (the
monodromy matrix of the closed loop over one orbit) for the periodic field."""

import math

import numpy as np
from scipy.linalg import expm, solve_continuous_are

from bench.fsw.control.gains import linear_model
from bench.fsw.control.periodic_lqr import periodic_lqr_gains
from bench.fsw.estimation.mekf_kernels import skew

J = np.diag([3.78, 3.80, 1.21])  # paper Table XVII
N = 2.0 * math.pi / 5677.0  # 500 km
DUTY = 0.6


def _dipole_field_lvlh(t_s: np.ndarray, inclination_rad: float = math.radians(51.6),
                       b0_T: float = 2.0e-5) -> np.ndarray:
    """An aligned dipole seen along a circular orbit (Wertz, Spacecraft Attitude Determination
    and Control, 1978, section 5.1: along-track, normal and radial components
    cos(nt) sin i, cos i, 2 sin(nt) sin i), periodic with the orbit."""
    u = N * t_s
    si, ci = math.sin(inclination_rad), math.cos(inclination_rad)
    return b0_T * np.column_stack((np.cos(u) * si, np.full_like(u, ci), 2.0 * np.sin(u) * si))


def test_constant_field_gain_is_the_algebraic_riccati_solution():
    """With a constant field the backward Riccati solution converges to the ARE's stabilising
    solution (scipy.linalg.solve_continuous_are, an independent Schur-method solver). The
    constant field leaves a slow closed-loop mode (3,600 s), so the horizon is 12 orbits."""
    b = np.array([1.0, 1.0, 1.0]) * 2e-5 / math.sqrt(3.0)
    step = 10.0
    K = periodic_lqr_gains(J, N, np.tile(b, (12 * 568, 1)), step, DUTY, bandwidth_n=4.0,
                           rate_weight=0.5)
    A, Bt = linear_model(J, N)
    Bm = Bt @ (-skew(b)) * DUTY
    j_max, wc = 3.80, 4.0 * N
    b_rms = float(np.linalg.norm(b))
    Q = np.diag([(j_max * wc * wc / b_rms) ** 2] * 3 + [0.5 * (j_max * wc / b_rms) ** 2] * 3)
    P = solve_continuous_are(A, Bm, Q, np.eye(3))
    K_are = Bm.T @ P
    np.testing.assert_allclose(K[0], K_are, rtol=1e-9, atol=1e-9 * np.abs(K_are).max())


def _monodromy(K: np.ndarray, b: np.ndarray, step: float) -> np.ndarray:
    A, Bt = linear_model(J, N)
    Phi = np.eye(6)
    for Kk, bk in zip(K, b, strict=True):  # control held over each step (zero-order hold)
        Bm = Bt @ (-skew(bk)) * DUTY
        Phi = expm((A - Bm @ Kk) * step) @ Phi
    return Phi


def test_periodic_gain_stabilises_the_periodic_loop():
    """Floquet: the closed loop x' = (A - B_m(t) K(t)) x over one orbit has every
    characteristic multiplier inside the unit circle, while the open loop's (K = 0, the
    undamped gravity-gradient librations) sit on it."""
    step = 10.0
    samples = int(round(2.0 * math.pi / N / step))
    t = np.arange(2 * samples) * step
    b = _dipole_field_lvlh(t)
    K = periodic_lqr_gains(J, N, b, step, DUTY, bandwidth_n=4.0)
    rho_closed = max(abs(np.linalg.eigvals(_monodromy(K[:samples], b[:samples], step))))
    rho_open = max(abs(np.linalg.eigvals(_monodromy(0.0 * K[:samples], b[:samples], step))))
    assert rho_closed < 0.1, rho_closed
    assert abs(rho_open - 1.0) < 1e-6, rho_open


def test_rejects_bad_inputs():
    b = np.ones((10, 3)) * 1e-5
    for kwargs in ({"step_s": 0.0, "duty": 0.6}, {"step_s": 10.0, "duty": 0.0},
                   {"step_s": 10.0, "duty": 0.6, "bandwidth_n": -1.0}):
        try:
            periodic_lqr_gains(J, N, b, **kwargs)
        except ValueError:
            continue
        raise AssertionError(f"accepted {kwargs}")
