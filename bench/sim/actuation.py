"""Compiled per-physics-step actuation between task instants (DESIGN §4 zero-order hold).

While the torque rods are energised or decaying, or a wheel is commanded, every physics step
needs work before MuJoCo advances it:

- the rods' moment averaged over the step, m_tgt + (m - m_tgt) tau/dt (1 - e^(-dt/tau)), and
  the moment at its end, m_tgt + (m - m_tgt) e^(-dt/tau) (`TorqueRods.mean_moment_over`,
  `advance`); at the step where the flight software's rod-on time ends the target becomes
  what a zero command gives (faults kept: a stuck rod stays on);
- the true field at the step's midpoint, the environment stage's linear interpolation
  B(t_k) + (t - t_k)/T (B(t_k + T) - B(t_k)) (`EnvironmentStage.b_eci_at`), rotated into the
  present body attitude, and the rod torque m x B (`TorqueRods.torque_body_Nm`);
- the wheel hinge torques, motor minus friction, speed-limited, at the present wheel speeds
  (`reaction_wheels.motor_torque`, `friction_torque`);

all written to ``ctrl`` and held over the step. `advance_steps` does those steps and MuJoCo's
`mj_step` between them in one compiled call, from one stop of the loop to the next,
re-centring the co-moving frame every `plant.REBASE_STEPS` steps exactly as `Plant.step`
does, and records the truth after every step (the loop samples the sensors due between its
stops from it). In Python the same per-step work cost ~50 us a step against MuJoCo's ~10 us
(docs/performance.md).

`mj_step` is the C function of the library the mujoco package loaded (the same library, so
the same passive-force callback and timer as `mujoco.mj_step`); it is resolved by name, so
the kernel is cached on disk like the others. tests/test_actuation.py checks the compiled
steps against the same scheme written with the device models and `Plant.step`, bit for bit.
With a seized wheel the steps run in Python instead (`Actuation._advance_python`): its lock
needs MuJoCo's mass matrix.
"""

import math
from pathlib import Path

import llvmlite.binding as llvm
import mujoco
import numpy as np
from numba import types

from bench.astro.quaternion import q_conj, q_rotate
from bench.hardware.reaction_wheels import friction_torque, law_parameters, motor_torque
from bench.jit import njit
from bench.sim import gravity_kernel as gk
from bench.sim.environment_stage import EnvironmentStage
from bench.sim.plant import REBASE_STEPS


def _libmujoco() -> Path:
    found = sorted(Path(mujoco.__file__).parent.glob("libmujoco.so*"))
    if not found:
        raise RuntimeError(f"no libmujoco.so* next to {mujoco.__file__}")
    return found[-1]


llvm.load_library_permanently(str(_libmujoco()))
_mj_step = types.ExternalFunction("mj_step", types.void(types.voidptr, types.voidptr))

# Rod state vector (float64): moment now, target, the target after the rod-on time, tau.
R_M, R_TARGET, R_OFF_TARGET, R_TAU = 0, 3, 6, 9
N_ROD = 10
# Field interpolation (float64): t_k, T, B_eci(t_k), B_eci(t_k + T), tesla.
F_T0, F_PERIOD, F_B0, F_B1 = 0, 1, 2, 5
N_FIELD = 8
# A truth row after a step (float64): r_eci, v_eci, q_eci_body, w_body, rod moment, the
# CubeSat's r_eci, then the wheel speeds.
T_R, T_V, T_Q, T_W, T_M, T_RC, T_WS = 0, 3, 6, 10, 13, 16, 19


@njit(cache=True)
def _rebase(qpos, qvel, time, origin, bus_q, bus_v, free_q, free_v):
    """Re-centre the co-moving frame on the bus: `Plant._rebase` (same operations)."""
    dto = time - origin[gk.P_ORIGIN_T]
    for i in range(3):
        r_now = origin[gk.P_ORIGIN_R + i] + origin[gk.P_ORIGIN_V + i] * dto
        v_now = origin[gk.P_ORIGIN_V + i]
        dr = (r_now + qpos[bus_q + i]) - r_now
        dv = (v_now + qvel[bus_v + i]) - v_now
        for j in range(free_q.shape[0]):
            qpos[free_q[j] + i] -= dr
            qvel[free_v[j] + i] -= dv
        origin[gk.P_ORIGIN_R + i] = r_now + dr
        origin[gk.P_ORIGIN_V + i] = v_now + dv
    origin[gk.P_ORIGIN_T] = time


@njit(cache=True)
def _rods_active(rod):
    """`TorqueRods.active`: a non-zero target, or some |m| > 1e-9 A m^2 still decaying."""
    for i in range(3):
        if rod[R_TARGET + i] != 0.0 or abs(rod[R_M + i]) > 1e-9:
            return True
    return False


@njit(cache=True)
def _wheel_torques(qvel, ctrl, wheel_v, wheel_u, wheel_cmd, wheel_off, wheel_law):
    """Hinge torque per wheel at its present speed: motor - friction
    (`ReactionWheels.hinge_torque_Nm`, no seized wheel)."""
    for i in range(wheel_v.shape[0]):
        ws = qvel[wheel_v[i]]
        ctrl[wheel_u[i]] = (motor_torque(wheel_cmd[i], ws, wheel_off[i], wheel_law)
                            - friction_torque(ws, wheel_law))


@njit(cache=True)
def _rod_torque(k, dt, qpos, ctrl, bus_q, rod_u, rod, field, decay, ratio, rise):
    """Step k's rod torque m_mean x B_body into ``ctrl``; the moment moves on by dt."""
    m0, m1, m2 = rod[R_M], rod[R_M + 1], rod[R_M + 2]
    t0, t1, t2 = rod[R_TARGET], rod[R_TARGET + 1], rod[R_TARGET + 2]
    if rod[R_TAU] > 0.0:
        a0 = t0 + (m0 - t0) * ratio * rise
        a1 = t1 + (m1 - t1) * ratio * rise
        a2 = t2 + (m2 - t2) * ratio * rise
        rod[R_M], rod[R_M + 1], rod[R_M + 2] = (t0 + (m0 - t0) * decay,
                                                t1 + (m1 - t1) * decay,
                                                t2 + (m2 - t2) * decay)
    else:
        a0, a1, a2 = t0, t1, t2
        rod[R_M], rod[R_M + 1], rod[R_M + 2] = t0, t1, t2
    # B_eci at the step's midpoint, then into the body: q* (x) B (x) q (quaternion.q_rotate)
    f = ((k + 0.5) * dt - field[F_T0]) / field[F_PERIOD]
    vx = field[F_B0] + f * (field[F_B1] - field[F_B0])
    vy = field[F_B0 + 1] + f * (field[F_B1 + 1] - field[F_B0 + 1])
    vz = field[F_B0 + 2] + f * (field[F_B1 + 2] - field[F_B0 + 2])
    w, ux, uy, uz = qpos[bus_q + 3], -qpos[bus_q + 4], -qpos[bus_q + 5], -qpos[bus_q + 6]
    tx, ty, tz = 2.0 * (uy * vz - uz * vy), 2.0 * (uz * vx - ux * vz), 2.0 * (ux * vy - uy * vx)
    bx = vx + w * tx + (uy * tz - uz * ty)
    by = vy + w * ty + (uz * tx - ux * tz)
    bz = vz + w * tz + (ux * ty - uy * tx)
    ctrl[rod_u[0]] = a1 * bz - a2 * by
    ctrl[rod_u[1]] = a2 * bx - a0 * bz
    ctrl[rod_u[2]] = a0 * by - a1 * bx


@njit(cache=True)
def _record_row(row, qpos, qvel, time, origin, bus_q, bus_v, cube_q, wheel_v, rod):
    """The truth after a step (T_* layout): ECI position and velocity as `Plant.r_eci_m`,
    `v_eci_mps` (co-moving origin + MuJoCo state, same operations), attitude, rates, wheel
    speeds, rod moment, the CubeSat's ECI position (zeros without one)."""
    dto = time - origin[gk.P_ORIGIN_T]
    for i in range(3):
        r0 = origin[gk.P_ORIGIN_R + i] + origin[gk.P_ORIGIN_V + i] * dto
        row[T_R + i] = r0 + qpos[bus_q + i]
        row[T_V + i] = origin[gk.P_ORIGIN_V + i] + qvel[bus_v + i]
        row[T_W + i] = qvel[bus_v + 3 + i]
        row[T_M + i] = rod[R_M + i]
        row[T_RC + i] = r0 + qpos[cube_q + i] if cube_q >= 0 else 0.0
    for i in range(4):
        row[T_Q + i] = qpos[bus_q + 3 + i]
    for i in range(wheel_v.shape[0]):
        row[T_WS + i] = qvel[wheel_v[i]]


@njit(cache=True)
def advance_steps(model, data, n, k0, dt, starts, commanded, rod_off_step, qpos, qvel, ctrl,
                  time, origin, since_rebase, rebase_steps, bus_q, bus_v, cube_q, free_q,
                  free_v, rod_u, wheel_v, wheel_u, rod, field, wheel_cmd, wheel_off, wheel_law,
                  tape):
    """Physics steps k0 .. k0 + n - 1 (module docstring), the truth after each in ``tape``.

    ``starts[j]``: step k0 + j begins at a task instant (always at j = 0). From each such
    step to the next, as the loop decides per inter-instant interval: rod and wheel torques
    per step if the rods are active, a wheel is ``commanded`` or the rods' on-time ends in
    it; otherwise no rod torque and the wheel torques at the interval's start, held.
    ``model``/``data``: the mjModel*/mjData* addresses; ``time``: a view of mjData.time;
    ``origin``: the gravity callback's parameters (co-moving origin); ``since_rebase``: the
    plant's step count since its last re-centring (updated), re-centred at ``rebase_steps``;
    ``rod``: the rod state (R_*, moment updated); ``field``: the interpolation (F_*);
    ``rod_off_step``: the step at which the rod target becomes ``rod[R_OFF_TARGET]``
    (-1: none).
    """
    tau = rod[R_TAU]
    decay, ratio, rise = 0.0, 0.0, 0.0
    if tau > 0.0:
        decay, ratio, rise = math.exp(-dt / tau), tau / dt, -math.expm1(-dt / tau)
    per_step = False
    for j in range(n):
        k = k0 + j
        if starts[j]:
            end = j + 1
            while end < n and not starts[end]:
                end += 1
            per_step = commanded or _rods_active(rod) or k <= rod_off_step < k0 + end
            if not per_step:
                for i in range(3):
                    ctrl[rod_u[i]] = 0.0
                _wheel_torques(qvel, ctrl, wheel_v, wheel_u, wheel_cmd, wheel_off, wheel_law)
        if per_step:
            if k == rod_off_step:
                for i in range(3):
                    rod[R_TARGET + i] = rod[R_OFF_TARGET + i]
            _rod_torque(k, dt, qpos, ctrl, bus_q, rod_u, rod, field, decay, ratio, rise)
            _wheel_torques(qvel, ctrl, wheel_v, wheel_u, wheel_cmd, wheel_off, wheel_law)
        if since_rebase[0] >= rebase_steps:
            since_rebase[0] = 0
            _rebase(qpos, qvel, time[0], origin, bus_q, bus_v, free_q, free_v)
        _mj_step(model, data)
        since_rebase[0] += 1
        _record_row(tape[j], qpos, qvel, time[0], origin, bus_q, bus_v, cube_q, wheel_v, rod)


class Actuation:
    """The steps between task instants for one plant and its rods and wheels (`advance`)."""

    def __init__(self, plant, rods, wheels, dt_s: float):
        self.plant, self.rods, self.wheels, self.dt_s = plant, rods, wheels, dt_s
        d = plant.data
        self._law = law_parameters(wheels.config)
        self._rod = np.zeros(N_ROD)
        self._rod[R_TAU] = rods.config.time_constant_s
        self._field = np.zeros(N_FIELD)
        self._env_sample = None  # the environment sample `_field` holds
        self._tape = np.zeros((0, T_WS + len(plant._wheel_v)))
        cube_q = int(plant._cube_q) if plant.cubesat_id >= 0 else -1
        self._views = (d.qpos, d.qvel, d.ctrl, plant.time_view, plant._params,
                       plant.since_rebase, REBASE_STEPS, int(plant._bus_q), int(plant._bus_v),
                       cube_q, plant._free_q.astype(np.int64), plant._free_v.astype(np.int64),
                       plant._rod_u.astype(np.int64), plant._wheel_v.astype(np.int64),
                       plant._wheel_u.astype(np.int64))

    def advance(self, k0: int, k1: int, starts: np.ndarray, rod_off_step: int | None,
                env: EnvironmentStage) -> np.ndarray:
        """Steps k0 .. k1 - 1 (``starts`` as `advance_steps`) in the field of ``env``'s
        present sample; returns the truth after each step (rows T_*, valid until the next
        call). The rods' moment is written back to the rod model, and a `rod_off_step` in the
        interval is applied to it as a zero command."""
        n = k1 - k0
        if self._tape.shape[0] < n:
            self._tape = np.zeros((n, self._tape.shape[1]))
        tape = self._tape[:n]
        if self.wheels.any_stuck:
            self._advance_python(k0, k1, rod_off_step, env, tape)
            return tape
        rods, wheels, rod, field = self.rods, self.wheels, self._rod, self._field
        rod[R_M:R_M + 3] = rods.moment_body_Am2
        rod[R_TARGET:R_TARGET + 3] = rods.target_body_Am2
        off = -1 if rod_off_step is None or not k0 <= rod_off_step < k1 else rod_off_step
        if off >= 0:  # the zero command now; the kernel switches the target at `off`
            rods.command(np.zeros(3))
            rod[R_OFF_TARGET:R_OFF_TARGET + 3] = rods.target_body_Am2
        sample = env.sample
        if sample is not self._env_sample:
            self._env_sample = sample
            field[F_T0], field[F_PERIOD] = sample.t_s, env.period_s
            field[F_B0:F_B0 + 3] = sample.b_eci_T
            field[F_B1:F_B1 + 3] = sample.b_next_eci_T
        advance_steps(self.plant.model._address, self.plant.data._address, n, k0, self.dt_s,
                      starts, wheels.commanded, off, *self._views, rod, field,
                      wheels.command_Nm, wheels.motor_off, self._law, tape)
        rods.set_moment(rod[R_M:R_M + 3])
        return tape

    def _advance_python(self, k0: int, k1: int, rod_off_step: int | None,
                        env: EnvironmentStage, tape: np.ndarray) -> None:
        """The same steps in Python with the device models and `Plant.step`, a seized
        wheel's hinge locked after every step's torques (`Plant.lock_wheel`, which needs
        MuJoCo's mass matrix): the path with a seized wheel, and the compiled path's
        reference (tests/test_actuation.py)."""
        p, rods, wheels, dt = self.plant, self.rods, self.wheels, self.dt_s
        for k in range(k0, k1):
            if k == rod_off_step:
                rods.command(np.zeros(3))
            m_mean = rods.mean_moment_over(dt)
            rods.advance(dt)
            b_body = q_rotate(q_conj(p.q_eci_body), env.b_eci_at((k + 0.5) * dt))
            p.set_rod_torque(rods.torque_body_Nm(b_body, m_mean))
            p.set_wheel_torque(wheels.hinge_torque_Nm(p.wheel_speed_radps))
            for i in np.flatnonzero(wheels.stuck):
                p.lock_wheel(int(i))
            p.step(1)
            row = tape[k - k0]
            row[T_R:T_R + 3], row[T_V:T_V + 3] = p.r_eci_m, p.v_eci_mps
            row[T_Q:T_Q + 4], row[T_W:T_W + 3] = p.q_eci_body, p.w_body_radps
            row[T_M:T_M + 3] = rods.moment_body_Am2
            row[T_RC:T_RC + 3] = p.r_cubesat_eci_m if p.cubesat_id >= 0 else 0.0
            row[T_WS:] = p.wheel_speed_radps
