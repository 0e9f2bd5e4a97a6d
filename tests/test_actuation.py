"""The compiled per-step actuation (bench/sim/actuation.py) against the same zero-order-hold
scheme written with the device models and `Plant.step` (`Actuation._advance_python`, the
loop's per-step path before it was compiled, kept for a seized wheel): equal bit for bit,
state and recorded truth, including the rods' switch-off inside an interval, a re-centring of
the co-moving frame and an unpowered wheel. The reference's physics (rod law, wheel laws,
m x B) is tested against closed forms in tests/test_hardware.py and test_wheel_kernel.py.
And the loop that samples the sensors between its stops from the recorded truth against one
that stops at every sensor instant, state, estimates and log."""

from dataclasses import replace

import numpy as np
import pytest
from mcap.reader import make_reader

from bench.hardware.torque_rods import TorqueRodConfig
from bench.scenario.loader import load_scenario
from bench.sim import actuation
from bench.sim.loop import Schedule, Simulation
from bench.sim.plant import REBASE_STEPS
from bench.telemetry.channels import CHANNELS
from bench.telemetry.mcap_log import McapLog

SCENARIO = "scenarios/fine_nadir_v1.toml"


def flown(tau_s: float) -> Simulation:
    """The fine scenario flown for 20 s, then rods and wheels commanded (one wheel unpowered,
    one rod reversed)."""
    s = load_scenario(SCENARIO, duration_s=20.0)
    rods = replace(s.actuators.torque_rods, time_constant_s=tau_s)
    s = replace(s, actuators=replace(s.actuators, torque_rods=rods))
    sim = Simulation(s, SCENARIO)
    sim.run()
    sim.devices.rods.inject_fault("reversed", axis=1)
    sim.devices.rods.command(np.array([4.0, -7.5, 2.0]))
    sim.devices.wheels.inject_fault("unpowered", wheel=2)
    sim.devices.wheels.command(np.array([2e-3, -1e-3, 1e-3]))
    return sim


@pytest.mark.parametrize("tau_s", [TorqueRodConfig().time_constant_s, 0.0])
def test_compiled_steps_equal_the_python_scheme(tau_s):
    a, b = flown(tau_s), flown(tau_s)
    k0 = a.schedule.n_steps
    # 1.5 rebase periods, the rods switched off a third of the way in
    n, off = REBASE_STEPS * 3 // 2, k0 + REBASE_STEPS // 3
    assert a.plant.since_rebase[0] + n > REBASE_STEPS  # a re-centring happens inside
    starts = np.zeros(n, dtype=bool)
    starts[0] = True  # one inter-instant interval: torques per step throughout
    tape = a._actuation.advance(k0, k0 + n, starts, off, a.env_stage)
    tape_python = np.zeros_like(tape)
    b._actuation._advance_python(k0, k0 + n, off, b.env_stage, tape_python)
    assert np.array_equal(tape, tape_python)
    pa, pb = a.plant, b.plant
    for name in ("qpos", "qvel", "ctrl", "qacc"):
        assert np.array_equal(getattr(pa.data, name), getattr(pb.data, name)), name
    assert pa.data.time == pb.data.time
    assert np.array_equal(pa._params, pb._params)  # the co-moving origin
    assert pa.since_rebase[0] == pb.since_rebase[0]
    ra, rb = a.devices.rods, b.devices.rods
    assert np.array_equal(ra.moment_body_Am2, rb.moment_body_Am2)
    assert np.array_equal(ra.target_body_Am2, rb.target_body_Am2)
    assert np.array_equal(ra.target_body_Am2, [0.0, 0.0, 0.0])
    # the truth recorded after the last step is the plant's
    pa.forward()
    row = tape[-1]
    assert np.array_equal(row[actuation.T_R:actuation.T_R + 3], pa.r_eci_m)
    assert np.array_equal(row[actuation.T_V:actuation.T_V + 3], pa.v_eci_mps)
    assert np.array_equal(row[actuation.T_Q:actuation.T_Q + 4], pa.q_eci_body)
    assert np.array_equal(row[actuation.T_W:actuation.T_W + 3], pa.w_body_radps)
    assert np.array_equal(row[actuation.T_WS:], pa.wheel_speed_radps)
    assert np.array_equal(row[actuation.T_M:actuation.T_M + 3], ra.moment_body_Am2)
    # the steps did something: the rods torqued the bus and the wheels spun up
    assert np.linalg.norm(pa.wheel_speed_radps - flown(tau_s).plant.wheel_speed_radps) > 0.1


def test_rod_target_for_keeps_faults():
    from bench.hardware.torque_rods import TorqueRods

    rods = TorqueRods(TorqueRodConfig())
    rods.command(np.array([3.0, 4.0, 5.0]))
    rods.inject_fault("stuck", axis=2)
    rods.inject_fault("reversed", axis=0)
    assert np.array_equal(rods.target_for(np.zeros(3)), [-0.0, 0.0, 5.0])
    assert np.array_equal(rods.target_for(np.array([20.0, 0.0, 0.0])), [-10.0, 0.0, 5.0])
    assert np.array_equal(rods.target_body_Am2, [-3.0, 4.0, 5.0])  # unchanged


def every_instant(self, k, event_steps):
    """`Schedule.next_stop` as it was: stop at every sensor instant too."""
    periods = (self.environment, self.fsw, self.record, self.telemetry,
               *self.sensors.values())
    return min(min(k + p - k % p for p in periods), self.n_steps)


def _flown_with_log(s, path, log_path):
    """The scenario's run and its MCAP messages in file order: (topic, log time, bytes)."""
    with McapLog(log_path, CHANNELS, {"scenario": s.scenario.name}) as log:
        result = Simulation(s, path).run(telemetry=log)
    with open(log_path, "rb") as f:
        messages = [(ch.topic, m.log_time, m.data) for _, ch, m in
                    make_reader(f).iter_messages(log_time_order=False)]
    return result, messages


@pytest.mark.parametrize("name, overrides, duration_s", [
    ("fine_nadir_v1", [], 450.0),  # star tracker 5 Hz, tachometers 10 Hz; wheels from 382 s
    ("coarse_detumble_v1", ["sensors.magnetometer.rate_hz=10"], 120.0),  # rods time-shared
    # stops every 2 s: the GPS (1 Hz, no compiled rows) and the 1 s sensor log between them
    ("fine_nadir_v1", ["rates.environment_period_s=2", "rates.fsw_period_s=2"], 450.0),
])
def test_sensors_between_stops_equal_stopping_at_each(name, overrides, duration_s,
                                                      monkeypatch, tmp_path):
    """The same measurements, estimates and state bit for bit, and the same log: every
    MCAP message (the sensors' at 1 Hz among them) equal and in the same order."""
    path = f"scenarios/{name}.toml"
    s = load_scenario(path, overrides, duration_s=duration_s)
    sch = Schedule.from_scenario(s)
    assert min(sch.sensors.values()) < sch.fsw  # sensor instants between the stops
    fast, fast_log = _flown_with_log(s, path, tmp_path / "fast.mcap")
    monkeypatch.setattr(Schedule, "next_stop", every_instant)
    slow, slow_log = _flown_with_log(s, path, tmp_path / "slow.mcap")
    for col in ("q_eci_body", "w_body_radps", "wheel_speed_radps", "rod_moment_body_Am2",
                "est_q_eci_body", "est_w_body_radps"):
        a, b = np.asarray(fast.history[col], float), np.asarray(slow.history[col], float)
        assert np.array_equal(a, b, equal_nan=True), col
    assert fast_log == slow_log
    sensor_times = {t for topic, t, _ in fast_log if topic.startswith("/sensors/")}
    assert len(sensor_times) >= duration_s  # a sensor record every second
    # actuated in between: the rods (detumble) or the wheels (fine) commanded
    h = fast.history
    assert (np.abs(np.asarray(h["dipole_cmd_body_Am2"], float)).max() > 1.0
            or np.abs(np.asarray(h["wheel_torque_cmd_Nm"], float)).max() > 1e-4)
