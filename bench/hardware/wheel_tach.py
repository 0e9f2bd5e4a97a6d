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
from bench.hardware.common import RPM_RADPS, SensorModel, Status, quantize, require
from bench.hardware.truth import Truth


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

    def _measure(self, truth: Truth):
        c = self.config
        w = np.asarray(truth.wheel_speed_radps, dtype=float)
        meas = w + c.bias_radps + self._bias_jump
        if c.noise_radps > 0.0:
            meas = meas + c.noise_radps * self.rng.standard_normal(w.shape[0])
        meas = quantize(meas, c.quantum_radps)
        return WheelTachReading(truth.t_s, meas), {"speed_radps": w.copy()}, Status.OK

    def _invalid(self, message: WheelTachReading) -> None:
        return None
