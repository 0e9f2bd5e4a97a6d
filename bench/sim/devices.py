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


def build_devices(s: Scenario, model: mujoco.MjModel) -> Devices:
    """Sensors get independent streams spawned from the scenario seed (one per sensor name,
    so adding a sensor does not change the others' noise)."""
    seeds = np.random.SeedSequence(s.scenario.seed).spawn(len(SENSOR_NAMES))
    rng = {name: np.random.default_rng(seq) for name, seq in zip(SENSOR_NAMES, seeds,
                                                                  strict=True)}
    cfg = s.sensors
    makers = {
        "magnetometer": lambda: Magnetometer(cfg.magnetometer, rng["magnetometer"],
                                             rod_geometry_from_model(model)),
        "star_tracker": lambda: StarTracker(cfg.star_tracker, rng["star_tracker"],
                                            site_mount(model, names.STAR_TRACKER_SITE)),
        "gps": lambda: Gps(cfg.gps, rng["gps"]),
        "sun_sensor": lambda: SunSensor(cfg.sun_sensor, rng["sun_sensor"],
                                        site_mount(model, names.SUN_SENSOR_SITE)),
        "wheel_tach": lambda: WheelTach(cfg.wheel_tach, rng["wheel_tach"]),
        "target_los": lambda: TargetLos(cfg.target_los, rng["target_los"],
                                        site_mount(model, names.IMAGER_SITES[0])),
    }
    sensors = {name: makers[name]() for name in SENSOR_NAMES if name in cfg.enabled}
    return Devices(sensors, TorqueRods(s.actuators.torque_rods),
                   ReactionWheels(s.actuators.reaction_wheels))
