"""Lost-in-space filter bank: the starting attitudes cover the rotation group as the theory
says, the filter's innovation likelihood is the Gaussian one, and on a synthetic tumble the
most likely of the 12 filters is the converged one when the truth is far from the identity.

Expected values: the covering radii of the Klein four-group (120°) and of the tetrahedral
rotation group (90°) follow from the 16-cell and 24-cell geometry (Conway & Smith, "On
Quaternions and Octonions", 2003, §3.5); the likelihood is checked against
scipy.stats.multivariate_normal; the tumble world is tests/test_mag_mekf.py's (DOP853 truth,
tilted-dipole field), independent of the bench's environment.
"""

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from scipy.stats import multivariate_normal

from bench.astro.quaternion import q_conj, q_from_axis_angle, q_mul, q_rotate
from bench.fsw.estimation.hypotheses import attitude_hypotheses
from bench.fsw.estimation.mag_mekf import MagMekf, MagMekfConfig, predicted_field_body
from tests.test_mag_mekf import INERTIA, Q0_TRUE, T_ORBIT, b_eci_T, truth_torque_free


def _angle_deg(q1, q2):
    return math.degrees(2.0 * math.acos(min(1.0, abs(float(np.dot(q1, q2))))))


@pytest.mark.parametrize("n, radius_deg", [(4, 120.0), (12, 90.0)])
def test_hypotheses_are_a_rotation_group_with_the_known_covering_radius(n, radius_deg):
    qs = attitude_hypotheses(n)
    assert qs.shape == (n, 4) and np.allclose(qs[0], [1, 0, 0, 0])
    assert np.allclose(np.linalg.norm(qs, axis=1), 1.0)
    for a in qs:  # closed under composition, up to the quaternion sign
        for b in qs:
            ab = q_mul(a, b)
            assert np.max(np.abs(qs @ ab)) == pytest.approx(1.0, abs=1e-12)
    # the worst attitude: within the radius of one hypothesis, and the radius is reached
    samples = Rotation.random(20000, random_state=1).as_quat(scalar_first=True)
    nearest = np.degrees(2.0 * np.arccos(np.clip(np.max(np.abs(samples @ qs.T), axis=1), 0, 1)))
    assert nearest.max() <= radius_deg + 1e-9
    assert nearest.max() >= radius_deg - 8.0
    hole = (np.array([1.0, 1.0, 0.0, 0.0]) / math.sqrt(2.0) if n == 12
            else np.array([0.5, 0.5, 0.5, 0.5]))
    assert min(_angle_deg(hole, q) for q in qs) == pytest.approx(radius_deg, abs=1e-9)


def test_hypothesis_count_is_checked():
    with pytest.raises(ValueError, match="one of"):
        attitude_hypotheses(6)


def test_negative_log_likelihood_is_the_gaussian_one():
    """Three updates: the sum of -ln N(ν; 0, S) from scipy, with S = H P Hᵀ + R (+ the
    linearisation term, off here) rebuilt from the filter's P before each update."""
    cfg = MagMekfConfig(linearization_noise=False)
    f = MagMekf(cfg, INERTIA)
    f.initialize(q_from_axis_angle(np.array([0.0, 0.0, 1.0]), 0.3), np.zeros(3), 0.0)
    expected = 0.0
    for k, t in enumerate((10.0, 20.0, 30.0)):
        f.propagate(t)
        b_model = b_eci_T(t)
        b_meas = q_rotate(q_conj(Q0_TRUE), b_model) * (1.0 + 0.01 * k)
        b_pred = predicted_field_body(f.state.q_eci_body, b_model)
        Hth = np.array([[0, -b_pred[2], b_pred[1]], [b_pred[2], 0, -b_pred[0]],
                        [-b_pred[1], b_pred[0], 0]])
        S = Hth @ f.state.P[:3, :3] @ Hth.T + cfg.mag_noise_T ** 2 * np.eye(3)
        expected -= multivariate_normal(np.zeros(3), S).logpdf(b_meas - b_pred)
        f.update_mag(t, b_meas, b_model)
    assert f.state.neg_log_likelihood == pytest.approx(expected, rel=1e-9)


def test_most_likely_of_twelve_filters_has_converged_where_one_filter_locks_wrongly():
    """A tumble (0.034, -0.011, 0.109 deg/s) with the truth 173.5° from the identity: one
    filter started at the identity (ω̂ = 0, lost-in-space P0) is still > 45° off after an
    orbit of noise-free readings every 10 s; of 12 filters from `attitude_hypotheses(12)`
    the one with the lowest negative log-likelihood is within 5° of the truth."""
    axis = np.array([0.901, 0.318, -0.295])
    q_true0 = q_from_axis_angle(axis / np.linalg.norm(axis), math.radians(173.5))
    ts, xs = truth_torque_free(1.05 * T_ORBIT, q0=q_true0,
                               w0=np.radians([0.034, -0.011, 0.109]))
    bank = []
    for q0 in attitude_hypotheses(12):
        f = MagMekf(MagMekfConfig(), INERTIA)
        f.initialize(q0, np.zeros(3), 0.0)
        bank.append(f)
    for k, t in enumerate(ts):
        b_model = b_eci_T(t)
        b_meas = q_rotate(q_conj(xs[k, :4]), b_model)
        for f in bank:
            f.propagate(t)
            f.update_mag(t, b_meas, b_model)
    errors = [_angle_deg(f.state.q_eci_body, xs[-1, :4]) for f in bank]
    best = min(range(12), key=lambda i: bank[i].state.neg_log_likelihood)
    print("final errors of the 12 filters, deg:", np.round(errors, 1), "chosen:", best)
    assert errors[0] > 45.0
    assert errors[best] <= 5.0
