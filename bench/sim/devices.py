"""The scenario's sensors and actuators, each with its own seeded random generator."""

from dataclasses import dataclass

import mujoco
import numpy as np

from bench.hardware import (
    Gps,
    Magnetometer,
    ReactionWheels,
    StarTracker,
    SunSensor,
    TargetLos,
    TorqueRods,
    WheelTach,
    rod_geometry_from_model,
    site_mount,
)
from bench.scenario.schema import SENSOR_NAMES, Scenario
from bench.sim import names


@dataclass
class Devices:
    sensors: dict  # name -> sensor model, in SENSOR_NAMES order
    rods: TorqueRods
    wheels: ReactionWheels


def make_sensor(name: str, config, rng: np.random.Generator, model: mujoco.MjModel | None = None):
    """One sensor model; mounts from `model` (default: the Prox-1 model's sites)."""
    if name == "magnetometer":
        return Magnetometer(config, rng, rod_geometry_from_model(model))
    if name == "gps":
        return Gps(config, rng)
    if name == "wheel_tach":
        return WheelTach(config, rng)
    site = {"star_tracker": names.STAR_TRACKER_SITE, "sun_sensor": names.SUN_SENSOR_SITE,
            "target_los": names.IMAGER_SITES[0]}[name]
    mount = None if model is None else site_mount(model, site)
    cls = {"star_tracker": StarTracker, "sun_sensor": SunSensor, "target_los": TargetLos}[name]
    return cls(config, rng, mount)


def build_devices(s: Scenario, model: mujoco.MjModel) -> Devices:
    """Sensors get independent streams spawned from the scenario seed (one per sensor name,
    so adding a sensor does not change the others' noise)."""
    seeds = np.random.SeedSequence(s.scenario.seed).spawn(len(SENSOR_NAMES))
    rng = {name: np.random.default_rng(seq) for name, seq in zip(SENSOR_NAMES, seeds,
                                                                  strict=True)}
    cfg = s.sensors
    sensors = {name: make_sensor(name, getattr(cfg, name), rng[name], model)
               for name in SENSOR_NAMES if name in cfg.enabled}
    return Devices(sensors, TorqueRods(s.actuators.torque_rods),
                   ReactionWheels(s.actuators.reaction_wheels))
