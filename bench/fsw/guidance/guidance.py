"""Attitude guidance of the fine ADCS: the commanded attitude, rate and acceleration each cycle.

    target (targets.py) → sun exclusion → slew limiter (slew.py) → slide round the cone
    → acceleration limit → braking before the cone

1. The target's attitude at t and t + T from the onboard geometry (position, Sun, line of
   sight), each pushed out of the imagers' sun keep-out cone (sun_exclusion.py) when it lies
   inside: the nearest allowed attitude is held while the target crosses the cone, and the
   target resumes when it leaves. The target's rate is the difference of the two over T.
2. The slew limiter moves the command towards that attitude at no more than the slew rate and
   acceleration. A jump of the target (a new target, a crossing of the Sun by the target
   direction) restarts the limiter from the previous command, so the command is continuous.
3. If the limiter's next step would take the boresight into the cone (its eigen-axis path
   cuts across it), the command instead turns about the Sun direction — the boresight slides
   along the cone's edge at the slew rate — the way round that brings it closer to the
   target, until the direct path is clear. The test is on where the step goes (the limiter's
   command advanced by its rate): tested on the command itself, which sits on the edge, the
   slide and the direct path took turns every cycle, the rate changed at the acceleration
   limit each time, and the spacecraft lagged the edge by 4.5 deg towards the Sun
   (fine_sun_exclusion_v1 seeds 73, 74).
4. A rate change the wheels cannot give within a cycle is approached at the acceleration
   limit, and the part of the rate that turns the boresight towards the Sun is capped at
   what braking at the slew acceleration α can stop on the cone's edge, √(2 α (θ − κ))
   (`_brake_before_cone`): a slew or a slide that starts close to the cone at full rate
   brakes in time. So the commanded boresight never enters the cone and never jumps; the
   final keep-out projection only matters at the first cycle. Without the cap the command
   reached the edge at full rate, the projection stopped it there in one cycle, and the
   spacecraft overshot into the cone (fine_sun_exclusion_v1 seeds 61, 64: 6.5 and 4.1 deg).

The usual cycle — an LVLH target held, none of the above under way — is one compiled call
with the same arithmetic (`Guidance._hold`; bit for bit, tests/test_guidance.py).

Independent monitor (ADC-5.1): the sun sensor on the nadir face, beside the imagers, reads the
cosine of the Sun's angle to the boresight plus the Earth's albedo. The guidance subtracts the
albedo it predicts (the sensor's model, docs/hardware.md, from the onboard attitude, position
and ephemeris) and averages ``alarm_samples`` readings (the 1 % noise is ~2 deg near the
boresight); if the average puts the Sun closer than ``alarm_rad`` — the ephemeris-based
keep-out failed — it retreats to the last commanded attitude at which the sensor read the Sun
outside the keep-out (an inertial attitude, which the Sun's slow motion keeps clear), and
resumes when the sensor has read clear for ``alarm_clear_s``.
"""

import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from bench.astro import compiled
from bench.astro.constants import R_EARTH_M
from bench.astro.quaternion import (
    q_from_axis_angle,
    q_mul,
    q_rotate,
)
from bench.astro.vector import cross3
from bench.fsw.guidance.slew import SlewLimiter
from bench.fsw.guidance.sun_exclusion import _boresight_and_cos, exclude_sun
from bench.fsw.guidance.targets import BORESIGHT_BODY, PointingTarget, reference_attitude
from bench.jit import njit

DEG = math.pi / 180.0

# geometry(t) -> (r_eci_m, v_eci_mps, sun_eci_unit, los_eci_unit or None), onboard knowledge
Geometry = Callable[[float], tuple]


@dataclass(frozen=True)
class GuidanceConfig:
    slew_rate_radps: float = 0.8 * DEG
    slew_accel_radps2: float = 6e-4
    keep_out_rad: float = 20.0 * DEG  # ADC-5's 15 deg + 5 deg for pointing/knowledge error
    alarm_rad: float = 15.0 * DEG  # the sun sensor's independent trigger (ADC-5's angle)
    alarm_samples: int = 10  # readings averaged: 2 deg noise -> 0.6 deg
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
        self.w_cmd = np.zeros(3)  # its rate, ECI
        self._q_tgt_prev: np.ndarray | None = None
        self._push = None
        self.q_clear: np.ndarray | None = None  # last command the sun sensor confirmed clear
        self.alarm_since: float | None = None
        self.clear_since: float | None = None
        self._readings: deque = deque(maxlen=config.alarm_samples)
        self._slide_sign = 0
        self._braking = False  # the last command's rate was capped (`_brake_before_cone`)

    def command(self, target: PointingTarget) -> None:
        self.target = target

    def sun_sensor(self, t_s: float, cos_angle: float | None, albedo_pred: float) -> None:
        """Feed the latest sun-sensor reading (None: no valid reading — the Sun outside its
        field of view or eclipse — read as 0) and the albedo part the guidance predicts."""
        self._readings.append(0.0 if cos_angle is None else cos_angle - albedo_pred)
        if len(self._readings) < self._readings.maxlen:
            return
        mean = sum(self._readings) / len(self._readings)
        close = mean > math.cos(self.c.alarm_rad)
        clear = mean < math.cos(self.c.keep_out_rad)
        if close and self.alarm_since is None:
            self.alarm_since, self.clear_since = t_s, None
        if self.alarm_since is not None:
            if not clear:
                self.clear_since = None
            else:
                self.clear_since = t_s if self.clear_since is None else self.clear_since
                if t_s - self.clear_since >= self.c.alarm_clear_s:
                    self.alarm_since = self.clear_since = None
        # the retreat attitude: one where the Sun read well clear (10 deg beyond the keep-out)
        if mean < math.cos(self.c.keep_out_rad + 10.0 * DEG) and self.alarm_since is None \
                and self.q_cmd is not None:
            self.q_clear = self.q_cmd

    def _target_at(self, at: tuple) -> tuple[np.ndarray, bool]:
        """The target's attitude from the geometry at an instant (``geometry(t)``'s answer),
        out of the keep-out, and whether the keep-out moved it."""
        r, v, sun, los = at
        if self.alarm_since is not None and self.q_clear is not None:
            q = self.q_clear
        elif self.target.kind == "lvlh":  # the usual case in one compiled call
            q, cos_sun = _lvlh_target(r, v, self.target.q_fixed, BORESIGHT_BODY, sun)
            if cos_sun <= math.cos(self.c.keep_out_rad):
                return q, False  # outside the keep-out: `exclude_sun` would leave it
        else:
            q = reference_attitude(self.target, r, v, sun, los)
        q, active, push = exclude_sun(q, BORESIGHT_BODY, sun, self.c.keep_out_rad, self._push)
        if push is not None:
            self._push = push
        return q, active

    def _inside(self, q: np.ndarray, sun: np.ndarray, tol: float = 0.0) -> bool:
        return float(_boresight_and_cos(q, BORESIGHT_BODY, sun)[1]) > \
            math.cos(self.c.keep_out_rad) + tol

    def _slide(self, q_tgt: np.ndarray, sun: np.ndarray, dt_s: float
               ) -> tuple[np.ndarray, np.ndarray]:
        """Turn the previous command about the Sun direction towards the target's azimuth
        round the Sun (the shorter way, kept while sliding), by at most one slew-rate step."""
        def azimuth(q):
            b = q_rotate(q, BORESIGHT_BODY)
            return b - float(b @ sun) * sun
        a, b = azimuth(self.q_cmd), azimuth(q_tgt)
        phi = math.atan2(float(cross3(a, b) @ sun), float(a @ b))
        if self._slide_sign == 0:
            self._slide_sign = 1 if phi >= 0.0 else -1
        step = self.c.slew_rate_radps * dt_s
        # the kept direction: the remaining turn that way round, in (0, 2 pi)
        turn = phi if self._slide_sign > 0 else -phi
        turn = turn % (2.0 * math.pi)
        angle = self._slide_sign * min(step, turn)
        q = q_mul(q_from_axis_angle(sun, angle), self.q_cmd)
        return q, (angle / dt_s) * sun

    def _brake_before_cone(self, q: np.ndarray, w: np.ndarray, sun: np.ndarray
                           ) -> np.ndarray | None:
        """``w`` with the part that turns the boresight of ``q`` towards the Sun capped so
        that braking at the slew acceleration α stops it on the keep-out cone's edge
        (approach speed ≤ √(2 α (θ − κ)), θ its angle to the Sun), or None if within."""
        capped, w_capped = _braked(q, w, sun, BORESIGHT_BODY, self.c.slew_accel_radps2,
                                   self.c.keep_out_rad)
        return w_capped if capped else None

    def step(self, t_s: float, dt_s: float, q_eci_est: np.ndarray, geometry: Geometry
             ) -> GuidanceOutput:
        """This cycle's command: the geometry asked for at t, t + dt and t again, then the
        hold of an LVLH target in one compiled call (`_hold`) when nothing else is under way,
        else the steps of the module's header (`_step`)."""
        at0, at1 = geometry(t_s), geometry(t_s + dt_s)
        sun = geometry(t_s)[2]
        held = self._hold(at0, at1, sun, dt_s)
        return held if held is not None else self._step(dt_s, q_eci_est, at0, at1, sun)

    def _hold(self, at0: tuple, at1: tuple, sun: np.ndarray, dt_s: float
              ) -> GuidanceOutput | None:
        """`_step` where it holds an LVLH target — a command there already, no slew, slide,
        brake or alarm under way, the target outside the keep-out at both instants and its
        rate within the slew rate — in one call (`_held`: the same arithmetic); None where
        `_step` would take any other branch (nothing changed then)."""
        c = self.c
        if self.q_cmd is None or self._q_tgt_prev is None or self._braking or \
                self.alarm_since is not None or self.target.kind != "lvlh" or \
                compiled.norm(self.limiter.e_tgt) != 0.0:  # (the limiter's own test)
            return None
        ok, q, w = _held(at0[0], at0[1], at0[2], at1[0], at1[1], at1[2], sun,
                         self.target.q_fixed, BORESIGHT_BODY, self.q_cmd, self.w_cmd,
                         self._q_tgt_prev, dt_s, c.slew_rate_radps, c.slew_accel_radps2,
                         c.keep_out_rad, math.cos(c.keep_out_rad))
        if not ok:
            return None
        self._q_tgt_prev = self.q_cmd = q
        self.w_cmd = w
        self._slide_sign = 0
        return GuidanceOutput(q, w, np.zeros(3), False, False, False)

    def _step(self, dt_s: float, q_eci_est: np.ndarray, at0: tuple, at1: tuple,
              sun: np.ndarray) -> GuidanceOutput:
        q0, excl = self._target_at(at0)
        q1, _ = self._target_at(at1)
        w_tgt_eci = _rate_between(q0, q1, dt_s)
        # a target moving faster than the slew rate (the keep-out edge swept round during a
        # near-crossing of the Sun) is chased by the limiter alone, without its rate
        fast = compiled.norm(w_tgt_eci) > self.c.slew_rate_radps
        if fast:
            w_tgt_eci = np.zeros(3)
        if self.q_cmd is None:
            self.limiter.reset(q_eci_est, q0)
        elif fast:
            self.limiter.reset(self.q_cmd, q0, keep_speed=True)
        elif self._q_tgt_prev is not None and compiled.norm(compiled.error_rotvec(
                self._q_tgt_prev, q0)) > 2.0 * self.c.slew_rate_radps * dt_s:
            self.limiter.reset(self.q_cmd, q0)
        if self._braking:  # last cycle's rate was capped: go on from where it takes us
            self.limiter.reset(_advanced(self.q_cmd, self.w_cmd, dt_s), q0, keep_speed=True)
        self._q_tgt_prev = q0
        q, w, wdot = self.limiter.step(q0, w_tgt_eci, dt_s)
        q_next = _advanced(q, w, dt_s)  # where the limiter's step takes it
        sliding = self.q_cmd is not None and self._inside(q_next, sun) and \
            not self._inside(self.q_cmd, sun, tol=1e-6)  # on the edge counts as outside
        if sliding:
            q, w = self._slide(q0, sun, dt_s)
            wdot = np.zeros(3)
            self.limiter.reset(q, q0, keep_speed=True)
        else:
            self._slide_sign = 0
        if self.q_cmd is not None:
            # a rate the spacecraft cannot reach within the step (a turn of the slew axis:
            # into a slide, out of it, a new target mid-slew) is approached at the
            # acceleration limit, the command following the rate actually commanded
            dw = w - self.w_cmd
            lim = 1.05 * self.c.slew_accel_radps2 * dt_s
            n = compiled.norm(dw)
            if n > lim:
                q = _advanced(self.q_cmd, self.w_cmd, dt_s)
                w = self.w_cmd + dw * (lim / n)
                wdot = (w - self.w_cmd) / dt_s
                self.limiter.reset(q, q0, keep_speed=True)
        w_capped = self._brake_before_cone(q, w, sun)
        self._braking = w_capped is not None
        if self._braking:
            wdot = wdot + (w_capped - w) / dt_s
            w = w_capped
        q, excl2, _ = exclude_sun(q, BORESIGHT_BODY, sun, self.c.keep_out_rad, self._push)
        self.q_cmd, self.w_cmd = q, w
        return GuidanceOutput(q, w, wdot, self.limiter.slewing or sliding,
                              excl or excl2 or sliding, self.alarm_since is not None)


@njit(cache=True)
def _lvlh_target(r_eci_m, v_eci_mps, q_lvlh_body, boresight_body, sun_eci_unit):
    """The LVLH target's attitude (`targets.reference_attitude`) and its boresight's cosine to
    the Sun (`sun_exclusion.exclude_sun`'s test) in one compiled call, the same doubles."""
    q = compiled.lvlh_attitude(r_eci_m, v_eci_mps, q_lvlh_body)
    return q, _boresight_and_cos(q, boresight_body, sun_eci_unit)[1]


@njit(cache=True)
def _held(r0_eci_m, v0_eci_mps, sun0_eci_unit, r1_eci_m, v1_eci_mps, sun1_eci_unit,
          sun_eci_unit, q_lvlh_body, boresight_body, q_cmd, w_cmd_eci_radps, q_tgt_prev, dt_s,
          slew_rate_radps, accel_radps2, keep_out_rad, cos_keep_out):
    """`Guidance._step`'s hold of an LVLH target with the limiter at rest, compiled: the
    targets at t and t + dt (`_lvlh_target`) and the rate between (`_rate_between`), then
    each test `_step` makes, in its order and with its arithmetic. Returns (ok, q, ω): ok
    False where `_step` would take another branch — a target inside the keep-out, a rate
    above the slew rate, a jump of the target, a step into the cone (a slide), a rate
    change above the acceleration limit, a brake, a command inside the cone — and the
    command (the target at t) and its rate (the target's) when it holds."""
    q0, cos0 = _lvlh_target(r0_eci_m, v0_eci_mps, q_lvlh_body, boresight_body, sun0_eci_unit)
    q1, cos1 = _lvlh_target(r1_eci_m, v1_eci_mps, q_lvlh_body, boresight_body, sun1_eci_unit)
    if not (cos0 <= cos_keep_out and cos1 <= cos_keep_out):  # (as `_target_at`'s test)
        return False, q0, q0
    w = _rate_between(q0, q1, dt_s)
    if compiled.norm(w) > slew_rate_radps or compiled.norm(compiled.error_rotvec(
            q_tgt_prev, q0)) > 2.0 * slew_rate_radps * dt_s:
        return False, q0, w
    q_next = _advanced(q0, w, dt_s)
    if _boresight_and_cos(q_next, boresight_body, sun_eci_unit)[1] > cos_keep_out and not \
            _boresight_and_cos(q_cmd, boresight_body, sun_eci_unit)[1] > cos_keep_out + 1e-6:
        return False, q0, w
    if compiled.norm(w - w_cmd_eci_radps) > 1.05 * accel_radps2 * dt_s:
        return False, q0, w
    capped, _ = _braked(q0, w, sun_eci_unit, boresight_body, accel_radps2, keep_out_rad)
    if capped or not _boresight_and_cos(q0, boresight_body, sun_eci_unit)[1] <= cos_keep_out:
        return False, q0, w
    return True, q0, w


@njit(cache=True)
def _braked(q, w, sun_eci_unit, boresight_body, accel_radps2, keep_out_rad):
    """`Guidance._brake_before_cone`'s arithmetic, compiled (the same doubles as its numpy
    form up to commit 0986702, tests/test_guidance.py): the boresight's tangent towards the
    Sun û, the approach speed (ω × b)·û, the allowed √(2 α max(0, θ − κ)). Returns
    (capped, ω with the approach capped; ω itself when not capped)."""
    b, cos_t = _boresight_and_cos(q, boresight_body, sun_eci_unit)
    towards = sun_eci_unit - cos_t * b  # tangent to the sphere, from the boresight to the Sun
    n = compiled.norm(towards)
    if n < 1e-9:
        return False, w
    u = towards / n
    approach = compiled.cross3(w, b) @ u
    theta = math.acos(min(1.0, max(-1.0, cos_t)))
    allowed = math.sqrt(2.0 * accel_radps2 * max(0.0, theta - keep_out_rad))
    if approach <= allowed:
        return False, w
    return True, w - (approach - allowed) * compiled.cross3(b, u)


@njit(cache=True)
def _rate_between(q0, q1, dt_s):
    """The rate (ECI) that turns q0 into q1 in dt_s: ``q_rotate(q0, q_to_rotvec(q0* ⊗ q1)/dt)``
    compiled (`bench.astro.compiled`: the same doubles as the quaternion module's chain)."""
    return compiled.q_rotate(q0, compiled.error_rotvec(q0, q1) / dt_s)


@njit(cache=True)
def _advanced(q, w_eci_radps, dt_s):
    """q turned by the ECI rate w over dt_s, ``q_from_rotvec(w dt) ⊗ q``, compiled (the same
    doubles)."""
    return compiled.q_mul(compiled.q_from_rotvec(w_eci_radps * dt_s), q)


def predicted_albedo(boresight_eci: np.ndarray, r_eci_m: np.ndarray, sun_eci_unit: np.ndarray,
                     albedo: float = 0.3) -> float:
    """The sun sensor's albedo input as its model gives it (docs/hardware.md, sun sensor):
    a (R⊕/|r|)² max(0, n̂·(−r̂)) max(0, r̂·ŝ), the normal n̂ = the boresight."""
    rn = float(np.linalg.norm(r_eci_m))
    u = np.asarray(r_eci_m) / rn
    return albedo * (R_EARTH_M / rn) ** 2 * max(0.0, -float(boresight_eci @ u)) * \
        max(0.0, float(u @ sun_eci_unit))
