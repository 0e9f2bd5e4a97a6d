"""The fine ADCS flown in closed loop (paper sections III.A, V.C): `fine_nadir_v1` meets ADC-4
(per-axis pointing error <= 3 deg after 10 min, the requirement's own number). Its ADC-4.2
check (estimation error <= 0.5 deg) currently fails during star-tracker outages and is
reported, not asserted (docs/fsw.md, "Status"); the test asserts that while the tracker is
valid the estimate is well inside it."""

from pathlib import Path

import numpy as np
import pytest

from bench.scenario.loader import load_scenario
from bench.sim.loop import Simulation

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"


@pytest.mark.slow
def test_fine_nadir_meets_adc4():
    path = SCENARIOS / "fine_nadir_v1.toml"
    result = Simulation(load_scenario(path), str(path)).run()
    verdicts = {c.requirement: c for c in result.checks}
    assert verdicts["ADC-4"].status == "passed", verdicts["ADC-4"]
    err = np.degrees(np.abs(result.history["est_err_321_rad"]))
    t = result.history["t_s"]
    first_orbit_sunlit_part = (t >= 600.0) & (t <= 4800.0)  # before the first outage
    assert np.nanmax(err[first_orbit_sunlit_part]) < 0.1
