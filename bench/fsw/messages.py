"""Measurement messages: what sensors hand the flight software (bench/hardware makes them).

Every message carries the onboard time tag `t_s` (seconds since the scenario epoch, when the
measurement applies) and a validity flag set by the sensor's own rules; units are SI and
frames are named in the field names.
"""

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class MagnetometerReading:
    t_s: float
    b_sensor_T: np.ndarray  # field in the magnetometer frame (nominally = body axes)
    valid: bool


@dataclass(frozen=True)
class StarTrackerReading:
    t_s: float
    q_eci_sensor: np.ndarray  # attitude of the star-tracker frame (z = boresight), GCRF
    valid: bool


@dataclass(frozen=True)
class GpsFix:
    t_s: float  # time tag of the fix
    r_ecef_m: np.ndarray
    v_ecef_mps: np.ndarray
    valid: bool


@dataclass(frozen=True)
class SunSensorReading:
    t_s: float
    cos_angle: float  # normalised output: cosine of the sun angle to the sensor normal
    valid: bool  # sun (or a false reading) inside the field of view


@dataclass(frozen=True)
class WheelTachReading:
    t_s: float
    speed_radps: np.ndarray  # per wheel, relative to the bus


@dataclass(frozen=True)
class TargetLosReading:
    t_s: float
    u_body: np.ndarray  # unit vector Prox-1 -> CubeSat, body axes
    valid: bool
