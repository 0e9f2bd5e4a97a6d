"""Onboard relative navigation of the CubeSat: an EKF on its position and velocity relative to
Prox-1 in the onboard LVLH frame, with Clohessy–Wiltshire dynamics and the imagers' line of
sight as measurement (ADC-4.3).

Frame: the bench's LVLH (x along-track, y −orbit normal, z nadir; `astro.frames.R_eci_lvlh`),
rotating; ρ̇ is the rate of change seen in that frame. In it the CW equations (Hill's frame
x_H = −z, y_H = x, z_H = −y; Vallado, *Fundamentals of Astrodynamics*, 4th ed., Eq. 6-15)
read ẍ = 2n ż, ÿ = −n² y, z̈ = 3n² z − 2n ẋ; the state transition matrix is Vallado's
closed form (Eq. 6-16) in Hill axes, permuted. Process noise: white acceleration
(differential J2, the nonlinear terms: < 1e-6 m/s² at 200 m).

Measurement: the unit vector u from the imager to the CubeSat, rotated to LVLH with the
onboard attitude; predicted û = (ρ − p)/|ρ − p| with p the imager's lever arm in LVLH. The
innovation is taken in the plane perpendicular to û (two angles, basis e1, e2):
z = [e1·u, e2·u], H = [e1; e2]/|ρ − p| on the position. Bearings alone do not observe the
range under linear CW motion (Woffinden & Geller, J. Guid. Control Dyn. 32(5), 2009): the
line of sight converges, the range keeps roughly its deployment uncertainty.

Initial state: what the spacecraft knows at deployment (the planned separation state and
its 1σ), never the true CubeSat state.
"""

import math
from dataclasses import dataclass

import numpy as np

from bench.astro.vector import cross3

# LVLH components -> Hill components (x_H = -z, y_H = x, z_H = -y)
_M = np.array([[0.0, 0.0, -1.0], [1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
_M6 = np.block([[_M, np.zeros((3, 3))], [np.zeros((3, 3)), _M]])


def cw_stm_lvlh(n_radps: float, dt_s: float) -> np.ndarray:
    """6×6 state transition of [ρ, ρ̇] (LVLH) over dt for mean motion n (Vallado Eq. 6-16)."""
    nt = n_radps * dt_s
    s, c = math.sin(nt), math.cos(nt)
    n = n_radps
    Phi = np.array([
        [4 - 3 * c, 0, 0, s / n, 2 * (1 - c) / n, 0],
        [6 * (s - nt), 1, 0, 2 * (c - 1) / n, (4 * s - 3 * nt) / n, 0],
        [0, 0, c, 0, 0, s / n],
        [3 * n * s, 0, 0, c, 2 * s, 0],
        [6 * n * (c - 1), 0, 0, -2 * s, 4 * c - 3, 0],
        [0, 0, -n * s, 0, 0, c],
    ])
    return _M6.T @ Phi @ _M6


@dataclass(frozen=True)
class RelNavConfig:
    los_sigma_rad: float = 0.05 * math.pi / 180.0  # imager centroiding, 1σ per axis
    accel_noise_mps2: float = 1e-6
    gate_nis: float = 25.0  # 2-dof innovation gate (chi2 99.9 % is 13.8)

    def __post_init__(self):
        if not (self.los_sigma_rad > 0 and self.accel_noise_mps2 >= 0 and self.gate_nis > 0):
            raise ValueError("relative navigation: sigmas and gate must be > 0")


class RelativeNavigator:
    """`propagate(t, n)`, `update_los(t, u_lvlh, p_imager_lvlh, n)`, `rho_at(t, n)`."""

    def __init__(self, config: RelNavConfig, t0_s: float, rho0_lvlh_m, rhodot0_lvlh_mps,
                 sigma_pos_m: float, sigma_vel_mps: float):
        self.c = config
        self.t_s = t0_s
        self.x = np.concatenate([np.asarray(rho0_lvlh_m, float),
                                 np.asarray(rhodot0_lvlh_mps, float)])
        self.P = np.diag([sigma_pos_m ** 2] * 3 + [sigma_vel_mps ** 2] * 3)
        self.nis = float("nan")
        self.n_rejected = 0

    @property
    def rho_lvlh_m(self) -> np.ndarray:
        return self.x[:3]

    def propagate(self, t_s: float, n_radps: float) -> None:
        dt = t_s - self.t_s
        if dt <= 0.0:
            return
        Phi = cw_stm_lvlh(n_radps, dt)
        q = self.c.accel_noise_mps2 ** 2
        Q = q * np.block([[dt ** 3 / 3 * np.eye(3), dt ** 2 / 2 * np.eye(3)],
                          [dt ** 2 / 2 * np.eye(3), dt * np.eye(3)]])
        self.x = Phi @ self.x
        self.P = Phi @ self.P @ Phi.T + Q
        self.t_s = t_s

    def rho_at(self, t_s: float, n_radps: float) -> np.ndarray:
        """Estimated relative position (LVLH) at t_s, propagated without process noise."""
        dt = t_s - self.t_s
        return self.x[:3] if dt == 0.0 else (cw_stm_lvlh(n_radps, dt) @ self.x)[:3]

    def update_los(self, t_s: float, u_lvlh: np.ndarray, p_imager_lvlh_m: np.ndarray,
                   n_radps: float, extra_sigma_rad: float = 0.0) -> bool:
        """Fuse one line of sight (unit, LVLH); False if the innovation gate rejected it."""
        self.propagate(t_s, n_radps)
        d = self.x[:3] - p_imager_lvlh_m
        rng = float(np.linalg.norm(d))
        u_hat = d / rng
        a = np.zeros(3)
        a[int(np.argmin(np.abs(u_hat)))] = 1.0
        e1 = cross3(u_hat, a)
        e1 /= np.linalg.norm(e1)
        e2 = cross3(u_hat, e1)
        E = np.vstack([e1, e2])
        z = E @ np.asarray(u_lvlh, float)
        H = np.hstack([E / rng, np.zeros((2, 3))])
        R = (self.c.los_sigma_rad ** 2 + extra_sigma_rad ** 2) * np.eye(2)
        S = H @ self.P @ H.T + R
        S_inv = np.linalg.inv(S)
        self.nis = float(z @ S_inv @ z)
        if self.nis > self.c.gate_nis:
            self.n_rejected += 1
            return False
        K = self.P @ H.T @ S_inv
        self.x = self.x + K @ z
        I_K = np.eye(6) - K @ H
        self.P = I_K @ self.P @ I_K.T + K @ R @ K.T
        return True
