"""The truth-attitude acquisition study (`bench acquisition`,
bench/fsw/control/acquisition_study.py): its rigid-body model against the paper's linearised
attitude dynamics about LVLH (Eqs 7-14 corrected, `gains.linear_model`, itself checked in
test_gains.py), and its vectorised quaternion helpers against the bench's scalar ones."""

import numpy as np
import pytest
from scipy.linalg import expm

from bench.astro.quaternion import euler321_from_q, q_from_euler321
from bench.fsw.control import acquisition_study as study
from bench.fsw.control.gains import linear_model

DEG = np.pi / 180.0


@pytest.fixture(scope="module")
def orbit():
    return study.Orbit(500.0, 51.6, 30.0, "2026-03-20T12:00:00Z", 600.0)


@pytest.mark.parametrize("x0_deg", [[1, 0, 0, 0, 0, 0], [0, 1, 0, 0, 0, 0], [0, 0, 1, 0, 0, 0],
                                    [0, 0, 0, 0.01, 0, 0], [0, 0, 0, 0, 0, 0.01]])
def test_free_motion_matches_the_linear_model(orbit, x0_deg):
    """600 s of torque-free motion (gravity gradient only) from a small offset (deg, deg/s
    relative to LVLH): the nonlinear model's 3-2-1 angles equal exp(A t) x0 of the paper's
    linear model to 1 % of the offset (second-order terms)."""
    x0 = np.array(x0_deg, float) * DEG
    q_il = study._q_eci_lvlh(orbit.R_eci_lvlh)
    q = study.q_mul(q_il[:1], study.q_from_321(x0[None, :3]))
    w = x0[None, 3:] + study.to_body(q, orbit.w_lvlh_eci[0][None, :])
    for k in range(600):
        q, w = study.rigid_body_step(q, w, np.zeros((1, 3)), orbit.r[k], orbit.r[k + 1])
    angles = study.errors_321(study.q_mul(q_il[600] * np.array([1, -1, -1, -1]), q))[0]
    A, _ = linear_model(np.diag(study.INERTIA_KGM2), orbit.n)
    expected = (expm(A * 600.0) @ x0)[:3]
    scale = float(np.max(np.abs(expected)))
    np.testing.assert_allclose(angles, expected, atol=0.01 * scale)


def test_vectorised_quaternion_helpers_match_the_scalar_ones():
    rng = np.random.default_rng(3)
    e = np.column_stack((rng.uniform(-3, 3, 20), rng.uniform(-1.5, 1.5, 20),
                         rng.uniform(-3, 3, 20)))
    q = study.q_from_321(e)
    for ek, qk in zip(e, q, strict=True):
        np.testing.assert_allclose(qk, q_from_euler321(*ek), atol=1e-12)
        np.testing.assert_allclose(study.errors_321(qk[None, :])[0], euler321_from_q(qk),
                                   atol=1e-9)


def test_short_study_runs_both_laws(orbit):
    for law in ("pd", "pd+lqr"):
        worst = study.fly(orbit, law, cases=4, pd_start_s=100.0, window=(200.0, 300.0))
        assert worst.shape == (4,) and np.all((worst >= 0) & (worst <= 180))


@pytest.mark.parametrize("argv", [["--kp-scale", "1,2"], ["--hold", "60,0.03,30"],
                                  ["--pd-start-s", "6000"], ["--cases", "0"]])
def test_bad_options_exit_2_with_a_message(argv, capsys):
    from bench.cli import main

    assert main(["acquisition", *argv]) == 2
    assert capsys.readouterr().err.startswith("bench acquisition: ")
