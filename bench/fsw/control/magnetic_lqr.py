"""Asymptotic LQR gains for rod-only LVLH pointing (Psiaki, "Magnetic torquer attitude control
via asymptotic periodic linear quadratic regulation", JGCD 24(2), 2001).

The rods realise only the part of a torque command u perpendicular to the field: with
``m = b × u/|b|²`` (`rods.dipole_for_torque`, "projection") the torque is ``Π(t) u``,
``Π = I − b̂ b̂ᵀ``, periodic with the orbit. Psiaki's asymptotic design replaces the periodic
input matrix by its orbit average: the linearised attitude dynamics about LVLH
(`gains.linear_model`, state x = [angles, rates relative to LVLH]) with input
``B_τ ⟨Π⟩`` give an algebraic Riccati equation whose solution P yields the constant gain
``K = R⁻¹ B_τᵀ P`` on the torque command u = −K x (then projected, which is the optimal
periodic input to first order for slowly varying Π; Psiaki's proof of stability for slow
enough gains). K is a full 3×6 matrix: it includes the roll–yaw coupling of the orbital
gyroscopic term and the axis-dependent authority ⟨Π⟩.

⟨Π⟩ comes from the onboard field model along one orbit of the onboard (GPS) orbit, in LVLH
axes (the body ≈ LVLH near the equilibrium).

Weights: Q = diag(q_θ I, q_ω I) with q_θ = (J_max ω_c²)² so that a double integrator of
inertia J_max with full authority would close at ω_c with ζ = √2/2 for q_ω = 0, and R = I
(N m)⁻²; ``yaw_rate_weight`` scales an extra rate weight on yaw (heavy yaw damping was what
the gain search of `magnetic_gains` found best).
"""


import numpy as np
from scipy.linalg import solve_continuous_are

from bench.astro.frames import R_eci_lvlh
from bench.fsw.control.gains import linear_model
from bench.fsw.navigation.gps_nav import GpsNavConfig, propagate_state


def averaged_projection_lvlh(b_eci_of, r0_eci_m, v0_eci_mps, t0_s: float, period_s: float,
                             n_samples: int = 180, nav_config: GpsNavConfig | None = None
                             ) -> np.ndarray:
    """⟨I − b̂ b̂ᵀ⟩ over one orbit in LVLH axes; ``b_eci_of(t, r)`` is the onboard model."""
    cfg = nav_config or GpsNavConfig()
    r, v = np.asarray(r0_eci_m, float), np.asarray(v0_eci_mps, float)
    dt = period_s / n_samples
    acc = np.zeros((3, 3))
    for k in range(n_samples):
        t = t0_s + k * dt
        b = R_eci_lvlh(r, v).T @ b_eci_of(t, r)
        bh = b / np.linalg.norm(b)
        acc += np.eye(3) - np.outer(bh, bh)
        r, v = propagate_state(r, v, None, dt, cfg)[:2]
    return acc / n_samples


def asymptotic_lqr_gain(inertia_kgm2, mean_motion_radps: float, pi_avg: np.ndarray,
                        bandwidth_n: float = 2.5, rate_weight: float = 0.0,
                        yaw_rate_weight: float = 0.0) -> np.ndarray:
    """K (3×6, N m per [rad, rad/s]) for u = −K [angles, rates relative to LVLH]."""
    J = np.asarray(inertia_kgm2, dtype=float)
    n = float(mean_motion_radps)
    A, B = linear_model(J, n)
    j_max = float(np.max(np.linalg.eigvalsh(J)))
    wc = bandwidth_n * n
    q_theta = (j_max * wc * wc) ** 2
    q_w = rate_weight * (j_max * wc) ** 2
    Q = np.diag([q_theta] * 3 + [q_w, q_w, q_w + yaw_rate_weight * (j_max * wc) ** 2])
    Bp = B @ np.asarray(pi_avg, dtype=float)
    P = solve_continuous_are(A, Bp, Q, np.eye(3))
    K = Bp.T @ P
    if not np.all(np.isfinite(K)):
        raise ValueError("LQR design failed")
    return K


def lqr_torque(K: np.ndarray, angle_vec: np.ndarray, rate_rel: np.ndarray) -> np.ndarray:
    return -K @ np.concatenate((angle_vec, rate_rel))


__all__ = ["averaged_projection_lvlh", "asymptotic_lqr_gain", "lqr_torque"]
