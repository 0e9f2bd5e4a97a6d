"""The interface between the bench and a flight software (docs/fsw.md).

The bench hands the flight software a `Measurements` message each control cycle and applies
the `Commands` it returns (zero-order hold over the cycle). A scenario names the flight
software as ``package.module:Class``; the class is built as ``Class(config, context)`` where
``config`` is an instance of ``Class.Config`` (a dataclass parsed from the scenario's
``[fsw.config]`` table with the same validation as the rest of the file) or ``None``.
Truth never crosses this interface (DESIGN §3).
"""

import importlib
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from bench.fsw.messages import (
    GpsFix,
    MagnetometerReading,
    StarTrackerReading,
    SunSensorReading,
    TargetLosReading,
    WheelTachReading,
)


@dataclass(frozen=True)
class FswContext:
    """What the flight software knows before launch: its clock's start, its cycle and the
    design values of the spacecraft (inertia, sensor mounts)."""

    epoch_utc_iso: str  # UTC of onboard time 0
    fsw_period_s: float
    inertia_kgm2: np.ndarray  # the onboard (design) inertia, 3x3, body axes
    # nominal star-tracker mount: q_body_sensor (scalar first), from the design drawings
    q_body_star_tracker: np.ndarray = field(
        default_factory=lambda: np.array([1.0, 0.0, 0.0, 0.0]))
    # the imagers' position on the bus (m, body; boresight +z), for the line-of-sight lever arm
    p_body_imager_m: np.ndarray = field(default_factory=lambda: np.zeros(3))


@dataclass(frozen=True)
class Measurements:
    """The sensor messages delivered since the previous control cycle, oldest first, each
    with its own time tag (a sensor that is not fitted delivers nothing)."""

    time_s: float  # onboard time since the epoch in FswContext
    magnetometer: tuple[MagnetometerReading, ...] = ()
    star_tracker: tuple[StarTrackerReading, ...] = ()
    gps: tuple[GpsFix, ...] = ()
    sun_sensor: tuple[SunSensorReading, ...] = ()
    wheel_tach: tuple[WheelTachReading, ...] = ()
    target_los: tuple[TargetLosReading, ...] = ()


@dataclass(frozen=True)
class Estimate:
    """The flight software's state estimate, logged and compared with truth by the bench."""

    q_eci_body: np.ndarray  # in the FSW's inertial frame (named by `frame`)
    w_body_radps: np.ndarray
    sigma_att_rad: np.ndarray  # 1-sigma of the attitude error angles, body axes
    sigma_w_radps: np.ndarray
    nis: float = float("nan")  # normalised innovation squared of the last update
    r_ecef_m: np.ndarray | None = None  # onboard navigation, ECEF (frame-independent)
    v_ecef_mps: np.ndarray | None = None
    target_rel_eci_m: np.ndarray | None = None  # onboard CubeSat position relative to Prox-1


@dataclass
class Commands:
    """Actuator commands (held over the control cycle) and the FSW's own telemetry."""

    dipole_body_Am2: np.ndarray = field(default_factory=lambda: np.zeros(3))
    # Rods energised for the first rod_on_s of the cycle, then off (flight rule 1's
    # measurement window); None = the whole cycle.
    rod_on_s: float | None = None
    wheel_torque_Nm: np.ndarray = field(default_factory=lambda: np.zeros(3))
    mode: str = "IDLE"
    estimate: Estimate | None = None
    ideal_torque_body_Nm: np.ndarray | None = None  # the control law's torque before the
    # actuator projection (logged beside the achieved torque)
    q_ref_eci_body: np.ndarray | None = None  # the guidance's commanded attitude
    flags: tuple[str, ...] = ()  # guidance states, e.g. ("slewing", "sun_keep_out")
    note: str = ""  # a one-off remark for the event log (e.g. why the mode changed)


class FlightSoftware(Protocol):
    def step(self, measurements: Measurements) -> Commands: ...

    def command_mode(self, mode: str) -> None: ...

    # optional: ``command_target(PointingTarget)`` for scenarios with target events


def load_flight_software(entry: str) -> type:
    """Import ``package.module:Class``; raise ImportError/AttributeError/ValueError."""
    module_name, sep, class_name = entry.partition(":")
    if not sep or not module_name or not class_name:
        raise ValueError(f"{entry!r} is not of the form package.module:Class")
    cls = getattr(importlib.import_module(module_name), class_name)
    if not isinstance(cls, type) or not callable(getattr(cls, "step", None)):
        raise TypeError(f"{entry!r} is not a class with a step(measurements) method")
    return cls
