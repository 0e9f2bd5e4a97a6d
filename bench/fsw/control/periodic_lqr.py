"""Periodic (time-varying) LQR on the rod dipole for holding LVLH (Wisniewski & Blanke,
"Fully magnetic attitude control for spacecraft subject to gravity gradient", Automatica
35, 1999; Lovera, De Marchi & Bittanti, "Periodic attitude control techniques for small
satellites with magnetic actuators", IEEE TCST 10(1), 2002).

About LVLH the rods give the torque ``m × b(t) = −[b(t)×] m`` with b(t) the field in LVLH
axes along the orbit, so the linearised attitude dynamics (`gains.linear_model`, Eqs 7-14,
state x = [angles, rates relative to LVLH]) with the dipole as input are

    x' = A x + B_m(t) m,   B_m(t) = B_τ (−[b(t)×]) d

(d the flight-rule-1 duty: the rods act for d of each cycle). The gain
``K(t) = R⁻¹ B_m(t)ᵀ P(t)`` comes from the Riccati differential equation

    −P' = Aᵀ P + P A − P B_m R⁻¹ B_mᵀ P + Q

integrated backwards (RK4) from P = 0 at the end of a horizon of two orbits; the first
orbit's gains are used (the backward solution converges to the periodic one well within an
orbit). Unlike the orbit-averaged design (`magnetic_lqr`), K(t) knows where the field will
be and puts the control in the directions the rods can act in at each time. Only a hold
law: linear about LVLH, it is flown once the PD law has acquired (`CoarseAdcs`,
`hold_law = "periodic_lqr"`).

Weights: Q = diag(q_θ I, q_ω I), R = I (A m²)⁻², with q_θ = (J_max ω_c² / B_rms)², so that
a 1 rad error is worth the dipole that would close a double integrator of inertia J_max at
ω_c = bandwidth_n · n with the orbit's RMS field, and q_ω = rate_weight · (J_max ω_c / B_rms)².
"""

import numpy as np

from bench.fsw.control.gains import linear_model
from bench.fsw.estimation.mekf_kernels import skew


def periodic_lqr_gains(inertia_kgm2, mean_motion_radps: float, b_lvlh_T: np.ndarray,
                       step_s: float, duty: float, bandwidth_n: float = 4.0,
                       rate_weight: float = 0.0) -> np.ndarray:
    """K(t_k) (N×3×6, A m² per [rad, rad/s]) at the samples t_k = k·step_s of ``b_lvlh_T``
    (N×3, the field in LVLH axes along the horizon); m = −K(t) x."""
    b = np.asarray(b_lvlh_T, dtype=float)
    if b.ndim != 2 or b.shape[1] != 3 or len(b) < 2:
        raise ValueError("b_lvlh_T must be N x 3 with N >= 2")
    if not (step_s > 0 and 0 < duty <= 1 and bandwidth_n > 0 and rate_weight >= 0):
        raise ValueError("need step_s > 0, 0 < duty <= 1, bandwidth_n > 0, rate_weight >= 0")
    J = np.asarray(inertia_kgm2, dtype=float)
    A, Bt = linear_model(J, mean_motion_radps)
    j_max = float(np.max(np.linalg.eigvalsh(J)))
    b_rms = float(np.sqrt(np.mean(np.sum(b * b, axis=1))))
    wc = bandwidth_n * mean_motion_radps
    q_theta = (j_max * wc * wc / b_rms) ** 2
    q_w = rate_weight * (j_max * wc / b_rms) ** 2
    Q = np.diag([q_theta] * 3 + [q_w] * 3)
    Bm = np.array([Bt @ (-skew(bk)) * duty for bk in b])

    def p_dot(P, B):
        PB = P @ B
        return -(A.T @ P + P @ A - PB @ PB.T + Q)

    h = float(step_s)
    P = np.zeros((6, 6))
    K = np.empty((len(b), 3, 6))
    K[-1] = Bm[-1].T @ P
    for k in range(len(b) - 2, -1, -1):  # backwards from t_{k+1} to t_k
        B1, B0 = Bm[k + 1], Bm[k]
        Bh = 0.5 * (B0 + B1)
        k1 = p_dot(P, B1)
        k2 = p_dot(P - 0.5 * h * k1, Bh)
        k3 = p_dot(P - 0.5 * h * k2, Bh)
        k4 = p_dot(P - h * k3, B0)
        P = P - h * (k1 + 2.0 * k2 + 2.0 * k3 + k4) / 6.0
        P = 0.5 * (P + P.T)
        K[k] = B0.T @ P
    if not np.all(np.isfinite(K)):
        raise ValueError("periodic LQR design failed (Riccati solution not finite)")
    return K


__all__ = ["periodic_lqr_gains"]
