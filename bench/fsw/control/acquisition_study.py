"""``bench acquisition``: how often the coarse control laws acquire and hold LVLH in time,
with perfect attitude knowledge — the bound that the flight software's estimator can only
lower.

A rigid body (principal inertia, Table XVII) on a circular Keplerian orbit, RK4 at the 1 s
control period with the dipole held over each cycle, torques: the rods' ``d · m × B`` (d the
flight-rule-1 duty), gravity gradient, the residual dipole's calibration error ``δm × B``
and an aerodynamic-like torque of 1 µN m (the bench's at 500 km) about a random body axis
crossed with the velocity. B is the WMM2025 field (degree 12, IAU 2006 Earth rotation) along the
orbit, tabulated every 10 s and interpolated linearly. The cases are flown side by side
(numpy, vectorised over the cases), so 128 cases take ~40 s.

Each case: B-dot (the flight software's gain and saturation, on the true field) until
``--pd-start-s``, then the PD law of `magnetic_gains` (× the scenario's `kp_scale`) through
``m = b × u / |b|²``, and with ``--law pd+lqr`` the periodic-LQR hold (`periodic_lqr`) once
every 3-2-1 error is below 30° and the rate relative to LVLH below 0.03°/s (back to PD above
60°) — `CoarseAdcs` with ``hold_law = "periodic_lqr"``; the gain schedule is designed once
along the true orbit and field. The verdict is ADC-3: every per-axis
error ≤ 40° over the window. Dispersions as `scenarios/mc_coarse_pointing_v1.toml`: any
attitude (3-2-1 angles uniform over the file's ranges), rates U(±0.2°/s) per axis, the true
residual dipole 0.577 + N(0, 0.1) A m² per axis (truncated at ±0.3) against the flight
software's 0.5 A m² calibration.

Not modelled: estimation error, J2, eclipses, SRP, wheels. The study's linearisation is
checked against the paper's linear model (tests/test_acquisition_study.py).
"""

from __future__ import annotations

import argparse
import math
import sys

import numpy as np

from bench.astro.constants import MU_EARTH_M3PS2, R_EARTH_M
from bench.astro.quaternion import R_to_q
from bench.astro.time import Epoch
from bench.fsw.control.bdot import bdot_gain
from bench.fsw.control.magnetic_gains import magnetic_pd_gains
from bench.fsw.control.periodic_lqr import periodic_lqr_gains
from bench.fsw.onboard_field import OnboardField, OnboardFieldConfig
from bench.intervals import wilson_interval

DEG = math.pi / 180.0
INERTIA_KGM2 = np.array([3.78, 3.80, 1.21])  # paper Table XVII
M_MAX_AM2 = 10.0  # Table VIII
DUTY = 0.6  # flight rule 1: 0.6 s of each 1 s cycle (CoarseAdcs defaults)
FIELD_STEP_S = 10.0


class Orbit:
    """Circular orbit, LVLH axes (x along-track, y −orbit normal, z nadir) and the field
    along it at 1 s."""

    def __init__(self, altitude_km: float, inclination_deg: float, raan_deg: float,
                 epoch_utc: str, duration_s: float):
        self.a_m = R_EARTH_M + altitude_km * 1e3
        self.n = math.sqrt(MU_EARTH_M3PS2 / self.a_m ** 3)
        self.t = np.arange(0.0, duration_s + 2.0)
        self.r, self.v = self._rv(self.t, inclination_deg * DEG, raan_deg * DEG)
        z = -self.r / self.a_m
        h = np.cross(self.r, self.v)
        y = -h / np.linalg.norm(h, axis=1)[:, None]
        self.R_eci_lvlh = np.stack((np.cross(y, z), y, z), axis=-1)  # columns: LVLH axes
        self.w_lvlh_eci = h / self.a_m ** 2
        field = OnboardField(OnboardFieldConfig("WMM2025", 12, "iau2006"),
                             Epoch.from_iso(epoch_utc))
        tk = np.arange(0.0, self.t[-1] + FIELD_STEP_S, FIELD_STEP_S)
        rk, _ = self._rv(tk, inclination_deg * DEG, raan_deg * DEG)
        bk = np.array([field.b_eci_T(t, r) for t, r in zip(tk, rk, strict=True)])
        self.b_eci = np.column_stack([np.interp(self.t, tk, bk[:, i]) for i in range(3)])

    def _rv(self, t, inc, raan):
        u = self.n * t
        ci, si, co, so = math.cos(inc), math.sin(inc), math.cos(raan), math.sin(raan)
        R = np.array([[co, -so * ci, so * si], [so, co * ci, -co * si], [0.0, si, ci]])
        rp = np.column_stack((np.cos(u), np.sin(u), 0.0 * u)) * self.a_m
        vp = np.column_stack((-np.sin(u), np.cos(u), 0.0 * u)) * self.a_m * self.n
        return rp @ R.T, vp @ R.T


# -- vectorised quaternions (Hamilton, scalar first; q_eci_body) ----------------------------
def q_mul(a, b):
    aw, ax, ay, az = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    bw, bx, by, bz = b[..., 0], b[..., 1], b[..., 2], b[..., 3]
    return np.stack((aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw),
                    axis=-1)


def to_body(q, v):
    """Body components of the parent-frame vector(s) v: R(q)ᵀ v."""
    w, u = q[..., :1], -q[..., 1:]
    t = 2.0 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


def errors_321(q_err):
    """3-2-1 angles (roll, pitch, yaw) of q_err, rad (as `quaternion.euler321_from_q`)."""
    w, x, y, z = q_err[..., 0], q_err[..., 1], q_err[..., 2], q_err[..., 3]
    return np.stack((np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y)),
                     np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0)),
                     np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))), axis=-1)


def q_from_321(e):
    h = 0.5 * np.asarray(e)
    cr, sr, cp, sp = np.cos(h[:, 0]), np.sin(h[:, 0]), np.cos(h[:, 1]), np.sin(h[:, 1])
    cy, sy = np.cos(h[:, 2]), np.sin(h[:, 2])
    return np.stack((cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
                     cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy), axis=-1)


def _q_eci_lvlh(R):
    return np.array([R_to_q(Rk) for Rk in R])


def rigid_body_step(q, w, tau_body_Nm, r0, r1, dt_s=1.0):
    """One RK4 step of Euler's equations and the quaternion kinematics with gravity gradient
    (3 μ/r³ r̂ × J r̂, r̂ in body axes; r linear between r0 and r1) and a held torque."""
    J = INERTIA_KGM2

    def f(q, w, r):
        rb = to_body(q, r[None, :])
        rn = np.linalg.norm(rb, axis=1, keepdims=True)
        rh = rb / rn
        tau = tau_body_Nm + 3.0 * MU_EARTH_M3PS2 / rn ** 3 * np.cross(rh, rh * J)
        return (0.5 * q_mul(q, np.concatenate((np.zeros_like(w[:, :1]), w), axis=1)),
                (tau - np.cross(w, w * J)) / J)

    rm = 0.5 * (r0 + r1)
    k1 = f(q, w, r0)
    k2 = f(q + 0.5 * dt_s * k1[0], w + 0.5 * dt_s * k1[1], rm)
    k3 = f(q + 0.5 * dt_s * k2[0], w + 0.5 * dt_s * k2[1], rm)
    k4 = f(q + dt_s * k3[0], w + dt_s * k3[1], r1)
    q = q + dt_s * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0]) / 6.0
    w = w + dt_s * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1]) / 6.0
    return q / np.linalg.norm(q, axis=1, keepdims=True), w


def _saturate(m):
    peak = np.max(np.abs(m), axis=1, keepdims=True)
    return np.where(peak > M_MAX_AM2, m * (M_MAX_AM2 / np.maximum(peak, 1e-300)), m)


def fly(orbit: Orbit, law: str = "pd", cases: int = 128, seed: int = 0,
        pd_start_s: float = 2400.0, window: tuple[float, float] = (5677.0, 17100.0),
        kp_scale=(1.3, 1.3, 1.0), kd_scale=(1.0, 1.0, 1.0), disturbances: bool = True,
        aero_Nm: float = 1e-6, hold=(30.0, 0.03, 60.0)
        ) -> np.ndarray:
    """Worst per-axis error over the window of each case, deg. The orbit must extend two
    orbits past the window for ``law = "pd+lqr"`` (the gain's horizon); ``hold``: the
    hand-over's entry angle (deg), entry rate (deg/s) and exit angle (deg)."""
    rng = np.random.default_rng(seed)
    n = cases
    e0 = np.column_stack((rng.uniform(-180, 180, n), rng.uniform(-90, 90, n),
                          rng.uniform(-180, 180, n))) * DEG
    q_il = _q_eci_lvlh(orbit.R_eci_lvlh)
    q_li = q_il * np.array([1.0, -1.0, -1.0, -1.0])  # conjugates: LVLH <- ECI
    q = q_mul(np.repeat(q_il[:1], n, 0), q_from_321(e0))
    w = rng.uniform(-0.2, 0.2, (n, 3)) * DEG + to_body(q, orbit.w_lvlh_eci[0][None, :])
    dm = 0.577 - 0.5 + np.clip(rng.normal(0.0, 0.1, (n, 3)), -0.3, 0.3)
    axis = rng.normal(size=(n, 3))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    if not disturbances:
        dm, aero_Nm = 0.0 * dm, 0.0
    gains = magnetic_pd_gains(np.diag(INERTIA_KGM2), orbit.n)
    kp = gains.kp_Nm_per_rad * np.asarray(kp_scale, float)
    kd = gains.kd_Nms_per_rad * np.asarray(kd_scale, float)
    k_bdot = bdot_gain(orbit.n, 60.0 * DEG, float(INERTIA_KGM2.min()))
    K = None
    if law == "pd+lqr":
        k0 = int(pd_start_s)
        b_lvlh = np.einsum("kji,kj->ki", orbit.R_eci_lvlh[k0::10], orbit.b_eci[k0::10])
        K = periodic_lqr_gains(np.diag(INERTIA_KGM2), orbit.n, b_lvlh, 10.0, DUTY)
    holding = np.zeros(n, bool)
    b_prev = None
    worst = np.zeros(n)
    for k in range(int(window[1])):
        b = to_body(q, orbit.b_eci[k][None, :])
        b2 = np.sum(b * b, axis=1, keepdims=True)
        if k < pd_start_s:
            bh = b / np.sqrt(b2)
            m = np.zeros_like(b) if b_prev is None else -(k_bdot / np.sqrt(b2)) * (bh - b_prev)
            b_prev = bh
        else:
            q_err = q_mul(q_li[k], q)
            rate = w - to_body(q, orbit.w_lvlh_eci[k][None, :])
            angle = 2.0 * np.where(q_err[:, :1] >= 0, 1.0, -1.0) * q_err[:, 1:]
            m = np.cross(b, -kp * angle - kd * rate) / b2
            if K is not None:
                err = np.max(np.abs(errors_321(q_err)), axis=1)
                holding = np.where(holding, err < hold[2] * DEG,
                                   (err < hold[0] * DEG)
                                   & (np.linalg.norm(rate, axis=1) < hold[1] * DEG))
                m_lqr = -np.concatenate((angle, rate), axis=1) @ K[(k - int(pd_start_s)) // 10].T
                m = np.where(holding[:, None], m_lqr, m)
        v_body = to_body(q, orbit.v[k][None, :])
        tau = (np.cross(DUTY * _saturate(m) + dm, b)
               + aero_Nm * np.cross(axis, -v_body / np.linalg.norm(v_body, axis=1, keepdims=True)))
        q, w = rigid_body_step(q, w, tau, orbit.r[k], orbit.r[k + 1])
        if k + 1 >= window[0]:
            q_err = q_mul(q_li[k + 1], q)
            worst = np.maximum(worst, np.max(np.abs(errors_321(q_err)), axis=1))
    return worst / DEG


def add_acquisition_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "acquisition", help="truth-attitude study: how often the coarse laws acquire LVLH in time",
        description=__doc__.split("\n\n")[0])
    p.add_argument("--law", choices=("pd", "pd+lqr"), default="pd")
    p.add_argument("--cases", type=int, default=128)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--pd-start-s", type=float, default=2400.0,
                   help="B-dot until then (the scenario's filter_settle_s; default 2400)")
    p.add_argument("--window-from-s", type=float, default=5677.0,
                   help="start of the ADC-3 window (default one orbit, 5677 s)")
    p.add_argument("--window-to-s", type=float, default=17100.0)
    p.add_argument("--kp-scale", default="1.3,1.3,1", metavar="R,P,Y",
                   help="multipliers of the magnetic PD gains' Kp (default the scenario's)")
    p.add_argument("--kd-scale", default="1,1,1", metavar="R,P,Y")
    p.add_argument("--hold", default="30,0.03,60", metavar="DEG,DEG_S,DEG",
                   help="pd+lqr hand-over: entry angle, entry rate, exit angle")
    p.add_argument("--no-disturbances", action="store_true",
                   help="no dipole calibration error, no aerodynamic torque")
    p.set_defaults(func=_cmd_acquisition)
    return p


def _triple(text: str, name: str) -> tuple[float, float, float]:
    try:
        values = tuple(float(x) for x in text.split(","))
    except ValueError:
        values = ()
    if len(values) != 3 or not all(v > 0 for v in values):
        raise ValueError(f"{name} needs three positive numbers, got {text!r}")
    return values


def _cmd_acquisition(args) -> int:
    try:
        kp, kd = _triple(args.kp_scale, "--kp-scale"), _triple(args.kd_scale, "--kd-scale")
        hold = _triple(args.hold, "--hold")
        if not (0 <= args.pd_start_s < args.window_from_s < args.window_to_s
                and args.cases > 0 and hold[0] < hold[2]):
            raise ValueError("need 0 <= --pd-start-s < --window-from-s < --window-to-s, "
                             "--cases > 0 and the hold's entry angle below its exit angle")
    except ValueError as exc:
        print(f"bench acquisition: {exc}", file=sys.stderr)
        return 2
    # two orbits past the window: the periodic LQR's horizon at its end
    orbit = Orbit(500.0, 51.6, 30.0, "2026-03-20T12:00:00Z", args.window_to_s + 2 * 5677.0)
    worst = fly(orbit, args.law, args.cases, args.seed, args.pd_start_s,
                (args.window_from_s, args.window_to_s), kp_scale=kp, kd_scale=kd,
                disturbances=not args.no_disturbances, hold=hold)
    ok = int(np.sum(worst <= 40.0))
    lo, hi = wilson_interval(ok, len(worst))
    print(f"law {args.law}, PD from {args.pd_start_s:g} s (Kp x {args.kp_scale}, Kd x "
          f"{args.kd_scale}), window [{args.window_from_s:g}, {args.window_to_s:g}] s, "
          f"{len(worst)} cases (seed {args.seed})")
    print(f"ADC-3 (<= 40 deg per axis): {ok}/{len(worst)} ({ok / len(worst):.0%}, Wilson 95 % "
          f"[{lo:.2f}, {hi:.2f}]); worst error p50 {np.median(worst):.1f} deg, "
          f"p90 {np.percentile(worst, 90):.1f} deg")
    return 0
