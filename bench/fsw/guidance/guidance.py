"""Attitude guidance of the fine ADCS: the commanded attitude, rate and acceleration each cycle.

    target (targets.py) → sun exclusion → slew limiter (slew.py) → sun exclusion → command

1. The target's attitude at t and t + T from the onboard geometry (position, Sun, line of
   sight), each pushed out of the imagers' sun keep-out cone (sun_exclusion.py) when it lies
   inside: the nearest allowed attitude is held while the target crosses the cone, and the
   target resumes when it leaves. The target's rate is the difference of the two over T.
2. The slew limiter moves the command to that attitude at no more than the slew rate and
   acceleration. A jump of the target (a new target, a crossing of the Sun by the target
   direction) restarts the limiter from the previous command, so the command is continuous.
3. The command itself is pushed out of the cone once more: the limiter's shortest path may cut
   across it.

Independent monitor (ADC-5.1): the sun sensor on the nadir face, beside the imagers, reads the
cosine of the Sun's angle to the boresight. If it reads the Sun closer than ``alarm_deg``
— the ephemeris-based keep-out failed (attitude or ephemeris wrong) — the guidance retreats
to the last commanded attitude at which the sensor read the Sun farther than the keep-out
(an inertial attitude, which the Sun's slow motion keeps clear), and resumes when the sensor
has read clear for ``alarm_clear_s``.
"""

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from bench.astro.quaternion import q_conj, q_mul, q_rotate, q_to_rotvec
from bench.fsw.guidance.slew import SlewLimiter
from bench.fsw.guidance.sun_exclusion import exclude_sun
from bench.fsw.guidance.targets import BORESIGHT_BODY, PointingTarget, reference_attitude

DEG = math.pi / 180.0

# geometry(t) -> (r_eci_m, v_eci_mps, sun_eci_unit, los_eci_unit or None), onboard knowledge
Geometry = Callable[[float], tuple]


@dataclass(frozen=True)
class GuidanceConfig:
    slew_rate_radps: float = 0.8 * DEG
    slew_accel_radps2: float = 6e-4
    keep_out_rad: float = 20.0 * DEG  # ADC-5's 15 deg + 5 deg for pointing/knowledge error
    alarm_rad: float = 17.0 * DEG  # the sun sensor's independent trigger
    alarm_clear_s: float = 60.0


@dataclass(frozen=True)
class GuidanceOutput:
    q_eci_cmd: np.ndarray
    w_cmd_eci_radps: np.ndarray
    wdot_cmd_eci_radps2: np.ndarray
    slewing: bool
    excluding: bool  # the sun keep-out shaped the command
    alarm: bool  # the sun sensor's retreat is on


class Guidance:
    def __init__(self, config: GuidanceConfig, target: PointingTarget):
        self.c = config
        self.target = target
        self.limiter = SlewLimiter(config.slew_rate_radps, config.slew_accel_radps2)
        self.q_cmd: np.ndarray | None = None
        self._q_tgt_prev: np.ndarray | None = None
        self._push = None
        self.q_clear: np.ndarray | None = None  # last command the sun sensor confirmed clear
        self.alarm_since: float | None = None
        self.clear_since: float | None = None

    def command(self, target: PointingTarget) -> None:
        self.target = target

    def sun_sensor(self, t_s: float, cos_angle: float | None) -> None:
        """Feed the latest sun-sensor reading (None: no valid reading, Sun outside its field
        of view or in eclipse, i.e. clear)."""
        close = cos_angle is not None and cos_angle > math.cos(self.c.alarm_rad)
        clear = cos_angle is None or cos_angle < math.cos(self.c.keep_out_rad)
        if close and self.alarm_since is None:
            self.alarm_since, self.clear_since = t_s, None
        if self.alarm_since is not None and not close:
            self.clear_since = t_s if self.clear_since is None else self.clear_since
            if clear and t_s - self.clear_since >= self.c.alarm_clear_s:
                self.alarm_since = self.clear_since = None
        if clear and self.alarm_since is None and self.q_cmd is not None:
            self.q_clear = self.q_cmd

    def _target_at(self, t_s: float, geometry: Geometry) -> tuple[np.ndarray, bool]:
        r, v, sun, los = geometry(t_s)
        if self.alarm_since is not None and self.q_clear is not None:
            q = self.q_clear
        else:
            q = reference_attitude(self.target, r, v, sun, los)
        q, active, push = exclude_sun(q, BORESIGHT_BODY, sun, self.c.keep_out_rad, self._push)
        if push is not None:
            self._push = push
        return q, active

    def step(self, t_s: float, dt_s: float, q_eci_est: np.ndarray, geometry: Geometry
             ) -> GuidanceOutput:
        q0, excl = self._target_at(t_s, geometry)
        q1, _ = self._target_at(t_s + dt_s, geometry)
        w_tgt_eci = q_rotate(q0, q_to_rotvec(q_mul(q_conj(q0), q1)) / dt_s)
        # a target moving faster than the slew rate (the keep-out edge swept round during a
        # near-crossing of the Sun) is chased by the limiter alone, without its rate
        fast = float(np.linalg.norm(w_tgt_eci)) > self.c.slew_rate_radps
        if fast:
            w_tgt_eci = np.zeros(3)
        if self.q_cmd is None:
            self.limiter.reset(q_eci_est, q0)
        elif fast:
            self.limiter.reset(self.q_cmd, q0, keep_speed=True)
        elif self._q_tgt_prev is not None and float(np.linalg.norm(q_to_rotvec(
                q_mul(q_conj(self._q_tgt_prev), q0)))) > 2.0 * self.c.slew_rate_radps * dt_s:
            self.limiter.reset(self.q_cmd, q0)
        self._q_tgt_prev = q0
        q, w, wdot = self.limiter.step(q0, w_tgt_eci, dt_s)
        sun = geometry(t_s)[2]
        q, excl2, _ = exclude_sun(q, BORESIGHT_BODY, sun, self.c.keep_out_rad, self._push)
        self.q_cmd = q
        return GuidanceOutput(q, w, wdot, self.limiter.slewing, excl or excl2,
                              self.alarm_since is not None)
