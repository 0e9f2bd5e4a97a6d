"""Coarse attitude determination: magnetometer-only multiplicative EKF (paper section V.B).

The paper (Eqs 50-69, after Sturm II 2005) sets up a Kalman filter on the reduced state
``[δq, ω]`` and stops there ("does not convert that reduced state vector back into the full
state vector"). This module completes it as a multiplicative EKF (Markley & Crassidis,
"Fundamentals of Spacecraft Attitude Determination and Control", 2014, §6.2.4; Lefferts,
Markley & Shuster 1982):

- the full attitude estimate ``q̂ = q_eci_body`` (Hamilton, scalar-first) and the body rate
  ``ω̂`` (body relative to ECI, body axes) are kept outside the filter;
- the filter state is the error ``x = [δθ, δω]``, body-referenced: ``q = q̂ ⊗ δq(δθ)``,
  ``δq ≈ [1, δθ/2]``, ``ω = ω̂ + δω``; it is zero after every reset;
- after each update ``q̂ ← q̂ ⊗ δq(δθ)``, ``ω̂ ← ω̂ + δω``, ``δθ ← 0`` (with the covariance
  reset Jacobian, see `MagMekf.update_mag`).

Departures from the printed paper (DESIGN §5; docs/estimation.md):

- Eq. 58: ``δq4 = sqrt(1 − |δq_v|²)`` (printed without the square). Here ``δq`` is built
  from the rotation vector, ``δq = [cos(|δθ|/2), sin(|δθ|/2) δθ/|δθ|]``, which is unit for any
  size of correction.
- Eq. 59: with Hamilton ``q_eci_body`` the error is body-referenced, ``q = q̂ ⊗ δq`` (printed
  ``δq ⊗ q̂``, the JPL-product form of the same body-referenced error). The predicted body
  field is ``b = R(q)ᵀ b_eci = R(δq)ᵀ b̂`` with ``b̂ = R(q̂)ᵀ b_eci``; ``R(δq)ᵀ ≈ I − [δθ×]``
  gives ``b ≈ b̂ + [b̂×] δθ``, so the sensitivity is ``H = [[b̂×], 0]`` on δθ, i.e. ``+2[b̂×]`` on
  the vector part of δq (Eq. 65's printed matrix is symmetric, which a cross-product
  matrix cannot be). Tested by finite differences through the reset.
- Eq. 60: the error dynamics are ``δθ̇ = −[ω×] δθ + δω`` (top-left −[ω×], top-right I for δθ;
  the paper's ½ belongs to the δq parameterisation) and, for the gyrostat
  ``J ω̇ = −ω × (J ω + h_w) + τ``, ``δω̇ = J⁻¹([(J ω + h_w)×] − [ω×] J) δω``; the printed
  (4,6) entry divides by J2 where it must divide by J1. The wheel momentum ``h_w`` is an
  input (zero in coarse mode). Tested by finite differences of the propagated state.
- Eq. 51 (Φ ≈ I + A Δt) is replaced by ``Φ = exp(F Δt)`` over sub-steps of at most
  ``max_substep_s``, with the discrete process noise ``Qd = ∫ Φ Qc Φᵀ``, the integral of
  Van Loan's method (Van Loan 1978, "Computing integrals involving the matrix exponential",
  IEEE TAC 23(3)), summed as the Taylor series of its Lyapunov equation (`discretize`).
- Eq. 55 is replaced by the Joseph form ``P = (I − KH) P (I − KH)ᵀ + K R Kᵀ``.
- Eq. 68: with ``dB/dt = −ω × B`` in body axes, ``ω⊥ = −(B × dB/dt)/|B|²`` (printed with
  ``B2 − B3`` and the opposite sign), after subtracting the model field's own rate of
  change: `rate_from_two_field_samples`.
- Eq. 64 (δq̇) is not needed: δθ is zero after every reset, so only P is propagated with F.

Additions the paper does not have, each needed for a 90° lost-in-space start (tests and
numbers in docs/estimation.md): the covariance reset Jacobian (`reset_jacobian`); the
measurement's second-order term as extra noise while P is large (`linearization_noise`);
a covariance reset to P0 when the recent NIS says the filter has locked onto a wrong
attitude (``MagMekfConfig.reset_nis_mean``). And two for the loop, where unmodelled
torques dominate the error: the attitude-dependent torques the flight software can model
(gravity gradient from the onboard position; the residual-dipole torque m × b of the
ground-calibrated dipole, from the model field) inside the propagation and its Jacobian;
and optionally a body-fixed torque bias as three more states
(``MagMekfConfig.torque_bias_sigma_Nm`` > 0) that absorbs what is left (aerodynamic torque,
the dipole's calibration error): a random-walk disturbance-torque state.

Units are SI (T, rad, rad/s, N m, N m s, s). This module is flight software: it imports
only numpy and bench.astro, and never sees truth (the `nees` helper takes truth as
arguments for the bench's tests and logs).
"""

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from bench.astro.quaternion import q_conj, q_mul, q_normalize, q_rotate, q_to_rotvec
from bench.fsw.estimation import mekf_kernels as kernels
from bench.fsw.estimation.mekf_kernels import discretize, skew

__all__ = ["DEFAULT_RATE_NOISE", "MagMekf", "MagMekfConfig", "MagMekfState",
           "attitude_error_vector", "discretize", "environment_torque", "error_dynamics_matrix",
           "linearization_noise", "measurement_jacobian", "nees",
           "predicted_field_body", "propagate_rigid_body", "rate_from_two_field_samples",
           "reset_jacobian", "skew"]

# Default rate process noise. Unmodelled torque: the paper's Table IX worst case is the
# residual magnetic torque, 50 uN m; on Ixx ≈ 3.8 kg m^2 that is a = 1.3e-5 rad/s^2. It is
# modelled as white angular acceleration whose RMS in a 1 Hz bandwidth (the rate the FSW
# propagates and samples the magnetometer at) equals a: sqrt(q) = a / sqrt(1 Hz)
# = 1.3e-5 rad/s^2/sqrt(Hz). The rate then random-walks by sqrt(q Δt) = 4.2e-5 rad/s per
# 10 s sample. With 100 nT on a ~30 uT field the filter bandwidth is (q/r)^(1/4) ≈ 0.035
# rad/s, so a persistent 50 uN m torque the filter is not told about lags the attitude by
# ~a/bandwidth² ≈ 0.6° (ADC-3.2 allows 20°). Three times larger (a·sqrt(10 s), "the rate
# change over one sample") weakens the observability about the field so much that 2 of 12
# 90° lost-in-space starts had not converged after one orbit (docs/estimation.md).
_DISTURBANCE_TORQUE_NM = 50e-6
_INERTIA_AXIS_KGM2 = 3.8
_BANDWIDTH_HZ = 1.0
DEFAULT_RATE_NOISE = _DISTURBANCE_TORQUE_NM / _INERTIA_AXIS_KGM2 / math.sqrt(_BANDWIDTH_HZ)


@dataclass(frozen=True)
class MagMekfConfig:
    """Parameters of the magnetometer MEKF; they never change at run time.

    mag_noise_T: 1-sigma white noise per magnetometer axis, T (R = σ² I, paper Eq. 66). It
        should also cover the onboard field model's error; 100 nT by default.
    rate_noise_radps2_rtHz: spectral density (square root) of the white angular
        acceleration driving the rate random walk, rad/s²/√Hz. Default: tuned for
        unmodelled disturbance torques of ~50 µN m on ~3.8 kg m² (Table IX residual
        magnetic torque; derivation at `DEFAULT_RATE_NOISE`).
    attitude_noise_rad_rts: spectral density (square root) of white noise on the attitude
        kinematics, rad/√s: small, it only keeps P well conditioned.
    initial_attitude_sigma_rad, initial_rate_sigma_radps: P0 = diag(σθ² I, σω² I) (Eq. 69
        with separate attitude and rate blocks). Defaults: a lost-in-space attitude
        (σ = 90°) and the post-detumble rate bound of ADC-2 (0.5 deg/s).
    normalize_field: process the unit vector b/|b| (insensitive to the field magnitude,
        e.g. to a magnetometer scale-factor or model-magnitude error) instead of the full
        vector in tesla. Then R = (σ/|b_meas|)² I and the innovation's along-field
        component is second order, so the NIS has ~2 effective degrees of freedom, not 3.
    linearization_noise: add the covariance of the measurement's second-order term to S
        (`linearization_noise`), so that large initial errors are corrected gradually;
        negligible once converged.
    reset_nis_mean, reset_window: divergence guard. When the mean NIS of the last
        ``reset_window`` updates exceeds ``reset_nis_mean`` the covariance is reset to P0
        (the estimate is kept) and ``state.n_covariance_resets`` counts it. The default,
        a mean of 10 over 6 samples (χ²₁₈ > 60, probability 2e-6 for a consistent filter),
        only acts on a filter that has locked onto a wrong attitude. ``math.inf`` disables it.
    max_substep_s: longest integration / covariance sub-step of `MagMekf.propagate`, s.
    gate_nis: an update whose NIS exceeds this is not applied (counted in
        ``state.n_rejected``; it still feeds the divergence guard). 1000 is far outside any
        χ²₃ value of a working filter (P(χ²₃ > 1000) ~ 1e-216) yet passes the large
        innovations of a lost-in-space start, whose S carries the linearisation noise.
    residual_dipole_Am2: the spacecraft's residual dipole as calibrated on ground, body
        axes: its torque m × b is modelled in the propagation (not estimated).
    torque_bias_sigma_Nm: P0 sigma of a body-fixed torque bias, N m; > 0 adds it as states
        7-9 (constant plus a random walk of spectral density ``torque_bias_noise_Nm_rts``²,
        N m/√s). 0 (default): not estimated.
    dipole_error_sigma_Am2: P0 sigma of the residual dipole's calibration error, > 0 adds it
        as three more states (after the torque bias if both; A m², random walk
        ``dipole_error_noise_Am2_rts``); its torque m × b follows the field. Observable
        with a star tracker; with the magnetometer alone such states absorbed other errors
        in the loop (docs/estimation.md).
    mag_bias_sigma_T: P0 sigma of an additive magnetometer bias β (sensor = body axes), T;
        > 0 adds it as the last three states, a random walk of spectral density
        ``mag_bias_noise_T_rts``² (T/√s), with ``b_meas = R(q)ᵀ b_model + β + v``, H = I on β.
        It takes up the sensor offset and the slowly varying part of the onboard field
        model's error. Needs ``normalize_field = False``.
    """

    mag_noise_T: float = 100e-9
    rate_noise_radps2_rtHz: float = DEFAULT_RATE_NOISE
    attitude_noise_rad_rts: float = 1e-6
    initial_attitude_sigma_rad: float = math.pi / 2.0
    initial_rate_sigma_radps: float = math.radians(0.5)
    normalize_field: bool = False
    linearization_noise: bool = True
    reset_nis_mean: float = 10.0
    reset_window: int = 6
    max_substep_s: float = 1.0
    residual_dipole_Am2: tuple[float, float, float] = (0.0, 0.0, 0.0)
    torque_bias_sigma_Nm: float = 0.0
    torque_bias_noise_Nm_rts: float = 1e-8
    dipole_error_sigma_Am2: float = 0.0
    dipole_error_noise_Am2_rts: float = 1e-6
    gate_nis: float = 1000.0
    mag_bias_sigma_T: float = 0.0
    mag_bias_noise_T_rts: float = 1e-10

    def __post_init__(self):
        for name in ("mag_noise_T", "initial_attitude_sigma_rad", "initial_rate_sigma_radps",
                     "max_substep_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"MagMekfConfig.{name} = {value!r}: expected a finite value > 0")
        for name in ("rate_noise_radps2_rtHz", "attitude_noise_rad_rts",
                     "torque_bias_sigma_Nm", "torque_bias_noise_Nm_rts",
                     "dipole_error_sigma_Am2", "dipole_error_noise_Am2_rts",
                     "mag_bias_sigma_T", "mag_bias_noise_T_rts"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"MagMekfConfig.{name} = {value!r}: expected a finite value >= 0")
        if not self.reset_nis_mean > 0.0:
            raise ValueError(f"MagMekfConfig.reset_nis_mean = {self.reset_nis_mean!r}: "
                             "expected > 0 (math.inf disables the reset)")
        if not (isinstance(self.reset_window, int) and self.reset_window >= 1):
            raise ValueError(f"MagMekfConfig.reset_window = {self.reset_window!r}: "
                             "expected an integer >= 1")
        if self.normalize_field and self.mag_bias_sigma_T > 0.0:
            raise ValueError("MagMekfConfig: mag_bias_sigma_T > 0 needs normalize_field = False "
                             "(the bias is estimated in tesla)")

    @cached_property  # the config is frozen: computed once (read every cycle)
    def n_state(self) -> int:
        """6 ([δθ, δω]), plus 3 with the torque bias, 3 with the dipole error, 3 with the
        magnetometer bias."""
        return (6 + 3 * (self.torque_bias_sigma_Nm > 0.0) + 3 * (self.dipole_error_sigma_Am2 > 0.0)
                + 3 * (self.mag_bias_sigma_T > 0.0))

    @cached_property
    def torque_slice(self) -> slice | None:
        """Where the torque-bias states sit in the error state (None: not estimated)."""
        return slice(6, 9) if self.torque_bias_sigma_Nm > 0.0 else None

    @cached_property
    def dipole_slice(self) -> slice | None:
        """Where the dipole-error states sit in the error state (None: not estimated)."""
        if not self.dipole_error_sigma_Am2 > 0.0:
            return None
        return slice(9, 12) if self.torque_bias_sigma_Nm > 0.0 else slice(6, 9)

    @cached_property
    def mag_bias_slice(self) -> slice | None:
        """Where the magnetometer-bias states sit (last; None: not estimated)."""
        if not self.mag_bias_sigma_T > 0.0:
            return None
        i = 6 + 3 * (self.torque_bias_sigma_Nm > 0.0) + 3 * (self.dipole_error_sigma_Am2 > 0.0)
        return slice(i, i + 3)


@dataclass
class MagMekfState:
    """The filter's runtime state (the error state itself is zero between updates).

    Its arrays are its own: the compiled readings (`MagMekf.update_mag_at`, `update_mag`,
    `update_attitudes`) write the new estimate into them in place, every other change assigns
    new arrays. Copy one to keep its value (`estimate_message` does).

    q_eci_body: attitude estimate q̂, maps body components to ECI, scalar-first, unit.
    w_body_radps: body rate estimate ω̂ (body relative to ECI, body axes).
    P: covariance of the error state [δθ (rad), δω (rad/s)(, δτ_b (N m))], body axes, 6x6
        or 9x9.
    torque_bias_Nm: torque bias estimate, body axes (zero when not estimated).
    dipole_error_Am2: estimated error of the calibrated residual dipole (zero when not
        estimated).
    t_s: onboard time of the estimate.
    innovation: last measurement innovation ν (T, or dimensionless with normalize_field).
    nis: last normalised innovation squared νᵀ S⁻¹ ν (nan before the first update).
    recent_nis: the NIS of the last ``config.reset_window`` updates (divergence guard).
    n_covariance_resets: how many times the divergence guard reset P to P0.
    n_rejected: updates not applied by the innovation gate.
    neg_log_likelihood: −ln p of the innovation sequence since `MagMekf.initialize`,
        Σ ½(νᵀS⁻¹ν + ln det 2πS) over every scored magnetometer update (gated ones included):
        the score that ranks rival filters started from different attitudes (multiple-model
        estimation, Bar-Shalom, Li & Kirubarajan, "Estimation with Applications to Tracking
        and Navigation", 2001, §11.6.2).
    """

    q_eci_body: np.ndarray
    w_body_radps: np.ndarray
    P: np.ndarray
    t_s: float
    innovation: np.ndarray = field(default_factory=lambda: np.full(3, np.nan))
    nis: float = math.nan
    recent_nis: list[float] = field(default_factory=list)
    n_covariance_resets: int = 0
    n_rejected: int = 0
    neg_log_likelihood: float = 0.0
    torque_bias_Nm: np.ndarray = field(default_factory=lambda: np.zeros(3))
    dipole_error_Am2: np.ndarray = field(default_factory=lambda: np.zeros(3))
    mag_bias_T: np.ndarray = field(default_factory=lambda: np.zeros(3))

def predicted_field_body(q_eci_body: np.ndarray, b_eci_T: np.ndarray) -> np.ndarray:
    """Measurement function: the field in body axes, ``b̂ = R(q̂)ᵀ b_eci``."""
    return q_rotate(q_conj(q_eci_body), b_eci_T)


def measurement_jacobian(b_pred_body: np.ndarray, n_state: int = 6) -> np.ndarray:
    """H (3 x n_state) of the body-frame field on the error state: ``[[b̂×], 0]``.

    From ``b(δθ) = R(q̂ ⊗ δq(δθ))ᵀ b_eci = R(δq)ᵀ b̂ ≈ (I − [δθ×]) b̂ = b̂ + [b̂×] δθ``.
    For the unit-vector measurement pass ``b̂/|b̂|`` (the norm is unchanged to first order).
    On the vector part of δq (δθ = 2 δq_v) this is ``+2[b̂×]`` (DESIGN §5).
    """
    H = np.zeros((3, n_state))
    H[:, 0:3] = skew(np.asarray(b_pred_body, dtype=float))
    return H


def linearization_noise(b_pred_body: np.ndarray, P_att: np.ndarray) -> np.ndarray:
    """Covariance (3x3) of the measurement's neglected second-order term, for δθ ~ N(0, P_att).

    ``R(δq)ᵀ b̂ = b̂ + b̂ × δθ + ½ δθ × (δθ × b̂) + O(δθ³)``; component i of the quadratic
    term is ``δθᵀ M_i δθ`` with ``M_i = ½ (sym(b̂ e_iᵀ) − b̂_i I)``, and for a Gaussian δθ
    ``Cov(δθᵀ M_i δθ, δθᵀ M_j δθ) = 2 tr(M_i P M_j P)``. Adding it to S is the measurement
    covariance of the Gaussian second-order filter (Jazwinski 1970, §9.3; Maybeck 1982,
    vol. 2, §12.3), i.e. an underweighting that only acts while P is large: it is
    ~|b̂| σθ² (≈ 0.4 nT at σθ = 0.2°) after convergence, but keeps a 90° lost-in-space
    start from collapsing P on the first, badly linearised, updates.
    """
    return kernels.linearization_noise(np.asarray(b_pred_body, dtype=float),
                                       np.ascontiguousarray(P_att, dtype=float))


_NONE3 = np.zeros(3)  # stands for an absent optional vector in the compiled kernels


def _in_time_order(t0_s: float, times_s: list[float]) -> bool:
    """No time before the previous one (nor the first before t0) by more than 1e-9 s."""
    for t in times_s:
        if t - t0_s < -1e-9:
            return False
        t0_s = t
    return True


def _vec3(v) -> np.ndarray:
    return _NONE3 if v is None else np.asarray(v, dtype=float)


def error_dynamics_matrix(w_body_radps: np.ndarray, inertia_kgm2: np.ndarray,
                          h_wheels_body_Nms: np.ndarray | None = None,
                          inertia_inv: np.ndarray | None = None, *,
                          r_body_m: np.ndarray | None = None,
                          b_body_T: np.ndarray | None = None,
                          m_res_body_Am2: np.ndarray | None = None,
                          n_state: int = 6, torque_slice: slice | None = None,
                          dipole_slice: slice | None = None,
                          torque_bias_scale: float = 1.0) -> np.ndarray:
    """F (n x n) of the linearised error dynamics ``ẋ = F x``, x = [δθ, δω(, δτ_b)] (Eq. 60, fixed).

    ``δθ̇ = −[ω×] δθ + δω`` (body-referenced error, q = q̂ ⊗ δq) and, from
    ``J ω̇ = −ω × (J ω + h_w) + τ`` with h_w a known input,
    ``J δω̇ = ([(J ω + h_w)×] − [ω×] J) δω + (∂τ/∂δθ) δθ + δτ_b`` (n_state 9: torque bias;
    and/or a dipole error δm at ``dipole_slice``: ``− [b×] δm``).
    For a diagonal J and h_w = 0 the (4,5) entry is (J2 − J3) ω3 / J1 and the (4,6) entry
    (J2 − J3) ω2 / J1 (the paper prints / J2 for the latter).

    Attitude-dependent torques (a body vector turns as ``v(δθ) = v̂ + [v̂×] δθ``):
    gravity gradient ``τ = 3μ/r⁵ r × J r`` (r_body_m given):
    ``∂τ/∂δθ = 3μ/r⁵ ([r×] J − [(J r)×]) [r×]``; residual dipole ``τ = m × b``
    (b_body_T and m_res_body_Am2 given): ``∂τ/∂δθ = [m×][b×]``.
    The compiled `mekf_kernels.error_dynamics` with None mapped to its flags.
    """
    J = np.asarray(inertia_kgm2, dtype=float)
    Jinv = np.linalg.inv(J) if inertia_inv is None else np.asarray(inertia_inv, dtype=float)
    return kernels.error_dynamics(
        np.asarray(w_body_radps, dtype=float), J, _vec3(h_wheels_body_Nms), Jinv,
        _vec3(r_body_m), _vec3(b_body_T), _vec3(m_res_body_Am2), r_body_m is not None,
        b_body_T is not None, b_body_T is not None and m_res_body_Am2 is not None,
        n_state, -1 if torque_slice is None else torque_slice.start,
        -1 if dipole_slice is None else dipole_slice.start, float(torque_bias_scale))


def environment_torque(q_eci_body: np.ndarray, inertia_kgm2: np.ndarray,
                       r_eci_m: np.ndarray | None, b_eci_T: np.ndarray | None,
                       m_res_body_Am2: np.ndarray | None) -> np.ndarray:
    """The modelled attitude-dependent torques, body axes, N m: gravity gradient
    ``3μ/r⁵ r_b × J r_b`` (paper Eq. 5) and the residual-dipole torque ``m × b_b``
    (`mekf_kernels.environment_torque`)."""
    return kernels.environment_torque(
        np.asarray(q_eci_body, dtype=float), np.asarray(inertia_kgm2, dtype=float),
        _vec3(r_eci_m), _vec3(b_eci_T), _vec3(m_res_body_Am2), r_eci_m is not None,
        b_eci_T is not None and m_res_body_Am2 is not None)


def propagate_rigid_body(q_eci_body: np.ndarray, w_body_radps: np.ndarray, dt_s: float,
                         inertia_kgm2: np.ndarray,
                         torque_body_Nm: np.ndarray | None = None,
                         h_wheels_body_Nms: np.ndarray | None = None,
                         max_substep_s: float = 1.0, *,
                         r_eci_m: np.ndarray | None = None,
                         b_eci_T: np.ndarray | None = None,
                         m_res_body_Am2: np.ndarray | None = None
                         ) -> tuple[np.ndarray, np.ndarray]:
    """RK4 of the gyrostat attitude and rate over dt_s (sub-steps ≤ max_substep_s).

    Torque, wheel momentum, position and field are held constant (zero-order hold) over the
    interval; the gravity-gradient and residual-dipole torques (`environment_torque`) follow
    the attitude inside it. The quaternion is renormalised after every sub-step
    (`mekf_kernels.rk4_step`).
    """
    J = np.asarray(inertia_kgm2, dtype=float)
    Jinv = np.linalg.inv(J)
    tau, h = _vec3(torque_body_Nm), _vec3(h_wheels_body_Nms)
    r, b, m = _vec3(r_eci_m), _vec3(b_eci_T), _vec3(m_res_body_Am2)
    use_gravity = r_eci_m is not None
    use_dipole = b_eci_T is not None and m_res_body_Am2 is not None
    q = np.asarray(q_eci_body, dtype=float)
    w = np.asarray(w_body_radps, dtype=float)
    n = max(1, math.ceil(dt_s / max_substep_s - 1e-9))
    hstep = dt_s / n
    for _ in range(n):
        q, w = kernels.rk4_step(q, w, hstep, J, Jinv, tau, h, r, b, m, use_gravity, use_dipole)
    return q, w


class MagMekf:
    """Magnetometer-only multiplicative EKF on [δθ, ω] with the full quaternion kept outside.

    Usage: ``initialize(q0, w0, t0)``, then for each cycle ``propagate(t, torque, h_w)`` to
    the measurement time and ``update_mag(t, b_meas_body_T, b_model_eci_T)``. The estimate
    is ``self.state`` (`MagMekfState`).

    >>> f = MagMekf(MagMekfConfig(), np.diag([3.78, 3.80, 1.21]))
    >>> s = f.initialize(np.array([1.0, 0, 0, 0]), np.zeros(3), 0.0)
    >>> s = f.propagate(10.0)
    >>> nu = f.update_mag(10.0, np.array([2e-5, 0, 1e-5]), np.array([2e-5, 0, 1e-5]))
    >>> float(np.abs(nu).max())
    0.0
    """

    def __init__(self, config: MagMekfConfig, inertia_kgm2: np.ndarray):
        J = np.array(inertia_kgm2, dtype=float)
        if J.shape != (3, 3) or not np.allclose(J, J.T) or np.any(np.linalg.eigvalsh(J) <= 0):
            raise ValueError(f"inertia_kgm2 must be a symmetric positive definite 3x3, got {J!r}")
        self.config = config
        self._J = J
        self._Jinv = np.linalg.inv(J)
        self._Qc = np.diag([config.attitude_noise_rad_rts ** 2] * 3
                           + [config.rate_noise_radps2_rtHz ** 2] * 3
                           + [config.torque_bias_noise_Nm_rts ** 2]
                           * (3 if config.torque_slice else 0)
                           + [config.dipole_error_noise_Am2_rts ** 2]
                           * (3 if config.dipole_slice else 0)
                           + [config.mag_bias_noise_T_rts ** 2]
                           * (3 if config.mag_bias_slice else 0))
        self._m_res = (np.array(config.residual_dipole_Am2, dtype=float)
                       if any(config.residual_dipole_Am2) else None)
        # first columns of the torque-bias, dipole-error and magnetometer-bias states (-1: none)
        self._extra_cols = tuple(-1 if sl is None else sl.start for sl in (
            config.torque_slice, config.dipole_slice, config.mag_bias_slice))
        self._P0 = self.initial_covariance()  # the divergence guard's, in the kernels
        # the propagation models a residual dipole's torque: a calibrated one or its error
        self._with_dipole = self._m_res is not None or config.dipole_slice is not None
        self._nu, self._S = np.zeros(3), np.zeros((3, 3))  # a reading's ν and S (`_mag_reading`)
        self.state: MagMekfState | None = None

    def set_rate_noise(self, rate_noise_radps2_rtHz: float) -> None:
        """Change the rate process noise (white angular acceleration, rad/s²/√Hz) from now
        on, e.g. a lower value once the loop holds its attitude and the unmodelled torque is
        known to be small."""
        if not (math.isfinite(rate_noise_radps2_rtHz) and rate_noise_radps2_rtHz >= 0.0):
            raise ValueError(f"rate noise {rate_noise_radps2_rtHz!r}: expected a finite value >= 0")
        self._Qc[3:6, 3:6] = np.eye(3) * rate_noise_radps2_rtHz ** 2

    def set_torque_bias_noise(self, noise_Nm_rts: float) -> None:
        """Change the torque-bias random walk (N m/√s) from now on (needs the states)."""
        ts_ = self.config.torque_slice
        if ts_ is None:
            raise ValueError("the torque bias is not estimated (torque_bias_sigma_Nm = 0)")
        if not (math.isfinite(noise_Nm_rts) and noise_Nm_rts >= 0.0):
            raise ValueError(f"torque-bias noise {noise_Nm_rts!r}: expected a finite value >= 0")
        self._Qc[ts_, ts_] = np.eye(3) * noise_Nm_rts ** 2

    def set_block_noise(self, which: slice, noise_rts: float) -> None:
        """Change the random walk (units/√s) of one group of states from now on."""
        if not (math.isfinite(noise_rts) and noise_rts >= 0.0):
            raise ValueError(f"process noise {noise_rts!r}: expected a finite value >= 0")
        self._Qc[which, which] = np.eye(which.stop - which.start) * noise_rts ** 2

    def reset_block(self, which: slice, sigma: float, value: np.ndarray | None = None) -> None:
        """Restart one group of states: covariance σ² I with no correlation to the rest
        (e.g. to hold the torque-bias states at zero during a lost-in-space acquisition and
        release them once the attitude has converged)."""
        s = self._require_state()
        P = s.P.copy()
        P[which, :] = 0.0
        P[:, which] = 0.0
        P[which, which] = np.eye(which.stop - which.start) * sigma ** 2
        s.P = P
        if value is not None:
            c = self.config
            if which == c.torque_slice:
                s.torque_bias_Nm = np.array(value, dtype=float)
            elif which == c.dipole_slice:
                s.dipole_error_Am2 = np.array(value, dtype=float)
            elif which == c.mag_bias_slice:
                s.mag_bias_T = np.array(value, dtype=float)

    @property
    def inertia_kgm2(self) -> np.ndarray:
        return self._J.copy()

    def initialize(self, q_eci_body: np.ndarray, w_body_radps: np.ndarray, t_s: float,
                   P: np.ndarray | None = None) -> MagMekfState:
        """Start from ``q_eci_body``, ``w_body_radps`` at onboard time ``t_s``.

        P defaults to diag(σθ² I, σω² I) from the config (paper Eq. 69). A rate from
        `rate_from_two_field_samples` is the natural ``w_body_radps`` at a lost-in-space
        start (its along-field component is unknown: leave it zero).
        """
        P = self.initial_covariance() if P is None else np.array(P, dtype=float)
        n = self.config.n_state
        if P.shape != (n, n):
            raise ValueError(f"P must be {n}x{n}, got shape {P.shape}")
        self.state = MagMekfState(q_eci_body=q_normalize(q_eci_body),
                                  w_body_radps=np.array(w_body_radps, dtype=float),
                                  P=P, t_s=float(t_s))
        return self.state

    def initial_covariance(self) -> np.ndarray:
        """P0 = diag(σθ² I, σω² I(, σm² I)) from the config (paper Eq. 69)."""
        c = self.config
        return np.diag([c.initial_attitude_sigma_rad ** 2] * 3
                       + [c.initial_rate_sigma_radps ** 2] * 3
                       + [c.torque_bias_sigma_Nm ** 2] * (3 if c.torque_slice else 0)
                       + [c.dipole_error_sigma_Am2 ** 2] * (3 if c.dipole_slice else 0)
                       + [c.mag_bias_sigma_T ** 2] * (3 if c.mag_bias_slice else 0))

    def _require_state(self) -> MagMekfState:
        if self.state is None:
            raise RuntimeError("MagMekf used before initialize()")
        return self.state

    def propagate(self, t_s: float, torque_body_Nm: np.ndarray | None = None,
                  h_wheels_body_Nms: np.ndarray | None = None, *,
                  r_eci_m: np.ndarray | None = None,
                  b_eci_T: np.ndarray | None = None,
                  torque_bias_scale: float = 1.0) -> MagMekfState:
        """Predict the estimate and covariance from ``state.t_s`` to ``t_s``.

        torque_body_Nm: the known external torque (e.g. commanded rod dipole × model field),
        held over the interval; h_wheels_body_Nms: the wheel momentum, body axes (zero in
        coarse mode). r_eci_m (onboard position) adds the gravity-gradient torque, b_eci_T
        (model field) the torque of the calibrated residual dipole; both held over the
        interval, both following the attitude; the torque bias (if estimated) is added,
        times ``torque_bias_scale`` (1, or a known shape of the torque the bias stands for:
        the fine ADCS's dynamic-pressure ratio for the aerodynamic torque).
        The estimate is integrated by RK4 and P by Φ = exp(F dt) with Van Loan's Qd (its
        integral, `discretize`) on each sub-step of at most ``config.max_substep_s`` (paper
        Eqs 50-52, with the fixed Eq. 60), F evaluated at the sub-step's mean rate.
        """
        s = self._require_state()
        dt = float(t_s) - s.t_s
        if dt < -1e-9:
            raise ValueError(f"cannot propagate backwards from t = {s.t_s} s to {t_s} s")
        if dt <= 1e-9:
            return s
        c = self.config
        tau = _NONE3 if torque_body_Nm is None else np.asarray(torque_body_Nm, float)
        h = _NONE3 if h_wheels_body_Nms is None else np.asarray(h_wheels_body_Nms, float)
        s.q_eci_body, s.w_body_radps, s.P = kernels.propagate(
            s.q_eci_body, s.w_body_radps, s.P, dt, c.max_substep_s, self._J, self._Jinv,
            self._Qc, tau, h, _vec3(r_eci_m), _vec3(b_eci_T), _vec3(self._m_res),
            s.torque_bias_Nm, s.dipole_error_Am2, r_eci_m is not None, b_eci_T is not None,
            b_eci_T is not None and self._with_dipole, *self._extra_cols[:2],
            float(torque_bias_scale))
        s.t_s = float(t_s)
        return s

    def update_attitudes(self, times_s: np.ndarray, q_meas_eci_body: np.ndarray,
                         R_body_rad2: np.ndarray, torque_body_Nm: np.ndarray | None = None,
                         h_wheels_body_Nms: np.ndarray | None = None, *,
                         r_eci_m: np.ndarray | None = None, b_eci_T: np.ndarray | None = None,
                         torque_bias_scale: np.ndarray | None = None) -> np.ndarray:
        """Measured attitudes in time order (a cycle's star-tracker readings), each as
        `propagate` to its time tag then `update_attitude` with it, in one compiled call
        (`mekf_kernels.attitude_readings`: the same operations, the divergence guard after
        each). times_s (n,), q_meas_eci_body (n, 4); the torque and wheel momentum held over
        them all; r_eci_m and b_eci_T (n, 3), both or neither, and torque_bias_scale (n,)
        (None: 1) at each reading. Returns the innovations (n, 3)."""
        s = self._require_state()
        times = np.asarray(times_s, dtype=float)
        if not times.size:
            return np.zeros((0, 3))
        if not _in_time_order(s.t_s, times.tolist()):
            raise ValueError(f"readings at {times.tolist()} s are not in time order after "
                             f"the estimate's t = {s.t_s} s")
        if (r_eci_m is None) != (b_eci_T is None):
            raise ValueError("update_attitudes takes both r_eci_m and b_eci_T or neither")
        c = self.config
        use_env = r_eci_m is not None
        n = times.shape[0]
        env = (np.asarray(r_eci_m, float), np.asarray(b_eci_T, float)) if use_env else \
            (np.zeros((n, 3)), np.zeros((n, 3)))
        scale = np.ones(n) if torque_bias_scale is None else \
            np.asarray(torque_bias_scale, dtype=float)
        recent = self._recent_window(s)
        s.t_s, nus, nis, n_rejected, n_recent, resets = kernels.attitude_readings_into(
            s.q_eci_body, s.w_body_radps, s.P, (s.torque_bias_Nm, s.dipole_error_Am2, s.mag_bias_T),
            s.t_s, times, np.asarray(q_meas_eci_body, dtype=float), *env, scale, use_env,
            c.max_substep_s, self._J, self._Jinv, self._Qc,
            _NONE3 if torque_body_Nm is None else np.asarray(torque_body_Nm, float),
            _NONE3 if h_wheels_body_Nms is None else np.asarray(h_wheels_body_Nms, float),
            _vec3(self._m_res), self._with_dipole, *self._extra_cols[:2],
            np.asarray(R_body_rad2, dtype=float), c.gate_nis, self._extra_cols, recent,
            len(s.recent_nis), c.reset_nis_mean, self._P0)  # the state in place, as a reading's
        s.recent_nis = recent[:n_recent].tolist()
        s.n_covariance_resets += resets
        s.n_rejected += n_rejected
        s.innovation, s.nis = nus[-1].copy(), nis
        return nus

    def update_mag(self, t_s: float, b_meas_body_T: np.ndarray,
                   b_model_eci_T: np.ndarray, *, score: bool = True) -> np.ndarray:
        """Correct with one magnetometer sample; return the innovation ν.

        b_meas_body_T: the measured field in body axes (sensor-to-body rotation, bias and
        rod-field removal are the caller's job). b_model_eci_T: the onboard model field
        (IGRF/WMM at the onboard position) in ECI. The filter must already be propagated to
        ``t_s``. ``ν = b_meas − R(q̂)ᵀ b_model``, ``H = [[b̂×], 0]``, ``S = H P Hᵀ + R``,
        ``K = P Hᵀ S⁻¹`` (Eq. 53), Joseph-form covariance, then the multiplicative reset
        ``q̂ ← q̂ ⊗ δq(δθ)``, ``ω̂ ← ω̂ + δω``. The reset also maps the covariance to the new
        reference: the error after the reset is ``(I − ½[δθ×])(δθ_true − δθ)`` to second
        order (BCH on ``δq(δθ)⁻¹ ⊗ δq(δθ_true)``), so ``P ← G P Gᵀ``,
        ``G = diag(I − ½[δθ×], I)``. Records ``state.nis = νᵀ S⁻¹ ν`` and, with ``score``,
        adds the update's term to ``state.neg_log_likelihood`` (a filter with no rivals
        can skip it: its log-determinant is the update's largest cost after the gain).
        """
        s = self._require_state()
        if abs(float(t_s) - s.t_s) > 1e-6:
            raise ValueError(f"update at t = {t_s} s but the estimate is at {s.t_s} s: "
                             "propagate() first")
        return self._mag_reading(s.t_s, b_meas_body_T, b_model_eci_T, None, None, score)

    def update_mag_at(self, t_s: float, b_meas_body_T: np.ndarray, b_model_eci_T: np.ndarray,
                      torque_body_Nm: np.ndarray | None = None, *,
                      r_eci_m: np.ndarray | None = None, score: bool = True) -> np.ndarray:
        """`propagate` to the reading's time t_s (no wheels; the model field b_model_eci_T in
        the torque models, with r_eci_m the gravity gradient too) then `update_mag` with it,
        in one compiled call (`mekf_kernels.mag_reading`: the same operations). Returns ν."""
        s = self._require_state()
        if float(t_s) - s.t_s < -1e-9:
            raise ValueError(f"cannot propagate backwards from t = {s.t_s} s to {t_s} s")
        return self._mag_reading(float(t_s), b_meas_body_T, b_model_eci_T, torque_body_Nm,
                                 r_eci_m, score)

    def _mag_reading(self, t_s: float, b_meas_body_T, b_model_eci_T, torque_body_Nm, r_eci_m,
                     score: bool) -> np.ndarray:
        """`update_mag_at`'s work (at the estimate's own time, `update_mag`'s: no
        propagation): the compiled reading (`kernels.mag_reading_into`: the state written
        back into its own arrays, `MagMekfState`), then the score, the counts and the guard's
        window."""
        s, c = self.state, self.config
        recent = self._recent_window(s)
        ok, s.t_s, nis, applied, n_recent, reset = kernels.mag_reading_into(
            s.q_eci_body, s.w_body_radps, s.P, (s.torque_bias_Nm, s.dipole_error_Am2, s.mag_bias_T),
            s.t_s, t_s, c.max_substep_s, self._J, self._Jinv, self._Qc,
            _NONE3 if torque_body_Nm is None else np.asarray(torque_body_Nm, float),
            _vec3(r_eci_m), np.asarray(b_model_eci_T, dtype=float), _vec3(self._m_res),
            r_eci_m is not None, self._with_dipole, *self._extra_cols[:2],
            np.asarray(b_meas_body_T, dtype=float), c.mag_noise_T, c.normalize_field,
            self._extra_cols[2], c.linearization_noise, c.gate_nis, 2.0, self._extra_cols,
            recent, len(s.recent_nis), c.reset_nis_mean, self._P0, self._nu, self._S)
        if not ok:
            raise ValueError("cannot normalise a zero field vector")
        nu = self._nu.copy()
        s.innovation, s.nis = nu, nis
        if score:  # a diverging filter's S overflows on its way to NaN: its caller's test
            with np.errstate(over="ignore", invalid="ignore"):
                logdet = float(np.linalg.slogdet(2.0 * math.pi * self._S)[1])
            s.neg_log_likelihood += 0.5 * (nis + logdet)
        if not applied:  # an outlier (e.g. a reading with the rods on): not applied
            s.n_rejected += 1
        s.recent_nis = recent[:n_recent].tolist()
        s.n_covariance_resets += int(reset)
        return nu.copy()

    def update_attitude(self, t_s: float, q_meas_eci_body: np.ndarray,
                        R_body_rad2: np.ndarray) -> np.ndarray:
        """Correct with a measured attitude (e.g. a star tracker's, mapped to the body); return
        the innovation, the measured error rotation ``ν = log(q̂⁻¹ ⊗ q_meas)`` (rad, body).

        H = [I 0] on [δθ, δω]; R_body_rad2 is the measurement's 3x3 covariance in body axes.
        """
        s = self._require_state()
        if abs(float(t_s) - s.t_s) > 1e-6:
            raise ValueError(f"update at t = {t_s} s but the estimate is at {s.t_s} s: "
                             "propagate() first")
        nu, nis, applied, _, q, w, P, extra = kernels.attitude_update(
            s.q_eci_body, s.w_body_radps, s.P, np.asarray(q_meas_eci_body, dtype=float),
            np.asarray(R_body_rad2, dtype=float), self.config.gate_nis,
            (s.torque_bias_Nm, s.dipole_error_Am2, s.mag_bias_T), self._extra_cols)
        s.innovation, s.nis = nu, nis
        if applied:
            s.q_eci_body, s.w_body_radps, s.P = q, w, P
            s.torque_bias_Nm, s.dipole_error_Am2, s.mag_bias_T = extra
        else:  # an outlier: not applied
            s.n_rejected += 1
        self._guard(nis)
        return nu.copy()

    def _guard(self, nis: float) -> None:
        """Divergence guard: P back to P0 when the recent NIS (gated updates included) says
        the filter is locked onto a wrong attitude."""
        s = self.state
        recent = self._recent_window(s)
        n, reset = kernels.guard_window(recent, len(s.recent_nis), float(nis),
                                        self.config.reset_nis_mean)
        s.recent_nis = recent[:n].tolist()
        if reset:
            s.P = self._P0.copy()
            s.n_covariance_resets += 1

    def _recent_window(self, s: MagMekfState) -> np.ndarray:
        """s.recent_nis in an array of the config's reset window (`kernels.guard_window`)."""
        recent = np.zeros(self.config.reset_window)
        recent[:len(s.recent_nis)] = s.recent_nis
        return recent


def reset_jacobian(dtheta_rad: np.ndarray, n_state: int = 6) -> np.ndarray:
    """G = diag(I − ½[δθ×], I(, I)) (n x n), the covariance reset Jacobian applied after
    every update (`mekf_kernels.reset_jacobian`, derivation there)."""
    return kernels.reset_jacobian(np.asarray(dtheta_rad, dtype=float), n_state)


def attitude_error_vector(q_est_eci_body: np.ndarray, q_true_eci_body: np.ndarray) -> np.ndarray:
    """Body-referenced error rotation vector δθ of ``q_true = q_est ⊗ δq(δθ)``, rad."""
    return q_to_rotvec(q_mul(q_conj(q_est_eci_body), q_true_eci_body))


def nees(state: MagMekfState, q_true_eci_body: np.ndarray, w_true_body_radps: np.ndarray) -> float:
    """Normalised estimation error squared ``eᵀ P⁻¹ e``, e = [δθ_true, ω_true − ω̂].

    For the bench's tests and logs: truth is passed in, never read by the filter. A
    consistent filter gives a chi-square variable with 6 degrees of freedom (mean 6); with
    the residual dipole estimated it uses the [δθ, δω] block of P.
    """
    e = np.concatenate((attitude_error_vector(state.q_eci_body, q_true_eci_body),
                        np.asarray(w_true_body_radps, dtype=float) - state.w_body_radps))
    return float(e @ np.linalg.solve(state.P[:6, :6], e))


def rate_from_two_field_samples(b1_body_T: np.ndarray, b2_body_T: np.ndarray, dt_s: float,
                                bdot_model_body_Tps: np.ndarray | None = None) -> np.ndarray:
    """Body rate component perpendicular to the field from two samples (Eq. 68, corrected).

    In body axes ``dB/dt = R_body_eci dB_eci/dt − ω × B``. Two samples give ``dB/dt``, and
    since ``B × (ω × B) = |B|² ω⊥``,
    ``ω⊥ = −B × (dB/dt_meas − dB/dt_model) / |B|²``. The component of ω along B is
    unobservable from two samples; the function returns ω⊥ (rad/s, body axes) only.
    It uses the midpoint ``B = (b1 + b2)/2`` and ``dB/dt = (b2 − b1)/dt`` (second-order
    accurate: relative error ≈ (ω dt)²/12 in a pure rotation).

    bdot_model_body_Tps: the onboard model's rate of change of the field *seen from
    inertial space*, expressed in body axes at the midpoint time:
    ``R(q̂)ᵀ (b_eci(t2) − b_eci(t1)) / dt`` with b_eci from the onboard field model along
    the onboard orbit and q̂ the best attitude available. After detumble this term is
    ~2n ≈ 0.13 deg/s × |B| and must be removed. With no attitude at all (lost in space)
    pass zeros (the default) and accept a bias of up to
    ``|b̂_eci × db_eci/dt| / |b_eci|`` (~2n); magnitude changes of the field do not bias
    ω⊥, only the rotation of its direction does.
    """
    if not dt_s > 0.0:
        raise ValueError(f"dt_s = {dt_s!r}: expected > 0")
    with_model = bdot_model_body_Tps is not None
    w, ok = kernels.two_sample_rate(
        np.ascontiguousarray(b1_body_T, dtype=float), np.ascontiguousarray(b2_body_T, dtype=float),
        float(dt_s), np.ascontiguousarray(bdot_model_body_Tps, dtype=float) if with_model
        else _NONE3, with_model)
    if not ok:
        raise ValueError("field samples average to zero: rate undefined")
    return w
