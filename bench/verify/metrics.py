"""Metrics a check can name. Each reduces the samples of its window to one SI value.

A metric gets the run `History` and the indices of the samples inside the check's window
(time range and, optionally, FSW mode) and returns a float in SI units of its dimension.
"""

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from bench.verify.history import History


@dataclass(frozen=True)
class Metric:
    name: str
    dimension: str  # see bench/scenario/units.py
    doc: str
    evaluate: Callable[[History, np.ndarray], float]
    # a settle time (inf: not settled by the window's end), measured from the epoch ("epoch")
    # or from the window's start ("window"); None for other metrics (`checks.evaluate`)
    settle_from: str | None = None


def _max_rate_norm(h: History, idx: np.ndarray) -> float:
    return float(np.max(np.linalg.norm(h["w_body_radps"][idx], axis=1)))


def _momentum_budget_residual(h: History, idx: np.ndarray) -> float:
    """max_t |H(t) - H(t0) - int_t0^t tau_ext dt|, ECI, trapezoidal rule over the samples."""
    t = h["t_s"][idx]
    hh = h["h_total_eci_Nms"][idx]
    tau = h["tau_ext_eci_Nm"][idx]
    steps = 0.5 * (tau[1:] + tau[:-1]) * np.diff(t)[:, None]
    integral = np.vstack([np.zeros(3), np.cumsum(steps, axis=0)])
    return float(np.max(np.linalg.norm(hh - hh[0] - integral, axis=1)))


def _momentum_change(h: History, idx: np.ndarray) -> float:
    hh = h["h_total_eci_Nms"][idx]
    return float(np.linalg.norm(hh[-1] - hh[0]))


def _max_abs_axis(column: str):
    def f(h: History, idx: np.ndarray) -> float:
        if column not in h:
            return float("nan")
        return float(np.nanmax(np.abs(h[column][idx])))
    return f


def _percentile(column: str, q: float):
    def f(h: History, idx: np.ndarray) -> float:
        if column not in h:
            return float("nan")
        values = h[column][idx]
        values = values[np.isfinite(values)]
        return float(np.percentile(values, q)) if values.size else float("nan")
    return f


def _settle_time(threshold_radps: float):
    """First time after which |w| stays below the threshold (to the window's end)."""
    def f(h: History, idx: np.ndarray) -> float:
        t = h["t_s"][idx]
        above = np.flatnonzero(np.linalg.norm(h["w_body_radps"][idx], axis=1) >= threshold_radps)
        if above.size == 0:
            return float(t[0])
        if above[-1] == len(t) - 1:
            return float("inf")
        return float(t[above[-1] + 1])
    return f


def _target_settle_time(threshold_rad: float):
    """Time from the window's start after which every per-axis error to the commanded target
    stays within the threshold (inf if it never does)."""
    def f(h: History, idx: np.ndarray) -> float:
        t = h["t_s"][idx]
        err = np.max(np.abs(h["target_err_321_rad"][idx]), axis=1)
        out = np.flatnonzero(~(err <= threshold_rad))
        if out.size == 0:
            return 0.0
        if out[-1] == len(t) - 1:
            return float("inf")
        return float(t[out[-1] + 1] - t[0])
    return f


def _mean_column(column: str):
    def f(h: History, idx: np.ndarray) -> float:
        values = h[column][idx]
        values = values[np.isfinite(values)]
        return float(np.mean(values)) if values.size else float("nan")
    return f


def _min_column(column: str):
    def f(h: History, idx: np.ndarray) -> float:
        return float(np.nanmin(h[column][idx]))
    return f


def _max_column(column: str):
    def f(h: History, idx: np.ndarray) -> float:
        return float(np.nanmax(h[column][idx]))
    return f


def _final_wheel_momentum(h: History, idx: np.ndarray) -> float:
    return float(np.linalg.norm(h["wheel_momentum_Nms"][idx[-1]]))


def _max_wheel_momentum(h: History, idx: np.ndarray) -> float:
    return float(np.max(np.linalg.norm(h["wheel_momentum_Nms"][idx], axis=1)))


METRICS: dict[str, Metric] = {m.name: m for m in [
    Metric("max_abs_attitude_error", "angle",
           "largest per-axis attitude control error: max over the window and the three axes "
           "of |3-2-1 angles of q_lvlh^-1 q_true| (true attitude vs true LVLH)",
           _max_abs_axis("att_err_321_rad")),
    Metric("max_abs_estimation_error", "angle",
           "largest per-axis attitude determination error: max of |3-2-1 angles of "
           "q_est^-1 q_true| (the estimate's frame is the FSW's onboard inertial frame)",
           _max_abs_axis("est_err_321_rad")),
    Metric("mean_attitude_nees", "dimensionless",
           "mean over the window of the attitude NEES against truth with the estimate's "
           "reported 1-sigma per axis (chi-square, 3 degrees of freedom: 3 when consistent)",
           _mean_column("est_nees")),
    Metric("p95_nav_position_error", "length",
           "95th percentile of |onboard - true| position (ECEF) over the window",
           _percentile("nav_pos_err_m", 95.0)),
    Metric("p95_nav_velocity_error", "speed",
           "95th percentile of |onboard - true| velocity (ECEF) over the window",
           _percentile("nav_vel_err_mps", 95.0)),
    Metric("detumble_time", "time",
           "time after which |w| stays below 0.5 deg/s to the end of the window (inf if it "
           "never settles)", _settle_time(0.5 * np.pi / 180.0), settle_from="epoch"),
    Metric("max_abs_target_error", "angle",
           "largest per-axis error to the commanded target: 3-2-1 angles of q_target^-1 q_true "
           "with the target's attitude built from the true geometry (true LVLH, Sun, line of "
           "sight) by the target's own rule (bench.fsw.guidance.targets)",
           _max_abs_axis("target_err_321_rad")),
    Metric("target_settle_time", "time",
           "time from the window's start after which every per-axis error to the commanded "
           "target stays within 3 deg (ADC-4): a slew's completion time",
           _target_settle_time(3.0 * np.pi / 180.0), settle_from="window"),
    Metric("max_los_pointing_error", "angle",
           "largest true angle between the imager boresight (+z) and the true line of sight "
           "from the imager to the CubeSat", _max_column("los_pointing_error_rad")),
    Metric("max_los_estimate_error", "angle",
           "largest angle between the onboard relative-navigation direction to the CubeSat "
           "and the true one (ADC-4.3)", _max_column("los_estimate_error_rad")),
    Metric("max_range_estimate_error", "length",
           "largest |onboard range - true range| to the CubeSat",
           _max_abs_axis("range_estimate_error_m")),
    Metric("min_cubesat_range", "length", "smallest true range Prox-1 -> CubeSat (MD-3)",
           _min_column("cubesat_range_m")),
    Metric("max_cubesat_range", "length", "largest true range Prox-1 -> CubeSat (MD-3)",
           _max_column("cubesat_range_m")),
    Metric("min_sun_angle", "angle",
           "smallest true angle between the Sun and the imager boresight (+z body)",
           _min_column("sun_angle_rad")),
    Metric("max_rate_norm", "angular_rate",
           "maximum of the true body-rate magnitude |w| (body relative to ECI)", _max_rate_norm),
    Metric("momentum_budget_residual", "angular_momentum",
           "max over the window of |H(t) - H(t0) - integral of the logged external torque|, "
           "with H the total angular momentum of bus + wheels about their CoM (ECI)",
           _momentum_budget_residual),
    Metric("final_wheel_momentum", "angular_momentum",
           "|h_w| at the last sample of the window: the wheels' stored momentum relative to "
           "the bus (J_spin x wheel speed per axis)", _final_wheel_momentum),
    Metric("max_wheel_momentum", "angular_momentum",
           "largest |h_w| over the window", _max_wheel_momentum),
    Metric("momentum_change", "angular_momentum",
           "|H(end) - H(start)| of the total angular momentum over the window",
           _momentum_change),
]}
