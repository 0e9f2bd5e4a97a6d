"""Sensor and actuator models (DESIGN §3: sensors -> flight software -> actuators).

Sensors are built as ``Sensor(config, rng, geometry...)`` and sampled with
``sample(truth) -> message | None`` (common.py: latency, faults, the log record), or
``sample_rows(rows)`` for many instants at once; actuators turn commands into the torques
the plant applies. One model per file; defaults, their
sources and the validating tests are listed in docs/hardware.md.
"""

from bench.hardware.common import FaultKind, Mount, SampleRecord, Status, site_mount
from bench.hardware.gps import Gps, GpsConfig
from bench.hardware.magnetometer import (
    Magnetometer,
    MagnetometerConfig,
    RodGeometry,
    dipole_field_T,
    rod_geometry_from_model,
)
from bench.hardware.reaction_wheels import ReactionWheelConfig, ReactionWheels, WheelFault
from bench.hardware.star_tracker import StarTracker, StarTrackerConfig
from bench.hardware.sun_sensor import SunSensor, SunSensorConfig
from bench.hardware.target_los import TargetLos, TargetLosConfig
from bench.hardware.torque_rods import RodFault, Saturation, TorqueRodConfig, TorqueRods
from bench.hardware.truth import Truth, TruthRows
from bench.hardware.wheel_tach import WheelTach, WheelTachConfig

__all__ = [
    "FaultKind",
    "Gps",
    "GpsConfig",
    "Magnetometer",
    "MagnetometerConfig",
    "Mount",
    "ReactionWheelConfig",
    "ReactionWheels",
    "RodFault",
    "RodGeometry",
    "SampleRecord",
    "Saturation",
    "StarTracker",
    "StarTrackerConfig",
    "Status",
    "SunSensor",
    "SunSensorConfig",
    "TargetLos",
    "TargetLosConfig",
    "TorqueRodConfig",
    "TorqueRods",
    "Truth",
    "TruthRows",
    "WheelFault",
    "WheelTach",
    "WheelTachConfig",
    "dipole_field_T",
    "rod_geometry_from_model",
    "site_mount",
]
