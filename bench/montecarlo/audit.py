"""Read back what a campaign run actually flies, from the running simulation's objects.

A known failure of Monte Carlo tools is a dispersion that is generated and logged but never
reaches the model. So each run records, for every dispersed key, the value found in the
objects that compute with it — the MuJoCo model and the plant's initial state, the
environment stage's disturbance model, the sensor and actuator objects' configs, the flight
software's config — in the key's file units, not the value the generator drew.
"""

import math

import mujoco
import numpy as np

from bench.astro.elements import rv_to_coe
from bench.astro.frames import R_eci_lvlh
from bench.astro.quaternion import R_to_q, euler321_from_q, q_conj, q_mul
from bench.scenario.fields import key_of
from bench.sim import names

DEG = math.pi / 180.0
RPM = 2.0 * math.pi / 60.0
R_EARTH_M = 6378137.0

# Environment keys that live in the disturbance model (bench.environment.disturbances)
_DISTURBANCE_FIELDS = {"residual_dipole_Am2": ("residual_dipole_body_Am2", 1.0),
                       "drag_coefficient": ("cd", 1.0)}


def _file_value(value, scale: float = 1.0):
    if isinstance(value, (tuple, list, np.ndarray)):
        return [float(v) / scale for v in value]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return value.value if hasattr(value, "value") else value
    return float(value) / scale


def _from_config(cfg, file_key: str):
    import dataclasses

    for f in dataclasses.fields(cfg):
        k = key_of(f, type(cfg))
        if k.name == file_key:
            return _file_value(getattr(cfg, f.name), k.scale)
    raise KeyError(file_key)


def _composite(model: mujoco.MjModel, data: mujoco.MjData):
    """Mass, CoM offset (bus axes) and inertia about the CoM (bus axes) of bus + wheels."""
    bus = model.body(names.BUS_BODY).id
    ids = [bus] + [model.body(n).id for n in names.WHEEL_BODIES]
    mass = float(sum(model.body_mass[i] for i in ids))
    com = sum(model.body_mass[i] * data.xipos[i] for i in ids) / mass
    R_bus = data.xmat[bus].reshape(3, 3)
    total = np.zeros((3, 3))
    for i in ids:
        rot = data.ximat[i].reshape(3, 3)
        d = data.xipos[i] - com
        total += rot @ np.diag(model.body_inertia[i]) @ rot.T
        total += model.body_mass[i] * (d @ d * np.eye(3) - np.outer(d, d))
    return mass, R_bus.T @ (com - data.xpos[bus]), R_bus.T @ total @ R_bus


def applied_value(sim, key_path: str, n_components: int | None = None):
    """The value of `key_path` (file units) as the simulation `sim` flies it (before `run`)."""
    section, _, rest = key_path.partition(".")
    p = sim.plant
    if section == "attitude":
        if rest == "rate_body_deg_s":
            return _file_value(p.w_body_radps, DEG)
        if rest == "wheel_speed_rpm":
            return _file_value(p.wheel_speed_radps, RPM)
        if rest == "euler321_deg":
            q_ref = R_to_q(R_eci_lvlh(p.r_eci_m, p.v_eci_mps)) \
                if sim.s.attitude.reference == "lvlh" else np.array([1.0, 0.0, 0.0, 0.0])
            return _file_value(euler321_from_q(q_mul(q_conj(q_ref), p.q_eci_body)), DEG)
    if section == "spacecraft":
        p.forward()
        mass, com, J = _composite(p.model, p.data)
        if rest == "mass_kg":
            return mass
        if rest == "com_offset_m":
            return _file_value(com)
        if rest == "inertia_kgm2":
            values = [J[0, 0], J[1, 1], J[2, 2], J[0, 1], J[0, 2], J[1, 2]]
            return _file_value(values[: n_components or 3])
    if section == "orbit":
        coe = rv_to_coe(p.r_eci_m, p.v_eci_mps)
        table = {"inclination_deg": coe.i_rad / DEG, "raan_deg": coe.raan_rad / DEG,
                 "eccentricity": coe.e, "semi_major_axis_km": coe.a_m / 1e3}
        if rest == "altitude_km" and coe.e < 1e-3:
            return float(np.linalg.norm(p.r_eci_m) - R_EARTH_M) / 1e3
        if rest in table:
            return float(table[rest])
    if section == "time" and rest == "epoch_utc":
        return sim.init.epoch.iso(0)
    if section == "environment":
        if rest in _DISTURBANCE_FIELDS:
            name, scale = _DISTURBANCE_FIELDS[rest]
            return _file_value(getattr(sim.env_stage.disturbance, name), scale)
        return _from_config(sim.env_stage.env, rest)
    if section == "sensors":
        sensor, _, field = rest.partition(".")
        if sensor in sim.devices.sensors:
            return _from_config(sim.devices.sensors[sensor].config, field)
    if section == "actuators":
        unit, _, field = rest.partition(".")
        obj = {"torque_rods": sim.devices.rods, "reaction_wheels": sim.devices.wheels}.get(unit)
        if obj is not None:
            return _from_config(obj.config, field)
    if section == "fsw" and rest.startswith("config."):
        cfg = getattr(sim.fsw, "c", None) or getattr(sim.fsw, "config", None)
        if cfg is not None:
            return _file_value(getattr(cfg, rest.removeprefix("config.")))
    raise KeyError(f"{key_path}: no read-back from the simulation for this key "
                   "(docs/montecarlo.md lists the keys that can be dispersed)")


_FIXED = {
    "attitude": {"rate_body_deg_s", "wheel_speed_rpm", "euler321_deg"},
    "spacecraft": {"mass_kg", "com_offset_m", "inertia_kgm2"},
    "orbit": {"inclination_deg", "raan_deg", "eccentricity", "semi_major_axis_km",
              "altitude_km"},
    "time": {"epoch_utc"},
}


def _config_has(cls, file_key: str) -> bool:
    import dataclasses

    return any(key_of(f, cls).name == file_key for f in dataclasses.fields(cls))


def auditable(key_path: str) -> bool:
    """Whether `applied_value` can read this key back (checked when the scenario loads)."""
    from bench.scenario import schema

    section, _, rest = key_path.partition(".")
    if section in _FIXED:
        return rest in _FIXED[section]
    if section == "environment":
        return rest in _DISTURBANCE_FIELDS or _config_has(schema.Environment, rest)
    if section in ("sensors", "actuators"):
        unit, _, fld = rest.partition(".")
        table = {"sensors": schema.Sensors, "actuators": schema.Actuators}[section]
        import dataclasses
        import typing

        hints = typing.get_type_hints(table)
        for f in dataclasses.fields(table):
            if key_of(f, table).name == unit and dataclasses.is_dataclass(hints[f.name]):
                return _config_has(hints[f.name], fld)
        return False
    return section == "fsw" and rest.startswith("config.") and len(rest) > len("config.")


def audit(sim, sampled: dict) -> dict:
    """{key: value read back} for every dispersed key (see module)."""
    out = {}
    for key_path, value in sampled.items():
        n = len(value) if isinstance(value, list) else None
        out[key_path] = applied_value(sim, key_path, n)
    return out


def mismatches(sampled: dict, applied: dict, rtol: float = 1e-6) -> list[str]:
    """Keys whose read-back differs from the drawn value (a dispersion that did not land)."""
    bad = []
    for k, v in sampled.items():
        a = applied.get(k)
        if isinstance(v, (int, float, list)) and not isinstance(v, bool):
            va, vb = np.atleast_1d(np.asarray(v, float)), np.atleast_1d(np.asarray(a, float))
            if va.shape != vb.shape or not np.allclose(va, vb, rtol=rtol, atol=1e-9):
                bad.append(k)
        elif v != a:
            bad.append(k)
    return bad
