"""Rate- and acceleration-limited eigen-axis slews of the commanded attitude.

The command is the target turned by a residual rotation ``e`` (rotation vector, target
frame): ``q_cmd = q_tgt ⊗ exp(e)``. The residual rides with the target (a rotating LVLH
target carries the command along) and shrinks about its fixed axis ê with a trapezoidal
speed profile::

    s_k = min(s_{k−1} + α T,  ω_max,  √(2 α θ_k)),   θ_{k+1} = max(0, θ_k − s_k T)

(accelerate at α, cruise at ω_max, brake so as to stop on the target; Wie, *Space Vehicle
Dynamics and Control*, 2nd ed., §7.3 eigenaxis rotations with rate and acceleration limits).
The command's rate and acceleration follow from the fixed axis: ``ω_cmd = ω_tgt − s ê``,
``ω̇_cmd = −ṡ ê`` (ECI; ê is the same vector in the target and the command frames), and feed
the PD law (rate term) and a J ω̇ feed-forward torque.
"""

import math

import numpy as np

from bench.astro import compiled
from bench.astro.quaternion import q_conj, q_from_rotvec, q_mul, q_rotate, q_to_rotvec


class SlewLimiter:
    """Trapezoidal eigen-axis profile from the current command to a (moving) target."""

    def __init__(self, rate_max_radps: float, accel_max_radps2: float):
        if not (rate_max_radps > 0.0 and accel_max_radps2 > 0.0):
            raise ValueError("slew rate and acceleration limits must be > 0")
        self.rate_max = rate_max_radps
        self.accel_max = accel_max_radps2
        self.e_tgt = np.zeros(3)  # residual rotation of the command from the target
        self.speed = 0.0

    @property
    def slewing(self) -> bool:
        return compiled.norm(self.e_tgt) > 0.0

    def reset(self, q_eci_cmd: np.ndarray, q_eci_tgt: np.ndarray, keep_speed: bool = False
              ) -> None:
        """Start from the attitude ``q_eci_cmd``, at rest relative to the target (or at the
        current slew speed, towards the new target, with ``keep_speed``)."""
        self.e_tgt = q_to_rotvec(q_mul(q_conj(q_eci_tgt), q_eci_cmd))
        if not keep_speed:
            self.speed = 0.0

    def step(self, q_eci_tgt: np.ndarray, w_tgt_eci_radps: np.ndarray, dt_s: float
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(q_eci_cmd, w_cmd_eci, wdot_cmd_eci)`` for this cycle; advances by ``dt_s``."""
        theta = compiled.norm(self.e_tgt)
        if theta == 0.0:
            return q_eci_tgt, w_tgt_eci_radps, np.zeros(3)
        axis_eci = q_rotate(q_eci_tgt, self.e_tgt / theta)
        q_cmd = q_mul(q_eci_tgt, q_from_rotvec(self.e_tgt))
        a = self.accel_max
        s = min(self.speed + a * dt_s, self.rate_max, math.sqrt(2.0 * a * theta))
        wdot = -(s - self.speed) / dt_s * axis_eci
        self.speed = s
        theta_next = theta - s * dt_s
        if theta_next <= 0.0:
            self.e_tgt, self.speed = np.zeros(3), 0.0
        else:
            self.e_tgt = self.e_tgt * (theta_next / theta)
        return q_cmd, w_tgt_eci_radps - s * axis_eci, wdot
