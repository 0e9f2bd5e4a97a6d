"""Evaluate a scenario's declarative checks on the recorded samples."""

from dataclasses import asdict, dataclass

import numpy as np

from bench.scenario.schema import Check
from bench.scenario.units import from_si, to_si
from bench.verify.history import History
from bench.verify.metrics import METRICS


@dataclass(frozen=True)
class CheckResult:
    requirement: str
    metric: str
    description: str
    comparator: str
    threshold: float  # in unit
    unit: str
    window: str
    value: float | None  # in unit; None when not evaluated
    margin: float | None  # threshold - value for < / <=, value - threshold for > / >=
    status: str  # "passed", "failed", "not evaluated"

    @property
    def passed(self) -> bool:
        return self.status == "passed"

    def to_dict(self) -> dict:
        return asdict(self) | {"passed": self.passed}


def _window_text(check: Check) -> str:
    w = check.window
    end = "end" if w.to_s is None else f"{w.to_s:g} s"
    mode = f" in mode {w.mode}" if w.mode else ""
    return f"[{w.from_s:g} s, {end}]{mode}"


def _undecided_settle_time(settle_from: str | None, value_si: float, check: Check,
                           window_end_s: float) -> bool:
    """A settle time not reached (inf) by a window that ends — with the run flown, or its
    own ``to_s`` — before the latest instant the check allows (``settle <= threshold``): the
    samples cannot tell whether it would have settled in time (a 1 h run of a "detumbled
    within 3 h" check), so the check is not evaluated rather than failed."""
    if settle_from is None or value_si != float("inf") or check.comparator not in ("<", "<="):
        return False
    origin = check.window.from_s if settle_from == "window" else 0.0
    return window_end_s < origin + to_si(check.threshold, check.unit) - 1e-9


def evaluate(check: Check, history: History, end_s: float) -> CheckResult:
    t = history["t_s"]
    w = check.window
    to_s = end_s if w.to_s is None else w.to_s
    mask = (t >= w.from_s - 1e-9) & (t <= to_s + 1e-9)
    if w.mode is not None:
        mask &= history["mode"] == w.mode
    idx = np.flatnonzero(mask)
    common = dict(requirement=check.requirement, metric=check.metric,
                  description=check.description, comparator=check.comparator,
                  threshold=check.threshold, unit=check.unit, window=_window_text(check))
    if idx.size < 2 or w.from_s >= end_s:
        return CheckResult(**common, value=None, margin=None, status="not evaluated")
    metric = METRICS[check.metric]
    value_si = metric.evaluate(history, idx)
    if _undecided_settle_time(metric.settle_from, value_si, check, min(to_s, end_s)):
        return CheckResult(**common, value=None, margin=None, status="not evaluated")
    value = from_si(value_si, check.unit)
    if check.comparator in ("<", "<="):
        margin = check.threshold - value
        ok = value < check.threshold if check.comparator == "<" else value <= check.threshold
    else:
        margin = value - check.threshold
        ok = value > check.threshold if check.comparator == ">" else value >= check.threshold
    return CheckResult(**common, value=float(value), margin=float(margin),
                       status="passed" if ok else "failed")
