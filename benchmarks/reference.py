"""The reference configuration of issue 7 (item 2): wheels under PD on the true attitude.

3 h at a 0.1 s RK4 step with gravity, J2 and gravity gradient (the plant's compiled passive
callback, evaluated at every RK4 stage), the WMM2025 truth field at 1 s with linear
interpolation in between, three reaction wheels under quaternion-feedback PD to LVLH on the
TRUE attitude ("ideal sensors": no sensors, no estimator) at the FSW rate of 1 Hz, the wheel
torque held in between, and a sample recorded every 10 s (`reference_v1.toml`).

The plant is the one the validation tests check: `bench.sim.build.build_plant` from the
scenario, MuJoCo stepping the bus and the three wheel hinges. What is compiled here is the
1 Hz work, in one numba call per cycle (`reference_cycle`):

- the truth field exactly as `bench.sim.environment_stage.EnvironmentStage.update` computes
  it: B_eci at t_k and at t_k + T (position predicted as r + v T + g T^2/2), from the
  stage's frozen field model and the same compiled spherical-harmonic kernel
  (`bench.geomag.sh_kernel.b_ecef_nT`), and the same Earth rotation R(t) = R3(w_ERA (t - t_f))
  R_f with the full IAU 2006/2000A rotation R_f (`bench.astro.frames.R_ecef_eci`) every
  `SLOW_PERIOD_S`. The field between instants is the linear interpolant of the two
  (`ReferenceRun.b_eci_at`), as the stage's `b_eci_at`. The stage's Sun and eclipse are not
  part of the reference (nothing consumes them) and are not evaluated;
- the control law of `bench.fsw.control.pd.pd_torque` (Eqs 61-63) to q_eci_lvlh, with the
  gyroscopic term w x h_w (Eqs 70-72) and the fine FSW's command limit, the gains of
  `bench.fsw.control.gains.design_pd_gains` with the fine FSW's design inputs
  (`ReferenceLaw`). The motor command adds the wheel friction at the present speed (ideal
  knowledge of the wheels, part of the ideal-sensor option): without it the 1e-5 N m Coulomb
  friction is a constant disturbance that a PD law holds at 1e-5/kp = 0.45 deg (measured:
  0.48 deg per axis);
- the wheel drive of `bench.hardware.reaction_wheels.ReactionWheels.hinge_torque_Nm` (torque
  and speed limits, viscous + Coulomb friction), written to ``ctrl`` and held over the 10
  physics steps to the next instant, stepped in one `mj_step(nstep=10)` call.

The cycle reads raw buffers: the plant's joint/actuator indices and callback parameters
(``Plant._bus_q``, ``_wheel_v``, ``_wheel_u``, ``_params``) and the frozen field's
coefficients (``FieldAtYear._coef``, ``_dt_yr``); a change there shows up in the test.

Approximation against `bench.sim.loop` (which steps one physics step at a time while a wheel
is commanded, with the friction torque at each step's wheel speed): here the friction is
evaluated at the 1 Hz instant and held over the second, like the loop does for uncommanded
wheels. tests/test_reference_config.py bounds the difference, and checks every compiled
piece against the module it copies (`run_python` is the same configuration in plain Python
from those modules).

Settling time (used by the test): with the fine design (66.7 uN m, 3 deg, damping sqrt(2)/2)
the slowest closed-loop mode has xi w_n = 0.0129 1/s, a time constant tau = 77 s (sampled-data
poles at 1 s ZOH: |z| = 0.98705, 76.7 s). A second-order mode released from x0 at rest stays
within x0 e^(-t/tau)/sqrt(1 - xi^2), so 5 deg falls below 0.1 deg after
tau ln(sqrt(2) 5/0.1) = 76.7 s x 4.26 = 327 s, ~5.5 min (`settling_time_s`).
"""

import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bench.astro.constants import MU_EARTH_M3PS2, W_EARTH_ERA_RADPS
from bench.astro.frames import R_ecef_eci, R_eci_lvlh, w_lvlh_eci_eci_radps
from bench.astro.quaternion import R_to_q, error_angles_321, q_conj, q_rotate
from bench.fsw.control.gains import PdGains, design_pd_gains, sampled_data_analysis
from bench.fsw.control.pd import pd_torque
from bench.geomag.sh_kernel import b_ecef_nT
from bench.hardware.reaction_wheels import (
    ReactionWheels,
    friction_torque,
    law_parameters,
    motor_torque,
)
from bench.jit import njit
from bench.scenario.loader import load_scenario
from bench.scenario.schema import Scenario
from bench.sim import gravity_kernel as gk
from bench.sim.build import build_plant, inertia_matrix
from bench.sim.environment_stage import SLOW_PERIOD_S, EnvironmentStage
from bench.sim.plant import Plant

REFERENCE_SCENARIO = Path(__file__).resolve().with_name("reference_v1.toml")
DEG = math.pi / 180.0
NS = 1_000_000_000

# Work vector of `reference_cycle` (float64): inputs, then the cycle's outputs.
W_KP, W_KD = 0, 3  # PD gains per body axis, N m/rad and N m s/rad
W_JW = 6  # FSW's wheel spin inertia (h_w = J w), kg m^2
W_CMD_MAX = 7  # FSW's per-wheel command limit, N m
W_WHEEL = 8  # the wheel model: reaction_wheels.law_parameters (6)
W_ENV_T = 14  # environment period T, s
W_DT_YR = 15  # field coefficients' time from their epoch, years
W_T_BASE = 16  # time of the full Earth-orientation evaluation R_f, s
W_R_BASE = 17  # R_ecef_eci at W_T_BASE, row-major (9)
W_SCRATCH = 26  # two 3x3 rotations of the cycle (18)
O_START = 44  # outputs from here (one record row is W[O_START:])
O_T, O_R, O_V, O_Q, O_W, O_WS, O_TAU, O_CMD, O_B, O_BN, O_QREF = (
    44, 45, 48, 51, 55, 58, 61, 64, 67, 70, 73)
N_WORK = 77
# Index vector (int64).
I_BUS_Q, I_BUS_V, I_WHEEL_V, I_WHEEL_U, I_NMAX = 0, 1, 2, 5, 8
N_INDEX = 9


@njit(cache=True)
def _r3_times(angle, W, base, out):
    """out = R3(angle) @ R where R is row-major at W[base:base+9] (R3 as environment_stage)."""
    c, s = math.cos(angle), math.sin(angle)
    for j in range(3):
        a, b = W[base + j], W[base + 3 + j]
        out[j] = c * a + s * b
        out[3 + j] = -s * a + c * b
        out[6 + j] = W[base + 6 + j]


@njit(cache=True)
def _b_eci(coef, dt_yr, nmax, R, x, y, z):
    """R^T B_ecef(R r), tesla: the field of `environment_stage._rotation_and_field`."""
    xe = R[0] * x + R[1] * y + R[2] * z
    ye = R[3] * x + R[4] * y + R[5] * z
    ze = R[6] * x + R[7] * y + R[8] * z
    b = b_ecef_nT(coef, dt_yr, nmax, xe, ye, ze)
    bx, by, bz = 1e-9 * b[0], 1e-9 * b[1], 1e-9 * b[2]
    return (R[0] * bx + R[3] * by + R[6] * bz, R[1] * bx + R[4] * by + R[7] * bz,
            R[2] * bx + R[5] * by + R[8] * bz)


@njit(cache=True)
def reference_cycle(t_s, t_data_s, qpos, qvel, ctrl, origin, coef, W, I):
    """One 1 Hz cycle: truth field, PD on the true attitude, wheel hinge torques -> ctrl.

    ``t_s`` is the instant (k T), ``t_data_s`` MuJoCo's ``data.time`` (the co-moving frame's
    clock, plant.py), ``origin`` the plant's callback parameters (co-moving origin), ``coef``
    the field's coefficients (`bench.geomag.models.FieldAtYear`). Writes the cycle's truth
    and commands to W[O_START:].
    """
    bq, bv = I[I_BUS_Q], I[I_BUS_V]
    dto = t_data_s - origin[gk.P_ORIGIN_T]
    rx = origin[gk.P_ORIGIN_R] + origin[gk.P_ORIGIN_V] * dto + qpos[bq]
    ry = origin[gk.P_ORIGIN_R + 1] + origin[gk.P_ORIGIN_V + 1] * dto + qpos[bq + 1]
    rz = origin[gk.P_ORIGIN_R + 2] + origin[gk.P_ORIGIN_V + 2] * dto + qpos[bq + 2]
    vx = origin[gk.P_ORIGIN_V] + qvel[bv]
    vy = origin[gk.P_ORIGIN_V + 1] + qvel[bv + 1]
    vz = origin[gk.P_ORIGIN_V + 2] + qvel[bv + 2]
    qw, qx, qy, qz = qpos[bq + 3], qpos[bq + 4], qpos[bq + 5], qpos[bq + 6]
    wx, wy, wz = qvel[bv + 3], qvel[bv + 4], qvel[bv + 5]

    # -- truth field at t and t + T (EnvironmentStage.update) -----------------------------
    T = W[W_ENV_T]
    nmax = I[I_NMAX]
    R = W[W_SCRATCH:W_SCRATCH + 9]
    _r3_times(W_EARTH_ERA_RADPS * (t_s - W[W_T_BASE]), W, W_R_BASE, R)
    r2 = rx * rx + ry * ry + rz * rz
    rn = math.sqrt(r2)
    gm = -MU_EARTH_M3PS2 / (rn * r2)
    h2 = 0.5 * T * T
    bx, by, bz = _b_eci(coef, W[W_DT_YR], nmax, R, rx, ry, rz)
    Rn = W[W_SCRATCH + 9:W_SCRATCH + 18]
    _r3_times(W_EARTH_ERA_RADPS * T, R, 0, Rn)
    bnx, bny, bnz = _b_eci(coef, W[W_DT_YR], nmax, Rn, rx + vx * T + h2 * gm * rx,
                           ry + vy * T + h2 * gm * ry, rz + vz * T + h2 * gm * rz)

    # -- LVLH reference (frames.R_eci_lvlh, w_lvlh_eci_eci_radps) --------------------------
    hx, hy, hz = ry * vz - rz * vy, rz * vx - rx * vz, rx * vy - ry * vx
    hn = math.sqrt(hx * hx + hy * hy + hz * hz)
    zx, zy, zz = -rx / rn, -ry / rn, -rz / rn
    yx, yy, yz = -hx / hn, -hy / hn, -hz / hn
    xx, xy, xz = yy * zz - yz * zy, yz * zx - yx * zz, yx * zy - yy * zx
    # q_eci_lvlh from R = [x y z] (columns), Shepperd as quaternion.R_to_q
    tr = xx + yy + zz
    if tr >= xx and tr >= yy and tr >= zz:
        s = 2.0 * math.sqrt(1.0 + tr)
        rw, rqx, rqy, rqz = 0.25 * s, (yz - zy) / s, (zx - xz) / s, (xy - yx) / s
    elif xx >= yy and xx >= zz:
        s = 2.0 * math.sqrt(1.0 + xx - yy - zz)
        rw, rqx, rqy, rqz = (yz - zy) / s, 0.25 * s, (yx + xy) / s, (zx + xz) / s
    elif yy >= zz:
        s = 2.0 * math.sqrt(1.0 - xx + yy - zz)
        rw, rqx, rqy, rqz = (zx - xz) / s, (yx + xy) / s, 0.25 * s, (zy + yz) / s
    else:
        s = 2.0 * math.sqrt(1.0 - xx - yy + zz)
        rw, rqx, rqy, rqz = (xy - yx) / s, (zx + xz) / s, (zy + yz) / s, 0.25 * s
    nq = math.sqrt(rw * rw + rqx * rqx + rqy * rqy + rqz * rqz)
    if rw < 0.0:
        nq = -nq
    rw, rqx, rqy, rqz = rw / nq, rqx / nq, rqy / nq, rqz / nq

    # -- PD (pd.pd_torque) + gyroscopic term, command limit (as FineAdcs._control) -------
    # q_e = q_ref* (x) q
    ew = rw * qw + rqx * qx + rqy * qy + rqz * qz
    ex = rw * qx - rqx * qw - rqy * qz + rqz * qy
    ey = rw * qy + rqx * qz - rqy * qw - rqz * qx
    ez = rw * qz - rqx * qy + rqy * qx - rqz * qw
    sg = -2.0 if ew < 0.0 else 2.0
    # w_ref in the body: q* rotates ECI components into the body (quaternion.q_rotate)
    wrx, wry, wrz = hx / r2, hy / r2, hz / r2
    ux, uy, uz = -qx, -qy, -qz
    tx, ty, tz = 2.0 * (uy * wrz - uz * wry), 2.0 * (uz * wrx - ux * wrz), \
        2.0 * (ux * wry - uy * wrx)
    wbx = wrx + qw * tx + (uy * tz - uz * ty)
    wby = wry + qw * ty + (uz * tx - ux * tz)
    wbz = wrz + qw * tz + (ux * ty - uy * tx)
    ws0, ws1, ws2 = qvel[I[I_WHEEL_V]], qvel[I[I_WHEEL_V + 1]], qvel[I[I_WHEEL_V + 2]]
    jw = W[W_JW]
    h0, h1, h2w = jw * ws0, jw * ws1, jw * ws2
    u0 = -W[W_KP] * sg * ex - W[W_KD] * (wx - wbx) + (wy * h2w - wz * h1)
    u1 = -W[W_KP + 1] * sg * ey - W[W_KD + 1] * (wy - wby) + (wz * h0 - wx * h2w)
    u2 = -W[W_KP + 2] * sg * ez - W[W_KD + 2] * (wz - wbz) + (wx * h1 - wy * h0)
    P = W[W_WHEEL:W_WHEEL + 6]
    f0, f1, f2 = friction_torque(ws0, P), friction_torque(ws1, P), friction_torque(ws2, P)
    cmax = W[W_CMD_MAX]
    c0, c1, c2 = (min(max(f0 - u0, -cmax), cmax), min(max(f1 - u1, -cmax), cmax),
                  min(max(f2 - u2, -cmax), cmax))

    # -- wheel drive (ReactionWheels.hinge_torque_Nm), held until the next cycle -----------
    tau0 = motor_torque(c0, ws0, False, P) - f0
    tau1 = motor_torque(c1, ws1, False, P) - f1
    tau2 = motor_torque(c2, ws2, False, P) - f2
    ctrl[I[I_WHEEL_U]] = tau0
    ctrl[I[I_WHEEL_U + 1]] = tau1
    ctrl[I[I_WHEEL_U + 2]] = tau2

    # -- the cycle's record row -----------------------------------------------------------
    W[O_T] = t_s
    W[O_R], W[O_R + 1], W[O_R + 2] = rx, ry, rz
    W[O_V], W[O_V + 1], W[O_V + 2] = vx, vy, vz
    W[O_Q], W[O_Q + 1], W[O_Q + 2], W[O_Q + 3] = qw, qx, qy, qz
    W[O_W], W[O_W + 1], W[O_W + 2] = wx, wy, wz
    W[O_WS], W[O_WS + 1], W[O_WS + 2] = ws0, ws1, ws2
    W[O_TAU], W[O_TAU + 1], W[O_TAU + 2] = tau0, tau1, tau2
    W[O_CMD], W[O_CMD + 1], W[O_CMD + 2] = c0, c1, c2
    W[O_B], W[O_B + 1], W[O_B + 2] = bx, by, bz
    W[O_BN], W[O_BN + 1], W[O_BN + 2] = bnx, bny, bnz
    W[O_QREF], W[O_QREF + 1], W[O_QREF + 2], W[O_QREF + 3] = rw, rqx, rqy, rqz


# -- configuration ------------------------------------------------------------------------

@dataclass(frozen=True)
class ReferenceLaw:
    """The PD design inputs and the wheel-command limit: the fine FSW's values
    (bench.fsw.fine.Config, copied so the reference stays fixed while the FSW evolves)."""

    disturbance_torque_Nm: float = 66.7e-6  # gain design: Table IX worst-case sum
    allowed_error_deg: float = 3.0  # gain design: ADC-4
    wheel_max_torque_Nm: float = 3e-3  # Table X: >= 2.96 mN m
    wheel_spin_inertia_kgm2: float = 1.5915e-4  # model card: 0.1 N m s at 6000 rpm


LAW = ReferenceLaw()


def reference_gains(s: Scenario, r_eci_m, law: ReferenceLaw = LAW) -> PdGains:
    """The fine FSW's PD design (66.7 uN m, 3 deg, damping sqrt(2)/2) for the scenario's
    inertia and the mean motion at |r| (FineAdcs does the same from its first GPS fix)."""
    n = math.sqrt(MU_EARTH_M3PS2 / float(np.linalg.norm(r_eci_m)) ** 3)
    return design_pd_gains(inertia_matrix(s.spacecraft.inertia_kgm2), n,
                           law.disturbance_torque_Nm, law.allowed_error_deg * DEG)


def settling_time_s(s: Scenario, r_eci_m, from_rad: float, to_rad: float) -> float:
    """Time for the slowest sampled-data mode (1 s ZOH, no delay) released from `from_rad`
    at rest to fall below `to_rad`: tau ln(from/(to sqrt(1 - xi^2))) (module docstring)."""
    gains = reference_gains(s, r_eci_m)
    n = math.sqrt(MU_EARTH_M3PS2 / float(np.linalg.norm(r_eci_m)) ** 3)
    a = sampled_data_analysis(inertia_matrix(s.spacecraft.inertia_kgm2), n, gains,
                              s.rates.fsw_period_s, delay_periods=0)
    slow = max(a.poles, key=lambda p: abs(p.z))
    tau = -s.rates.fsw_period_s / math.log(abs(slow.z))
    xi = slow.damping_ratio
    return tau * math.log(from_rad / (to_rad * math.sqrt(1.0 - xi * xi)))


def load_reference(overrides: list[str] = (), duration_s: float | None = None,
                   path: Path | str = REFERENCE_SCENARIO) -> Scenario:
    return load_scenario(path, list(overrides), duration_s=duration_s)


def _periods(s: Scenario) -> tuple[int, int, int, int]:
    """(steps per FSW cycle, cycles, cycles per record, cycles per slow environment)."""
    step = round(s.time.physics_step_s * NS)
    fsw = round(s.rates.fsw_period_s * NS)
    if round(s.rates.environment_period_s * NS) != fsw:
        raise ValueError("the reference loop evaluates the field at the FSW instants: "
                         "environment_period_s must equal fsw_period_s")
    rec = round(s.rates.record_period_s * NS)
    slow = round(SLOW_PERIOD_S * NS)
    if fsw % step or rec % fsw or slow % fsw:
        raise ValueError("need record period and 60 s multiples of the FSW period, and the "
                         "FSW period a multiple of the physics step")
    n_steps = round(s.time.duration_s * NS) // step
    if n_steps % (fsw // step):
        raise ValueError("the duration must be a whole number of FSW periods")
    return fsw // step, n_steps // (fsw // step), rec // fsw, slow // fsw


@dataclass
class ReferenceResult:
    """Samples every record period (rows at t = 0, 10 s, ..., end), ECI and body axes."""

    t_s: np.ndarray
    r_eci_m: np.ndarray
    v_eci_mps: np.ndarray
    q_eci_body: np.ndarray
    w_body_radps: np.ndarray
    wheel_speed_radps: np.ndarray
    wheel_hinge_Nm: np.ndarray
    b_eci_T: np.ndarray
    wall_s: float
    wheel_spin_inertia_kgm2: float
    h_total_eci_Nms: np.ndarray | None = None  # at the end

    def att_err_321_rad(self) -> np.ndarray:
        """Per-axis 3-2-1 error of the body to LVLH (DESIGN §4), one row per sample."""
        return np.array([error_angles_321(R_to_q(R_eci_lvlh(r, v)), q) for r, v, q in
                         zip(self.r_eci_m, self.v_eci_mps, self.q_eci_body, strict=True)])

    def b_body_T(self) -> np.ndarray:
        return np.array([q_rotate(q_conj(q), b) for q, b in
                         zip(self.q_eci_body, self.b_eci_T, strict=True)])

    @property
    def wheel_momentum_Nms(self) -> np.ndarray:
        return self.wheel_spin_inertia_kgm2 * self.wheel_speed_radps


def _result(rows: np.ndarray, wall: float, jw: float, plant: Plant) -> ReferenceResult:
    def col(o, n):
        return rows[:, o - O_START:o - O_START + n].copy()

    return ReferenceResult(t_s=col(O_T, 1)[:, 0], r_eci_m=col(O_R, 3), v_eci_mps=col(O_V, 3),
                           q_eci_body=col(O_Q, 4), w_body_radps=col(O_W, 3),
                           wheel_speed_radps=col(O_WS, 3), wheel_hinge_Nm=col(O_TAU, 3),
                           b_eci_T=col(O_B, 3), wall_s=wall, wheel_spin_inertia_kgm2=jw,
                           h_total_eci_Nms=plant.spacecraft_angular_momentum_eci_Nms())


class ReferenceRun:
    """The reference configuration on the real plant: ``ReferenceRun(scenario).run()``."""

    def __init__(self, s: Scenario):
        self.s = s
        self.steps_per_cycle, self.n_cycles, self.record_every, self.slow_every = _periods(s)
        self.plant, self.init, _ = build_plant(s)
        p = self.plant
        self.env = EnvironmentStage(s.environment, self.init.epoch,
                                    s.rates.environment_period_s)
        fy = self.env.field_year
        if getattr(fy, "_m_ecef_Am2", None) is not None:
            raise ValueError("the reference loop needs a spherical-harmonic field model")
        self._coef = fy._coef  # the frozen model's coefficients (FieldAtYear, kernel layout)
        self.gains = reference_gains(s, self.init.r_eci_m)
        rw = s.actuators.reaction_wheels
        W = np.zeros(N_WORK)
        W[W_KP:W_KP + 3] = self.gains.kp_Nm_per_rad
        W[W_KD:W_KD + 3] = self.gains.kd_Nms_per_rad
        W[W_JW] = LAW.wheel_spin_inertia_kgm2
        W[W_CMD_MAX] = LAW.wheel_max_torque_Nm
        W[W_WHEEL:W_WHEEL + 6] = law_parameters(rw)
        W[W_ENV_T] = s.rates.environment_period_s
        W[W_DT_YR] = fy._dt_yr
        self.W = W
        I = np.zeros(N_INDEX, dtype=np.int64)
        I[I_BUS_Q], I[I_BUS_V] = p._bus_q, p._bus_v
        I[I_WHEEL_V:I_WHEEL_V + 3] = p._wheel_v
        I[I_WHEEL_U:I_WHEEL_U + 3] = p._wheel_u
        I[I_NMAX] = fy.nmax
        self.I = I
        self.jw = rw.spin_inertia_kgm2

    def refresh_earth_orientation(self, t_s: float) -> None:
        """The full GCRF->ITRS rotation at t_s, as EnvironmentStage.update's slow path."""
        self.W[W_T_BASE] = t_s
        self.W[W_R_BASE:W_R_BASE + 9] = R_ecef_eci(self.init.epoch.plus_seconds(t_s)).ravel()

    def b_eci_at(self, t_s: float) -> np.ndarray:
        """Truth field between the last instant t_k and t_k + T: linear interpolation."""
        W = self.W
        f = (t_s - W[O_T]) / W[W_ENV_T]
        return W[O_B:O_B + 3] + f * (W[O_BN:O_BN + 3] - W[O_B:O_B + 3])

    def run(self) -> ReferenceResult:
        p, d, W, I = self.plant, self.plant.data, self.W, self.I
        qpos, qvel, ctrl = d.qpos, d.qvel, d.ctrl  # live views (MjData buffers do not move)
        origin = p._params  # the co-moving origin the gravity callback reads (plant.py)
        coef, cycle, refresh = self._coef, reference_cycle, self.refresh_earth_orientation
        n, k_step, rec_every, slow_every = self.n_cycles, self.steps_per_cycle, \
            self.record_every, self.slow_every
        step_s = self.s.time.physics_step_s
        rows = np.empty((n // rec_every + 1 + (n % rec_every != 0), N_WORK - O_START))
        out = W[O_START:]
        p.set_rod_torque(np.zeros(3))
        p.set_disturbance_torque(np.zeros(3))
        i = 0
        t0 = time.perf_counter()
        for c in range(n + 1):
            t_s = c * k_step * step_s
            if c % slow_every == 0:
                refresh(t_s)
            cycle(t_s, d.time, qpos, qvel, ctrl, origin, coef, W, I)
            if c % rec_every == 0 or c == n:
                rows[i] = out
                i += 1
            if c < n:
                p.step(k_step)
        wall = time.perf_counter() - t0
        return _result(rows[:i], wall, self.jw, p)


def run_python(s: Scenario, per_step_wheels: bool = True) -> ReferenceResult:
    """The same configuration in plain Python from the bench's modules (the slow path the
    compiled cycle is checked against, and the first rungs of the profile ladder).

    Every FSW instant: `EnvironmentStage.update`, `pd_torque` + w x h_w, the FSW's limit,
    `ReactionWheels.command`. Between instants: with `per_step_wheels` (as bench.sim.loop
    while a wheel is commanded) the hinge torque at each physics step's wheel speed, one
    `mj_step` per step; without, the hinge torque of the instant held over 10 steps stepped
    in one call (what `ReferenceRun` does).
    """
    k_step, n, rec_every, _ = _periods(s)
    plant, init, _ = build_plant(s)
    env = EnvironmentStage(s.environment, init.epoch, s.rates.environment_period_s)
    wheels = ReactionWheels(s.actuators.reaction_wheels)
    gains = reference_gains(s, init.r_eci_m)
    step_s = s.time.physics_step_s
    rows = []
    t0 = time.perf_counter()
    for c in range(n + 1):
        t_s = c * k_step * step_s
        r, v, q, w = plant.r_eci_m, plant.v_eci_mps, plant.q_eci_body, plant.w_body_radps
        ws = plant.wheel_speed_radps
        sample = env.update(t_s, r, v, q)
        u = pd_torque(R_to_q(R_eci_lvlh(r, v)), q, w, w_lvlh_eci_eci_radps(r, v),
                      gains.kp_Nm_per_rad, gains.kd_Nms_per_rad) \
            + np.cross(w, LAW.wheel_spin_inertia_kgm2 * ws)
        wheels.command(np.clip(wheels.friction_torque_Nm(ws) - u, -LAW.wheel_max_torque_Nm,
                               LAW.wheel_max_torque_Nm))
        tau = wheels.hinge_torque_Nm(ws)
        if c % rec_every == 0 or c == n:
            rows.append(np.concatenate([[t_s], r, v, q, w, ws, tau, np.zeros(3),
                                        sample.b_eci_T, sample.b_next_eci_T, np.zeros(4)]))
        if c == n:
            break
        if per_step_wheels:
            for _ in range(k_step):
                plant.set_wheel_torque(wheels.hinge_torque_Nm(plant.wheel_speed_radps))
                plant.step(1)
        else:
            plant.set_wheel_torque(tau)
            plant.step(k_step)
    wall = time.perf_counter() - t0
    return _result(np.array(rows), wall, s.actuators.reaction_wheels.spin_inertia_kgm2, plant)
