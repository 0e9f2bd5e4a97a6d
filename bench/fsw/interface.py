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


@dataclass(frozen=True)
class FswContext:
    """What the flight software knows before launch: its clock's start and its cycle."""

    epoch_utc_iso: str  # UTC of onboard time 0
    fsw_period_s: float
    inertia_kgm2: np.ndarray  # the onboard (design) inertia, 3x3, body axes


@dataclass(frozen=True)
class Measurements:
    """Sensor messages of one control cycle. Sensor fields are None when not sampled."""

    time_s: float  # onboard time since the epoch in FswContext


@dataclass
class Commands:
    """Actuator commands (held over the control cycle) and the FSW's own telemetry."""

    dipole_body_Am2: np.ndarray = field(default_factory=lambda: np.zeros(3))
    wheel_torque_Nm: np.ndarray = field(default_factory=lambda: np.zeros(3))
    mode: str = "IDLE"


class FlightSoftware(Protocol):
    def step(self, measurements: Measurements) -> Commands: ...

    def command_mode(self, mode: str) -> None: ...


def load_flight_software(entry: str) -> type:
    """Import ``package.module:Class``; raise ImportError/AttributeError/ValueError."""
    module_name, sep, class_name = entry.partition(":")
    if not sep or not module_name or not class_name:
        raise ValueError(f"{entry!r} is not of the form package.module:Class")
    cls = getattr(importlib.import_module(module_name), class_name)
    if not isinstance(cls, type) or not callable(getattr(cls, "step", None)):
        raise TypeError(f"{entry!r} is not a class with a step(measurements) method")
    return cls
