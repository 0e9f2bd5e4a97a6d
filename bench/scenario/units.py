"""Units accepted at the edges (scenario files, checks, reports), converted once to SI."""

import math

# unit -> (dimension, factor to SI)
UNITS: dict[str, tuple[str, float]] = {
    "rad": ("angle", 1.0),
    "deg": ("angle", math.pi / 180.0),
    "arcsec": ("angle", math.pi / 180.0 / 3600.0),
    "rad/s": ("angular_rate", 1.0),
    "deg/s": ("angular_rate", math.pi / 180.0),
    "s": ("time", 1.0),
    "min": ("time", 60.0),
    "h": ("time", 3600.0),
    "m": ("length", 1.0),
    "km": ("length", 1e3),
    "m/s": ("speed", 1.0),
    "N m": ("torque", 1.0),
    "mN m": ("torque", 1e-3),
    "uN m": ("torque", 1e-6),
    "N m s": ("angular_momentum", 1.0),
    "mN m s": ("angular_momentum", 1e-3),
    "T": ("magnetic_field", 1.0),
    "uT": ("magnetic_field", 1e-6),
    "nT": ("magnetic_field", 1e-9),
    "A m2": ("dipole", 1.0),
    "1": ("dimensionless", 1.0),
    "%": ("dimensionless", 0.01),
}


def to_si(value: float, unit: str) -> float:
    return value * UNITS[unit][1]


def from_si(value: float, unit: str) -> float:
    return value / UNITS[unit][1]


def units_of(dimension: str) -> list[str]:
    return [u for u, (d, _) in UNITS.items() if d == dimension]
