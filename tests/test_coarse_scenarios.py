"""The coarse ADCS flown in closed loop: the shipped detumble scenarios meet ADC-2 (paper
section V.B.1; the requirement's own numbers are the expected values: |w| < 0.5 deg/s from
3 h to the end), coarse pointing meets ADC-3 and ADC-3.2, and flight rule 1 is what keeps
ADC-3.2. Each flies 3-4 h of simulated time (~30-40 s wall); all are marked slow."""

from pathlib import Path

import pytest

from bench.scenario.loader import load_scenario
from bench.sim.loop import Simulation

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
DETUMBLE = ["coarse_detumble_v1", "coarse_detumble_y_v1", "coarse_detumble_z_v1",
            "coarse_detumble_xyz_v1", "coarse_detumble_stress_v1"]


@pytest.mark.slow
@pytest.mark.parametrize("name", DETUMBLE)
def test_detumble_meets_adc2(name):
    path = SCENARIOS / f"{name}.toml"
    result = Simulation(load_scenario(path), str(path)).run()
    verdicts = {c.metric: c for c in result.checks}
    assert verdicts["max_rate_norm"].status == "passed", verdicts["max_rate_norm"]
    assert verdicts["detumble_time"].status == "passed", verdicts["detumble_time"]
    assert result.status == "passed"
    # the flight software really went through DETUMBLE and on to COARSE_POINT
    changes = [message for _, name, message in result.events if name == "mode"]
    assert "DETUMBLE -> COARSE_POINT" in changes, changes


@pytest.mark.slow
def test_flight_rule_1_is_what_keeps_adc_3_2():
    """Paper section V.B, flight rule 1: with the magnetometer sampled while the rods are
    energised (their field at the sensor is tens of µT) the estimation error after one orbit
    exceeds ADC-3.2's 20°; time-shared, the same FSW and truth meet it."""
    values = {}
    for name in ("coarse_flight_rule1_v1", "coarse_flight_rule1_shared_v1"):
        path = SCENARIOS / f"{name}.toml"
        result = Simulation(load_scenario(path), str(path)).run()
        assert result.status == "passed", [(c.metric, c.value) for c in result.checks]
        values[name] = result.checks[0].value
    assert values["coarse_flight_rule1_v1"] > 2.0 * values["coarse_flight_rule1_shared_v1"]


@pytest.mark.slow
def test_coarse_pointing_meets_adc3_and_adc3_2():
    """Paper section V.B: LVLH hold through the rods from a lost-in-space start with the
    magnetometer-only filter: ADC-3 per-axis attitude error <= 40 deg and ADC-3.2 estimation
    error <= 20 deg over the scenario's window (orbits 2-3), orbit knowledge ADC-3.2.2/3.2.3
    (the file's checks carry the requirements' numbers)."""
    path = SCENARIOS / "coarse_pointing_v1.toml"
    result = Simulation(load_scenario(path), str(path)).run()
    assert result.status == "passed", [(c.requirement, c.value, c.status) for c in result.checks]
    assert {c.requirement for c in result.checks} >= {"ADC-3", "ADC-3.2", "ADC-3.2.2",
                                                      "ADC-3.2.3"}
