"""The reaction wheels' compiled torque laws (bench/hardware/reaction_wheels.py) equal the
Python implementation they replaced, bit for bit, over commands, speeds across the limits and
faults.

Reference: the wheel laws (now `motor_torque` / `friction_torque`) as of commit 95b8806,
kept below (only as this test's reference).
"""

import numpy as np
import pytest

from bench.hardware.reaction_wheels import ReactionWheelConfig, ReactionWheels


def ref_motor(c: ReactionWheelConfig, cmd: float, w: float, off: bool) -> float:
    if off:
        return 0.0
    tau = min(max(cmd, -c.max_torque_Nm), c.max_torque_Nm)
    if tau * w > 0.0:
        margin = c.max_speed_radps - abs(w)
        if c.speed_taper_radps > 0.0:
            allowed = c.max_torque_Nm * min(max(margin / c.speed_taper_radps, 0.0), 1.0)
        else:
            allowed = c.max_torque_Nm if margin > 0.0 else 0.0
        tau = min(max(tau, -allowed), allowed)
    return tau


def ref_friction(c: ReactionWheelConfig, w: float) -> float:
    eps = c.coulomb_smoothing_radps
    if eps > 0.0:
        s = min(max(w / eps, -1.0), 1.0)
    else:
        s = (w > 0.0) - (w < 0.0)
    return c.viscous_Nms_per_rad * w + c.coulomb_Nm * s


@pytest.mark.parametrize("config", [ReactionWheelConfig(),
                                    ReactionWheelConfig(speed_taper_radps=0.0,
                                                        coulomb_smoothing_radps=0.0)])
def test_compiled_torques_equal_the_python_laws(config):
    rng = np.random.default_rng(5)
    rw = ReactionWheels(config)
    w_max = config.max_speed_radps
    speeds = [np.zeros(3), np.array([w_max, -w_max, 0.5 * config.coulomb_smoothing_radps])]
    speeds += [rng.uniform(-1.05, 1.05, 3) * w_max for _ in range(200)]
    speeds += [w_max - rng.uniform(0.0, 2.0 * config.speed_taper_radps + 1.0, 3)
               for _ in range(100)]
    speeds += [rng.normal(scale=0.02, size=3) for _ in range(100)]
    for k, w in enumerate(speeds):
        if k == 150:
            rw.inject_fault("unpowered", wheel=1)
        if k == 250:
            rw.inject_fault("stuck", wheel=2)
        off = rw.unpowered | rw.stuck
        cmd = rng.uniform(-2.0, 2.0, 3) * config.max_torque_Nm * (k % 3 != 0)
        rw.command(cmd)
        wf, cf = [float(x) for x in w], [float(x) for x in cmd]  # as the old _speeds
        motor = [ref_motor(config, cf[i], wf[i], off[i]) for i in range(3)]
        friction = [ref_friction(config, wf[i]) for i in range(3)]
        hinge = [0.0 if rw.stuck[i] else motor[i] - friction[i] for i in range(3)]
        assert np.array_equal(rw.motor_torque_Nm(w), motor)
        assert np.array_equal(rw.friction_torque_Nm(w), friction)
        assert np.array_equal(rw.hinge_torque_Nm(w), hinge)
        assert rw.commanded == bool(np.any(cmd != 0.0))
    assert rw.any_stuck
