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


METRICS: dict[str, Metric] = {m.name: m for m in [
    Metric("max_rate_norm", "angular_rate",
           "maximum of the true body-rate magnitude |w| (body relative to ECI)", _max_rate_norm),
    Metric("momentum_budget_residual", "angular_momentum",
           "max over the window of |H(t) - H(t0) - integral of the logged external torque|, "
           "with H the total angular momentum of bus + wheels about their CoM (ECI)",
           _momentum_budget_residual),
    Metric("momentum_change", "angular_momentum",
           "|H(end) - H(start)| of the total angular momentum over the window",
           _momentum_change),
]}
