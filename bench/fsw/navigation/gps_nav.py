"""Onboard orbit determination from GPS: an extended Kalman filter on [r, v].

The onboard inertial frame is the flight software's own: ECEF fixes are rotated with its
onboard Earth model (`frame`: the paper's GMST-only rotation, Eqs 41-43 corrected, or
IAU 2006/2000A precession-nutation, evaluated in full once a minute and turned at the Earth
rotation angle's rate in between: `IAU_HOLD_S`). Between fixes the state is propagated with
two-body + J2 (paper Eq. 40 corrected, Vallado Eq. 8-30) by RK4; the covariance with the
linearised two-body dynamics F = [[0, I], [G, 0]], G = mu/r^3 (3 r_hat r_hat^T - I), plus
white acceleration process noise. A fix updates the full state (position and velocity).
"""

import math
from dataclasses import dataclass

import numpy as np

from bench.astro import compiled, numpy_lapack
from bench.astro.constants import J2_EARTH, MU_EARTH_M3PS2, R_EARTH_M, W_EARTH_ERA_RADPS
from bench.astro.frames import (
    R_ecef_eci,
    R_ecef_eci_gmst_after,
    from_rotating,
    to_rotating,
    w_ecef_eci_gmst_radps,
    w_ecef_eci_radps,
)
from bench.astro.time import Epoch
from bench.jit import njit

# The "iau2006" Earth model (ERFA c2t06a: ~50 µs when hot, ~200 µs in the loop, where its
# nutation series falls out of the caches between fixes) in full at whole multiples of this,
# and in between R(t) = R3(ω_ERA (t − t_k)) R(t_k), its rotation about the pole at the Earth
# rotation angle's rate: precession-nutation turns it by < 4e-10 rad in a minute
# (tests/test_gps_nav.py), 3 mm at the orbit's radius. The truth's environment stage and the
# onboard field model do the same. The GMST model, a polynomial, is evaluated at each instant.
IAU_HOLD_S = 60.0


@dataclass(frozen=True)
class GpsNavConfig:
    sigma_pos_m: float = 3.577  # per axis: GPS-12-V1 10 m 95 % of 3-D error / 2.7955
    sigma_vel_mps: float = 0.01073  # 0.03 m/s 95 % / 2.7955
    accel_noise_mps2: float = 1e-5  # unmodelled drag, SRP, higher harmonics (~1e-5 m/s^2)
    max_step_s: float = 10.0
    frame: str = "gmst"  # onboard Earth model: "gmst" (paper) or "iau2006"

    def __post_init__(self):
        if self.frame not in ("gmst", "iau2006"):
            raise ValueError(f"frame must be 'gmst' or 'iau2006', got {self.frame!r}")


@njit(cache=True)
def _accel(r: np.ndarray) -> np.ndarray:
    """Two-body + J2 acceleration (Vallado Eq. 8-30), m/s²."""
    rn2 = r @ r
    rn = np.sqrt(rn2)
    z2 = r[2] * r[2] / rn2
    k = -1.5 * J2_EARTH * MU_EARTH_M3PS2 * R_EARTH_M**2 / rn**5
    return -MU_EARTH_M3PS2 * r / rn**3 + k * r * np.array([1 - 5 * z2, 1 - 5 * z2, 3 - 5 * z2])


@njit(cache=True)
def _rk4(r, v, dt):
    k1r, k1v = v, _accel(r)
    k2r, k2v = v + 0.5 * dt * k1v, _accel(r + 0.5 * dt * k1r)
    k3r, k3v = v + 0.5 * dt * k2v, _accel(r + 0.5 * dt * k2r)
    k4r, k4v = v + dt * k3v, _accel(r + dt * k3r)
    return (r + dt / 6 * (k1r + 2 * k2r + 2 * k3r + k4r),
            v + dt / 6 * (k1v + 2 * k2v + 2 * k3v + k4v))


@njit(cache=True)
def _propagate_state(r, v, dt_s, max_step_s):
    """RK4 of the state alone in n = ceil(|dt|/max_step) equal steps (its own kernel: without
    the covariance's products it loads in a fraction of `_propagate`'s time)."""
    n = max(1, int(np.ceil(abs(dt_s) / max_step_s)))
    h = dt_s / n
    for _ in range(n):
        r, v = _rk4(r, v, h)
    return r, v


@njit(cache=True)
def _propagate(r, v, P, dt_s, max_step_s, accel_noise_mps2):
    """RK4 of the state as `_propagate_state` and, at each step, ``P ← Φ P Φᵀ + Q``,
    ``Φ = I + F h + F² h²/2`` with F = [[0, I], [G, 0]] at the step's start,
    G = μ/r³ (3 r̂ r̂ᵀ − I), and Q the white-acceleration noise
    q [[|h|³/3 I, h²/2 I], [h²/2 I, |h| I]]."""
    n = max(1, int(np.ceil(abs(dt_s) / max_step_s)))
    h = dt_s / n
    q = accel_noise_mps2**2
    I3 = np.eye(3)
    a = abs(h)
    Q = np.zeros((6, 6))
    Q[:3, :3] = q * (a**3 / 3 * I3)
    Q[:3, 3:] = Q[3:, :3] = q * (a**2 / 2 * I3)
    Q[3:, 3:] = q * (a * I3)
    for _ in range(n):
        rn = np.linalg.norm(r)
        u = r / rn
        G = MU_EARTH_M3PS2 / rn**3 * (3 * np.outer(u, u) - I3)
        F = np.zeros((6, 6))
        F[:3, 3:] = I3
        F[3:, :3] = G
        Phi = np.eye(6) + F * h + F @ F * (h * h / 2)
        r, v = _rk4(r, v, h)
        P = Phi @ P @ np.ascontiguousarray(Phi.T) + Q
    return r, v, P


def propagate_state(r, v, P, dt_s, config: GpsNavConfig):
    """Propagate state and covariance by dt_s (either sign) in steps of <= max_step_s; with
    P None the state only (compiled: `_propagate`, `_propagate_state`)."""
    r, v = np.asarray(r, dtype=float), np.asarray(v, dtype=float)
    if P is None:
        return (*_propagate_state(r, v, float(dt_s), config.max_step_s), None)
    return _propagate(r, v, np.asarray(P, dtype=float), float(dt_s), config.max_step_s,
                      config.accel_noise_mps2)


@njit(cache=True)
def _predict(R_earth, w_earth, r_ecef, v_ecef, r, v, P, R, dt_s, max_step_s, accel_noise_mps2):
    """The fix in ECI (`from_rotating` with the onboard Earth model), the state and P
    propagated to it (`propagate_state`) and S = P + R, in one compiled call."""
    z_r, z_v = compiled.from_rotating(R_earth, w_earth, r_ecef, v_ecef)
    r, v, P = _propagate(r, v, P, dt_s, max_step_s, accel_noise_mps2)
    return z_r, z_v, r, v, P, P + R


@njit(cache=True)
def _fuse(r, v, P, S_inv, z_r, z_v, R):
    """The fix's update of the full state, ``K = P S⁻¹`` with ``S⁻¹ = (P + R)⁻¹`` handed in
    (numpy's LAPACK inverse), ``x ← x + K (z − x)``, Joseph form ``P ← (I − K) P (I − K)ᵀ
    + K R Kᵀ``. Compiled: the products are the same BLAS calls numpy makes and the sums the
    same IEEE operations, so it equals the numpy expressions bit for bit
    (tests/test_gps_nav.py)."""
    K = P @ S_inv
    x = np.concatenate((r, v))
    x = x + K @ (np.concatenate((z_r, z_v)) - x)
    I_K = np.eye(6) - K
    return x, I_K @ P @ I_K.T + K @ R @ K.T


@njit(cache=True)
def _predict_and_fuse(R_earth, w_earth, r_ecef, v_ecef, r, v, P, R, dt_s, max_step_s,
                      accel_noise_mps2):
    """`_predict`, numpy's inverse of S (`numpy_lapack.inv`) and `_fuse` in one compiled call:
    (x, P, info), info > 0 for a singular S. Only when `numpy_lapack.AVAILABLE`."""
    z_r, z_v, r, v, P, S = _predict(R_earth, w_earth, r_ecef, v_ecef, r, v, P, R, dt_s,
                                    max_step_s, accel_noise_mps2)
    S_inv, info = numpy_lapack.inv(S)
    x, P = _fuse(r, v, P, S_inv, z_r, z_v, R)
    return x, P, info


class GpsNavigator:
    """Filtered onboard orbit: `update(fix)` on each GPS fix, `state_at(t)` anywhere."""

    def __init__(self, config: GpsNavConfig, epoch: Epoch):
        self.config = config
        self.epoch = epoch
        self.t_s: float | None = None  # time of the filter state
        self.r_eci_m = np.zeros(3)
        self.v_eci_mps = np.zeros(3)
        self.P = np.eye(6)
        self._R = np.diag([config.sigma_pos_m**2] * 3 + [config.sigma_vel_mps**2] * 3)
        self._cache: dict[float, tuple[np.ndarray, np.ndarray]] = {}  # state_at since the fix
        self._earth_cache: dict[float, tuple[np.ndarray, np.ndarray]] = {}
        self._iau_full: tuple[int, np.ndarray] | None = None  # (k, c2t06a at k IAU_HOLD_S)

    @property
    def initialised(self) -> bool:
        return self.t_s is not None

    def _earth(self, t_s: float) -> tuple[np.ndarray, np.ndarray]:
        """The onboard Earth model at t_s: (R_ecef_eci, Earth rate in ECEF), the paper's
        GMST rotation (`frames.R_ecef_eci_gmst_after`) or IAU 2006/2000A (`_iau2006`). Kept for
        the last few instants: a cycle asks for the same whole seconds several times (its
        fix, the fine filter's grid before and after the update)."""
        hit = self._earth_cache.get(t_s)
        if hit is None:
            if len(self._earth_cache) > 4:
                self._earth_cache.clear()
            hit = self._earth_cache[t_s] = \
                (R_ecef_eci_gmst_after(self.epoch, t_s), w_ecef_eci_gmst_radps) \
                if self.config.frame == "gmst" else (self._iau2006(t_s), w_ecef_eci_radps)
        return hit

    def _iau2006(self, t_s: float) -> np.ndarray:
        """`frames.R_ecef_eci` at t_k, the last whole multiple of IAU_HOLD_S, turned to t_s
        at the Earth rotation angle's rate: R3(ω_ERA (t_s − t_k)) R(t_k)."""
        k = math.floor(t_s / IAU_HOLD_S)
        if self._iau_full is None or self._iau_full[0] != k:
            self._iau_full = (k, R_ecef_eci(self.epoch.plus_seconds(k * IAU_HOLD_S)))
        return compiled.R3_turned(W_EARTH_ERA_RADPS * (t_s - k * IAU_HOLD_S), self._iau_full[1])

    def _to_eci(self, t_s, r_ecef, v_ecef):
        return from_rotating(*self._earth(t_s), r_ecef, v_ecef)

    def to_ecef(self, t_s, r_eci, v_eci):
        """The onboard ECI state at t_s in ECEF with the onboard Earth model."""
        return to_rotating(*self._earth(t_s), r_eci, v_eci)

    def update(self, t_s: float, r_ecef_m, v_ecef_mps) -> None:
        """Fuse a fix time-tagged t_s (onboard seconds since the epoch)."""
        r_ecef, v_ecef = np.asarray(r_ecef_m, float), np.asarray(v_ecef_mps, float)
        c, R = self.config, self._R
        if not self.initialised:
            z_r, z_v = self._to_eci(t_s, r_ecef, v_ecef)
            self.t_s, self.r_eci_m, self.v_eci_mps, self.P = t_s, z_r, z_v, R.copy()
            self._cache = {}
            return
        args = (*self._earth(t_s), r_ecef, v_ecef, self.r_eci_m, self.v_eci_mps, self.P, R,
                float(t_s - self.t_s), c.max_step_s, c.accel_noise_mps2)
        if numpy_lapack.AVAILABLE:
            x, P, info = _predict_and_fuse(*args)
            if info > 0:
                raise np.linalg.LinAlgError("Singular matrix")
        else:  # numpy without its bundled OpenBLAS: the same steps, numpy's inverse between
            z_r, z_v, r, v, P, S = _predict(*args)
            x, P = _fuse(r, v, P, np.linalg.inv(S), z_r, z_v, R)
        self.P = P
        self.t_s, self.r_eci_m, self.v_eci_mps = t_s, x[:3], x[3:]
        self._cache = {}

    def state_at(self, t_s: float) -> tuple[np.ndarray, np.ndarray]:
        """Onboard ECI position and velocity at t_s (propagated from the last fix)."""
        r, v = self._state(t_s)
        return r.copy(), v.copy()

    def ecef_state_at(self, t_s: float) -> tuple[np.ndarray, np.ndarray]:
        """``to_ecef(t_s, *state_at(t_s))``: the onboard state at t_s in ECEF."""
        return compiled.to_rotating(*self._earth(t_s), *self._state(t_s))

    def _state(self, t_s: float) -> tuple[np.ndarray, np.ndarray]:
        """`state_at` without the copies (the cached arrays: not to be changed)."""
        if not self.initialised:
            raise RuntimeError("no GPS fix yet")
        hit = self._cache.get(t_s)
        if hit is None:
            r, v, _ = propagate_state(self.r_eci_m, self.v_eci_mps, None, t_s - self.t_s,
                                      self.config)
            hit = self.keep_state(t_s, r, v)
        return hit

    def state_kernel_args(self, t_s: float) -> tuple | None:
        """For a compiled caller of `_propagate_state` and `compiled.to_rotating` (the fine
        ADCS's grid, `fine._grid_point`): (r, v, dt, max step, R_ecef_eci, Earth rate) at
        t_s, the same arguments `state_at` and `ecef_state_at` give them; None when t_s's
        state is kept already. The caller hands the state back with `keep_state`."""
        if not self.initialised:
            raise RuntimeError("no GPS fix yet")
        if t_s in self._cache:
            return None
        return (self.r_eci_m, self.v_eci_mps, float(t_s - self.t_s), self.config.max_step_s,
                *self._earth(t_s))

    def keep_state(self, t_s: float, r_eci_m: np.ndarray, v_eci_mps: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray]:
        """Keep the state at t_s as `state_at`'s (`_state`'s own, or one computed from
        `state_kernel_args`); returns the kept pair."""
        if len(self._cache) > 8:  # the flight software asks for a few instants a cycle
            self._cache.clear()
        hit = self._cache[t_s] = (r_eci_m, v_eci_mps)
        return hit
