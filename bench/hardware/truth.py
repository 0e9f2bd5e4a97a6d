"""The truth the sensor and actuator models see at one instant (never the flight software)."""

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Truth:
    t_s: float  # simulated time since the scenario epoch
    r_eci_m: np.ndarray
    v_eci_mps: np.ndarray
    q_eci_body: np.ndarray
    w_body_radps: np.ndarray
    wheel_speed_radps: np.ndarray
    b_eci_T: np.ndarray  # geomagnetic field at the spacecraft (truth model)
    sun_eci_m: np.ndarray  # Earth -> Sun vector
    sunlit: float  # 1 in sunlight, 0 in umbra, between in penumbra
    r_cubesat_eci_m: np.ndarray | None  # None when no CubeSat is flown
    rod_moment_body_Am2: np.ndarray  # actual torque-rod moments (for contamination)
    # Truth rotation GCRF -> ITRS at t_s, r_ecef = R_ecef_eci @ r_eci (bench.astro.frames.
    # R_ecef_eci of the epoch at t_s); the GPS reports in ECEF. The Earth-albedo model of the
    # sun sensor needs only r_eci_m and sun_eci_m, already here.
    R_ecef_eci: np.ndarray
