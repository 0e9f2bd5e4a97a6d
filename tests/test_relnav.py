"""Relative navigation: the Clohessy–Wiltshire transition matrix and the line-of-sight EKF.

References: the CW equations of motion integrated numerically (scipy DOP853), which checks
the closed form and its permutation into the bench's LVLH axes; the full nonlinear two-body
motion of two satellites (DOP853), of which CW is the linearisation (Vallado §6.8: the error
grows as ρ²/r); and the EKF on noise-free and noisy lines of sight generated from the
nonlinear truth.
"""

import math

import numpy as np
from scipy.integrate import solve_ivp

from bench.astro.constants import MU_EARTH_M3PS2
from bench.astro.frames import R_eci_lvlh
from bench.fsw.navigation.relnav import RelativeNavigator, RelNavConfig, cw_stm_lvlh

R0 = 6878137.0
N = math.sqrt(MU_EARTH_M3PS2 / R0 ** 3)


def _cw_rhs(t, x):
    """CW in the bench's LVLH (x along-track, y -orbit normal, z nadir)."""
    r, v = x[:3], x[3:]
    return np.concatenate([v, [2 * N * v[2], -N * N * r[1], 3 * N * N * r[2] - 2 * N * v[0]]])


def test_stm_matches_integrated_cw_equations():
    x0 = np.array([30.0, -20.0, 40.0, 0.02, 0.01, -0.03])
    for dt in (10.0, 1000.0, 5600.0):
        sol = solve_ivp(_cw_rhs, (0, dt), x0, method="DOP853", rtol=1e-12, atol=1e-12)
        assert np.allclose(cw_stm_lvlh(N, dt) @ x0, sol.y[:, -1], rtol=1e-8, atol=1e-7)


def _two_body(t, x):
    out = np.empty(12)
    for k in (0, 6):
        r = x[k:k + 3]
        out[k:k + 3] = x[k + 3:k + 6]
        out[k + 3:k + 6] = -MU_EARTH_M3PS2 * r / np.linalg.norm(r) ** 3
    return out


def _truth(x0_lvlh, t_end, n_out):
    """Chief on a circular orbit, deputy at x0 (LVLH, rotating-frame velocity); returns the
    times and the deputy's LVLH position from the nonlinear motion."""
    inc = math.radians(51.6)
    r_c = np.array([R0, 0.0, 0.0])
    v_c = math.sqrt(MU_EARTH_M3PS2 / R0) * np.array([0.0, math.cos(inc), math.sin(inc)])
    R = R_eci_lvlh(r_c, v_c)
    w = np.cross(r_c, v_c) / (R0 * R0)
    dr = R @ x0_lvlh[:3]
    dv = R @ x0_lvlh[3:] + np.cross(w, dr)
    t = np.linspace(0.0, t_end, n_out)
    sol = solve_ivp(_two_body, (0, t_end), np.concatenate([r_c, v_c, r_c + dr, v_c + dv]),
                    t_eval=t, method="DOP853", rtol=1e-13, atol=1e-9)
    rho = []
    for k in range(len(t)):
        rc, vc, rd = sol.y[0:3, k], sol.y[3:6, k], sol.y[6:9, k]
        rho.append(R_eci_lvlh(rc, vc).T @ (rd - rc))
    return t, np.array(rho)


def natural_ellipse(a_m: float, cross_m: float) -> np.ndarray:
    """CW initial state of a drift-free circumnavigation: radial amplitude a (2a along-track,
    ẏ_H = -2n x_H, i.e. ẋ = 2n z in LVLH) and a cross-track oscillation in phase with the
    radial one."""
    return np.array([0.0, -cross_m, -a_m, -2 * N * a_m, 0.0, 0.0])


def test_cw_follows_the_nonlinear_relative_motion_at_100_m():
    x0 = natural_ellipse(40.0, 120.0)
    t, rho = _truth(x0, 5700.0, 58)
    cw = np.array([(cw_stm_lvlh(N, tk) @ x0)[:3] for tk in t])
    # nonlinearity ~ 3 rho^2 / r per radian of orbit: 3 * 130^2 / 6.9e6 * 2 pi ~ 0.05 m
    assert np.max(np.linalg.norm(cw - rho, axis=1)) < 0.2
    rng = np.linalg.norm(rho, axis=1)  # the ellipse keeps 2a..sqrt(a^2+4a^2+...) range
    assert 70.0 < rng.min() and rng.max() < 130.0


def _run_filter(x_true0, x_est0, sigma_pos, sigma_vel, noise_rad, seed, gap=(1e9, 1e9)):
    """Updates at 1 Hz over one orbit except in `gap` (the imager blinded): direction error
    of the estimate after each second."""
    rng = np.random.default_rng(seed)
    t, rho = _truth(x_true0, 5700.0, 5701)
    p = np.array([0.0, 0.0, 0.37])  # imager lever arm, LVLH (nadir hold)
    nav = RelativeNavigator(RelNavConfig(los_sigma_rad=max(noise_rad, 1e-6)), 0.0,
                            x_est0[:3], x_est0[3:], sigma_pos, sigma_vel)
    los_err, nis = [], []
    for k in range(1, len(t)):
        d = rho[k] - p
        u = d / np.linalg.norm(d)
        if noise_rad:
            u = u + noise_rad * rng.standard_normal(3)
            u /= np.linalg.norm(u)
        if gap[0] <= t[k] < gap[1]:
            nav.propagate(t[k], N)
        else:
            nav.update_los(t[k], u, p, N)
            nis.append(nav.nis)
        e = nav.rho_lvlh_m
        los_err.append(math.acos(min(1.0, np.dot(e, rho[k]) / np.linalg.norm(e)
                                     / np.linalg.norm(rho[k]))))
    return np.array(los_err), np.array(nis), nav, rho


def test_los_converges_and_carries_through_a_blind_gap_noise_free():
    """From the deployment knowledge (5 m, 5 mm/s errors) the direction converges; after an
    orbit's first 3,000 s of updates a 10 min blind gap is bridged by the CW propagation of
    the learnt relative velocity (without the filter the deployment errors grow to degrees)."""
    x_true = natural_ellipse(40.0, 120.0)
    x_est = x_true + np.array([4.0, -3.0, 5.0, 3e-3, -2e-3, 2e-3])  # deployment errors
    t, rho = _truth(x_true, 5700.0, 5701)
    open_loop = np.array([(cw_stm_lvlh(N, tk) @ x_est)[:3] for tk in t])
    cos = np.sum(open_loop * rho, axis=1) / np.linalg.norm(open_loop, axis=1) / \
        np.linalg.norm(rho, axis=1)
    assert math.degrees(np.max(np.arccos(np.minimum(1, cos[3000:3600])))) > 2.0
    los_err, _, _, _ = _run_filter(x_true, x_est, 5.0, 5e-3, 0.0, 0, gap=(3000.0, 3600.0))
    assert math.degrees(np.max(los_err[3000:3600])) < 0.3


def test_los_filter_is_consistent_with_imager_noise():
    """0.05 deg per axis: the direction error settles at the noise level and the 2-dof NIS
    averages ~2 (chi-square mean)."""
    x_true = natural_ellipse(40.0, 120.0)
    x_est = x_true + np.array([4.0, -3.0, 5.0, 3e-3, -2e-3, 2e-3])
    los_err, nis, nav, _ = _run_filter(x_true, x_est, 5.0, 5e-3, math.radians(0.05), 1)
    assert math.degrees(np.percentile(los_err[600:], 95)) < 0.1
    assert 1.0 < float(np.mean(nis[600:])) < 3.5
    assert nav.n_rejected < 20
