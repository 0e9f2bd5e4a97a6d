"""The MuJoCo plant: the Prox-1 model, named access, and the gravity callback (DESIGN §4).

`Plant` owns one MjModel/MjData pair. State-dependent forces (central gravity, J2, gravity
gradient) are applied by the compiled passive-force callback in `gravity_kernel`, evaluated at
every RK4 stage. Commands are zero-order hold: `set_wheel_torque` and `set_rod_torque` write
``ctrl``, which MuJoCo holds over each `step`.

Free-joint conventions (mujoco 4.0.1): qpos = [r_world (3), q_world_body (4)], qvel =
[v_world (3), w_body (3)]; translational dofs are in the world frame, rotational dofs in the
body frame.

Co-moving frame. MuJoCo's world axes are the ECI (GCRF/J2000) axes, but its origin is not the
Earth's centre: it is a point that moves at constant velocity (an inertial frame, a Galilean
boost of ECI), re-centred on the bus between steps (`REBASE_STEPS`). The reason is precision:
at orbital speed MuJoCo's bias-force computation cancels terms of size m v^2 ~ 4e9 J and left
a spurious torque of ~1e-7 N m (the size of the gravity-gradient torque) on a body at rest,
spinning it up by 1e-6 rad/s per orbit (measured). In the co-moving frame velocities are a few
m/s and that error is gone. Rebasing shifts every free body by the same position and velocity,
which changes nothing physical. The accessors below return true ECI quantities.
"""

import ctypes
import weakref
from dataclasses import dataclass, replace
from pathlib import Path

import mujoco
import numpy as np
from numba import cfunc, types

from bench.astro.constants import J2_EARTH, MU_EARTH_M3PS2, R_EARTH_M
from bench.astro.vector import cross3
from bench.jit import njit
from bench.sim import gravity_kernel as gk
from bench.sim import names


@dataclass(frozen=True)
class GravityConfig:
    """Which state-dependent forces the callback applies, and the Earth constants used."""

    central: bool = True
    j2: bool = True
    gravity_gradient: bool = True
    mu_m3ps2: float = MU_EARTH_M3PS2
    j2_coeff: float = J2_EARTH
    r_earth_m: float = R_EARTH_M
    pole_eci: tuple[float, float, float] = (0.0, 0.0, 1.0)  # Earth's spin axis, unit, ECI


def load_spec(path: Path | str = names.MODEL_XML) -> mujoco.MjSpec:
    """Parse an MJCF file into an editable MjSpec (for variants: CoM offsets, locked wheels)."""
    return mujoco.MjSpec.from_file(str(path))


def lock_wheels(spec: mujoco.MjSpec) -> mujoco.MjSpec:
    """Weld the wheel rotors to the bus: delete their hinges and motors (a rigid spacecraft).

    Keyframes drop the wheel entries (qpos 7:10, qvel 6:9 of the Prox-1 model)."""
    n = len(names.WHEEL_JOINTS)
    for key in spec.keys:
        key.qpos = np.delete(np.asarray(key.qpos), np.s_[7:7 + n])
        key.qvel = np.delete(np.asarray(key.qvel), np.s_[6:6 + n])
    for name in names.WHEEL_MOTORS:
        spec.delete(spec.actuator(name))
    for name in names.WHEEL_JOINTS:
        spec.delete(spec.joint(name))
    return spec


def _kinematic_chains(model: mujoco.MjModel) -> np.ndarray:
    """Per body, the dofs whose motion moves it (the chain `mj_jac` walks), -1 padded."""
    chains = []
    for b in range(model.nbody):
        dofs = []
        body = b
        while body > 0 and model.body_dofnum[body] == 0:
            body = model.body_parentid[body]
        if body > 0:
            j = model.body_dofadr[body] + model.body_dofnum[body] - 1
            while j >= 0:
                dofs.append(j)
                j = model.dof_parentid[j]
        chains.append(dofs)
    width = max(1, max(len(c) for c in chains))
    table = -np.ones((model.nbody, width), dtype=np.int64)
    for b, dofs in enumerate(chains):
        table[b, : len(dofs)] = dofs
    return table


REBASE_STEPS = 100  # re-centre the co-moving frame at least every 100 steps (10 s at 0.1 s)


class _Slot:
    """One registry row tying an MjData to the callback; released when the plant goes away."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, params: np.ndarray):
        free = np.flatnonzero(gk.REGISTRY[:, gk.KEY_D] == 0)
        if free.size == 0:
            raise RuntimeError(f"more than {gk.MAX_PLANTS} plants alive in one process")
        self.index = int(free[0])
        # Keep every buffer the kernel reads alive as long as the slot is registered.
        self.chain = _kinematic_chains(model)
        self.rootid = np.ascontiguousarray(model.body_rootid, dtype=np.int32)
        self.params = params
        row = np.zeros(gk.SLOT_WORDS, dtype=np.int64)
        row[gk.NBODY] = model.nbody
        row[gk.XIPOS] = data.xipos.ctypes.data
        row[gk.XIMAT] = data.ximat.ctypes.data
        row[gk.SUBTREE_COM] = data.subtree_com.ctypes.data
        row[gk.CDOF] = data.cdof.ctypes.data
        row[gk.QFRC] = data.qfrc_passive.ctypes.data
        row[gk.MASS] = model.body_mass.ctypes.data
        row[gk.INERTIA] = model.body_inertia.ctypes.data
        row[gk.ROOTID] = self.rootid.ctypes.data
        row[gk.CHAIN] = self.chain.ctypes.data
        row[gk.MAXCHAIN] = self.chain.shape[1]
        row[gk.PARAMS] = params.ctypes.data
        # mjData.time sits just before mjData.energy in the struct (mjdata.h); check it.
        time_addr = data.energy.ctypes.data - 8
        saved = data.time
        data.time = 1234.5
        if np.ctypeslib.as_array((ctypes.c_double * 1).from_address(time_addr))[0] != 1234.5:
            raise RuntimeError("cannot locate mjData.time for the gravity callback")
        data.time = saved
        row[gk.TIME] = self.time_addr = time_addr
        row[gk.KEY_D] = data._address
        gk.REGISTRY[self.index] = row
        self._finalizer = weakref.finalize(self, _release, self.index)

    def release(self) -> None:
        self._finalizer()


def _release(index: int) -> None:
    gk.REGISTRY[index] = 0


@cfunc(types.float64())
def _no_clock():
    """MuJoCo timer callback that reads no clock (mjData.timer durations stay 0)."""
    return 0.0


def _install_callback() -> None:
    if mujoco.get_mjcb_passive() is not gk.CALLBACK.ctypes:
        mujoco.set_mjcb_passive(gk.CALLBACK.ctypes)
    # With no timer callback, mujoco 4.0.1 reads a clock around every pipeline stage for its
    # profiler (mjData.timer): ~20 % of a bare mj_step of this model on the 2-core machine
    # (docs/performance.md). Nothing in the bench reads mjData.timer; a timer set by the user
    # before the first Plant is kept.
    if mujoco.get_mjcb_time() is None:
        mujoco.set_mjcb_time(_no_clock.ctypes)


class Plant:
    """The spacecraft, its wheels and the CubeSat as MuJoCo bodies, with named access.

    >>> plant = Plant()
    >>> plant.reset_keyframe()
    >>> round(float(np.linalg.norm(plant.r_eci_m)) / 1e3, 3)
    6878.137
    """

    def __init__(
        self,
        model: mujoco.MjModel | None = None,
        gravity: GravityConfig = GravityConfig(),
    ):
        self.model = model if model is not None else mujoco.MjModel.from_xml_path(
            str(names.MODEL_XML))
        self.data = mujoco.MjData(self.model)
        self._params = np.zeros(gk.N_PARAMS)
        self.since_rebase = np.zeros(1, dtype=np.int64)  # steps since the last re-centring
        self.set_gravity(gravity)
        self._slot = _Slot(self.model, self.data, self._params)
        # mjData.time as a one-element view, for compiled code (bench.sim.actuation)
        self.time_view = np.ctypeslib.as_array(
            (ctypes.c_double * 1).from_address(self._slot.time_addr))
        _install_callback()
        m = self.model
        self.bus_id = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, names.BUS_BODY)
        bus_joint = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, names.BUS_JOINT)
        self._bus_q = m.jnt_qposadr[bus_joint]
        self._bus_v = m.jnt_dofadr[bus_joint]
        self.cubesat_id = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, names.CUBESAT_BODY)
        if self.cubesat_id >= 0:
            cj = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, names.CUBESAT_JOINT)
            self._cube_q = m.jnt_qposadr[cj]
            self._cube_v = m.jnt_dofadr[cj]
        self._wheel_q, self._wheel_v, wheel_u = [], [], []
        for jname, aname in zip(names.WHEEL_JOINTS, names.WHEEL_MOTORS, strict=True):
            j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, jname)
            if j >= 0:
                self._wheel_q.append(m.jnt_qposadr[j])
                self._wheel_v.append(m.jnt_dofadr[j])
                wheel_u.append(mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, aname))
        self._wheel_u = np.array(wheel_u, dtype=int)
        self._wheel_v = np.array(self._wheel_v, dtype=int)
        self._rod_u = np.array([mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, a)
                                for a in names.ROD_TORQUE_ACTUATORS], dtype=int)
        self._dist_u = np.array([mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, a)
                                 for a in names.DISTURBANCE_ACTUATORS], dtype=int)
        self._free_q = np.array([m.jnt_qposadr[j] for j in range(m.njnt)
                                 if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE], dtype=int)
        self._free_v = np.array([m.jnt_dofadr[j] for j in range(m.njnt)
                                 if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE], dtype=int)

    # -- configuration -------------------------------------------------------------------
    def set_gravity(self, gravity: GravityConfig) -> None:
        """Set the callback's flags and constants (read at every integrator stage)."""
        pole = np.asarray(gravity.pole_eci, dtype=float)
        pole = pole / np.linalg.norm(pole)
        p = self._params
        p[gk.P_MU] = gravity.mu_m3ps2
        p[gk.P_J2] = gravity.j2_coeff
        p[gk.P_RE] = gravity.r_earth_m
        p[gk.P_POLE_X:gk.P_POLE_Z + 1] = pole
        p[gk.P_GRAVITY_ON] = float(gravity.central)
        p[gk.P_J2_ON] = float(gravity.j2 and gravity.central)
        p[gk.P_GG_ON] = float(gravity.gravity_gradient)
        self.gravity = replace(gravity, pole_eci=tuple(pole))

    def close(self) -> None:
        """Unregister from the callback (also done automatically when garbage-collected)."""
        self._slot.release()

    # -- co-moving frame --------------------------------------------------------------------
    def _origin_now(self) -> tuple[np.ndarray, np.ndarray]:
        p = self._params
        r0 = p[gk.P_ORIGIN_R:gk.P_ORIGIN_R + 3]
        v0 = p[gk.P_ORIGIN_V:gk.P_ORIGIN_V + 3]
        return r0 + v0 * (self.data.time - p[gk.P_ORIGIN_T]), v0.copy()

    def _shift_origin(self, r_eci_m, v_eci_mps) -> None:
        """Move the co-moving frame's origin to (r, v) at the current time; the free bodies'
        qpos/qvel are shifted so that their ECI states are unchanged."""
        r_now, v_now = self._origin_now()
        dr = np.asarray(r_eci_m, dtype=float) - r_now
        dv = np.asarray(v_eci_mps, dtype=float) - v_now
        for q, v in zip(self._free_q, self._free_v, strict=True):
            self.data.qpos[q:q + 3] -= dr
            self.data.qvel[v:v + 3] -= dv
        p = self._params
        p[gk.P_ORIGIN_R:gk.P_ORIGIN_R + 3] = r_now + dr
        p[gk.P_ORIGIN_V:gk.P_ORIGIN_V + 3] = v_now + dv
        p[gk.P_ORIGIN_T] = self.data.time

    def _rebase(self) -> None:
        self.since_rebase[0] = 0
        q, v = self._bus_q, self._bus_v
        r_now, v_now = self._origin_now()
        self._shift_origin(r_now + self.data.qpos[q:q + 3], v_now + self.data.qvel[v:v + 3])

    def to_world_m(self, r_eci_m) -> np.ndarray:
        """ECI position -> MuJoCo world (co-moving) coordinates, for comparing with xpos."""
        return np.asarray(r_eci_m, dtype=float) - self._origin_now()[0]

    def to_eci_m(self, x_world_m) -> np.ndarray:
        """MuJoCo world (co-moving) position, e.g. ``data.site_xpos[i]`` -> ECI, m."""
        return self._origin_now()[0] + x_world_m

    # -- state -----------------------------------------------------------------------------
    def reset_keyframe(self, name: str = names.KEY_ORBIT) -> None:
        key = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_KEY, name)
        mujoco.mj_resetDataKeyframe(self.model, self.data, key)
        self._params[gk.P_ORIGIN_R:gk.P_ORIGIN_T + 1] = 0.0
        self._params[gk.P_ORIGIN_T] = self.data.time
        self._rebase()
        mujoco.mj_forward(self.model, self.data)

    def set_bus_state(self, r_eci_m, v_eci_mps, q_eci_body, w_body_radps) -> None:
        """Set the bus frame origin's position/velocity (ECI) and attitude/rate; other bodies
        keep their ECI states."""
        d, q, v = self.data, self._bus_q, self._bus_v
        self._shift_origin(r_eci_m, v_eci_mps)
        d.qpos[q:q + 3] = 0.0
        quat = np.asarray(q_eci_body, dtype=float)
        d.qpos[q + 3:q + 7] = quat / np.linalg.norm(quat)
        d.qvel[v:v + 3] = 0.0
        d.qvel[v + 3:v + 6] = w_body_radps

    def set_cubesat_state(self, r_eci_m, v_eci_mps, q_eci_cubesat, w_cubesat_radps) -> None:
        d, q, v = self.data, self._cube_q, self._cube_v
        r_now, v_now = self._origin_now()
        d.qpos[q:q + 3] = np.asarray(r_eci_m, dtype=float) - r_now
        d.qpos[q + 3:q + 7] = q_eci_cubesat
        d.qvel[v:v + 3] = np.asarray(v_eci_mps, dtype=float) - v_now
        d.qvel[v + 3:v + 6] = w_cubesat_radps

    def set_wheel_speed(self, speed_radps) -> None:
        """Wheel speeds relative to the bus, rad/s, about each rotor's spin axis."""
        self.data.qvel[self._wheel_v] = speed_radps

    def forward(self) -> None:
        """Recompute derived quantities (and passive forces) for the current state."""
        mujoco.mj_forward(self.model, self.data)

    @property
    def time_s(self) -> float:
        return float(self.data.time)

    @property
    def r_eci_m(self) -> np.ndarray:
        """ECI position of the bus frame origin (the nominal system CoM), m."""
        return self.to_eci_m(self.data.qpos[self._bus_q:self._bus_q + 3])

    @property
    def v_eci_mps(self) -> np.ndarray:
        return self._origin_now()[1] + self.data.qvel[self._bus_v:self._bus_v + 3]

    def bus_state(self) -> tuple[np.ndarray, ...]:
        """(`r_eci_m`, `v_eci_mps`, `q_eci_body`, `w_body_radps`, `wheel_speed_radps`) in one
        compiled call, the same doubles as the properties."""
        d = self.data
        return _bus_state(d.qpos, d.qvel, self._params, d.time, self._bus_q, self._bus_v,
                          self._wheel_v)

    @property
    def q_eci_body(self) -> np.ndarray:
        return self.data.qpos[self._bus_q + 3:self._bus_q + 7].copy()

    @property
    def w_body_radps(self) -> np.ndarray:
        return self.data.qvel[self._bus_v + 3:self._bus_v + 6].copy()

    @property
    def wheel_speed_radps(self) -> np.ndarray:
        return self.data.qvel[self._wheel_v].copy()

    @property
    def r_cubesat_eci_m(self) -> np.ndarray:
        return self.to_eci_m(self.data.qpos[self._cube_q:self._cube_q + 3])

    @property
    def v_cubesat_eci_mps(self) -> np.ndarray:
        return self._origin_now()[1] + self.data.qvel[self._cube_v:self._cube_v + 3]

    @property
    def q_eci_cubesat(self) -> np.ndarray:
        return self.data.qpos[self._cube_q + 3:self._cube_q + 7].copy()

    def spacecraft_angular_momentum_eci_Nms(self) -> np.ndarray:
        """Total angular momentum of bus + wheels about their common CoM, ECI (N m s)."""
        mujoco.mj_forward(self.model, self.data)
        mujoco.mj_subtreeVel(self.model, self.data)
        return self.data.subtree_angmom[self.bus_id].copy()

    def gravity_torque_about_com_body_Nm(self) -> np.ndarray:
        """Gravity torque (gravity gradient + tidal) on bus + wheels about their CoM, body
        axes, from the callback's generalised forces at the current derived state (call
        `forward()` first). The rotation dofs carry the moment about the bus origin o; the
        moment about the CoM c is that minus (c - o) x F."""
        d, v, b = self.data, self._bus_v, self.bus_id
        R = d.xmat[b].reshape(3, 3)
        arm_body = R.T @ (d.subtree_com[b] - d.xpos[b])
        force_body = R.T @ d.qfrc_passive[v:v + 3]
        return d.qfrc_passive[v + 3:v + 6] - cross3(arm_body, force_body)

    def external_torque_body_Nm(self) -> np.ndarray:
        """Gravity-gradient (and tidal) torque on the spacecraft about the bus origin, body
        axes, at the current state: the callback's generalised force on the bus rotation dofs.
        Call `forward()` first if the state was set by hand."""
        v = self._bus_v
        return self.data.qfrc_passive[v + 3:v + 6].copy()

    # -- commands (zero-order hold through ctrl) ---------------------------------------------
    def set_wheel_torque(self, tau_Nm) -> None:
        """Motor torque on each rotor about its spin axis (reaction on the bus), N m."""
        self.data.ctrl[self._wheel_u] = tau_Nm

    def set_rod_torque(self, tau_body_Nm) -> None:
        """Magnetorquer torque m x B on the bus, body axes, N m."""
        self.data.ctrl[self._rod_u] = tau_body_Nm

    def set_disturbance_torque(self, tau_body_Nm) -> None:
        """Environmental disturbance torque (aero, SRP, residual dipole), body axes, N m."""
        self.data.ctrl[self._dist_u] = tau_body_Nm

    @property
    def rod_torque_body_Nm(self) -> np.ndarray:
        return self.data.ctrl[self._rod_u].copy()

    @property
    def wheel_hinge_torque_Nm(self) -> np.ndarray:
        return self.data.ctrl[self._wheel_u].copy()

    def lock_wheel(self, i: int) -> None:
        """Seize wheel i: its relative speed goes to zero and its momentum passes to the
        spacecraft (total angular momentum conserved), as an instantaneous rigid lock."""
        mujoco.mj_forward(self.model, self.data)
        mujoco.mj_subtreeVel(self.model, self.data)
        h_before = self.data.subtree_angmom[self.bus_id].copy()
        self.data.qvel[self._wheel_v[i]] = 0.0
        mujoco.mj_forward(self.model, self.data)
        mujoco.mj_subtreeVel(self.model, self.data)
        dh_world = h_before - self.data.subtree_angmom[self.bus_id]
        M = np.zeros((self.model.nv, self.model.nv))
        mujoco.mj_fullM(self.model, self.data, M)
        v = self._bus_v
        R = self.data.xmat[self.bus_id].reshape(3, 3)
        I_body = M[v + 3:v + 6, v + 3:v + 6]
        self.data.qvel[v + 3:v + 6] += np.linalg.solve(I_body, R.T @ dh_world)

    def step(self, n: int = 1) -> None:
        """Advance n physics steps (RK4, the model's timestep), re-centring the co-moving
        frame on the bus at least every `REBASE_STEPS` steps."""
        while n > 0:
            if self.since_rebase[0] >= REBASE_STEPS:
                self._rebase()
            k = min(n, REBASE_STEPS - int(self.since_rebase[0]))
            mujoco.mj_step(self.model, self.data, nstep=k)
            self.since_rebase[0] += k
            n -= k


@njit(cache=True)
def _bus_state(qpos, qvel, params, time_s, bus_q, bus_v, wheel_v):
    """`Plant.bus_state`: the co-moving origin ``r0 + v0 (t − t0)`` plus the bus's world
    position, ``v0`` plus its world velocity, its attitude, rate and the wheel speeds."""
    r0 = params[gk.P_ORIGIN_R:gk.P_ORIGIN_R + 3]
    v0 = params[gk.P_ORIGIN_V:gk.P_ORIGIN_V + 3]
    return (r0 + v0 * (time_s - params[gk.P_ORIGIN_T]) + qpos[bus_q:bus_q + 3],
            v0 + qvel[bus_v:bus_v + 3], qpos[bus_q + 3:bus_q + 7].copy(),
            qvel[bus_v + 3:bus_v + 6].copy(), qvel[wheel_v])
