"""Build the plant and its initial state from a scenario (model edits through MjSpec)."""

from dataclasses import dataclass

import mujoco
import numpy as np

from bench.astro.elements import ClassicalElements, coe_to_rv
from bench.astro.frames import R_eci_lvlh, pole_eci, w_lvlh_eci_eci_radps
from bench.astro.quaternion import R_to_q, q_from_euler321, q_mul
from bench.astro.time import Epoch
from bench.scenario.errors import ScenarioError
from bench.scenario.schema import Scenario
from bench.sim import names
from bench.sim.plant import GravityConfig, Plant, load_spec


@dataclass(frozen=True)
class InitialState:
    epoch: Epoch
    r_eci_m: np.ndarray
    v_eci_mps: np.ndarray
    q_eci_body: np.ndarray
    w_body_radps: np.ndarray
    wheel_speed_radps: np.ndarray


def inertia_matrix(values) -> np.ndarray:
    """[Ixx, Iyy, Izz] or [Ixx, Iyy, Izz, Ixy, Ixz, Iyz] -> symmetric 3x3 (products as in
    MuJoCo's fullinertia: the off-diagonal matrix entries)."""
    full = np.diag(np.asarray(values[:3], dtype=float))
    if len(values) == 6:
        full[0, 1] = full[1, 0] = values[3]
        full[0, 2] = full[2, 0] = values[4]
        full[1, 2] = full[2, 1] = values[5]
    return full


def _parallel(m: float, p: np.ndarray) -> np.ndarray:
    return m * (p @ p * np.eye(3) - np.outer(p, p))


def set_mass_properties(spec: mujoco.MjSpec, inertia_kgm2: np.ndarray, mass_kg: float,
                        com_offset_m: np.ndarray, file: str = "<scenario>") -> None:
    """Set the hub so that bus + rotors have the given total inertia (about the system CoM,
    body axes), total mass, and system CoM offset from the bus origin."""
    base = spec.compile()
    data = mujoco.MjData(base)
    mujoco.mj_forward(base, data)  # bus at the origin with identity attitude
    rotors = [base.body(n).id for n in names.WHEEL_BODIES]
    m_rotors = sum(base.body_mass[i] for i in rotors)
    m_hub = mass_kg - m_rotors
    if m_hub <= 0:
        raise ScenarioError(file, "spacecraft.mass_kg", f"expected more than the rotors' "
                                                        f"{m_rotors:g} kg")
    c = np.asarray(com_offset_m, dtype=float)
    hub_com = (mass_kg * c - sum(base.body_mass[i] * data.xipos[i] for i in rotors)) / m_hub
    rest = _parallel(m_hub, hub_com - c)
    for i in rotors:
        R = data.ximat[i].reshape(3, 3)
        rest += R @ np.diag(base.body_inertia[i]) @ R.T + _parallel(base.body_mass[i],
                                                                    data.xipos[i] - c)
    hub = np.asarray(inertia_kgm2, dtype=float) - rest
    eig = np.linalg.eigvalsh(hub)
    if eig.min() <= 0 or eig[0] + eig[1] < eig[2]:
        raise ScenarioError(file, "spacecraft.inertia_kgm2", "expected a total inertia larger "
                            "than the wheel rotors' own contribution (hub inertia not physical)")
    bus = spec.body(names.BUS_BODY)
    bus.mass = m_hub
    bus.ipos = hub_com
    bus.fullinertia = [hub[0, 0], hub[1, 1], hub[2, 2], hub[0, 1], hub[0, 2], hub[1, 2]]


def build_model(s: Scenario, file: str = "<scenario>") -> tuple[mujoco.MjModel, str]:
    """The scenario's model and its MJCF text (attached to the MCAP log)."""
    spec = load_spec()
    spec.option.timestep = s.time.physics_step_s
    rw = s.actuators.reaction_wheels
    hinge_limit = 1.05 * (rw.max_torque_Nm + rw.coulomb_Nm + rw.viscous_Nms_per_rad
                          * rw.max_speed_radps)
    for body, motor in zip(names.WHEEL_BODIES, names.WHEEL_MOTORS, strict=True):
        rotor = spec.body(body)  # spin axis = rotor z: the wheel model's inertia, in MuJoCo
        rotor.inertia = [rotor.inertia[0], rotor.inertia[1], rw.spin_inertia_kgm2]
        spec.actuator(motor).ctrlrange = [-hinge_limit, hinge_limit]
    if not s.cubesat.enabled:
        for key in spec.keys:  # drop the CubeSat's 7 qpos / 6 qvel entries
            key.qpos = np.asarray(key.qpos)[:-7]
            key.qvel = np.asarray(key.qvel)[:-6]
        spec.delete(spec.body(names.CUBESAT_BODY))
    set_mass_properties(spec, inertia_matrix(s.spacecraft.inertia_kgm2), s.spacecraft.mass_kg,
                        np.asarray(s.spacecraft.com_offset_m), file)
    model = spec.compile()
    return model, spec.to_xml()


def initial_state(s: Scenario) -> InitialState:
    epoch = Epoch.from_iso(s.time.epoch_utc)
    o = s.orbit
    if o.r_eci_m is not None:
        r, v = np.asarray(o.r_eci_m, dtype=float), np.asarray(o.v_eci_mps, dtype=float)
    else:
        a = o.semi_major_axis_m if o.semi_major_axis_m is not None else 6378137.0 + o.altitude_m
        r, v = coe_to_rv(ClassicalElements(a, o.eccentricity, o.inclination_rad, o.raan_rad,
                                           o.arg_perigee_rad, o.true_anomaly_rad))
    q_ref_body = q_from_euler321(*s.attitude.euler321_rad)
    if s.attitude.reference == "lvlh":
        q = q_mul(R_to_q(R_eci_lvlh(r, v)), q_ref_body)
    else:
        q = q_ref_body
    return InitialState(epoch, r, v, q, np.asarray(s.attitude.rate_body_radps, dtype=float),
                        np.asarray(s.attitude.wheel_speed_radps, dtype=float))


def gravity_config(s: Scenario, epoch: Epoch) -> GravityConfig:
    e = s.environment
    return GravityConfig(central=e.gravity, j2=e.j2, gravity_gradient=e.gravity_gradient,
                         pole_eci=tuple(pole_eci(epoch)))


def build_plant(s: Scenario, file: str = "<scenario>") -> tuple[Plant, InitialState, str]:
    """The plant for scenario `s` set to its initial state, and the model's MJCF text."""
    init = initial_state(s)
    model, xml = build_model(s, file)
    plant = Plant(model, gravity=gravity_config(s, init.epoch))
    plant.set_bus_state(init.r_eci_m, init.v_eci_mps, init.q_eci_body, init.w_body_radps)
    plant.set_wheel_speed(init.wheel_speed_radps)
    if s.cubesat.enabled:
        R = R_eci_lvlh(init.r_eci_m, init.v_eci_mps)
        dr = R @ np.asarray(s.cubesat.offset_lvlh_m)
        w = w_lvlh_eci_eci_radps(init.r_eci_m, init.v_eci_mps)
        dv = R @ np.asarray(s.cubesat.velocity_lvlh_mps) + np.cross(w, dr)
        plant.set_cubesat_state(init.r_eci_m + dr, init.v_eci_mps + dv, init.q_eci_body,
                                [0.0, 0.0, 0.0])
    plant.forward()
    return plant, init, xml
