"""Fine ADCS flight software: star-tracker MEKF with the wheel dynamics, quaternion PD on the
reaction wheels to the LVLH (nadir) attitude, and momentum dumping with the torque rods
(paper sections III.A, V.C-D; docs/fsw.md).

Determination. The MEKF of `estimation.mag_mekf` (state [δθ, δω] plus three torque-bias and
three dipole-error states, full quaternion outside, Eqs 50-69 completed) with the star
tracker as measurement: the tracker's GCRF quaternion of its own frame, mapped to the body
through the nominal mount, gives the attitude error ``δθ_meas = log(q̂⁻¹ ⊗ q_meas)`` with H
= [I 0] and R the tracker's noise (15", 15", 70" 1σ about its x, y, z, Table IV) rotated
into body axes. The propagation over each cycle knows the wheels' reaction on the bus as the
tachometers measured it, −Δh_w/T (motor torque, friction, speed limits and all), the
measured wheel momentum, the rods' torque, gravity gradient and the calibrated residual
dipole; the torque-bias states (the aerodynamic torque, nearly constant in the body while
LVLH is held, multiplied by its dynamic pressure's known change along the orbit — 23 % peak
to peak on fine_nadir_v1's orbit, from the height above the ellipsoid,
`dynamic_pressure_ratio`) and the dipole-error states (the calibration's error, whose torque
turns with the field) absorb the rest, learnt while the tracker is valid. No gyro (the
paper's design): the rate is estimated, and a tracker outage (sun or Earth in its exclusion
cone) is flown through by propagating. With the commanded torque alone a few minutes of
outage let the estimate drift by tens of degrees while the wheels' friction acted (measured
on fine_nadir_v1); a low-passed friction estimate (command − Δh_w/T) lagged the Coulomb
friction's sign flips when a wheel crossed zero speed during slews (1.5 deg in 40 s of
outage on fine_sun_exclusion_v1); an unscaled bias let fine_nadir_v1's ~950 s outage end
0.51-0.65 deg off over three noise seeds, the scaled one 0.34-0.49 deg.

Control. ``u = −Kp 2 sgn(q_e0) q_e,vec − Kd (ω̂ − ω_cmd)`` (Eqs 61-63) with the paper's
gains (`gains.design_pd_gains`, Eqs 19-35 corrected: a three-axis torque is what the wheels
give), on the error to the guidance's command (`guidance`: target, slew limiter, sun
keep-out; ω_cmd is the LVLH rate in a nadir hold), plus its J ω̇_cmd feed-forward and the
gyroscopic term ω̂ × (J ω̂ + h_w) so the wheels' momentum and a slew's rate do not couple the
axes (Eqs 70-72): at the 0.8 deg/s slew rate ω × Jω is ~0.3 mN m, which without the term
left a 6 deg lag on fine_slew_v1. The wheel command is the reaction, τ_motor = τ_mag − u,
with τ_mag the known magnetic torque (rods plus the calibrated residual dipole: the dump's
torque while dumping) taken by the wheels too, limited per wheel to its maximum torque (the
driver also stops a wheel at its speed limit).

Momentum management (flight rule 2). When |h_w| exceeds ``dump_start_fraction`` of the
capacity the rods apply m = k (h_w × B)/|B|² (saturated, direction kept) until it falls below
``dump_stop_fraction``; the torque m × B = −k h_w⊥ removes the stored momentum while the
wheels keep pointing. B is the onboard model field rotated by the star-tracker attitude, so
the magnetometer is not needed and flight rule 1 does not constrain the dump.

Onboard frame: the GPS navigator's and the LVLH reference's inertial frame is GCRF through
IAU 2006/2000A by default (``onboard_frame = "iau2006"``), the star tracker's own frame. With
the paper's GMST-only model (``"gmst"``) the LVLH reference sits in a frame ~0.36° (the
precession since J2000) from the tracker's, and that shows in the pointing error: the
cost of the paper's onboard frame model.
"""

import math
from dataclasses import dataclass, replace

import numpy as np

from bench.astro import compiled, erfa_kernels
from bench.astro.constants import MU_EARTH_M3PS2, W_EARTH_ERA_RADPS
from bench.astro.frames import R_eci_lvlh, ecef_to_geodetic
from bench.astro.quaternion import q_conj, q_rotate, q_to_R
from bench.astro.sun_almanac import sun_mod_m
from bench.astro.time import Epoch
from bench.astro.vector import cross3
from bench.fsw.control.bdot import _saturate
from bench.fsw.control.gains import design_pd_gains
from bench.fsw.control.pd import errors_kernel
from bench.fsw.estimation.mag_mekf import MagMekf, MagMekfConfig
from bench.fsw.estimation.message import estimate_message
from bench.fsw.guidance.guidance import Guidance, GuidanceConfig, predicted_albedo
from bench.fsw.guidance.targets import BORESIGHT_BODY, PointingTarget
from bench.fsw.interface import Commands, Estimate, FswContext, Measurements
from bench.fsw.navigation.gps_nav import GpsNavConfig, GpsNavigator, _propagate_state
from bench.fsw.navigation.relnav import RelativeNavigator, RelNavConfig
from bench.fsw.onboard_field import OnboardField, OnboardFieldConfig, _turned_field
from bench.jit import njit

ARCSEC = math.pi / (180.0 * 3600.0)
DEG = math.pi / 180.0


@dataclass(frozen=True)
class Config:
    """[fsw.config] of a fine scenario (keys in file units)."""

    star_tracker_sigma_arcsec: tuple[float, float, float] = (15.0, 15.0, 70.0)  # Table IV
    wheel_max_torque_Nm: float = 3e-3  # Table X: >= 2.96 mN m
    wheel_capacity_Nms: float = 0.1  # Table X
    wheel_spin_inertia_kgm2: float = 1.5915e-4  # model card: 0.1 N m s at 6000 rpm
    disturbance_torque_Nm: float = 66.7e-6  # gain design: Table IX worst-case sum
    allowed_error_deg: float = 3.0  # gain design: ADC-4
    dump_start_fraction: float = 0.5
    dump_stop_fraction: float = 0.1
    dump_gain_per_s: float = 5e-3  # k of m = k (h x B)/|B|^2
    m_max_Am2: float = 10.0
    actuation_s: float = 0.6
    residual_dipole_Am2: tuple[float, float, float] = (0.5, 0.5, 0.5)  # ground calibration
    filter_torque_noise_Nm: float = 5e-6  # unmodelled torque behind the rate process noise
    # Torque-bias states (aerodynamic torque): learnt while the tracker is valid, they carry
    # the propagation through its outages
    torque_bias_sigma_Nm: float = 1e-5
    torque_bias_noise_Nm_rts: float = 1e-8
    # ... scaled by the dynamic pressure's known change along the orbit (density scale height
    # at 500 km, Vallado Table 8-4); 0 = no scaling (the bias constant in the body)
    aero_scale_height_km: float = 63.8
    # and states for the residual dipole's calibration error (P0 sigma, A m^2)
    dipole_error_sigma_Am2: float = 0.3
    onboard_field_model: str = "WMM2020"
    onboard_field_degree: int = 8
    onboard_frame: str = "iau2006"  # GCRF like the star tracker; "gmst": the paper's model
    # Guidance (docs/fsw.md "Guidance"): LVLH until a target event; slews, sun keep-out
    slew_rate_deg_s: float = 0.8  # >= 0.5 (paper's sizing), < the tracker's 1 deg/s
    slew_accel_fraction: float = 0.8  # of the wheels' torque over the largest inertia
    keep_out_deg: float = 20.0  # ADC-5 15 deg + 5 deg for the pointing and knowledge error
    sun_alarm_deg: float = 15.0  # sun sensor: retreat if it reads the Sun closer than this
    sun_alarm_clear_s: float = 60.0
    # Relative navigation (cubesat target): the planned separation state, LVLH, at t = 0,
    # and its 1-sigma; None: no CubeSat
    cubesat_deploy_lvlh_m: tuple[float, float, float] | None = None
    cubesat_deploy_velocity_lvlh_mps: tuple[float, float, float] = (0.0, 0.0, 0.0)
    relnav_sigma_pos_m: float = 5.0
    relnav_sigma_vel_mps: float = 5e-3
    los_sigma_deg: float = 0.05  # the imager's centroiding, per axis

    def __post_init__(self):
        if not 0.0 < self.dump_stop_fraction < self.dump_start_fraction <= 1.0:
            raise ValueError("need 0 < dump_stop_fraction < dump_start_fraction <= 1")
        if not (self.slew_rate_deg_s > 0 and 0 < self.slew_accel_fraction <= 1):
            raise ValueError("need slew_rate_deg_s > 0 and 0 < slew_accel_fraction <= 1")
        if not 0 < self.sun_alarm_deg <= self.keep_out_deg < 90:
            raise ValueError("need 0 < sun_alarm_deg <= keep_out_deg < 90")


def momentum_dump_dipole(h_w_Nms: np.ndarray, b_body_T: np.ndarray, gain_per_s: float
                         ) -> np.ndarray:
    """Cross-product dump law m = k (h_w × B)/|B|² (A m², body): its torque on the bus,
    m × B = −k h_w⊥, removes the stored momentum's component across the field at rate k;
    the wheels, holding the attitude, absorb the torque and slow down."""
    return _dump_dipole(np.asarray(h_w_Nms, dtype=float), np.asarray(b_body_T, dtype=float),
                        float(gain_per_s))


@njit(cache=True)
def _dump_dipole(h_w_Nms, b_body_T, gain_per_s):
    """`momentum_dump_dipole`, compiled (the dot product through BLAS, as numpy's)."""
    return gain_per_s * compiled.cross3(h_w_Nms, b_body_T) / (b_body_T @ b_body_T)


class FineAdcs:
    """The fine flight software (docs/fsw.md): `step(Measurements) -> Commands`."""

    Config = Config

    def __init__(self, config: Config | None, context: FswContext):
        c = config or Config()
        self.c = c
        self.T = context.fsw_period_s
        self.J = np.asarray(context.inertia_kgm2, dtype=float)
        self.q_body_st = np.asarray(context.q_body_star_tracker, dtype=float)
        self._q_st_body = q_conj(self.q_body_st)
        self.p_imager_body = np.asarray(context.p_body_imager_m, dtype=float)
        self.epoch = epoch = Epoch.from_iso(context.epoch_utc_iso)
        self.nav = GpsNavigator(GpsNavConfig(frame=c.onboard_frame), epoch)
        self.field = OnboardField(OnboardFieldConfig(c.onboard_field_model,
                                                     c.onboard_field_degree,
                                                     c.onboard_frame), epoch)
        rate_noise = c.filter_torque_noise_Nm / float(np.max(np.diag(self.J)))
        self.mekf = MagMekf(MagMekfConfig(rate_noise_radps2_rtHz=rate_noise,
                                          initial_attitude_sigma_rad=1.0 * DEG,
                                          initial_rate_sigma_radps=0.5 * DEG,
                                          residual_dipole_Am2=c.residual_dipole_Am2,
                                          torque_bias_sigma_Nm=c.torque_bias_sigma_Nm,
                                          torque_bias_noise_Nm_rts=c.torque_bias_noise_Nm_rts,
                                          dipole_error_sigma_Am2=c.dipole_error_sigma_Am2),
                            self.J)
        R_bs = q_to_R(self.q_body_st)
        sig = np.asarray(c.star_tracker_sigma_arcsec) * ARCSEC
        self.R_st_body = R_bs @ np.diag(sig ** 2) @ R_bs.T
        self.guidance = Guidance(
            GuidanceConfig(slew_rate_radps=c.slew_rate_deg_s * DEG,
                           slew_accel_radps2=c.slew_accel_fraction * c.wheel_max_torque_Nm
                           / float(np.max(np.diag(self.J))),
                           keep_out_rad=c.keep_out_deg * DEG, alarm_rad=c.sun_alarm_deg * DEG,
                           alarm_clear_s=c.sun_alarm_clear_s),
            PointingTarget())
        self.relnav = None if c.cubesat_deploy_lvlh_m is None else RelativeNavigator(
            RelNavConfig(los_sigma_rad=c.los_sigma_deg * DEG), 0.0, c.cubesat_deploy_lvlh_m,
            c.cubesat_deploy_velocity_lvlh_mps, c.relnav_sigma_pos_m, c.relnav_sigma_vel_mps)
        self._m_res = np.asarray(c.residual_dipole_Am2, dtype=float)
        self.h_w = np.zeros(3)
        self.wheel_cmd = np.zeros(3)  # motor torque held over the current cycle
        self._tau_rods = np.zeros(3)  # the rods' known torque over the current cycle
        self.wheel_hdot_Nm: np.ndarray | None = None  # measured dh_w/dt over the last cycle
        self._tach_prev = None
        self.torque_est = np.zeros(3)  # known torque on the bus over the current cycle
        self.gains = None
        self.dumping = False
        self.mode = "FINE_POINT"
        self._sun_cache: tuple[float, np.ndarray] | None = None
        self._geometry_kept: dict = {}  # t -> (Sun vector, `_geometry`'s answer)
        self._env_grid: dict[int, tuple[np.ndarray, np.ndarray]] = {}  # cycle -> (r, b)

    def command_mode(self, mode: str) -> None:
        self.mode = mode

    def command_target(self, target: PointingTarget) -> None:
        """A ground command: point at `target` (slewing to it within the limits)."""
        if target.kind == "cubesat" and self.relnav is None:
            raise ValueError("a cubesat target needs fsw.config cubesat_deploy_lvlh_m")
        self.guidance.command(target)

    def step(self, meas: Measurements) -> Commands:
        self.ingest(meas)
        return self.control(meas.time_s)

    def enter(self) -> None:
        """(Re)start fine pointing: the guidance's command starts at the current estimate."""
        self.guidance.q_cmd = None
        self.dumping = False

    def coast(self, commands: Commands, tau_rods_body_Nm: np.ndarray) -> None:
        """Another ADCS flew this cycle (the mode manager): keep the filter's torque model
        right — its wheel command and the rods' torque."""
        self.wheel_cmd = np.asarray(commands.wheel_torque_Nm, dtype=float)
        self._tau_rods = np.asarray(tau_rods_body_Nm, dtype=float)
        self.torque_est = -self.wheel_cmd + self._tau_rods

    def ingest(self, meas: Measurements) -> None:
        """Navigation, wheel friction, attitude and relative navigation from the messages."""
        t = meas.time_s
        for fix in meas.gps:
            if fix.valid:
                self.nav.update(fix.t_s, fix.r_ecef_m, fix.v_ecef_mps)
                self._env_grid.clear()
                if self.gains is None:
                    n = math.sqrt(MU_EARTH_M3PS2 / float(np.linalg.norm(self.nav.r_eci_m)) ** 3)
                    self.gains = design_pd_gains(self.J, n, self.c.disturbance_torque_Nm,
                                                 self.c.allowed_error_deg * DEG)
        if meas.wheel_tach:
            tach = meas.wheel_tach[-1]
            h = self.c.wheel_spin_inertia_kgm2 * np.asarray(tach.speed_radps, float)
            if self._tach_prev is not None and tach.t_s > self._tach_prev[0]:
                # the wheels' reaction on the bus over the cycle just flown, measured: motor
                # torque, friction and speed limits included (their sum telescopes, so the
                # tachometer noise does not accumulate in the rate)
                hdot = (h - self._tach_prev[1]) / (tach.t_s - self._tach_prev[0])
                self.torque_est = -hdot + self._tau_rods
                self.wheel_hdot_Nm = hdot
            self._tach_prev = (tach.t_s, h)
            self.h_w = h
        valid = [st for st in meas.star_tracker if st.valid]
        if valid:
            times = [st.t_s for st in valid]
            q_body = _body_attitudes(np.array([st.q_eci_sensor for st in valid], dtype=float),
                                     self._q_st_body)
            if self.mekf.state is None:  # the first reading starts it, the rate unknown
                self.mekf.initialize(q_body[0].copy(), np.zeros(3), times[0])  # (σ 0.5 deg/s)
                times, q_body = times[1:], q_body[1:]
            if times:
                self._update_attitudes(times, q_body)
        if self.mekf.state is not None:
            self._propagate(t)
        for m in meas.sun_sensor:
            self._monitor_sun(m)
        for m in meas.target_los:
            if m.valid:
                self._update_relnav(m)

    def _monitor_sun(self, m) -> None:
        """The sun sensor to the guidance's independent monitor, with its predicted albedo."""
        st = self.mekf.state
        if st is None or not self.nav.initialised:
            return
        r, _ = self.nav.state_at(m.t_s)
        albedo = predicted_albedo(q_rotate(st.q_eci_body, BORESIGHT_BODY), r,
                                  _unit_difference(self._sun_eci_m(m.t_s), r))
        self.guidance.sun_sensor(m.t_s, m.cos_angle if m.valid else None, albedo)

    def _update_relnav(self, m) -> None:
        st = self.mekf.state
        if self.relnav is None or st is None or not self.nav.initialised:
            return
        r, v = self.nav.state_at(m.t_s)
        R_lvlh_body = R_eci_lvlh(r, v).T @ q_to_R(st.q_eci_body)
        sigma_att = float(np.max(np.sqrt(np.diag(st.P)[:3])))
        self.relnav.update_los(m.t_s, R_lvlh_body @ np.asarray(m.u_body, float),
                               R_lvlh_body @ self.p_imager_body, _mean_motion(r, v),
                               extra_sigma_rad=sigma_att)

    def _propagate(self, t: float) -> None:
        if self.mekf.state is None:
            return
        if not self.nav.initialised:  # tracker before the first GPS fix: no position yet
            self.mekf.propagate(t, self.torque_est, self.h_w)
            return
        k, w = self._cycle_of(t)
        if w < 1e-9:  # a whole cycle (the usual case): its grid point itself
            r, b, scale = self._grid(k)
        else:
            rows = self._positions_and_fields([t])
            r, b, scale = rows[0][0], rows[1][0], float(rows[2][0])
        self.mekf.propagate(t, self.torque_est, self.h_w, r_eci_m=r, b_eci_T=b,
                            torque_bias_scale=scale)

    def _update_attitudes(self, times: list[float], q_meas: np.ndarray) -> None:
        """The filter through the cycle's tracker readings (times, body attitudes n x 4),
        each propagated to and updated with, in one call (`MagMekf.update_attitudes`)."""
        if not self.nav.initialised:  # tracker before the first GPS fix: no position yet
            self.mekf.update_attitudes(times, q_meas, self.R_st_body, self.torque_est, self.h_w)
            return
        r, b, scale = self._positions_and_fields(times)
        self.mekf.update_attitudes(times, q_meas, self.R_st_body, self.torque_est, self.h_w,
                                   r_eci_m=r, b_eci_T=b, torque_bias_scale=scale)

    def _positions_and_fields(self, times: list[float]
                              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Onboard positions and model fields at the times, for the filter's torque models,
        interpolated linearly between the whole cycles around each (the tracker's 5 Hz time
        tags fall in between): the chord of the orbit is < 1 m from the arc over a 1 s cycle
        and the field's direction turns ~1e-3 rad per second, so the gravity-gradient and
        dipole torques are unchanged to ~1e-10 N m, while the orbit and the field model are
        evaluated once a cycle instead of at every tracker reading. Third: the torque-bias
        states' scale, `dynamic_pressure_ratio`. Arrays (n x 3, n x 3, n): the whole cycles
        needed, in time order (`_grid`), then the rows from them in one compiled call
        (`_between_rows`)."""
        cycles = [self._cycle_of(t) for t in times]
        ks = sorted({k for k, _ in cycles}.union(k + 1 for k, w in cycles if w >= 1e-9))
        grid = [self._grid(k) for k in ks]
        row = {k: i for i, k in enumerate(ks)}
        return _between_rows(np.array([w for _, w in cycles]),
                             np.array([row[k] for k, _ in cycles]),
                             np.array([row[k + 1] if w >= 1e-9 else row[k] for k, w in cycles]),
                             np.array([g[0] for g in grid]), np.array([g[1] for g in grid]),
                             np.array([g[2] for g in grid]))

    def _cycle_of(self, t: float) -> tuple[int, float]:
        """The whole cycle k at or just before t (within 1e-9 of a cycle counts as on it) and
        the fraction w of the cycle since it: ``t = (k + w) T``."""
        k = math.floor(t / self.T + 1e-9)
        return k, t / self.T - k

    def _grid(self, k: int) -> tuple[np.ndarray, np.ndarray, float]:
        """Onboard position, model field and torque-bias scale at the whole cycle k: the
        navigator's state, its ECEF form, `dynamic_pressure_ratio` and the field in one
        compiled call (`_grid_point`) when the navigator and the field are mid-way (neither
        the state kept nor the full Earth model due), else through their own calls."""
        hit = self._env_grid.get(k)
        if hit is None:
            if len(self._env_grid) > 4:
                self._env_grid.clear()
            t = k * self.T
            H = self.c.aero_scale_height_km * 1e3
            state = self.nav.state_kernel_args(t)
            turn = self.field.turn_kernel_args(t)
            if state is not None and turn is not None and H > 0:
                r, v, scale, ok, b = _grid_point(*state, H, *turn)
                if not ok:
                    ecef_to_geodetic(compiled.to_rotating(*state[4:], r, v)[0])  # raises
                self.nav.keep_state(t, r, v)
                self.field.keep(t, r, b)
                hit = self._env_grid[k] = (r.copy(), b.copy(), scale)
            else:
                r, v = self.nav.state_at(t)
                r_ecef, _ = self.nav.ecef_state_at(t)
                scale = dynamic_pressure_ratio(r_ecef, r, v, H) if H > 0 else 1.0
                hit = self._env_grid[k] = (r, self.field.b_eci_T(t, r), scale)
        return hit

    def _sun_eci_m(self, t: float) -> np.ndarray:
        """Onboard solar ephemeris: the Almanac's low-precision formula (0.01 deg) in the mean
        equator and equinox of date, used as is in the onboard inertial frame — 0.36 deg of
        precession from GCRF in 2026, inside the keep-out's 5 deg margin. Once per minute:
        the Sun moves 0.04 deg per hour."""
        if self._sun_cache is None or abs(t - self._sun_cache[0]) > 60.0:
            self._sun_cache = (t, sun_mod_m(self.epoch.plus_seconds(t)))
        return self._sun_cache[1]

    def _geometry(self, t: float):
        """Onboard (r, v, Sun unit, line of sight unit or None) at t, ECI. Kept for the
        cycle's control step (`control` empties it), while the ephemeris gives the same Sun:
        the guidance asks for t, t + T, then t again."""
        sun_m = self._sun_eci_m(t)
        kept = self._geometry_kept.get(t)
        if kept is not None and kept[0] is sun_m:
            return kept[1]
        r, v = self.nav.state_at(t)
        los = None
        if self.relnav is not None:
            rho = self.relnav.rho_at(t, _mean_motion(r, v))
            p = q_rotate(self.mekf.state.q_eci_body, self.p_imager_body)
            d = R_eci_lvlh(r, v) @ rho - p
            los = d / np.linalg.norm(d)
        geometry = (r, v, _unit_difference(sun_m, r), los)
        self._geometry_kept[t] = (sun_m, geometry)
        return geometry

    def control(self, t: float) -> Commands:
        """This cycle's commands from the current estimate (after `ingest`)."""
        c, st = self.c, self.mekf.state
        self._geometry_kept = {}
        wheel_cmd, dipole, ideal, g = np.zeros(3), np.zeros(3), None, None
        if st is not None and self.nav.initialised and self.gains is not None:
            g = self.guidance.step(t, self.T, st.q_eci_body, self._geometry)
            r, _ = self.nav.state_at(t)
            h_norm = compiled.norm(self.h_w)
            cap = c.wheel_capacity_Nms
            # a slew parks momentum in the wheels only for its duration: no dump start
            self.dumping = (h_norm > c.dump_start_fraction * cap and not g.slewing) or \
                (self.dumping and h_norm > c.dump_stop_fraction * cap)
            ideal, wheel_cmd, dipole, tau_rods = wheel_and_rod_law(
                g.q_eci_cmd, st.q_eci_body, st.w_body_radps, g.w_cmd_eci_radps,
                g.wdot_cmd_eci_radps2, self.gains.kp_Nm_per_rad, self.gains.kd_Nms_per_rad,
                self.J, self.h_w, self.field.b_eci_T(t, r), self.dumping,
                float(c.dump_gain_per_s), c.actuation_s / self.T, self._m_res,
                float(c.m_max_Am2), float(c.wheel_max_torque_Nm))
            # on the bus over the next cycle, until the tachometers measure it: the motor
            # torque's reaction (friction unknown) and the rods'
            self.torque_est = -wheel_cmd + tau_rods
            self._tau_rods = tau_rods
        self.wheel_cmd = wheel_cmd
        flags = () if g is None else tuple(name for name, on in (
            ("slewing", g.slewing), ("sun_keep_out", g.excluding), ("sun_alarm", g.alarm))
            if on)
        return Commands(dipole_body_Am2=dipole, rod_on_s=c.actuation_s, wheel_torque_Nm=wheel_cmd,
                        mode=("DESAT" if self.dumping else self.mode),
                        estimate=self._estimate(t), ideal_torque_body_Nm=ideal,
                        q_ref_eci_body=None if g is None else g.q_eci_cmd, flags=flags)

    def _estimate(self, t: float) -> Estimate | None:
        est = estimate_message(self.mekf.state, self.nav, t)
        if est is None or self.relnav is None or not self.nav.initialised:
            return est
        r, v = self.nav.state_at(t)
        rho = self.relnav.rho_at(t, _mean_motion(r, v))
        return replace(est, target_rel_eci_m=R_eci_lvlh(r, v) @ rho)


H_REF_M, V_REF_MPS = 500e3, 7600.0  # `dynamic_pressure_ratio`'s reference


def dynamic_pressure_ratio(r_ecef_m: np.ndarray, r_eci_m: np.ndarray, v_eci_mps: np.ndarray,
                           scale_height_m: float, h_ref_m: float = H_REF_M,
                           v_ref_mps: float = V_REF_MPS) -> float:
    """The aerodynamic torque's known shape along the orbit, ρ v_rel² relative to a reference:
    an exponential density in the height above the WGS-84 ellipsoid (13 km higher at 51.6°
    latitude than at the equator on a circular orbit: 18 % less density at a 64 km scale
    height) and the speed relative to the co-rotating atmosphere, v − ω⊕ × r (Vallado
    §8.6.2). The torque-bias states, multiplied by it, stand for the aerodynamic torque at
    the reference. Compiled (`_dynamic_pressure_ratio`: the height from ERFA's gc2gd as
    `frames.ecef_to_geodetic`, the same arithmetic)."""
    r_ecef = np.asarray(r_ecef_m, dtype=float)
    ratio, ok = _dynamic_pressure_ratio(r_ecef, np.asarray(r_eci_m, dtype=float),
                                        np.asarray(v_eci_mps, dtype=float),
                                        float(scale_height_m), float(h_ref_m),
                                        float(v_ref_mps))
    if not ok:
        ecef_to_geodetic(r_ecef)  # raises, as ERFA does
    return ratio


_EARTH_RATE_ECI = np.array([0.0, 0.0, W_EARTH_ERA_RADPS])


@njit(cache=True)
def _dynamic_pressure_ratio(r_ecef_m, r_eci_m, v_eci_mps, scale_height_m, h_ref_m, v_ref_mps):
    """`dynamic_pressure_ratio` after its conversions: (ratio, ok), ok False for ERFA's
    error status."""
    _, _, h, status = erfa_kernels.gc2gd(1, r_ecef_m[0], r_ecef_m[1], r_ecef_m[2])
    if status != 0:
        return 0.0, False
    v_rel = v_eci_mps - compiled.cross3(_EARTH_RATE_ECI, r_eci_m)
    return math.exp(-(h - h_ref_m) / scale_height_m) * (v_rel @ v_rel) / v_ref_mps ** 2, True


@njit(cache=True)
def _grid_point(r_fix_m, v_fix_mps, dt_s, max_step_s, R_ecef_eci, w_ecef_radps,
                scale_height_m, angle_rad, R_anchor, *field_args):
    """`FineAdcs._grid`'s four calls in one: the navigator's state propagated by dt_s
    (`gps_nav._propagate_state`), its ECEF position (`compiled.to_rotating`), the dynamic
    pressure ratio (`_dynamic_pressure_ratio`, at the wrapper's reference) and
    the onboard field there (`onboard_field._turned_field`). Returns (r, v, ratio, ok,
    b)."""
    r, v = _propagate_state(r_fix_m, v_fix_mps, dt_s, max_step_s)
    r_ecef, _ = compiled.to_rotating(R_ecef_eci, w_ecef_radps, r, v)
    ratio, ok = _dynamic_pressure_ratio(r_ecef, r, v, scale_height_m, H_REF_M, V_REF_MPS)
    return r, v, ratio, ok, _turned_field(angle_rad, R_anchor, r, *field_args)


@njit(cache=True)
def wheel_and_rod_law(q_eci_cmd, q_eci_body, w_body_radps, w_cmd_eci_radps,
                      wdot_cmd_eci_radps2, kp_Nm_per_rad, kd_Nms_per_rad, J, h_w_Nms,
                      b_eci_T, dumping, dump_gain_per_s, duty, m_res_body_Am2, m_max_Am2,
                      wheel_max_torque_Nm):
    """One cycle's control law (`FineAdcs.control`, docs in the module's header), compiled:
    the quaternion PD torque (`pd.pd_torque`) plus J ω̇_cmd in body axes, the gyroscopic
    terms ω̂ × (J ω̂ + h_w) (Eq. 70), the rods' dipole — the momentum dump's
    (`momentum_dump_dipole`, if dumping) and the residual dipole's feed-forward, each
    divided by the duty cycle (actuation time / cycle), saturated per axis
    (`bdot.saturate_per_axis`) — their torque over the cycle, and the wheel command
    τ_mag − u limited to the wheels' torque: the wheels also take the known magnetic torque
    τ_mag (the dump's, and what is left of the residual dipole's after the feed-forward), so
    the PD law does not see it. The same operations in the same order as those
    functions (tests/test_fine_control.py checks it bit for bit). Returns (ideal torque, wheel
    command, dipole, rods' torque), body axes."""
    angle_vec, rate_rel = errors_kernel(q_eci_cmd, q_eci_body, w_body_radps, w_cmd_eci_radps)
    q_body_eci = compiled.q_conj(q_eci_body)
    ideal = (-kp_Nm_per_rad * angle_vec - kd_Nms_per_rad * rate_rel) + \
        J @ compiled.q_rotate(q_body_eci, wdot_cmd_eci_radps2)
    u = ideal + compiled.cross3(w_body_radps, J @ w_body_radps + h_w_Nms)
    b_body = compiled.q_rotate(q_body_eci, b_eci_T)
    m_ff = -m_res_body_Am2 / duty
    if dumping:
        m_dump = _dump_dipole(h_w_Nms, b_body, dump_gain_per_s) / duty
    else:
        m_dump = np.zeros(3)
    dipole = _saturate(m_dump + m_ff, m_max_Am2)
    tau_rods = compiled.cross3(dipole, b_body) * duty
    tau_mag = tau_rods + compiled.cross3(m_res_body_Am2, b_body)
    wheel = np.minimum(np.maximum(tau_mag - u, -wheel_max_torque_Nm), wheel_max_torque_Nm)
    return ideal, wheel, dipole, tau_rods


def _mean_motion(r: np.ndarray, v: np.ndarray) -> float:
    """Orbit rate |r × v|/|r|² (rad/s): the LVLH frame's."""
    return float(np.linalg.norm(cross3(r, v))) / float(r @ r)


@njit(cache=True)
def _body_attitudes(q_eci_sensor, q_sensor_body):
    """Each row's ``q_eci_sensor ⊗ q_sensor_body`` (`compiled.q_mul`): the tracker's readings
    as body attitudes through the nominal mount."""
    out = np.empty_like(q_eci_sensor)
    for i in range(q_eci_sensor.shape[0]):
        out[i] = compiled.q_mul(q_eci_sensor[i], q_sensor_body)
    return out


@njit(cache=True)
def _unit_difference(a, b):
    """(a − b)/|a − b|, the norm as numpy's (the square root of BLAS's dot product)."""
    d = a - b
    return d / math.sqrt(d @ d)


@njit(cache=True)
def _between_rows(w, i0, i1, r_grid, b_grid, s_grid):
    """`_between` and the scale's ``(1 − w) s0 + w s1`` for each row, between the grid
    points i0 and i1 (rows of r_grid, b_grid, s_grid), the start point's values themselves
    where w < 1e-9 (`FineAdcs._positions_and_fields`)."""
    n = w.shape[0]
    r, b, s = np.empty((n, 3)), np.empty((n, 3)), np.empty(n)
    for i in range(n):
        j, k = i0[i], i1[i]
        if w[i] >= 1e-9:
            r[i], b[i] = _between(w[i], r_grid[j], r_grid[k], b_grid[j], b_grid[k])
            s[i] = (1.0 - w[i]) * s_grid[j] + w[i] * s_grid[k]
        else:
            r[i], b[i], s[i] = r_grid[j], b_grid[j], s_grid[j]
    return r, b, s


@njit(cache=True)
def _between(w, r0, r1, b0, b1):
    """Position and field interpolated at w in [0, 1) between two grid instants (compiled:
    the same arithmetic as in numpy, six array operations a tracker reading)."""
    return (1.0 - w) * r0 + w * r1, (1.0 - w) * b0 + w * b1
