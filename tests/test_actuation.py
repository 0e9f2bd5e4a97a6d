"""The compiled per-step actuation (bench/sim/actuation.py) against the same zero-order-hold
scheme written with the device models and `Plant.step` (the loop's per-step path before it was
compiled): equal bit for bit, including the rods' switch-off inside an interval, a re-centring
of the co-moving frame and an unpowered wheel. The reference's physics (rod law, wheel laws,
m x B) is tested against closed forms in tests/test_hardware.py and test_wheel_kernel.py."""

from dataclasses import replace

import numpy as np
import pytest

from bench.astro.quaternion import q_conj, q_rotate
from bench.hardware.torque_rods import TorqueRodConfig
from bench.scenario.loader import load_scenario
from bench.sim.loop import Simulation
from bench.sim.plant import REBASE_STEPS

SCENARIO = "scenarios/fine_nadir_v1.toml"


def python_steps(sim: Simulation, k0: int, k1: int, rod_off_step: int | None) -> None:
    p, rods, wheels, env = sim.plant, sim.devices.rods, sim.devices.wheels, sim.env_stage
    dt = sim.s.time.physics_step_s
    for k in range(k0, k1):
        if k == rod_off_step:
            rods.command(np.zeros(3))
        m_mean = rods.mean_moment_over(dt)
        rods.advance(dt)
        b_body = q_rotate(q_conj(p.q_eci_body), env.b_eci_at((k + 0.5) * dt))
        p.set_rod_torque(rods.torque_body_Nm(b_body, m_mean))
        p.set_wheel_torque(wheels.hinge_torque_Nm(p.wheel_speed_radps))
        p.step(1)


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
    a._actuation.advance(k0, k0 + n, off, a.env_stage.sample, a.env_stage.period_s)
    python_steps(b, k0, k0 + n, off)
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
