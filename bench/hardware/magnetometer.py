"""Three-axis fluxgate magnetometer, SpaceQuest MAG-3 (paper Table VII), with the torque
rods' field at its site.

Measurement model, sensor frame = body axes (the message's ``b_sensor_T``)::

    b_true  = R_body_eci b_eci + Σ_i B_dipole(m_i, r_mag - r_rod_i) + C m_body
    b_meas  = quantize(clip(M b_true + bias + bias_jump + n, ±range))      n ~ N(0, σ² I)

with ``m_i = m_rod_i · axis_i`` the actual moment of rod i (``Truth.rod_moment_body_Am2``,
which lags the command), ``B_dipole`` the field of a point dipole (Jackson, Classical
Electrodynamics, 3rd ed., Eq. 5.56): ``B = μ0/4π · (3 (m·r̂) r̂ − m) / |r|³``, ``C`` an
optional extra coupling matrix (T per A m², e.g. from a ground calibration), and ``M`` the
scale-factor/misalignment matrix (diagonal 1 + scale error, off-diagonal non-orthogonality).
A rod is a finite solenoid (330 mm long, Table VIII) ~0.3 m from the sensor, so the point
dipole is an approximation (the correction is of order (L/2r)² ~ 25 %); set ``C``
to a measured matrix where that matters. The Earth-field gradient over the 0.3 m lever arm
(~1e-4 nT) is ignored.

The truth in the log is ``b_true`` (Earth field plus contamination, sensor frame);
``earth_b_sensor_T`` is the Earth field alone. Saturation does not clear ``valid`` (the
MAG-3 is an analogue sensor with no saturation flag); the record says ``saturated``.

``bias_jump``: ``bias`` is a 3-vector in T, sensor frame.
"""

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from bench.astro import compiled
from bench.fsw.messages import MagnetometerReading
from bench.hardware.common import SensorModel, Status, prox1_model, require, site_mount, vec
from bench.hardware.truth import Truth
from bench.jit import njit
from bench.sim import names

# μ0/4π, T m / A: CODATA 2018 μ0 = 1.25663706212e-6 N/A² (the 2019 SI no longer fixes it
# at 4π·1e-7; the difference is 5.5e-10 relative).
MU0_OVER_4PI = 1.25663706212e-6 / (4.0 * math.pi)
_NO_MOMENT = np.zeros(3)  # the rods' moments when their field is not modelled
_NO_NOISE = np.zeros(3)  # the normals when the noise is off

_I3 = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
_Z3 = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))


@dataclass(frozen=True)
class MagnetometerConfig:
    # Sampling by the flight computer's ADC; assumed (the MAG-3's analogue bandwidth is far
    # higher). The coarse filter runs at 1-10 Hz (DESIGN §7).
    rate_hz: float = 1.0
    # Not specified; an analogue sensor read by the OBC's ADC has no meaningful delay.
    latency_s: float = 0.0
    # Per-sample white noise, 1σ per axis, T. Assumption: 50 nT. The MAG-3's own noise
    # (SpaceQuest datasheet, ~12 pT/√Hz at 1 Hz) integrates to < 0.1 nT over a few Hz, so
    # the per-sample noise is the bus's: ADC and harness noise and electrical currents,
    # typically tens of nT on a microsatellite; 50 nT is 0.1-0.2 % of the LEO field, ~0.1 deg.
    noise_T: float = 50e-9
    # Residual offset after ground calibration, unknown to the FSW, T, sensor axes.
    # Assumption: 200 nT per axis (fluxgate offsets plus the bus's residual fields).
    bias_T: tuple[float, float, float] = (200e-9, 200e-9, 200e-9)
    # Scale factor / misalignment matrix M (row-major); identity = ideal.
    scale_misalignment: tuple[tuple[float, ...], ...] = _I3
    # Field range ±1 G = ±100 µT per axis (Table VII, Mag-3).
    range_T: float = 100e-6
    # ADC resolution over ±range; 0 = no quantisation. Assumption: 16 bits (LSB 3.05 nT).
    adc_bits: int = 16
    # The torque rods' dipole field at the sensor (flight rule 1 is about this).
    rod_contamination: bool = True
    # Extra coupling, T per A m² of body-axis rod moment (added to the dipole model).
    coupling_T_per_Am2: tuple[tuple[float, ...], ...] = _Z3

    def __post_init__(self):
        require(self.noise_T >= 0.0, f"noise_T must be >= 0, got {self.noise_T}")
        require(self.range_T > 0.0, f"range_T must be > 0, got {self.range_T}")
        require(self.adc_bits >= 0 and int(self.adc_bits) == self.adc_bits,
                f"adc_bits must be a non-negative integer, got {self.adc_bits}")
        vec(self.bias_T, 3, "bias_T")
        for what, m in (("scale_misalignment", self.scale_misalignment),
                        ("coupling_T_per_Am2", self.coupling_T_per_Am2)):
            a = np.asarray(m, dtype=float)
            require(a.shape == (3, 3) and bool(np.all(np.isfinite(a))),
                    f"{what} must be a 3x3 matrix of finite numbers")

    @property
    def lsb_T(self) -> float:
        """ADC step, T (0 without quantisation)."""
        return 2.0 * self.range_T / 2**self.adc_bits if self.adc_bits else 0.0


@dataclass(frozen=True)
class RodGeometry:
    """Rod centres and axes and the magnetometer position, body frame (m)."""

    rod_pos_body_m: np.ndarray  # (n_rods, 3)
    rod_axis_body: np.ndarray  # (n_rods, 3) unit vectors
    magnetometer_pos_body_m: np.ndarray  # (3,)


def rod_geometry_from_model(model: mujoco.MjModel | None = None) -> RodGeometry:
    """Rod centres/axes (sites ``mtq_x/y/z``, axis = site z) and the ``magnetometer`` site,
    read by name (bench.sim.names) from a compiled model (default: the Prox-1 model)."""
    model = prox1_model() if model is None else model
    mounts = [site_mount(model, s) for s in names.ROD_SITES]
    return RodGeometry(
        rod_pos_body_m=np.array([m.pos_body_m for m in mounts]),
        rod_axis_body=np.array([m.boresight_body for m in mounts]),
        magnetometer_pos_body_m=site_mount(model, names.MAGNETOMETER_SITE).pos_body_m,
    )


def dipole_field_T(m_Am2: np.ndarray, r_m: np.ndarray) -> np.ndarray:
    """Field of a point dipole ``m`` at offset ``r`` from it (Jackson Eq. 5.56), T."""
    return _dipole_field(np.asarray(m_Am2, dtype=float), np.asarray(r_m, dtype=float), 3.0)


@njit(cache=True)
def _dipole_field(m, r, three):
    """`dipole_field_T`, compiled. ``three`` is 3.0, an argument so that |r|³ stays libm's
    ``pow`` as in Python (a constant exponent would be compiled into products)."""
    d = math.sqrt(r @ r)
    rh = r / d
    return MU0_OVER_4PI * (3.0 * (m @ rh) * rh - m) / math.pow(d, three)


def rod_field_body_T(geometry: RodGeometry, rod_moment_Am2: np.ndarray) -> np.ndarray:
    """Sum of the rods' dipole fields at the magnetometer, body axes, T. ``rod_moment_Am2``
    holds each rod's signed moment along its own axis (= body x, y, z for Prox-1)."""
    return _rod_field(geometry.rod_pos_body_m, geometry.rod_axis_body,
                      geometry.magnetometer_pos_body_m, np.asarray(rod_moment_Am2, dtype=float),
                      3.0)


@njit(cache=True)
def _rod_field(rod_pos, rod_axis, mag_pos, moments, three):
    b = np.zeros(3)
    for i in range(moments.shape[0]):
        if moments[i] != 0.0:
            b = b + _dipole_field(moments[i] * rod_axis[i], mag_pos - rod_pos[i], three)
    return b


@njit(cache=True)
def _sensed(q_eci_body, b_eci_T, rod_moments, rod_pos, rod_axis, mag_pos, coupling, coupled,
            contaminated, scale_misalignment, bias_T, bias_jump_T):
    """The Earth's field in body axes, the field at the sensor (with the rods' if
    ``contaminated``) and the sensor's reading of it before noise and digitisation."""
    earth = compiled.q_rotate(compiled.q_conj(q_eci_body), b_eci_T)
    b_true = earth
    if contaminated:
        b_rods = _rod_field(rod_pos, rod_axis, mag_pos, rod_moments, 3.0)
        if coupled:
            b_rods = b_rods + coupling @ rod_moments
        b_true = earth + b_rods
    return earth, b_true, scale_misalignment @ b_true + bias_T + bias_jump_T


@njit(cache=True)
def _digitised(b, range_T, adc_bits, lsb_T):
    """The reading as the ADC gives it: with ``adc_bits``, ``clip(round(b/lsb), -2^(n-1),
    2^(n-1) - 1) lsb`` (ties to even), else clipped to ±range; and whether |b| exceeded the
    range on any axis."""
    saturated = False
    out = np.empty(3)
    for i in range(3):
        saturated = saturated or abs(b[i]) > range_T
        if adc_bits:
            half = 2.0 ** (adc_bits - 1)
            out[i] = np.minimum(np.maximum(np.rint(b[i] / lsb_T), -half), half - 1.0) * lsb_T
        else:
            out[i] = np.minimum(np.maximum(b[i], -range_T), range_T)  # np.clip, NaN kept
    return out, saturated


@njit(cache=True)
def _reading(q_eci_body, b_eci_T, rod_moments, rod_pos, rod_axis, mag_pos, coupling, coupled,
             contaminated, scale_misalignment, bias_T, bias_jump_T, noise_T, normals, range_T,
             adc_bits, lsb_T):
    """A sample in one compiled call: `_sensed`, plus ``noise_T`` times the normals if it is
    > 0, then `_digitised`: (earth, b_true, reading, saturated)."""
    earth, b_true, b = _sensed(q_eci_body, b_eci_T, rod_moments, rod_pos, rod_axis, mag_pos,
                               coupling, coupled, contaminated, scale_misalignment, bias_T,
                               bias_jump_T)
    if noise_T > 0.0:
        b = b + noise_T * normals
    reading, saturated = _digitised(b, range_T, adc_bits, lsb_T)
    return earth, b_true, reading, saturated


class Magnetometer(SensorModel):
    """MAG-3 model: ``Magnetometer(config, rng, geometry=None)`` (geometry from the model).

    >>> mag = Magnetometer(MagnetometerConfig(), np.random.default_rng(0))
    >>> round(mag.config.lsb_T * 1e9, 3)  # 16-bit step over ±100 µT, nT
    3.052
    """

    def __init__(self, config: MagnetometerConfig, rng: np.random.Generator,
                 geometry: RodGeometry | None = None):
        super().__init__(config, rng)
        self.geometry = rod_geometry_from_model() if geometry is None else geometry
        self._M = np.array(config.scale_misalignment, dtype=float)
        self._C = np.array(config.coupling_T_per_Am2, dtype=float)
        self._bias = np.array(config.bias_T, dtype=float)
        self._coupled = bool(np.any(self._C != 0.0))

    def _measure(self, truth: Truth):
        c, g = self.config, self.geometry
        earth, b_true, b, saturated = _reading(
            truth.q_eci_body, truth.b_eci_T,
            np.asarray(truth.rod_moment_body_Am2, dtype=float) if c.rod_contamination
            else _NO_MOMENT, g.rod_pos_body_m, g.rod_axis_body, g.magnetometer_pos_body_m,
            self._C, self._coupled, c.rod_contamination, self._M, self._bias, self._bias_jump,
            c.noise_T, self._normals(3) if c.noise_T > 0.0 else _NO_NOISE, c.range_T,
            c.adc_bits, c.lsb_T)
        msg = MagnetometerReading(t_s=truth.t_s, b_sensor_T=b, valid=True)
        return msg, {"b_sensor_T": b_true, "earth_b_sensor_T": earth,
                     "saturated": saturated}, Status.OK

    def _invalid(self, message: MagnetometerReading) -> MagnetometerReading:
        return MagnetometerReading(t_s=message.t_s, b_sensor_T=np.full(3, np.nan), valid=False)
