"""GPS receiver, SpaceQuest GPS-12-V1 (paper Table V): position and velocity in ECEF with a
time tag.

Table V gives position 10 m and velocity 0.03 m/s "(2σ)". Read, as DESIGN §2 says, as the
95th percentile of the 3-D error |e|. For a 3-D Gaussian error with equal independent
per-axis σ, |e|/σ has the chi distribution with 3 degrees of freedom, whose 95th percentile
is sqrt(χ²₃⁻¹(0.95)) = sqrt(7.814728) = 2.795483. So the per-axis σ is

    σ_r = 10 m / 2.795483 = 3.577 m,       σ_v = 0.03 m/s / 2.795483 = 0.01073 m/s.

Measurement, ECEF (ITRS), from the truth rotation ``Truth.R_ecef_eci`` at the fix time::

    r_ecef = R r_eci + bias_r + e_r,        v_ecef = R v_eci − ω⊕ × (R r_eci) + bias_v + e_v

with ω⊕ the Earth-rotation-angle rate (``bench.astro.frames.w_ecef_eci_radps``, the same
transport term as ``frames.eci_to_ecef``). ``e`` is white by default; with
``correlation_time_s`` > 0 it is a first-order Gauss-Markov process with the same
stationary σ, ``e_k = φ e_{k−1} + sqrt(1 − φ²) σ w_k``, φ = exp(−Δt/τ) (Δt between samples),
which is closer to a receiver's navigation-filter output. The time tag is the truth time
(Table V's 1 µs time accuracy, 7.6 mm along-track, is not modelled), and the antenna lever
arm (< 0.5 m) is ignored.

Cold start: no fix until ``t_on + cold_start_s`` (Table V: time to first fix 60 s, cold).
``bias_jump``: ``bias`` (m, ECEF, 3-vector) and optionally ``velocity_bias`` (m/s, ECEF).
"""

import math
from dataclasses import dataclass

import numpy as np

from bench.astro.frames import w_ecef_eci_radps
from bench.fsw.messages import GpsFix
from bench.hardware.common import TIME_TOL_S, FaultKind, SensorModel, Status, require, vec
from bench.hardware.truth import Truth
from bench.jit import njit

# 95th percentile of the chi distribution with 3 dof: sqrt(scipy.stats.chi2.ppf(0.95, 3)).
CHI3_P95 = 2.7954834829151074


@dataclass(frozen=True)
class GpsConfig:
    rate_hz: float = 1.0  # Table V gives none; ADC-3.2.2 needs >= 0.5 Hz. Assumption: 1 Hz
    latency_s: float = 0.0  # not specified; the time tag is the fix time. Assumption: 0
    position_95_m: float = 10.0  # Table V: 10 m (2σ) = 95 % of the 3-D error
    velocity_95_mps: float = 0.03  # Table V: 0.03 m/s (2σ) = 95 % of the 3-D error
    bias_m: tuple[float, float, float] = (0.0, 0.0, 0.0)  # ECEF. Assumption: 0
    bias_mps: tuple[float, float, float] = (0.0, 0.0, 0.0)  # ECEF. Assumption: 0
    correlation_time_s: float = 0.0  # 0 = white errors. Assumption: white
    cold_start_s: float = 60.0  # Table V: time to first fix (cold start) 60 s
    t_on_s: float | None = 0.0  # power-on time; None: off until power_on()
    # No misalignment: a GPS fix has no sensor axes.

    def __post_init__(self):
        for name in ("position_95_m", "velocity_95_mps", "correlation_time_s",
                     "cold_start_s"):
            v = getattr(self, name)
            require(math.isfinite(v) and v >= 0.0, f"{name} must be >= 0, got {v!r}")
        vec(self.bias_m, 3, "bias_m")
        vec(self.bias_mps, 3, "bias_mps")

    @property
    def sigma_position_m(self) -> float:
        """Per-axis 1σ position error, m (3.577 m by default)."""
        return self.position_95_m / CHI3_P95

    @property
    def sigma_velocity_mps(self) -> float:
        """Per-axis 1σ velocity error, m/s (0.01073 m/s by default)."""
        return self.velocity_95_mps / CHI3_P95


class Gps(SensorModel):
    """GPS-12-V1 model: ``Gps(config, rng)``. ``power_on(t_s)`` restarts the cold start."""

    def __init__(self, config: GpsConfig, rng: np.random.Generator):
        super().__init__(config, rng)
        self._bias_r = np.array(config.bias_m, dtype=float)
        self._bias_v = np.array(config.bias_mps, dtype=float)
        self._bias_jump_v = np.zeros(3)
        self._sigma = np.repeat([config.sigma_position_m, config.sigma_velocity_mps], 3)
        self._t_on = config.t_on_s
        self._e = None  # last error [e_r, e_v] (Gauss-Markov state) and its time
        self._t_prev: float | None = None

    def power_on(self, t_s: float) -> None:
        self._t_on = float(t_s)

    def power_off(self) -> None:
        self._t_on = None

    def _measure(self, truth: Truth):
        c = self.config
        w = self._normals(6)
        white = c.correlation_time_s <= 0.0 or self._e is None
        phi = 0.0 if white else \
            math.exp(-max(0.0, truth.t_s - self._t_prev) / c.correlation_time_s)
        r, v, e, r_fix, v_fix = _sample(
            np.asarray(truth.R_ecef_eci, dtype=float), truth.r_eci_m, truth.v_eci_mps, _W_ECEF,
            _NO_ERROR if white else self._e, white, phi, self._sigma, w, self._bias_r,
            self._bias_jump, self._bias_v, self._bias_jump_v)
        self._e, self._t_prev = e, truth.t_s
        truth_values = {"r_ecef_m": r, "v_ecef_mps": v}
        if self._t_on is None or truth.t_s < self._t_on - TIME_TOL_S:
            status = Status.OFF
        elif truth.t_s < self._t_on + self.config.cold_start_s - TIME_TOL_S:
            status = Status.NO_FIX
        else:
            status = Status.OK
        if status is not Status.OK:
            return self._invalid(GpsFix(truth.t_s, r, v, False)), truth_values, status
        return GpsFix(truth.t_s, r_fix, v_fix, True), truth_values, status

    def _invalid(self, message: GpsFix) -> GpsFix:
        return GpsFix(message.t_s, np.full(3, np.nan), np.full(3, np.nan), False)

    def _fault_params(self, kind: FaultKind) -> set[str]:
        return {"bias", "velocity_bias"} if kind is FaultKind.BIAS_JUMP else set()

    def _apply_bias_jump(self, bias=(0.0, 0.0, 0.0), velocity_bias=(0.0, 0.0, 0.0)) -> None:
        super()._apply_bias_jump(bias)
        self._bias_jump_v = self._bias_jump_v + vec(velocity_bias, 3, "velocity_bias")

    def _clear_extra(self) -> None:
        self._bias_jump_v = np.zeros(3)


_W_ECEF = np.array(w_ecef_eci_radps, dtype=float)
_NO_ERROR = np.zeros(6)  # no previous error (white errors, or the first sample)


@njit(cache=True)
def _ecef_state(R, r_eci, v_eci, w):
    """The true ECEF position and velocity: ``r = R r_eci``, ``v = R v_eci − ω⊕ × r``."""
    r = R @ r_eci
    return r, R @ v_eci - np.array([w[1] * r[2] - w[2] * r[1], w[2] * r[0] - w[0] * r[2],
                                    w[0] * r[1] - w[1] * r[0]])


@njit(cache=True)
def _gauss_markov(e, phi, sigma, w):
    """The first-order Gauss-Markov step ``φ e + sqrt(1 − φ²) σ w``."""
    return phi * e + math.sqrt(1.0 - phi * phi) * sigma * w


@njit(cache=True)
def _fix(r, v, bias_r, jump_r, bias_v, jump_v, e):
    """The reported fix: truth + bias + bias jump + error, position and velocity."""
    return r + bias_r + jump_r + e[:3], v + bias_v + jump_v + e[3:]


@njit(cache=True)
def _sample(R, r_eci, v_eci, w, e_prev, white, phi, sigma, normals, bias_r, jump_r, bias_v,
            jump_v):
    """One sample in one compiled call: the true ECEF state (`_ecef_state`), the error
    (white ``σ w``, else the Gauss-Markov step from e_prev, `_gauss_markov`) and the fix
    (`_fix`): (r, v, e, r_fix, v_fix)."""
    r, v = _ecef_state(R, r_eci, v_eci, w)
    e = sigma * normals if white else _gauss_markov(e_prev, phi, sigma, normals)
    r_fix, v_fix = _fix(r, v, bias_r, jump_r, bias_v, jump_v, e)
    return r, v, e, r_fix, v_fix
