"""bench.astro.quaternion against MuJoCo, scipy and closed-form rotations.

External references: MuJoCo's own quaternion routines (mju_mulQuat, mju_quat2Mat,
mju_mat2Quat, mju_rotVecQuat, mju_quat2Vel) define the convention the bench must match
(DESIGN §4); scipy.spatial.transform.Rotation (scalar-last) is an independent
implementation of the same Hamilton algebra and of intrinsic "ZYX" Euler angles.
"""

import math

import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from bench.astro import compiled
from bench.astro.frames import R3
from bench.astro.quaternion import (
    R_to_q,
    error_angles_321,
    euler321_from_q,
    q_conj,
    q_from_axis_angle,
    q_from_euler321,
    q_from_rotvec,
    q_from_xyzw,
    q_mul,
    q_normalize,
    q_rotate,
    q_to_R,
    q_to_rotvec,
    q_to_xyzw,
)
from bench.astro.vector import cross3
from bench.hardware.common import angle_between

finite = st.floats(-1.0, 1.0, allow_nan=False)
quat_raw = st.tuples(finite, finite, finite, finite).filter(lambda t: sum(x * x for x in t) > 1e-3)
unit_quats = quat_raw.map(lambda t: q_normalize(np.array(t)))
vec3 = st.tuples(*(st.floats(-1e3, 1e3, allow_nan=False),) * 3).map(np.array)
angle = st.floats(-math.pi, math.pi, allow_nan=False)
# pitch kept 1e-3 rad away from ±90 deg, where roll and yaw are not separately defined
pitch = st.floats(-math.pi / 2 + 1e-3, math.pi / 2 - 1e-3, allow_nan=False)


def same_rotation(q1, q2, atol):
    """q and -q are the same rotation."""
    return min(np.max(np.abs(q1 - q2)), np.max(np.abs(q1 + q2))) < atol


def test_hamilton_units():
    # Hamilton's rules i j = k, j k = i, k i = j, i² = -1 (Hamilton 1843; scalar-first).
    i, j, k = (np.eye(4)[n] for n in (1, 2, 3))
    np.testing.assert_allclose(q_mul(i, j), k, atol=0)
    np.testing.assert_allclose(q_mul(j, k), i, atol=0)
    np.testing.assert_allclose(q_mul(k, i), j, atol=0)
    np.testing.assert_allclose(q_mul(i, i), [-1, 0, 0, 0], atol=0)


@settings(max_examples=200)
@given(unit_quats, unit_quats)
def test_q_mul_matches_mujoco(a, b):
    ref = np.zeros(4)
    mujoco.mju_mulQuat(ref, a, b)
    np.testing.assert_allclose(q_mul(a, b), ref, atol=1e-15)


@settings(max_examples=200)
@given(unit_quats)
def test_q_to_R_matches_mujoco_and_scipy(q):
    ref = np.zeros(9)
    mujoco.mju_quat2Mat(ref, q)
    np.testing.assert_allclose(q_to_R(q), ref.reshape(3, 3), atol=1e-15)
    np.testing.assert_allclose(q_to_R(q), Rotation.from_quat(q_to_xyzw(q)).as_matrix(), atol=1e-14)


@settings(max_examples=200)
@given(unit_quats, vec3)
def test_q_rotate_matches_mujoco_and_matrix(q, v):
    ref = np.zeros(3)
    mujoco.mju_rotVecQuat(ref, v, q)
    np.testing.assert_allclose(q_rotate(q, v), ref, atol=1e-11)
    np.testing.assert_allclose(q_rotate(q, v), q_to_R(q) @ v, atol=1e-11)


@settings(max_examples=300)
@given(unit_quats)
def test_R_to_q_round_trip_and_vs_mujoco(q):
    R = q_to_R(q)
    q2 = R_to_q(R)
    assert q2[0] >= 0.0
    assert same_rotation(q2, q, 1e-14 * 10)
    ref = np.zeros(4)
    mujoco.mju_mat2Quat(ref, R.ravel())
    assert same_rotation(q2, ref, 1e-12)
    sp = Rotation.from_matrix(R).as_quat()  # scalar-last
    assert same_rotation(q2, q_from_xyzw(sp), 1e-12)


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_R_to_q_half_turns(axis):
    # 180 deg turns: trace = -1, the case that breaks the naive w = sqrt(1+tr)/2 formula.
    R = -np.eye(3)
    R[axis, axis] = 1.0
    q = R_to_q(R)
    expected = np.zeros(4)
    expected[1 + axis] = 1.0
    assert same_rotation(q, expected, 1e-15)


def test_axis_angle_z90_rotates_x_to_y():
    # Active rotation of 90 deg about z carries x onto y (right-hand rule).
    q = q_from_axis_angle(np.array([0.0, 0.0, 2.0]), math.pi / 2)
    np.testing.assert_allclose(q, [math.sqrt(0.5), 0, 0, math.sqrt(0.5)], atol=1e-16)
    np.testing.assert_allclose(q_rotate(q, np.array([1.0, 0, 0])), [0, 1, 0], atol=1e-15)
    ref = np.zeros(4)
    mujoco.mju_axisAngle2Quat(ref, np.array([0.0, 0.0, 1.0]), math.pi / 2)
    np.testing.assert_allclose(q, ref, atol=1e-16)


def test_bad_inputs_raise():
    with pytest.raises(ValueError):
        q_normalize(np.zeros(4))
    with pytest.raises(ValueError):
        q_from_axis_angle(np.zeros(3), 1.0)


@settings(max_examples=200)
@given(unit_quats)
def test_conj_is_inverse(q):
    np.testing.assert_allclose(q_mul(q, q_conj(q)), [1, 0, 0, 0], atol=1e-15)


@settings(max_examples=200)
@given(unit_quats)
def test_rotvec_round_trip_and_vs_scipy(q):
    rv = q_to_rotvec(q)
    assert np.linalg.norm(rv) <= math.pi + 1e-12
    assert same_rotation(q_from_rotvec(rv), q, 1e-12)
    np.testing.assert_allclose(
        q_to_R(q_from_rotvec(rv)), Rotation.from_rotvec(rv).as_matrix(), atol=1e-13
    )
    # mju_quat2Vel(q, dt=1) is the rotation vector for |angle| <= pi (MuJoCo API docs).
    ref = np.zeros(3)
    mujoco.mju_quat2Vel(ref, q if q[0] >= 0 else -q, 1.0)
    np.testing.assert_allclose(rv, ref, atol=1e-12)


def test_rotvec_small_angle_branch():
    v = np.array([3e-10, -4e-10, 1e-10])
    # For θ ~ 5e-10 rad, q = [1, v/2] to double precision (Taylor series of sin, cos).
    q = q_from_rotvec(v)
    np.testing.assert_allclose(q, [1.0, *(v / 2)], rtol=0, atol=1e-20)
    np.testing.assert_allclose(q_to_rotvec(q), v, rtol=1e-12, atol=0)


@settings(max_examples=300)
@given(angle, pitch, angle)
def test_euler321_round_trip_and_vs_scipy(roll, pit, yaw):
    q = q_from_euler321(roll, pit, yaw)
    np.testing.assert_allclose(np.linalg.norm(q), 1.0, atol=1e-15)
    # scipy intrinsic "ZYX" = Rz(yaw) Ry(pitch) Rx(roll), the documented 3-2-1 sequence.
    ref = Rotation.from_euler("ZYX", [yaw, pit, roll]).as_matrix()
    np.testing.assert_allclose(q_to_R(q), ref, atol=1e-14)
    ang = euler321_from_q(q)
    # roll and yaw are only defined mod 2π; compare on the circle.
    d = np.array(ang) - np.array([roll, pit, yaw])
    np.testing.assert_allclose(np.angle(np.exp(1j * d)), 0.0, atol=1e-9)


@settings(max_examples=200)
@given(unit_quats)
def test_q_from_euler_inverts_euler_from_q(q):
    assert same_rotation(q_from_euler321(*euler321_from_q(q)), q, 1e-9)


@pytest.mark.parametrize("p", [math.pi / 2, -math.pi / 2])
def test_euler321_gimbal_lock_reproduces_rotation(p):
    q = q_from_euler321(0.3, p, -1.1)
    ang = euler321_from_q(q)
    assert ang[0] == 0.0
    np.testing.assert_allclose(q_to_R(q_from_euler321(*ang)), q_to_R(q), atol=1e-8)


def test_euler321_passive_form_matches_paper_eq49():
    # Paper Eq. 49: v_body = R1(φ) R2(θ) R3(ψ) v_lvlh, passive elementary matrices as printed.
    phi, th, psi = 0.2, -0.4, 1.3

    def R1(a):
        return np.array([[1, 0, 0], [0, math.cos(a), math.sin(a)], [0, -math.sin(a), math.cos(a)]])

    def R2(a):
        return np.array([[math.cos(a), 0, -math.sin(a)], [0, 1, 0], [math.sin(a), 0, math.cos(a)]])

    def R3(a):
        return np.array([[math.cos(a), math.sin(a), 0], [-math.sin(a), math.cos(a), 0], [0, 0, 1]])

    R_body_lvlh = R1(phi) @ R2(th) @ R3(psi)
    q_lvlh_body = q_from_euler321(phi, th, psi)
    np.testing.assert_allclose(q_to_R(q_lvlh_body).T, R_body_lvlh, atol=1e-15)


def test_error_angles_single_axis():
    # A true attitude 10 deg of yaw past the reference (same parent frame) -> error yaw 10 deg.
    q_ref = q_from_euler321(0.1, 0.2, 0.3)
    q_true = q_mul(q_ref, q_from_axis_angle(np.array([0.0, 0.0, 1.0]), math.radians(10)))
    np.testing.assert_allclose(
        error_angles_321(q_ref, q_true), [0, 0, math.radians(10)], atol=1e-14
    )
    np.testing.assert_allclose(error_angles_321(q_ref, q_ref), [0, 0, 0], atol=1e-15)


def test_error_angles_identity_reference():
    # q_err = q_ref⁻¹ ⊗ q_true: with q_ref = identity the error is just the angles of q_true.
    q_true = q_from_euler321(0.5, 0.4, 0.3)
    np.testing.assert_allclose(
        error_angles_321(np.array([1.0, 0, 0, 0]), q_true), [0.5, 0.4, 0.3], atol=1e-14
    )


def test_xyzw_round_trip():
    q = np.array([0.1, 0.2, 0.3, 0.4])
    np.testing.assert_array_equal(q_to_xyzw(q), [0.2, 0.3, 0.4, 0.1])
    np.testing.assert_array_equal(q_from_xyzw(q_to_xyzw(q)), q)


def test_compiled_helpers_equal_the_python_ones_bit_for_bit():
    """`bench.astro.compiled` keeps each helper's order of operations: the same doubles."""
    rng = np.random.default_rng(11)
    for k in range(2000):
        a, b = rng.normal(size=4), rng.normal(size=4)
        a /= np.linalg.norm(a)
        u, v = rng.normal(size=3) * 10.0 ** rng.uniform(-9, 7), rng.normal(size=3)
        assert np.array_equal(compiled.q_mul(a, b), q_mul(a, b))
        assert np.array_equal(compiled.q_conj(a), q_conj(a))
        assert np.array_equal(compiled.q_rotate(a, u), q_rotate(a, u))
        assert np.array_equal(compiled.cross3(u, v), cross3(u, v))
        assert compiled.angle_between(u, v) == angle_between(u, v)
        small = u * 1e-9 if k % 3 == 0 else u / np.linalg.norm(u)  # both branches
        assert np.array_equal(compiled.q_from_rotvec(small), q_from_rotvec(small))
        assert np.array_equal(compiled.q_normalize(b), q_normalize(b))
        assert np.array_equal(compiled.q_to_R(a), q_to_R(a))
        near = q_mul(a, q_from_rotvec(small))  # the small-angle branch at k % 3 == 0
        assert np.array_equal(compiled.q_to_rotvec(b), q_to_rotvec(b))
        assert np.array_equal(compiled.error_rotvec(a, near), q_to_rotvec(q_mul(q_conj(a), near)))
        angle = float(u[0])
        assert np.array_equal(compiled.R3(angle), R3(angle))
        R = q_to_R(b / np.linalg.norm(b))
        turn = float(v[0]) * 1e-3  # an Earth-rotation angle's size
        assert np.array_equal(compiled.R3_turned(turn, R), R3(turn) @ R)


def _ref_R_to_q(R):
    """`R_to_q` as it was in Python (Shepperd), the compiled one's reference."""
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    k = int(np.argmax([tr, R[0, 0], R[1, 1], R[2, 2]]))
    if k == 0:
        s = 2.0 * math.sqrt(1.0 + tr)
        q = [0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s]
    elif k == 1:
        s = 2.0 * math.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        q = [(R[2, 1] - R[1, 2]) / s, 0.25 * s, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s]
    elif k == 2:
        s = 2.0 * math.sqrt(1.0 - R[0, 0] + R[1, 1] - R[2, 2])
        q = [(R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, 0.25 * s, (R[1, 2] + R[2, 1]) / s]
    else:
        s = 2.0 * math.sqrt(1.0 - R[0, 0] - R[1, 1] + R[2, 2])
        q = [(R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, 0.25 * s]
    q = q_normalize(np.array(q))
    return -q if q[0] < 0.0 else q


def _ref_euler321(q):
    w, x, y, z = q_normalize(q)
    r01, r02 = 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)
    r11, r12 = 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x)
    r20, r21, r22 = 2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)
    roll = math.atan2(r21, r22) if math.hypot(r21, r22) > 1e-12 else 0.0
    c, s = math.cos(roll), math.sin(roll)
    return np.array([roll, math.atan2(-r20, s * r21 + c * r22),
                     math.atan2(-(c * r01 - s * r02), c * r11 - s * r12)])


def _ref_R_eci_lvlh(r, v):
    h = cross3(r, v)
    nr, nh = math.sqrt(float(r @ r)), math.sqrt(float(h @ h))
    z, y = -r / nr, -h / nh
    return np.column_stack((cross3(y, z), y, z))


def test_compiled_rotations_equal_their_python_definitions_bit_for_bit():
    """`R_to_q`, `euler321_from_q`, `error_angles_321` and `frames.R_eci_lvlh` run compiled
    (`bench.astro.compiled`); against the Python they were: the same doubles, all four
    branches of Shepperd's method and the gimbal-lock branch included."""
    from bench.astro.frames import R_eci_lvlh
    rng = np.random.default_rng(13)
    cases = [q / np.linalg.norm(q) for q in rng.normal(size=(3000, 4))]
    cases += [np.array([1.0, 0, 0, 0]), np.array([0, 1.0, 0, 0]), np.array([0, 0, 1.0, 0]),
              np.array([0, 0, 0, 1.0]), q_from_euler321(0.3, math.pi / 2, -0.2)]
    branches = set()
    for q in cases:
        R = q_to_R(q)
        branches.add(int(np.argmax([np.trace(R), R[0, 0], R[1, 1], R[2, 2]])))
        assert np.array_equal(R_to_q(R), _ref_R_to_q(R))
        assert np.array_equal(R_to_q(R.T), _ref_R_to_q(R.T))  # a transposed (F-order) view
        assert np.array_equal(euler321_from_q(q), _ref_euler321(q))
        q2 = cases[len(branches) * 7 % len(cases)]
        assert np.array_equal(error_angles_321(q, q2), _ref_euler321(q_mul(q_conj(q), q2)))
        r, v = rng.normal(size=3) * 7e6, rng.normal(size=3) * 7.6e3
        assert np.array_equal(R_eci_lvlh(r, v), _ref_R_eci_lvlh(r, v))
    assert branches == {0, 1, 2, 3}


def test_compiled_lvlh_attitude_and_boresight_are_the_python_chains():
    """`compiled.lvlh_attitude` (the LVLH target) and the sun exclusion's boresight test
    against the Python steps they replace, bit for bit."""
    from bench.astro.frames import R_eci_lvlh
    from bench.astro.quaternion import R_to_q
    from bench.fsw.guidance.sun_exclusion import _boresight_and_cos

    rng = np.random.default_rng(12)
    for _ in range(2000):
        r, v = rng.normal(size=3) * 7e6, rng.normal(size=3) * 7.5e3
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        assert np.array_equal(compiled.lvlh_attitude(r, v, q), q_mul(R_to_q(R_eci_lvlh(r, v)), q))
        axis, s = rng.normal(size=3), rng.normal(size=3)
        s /= np.linalg.norm(s)
        b, cos_bs = _boresight_and_cos(q, axis, s)
        b_ref = q_rotate(q, axis)
        assert np.array_equal(b, b_ref) and cos_bs == float(b_ref @ s)


def test_compiled_guidance_steps_are_the_python_chains():
    """The guidance's LVLH target with its Sun cosine, its target rate and its advance of an
    attitude by a rate (`guidance._lvlh_target`, `_rate_between`, `_advanced`) against the
    quaternion chains they replace, bit for bit, from rates of a slew's (1e-2 rad/s) to below
    the small-angle branch (1e-9 rad)."""
    from bench.astro.frames import R_eci_lvlh
    from bench.astro.quaternion import R_to_q
    from bench.fsw.guidance.guidance import _advanced, _lvlh_target, _rate_between

    rng = np.random.default_rng(13)
    for i in range(2000):
        r, v = rng.normal(size=3) * 7e6, rng.normal(size=3) * 7.5e3
        q_off, axis, s = rng.normal(size=4), rng.normal(size=3), rng.normal(size=3)
        q_off, s = q_off / np.linalg.norm(q_off), s / np.linalg.norm(s)
        q_tgt, cos_sun = _lvlh_target(r, v, q_off, axis, s)
        q_ref = q_mul(R_to_q(R_eci_lvlh(r, v)), q_off)
        assert np.array_equal(q_tgt, q_ref) and cos_sun == float(q_rotate(q_ref, axis) @ s)
        q0 = rng.normal(size=4)
        q0 /= np.linalg.norm(q0)
        w = rng.normal(size=3) * 10.0 ** -(2 + i % 8)
        q1 = q_mul(q_from_rotvec(w), q0)
        assert np.array_equal(_rate_between(q0, q1, 1.0),
                              q_rotate(q0, q_to_rotvec(q_mul(q_conj(q0), q1)) / 1.0))
        assert np.array_equal(_advanced(q0, w, 0.7), q_mul(q_from_rotvec(w * 0.7), q0))
