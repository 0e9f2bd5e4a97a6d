"""The truth the sensor and actuator models see at one instant (never the flight software)."""

from typing import Protocol

import numpy as np


class TruthEnvironment(Protocol):
    """Where the truth's environment terms come from when they are not given as arrays: the
    environment stage's sample of the instant (`bench.sim.environment_stage.
    EnvironmentSample`), which later environment instants do not change."""

    def b_eci_at(self, t_s: float) -> np.ndarray: ...

    def R_ecef_eci_at(self, t_s: float) -> np.ndarray: ...


class Truth:
    """The true state at ``t_s``, read-only by convention (the sensor models only read it).

    ``b_eci_T`` and ``R_ecef_eci`` are given as arrays or, with ``environment``, evaluated
    from it the first time a sensor reads them: most sensors sampled between the loop's
    stops (tachometers, star tracker) need neither, and the two cost ~7 µs an instant.
    """

    _FIELDS = ("t_s", "r_eci_m", "v_eci_mps", "q_eci_body", "w_body_radps", "wheel_speed_radps",
               "sun_eci_m", "sunlit", "r_cubesat_eci_m", "rod_moment_body_Am2")
    __slots__ = (*_FIELDS, "_b_eci_T", "_R_ecef_eci", "_environment")

    def __init__(self, *, t_s: float, r_eci_m: np.ndarray, v_eci_mps: np.ndarray,
                 q_eci_body: np.ndarray, w_body_radps: np.ndarray,
                 wheel_speed_radps: np.ndarray, sun_eci_m: np.ndarray, sunlit: float,
                 r_cubesat_eci_m: np.ndarray | None, rod_moment_body_Am2: np.ndarray,
                 b_eci_T: np.ndarray | None = None, R_ecef_eci: np.ndarray | None = None,
                 environment: TruthEnvironment | None = None):
        if environment is None and (b_eci_T is None or R_ecef_eci is None):
            raise TypeError("Truth needs b_eci_T and R_ecef_eci, or an environment")
        self.t_s = t_s  # simulated time since the scenario epoch
        self.r_eci_m = r_eci_m
        self.v_eci_mps = v_eci_mps
        self.q_eci_body = q_eci_body
        self.w_body_radps = w_body_radps
        self.wheel_speed_radps = wheel_speed_radps
        self.sun_eci_m = sun_eci_m  # Earth -> Sun vector
        self.sunlit = sunlit  # 1 in sunlight, 0 in umbra, between in penumbra
        self.r_cubesat_eci_m = r_cubesat_eci_m  # None when no CubeSat is flown
        self.rod_moment_body_Am2 = rod_moment_body_Am2  # actual rod moments (contamination)
        self._b_eci_T = b_eci_T
        self._R_ecef_eci = R_ecef_eci
        self._environment = environment

    @property
    def b_eci_T(self) -> np.ndarray:
        """Geomagnetic field at the spacecraft (truth model), T, ECI."""
        if self._b_eci_T is None:
            self._b_eci_T = self._environment.b_eci_at(self.t_s)
        return self._b_eci_T

    @property
    def R_ecef_eci(self) -> np.ndarray:
        """Truth rotation GCRF -> ITRS at t_s, ``r_ecef = R_ecef_eci @ r_eci``
        (`bench.astro.frames.R_ecef_eci` of the epoch at t_s); the GPS reports in ECEF. The
        sun sensor's Earth-albedo model needs only r_eci_m and sun_eci_m."""
        if self._R_ecef_eci is None:
            self._R_ecef_eci = self._environment.R_ecef_eci_at(self.t_s)
        return self._R_ecef_eci

    def replace(self, **changes) -> "Truth":
        """A copy with the given fields changed (as `dataclasses.replace`)."""
        values = {name: getattr(self, name) for name in self._FIELDS}
        values.update(b_eci_T=self._b_eci_T, R_ecef_eci=self._R_ecef_eci,
                      environment=self._environment)
        values.update(changes)
        return Truth(**values)


class TruthRows:
    """The true states at n instants between two stops of the loop, row i at ``t_s[i]``:
    what `Truth` holds at each, as (n, ...) arrays, for a model that samples many instants in
    one call (`SensorModel.sample_rows`). The Sun, the illumination and the environment's
    terms are the environment stage's present sample at every row, as for a `Truth` between
    stops; ``r_cubesat_eci_m`` is None when no CubeSat is flown."""

    __slots__ = ("t_s", "r_eci_m", "v_eci_mps", "q_eci_body", "w_body_radps",
                 "wheel_speed_radps", "rod_moment_body_Am2", "r_cubesat_eci_m", "sun_eci_m",
                 "sunlit", "environment")

    def __init__(self, *, t_s: list[float], r_eci_m: np.ndarray, v_eci_mps: np.ndarray,
                 q_eci_body: np.ndarray, w_body_radps: np.ndarray,
                 wheel_speed_radps: np.ndarray, rod_moment_body_Am2: np.ndarray,
                 r_cubesat_eci_m: np.ndarray | None, sun_eci_m: np.ndarray, sunlit: float,
                 environment: TruthEnvironment):
        self.t_s = t_s
        self.r_eci_m = r_eci_m
        self.v_eci_mps = v_eci_mps
        self.q_eci_body = q_eci_body
        self.w_body_radps = w_body_radps
        self.wheel_speed_radps = wheel_speed_radps
        self.rod_moment_body_Am2 = rod_moment_body_Am2
        self.r_cubesat_eci_m = r_cubesat_eci_m
        self.sun_eci_m = sun_eci_m
        self.sunlit = sunlit
        self.environment = environment

    def __len__(self) -> int:
        return len(self.t_s)

    def at(self, i: int) -> Truth:
        """Row i as a `Truth`."""
        return Truth(t_s=self.t_s[i], r_eci_m=self.r_eci_m[i], v_eci_mps=self.v_eci_mps[i],
                     q_eci_body=self.q_eci_body[i], w_body_radps=self.w_body_radps[i],
                     wheel_speed_radps=self.wheel_speed_radps[i], sun_eci_m=self.sun_eci_m,
                     sunlit=self.sunlit,
                     r_cubesat_eci_m=None if self.r_cubesat_eci_m is None else
                     self.r_cubesat_eci_m[i],
                     rod_moment_body_Am2=self.rod_moment_body_Am2[i],
                     environment=self.environment)
