"""Line of sight to the CubeSat from the imagers (ADC-4.3): a unit vector in body axes.

    u_sensor = R_sensor_body (r_cubesat − (r + R_eci_body p_imager))/|…|   (actual imager frame)
    u_meas_sensor = q(bias + bias_jump) ⊗ q(n) u_sensor,   n ⊥ u_sensor, σ per axis
    u_body = R_body_sensor_nominal u_meas_sensor

The line of sight starts at the imager (the model's ``imager_vis`` site, boresight +z; the
0.37 m lever arm is 0.4 deg at 50 m, so it matters), and ends at the CubeSat's centre of
mass. ``n = σ (n1 e1 + n2 e2)`` is a small rotation about two axes e1, e2 perpendicular to the
line of sight (a centroiding error: σ per axis of the image plane). The imager frame is the
nominal one turned by the mounting misalignment; the flight software converts with the
nominal one, so the misalignment is an error.

Valid only with a CubeSat flown (``Truth.r_cubesat_eci_m`` not None), inside the field of
view (angle to the boresight <= ``fov_half_angle_rad``), inside the range window, and with
the sun farther than ``sun_exclusion_rad`` from the boresight (a blinded imager; INS-1.3.1,
10 deg). Lighting of the target (eclipse, phase angle) is not modelled.

``bias_jump``: ``bias`` is a rotation vector (rad) in the imager frame.
"""

import math
from dataclasses import dataclass

import numpy as np

from bench.astro.quaternion import q_conj, q_from_rotvec, q_rotate
from bench.fsw.messages import TargetLosReading
from bench.hardware.common import (
    DEG_RAD,
    Mount,
    SensorModel,
    Status,
    angle_between,
    default_mount,
    q_compose,
    require,
    unit,
    vec,
)
from bench.hardware.truth import Truth
from bench.sim import names

_Z = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class TargetLosConfig:
    rate_hz: float = 1.0  # assumption: imager frame rate used for navigation, 1 Hz
    latency_s: float = 0.0  # image processing delay; assumption 0 (set per scenario)
    # Assumption: 0.05 deg 1σ per axis (about 1 pixel for a ~20 deg, 640-pixel imager).
    noise_rad: float = 0.05 * DEG_RAD
    bias_rad: tuple[float, float, float] = (0.0, 0.0, 0.0)  # imager frame; assumption 0
    misalignment_rad: tuple[float, float, float] = (0.0, 0.0, 0.0)  # assumption 0
    fov_half_angle_rad: float = 10.0 * DEG_RAD  # assumption: ±10 deg about +z
    range_min_m: float = 10.0  # assumption: closer, the CubeSat overfills the image
    range_max_m: float = 500.0  # assumption: farther, too few pixels (MD-3 is 50-200 m)
    sun_exclusion_rad: float = 10.0 * DEG_RAD  # INS-1.3.1 imager sun exclusion; 0 = off

    def __post_init__(self):
        for name in ("noise_rad", "fov_half_angle_rad", "range_min_m", "range_max_m",
                     "sun_exclusion_rad"):
            v = getattr(self, name)
            require(math.isfinite(v) and v >= 0.0, f"{name} must be >= 0, got {v!r}")
        require(self.range_min_m <= self.range_max_m, "range_min_m must be <= range_max_m")
        vec(self.bias_rad, 3, "bias_rad")
        vec(self.misalignment_rad, 3, "misalignment_rad")


def _perpendicular_basis(u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    a = np.zeros(3)
    a[int(np.argmin(np.abs(u)))] = 1.0
    e1 = unit(np.cross(u, a))
    return e1, np.cross(u, e1)


class TargetLos(SensorModel):
    """Imager line-of-sight model: ``TargetLos(config, rng, mount=None)`` (mount from the
    model's ``imager_vis`` site)."""

    def __init__(self, config: TargetLosConfig, rng: np.random.Generator,
                 mount: Mount | None = None):
        super().__init__(config, rng)
        self.mount = default_mount(names.IMAGER_SITES[0]) if mount is None else mount
        self._q_body_actual = q_compose(self.mount.q_body_sensor,
                                        q_from_rotvec(np.array(config.misalignment_rad)))
        self._bias = np.array(config.bias_rad, dtype=float)

    def _measure(self, truth: Truth):
        c = self.config
        n12 = self._normals(2)
        if truth.r_cubesat_eci_m is None:
            return self._invalid(TargetLosReading(truth.t_s, np.zeros(3), False)), \
                {"u_body": np.full(3, np.nan), "range_m": math.nan}, Status.NO_TARGET
        p_eci = truth.r_eci_m + q_rotate(truth.q_eci_body, self.mount.pos_body_m)
        d_eci = np.asarray(truth.r_cubesat_eci_m, dtype=float) - p_eci
        rng_m = float(np.linalg.norm(d_eci))
        u_body_true = q_rotate(q_conj(truth.q_eci_body), d_eci / rng_m)
        u_sensor = q_rotate(q_conj(self._q_body_actual), u_body_true)
        boresight_eci = q_rotate(q_compose(truth.q_eci_body, self._q_body_actual), _Z)
        truth_values = {"u_body": u_body_true, "range_m": rng_m}
        if not c.range_min_m <= rng_m <= c.range_max_m:
            status = Status.RANGE
        elif angle_between(u_sensor, _Z) > c.fov_half_angle_rad:
            status = Status.FOV
        elif c.sun_exclusion_rad > 0.0 and truth.sunlit > 0.0 and angle_between(
                boresight_eci, truth.sun_eci_m - truth.r_eci_m) < c.sun_exclusion_rad:
            status = Status.SUN
        else:
            status = Status.OK
        if status is not Status.OK:
            return self._invalid(TargetLosReading(truth.t_s, u_body_true, False)), \
                truth_values, status
        u_meas = q_rotate(q_from_rotvec(self._bias + self._bias_jump), u_sensor)
        e1, e2 = _perpendicular_basis(u_meas)
        u_meas = q_rotate(q_from_rotvec(c.noise_rad * (n12[0] * e1 + n12[1] * e2)), u_meas)
        u_body = q_rotate(self.mount.q_body_sensor, u_meas)
        return TargetLosReading(truth.t_s, u_body / np.linalg.norm(u_body), True), \
            truth_values, status

    def _invalid(self, message: TargetLosReading) -> TargetLosReading:
        return TargetLosReading(message.t_s, np.full(3, np.nan), False)
