"""Reaction-wheel tachometers: each wheel's speed relative to the bus.

    speed_meas = quantize(ω + bias + bias_jump + n, quantum),     n ~ N(0, σ² I)

The wheels are not chosen yet (paper §IV.A.5), so every number is an assumption typical of
small wheels with Hall-sensor commutation: speed resolution 0.1 rpm, noise 0.1 rpm 1σ.

The message (``WheelTachReading``) has no validity flag, so a ``dropout`` returns ``None``
(no message). ``bias_jump``: ``bias`` is one number per wheel, rad/s.
"""

import math
from dataclasses import dataclass

import numpy as np

from bench.fsw.messages import WheelTachReading
from bench.hardware.common import RPM_RADPS, SensorModel, Status, require
from bench.hardware.truth import Truth, TruthRows
from bench.jit import njit


@dataclass(frozen=True)
class WheelTachConfig:
    rate_hz: float = 10.0  # assumption: wheel electronics report at 10 Hz
    latency_s: float = 0.0  # assumption
    noise_radps: float = 0.1 * RPM_RADPS  # assumption: 0.1 rpm 1σ
    bias_radps: float = 0.0  # assumption: none (counting tachometers have no offset)
    quantum_radps: float = 0.1 * RPM_RADPS  # assumption: 0.1 rpm resolution; 0 = none
    # No misalignment: a speed has no sensor axes (the wheel axes are in the model).

    def __post_init__(self):
        for name in ("noise_radps", "quantum_radps"):
            v = getattr(self, name)
            require(math.isfinite(v) and v >= 0.0, f"{name} must be >= 0, got {v!r}")
        require(math.isfinite(self.bias_radps), "bias_radps must be finite")


class WheelTach(SensorModel):
    """Tachometers of all wheels: ``WheelTach(config, rng)``; the number of wheels is that
    of ``Truth.wheel_speed_radps``."""

    BIAS_SHAPE = None

    _jumps: tuple[tuple[int, float, float], np.ndarray] | None = None

    def _measure(self, truth: Truth):
        c = self.config
        w = np.array(truth.wheel_speed_radps, dtype=float)
        jump = self._bias_jump
        jumps = jump if isinstance(jump, np.ndarray) else self._scalar_jumps(w.shape[0],
                                                                             float(jump))
        noise = self._normals(w.shape[0]) if c.noise_radps > 0.0 else w
        meas = _reading(w, c.bias_radps, jumps, c.noise_radps, noise, c.quantum_radps)
        return WheelTachReading(truth.t_s, meas), {"speed_radps": w}, Status.OK

    def _measure_rows(self, rows: TruthRows):
        """`_measure` at every row in one compiled call (`_readings`)."""
        c = self.config
        w = rows.wheel_speed_radps
        jump = self._bias_jump
        jumps = jump if isinstance(jump, np.ndarray) else self._scalar_jumps(w.shape[1],
                                                                             float(jump))
        noise = self._normal_rows(w.shape[0], w.shape[1]) if c.noise_radps > 0.0 else w
        meas = _readings(w, c.bias_radps, jumps, c.noise_radps, noise, c.quantum_radps)
        return ([WheelTachReading(t, m) for t, m in zip(rows.t_s, meas, strict=True)],
                {"speed_radps": w[-1].copy()}, Status.OK)

    def _invalid(self, message: WheelTachReading) -> None:
        return None

    def _scalar_jumps(self, n: int, jump: float) -> np.ndarray:
        """A scalar bias jump for each of n wheels, kept while it stays the same (signed
        zero included): the readings do not change it."""
        key = (n, jump, math.copysign(1.0, jump))
        if self._jumps is None or self._jumps[0] != key:
            self._jumps = (key, np.full(n, jump))
        return self._jumps[1]


@njit(cache=True)
def _reading(w, bias, jumps, noise_sigma, noise, quantum):
    """Each wheel's reading: speed + bias + bias jump, + σ n if σ > 0, rounded to the
    nearest multiple of the quantum (ties to even) if it is > 0, the sign kept (-0.0)."""
    out = np.empty(w.shape[0])
    for i in range(w.shape[0]):
        m = w[i] + bias + jumps[i]
        if noise_sigma > 0.0:
            m = m + noise_sigma * noise[i]
        if quantum > 0.0:
            m = math.copysign(np.rint(m / quantum), m) * quantum
        out[i] = m
    return out


@njit(cache=True)
def _readings(w, bias, jumps, noise_sigma, noise, quantum):
    """`_reading` of each row of w (n x wheels) with its row of noise."""
    out = np.empty(w.shape)
    for i in range(w.shape[0]):
        out[i] = _reading(w[i], bias, jumps, noise_sigma, noise[i], quantum)
    return out
