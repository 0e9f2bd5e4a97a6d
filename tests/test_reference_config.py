"""The reference configuration (benchmarks/reference.py, issue 7 item 2) holds LVLH on the
true attitude, and its compiled 1 Hz cycle is the bench's own models.

Not a timing test: benchmarks/bench_reference.py measures the speed.
"""

import math

import mujoco
import numpy as np
import pytest

from bench.astro.frames import R_eci_lvlh, w_lvlh_eci_eci_radps
from bench.astro.quaternion import R_to_q, q_conj, q_from_euler321, q_mul, q_rotate
from bench.fsw.control.pd import pd_torque
from bench.hardware.reaction_wheels import ReactionWheels
from bench.sim.build import build_plant
from bench.sim.environment_stage import EnvironmentStage
from benchmarks.reference import (
    LAW,
    O_B,
    O_BN,
    O_CMD,
    O_TAU,
    ReferenceRun,
    load_reference,
    reference_cycle,
    run_python,
    settling_time_s,
)

DEG = math.pi / 180.0


def _from_offset(offset_deg, duration_s):
    """The reference scenario started `offset_deg` (3-2-1, per axis) from LVLH with the body
    turning with LVLH (zero rate error)."""
    s = load_reference(duration_s=duration_s)
    _, init, _ = build_plant(s)
    r, v = init.r_eci_m, init.v_eci_mps
    q = q_mul(R_to_q(R_eci_lvlh(r, v)), q_from_euler321(*np.radians(offset_deg)))
    w_body_deg_s = np.degrees(q_rotate(q_conj(q), w_lvlh_eci_eci_radps(r, v)))
    return load_reference([f"attitude.euler321_deg={list(map(float, offset_deg))}",
                           f"attitude.rate_body_deg_s={[float(x) for x in w_body_deg_s]}"],
                          duration_s=duration_s)


def test_holds_lvlh_from_5_deg_within_the_pd_settling_time():
    s = _from_offset([5.0, -5.0, 5.0], 900.0)
    run = ReferenceRun(s)
    # The bound: slowest sampled-data mode of the PD design (1 s ZOH), tau = 76.7 s, from
    # 5 deg at rest to 0.1 deg: tau ln(5 / (0.1 sqrt(1 - xi^2))) (benchmarks/reference.py).
    t_settle = settling_time_s(s, run.init.r_eci_m, 5.0 * DEG, 0.1 * DEG)
    assert 300.0 < t_settle < 360.0
    res = run.run()
    err = np.degrees(np.abs(res.att_err_321_rad()))
    t = res.t_s
    assert err[0].max() == pytest.approx(5.0, abs=1e-6)
    assert err[t <= 60.0].max(axis=1).min() > 1.0  # not trivially converged
    # All three axes below 0.1 deg from 1.1 x the linear bound on: 10 % for what the bound
    # leaves out (roll/yaw coupling, the wheels' momentum, 5 deg of nonlinearity). Measured:
    # last above 0.1 deg at t = 320 s, 0.046 deg max after 1.1 x 327 s.
    assert err[t >= 1.1 * t_settle].max() < 0.1
    assert err[t >= 600.0].max() < 0.01  # and still converging at 10 min (measured 0.003)
    assert np.linalg.norm(res.wheel_momentum_Nms, axis=1).max() < 0.02  # of 0.1 N m s
    assert np.abs(res.wheel_hinge_Nm).max() <= LAW.wheel_max_torque_Nm + 1e-4


def test_compiled_cycle_is_the_bench_models():
    """pd_torque + w x h_w + friction feed-forward, ReactionWheels.hinge_torque_Nm and
    EnvironmentStage.update (37 s and 59 s after its full Earth-orientation evaluation),
    against the compiled cycle at random states."""
    s = load_reference(duration_s=60.0)
    run = ReferenceRun(s)
    p, W = run.plant, run.W
    env = EnvironmentStage(s.environment, run.init.epoch, s.rates.environment_period_s)
    wheels = ReactionWheels(s.actuators.reaction_wheels)
    rng = np.random.default_rng(7)
    env.update(0.0, p.r_eci_m, p.v_eci_mps, p.q_eci_body)  # the stage's slow path at 0
    run.refresh_earth_orientation(0.0)  # the run's
    w_max = s.actuators.reaction_wheels.max_speed_radps
    for k, t_s in enumerate((37.0, 38.0, 59.0)):
        q = rng.normal(size=4)
        w = rng.normal(scale=0.02, size=3)
        ws = rng.uniform(-1.02 * w_max, 1.02 * w_max, 3)
        ws[k] = [0.004, w_max - 0.3, -3.0][k]  # Coulomb smoothing, speed taper, low speed
        p.set_bus_state(p.r_eci_m + rng.normal(scale=1e4, size=3), p.v_eci_mps, q, w)
        p.set_wheel_speed(ws)
        p.step(3)  # a MuJoCo-integrated state, co-moving origin away from the bus
        d = p.data
        reference_cycle(t_s, d.time, d.qpos, d.qvel, d.ctrl, p._params, run._coef, W, run.I)
        r, v, q, w, ws = p.r_eci_m, p.v_eci_mps, p.q_eci_body, p.w_body_radps, \
            p.wheel_speed_radps
        u = pd_torque(R_to_q(R_eci_lvlh(r, v)), q, w, w_lvlh_eci_eci_radps(r, v),
                      run.gains.kp_Nm_per_rad, run.gains.kd_Nms_per_rad) \
            + np.cross(w, LAW.wheel_spin_inertia_kgm2 * ws)
        cmd = np.clip(wheels.friction_torque_Nm(ws) - u, -LAW.wheel_max_torque_Nm,
                      LAW.wheel_max_torque_Nm)
        wheels.command(cmd)
        np.testing.assert_allclose(W[O_CMD:O_CMD + 3], cmd, rtol=1e-9, atol=1e-15)
        np.testing.assert_allclose(W[O_TAU:O_TAU + 3], wheels.hinge_torque_Nm(ws),
                                   rtol=1e-9, atol=1e-15)
        np.testing.assert_array_equal(d.ctrl[run.I[5:8]], W[O_TAU:O_TAU + 3])
        sample = env.update(t_s, r, v, q)
        np.testing.assert_allclose(W[O_B:O_B + 3], sample.b_eci_T, rtol=1e-12, atol=1e-18)
        np.testing.assert_allclose(W[O_BN:O_BN + 3], sample.b_next_eci_T, rtol=1e-12,
                                   atol=1e-18)
    p.close()


def test_compiled_run_equals_the_python_run_and_bounds_per_step_friction():
    s = load_reference(duration_s=300.0)
    fast = ReferenceRun(s).run()
    held = run_python(s, per_step_wheels=False)  # the same scheme from the bench's modules
    np.testing.assert_allclose(fast.q_eci_body, held.q_eci_body, atol=1e-9)
    np.testing.assert_allclose(fast.wheel_speed_radps, held.wheel_speed_radps, atol=1e-6)
    np.testing.assert_allclose(fast.b_eci_T, held.b_eci_T, rtol=1e-12, atol=1e-18)
    # Against bench.sim.loop's stepping (wheel friction at every physics step): the friction
    # held over each second moves the error by < 0.02 deg through the 3-4 deg transient
    # (measured 0.007 deg at 600 s).
    loop_style = run_python(s, per_step_wheels=True)
    diff = np.degrees(np.abs(fast.att_err_321_rad() - loop_style.att_err_321_rad()))
    assert diff.max() < 0.02


def test_no_clock_timer_leaves_the_trajectory_bit_identical():
    """The plant's timer callback (plant.py) only stops MuJoCo's profiler clock."""
    s = load_reference(duration_s=60.0)
    final = []
    for no_clock in (True, False):
        plant, _, _ = build_plant(s)
        plant.set_wheel_torque([1e-3, -2e-3, 5e-4])
        saved = mujoco.get_mjcb_time()
        if not no_clock:
            mujoco.set_mjcb_time(None)
        try:
            plant.step(500)
        finally:
            mujoco.set_mjcb_time(saved)
        final.append((plant.data.qpos.copy(), plant.data.qvel.copy()))
        plant.close()
    assert saved is not None  # the plant installed it
    np.testing.assert_array_equal(final[0][0], final[1][0])
    np.testing.assert_array_equal(final[0][1], final[1][1])
