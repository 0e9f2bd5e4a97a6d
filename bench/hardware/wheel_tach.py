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

from bench.astro.vector import floats
from bench.fsw.messages import WheelTachReading
from bench.hardware.common import RPM_RADPS, SensorModel, Status, require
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
        # Scalar arithmetic on the few wheels (numpy's per-call overhead is most of the cost
        # of 3-element operations): the same doubles as the array form element by element
        # (round() rounds half to even like np.round; copysign keeps np.round's -0.0).
        c = self.config
        w = floats(truth.wheel_speed_radps)
        jump = self._bias_jump
        jumps = floats(jump) if isinstance(jump, np.ndarray) else [jump] * len(w)
        meas = [wi + c.bias_radps + ji for wi, ji in zip(w, jumps, strict=True)]
        if c.noise_radps > 0.0:
            noise = self.rng.standard_normal(len(w)).tolist()
            meas = [m + c.noise_radps * n for m, n in zip(meas, noise, strict=True)]
        lsb = c.quantum_radps
        if lsb > 0.0:
            meas = [math.copysign(round(m / lsb), m) * lsb for m in meas]
        return (WheelTachReading(truth.t_s, np.array(meas)), {"speed_radps": np.array(w)},
                Status.OK)

    def _invalid(self, message: WheelTachReading) -> None:
        return None
