"""The truth environment at the environment rate: Earth orientation, field, Sun, disturbances.

Evaluated at each environment instant t_k (period T = rates.environment_period_s):
- the truth GCRF->ITRS rotation (IAU 2006/2000A, ERFA c2t06a) is evaluated in full every
  `SLOW_PERIOD_S` and advanced in between by the Earth rotation angle rate about the ITRS
  pole, R(t) = R3(w (t - t_f)) R_f: precession-nutation moves the pole by < 1e-7 rad in 60 s;
- the truth field B_eci at t_k and at t_k + T (position predicted as r + v T + g T^2 / 2),
  linearly interpolated in between: the interpolation error along a LEO orbit at T = 1 s is
  ~0.1 nT (the field rotates at ~2n in the body of the orbit; see docs/performance.md);
- the Sun position (every `SLOW_PERIOD_S`: it moves 0.04 deg per minute as seen from the
  Earth) and the sunlit fraction at each instant (held over the period);
- the aerodynamic, solar-pressure and residual-dipole torques (held as body torques).
"""

import math
from dataclasses import dataclass

import numpy as np

from bench.astro import compiled, erfa_kernels
from bench.astro.constants import MU_EARTH_M3PS2, W_EARTH_ERA_RADPS
from bench.astro.frames import R_ecef_eci, ecef_to_geodetic, pole_eci
from bench.astro.time import Epoch
from bench.environment.atmosphere import ExponentialAtmosphereConfig
from bench.environment.disturbances import (
    DisturbanceConfig,
    DisturbanceTorques,
    _torques,
    box_facets,
    config_args,
    raise_for_status,
)
from bench.environment.eclipse import EclipseConfig, ShadowModel, sunlit_fraction
from bench.environment.sun import sun_eci_m
from bench.geomag.models import field_ecef_T, load_field_model
from bench.jit import njit
from bench.scenario.schema import Environment

SLOW_PERIOD_S = 60.0


def disturbance_config(env: Environment) -> DisturbanceConfig:
    return DisturbanceConfig(
        facets=box_facets(cp_offset_m=env.cp_offset_m, specular=env.specular,
                          diffuse=env.diffuse),
        cd=env.drag_coefficient,
        residual_dipole_body_Am2=env.residual_dipole_Am2,
        aero_on=env.aero, srp_on=env.srp, residual_dipole_on=env.residual_dipole,
        atmosphere=ExponentialAtmosphereConfig(density_scale=env.density_scale),
        eclipse=EclipseConfig(model=ShadowModel(env.eclipse_model)))


@dataclass
class EnvironmentSample:
    t_s: float
    R_ecef_eci: np.ndarray
    b_eci_T: np.ndarray  # at t_s
    b_next_eci_T: np.ndarray  # at t_s + period (predicted position)
    sun_eci_m: np.ndarray
    sunlit: float
    disturbances: DisturbanceTorques | None
    period_s: float  # to the next instant

    def R_ecef_eci_at(self, t_s: float) -> np.ndarray:
        """The truth GCRF->ITRS rotation at t_s, advanced from t_k by the Earth rotation angle."""
        return compiled.R3_turned(W_EARTH_ERA_RADPS * (t_s - self.t_s), self.R_ecef_eci)

    def b_eci_at(self, t_s: float) -> np.ndarray:
        """The truth field at t_s, interpolated linearly between t_k and t_k + T."""
        f = (t_s - self.t_s) / self.period_s
        return self.b_eci_T + f * (self.b_next_eci_T - self.b_eci_T)


class EnvironmentStage:
    def __init__(self, env: Environment, epoch: Epoch, period_s: float):
        self.env = env
        self.epoch = epoch
        self.period_s = period_s
        self.field = load_field_model(env.field_model, env.field_degree)
        self.field_year = self.field.at_year(epoch.decimal_year, env.field_extrapolate)
        self._field_args = self.field_year.kernel_args()
        self.pole_eci = pole_eci(epoch)
        self.disturbance = disturbance_config(env)
        self.any_disturbance = env.aero or env.srp or env.residual_dipole
        self.sample: EnvironmentSample | None = None
        self._slow_t_s: float | None = None  # time of the last full Earth-orientation/Sun
        self._R_slow = np.eye(3)
        self._sun_slow = np.zeros(3)

    def set_environment(self, env: Environment) -> None:
        """Apply a scripted change of the switches (takes effect at the next instant)."""
        self.env = env
        self.disturbance = disturbance_config(env)
        self.any_disturbance = env.aero or env.srp or env.residual_dipole

    def update(self, t_s: float, r_eci_m, v_eci_mps, q_eci_body) -> EnvironmentSample:
        """Evaluate the environment at instant t_s for the spacecraft state given."""
        if self._slow_t_s is None or t_s - self._slow_t_s >= SLOW_PERIOD_S - 1e-9:
            epoch = self.epoch.plus_seconds(t_s)
            self._slow_t_s, self._R_slow, self._sun_slow = t_s, R_ecef_eci(epoch), \
                sun_eci_m(epoch)
        sun = self._sun_slow
        T = self.period_s
        r, v = np.asarray(r_eci_m, dtype=float), np.asarray(v_eci_mps, dtype=float)
        q = np.asarray(q_eci_body, dtype=float)
        dist = None
        if self.any_disturbance:
            R, b, b_next, aero, srp, dip, rho, sunlit, h, status = _instant(
                t_s - self._slow_t_s, self._R_slow, r, v, T, self._field_args, 3.0, q,
                config_args(self.disturbance), sun, self.pole_eci, 2.0)
            if status == _NO_HEIGHT:
                ecef_to_geodetic(R @ r)  # raises, as ERFA does
            if status:
                b_body = compiled.q_rotate(compiled.q_conj(q), b)
                raise_for_status(status, self.disturbance, [r, v, q, sun, b_body, self.pole_eci],
                                 h)
            dist = DisturbanceTorques(aero, srp, dip, rho, sunlit)
        else:
            R, b, b_next, _ = _rotation_and_field(t_s - self._slow_t_s, self._R_slow, r, v, T,
                                                  *self._field_args, 3.0)
            sunlit = sunlit_fraction(r, sun, self.disturbance.eclipse)
        self.sample = EnvironmentSample(t_s, R, b, b_next, sun, sunlit, dist, T)
        return self.sample

    def R_ecef_eci_at(self, t_s: float) -> np.ndarray:
        return self.sample.R_ecef_eci_at(t_s)

    def b_eci_at(self, t_s: float) -> np.ndarray:
        return self.sample.b_eci_at(t_s)


_NO_HEIGHT = -1  # `_instant`'s status when ERFA's gc2gd refused the position


@njit(cache=True)
def _instant(dt_slow_s, R_slow, r, v, period_s, field_args, three, q_eci_body,
             disturbance_args, sun_eci_m, pole_eci, two):
    """`EnvironmentStage.update` with disturbances in one compiled call: `_rotation_and_field`,
    `_body_field_and_height`, then the torques (`disturbances._torques`, its status: 0, one
    of its errors, or `_NO_HEIGHT`). Returns (R, b, b_next, aero, srp, dipole torques, ρ,
    sunlit fraction, height, status)."""
    R, b, b_next, r_ecef = _rotation_and_field(dt_slow_s, R_slow, r, v, period_s, *field_args,
                                               three)
    b_body, h, ok = _body_field_and_height(q_eci_body, b, r_ecef)
    zero = np.zeros(3)
    if not ok:
        return R, b, b_next, zero, zero, zero, 0.0, 0.0, h, _NO_HEIGHT
    aero, srp, dip, rho, nu, status = _torques(*disturbance_args, r, v, q_eci_body, sun_eci_m,
                                               b_body, pole_eci, h, two)
    return R, b, b_next, aero, srp, dip, rho, nu, h, status


@njit(cache=True)
def _body_field_and_height(q_eci_body, b_eci_T, r_ecef_m):
    """The field in body axes, ``q* ⊗ b ⊗ q`` (`quaternion.q_rotate`), and the height above
    WGS-84 (`frames.ecef_to_geodetic`, ERFA's gc2gd), compiled; ok False for ERFA's error."""
    b_body = compiled.q_rotate(compiled.q_conj(q_eci_body), b_eci_T)
    _, _, h, status = erfa_kernels.gc2gd(1, r_ecef_m[0], r_ecef_m[1], r_ecef_m[2])
    return b_body, h, status == 0


@njit(cache=True)
def _rotation_and_field(dt_slow_s, R_slow, r, v, period_s, dipole, m_ecef_Am2, coef, dt_yr,
                        nmax, three):
    """The update's arithmetic, compiled: the Earth rotation at the instant (the full one
    `dt_slow_s` ago turned at the ERA rate), the field there and at t + T (position predicted
    as r + v T + g T² / 2, g = -μ r / |r|³) in ECI, and r in ECEF. ``three`` is 3.0, an
    argument so that |r|³ stays libm's ``pow`` as numpy evaluates it."""
    R = compiled.R3_turned(W_EARTH_ERA_RADPS * dt_slow_s, R_slow)
    g = -MU_EARTH_M3PS2 * r / math.pow(np.sqrt(r @ r), three)
    r_next = r + v * period_s + 0.5 * g * period_s * period_s
    r_ecef = R @ r
    b = R.T @ field_ecef_T(dipole, m_ecef_Am2, coef, dt_yr, nmax, r_ecef)
    R_next = compiled.R3_turned(W_EARTH_ERA_RADPS * period_s, R)
    b_next = R_next.T @ field_ecef_T(dipole, m_ecef_Am2, coef, dt_yr, nmax, R_next @ r_next)
    return R, b, b_next, r_ecef
