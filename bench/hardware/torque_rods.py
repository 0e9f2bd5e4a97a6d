"""Magnetic torque rods (paper Table VIII): three orthogonal rods along body x, y, z.

- **Saturation**: each rod gives at most ``max_dipole_Am2`` (10 A m², Table VIII). By default
  a command outside the limit is scaled as a whole, ``m = m_cmd · m_max / max_i |m_cmd,i|``,
  which keeps its direction (and so the direction of the torque m × B); ``"clip"`` clips each
  axis on its own instead.
- **Dynamics**: the moment follows the (limited) target with a first-order lag, exactly
  ``m(t + dt) = m_tgt + (m(t) − m_tgt) e^{−dt/τ}`` (the L/R response of the coil; the core's
  hysteresis and remanence are not modelled). τ = 50 ms by default: an assumption, the rod's
  inductance is not in the paper.
- **Torque**: ``τ = m × B`` with the true field in body axes (``torque_body_Nm``). The loop
  holds it per physics step (DESIGN §4); ``mean_moment_over(dt)`` is the exact average of
  the moment over a step, for a loop that wants it.
- **PWM** (``pwm_period_s`` > 0): a driver switching each rod between 0 and ±full current
  with an on fraction ``d_i = |m_tgt,i| / m_max`` (quantised to ``pwm_levels`` steps if > 0).
  The model keeps only the average over a PWM cycle: for a linear first-order coil in
  periodic steady state, the cycle average of the moment equals the average of the drive,
  ``d_i m_max sign`` — exactly, whatever τ. The ripple inside a cycle (and its ripple in the
  magnetometer's contamination field) is not represented, so the PWM period should be much
  shorter than the physics step.
- **Power**: a resistive coil dissipates I²R, so with linear current drive
  ``P = P_full Σ (m_i/m_max)²`` (1 W per rod at full dipole, Table VIII), from the actual
  moment. With PWM the rod carries full current while on: ``P = P_full Σ d_i``.

Faults (``inject_fault(kind, axis=i)``): ``"dead"`` (open coil: that rod's target is 0),
``"stuck"`` (its driver freezes at the present target), ``"reversed"`` (polarity wired
backwards, which the functional test of Table XIV looks for), and ``"clear"`` (``axis``
omitted: all rods).
"""

import math
from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from bench.astro.vector import cross3
from bench.hardware.common import require, vec
from bench.jit import njit


class Saturation(StrEnum):
    SCALE = "scale"  # scale the whole vector: direction kept
    CLIP = "clip"  # clip each axis


class RodFault(StrEnum):
    DEAD = "dead"
    STUCK = "stuck"
    REVERSED = "reversed"
    CLEAR = "clear"


@dataclass(frozen=True)
class TorqueRodConfig:
    max_dipole_Am2: float = 10.0  # Table VIII: 10 A m² per rod
    time_constant_s: float = 0.05  # assumption: coil L/R, 50 ms
    saturation: Saturation = Saturation.SCALE
    power_full_W: float = 1.0  # Table VIII: 1 W per rod (at full dipole, assumed)
    pwm_period_s: float = 0.0  # 0: linear current drive (default); > 0: PWM
    pwm_levels: int = 0  # duty-cycle resolution in steps of 1/levels; 0 = continuous

    def __post_init__(self):
        for name in ("max_dipole_Am2", "time_constant_s", "power_full_W", "pwm_period_s"):
            v = getattr(self, name)
            require(math.isfinite(v) and v >= 0.0, f"{name} must be >= 0, got {v!r}")
        require(self.max_dipole_Am2 > 0.0, "max_dipole_Am2 must be > 0")
        require(self.pwm_levels >= 0 and int(self.pwm_levels) == self.pwm_levels,
                "pwm_levels must be a non-negative integer")
        object.__setattr__(self, "saturation", Saturation(self.saturation))


_NO_DUTY = np.zeros(3)  # the duties without PWM (read only)
_NO_DUTY.flags.writeable = False


@njit(cache=True)
def _target(m_cmd, m_max, clip, pwm, pwm_levels, reversed_, dead):
    """`TorqueRods.target_for` before stuck rods, compiled: the limit ±m_max per axis
    (clipped per axis, or the whole vector scaled, its direction kept), the PWM duty's
    resolution, reversed and dead rods."""
    if clip:
        m = np.minimum(np.maximum(m_cmd, -m_max), m_max)
    else:
        peak = np.max(np.abs(m_cmd))
        m = m_cmd * (m_max / peak) if peak > m_max else m_cmd.copy()
    if pwm:
        d = np.abs(m) / m_max
        if pwm_levels:
            d = np.rint(d * pwm_levels) / pwm_levels
        m = np.sign(m) * d * m_max
    m = np.where(reversed_, -m, m)
    return np.where(dead, 0.0, m)


class TorqueRods:
    """Three rods: ``TorqueRods(config)``; ``command(m)``, ``advance(dt)``, ``torque_body_Nm(b)``.

    >>> rods = TorqueRods(TorqueRodConfig())
    >>> rods.command(np.array([20.0, 5.0, 0.0]))  # scaled to the limit, direction kept
    array([10. ,  2.5,  0. ])
    """

    N_RODS = 3

    def __init__(self, config: TorqueRodConfig,
                 moment_body_Am2: np.ndarray | None = None):
        self.config = config
        self._m = np.zeros(3) if moment_body_Am2 is None else vec(moment_body_Am2, 3, "moment")
        self._cmd = np.zeros(3)  # the flight software's command, as received
        self._target = np.zeros(3)  # what the coils are driven to (after limits, faults)
        self._duty = np.zeros(3)
        self._dead = np.zeros(3, dtype=bool)
        self._reversed = np.zeros(3, dtype=bool)
        self._stuck: dict[int, float] = {}
        # `_target`'s arguments from the (frozen) config
        self._limits = (config.max_dipole_Am2, config.saturation is Saturation.CLIP,
                        config.pwm_period_s > 0.0, config.pwm_levels)

    # ---- state ---------------------------------------------------------------------------

    @property
    def moment_body_Am2(self) -> np.ndarray:
        """The actual moments now (for the torque and the magnetometer's contamination)."""
        return self._m.copy()

    @property
    def target_body_Am2(self) -> np.ndarray:
        """The moment the rods are driven towards (the limited command, after faults)."""
        return self._target.copy()

    @property
    def active(self) -> bool:
        """Driven (a non-zero target) or still decaying (some |m| > 1e-9 A m²): the torque
        m × B must be evaluated per physics step."""
        return bool(self._target.any() or (np.abs(self._m) > 1e-9).any())

    @property
    def duty(self) -> np.ndarray:
        """PWM on fractions per rod (zeros without PWM)."""
        return self._duty.copy()

    # ---- command and dynamics ------------------------------------------------------------

    def command(self, m_cmd_body_Am2: np.ndarray) -> np.ndarray:
        """Set the dipole command (held until the next one); return the target moment."""
        self._cmd = vec(m_cmd_body_Am2, 3, "dipole command")
        self._update_target()
        return self.target_body_Am2

    def target_for(self, m_cmd_body_Am2: np.ndarray) -> np.ndarray:
        """The target a command would give (limits, PWM, faults), without applying it."""
        return self._target_of(vec(m_cmd_body_Am2, 3, "dipole command"))

    def _target_of(self, m_cmd: np.ndarray) -> np.ndarray:
        m = _target(m_cmd, *self._limits, self._reversed, self._dead)
        for axis, held in self._stuck.items():
            m[axis] = held
        return m

    def _update_target(self) -> None:
        c = self.config
        self._target = m = self._target_of(self._cmd)  # the command is checked already
        self._duty = np.abs(m) / c.max_dipole_Am2 if c.pwm_period_s > 0.0 else _NO_DUTY

    def moment_after(self, dt_s: float) -> np.ndarray:
        """The moment after ``dt_s`` with the present target (no state change)."""
        require(dt_s >= 0.0, f"dt_s must be >= 0, got {dt_s}")
        tau = self.config.time_constant_s
        if tau == 0.0:
            return self._target.copy()
        return self._target + (self._m - self._target) * math.exp(-dt_s / tau)

    def mean_moment_over(self, dt_s: float) -> np.ndarray:
        """The exact time average of the moment over the next ``dt_s``:
        ``m_tgt + (m − m_tgt) τ/dt (1 − e^{−dt/τ})``."""
        require(dt_s > 0.0, f"dt_s must be > 0, got {dt_s}")
        tau = self.config.time_constant_s
        if tau == 0.0:
            return self._target.copy()
        return self._target + (self._m - self._target) * (tau / dt_s) * -math.expm1(-dt_s / tau)

    def advance(self, dt_s: float) -> np.ndarray:
        """Move the moment on by ``dt_s``; return it."""
        self._m = self.moment_after(dt_s)
        return self.moment_body_Am2

    def set_moment(self, moment_body_Am2: np.ndarray) -> None:
        """The moment after an interval integrated elsewhere with the same law (the compiled
        per-step path, bench.sim.actuation)."""
        self._m = vec(moment_body_Am2, 3, "moment")

    # ---- outputs -------------------------------------------------------------------------

    def torque_body_Nm(self, b_body_T: np.ndarray,
                       moment_body_Am2: np.ndarray | None = None) -> np.ndarray:
        """``m × B`` (N m, body), with the actual moment unless one is given."""
        m = self._m if moment_body_Am2 is None else moment_body_Am2
        return cross3(m, b_body_T)

    def power_W(self) -> float:
        """Electrical power: P_full Σ (m_i/m_max)² (linear drive), P_full Σ d_i (PWM)."""
        c = self.config
        if c.pwm_period_s > 0.0:
            return c.power_full_W * float(np.sum(self._duty))
        x, y, z = (m / c.max_dipole_Am2 for m in self._m.tolist())
        return c.power_full_W * ((x * x + y * y) + z * z)  # np.sum's order for three terms

    # ---- faults --------------------------------------------------------------------------

    def inject_fault(self, kind: str | RodFault, axis: int | None = None) -> None:
        try:
            kind = RodFault(kind)
        except ValueError:
            raise ValueError(f"unknown torque-rod fault {kind!r}; expected one of "
                             f"{[k.value for k in RodFault]}") from None
        if kind is not RodFault.CLEAR and axis is None:
            raise ValueError(f"torque-rod fault {kind.value!r} needs axis=0, 1 or 2")
        if axis is not None and axis not in (0, 1, 2):
            raise ValueError(f"axis must be 0, 1 or 2, got {axis!r}")
        axes = range(3) if axis is None else (axis,)
        if kind is RodFault.CLEAR:
            for a in axes:
                self._dead[a] = self._reversed[a] = False
                self._stuck.pop(a, None)
        elif kind is RodFault.DEAD:
            self._dead[axis] = True
        elif kind is RodFault.REVERSED:
            self._reversed[axis] = True
        else:
            self._stuck.setdefault(axis, float(self._target[axis]))
        self._update_target()

    @property
    def faults(self) -> dict[str, list[int]]:
        return {"dead": [int(a) for a in np.flatnonzero(self._dead)],
                "reversed": [int(a) for a in np.flatnonzero(self._reversed)],
                "stuck": sorted(self._stuck)}
