"""Coarse ADCS flight software: B-dot detumble, magnetometer-only MEKF, PD pointing to LVLH
through the torque rods, flight rule 1 time sharing, and the DETUMBLE -> COARSE_POINT mode
logic (paper sections IV.C.2 and V.B).

Control cycle (flight rule 1). Each cycle of length T (the scenario's fsw period) starts with
the dipole command; the rods are energised for `actuation_s`, then off. A magnetometer reading
is used only if its time tag falls at least `settle_s` after the rods went off (their field
decays with the rods' time constant), so the estimator sees one clean reading per cycle,
taken at the end of the cycle, and propagates through the actuation window. With
`time_sharing = false` the rods stay on the whole cycle and every reading is used.

Modes. DETUMBLE: B-dot on consecutive clean readings. The rate used for the mode logic is
|w_perp| from the same two readings (Eq. 68 corrected, `rate_from_two_field_samples`);
in COARSE_POINT the filter's |w| once it runs; low-pass filtered. DETUMBLE -> COARSE_POINT when it
stays below `point_rate_deg_s` for `dwell_s`; back to DETUMBLE (hysteresis) when it
exceeds `detumble_rate_deg_s`. COARSE_POINT: PD on the quaternion error to the onboard
LVLH (quaternion form, Eqs 61-63) once the filter has run `filter_settle_s` and its attitude
sigma is below `point_sigma_deg` (once acting, it stops only above `point_sigma_exit_deg`);
until then it keeps damping with B-dot. Pointing phase of the filter (optional): from the
moment the PD law acts, the rate process noise `filter_torque_noise_point_Nm` and the
torque-bias / dipole-error states released from zero (`*_in_pointing_only`); the rods can
cancel the estimated dipole error (`cancel_dipole_error`). Gains: `magnetic_gains`
(default, optionally scaled per axis), the paper's, or an asymptotic LQR (`magnetic_lqr`).
Optionally (`hold_law = "periodic_lqr"`) the PD law hands over, once the estimated errors
are small, to a periodic LQR on the dipole (`periodic_lqr`), designed from the onboard orbit
and field over the next two orbits.

The MEKF starts when the detumble has brought the rate below `point_rate_deg_s` (the
start of the dwell), from the last two clean readings (rate from Eq. 68, attitude unknown:
identity with the config's lost-in-space sigma). It uses the onboard field model at the
GPS-derived onboard position (GpsNavigator) and the known rod torque in its propagation.
It is not run during the tumble itself: at several deg/s with one reading per second a
magnetometer-only filter locks onto wrong attitudes with a collapsed covariance (measured
on coarse_detumble_v1: 50-170 deg errors at 0.2 deg sigma), and detumble does not need
it. A fall back to DETUMBLE drops the estimate.
"""

import math
from dataclasses import dataclass, field

import numpy as np

from bench.astro import compiled
from bench.astro.constants import MU_EARTH_M3PS2
from bench.astro.frames import R_eci_lvlh
from bench.astro.time import Epoch
from bench.astro.vector import max_abs, nan_max
from bench.fsw.control.bdot import _saturate, bdot_dipole, bdot_gain
from bench.fsw.control.gains import design_pd_gains
from bench.fsw.control.magnetic_gains import magnetic_pd_gains
from bench.fsw.control.magnetic_lqr import asymptotic_lqr_gain, averaged_projection_lvlh
from bench.fsw.control.pd import errors_kernel
from bench.fsw.control.periodic_lqr import periodic_lqr_gains
from bench.fsw.control.rods import _dipole_for_torque
from bench.fsw.estimation.hypotheses import HYPOTHESIS_COUNTS, attitude_hypotheses
from bench.fsw.estimation.mag_mekf import MagMekf, MagMekfConfig, rate_from_two_field_samples
from bench.fsw.estimation.message import estimate_message
from bench.fsw.interface import Commands, Estimate, FswContext, Measurements
from bench.fsw.navigation.gps_nav import GpsNavConfig, GpsNavigator, propagate_state
from bench.fsw.onboard_field import OnboardField, OnboardFieldConfig
from bench.jit import njit

DEG = math.pi / 180.0
_HOLD_GAIN_STEP_S = 10.0  # sample spacing of the periodic-LQR gain schedule


@dataclass(frozen=True)
class Config:
    """[fsw.config] of a coarse scenario (keys in file units: *_deg, *_deg_s, *_nT)."""

    initial_mode: str = "DETUMBLE"
    m_max_Am2: float = 10.0  # Table VIII
    actuation_s: float = 0.6  # rods on at the start of each cycle
    settle_s: float = 0.3  # wait after switch-off before a reading counts (6 rod tau)
    time_sharing: bool = True  # flight rule 1
    bdot_geomag_inclination_deg: float = 60.0  # xi_m of the gain (orbit to geomag equator)
    rate_filter_s: float = 60.0  # low-pass time constant of the mode-logic rate
    point_rate_deg_s: float = 0.3
    detumble_rate_deg_s: float = 1.0
    dwell_s: float = 600.0
    point_sigma_deg: float = 15.0
    # Hysteresis: once the PD law acts it stops only above this sigma (None: point_sigma_deg).
    # Without it a sigma near the threshold toggles PD and B-dot (and the pointing-phase
    # filter settings) every few cycles (measured on coarse_pointing_v1).
    point_sigma_exit_deg: float | None = None
    filter_settle_s: float = 0.0  # B-dot keeps damping this long after the filter starts
    gain_design: str = "magnetic"  # or "paper" (Eqs 19-35, designed for three-axis torque)
    disturbance_torque_Nm: float = 66.7e-6  # "paper" design: Table IX worst-case sum
    allowed_error_deg: float = 40.0  # "paper" design: ADC-3
    torque_method: str = "projection"  # or "clip" (the paper's)
    mag_noise_nT: float = 300.0  # sensor noise + onboard-model error + bias (unknown)
    onboard_field_model: str = "WMM2020"
    onboard_field_degree: int = 8
    onboard_frame: str = "gmst"
    # Ground calibration of the spacecraft's residual dipole, body axes: modelled in the
    # filter and cancelled by the rods. Default: the bench's default spacecraft
    # (0.577 A m^2 per axis) measured 13 % low, a magnetic-facility calibration error.
    residual_dipole_Am2: tuple[float, float, float] = (0.5, 0.5, 0.5)
    cancel_residual_dipole: bool = True
    torque_bias_sigma_Nm: float = 0.0  # filter P0 of the torque-bias states; 0: not estimated
    torque_bias_noise_Nm_rts: float = 1e-8  # their random walk, N m/sqrt(s)
    # Unmodelled torque behind the filter's rate process noise (mag_mekf.DEFAULT_RATE_NOISE:
    # Table IX's residual magnetic torque; lower values lose lost-in-space convergence).
    filter_torque_noise_Nm: float = 50e-6
    # The same once the PD law has been acting for `point_noise_after_s` (None: unchanged).
    filter_torque_noise_point_Nm: float | None = None
    point_noise_after_s: float = 0.0
    # Hold the torque-bias states at zero (tiny sigma, no random walk) until the pointing
    # phase, then release them with torque_bias_sigma_Nm: a torque bias estimated during a
    # lost-in-space acquisition absorbs the attitude error (measured).
    torque_bias_in_pointing_only: bool = False
    # The same for the dipole-error states; with `cancel_dipole_error` the rods also cancel
    # the estimated calibration error.
    dipole_error_in_pointing_only: bool = False
    cancel_dipole_error: bool = False
    # Cancel the filter's torque-bias estimate in the PD torque (disturbance feed-forward).
    feedforward_torque_bias: bool = False
    # Per-axis (roll, pitch, yaw) multipliers of the designed Kp and Kd.
    kp_scale: tuple[float, float, float] = (1.0, 1.0, 1.0)
    kd_scale: tuple[float, float, float] = (1.0, 1.0, 1.0)
    # gain_design = "lqr" (control/magnetic_lqr.py): closed-loop bandwidth in units of the
    # mean motion, rate weights (relative to the angle weight's scale).
    lqr_bandwidth_n: float = 2.5
    lqr_rate_weight: float = 0.0
    lqr_yaw_rate_weight: float = 0.0
    # Magnetometer-bias states in the filter (0: not estimated), P0 sigma and random walk.
    mag_bias_sigma_nT: float = 0.0
    mag_bias_noise_nT_rts: float = 0.1
    # Calibration-error states of the residual dipole in the filter (0: not estimated).
    dipole_error_sigma_Am2: float = 0.0
    dipole_error_noise_Am2_rts: float = 1e-6
    # Lost-in-space start as a bank of filters from 1, 4 or 12 attitudes covering the rotation
    # group (estimation/hypotheses.py). The most likely one (innovation likelihood) is the
    # estimate; a filter whose negative log-likelihood exceeds the best's by more than
    # `hypothesis_prune_nll` is dropped; the bank resolves to the best once every remaining
    # filter agrees with it within `hypothesis_agree_deg`, or after `hypothesis_window_s`.
    # The PD law waits for that (and for `filter_settle_s`).
    lost_in_space_hypotheses: int = 1
    hypothesis_prune_nll: float = 50.0
    hypothesis_agree_deg: float = 20.0
    hypothesis_window_s: float = 5677.0
    # Hold law once the PD law has acquired: "pd" (the PD law throughout) or "periodic_lqr"
    # (control/periodic_lqr.py), entered when every estimated 3-2-1 error to LVLH is below
    # `hold_enter_deg` and the estimated rate relative to LVLH below `hold_enter_rate_deg_s`,
    # left (back to PD) when an error exceeds `hold_exit_deg`. Its weights: closed-loop
    # bandwidth in units of the mean motion and the rate weight.
    hold_law: str = "pd"
    hold_enter_deg: float = 30.0
    hold_enter_rate_deg_s: float = 0.03
    hold_exit_deg: float = 60.0
    hold_bandwidth_n: float = 4.0
    hold_rate_weight: float = 0.0

    def __post_init__(self):
        if self.initial_mode not in ("DETUMBLE", "COARSE_POINT"):
            raise ValueError("initial_mode must be DETUMBLE or COARSE_POINT")
        if self.gain_design not in ("magnetic", "paper", "lqr"):
            raise ValueError("gain_design must be magnetic, paper or lqr")
        if self.hold_law not in ("pd", "periodic_lqr"):
            raise ValueError("hold_law must be pd or periodic_lqr")
        if not 0 < self.hold_enter_deg < self.hold_exit_deg:
            raise ValueError("need 0 < hold_enter_deg < hold_exit_deg")
        if self.torque_method not in ("projection", "clip"):
            raise ValueError("torque_method must be projection or clip")
        if not 0 < self.actuation_s:
            raise ValueError("actuation_s must be > 0")
        if self.lost_in_space_hypotheses not in HYPOTHESIS_COUNTS:
            raise ValueError(f"lost_in_space_hypotheses must be one of {HYPOTHESIS_COUNTS}")
        for name in ("hypothesis_prune_nll", "hypothesis_agree_deg", "hypothesis_window_s"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0")


@dataclass
class _Clean:
    """The last clean magnetometer reading."""

    t_s: float
    b_body_T: np.ndarray


@dataclass
class _ModeState:
    mode: str
    rate_filt_radps: float = float("inf")
    below_since_s: float | None = None
    above_since_s: float | None = None
    history: list = field(default_factory=list)


class CoarseAdcs:
    """The coarse flight software (docs/fsw.md): `step(Measurements) -> Commands`."""

    Config = Config

    def __init__(self, config: Config | None, context: FswContext):
        c = config or Config()
        self.c = c
        self.T = context.fsw_period_s
        if c.time_sharing and c.actuation_s + c.settle_s >= self.T:
            raise ValueError(f"actuation_s + settle_s must be < the control period {self.T} s")
        J = np.asarray(context.inertia_kgm2, dtype=float)
        self.J = J
        epoch = Epoch.from_iso(context.epoch_utc_iso)
        self.nav = GpsNavigator(GpsNavConfig(frame=c.onboard_frame), epoch)
        self.field = OnboardField(OnboardFieldConfig(c.onboard_field_model,
                                                     c.onboard_field_degree,
                                                     c.onboard_frame), epoch)
        # white angular acceleration of RMS torque/J in a 1 Hz bandwidth (mag_mekf)
        rate_noise = c.filter_torque_noise_Nm / float(np.max(np.diag(J)))
        self.mekf = MagMekf(MagMekfConfig(mag_noise_T=c.mag_noise_nT * 1e-9,
                                          residual_dipole_Am2=c.residual_dipole_Am2,
                                          torque_bias_sigma_Nm=c.torque_bias_sigma_Nm,
                                          torque_bias_noise_Nm_rts=c.torque_bias_noise_Nm_rts,
                                          dipole_error_sigma_Am2=c.dipole_error_sigma_Am2,
                                          dipole_error_noise_Am2_rts=c.dipole_error_noise_Am2_rts,
                                          rate_noise_radps2_rtHz=rate_noise,
                                          mag_bias_sigma_T=c.mag_bias_sigma_nT * 1e-9,
                                          mag_bias_noise_T_rts=c.mag_bias_noise_nT_rts * 1e-9),
                            J)
        self.rivals: list[MagMekf] = []  # the other hypotheses of a lost-in-space start
        self._note = ""  # for the event log (Commands.note), e.g. the bank's resolution
        self.modes = _ModeState(c.initial_mode)
        self.prev: _Clean | None = None
        self.last: _Clean | None = None
        self.dipole = np.zeros(3)
        self.torque_est = np.zeros(3)
        self.gains = None  # designed at the first GPS fix (needs the orbit rate)
        self.K_lqr = None
        self.filter_start_s = math.inf
        self.filter_restarts = 0
        self.k_bdot = None
        self.pointing_since_s = None  # when the PD law started acting (None: not acting)
        self.holding = False  # the periodic-LQR hold law acts (hold_law = "periodic_lqr")
        self._hold_gains: tuple[float, np.ndarray] | None = None  # (t0, K at t0 + k step)
        self._rate_noise = rate_noise
        self._point_noise = (None if c.filter_torque_noise_point_Nm is None else
                             c.filter_torque_noise_point_Nm / float(np.max(np.diag(J))))
        self._noise_switched = False
        self._m_cal = np.array(c.residual_dipole_Am2, dtype=float)  # the ground calibration

    def command_mode(self, mode: str) -> None:
        self.modes = _ModeState(mode)
        if mode == "DETUMBLE":  # as on the autonomous fall-back: the estimate is dropped
            self.mekf.state = None
            self.rivals = []

    def start_pointing(self, q_eci_body: np.ndarray, w_body_radps: np.ndarray, t_s: float,
                       sigma_att_rad: float = 2.0 * DEG) -> None:
        """COARSE_POINT from a handed-over estimate (the mode manager's fall-back from fine
        pointing): the filter starts there with ``sigma_att_rad`` (and its rate sigma)."""
        self.modes = _ModeState("COARSE_POINT")
        P = self.mekf.initial_covariance()
        P[:3, :3] = np.eye(3) * sigma_att_rad ** 2
        self.mekf.initialize(q_eci_body, w_body_radps, t_s, P)
        self.rivals = []
        self.filter_start_s = t_s

    # -- helpers --------------------------------------------------------------------------
    def _design(self, r, v, t_s: float = 0.0) -> None:
        n = math.sqrt(MU_EARTH_M3PS2 / float(np.linalg.norm(r)) ** 3)
        J = np.diag(self.J)
        self.k_bdot = bdot_gain(n, self.c.bdot_geomag_inclination_deg * DEG, float(J.min()))
        if self.c.gain_design == "paper":
            self.gains = design_pd_gains(self.J, n, self.c.disturbance_torque_Nm,
                                         self.c.allowed_error_deg * DEG)
        else:
            self.gains = magnetic_pd_gains(self.J, n)
        if self.c.gain_design == "lqr":
            pi_avg = averaged_projection_lvlh(self.field.b_eci_T, r, v, t_s, 2.0 * math.pi / n)
            self.K_lqr = asymptotic_lqr_gain(self.J, n, pi_avg, self.c.lqr_bandwidth_n,
                                             self.c.lqr_rate_weight, self.c.lqr_yaw_rate_weight)
        if tuple(self.c.kp_scale) != (1.0, 1.0, 1.0) or tuple(self.c.kd_scale) != (1.0, 1.0, 1.0):
            self.gains = type(self.gains)(
                kp_Nm_per_rad=self.gains.kp_Nm_per_rad * np.asarray(self.c.kp_scale, float),
                kd_Nms_per_rad=self.gains.kd_Nms_per_rad * np.asarray(self.c.kd_scale, float))

    def _clean_readings(self, meas: Measurements, t_s: float) -> list:
        if not self.c.time_sharing:
            return [m for m in meas.magnetometer if m.valid]
        window_start = t_s - self.T + self.c.actuation_s + self.c.settle_s
        return [m for m in meas.magnetometer if m.valid and m.t_s >= window_start - 1e-9]

    def _update_mode(self, t_s: float, rate: float) -> None:
        ms, c = self.modes, self.c
        if not math.isfinite(rate):
            return
        a = min(1.0, self.T / c.rate_filter_s)
        ms.rate_filt_radps = rate if not math.isfinite(ms.rate_filt_radps) else \
            (1 - a) * ms.rate_filt_radps + a * rate
        r = ms.rate_filt_radps
        if ms.mode == "DETUMBLE":
            if r < c.point_rate_deg_s * DEG:
                ms.below_since_s = t_s if ms.below_since_s is None else ms.below_since_s
                if t_s - ms.below_since_s >= c.dwell_s:
                    ms.mode, ms.below_since_s = "COARSE_POINT", None
            else:
                ms.below_since_s = None
        elif ms.mode == "COARSE_POINT" and r > c.detumble_rate_deg_s * DEG:
            ms.mode = "DETUMBLE"
            self.mekf.state = None
            self.rivals = []

    # -- the cycle ------------------------------------------------------------------------
    def step(self, meas: Measurements) -> Commands:
        t = meas.time_s
        for fix in meas.gps:
            if fix.valid:
                self.nav.update(fix.t_s, fix.r_ecef_m, fix.v_ecef_mps)
                if self.gains is None:
                    self._design(self.nav.r_eci_m, self.nav.v_eci_mps, fix.t_s)
        clean = self._clean_readings(meas, t)
        rate_perp = float("nan")
        st = self.mekf.state
        for m in clean:
            self.prev, self.last = self.last, _Clean(m.t_s, np.asarray(m.b_sensor_T, float))
            if self.prev is not None:
                dt = self.last.t_s - self.prev.t_s
                rate_perp = compiled.norm(rate_from_two_field_samples(
                    self.prev.b_body_T, self.last.b_body_T, dt))
            self._filter(m)
        # The mode logic's rate in COARSE_POINT: the filter's (two-sample rates are corrupted
        # by rod contamination when flight rule 1 is off); in DETUMBLE |w_perp| from two
        # readings.
        if self.modes.mode == "COARSE_POINT" and st is not None and self.mekf.state is not None:
            rate_perp = compiled.norm(self.mekf.state.w_body_radps)
        self._update_mode(t, rate_perp)
        if self.mekf.state is not None:  # to the start of this cycle, where the torque changes
            r, _ = self.nav.state_at(t)
            b_model = self.field.b_eci_T(t, r)
            for f in [self.mekf] + self.rivals:
                self._propagate(t, r, b_model, f)
        return self._control(t)

    def _filter(self, m) -> None:
        if not self.nav.initialised:
            return
        if self.modes.mode == "DETUMBLE" and self.modes.below_since_s is None:
            return
        r, _ = self.nav.state_at(m.t_s)
        b_model = self.field.b_eci_T(m.t_s, r)
        if self.mekf.state is None:
            if self.prev is None:
                return
            self._start_filters(m.t_s)
        # a diverging filter overflows on its way to NaN: detected in _run_filter (the
        # reading is compiled, its score silenced: MagMekf._mag_reading)
        while not self._run_filter(self.mekf, m, r, b_model):
            if not self.rivals:  # diverged: restart from the next two readings
                self.mekf.state = None
                self.filter_restarts += 1
                return
            self.mekf = self.rivals.pop(0)  # the next hypothesis takes this reading too
        self.rivals = [f for f in self.rivals if self._run_filter(f, m, r, b_model)]
        if self.rivals:
            self._resolve_bank(m.t_s)

    def _resolve_bank(self, t_s: float) -> None:
        """The most likely filter becomes the estimate; prune the unlikely ones; drop the
        rest once they agree with the best (or the window is over)."""
        c = self.c
        bank = sorted([self.mekf] + self.rivals, key=lambda f: f.state.neg_log_likelihood)
        best = bank[0]
        nll0 = best.state.neg_log_likelihood
        rivals = [f for f in bank[1:]
                  if f.state.neg_log_likelihood - nll0 <= c.hypothesis_prune_nll]
        q0 = best.state.q_eci_body
        agree = all(2.0 * math.acos(min(1.0, abs(float(f.state.q_eci_body @ q0))))
                    <= c.hypothesis_agree_deg * DEG for f in rivals)
        self.mekf = best
        over = t_s - self.filter_start_s >= c.hypothesis_window_s
        self.rivals = [] if agree or over else rivals
        if not self.rivals:
            why = "the likely filters agree" if agree else "window over"
            self._note = (f"lost-in-space filter bank resolved {t_s - self.filter_start_s:.0f} s "
                          f"after the start: {why}")

    def _start_filters(self, t_s: float) -> None:
        """The filter (or the bank of `lost_in_space_hypotheses`) from the last two clean
        readings: rate from Eq. 68, attitude unknown (the config's lost-in-space sigma)."""
        w0 = rate_from_two_field_samples(self.prev.b_body_T, self.last.b_body_T,
                                         self.last.t_s - self.prev.t_s)
        bank = [self.mekf] + [MagMekf(self.mekf.config, self.J)
                              for _ in range(self.c.lost_in_space_hypotheses - 1)]
        for f, q0 in zip(bank, attitude_hypotheses(len(bank)), strict=True):
            f.initialize(q0, w0, t_s)
            self._hold_torque_bias(f)
        self.rivals = bank[1:]
        self.filter_start_s = t_s
        self._noise_switched = False

    def _run_filter(self, f: MagMekf, m, r, b_model) -> bool:
        """Propagate `f` to the reading and update it; False if it diverged (the caller
        silences numpy's overflow warnings)."""
        try:
            resets = f.state.n_covariance_resets
            # `_propagate` to the reading and the update, in one call; the score ranks a
            # bank's filters, with no rivals left it is not needed
            f.update_mag_at(m.t_s, np.asarray(m.b_sensor_T, float), b_model, self.torque_est,
                            r_eci_m=r, score=bool(self.rivals))
            st = f.state
            if st.n_covariance_resets != resets and not self._noise_switched:
                self._hold_torque_bias(f)  # the divergence guard's P0 released the held states
            return _all_finite(st.q_eci_body, st.P, st.w_body_radps)
        except (ValueError, np.linalg.LinAlgError):
            return False

    def _propagate(self, t: float, r: np.ndarray, b_model: np.ndarray, f: MagMekf) -> None:
        """Filter `f` to t with the known torques: the rods' (commanded, duty-averaged),
        gravity gradient at the onboard position r, the calibrated residual dipole's m × b in
        the model field and the estimated torque bias (inside MagMekf)."""
        f.propagate(t, self.torque_est, r_eci_m=r, b_eci_T=b_model)

    def _control(self, t: float) -> Commands:
        c = self.c
        dipole = np.zeros(3)
        ideal = None
        st = self.mekf.state
        sigma_max = c.point_sigma_deg
        if self.pointing_since_s is not None and c.point_sigma_exit_deg is not None:
            sigma_max = c.point_sigma_exit_deg
        pointing = (self.modes.mode == "COARSE_POINT" and st is not None and self.gains is not None
                    and not self.rivals and t - self.filter_start_s >= c.filter_settle_s
                    and math.sqrt(_max_attitude_variance(st.P)) < sigma_max * DEG)
        if pointing and self.pointing_since_s is None:
            self.pointing_since_s = t
        elif not pointing:
            self.pointing_since_s = None
            self.holding = False
        self._switch_noise(t)
        if pointing and self.last is not None:
            r, v = self.nav.state_at(t)
            q_ref, angle_vec, rate_rel, b_body = _lvlh_errors(
                r, v, st.q_eci_body, st.w_body_radps, self.field.b_eci_T(t, r))
            self._update_hold(q_ref, st.q_eci_body, rate_rel)
            law, K = (_HOLD, self._hold_gain(t, r, v)) if self.holding else \
                (_LQR, self.K_lqr) if self.K_lqr is not None else (_PD, _NO_GAIN)
            ideal, dipole = _pointing_dipole(
                law, K, self.gains.kp_Nm_per_rad, self.gains.kd_Nms_per_rad, angle_vec,
                rate_rel, b_body, self._duty(), float(c.m_max_Am2), c.torque_method == "clip",
                c.feedforward_torque_bias and self.mekf.config.torque_slice is not None,
                st.torque_bias_Nm, c.cancel_residual_dipole, self._m_cal,
                c.cancel_dipole_error and self.mekf.config.dipole_slice is not None,
                st.dipole_error_Am2)
        elif self.prev is not None and self.k_bdot is not None:
            dt = self.last.t_s - self.prev.t_s
            if dt > 0:
                dipole = bdot_dipole(self.prev.b_body_T, self.last.b_body_T, dt, self.k_bdot,
                                     c.m_max_Am2)
        b_now = self.last.b_body_T if self.last is not None else np.zeros(3)
        self.torque_est = compiled.cross3(dipole, b_now) * self._duty()
        return Commands(dipole_body_Am2=dipole, wheel_torque_Nm=np.zeros(3),
                        rod_on_s=c.actuation_s if c.time_sharing else None,
                        mode=self.modes.mode, estimate=self._estimate(t),
                        ideal_torque_body_Nm=ideal, note=self._take_note())

    def _update_hold(self, q_ref: np.ndarray, q_est: np.ndarray, rate_rel: np.ndarray) -> None:
        """Enter the periodic-LQR hold once the estimated errors are small, leave it when one
        exceeds `hold_exit_deg` (hysteresis); noted in the event log."""
        c = self.c
        if c.hold_law != "periodic_lqr":
            return
        err = max_abs(compiled.error_angles_321(q_ref, q_est))  # both the filter's arrays
        if self.holding:
            self.holding = err < c.hold_exit_deg * DEG
            if not self.holding:
                self._note = f"periodic-LQR hold left (estimated error {err / DEG:.0f} deg)"
        elif (err < c.hold_enter_deg * DEG
              and math.sqrt(float(rate_rel @ rate_rel)) < c.hold_enter_rate_deg_s * DEG):
            self.holding = True
            self._note = f"periodic-LQR hold entered (estimated error {err / DEG:.0f} deg)"

    def _hold_gain(self, t: float, r: np.ndarray, v: np.ndarray) -> np.ndarray:
        """K(t) of the periodic LQR, designed over two orbits of the onboard orbit and
        field from the onboard state, redesigned once an orbit."""
        n = math.sqrt(MU_EARTH_M3PS2 / float(r @ r) ** 1.5)
        period = 2.0 * math.pi / n
        step = _HOLD_GAIN_STEP_S
        if self._hold_gains is None or t - self._hold_gains[0] >= period:
            samples = int(2.0 * period / step) + 1
            b_lvlh = np.empty((samples, 3))
            rk, vk = r, v
            for k in range(samples):
                b_lvlh[k] = R_eci_lvlh(rk, vk).T @ self.field.b_eci_T(t + k * step, rk)
                rk, vk = propagate_state(rk, vk, None, step, self.nav.config)[:2]
            K = periodic_lqr_gains(self.J, n, b_lvlh, step, self._duty(),
                                   self.c.hold_bandwidth_n, self.c.hold_rate_weight)
            self._hold_gains = (t, K)
        t0, K = self._hold_gains
        return K[int(round((t - t0) / step))]

    def _take_note(self) -> str:
        note, self._note = self._note, ""
        return note

    def _switch_noise(self, t: float) -> None:
        """The pointing-phase rate process noise, once the PD law has acted long enough;
        back to the acquisition value when it stops (or the filter restarts)."""
        if self._point_noise is None:
            return
        want = (self.pointing_since_s is not None
                and t - self.pointing_since_s >= self.c.point_noise_after_s)
        if want != self._noise_switched and self.mekf.state is not None:
            self.mekf.set_rate_noise(self._point_noise if want else self._rate_noise)
            self._noise_switched = want
            if want:
                for sl, sigma, noise in self._held_blocks():
                    self.mekf.reset_block(sl, sigma, np.zeros(3))
                    self.mekf.set_block_noise(sl, noise)
            else:
                self._hold_torque_bias()

    def _held_blocks(self):
        """(slice, sigma, noise) of the state groups held at zero outside pointing."""
        mc, c = self.mekf.config, self.c
        out = []
        if c.torque_bias_in_pointing_only and mc.torque_slice is not None:
            out.append((mc.torque_slice, c.torque_bias_sigma_Nm, mc.torque_bias_noise_Nm_rts))
        if c.dipole_error_in_pointing_only and mc.dipole_slice is not None:
            out.append((mc.dipole_slice, c.dipole_error_sigma_Am2, mc.dipole_error_noise_Am2_rts))
        return out

    def _hold_torque_bias(self, f: MagMekf | None = None) -> None:
        f = f or self.mekf
        if f.state is None:
            return
        for sl, _, _ in self._held_blocks():
            f.reset_block(sl, 1e-12, np.zeros(3))
            f.set_block_noise(sl, 0.0)

    def _duty(self) -> float:
        return self.c.actuation_s / self.T if self.c.time_sharing else 1.0

    def _estimate(self, t: float) -> Estimate | None:
        return estimate_message(self.mekf.state, self.nav, t)


def _max_attitude_variance(P: np.ndarray) -> float:
    """``np.max(np.diag(P)[:3])`` (NaN if one is NaN), without numpy's overhead."""
    return nan_max((float(P[0, 0]), float(P[1, 1]), float(P[2, 2])))


@njit(cache=True)
def _lvlh_errors(r, v, q, w, b_eci):
    """The PD law's inputs from the onboard state: q_ref = q_eci_lvlh, the error angles and
    the rate relative to LVLH (`attitude_rate_errors` with `w_lvlh_eci_eci_radps`), and the
    model field in body axes. Compiled: the same arithmetic as those functions (tests)."""
    q_ref = compiled.R_to_q(compiled.R_eci_lvlh(r, v))
    w_ref = compiled.cross3(r, v) / (r @ r)
    angle_vec, rate_rel = errors_kernel(q_ref, q, w, w_ref)
    return q_ref, angle_vec, rate_rel, compiled.q_rotate(compiled.q_conj(q), b_eci)


_PD, _LQR, _HOLD = 0, 1, 2  # `_pointing_dipole`'s laws
_NO_GAIN = np.zeros((3, 6))


@njit(cache=True)
def _pointing_dipole(law, K, kp, kd, angle_vec, rate_rel, b_body, duty, m_max, clip,
                     feedforward_bias, torque_bias, cancel_dipole, m_cal, cancel_error,
                     dipole_error):
    """The pointing laws' dipole (`CoarseAdcs._control`), compiled with the same arithmetic:
    the periodic-LQR hold's ``m = −K(t) x`` (x = [angle, rate]) and its torque ``m × b`` over
    the duty; else the ideal torque of the asymptotic LQR ``−K x`` or the PD law
    ``−Kp θ − Kd ω`` (Eqs 61-63; minus the estimated torque bias with ``feedforward_bias``)
    and its least-squares dipole (`rods._dipole_for_torque`, clipped or scaled); then the
    residual dipole's cancellation ``−m_cal / duty`` (the rods act for ``duty`` of the
    cycle, the dipole all of it; with ``cancel_error`` plus the estimated error) and the
    per-axis limit (`bdot._saturate`). Returns (ideal torque, dipole)."""
    if law == _HOLD:
        m_law = -K @ np.concatenate((angle_vec, rate_rel))
        ideal = compiled.cross3(m_law, b_body) * duty
    else:
        if law == _LQR:
            ideal = -K @ np.concatenate((angle_vec, rate_rel))
        else:
            ideal = -kp * angle_vec - kd * rate_rel
        if feedforward_bias:
            ideal = ideal - torque_bias
        m_law = _dipole_for_torque(ideal, b_body, m_max, clip)
    m_ff = np.zeros(3)
    if cancel_dipole:
        m_ff = -(m_cal + dipole_error if cancel_error else m_cal) / duty
    return ideal, _saturate(m_law + m_ff, m_max)


@njit(cache=True)
def _all_finite(q, P, w):
    """A filter's state and covariance are finite (its divergence test, once a reading)."""
    return np.isfinite(q).all() and np.isfinite(P).all() and np.isfinite(w).all()
