"""Coarse sun sensor, AeroAstro (paper Table XI), on the nadir (+z) face beside the imagers.

A single photocell: its output, normalised to 1 for the full sun on its normal, is read by
the flight software as the cosine of the sun angle to the normal (``cos_angle``)::

    direct = sunlit · cos θ             if θ <= fov_half_angle, else 0
    albedo = a · (R⊕/|r|)² · max(0, n̂·(−r̂)) · max(0, r̂·ŝ)
    out    = clip(k (direct + albedo) + bias + bias_jump + noise, 0, max_output)
    valid  = out >= detection_threshold

θ is the angle between the sensor normal n̂ (the model's ``sun_sensor`` site z, = body +z,
with the mounting misalignment) and the spacecraft→Sun direction; ``sunlit`` is the
spacecraft's sunlit fraction (0 in umbra, between 0 and 1 in penumbra).

Earth albedo, a deliberately simple model: a Lambertian Earth of albedo ``a`` (0.3, the
Earth's mean Bond albedo) seen by a plate facing nadir receives ``a (R⊕/|r|)²`` of the
irradiance falling on the sub-satellite point (the view factor from a plate facing a sphere
is (R/d)², d the distance to the centre: Howell's catalogue of radiation view factors,
configuration B-20 sphere to a parallel plate); the plate's tilt from nadir scales it by
the cosine of the tilt, and the sunlit part of the visible disc by the cosine of the sun's
zenith angle at the sub-satellite point, max(0, r̂·ŝ) with ŝ the Earth→Sun unit vector.
Neither the limb of the disc nor its partial illumination near the terminator is modelled.
This is what makes the sun-exclusion logic see false readings while the sensor looks at the
lit Earth (up to ~0.26 at 500 km, read as a sun angle of ~75 deg).

``bias_jump``: ``bias`` is a scalar (normalised output units).
"""

import math
from dataclasses import dataclass

import numpy as np

from bench.astro.constants import R_EARTH_M
from bench.astro.quaternion import q_from_rotvec, q_rotate
from bench.fsw.messages import SunSensorReading
from bench.hardware.common import (
    DEG_RAD,
    Mount,
    SensorModel,
    Status,
    angle_between,
    default_mount,
    q_compose,
    quantize,
    require,
    unit,
    vec,
)
from bench.hardware.truth import Truth
from bench.sim import names

_Z = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class SunSensorConfig:
    rate_hz: float = 1.0  # read by the OBC's ADC; assumption: 1 Hz (0.5 deg at 0.5 deg/s)
    latency_s: float = 0.0  # analogue sensor: assumption 0
    # Table XI gives only mass, power, size. Assumptions for a coarse photocell:
    noise: float = 0.01  # 1σ, normalised output (1 % of the full-sun signal)
    bias: float = 0.0  # normalised output
    scale_factor: float = 1.0  # k; cell-to-cell calibration error would be a few %
    misalignment_rad: tuple[float, float, float] = (0.0, 0.0, 0.0)  # sensor frame
    fov_half_angle_rad: float = 60.0 * DEG_RAD  # assumption: ±60 deg (cosine cells + bezel)
    albedo: float = 0.3  # the Earth's mean Bond albedo; 0 turns the albedo term off
    detection_threshold: float = 0.1  # assumption: 10σ above the noise, below cos 60 = 0.5
    max_output: float = 1.5  # output clip (sun + albedo cannot exceed ~1.26)
    adc_bits: int = 0  # quantisation over [0, max_output]; 0 = none (assumption)

    def __post_init__(self):
        for name in ("noise", "scale_factor", "fov_half_angle_rad", "albedo",
                     "detection_threshold", "max_output"):
            v = getattr(self, name)
            require(math.isfinite(v) and v >= 0.0, f"{name} must be >= 0, got {v!r}")
        require(self.fov_half_angle_rad <= math.pi, "fov_half_angle_rad must be <= π")
        require(math.isfinite(self.bias), "bias must be finite")
        require(self.adc_bits >= 0, "adc_bits must be >= 0")
        vec(self.misalignment_rad, 3, "misalignment_rad")


class SunSensor(SensorModel):
    """Sun sensor model: ``SunSensor(config, rng, mount=None)`` (mount from the model's
    ``sun_sensor`` site)."""

    BIAS_SHAPE = ()

    def __init__(self, config: SunSensorConfig, rng: np.random.Generator,
                 mount: Mount | None = None):
        super().__init__(config, rng)
        self.mount = default_mount(names.SUN_SENSOR_SITE) if mount is None else mount
        q = q_compose(self.mount.q_body_sensor, q_from_rotvec(np.array(config.misalignment_rad)))
        self.normal_body = q_rotate(q, _Z)  # the actual normal

    def albedo_term(self, truth: Truth, normal_eci: np.ndarray) -> float:
        """The albedo input (normalised to the full sun), see the module docstring."""
        a = self.config.albedo
        if a <= 0.0:
            return 0.0
        r = float(np.linalg.norm(truth.r_eci_m))
        r_hat = truth.r_eci_m / r
        tilt = max(0.0, -float(normal_eci @ r_hat))
        lit = max(0.0, float(r_hat @ unit(truth.sun_eci_m)))
        return a * (R_EARTH_M / r) ** 2 * tilt * lit

    def _measure(self, truth: Truth):
        c = self.config
        n_eci = q_rotate(truth.q_eci_body, self.normal_body)
        theta = angle_between(n_eci, truth.sun_eci_m - truth.r_eci_m)
        direct = truth.sunlit * math.cos(theta) if theta <= c.fov_half_angle_rad else 0.0
        albedo = self.albedo_term(truth, n_eci)
        noise = c.noise * float(self._normals(1)[0]) if c.noise > 0.0 else 0.0
        out = c.scale_factor * (direct + albedo) + c.bias + float(self._bias_jump) + noise
        out = min(max(out, 0.0), c.max_output)
        if c.adc_bits:
            out = min(float(quantize(out, c.max_output / (2**c.adc_bits - 1))), c.max_output)
        valid = out >= c.detection_threshold
        truth_values = {"cos_angle": math.cos(theta), "sun_angle_rad": theta,
                        "direct": direct, "albedo": albedo}
        return (SunSensorReading(truth.t_s, out, valid), truth_values,
                Status.OK if valid else Status.DARK)

    def _invalid(self, message: SunSensorReading) -> SunSensorReading:
        return SunSensorReading(message.t_s, math.nan, False)
