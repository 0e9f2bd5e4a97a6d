"""The mode manager (bench.fsw.adcs:Adcs) in closed loop: its fall-backs from FINE_POINT.

Short runs of fine_slew_v1 (star tracker clear of the Sun) flown by the full ADCS from
FINE_POINT, with a fault injected: the star tracker dropping out (fall-back to COARSE_POINT
once the timeout has passed, the coarse filter starting from the fine estimate) and a stuck
wheel (the tachometers stop following the command: fall-back after `wheel_fault_s`). The
expected times follow from the configured timeouts; the full chain separation -> FINE_POINT
is mode_sequence_v1 (tests/test_fine_scenarios.py).
"""

from pathlib import Path

import numpy as np
import pytest

from bench.scenario.loader import load_scenario
from bench.sim.loop import Simulation

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"

BASE = (SCENARIOS / "fine_slew_v1.toml").read_text()  # its slews start at 600 s


def _run(tmp_path, extra: str, duration_s: float, sets=()):
    text = BASE.replace('entry = "bench.fsw.fine:FineAdcs"',
                        'entry = "bench.fsw.adcs:Adcs"\n\n[fsw.config]\n'
                        'initial_mode = "FINE_POINT"\ntracker_timeout_s = 120.0\n')
    text = text.replace('enabled = ["star_tracker", "gps", "wheel_tach"]',
                        'enabled = ["star_tracker", "gps", "wheel_tach", "magnetometer"]')
    path = tmp_path / "mm.toml"
    path.write_text(text + extra)
    s = load_scenario(path, list(sets), duration_s=duration_s)
    return Simulation(s, str(path)).run()


def _mode_events(result):
    return [(t, msg) for t, name, msg in result.events if name == "fsw"]


def test_star_tracker_loss_falls_back_to_coarse_after_the_timeout(tmp_path):
    r = _run(tmp_path, '''
[[events]]
t_s = 300.0
action = "fault"
target = "sensors.star_tracker"
value = { kind = "dropout" }
''', 600.0)
    ev = _mode_events(r)
    assert len(ev) == 1, ev
    t, msg = ev[0]
    assert msg.startswith("FINE_POINT -> COARSE_POINT: no star-tracker attitude")
    assert 420.0 <= t <= 423.0  # last valid reading just before 300 s, plus the 120 s timeout
    modes = r.history["mode"]
    tt = r.history["t_s"]
    assert set(modes[(tt > 100) & (tt < 400)]) <= {"FINE_POINT", "DESAT"}
    assert set(modes[tt > 430]) == {"COARSE_POINT"}
    # the coarse filter starts from the fine estimate: no jump in the estimation error
    err = np.degrees(np.max(np.abs(r.history["est_err_321_rad"]), axis=1))
    assert np.nanmax(err[(tt > 425) & (tt < 440)]) < 3.0


@pytest.mark.parametrize("wheel", [0, 2])
def test_a_wheel_seizing_at_speed_falls_back_to_coarse_at_once(tmp_path, wheel):
    """At 1000 rpm the rotor's 0.017 N m s vanish within a cycle: a momentum change no motor
    (3 mN m) can give, so the fall-back comes at the next cycle."""
    r = _run(tmp_path, f'''
[[events]]
t_s = 300.0
action = "fault"
target = "actuators.reaction_wheels"
value = {{ kind = "stuck", wheel = {wheel} }}
''', 420.0, sets=["attitude.wheel_speed_rpm=[1000.0, -1000.0, 1000.0]"])
    ev = _mode_events(r)
    assert len(ev) == 1, ev
    t, msg = ev[0]
    assert msg == "FINE_POINT -> COARSE_POINT: wheel fault: tachometers do not follow the command"
    assert 300.0 < t <= 302.0
    assert r.history["mode"][-1] == "COARSE_POINT"
    assert not np.any(r.history["wheel_torque_cmd_Nm"][-5:])  # wheels off after the fault
