"""`checks.evaluate` on hand-built histories: the verdict rules of docs/scenarios.md
("Checks and verdicts"), here those of a settle time that the run's end cuts off."""

import math

import numpy as np
import pytest

from bench.scenario.schema import Check, Window
from bench.verify.checks import evaluate
from bench.verify.history import History

DEG = math.pi / 180.0


def tumbling(end_s: float, settle_s: float | None, period_s: float = 10.0) -> History:
    """Samples every period_s to end_s: |w| = 2 deg/s, below 0.5 deg/s (the detumble
    threshold) from settle_s on (None: never)."""
    h = History()
    for t in np.arange(0.0, end_s + 1e-9, period_s):
        rate = 0.1 if settle_s is not None and t >= settle_s else 2.0
        h.append({"t_s": float(t), "w_body_radps": np.array([rate * DEG, 0.0, 0.0]),
                  "target_err_321_rad": np.full(3, (1.0 if rate < 1 else 10.0) * DEG)})
    return h


def detumble(threshold_h: float, comparator: str = "<=", window: Window | None = None
             ) -> Check:
    return Check(requirement="ADC-2", metric="detumble_time", comparator=comparator,
                 threshold=threshold_h, unit="h", window=window or Window())


@pytest.mark.parametrize("end_s, settle_s, threshold_h, status, value_h", [
    (3600.0, None, 3.0, "not evaluated", None),  # 1 h flown of "within 3 h": cannot tell
    (3600.0, None, 0.5, "failed", math.inf),  # 0.5 h passed unsettled: it failed
    (3600.0, None, 1.0, "failed", math.inf),  # the run reached the threshold itself
    (3600.0, 1800.0, 3.0, "passed", 0.5),  # settled within the part flown
    (3600.0, 1800.0, 0.25, "failed", 0.5),
    (10800.0, None, 3.0, "failed", math.inf),  # the full 3 h flown
])
def test_detumble_time_cut_off_by_the_end_of_the_run(end_s, settle_s, threshold_h, status,
                                                     value_h):
    r = evaluate(detumble(threshold_h), tumbling(end_s, settle_s), end_s)
    assert r.status == status
    assert r.value == value_h


def test_a_window_end_before_the_threshold_cannot_decide_either():
    """The window's own end cuts the settle time off as the run's does; a strict comparator
    at the threshold itself decides (not settled when the window closes at it)."""
    h = tumbling(10800.0, None)
    assert evaluate(detumble(3.0, window=Window(to_s=3600.0)), h, 10800.0).status \
        == "not evaluated"
    assert evaluate(detumble(1.0, "<", window=Window(to_s=3600.0)), h, 10800.0).status \
        == "failed"


def test_target_settle_time_counts_from_the_window_start():
    """target_settle_time is measured from the window's start: a 600 s window after a
    command at 3000 s cannot decide "settled within 15 min", and can "within 5 min"."""
    h = tumbling(3600.0, None)
    check = Check(requirement="ADC-4", metric="target_settle_time", comparator="<=",
                  threshold=15.0, unit="min", window=Window(from_s=3000.0))
    assert evaluate(check, h, 3600.0).status == "not evaluated"
    check = Check(requirement="ADC-4", metric="target_settle_time", comparator="<=",
                  threshold=5.0, unit="min", window=Window(from_s=3000.0))
    r = evaluate(check, h, 3600.0)
    assert (r.status, r.value) == ("failed", math.inf)
