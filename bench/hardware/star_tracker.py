"""Star tracker, Valley Forge VF-ST (paper Table IV).

Output: ``q_eci_sensor``, the attitude of the tracker frame (z = boresight), GCRF::

    q_meas = q_eci_body ⊗ q_body_sensor ⊗ q(misalignment) ⊗ q(bias + bias_jump) ⊗ q(n)

with ``q(v)`` the quaternion of a rotation vector and ``n = [σx n1, σy n2, σz n3]`` the
white error rotation in the sensor frame (Table IV: σX,Y ≤ 15", σZ ≤ 70", 1σ; the table's
bounds are used as the values). ``q_body_sensor`` is the model's ``star_tracker`` site
(boresight (0, −0.5, −0.866) body). The mounting misalignment is the true tracker frame's
small rotation from that nominal mount; the flight software only knows the nominal one, so
it shows up as a fixed attitude error. The logged truth ``q_eci_sensor`` is the nominal
frame's true attitude, ``q_eci_body ⊗ q_body_sensor``: the error the FSW would see.

Validity (status in the log record):

- ``off`` before ``power_on``; ``warming_up`` until ``t_on + ready_s`` (Table IV: ready ≤ 30 s
  after power-on);
- ``acquiring`` for ``first_attitude_s`` after readiness (Table IV: first attitude ≤ 5 s),
  and again after every loss of track (assumption: a lost-in-space solve each time). After
  a loss, the solve starts at the first sample with the conditions met again;
- ``rate`` when |ω_body| exceeds the tracking limit;
- ``sun`` when the sun is within ``sun_exclusion_rad`` of the boresight and the spacecraft is
  not in umbra (``Truth.sunlit > 0``);
- ``earth`` when the Earth's limb is within ``earth_exclusion_rad`` of the boresight: the
  boresight's angle from nadir minus the Earth's angular radius asin(R/|r|) (a sphere of
  radius ``earth_radius_m``; the margin covers the atmosphere).

The Moon, stray light and star-catalogue gaps are not modelled. ``bias_jump``: ``bias`` is a
rotation vector (rad) in the sensor frame.
"""

import math
import typing
from dataclasses import dataclass

import numpy as np

from bench.astro import compiled
from bench.astro.constants import R_EARTH_M
from bench.astro.quaternion import q_from_rotvec
from bench.fsw.messages import StarTrackerReading
from bench.hardware.common import (
    ARCSEC_RAD,
    DEG_RAD,
    TIME_TOL_S,
    Mount,
    SensorModel,
    Status,
    default_mount,
    q_compose,
    require,
    vec,
)
from bench.hardware.truth import Truth, TruthRows
from bench.jit import njit
from bench.sim import names

_Z = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class StarTrackerConfig:
    # Scenario keys for the small angles are in arcsec (bench/scenario/fields.py FILE_KEYS).
    FILE_KEYS: typing.ClassVar[dict] = {
        "sigma_cross_rad": ("sigma_cross_arcsec", ARCSEC_RAD),
        "sigma_about_rad": ("sigma_about_arcsec", ARCSEC_RAD),
        "bias_rad": ("bias_arcsec", ARCSEC_RAD),
        "misalignment_rad": ("misalignment_arcsec", ARCSEC_RAD),
    }
    rate_hz: float = 5.0  # Table IV: information update rate ≥ 5 Hz
    # Not in Table IV; exposure plus processing. Assumption: 0 (set per scenario).
    latency_s: float = 0.0
    sigma_cross_rad: float = 15.0 * ARCSEC_RAD  # Table IV σX,Y ≤ 15"
    sigma_about_rad: float = 70.0 * ARCSEC_RAD  # Table IV σZ ≤ 70"
    # Slowly varying error (thermal, calibration), rotation vector in the sensor frame.
    # Assumption: 0.
    bias_rad: tuple[float, float, float] = (0.0, 0.0, 0.0)
    # True mount vs the nominal one, rotation vector in the sensor frame. Assumption: 0
    # (alignment residuals of a few arcsec are far below ADC-4.2's 0.5 deg).
    misalignment_rad: tuple[float, float, float] = (0.0, 0.0, 0.0)
    ready_s: float = 30.0  # Table IV: time to readiness after power-on ≤ 30 s
    first_attitude_s: float = 5.0  # Table IV: time of first attitude ≤ 5 s
    # Exclusion angles: not in Table IV. Assumptions typical of small CCD trackers with a
    # baffle (datasheets commonly give 25-45 deg sun, 15-30 deg lit-Earth limb):
    sun_exclusion_rad: float = 30.0 * DEG_RAD
    earth_exclusion_rad: float = 20.0 * DEG_RAD
    # Tracking rate limit: not in Table IV. Assumption: 1 deg/s (small trackers quote
    # 1-3 deg/s; star streaks smear beyond that at ~0.1 s exposures).
    max_rate_radps: float = 1.0 * DEG_RAD
    earth_radius_m: float = R_EARTH_M
    t_on_s: float | None = 0.0  # power-on time; None: off until power_on()

    def __post_init__(self):
        for name in ("sigma_cross_rad", "sigma_about_rad", "ready_s", "first_attitude_s",
                     "sun_exclusion_rad", "earth_exclusion_rad", "max_rate_radps"):
            v = getattr(self, name)
            require(math.isfinite(v) and v >= 0.0, f"{name} must be >= 0, got {v!r}")
        vec(self.bias_rad, 3, "bias_rad")
        vec(self.misalignment_rad, 3, "misalignment_rad")


class StarTracker(SensorModel):
    """VF-ST model: ``StarTracker(config, rng, mount=None)`` (mount from the model's
    ``star_tracker`` site). ``power_on(t_s)`` / ``power_off()`` for scripted events."""

    def __init__(self, config: StarTrackerConfig, rng: np.random.Generator,
                 mount: Mount | None = None):
        super().__init__(config, rng)
        self.mount = default_mount(names.STAR_TRACKER_SITE) if mount is None else mount
        self.q_body_sensor = self.mount.q_body_sensor  # nominal, what the FSW knows
        self._q_body_actual = q_compose(self.q_body_sensor,
                                        q_from_rotvec(vec(config.misalignment_rad, 3, "")))
        self._bias = np.array(config.bias_rad, dtype=float)
        self._sigma = np.array([config.sigma_cross_rad, config.sigma_cross_rad,
                                config.sigma_about_rad])
        self._t_on = config.t_on_s
        self._acq_since: float | None = None
        self._lost = False

    def power_on(self, t_s: float) -> None:
        self._t_on = float(t_s)
        self._acq_since = None
        self._lost = False

    def power_off(self) -> None:
        self._t_on = None
        self._acq_since = None

    def _condition(self, sunlit: float, rate_radps: float, sun_angle_rad: float, r_m: float,
                   earth_angle_rad: float) -> Status:
        c = self.config
        if rate_radps > c.max_rate_radps:
            return Status.RATE
        if sunlit > 0.0 and sun_angle_rad < c.sun_exclusion_rad:
            return Status.SUN
        rho = math.asin(min(1.0, c.earth_radius_m / r_m))
        if earth_angle_rad - rho < c.earth_exclusion_rad:
            return Status.EARTH
        return Status.OK

    def _status(self, t: float, sunlit: float, geometry: list[float]) -> Status:
        """The validity at t (sunlit: `Truth.sunlit`; geometry: `_views`' last four)."""
        c = self.config
        if self._t_on is None or t < self._t_on - TIME_TOL_S:
            self._acq_since = None
            return Status.OFF
        t_ready = self._t_on + c.ready_s
        if t < t_ready - TIME_TOL_S:
            self._acq_since = None
            return Status.WARMING_UP
        cond = self._condition(sunlit, *geometry)
        if cond is not Status.OK:
            self._acq_since = None
            self._lost = True
            return cond
        if self._acq_since is None:
            self._acq_since = t if self._lost else t_ready
        if t < self._acq_since + c.first_attitude_s - TIME_TOL_S:
            return Status.ACQUIRING
        return Status.OK

    def _measure(self, truth: Truth):
        q_true_nominal, q_actual, *geometry = _views(
            truth.q_eci_body, self.q_body_sensor, self._q_body_actual, truth.w_body_radps,
            truth.r_eci_m, truth.sun_eci_m)
        noise = self._sigma * self._normals(3)
        status = self._status(truth.t_s, truth.sunlit, geometry)
        truth_values = {"q_eci_sensor": q_true_nominal}
        if status is not Status.OK:
            return (StarTrackerReading(truth.t_s, np.full(4, np.nan), False), truth_values,
                    status)
        q = _reading(q_actual, self._bias + self._bias_jump, noise)
        return StarTrackerReading(truth.t_s, q, True), truth_values, status

    def _measure_rows(self, rows: TruthRows):
        """`_measure` at every row: the geometry and the readings in one compiled call
        (`_rows`), the validity row by row."""
        q_nominal, geometry, q = _rows(
            rows.q_eci_body, self.q_body_sensor, self._q_body_actual, rows.w_body_radps,
            rows.r_eci_m, rows.sun_eci_m, self._bias + self._bias_jump, self._sigma,
            self._normal_rows(len(rows), 3))
        messages = []
        for t, g, q_i in zip(rows.t_s, geometry.tolist(), q, strict=True):
            status = self._status(t, rows.sunlit, g)
            messages.append(StarTrackerReading(t, q_i, True) if status is Status.OK else
                            StarTrackerReading(t, np.full(4, np.nan), False))
        return messages, {"q_eci_sensor": q_nominal[-1]}, status

    def _invalid(self, message: StarTrackerReading) -> StarTrackerReading:
        return StarTrackerReading(message.t_s, np.full(4, np.nan), False)


@njit(cache=True)
def _views(q_eci_body, q_body_sensor, q_body_actual, w_body_radps, r_eci_m, sun_eci_m):
    """The true sensor attitude (nominal mount, what the log calls truth) and the actual
    one (misaligned), and the geometry of the exclusions: |ω|, the boresight's angles to the
    Sun and to the nadir, |r|."""
    q_actual = compiled.q_mul(q_eci_body, q_body_actual)
    boresight = compiled.q_rotate(q_actual, _Z)
    return (compiled.q_mul(q_eci_body, q_body_sensor), q_actual,
            math.sqrt(w_body_radps @ w_body_radps),
            compiled.angle_between(boresight, sun_eci_m - r_eci_m), math.sqrt(r_eci_m @ r_eci_m),
            compiled.angle_between(boresight, -r_eci_m))


@njit(cache=True)
def _reading(q_actual, bias_rad, noise_rad):
    """The reported quaternion: the actual one turned by the bias and the noise, w >= 0."""
    q = compiled.q_mul(compiled.q_mul(q_actual, compiled.q_from_rotvec(bias_rad)),
                       compiled.q_from_rotvec(noise_rad))
    return -q if q[0] < 0.0 else q


@njit(cache=True)
def _rows(q_eci_body, q_body_sensor, q_body_actual, w_body_radps, r_eci_m, sun_eci_m, bias_rad,
          sigma_rad, normals):
    """`_views` and `_reading` (with the noise ``sigma_rad * normals[i]``) at each row of
    q_eci_body, w_body_radps and r_eci_m (n x 4, n x 3, n x 3), each row copied contiguous as
    `_views` takes it alone: (n x 4 true nominal attitudes, n x 4 geometry, n x 4 readings;
    a reading for every row, valid or not)."""
    n = q_eci_body.shape[0]
    q_nominal, geometry, q = np.empty((n, 4)), np.empty((n, 4)), np.empty((n, 4))
    for i in range(n):
        q_nominal[i], q_actual, geometry[i, 0], geometry[i, 1], geometry[i, 2], \
            geometry[i, 3] = _views(np.ascontiguousarray(q_eci_body[i]), q_body_sensor,
                                    q_body_actual, np.ascontiguousarray(w_body_radps[i]),
                                    np.ascontiguousarray(r_eci_m[i]), sun_eci_m)
        q[i] = _reading(q_actual, bias_rad, sigma_rad * normals[i])
    return q_nominal, geometry, q
