"""Reaction wheels (paper Table X; rotor numbers from models/prox1/README.md).

The plant (MuJoCo) integrates the wheel speeds: each rotor is a hinge whose motor applies
the *hinge torque* this model computes, on the rotor, with the reaction on the bus. Friction
is internal too (rotor against bus), so it goes into the same hinge torque::

    τ_hinge = τ_motor − (b ω + c sat(ω/ε))

- ``τ_motor`` is the held command (zero-order hold), limited to ±``max_torque_Nm`` and by
  the speed limit: torque that would raise |ω| is tapered linearly to zero over the last
  ``speed_taper_radps`` below ``max_speed_radps`` and is zero at or above it (the driver's
  speed limiter; torque that lowers |ω| is always allowed). With the taper at 0 the cut is
  a step at the limit. A discrete-time loop can overshoot the limit by up to one step of
  τ_max dt/J (3.1 rad/s at 0.1 s); friction then brings the wheel back.
- Friction, viscous ``b ω`` plus Coulomb ``c sign(ω)``. The sign is regularised to
  ``clip(ω/ε, −1, 1)`` with ε = ``coulomb_smoothing_radps`` so a wheel at rest does not
  chatter: at a 0.1 s step the Coulomb torque moves ω by 6.3e-3 rad/s, less than ε. Above ε
  the law is exactly J dω/dt = −b ω − c sign(ω) (closed form in tests/test_hardware.py).
- Speeds are relative to the bus (hinge rates); ``momentum_Nms`` is J ω about each wheel
  axis, relative to the bus (the bus rate's share J ω_bus is the plant's business).
- Power per wheel: ``quiescent_W + |τ_motor ω| / motor_efficiency`` (mechanical power over
  an assumed efficiency, no regeneration).

Faults (``inject_fault(kind, wheel=i)``): ``"unpowered"`` (no motor torque: the rotor coasts
down under friction alone), ``"stuck"`` (rotor seized to the bus: ``stuck[i]`` is True and
the hinge torque is 0; the plant cannot represent a seizure through a motor torque, so the
loop must lock the hinge itself, e.g. with a joint equality constraint or a model variant
without that hinge (cf. ``bench.sim.plant.lock_wheels``); its momentum then goes into the
bus), and ``"clear"`` (``wheel`` omitted: all wheels).

The model card's ``ctrlrange`` is ±5 mN m, the motor's own limit; the hinge torque adds
friction of up to c + b ω_max = 7.3e-5 N m on top, which MuJoCo would clip (see the report).
"""

import math
from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from bench.hardware.common import RPM_RADPS, require, vec
from bench.jit import njit


class WheelFault(StrEnum):
    STUCK = "stuck"
    UNPOWERED = "unpowered"
    CLEAR = "clear"


@dataclass(frozen=True)
class ReactionWheelConfig:
    # Model card: solid disc, J = 0.1 N m s / 628.3 rad/s (Table X capacity, 6000 rpm).
    spin_inertia_kgm2: float = 1.591549431e-4
    max_speed_radps: float = 6000.0 * RPM_RADPS  # model card assumption: 6000 rpm
    max_torque_Nm: float = 5e-3  # model card: 5 mN m (Table X asks >= 2.96 mN m)
    speed_taper_radps: float = 60.0 * RPM_RADPS  # assumption: last 1 % of the speed range
    # Friction: assumptions of the order of small wheels' bearing drag (the wheel is not
    # chosen, paper §IV.A.5): 7e-5 N m at 6000 rpm, under Table X's 100 µN m disturbance.
    viscous_Nms_per_rad: float = 1e-7
    coulomb_Nm: float = 1e-5
    coulomb_smoothing_radps: float = 0.01
    motor_efficiency: float = 0.5  # assumption: motor and driver
    quiescent_W: float = 0.3  # assumption: electronics per wheel

    def __post_init__(self):
        for name in ("spin_inertia_kgm2", "max_speed_radps", "max_torque_Nm",
                     "motor_efficiency"):
            v = getattr(self, name)
            require(math.isfinite(v) and v > 0.0, f"{name} must be > 0, got {v!r}")
        for name in ("speed_taper_radps", "viscous_Nms_per_rad", "coulomb_Nm",
                     "coulomb_smoothing_radps", "quiescent_W"):
            v = getattr(self, name)
            require(math.isfinite(v) and v >= 0.0, f"{name} must be >= 0, got {v!r}")
        require(self.motor_efficiency <= 1.0, "motor_efficiency must be <= 1")

    @property
    def capacity_Nms(self) -> float:
        """Momentum at the speed limit, N m s (0.1 by default, Table X)."""
        return self.spin_inertia_kgm2 * self.max_speed_radps


# Compiled scalar laws: hinge_torque_Nm runs at every physics step, where numpy's (and
# Python's) per-call overhead on 3 wheels would dominate (DESIGN §7). The parameter vector
# (`law_parameters`):
P_TAU_MAX, P_SPEED_MAX, P_TAPER, P_VISCOUS, P_COULOMB, P_EPS = range(6)


def law_parameters(c: ReactionWheelConfig) -> np.ndarray:
    """The parameter vector of `motor_torque` and `friction_torque` for one wheel model."""
    return np.array([c.max_torque_Nm, c.max_speed_radps, c.speed_taper_radps,
                     c.viscous_Nms_per_rad, c.coulomb_Nm, c.coulomb_smoothing_radps])


@njit(cache=True)
def motor_torque(cmd, w, off, p):
    """The motor torque of one wheel: the command limited to ±τ_max, then, if it would raise
    |ω|, to τ_max clip((ω_max − |ω|)/taper, 0, 1) (a step at ω_max with no taper); 0 off."""
    if off:
        return 0.0
    tau_max = p[P_TAU_MAX]
    tau = min(max(cmd, -tau_max), tau_max)
    if tau * w > 0.0:  # raising |ω|: the speed limiter
        margin = p[P_SPEED_MAX] - abs(w)
        if p[P_TAPER] > 0.0:
            allowed = tau_max * min(max(margin / p[P_TAPER], 0.0), 1.0)
        else:
            allowed = tau_max if margin > 0.0 else 0.0
        tau = min(max(tau, -allowed), allowed)
    return tau


@njit(cache=True)
def friction_torque(w, p):
    """Friction of one wheel, ``b ω + c clip(ω/ε, −1, 1)`` (sign(ω) with ε = 0)."""
    eps = p[P_EPS]
    if eps > 0.0:
        s = min(max(w / eps, -1.0), 1.0)
    else:
        s = 1.0 if w > 0.0 else (-1.0 if w < 0.0 else 0.0)
    return p[P_VISCOUS] * w + p[P_COULOMB] * s


@njit(cache=True)
def _torques(cmd, w, off, stuck, p, which):
    """Per wheel: 0 motor, 1 friction, 2 hinge (motor − friction, 0 when stuck)."""
    out = np.empty(w.shape[0])
    for i in range(w.shape[0]):
        if which == 0:
            out[i] = motor_torque(cmd[i], w[i], off[i], p)
        elif which == 1:
            out[i] = friction_torque(w[i], p)
        else:
            out[i] = (0.0 if stuck[i] else
                      motor_torque(cmd[i], w[i], off[i], p) - friction_torque(w[i], p))
    return out


class ReactionWheels:
    """The wheel set: ``ReactionWheels(config, n_wheels=3)``; ``command(τ)``, then per physics
    step ``hinge_torque_Nm(ω)`` with the wheels' present speeds.

    >>> rw = ReactionWheels(ReactionWheelConfig())
    >>> rw.command(np.array([1e-3, 0.0, 0.0]))
    >>> float(rw.motor_torque_Nm(np.array([628.3185307179587, 0.0, 0.0]))[0])  # at the limit
    0.0
    """

    def __init__(self, config: ReactionWheelConfig, n_wheels: int = 3):
        self.config = c = config
        self.n = int(n_wheels)
        self._cmd = np.zeros(self.n)
        self._commanded = False
        self._stuck = np.zeros(self.n, dtype=bool)
        self._unpowered = np.zeros(self.n, dtype=bool)
        self._off = np.zeros(self.n, dtype=bool)  # stuck or unpowered
        self._any_stuck = False
        self._p = law_parameters(c)

    @property
    def stuck(self) -> np.ndarray:
        """Per wheel: the rotor is seized (the loop must lock its hinge)."""
        return self._stuck.copy()

    @property
    def unpowered(self) -> np.ndarray:
        return self._unpowered.copy()

    @property
    def command_Nm(self) -> np.ndarray:
        return self._cmd.copy()

    @property
    def motor_off(self) -> np.ndarray:
        """Per wheel: no motor torque (stuck or unpowered)."""
        return self._off.copy()

    @property
    def commanded(self) -> bool:
        """Some wheel has a non-zero torque command."""
        return self._commanded

    @property
    def any_stuck(self) -> bool:
        return self._any_stuck

    def command(self, tau_cmd_Nm: np.ndarray) -> None:
        """The flight software's torque command per wheel (on the rotor), held (ZOH)."""
        self._cmd = vec(tau_cmd_Nm, self.n, "wheel torque command")
        self._commanded = any(self._cmd.tolist())  # ndarray.any(): ~5 us in the loop

    def _speeds(self, speed_radps) -> np.ndarray:
        w = np.asarray(speed_radps, dtype=float)
        if w.shape != (self.n,):
            raise ValueError(f"need {self.n} wheel speeds, got {w.size}")
        return w

    def motor_torque_Nm(self, speed_radps: np.ndarray) -> np.ndarray:
        """The motor torque: the command limited by the torque and speed limits, zero for an
        unpowered or stuck wheel (`motor_torque`)."""
        return _torques(self._cmd, self._speeds(speed_radps), self._off, self._stuck, self._p, 0)

    def friction_torque_Nm(self, speed_radps: np.ndarray) -> np.ndarray:
        """Friction torque on the rotor, in the direction of ω (it is subtracted):
        ``b ω + c clip(ω/ε, −1, 1)`` (`friction_torque`)."""
        return _torques(self._cmd, self._speeds(speed_radps), self._off, self._stuck, self._p, 1)

    def hinge_torque_Nm(self, speed_radps: np.ndarray) -> np.ndarray:
        """What the plant applies at each wheel hinge: motor torque − friction (0 when
        stuck: the loop locks that hinge)."""
        return _torques(self._cmd, self._speeds(speed_radps), self._off, self._stuck, self._p, 2)

    def momentum_Nms(self, speed_radps: np.ndarray) -> np.ndarray:
        """J ω per wheel (relative to the bus), N m s."""
        return self.config.spin_inertia_kgm2 * self._speeds(speed_radps).copy()

    def power_W(self, speed_radps: np.ndarray) -> np.ndarray:
        """Electrical power per wheel, W."""
        c = self.config
        w = self._speeds(speed_radps)
        return c.quiescent_W + np.abs(self.motor_torque_Nm(w) * w) / c.motor_efficiency

    def inject_fault(self, kind: str | WheelFault, wheel: int | None = None) -> None:
        try:
            kind = WheelFault(kind)
        except ValueError:
            raise ValueError(f"unknown reaction-wheel fault {kind!r}; expected one of "
                             f"{[k.value for k in WheelFault]}") from None
        if kind is not WheelFault.CLEAR and wheel is None:
            raise ValueError(f"reaction-wheel fault {kind.value!r} needs wheel=0..{self.n - 1}")
        if wheel is not None and wheel not in range(self.n):
            raise ValueError(f"wheel must be in 0..{self.n - 1}, got {wheel!r}")
        idx = slice(None) if wheel is None else wheel
        if kind is WheelFault.CLEAR:
            self._stuck[idx] = False
            self._unpowered[idx] = False
        elif kind is WheelFault.STUCK:
            self._stuck[idx] = True
        else:
            self._unpowered[idx] = True
        self._any_stuck = bool(self._stuck.any())
        self._off = self._stuck | self._unpowered

    @property
    def faults(self) -> dict[str, list[int]]:
        return {"stuck": [int(i) for i in np.flatnonzero(self._stuck)],
                "unpowered": [int(i) for i in np.flatnonzero(self._unpowered)]}
