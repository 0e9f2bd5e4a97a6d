"""Fine guidance: pointing targets, the sun keep-out, the slew limiter, the sun-sensor monitor.

Independent references: scipy's `Rotation.align_vectors` (primary vector exact with an
infinite weight) for the two-axis attitude; the closed-form trapezoidal profile (time
θ/ω + ω/α for a rate-limited slew, 2√(θ/α) for a triangular one) for the limiter; for the
keep-out a property over random geometries (hypothesis): the output boresight is never
inside the cone, and an attitude outside it is left alone.
"""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from bench.astro.quaternion import (
    q_conj,
    q_from_rotvec,
    q_from_xyzw,
    q_mul,
    q_rotate,
    q_to_rotvec,
    q_to_xyzw,
)
from bench.fsw.guidance.guidance import Guidance, GuidanceConfig
from bench.fsw.guidance.slew import SlewLimiter
from bench.fsw.guidance.sun_exclusion import exclude_sun
from bench.fsw.guidance.targets import (
    BORESIGHT_BODY,
    PointingTarget,
    reference_attitude,
    two_axis_attitude,
)

DEG = math.pi / 180.0
Z = np.array([0.0, 0.0, 1.0])


def _unit(v):
    v = np.asarray(v, float)
    return v / np.linalg.norm(v)


def _angle(a, b):
    return math.atan2(np.linalg.norm(np.cross(a, b)), float(np.dot(a, b)))


vectors = st.tuples(*[st.floats(-1, 1)] * 3).map(np.array).filter(
    lambda v: np.linalg.norm(v) > 0.1).map(_unit)


@given(vectors, vectors, vectors, vectors)
@settings(max_examples=200, deadline=None)
def test_two_axis_attitude_matches_scipy_align_vectors(pb, pe, sb, se):
    if _angle(pb, sb) < 0.05 or _angle(pb, sb) > math.pi - 0.05 or \
            _angle(pe, se) < 0.05 or _angle(pe, se) > math.pi - 0.05:
        return  # near-degenerate pairs: the secondary is ill defined
    q = two_axis_attitude(pb, pe, sb, se)
    rot, _ = Rotation.align_vectors([pe, se], [pb, sb], weights=[np.inf, 1.0])
    q_ref = q_from_xyzw(rot.as_quat())
    assert np.linalg.norm(q_rotate(q, pb) - pe) < 1e-9  # primary exact
    err = q_to_rotvec(q_mul(q_conj(q_ref), q))
    assert np.linalg.norm(err) < 1e-6


def test_targets_put_their_axes_where_documented():
    r = np.array([7.0e6, 0.0, 0.0])
    v = np.array([0.0, 7.5e3, 0.0])
    sun = _unit([0.3, 0.5, 0.8])
    los = _unit([0.0, -1.0, 0.2])
    q = reference_attitude(PointingTarget("lvlh"), r, v)
    assert np.allclose(q_rotate(q, Z), -_unit(r), atol=1e-12)  # imagers nadir
    q = reference_attitude(PointingTarget.parse("sun", None), r, v, sun_eci_unit=sun)
    assert np.allclose(q_rotate(q, -Z), sun, atol=1e-12)  # -z on the Sun, not the imagers
    q = reference_attitude(PointingTarget("cubesat"), r, v, los_eci_unit=los)
    assert np.allclose(q_rotate(q, Z), los, atol=1e-12)
    # body -y as close as possible to the zenith: in the plane of the LOS and the zenith
    my = q_rotate(q, np.array([0.0, -1.0, 0.0]))
    assert abs(np.dot(my, np.cross(los, _unit(r)))) < 1e-12 and np.dot(my, _unit(r)) > 0
    q_in = q_from_rotvec([0.1, 0.2, 0.3])
    t = PointingTarget.parse("inertial", {"q_eci_body": list(q_in)})
    assert np.allclose(reference_attitude(t, r, v), q_in)


@pytest.mark.parametrize("kind, value, key", [
    ("moon", None, "target"), ("inertial", None, "value"),
    ("lvlh", {"q_eci_body": [1, 0, 0, 0]}, "value.q_eci_body"),
    ("inertial", {"q_eci_body": [3, 0, 0, 0]}, "value.q_eci_body"),
    ("sun", {"axis_body": [0, 0, 1]}, "value.axis_body"),
    ("lvlh", {"euler321_deg": [1, 2]}, "value.euler321_deg"),
])
def test_bad_targets_name_the_key(kind, value, key):
    with pytest.raises(ValueError, match=f"^{key}:"):
        PointingTarget.parse(kind, value)


@given(st.tuples(*[st.floats(-1, 1)] * 4).filter(lambda q: np.linalg.norm(q) > 0.1),
       vectors, st.floats(1.0, 60.0), st.booleans())
@settings(max_examples=500, deadline=None)
def test_keep_out_never_outputs_an_attitude_inside_the_cone(q, sun, keep_out_deg, prev):
    q = _unit(q)
    push = _unit(np.cross(sun, [0.3, -0.7, 0.2])) if prev else None
    q_out, active, _ = exclude_sun(q, BORESIGHT_BODY, sun, keep_out_deg * DEG, push)
    b_in, b_out = q_rotate(q, BORESIGHT_BODY), q_rotate(q_out, BORESIGHT_BODY)
    assert _angle(b_out, sun) >= keep_out_deg * DEG - 1e-9
    if _angle(b_in, sun) >= keep_out_deg * DEG:
        assert not active and np.array_equal(q_out, q)
    else:  # the nearest allowed boresight: on the edge, in the plane of b and the Sun
        assert active and abs(_angle(b_out, sun) - keep_out_deg * DEG) < 1e-9
        if _angle(b_in, sun) > 1.0 * DEG:
            assert abs(np.dot(np.cross(b_in, sun), b_out)) < 1e-9


@pytest.mark.parametrize("theta_deg, expected_s", [
    # rate-limited: accelerate 0.8/0.036 s, cruise, brake: theta/w + w/a
    (30.0, 30.0 / 0.8 + 0.8 / (6e-4 / DEG)),
    # triangular (never reaches the rate limit): 2 sqrt(theta/a)
    (5.0, 2.0 * math.sqrt(5.0 * DEG / 6e-4)),
])
def test_slew_profile_time_rate_and_acceleration(theta_deg, expected_s):
    dt, a, w_max = 0.1, 6e-4, 0.8 * DEG
    lim = SlewLimiter(w_max, a)
    q_tgt = np.array([1.0, 0.0, 0.0, 0.0])
    lim.reset(q_from_rotvec(_unit([1, 2, -1]) * theta_deg * DEG), q_tgt)
    t, rates, prev = 0.0, [], 0.0
    while lim.slewing:
        q, w, wdot = lim.step(q_tgt, np.zeros(3), dt)
        rates.append(np.linalg.norm(w))
        assert np.linalg.norm(wdot) <= a * (1 + 1e-9) + 1e-12 or \
            rates[-1] < prev  # braking may clip at the end
        prev = rates[-1]
        t += dt
    assert max(rates) <= w_max * (1 + 1e-12)
    assert abs(t - expected_s) < 0.05 * expected_s + 2 * dt


def test_slew_command_rides_with_a_rotating_target():
    """A target turning at the orbit rate with no residual: the command is the target."""
    lim = SlewLimiter(0.8 * DEG, 6e-4)
    w = np.array([0.0, 0.0, 0.0011])
    q_t = q_from_rotvec([0.2, 0.0, 0.0])
    lim.reset(q_t, q_t)
    q, w_cmd, wdot = lim.step(q_t, w, 1.0)
    assert np.allclose(q, q_t) and np.allclose(w_cmd, w) and not np.any(wdot)


def _geometry(sun):
    r = np.array([7.0e6, 0.0, 0.0])
    v = np.array([0.0, 7.5e3, 0.0])
    return lambda t: (r, v, sun, None)


def test_guidance_holds_the_edge_while_the_target_is_inside_and_resumes():
    """LVLH target (imagers nadir = -x here) with the Sun 5 deg from nadir: the command sits
    on the 20 deg edge; with the Sun moved away it slews back to the target."""
    sun_near = _unit(q_rotate(q_from_rotvec([0.0, 0.0, 5 * DEG]), [-1.0, 0.0, 0.0]))
    g = Guidance(GuidanceConfig(), PointingTarget("lvlh"))
    geo = _geometry(sun_near)
    q_lvlh = reference_attitude(PointingTarget("lvlh"), *geo(0)[:2])
    out = g.step(0.0, 1.0, q_lvlh, geo)
    for k in range(1, 200):
        out = g.step(float(k), 1.0, q_lvlh, geo)
        assert _angle(q_rotate(out.q_eci_cmd, Z), sun_near) >= 20 * DEG - 1e-9
    assert out.excluding and abs(_angle(q_rotate(out.q_eci_cmd, Z), sun_near) - 20 * DEG) < 1e-6
    geo = _geometry(_unit([0.0, 0.0, 1.0]))
    for k in range(200, 400):
        out = g.step(float(k), 1.0, q_lvlh, geo)
    assert not out.excluding and not out.slewing
    assert np.linalg.norm(q_to_rotvec(q_mul(q_conj(q_lvlh), out.q_eci_cmd))) < 1e-6


def test_sun_sensor_alarm_retreats_to_the_last_clear_attitude():
    """The ephemeris is wrong (says the Sun is far): ten sun-sensor readings of the Sun at
    10 deg from the boresight make the guidance return to the last attitude it read clear;
    the alarm clears after alarm_clear_s of clear readings. The albedo the guidance predicts
    is subtracted first: the same readings with 0.1 of predicted albedo do not alarm."""
    g = Guidance(GuidanceConfig(), PointingTarget("lvlh"))
    geo = _geometry(_unit([0.0, 1.0, 0.0]))  # 90 deg from both attitudes' boresights
    q_safe = q_from_rotvec([0.0, 0.3, 0.0])
    q_lvlh = reference_attitude(PointingTarget("lvlh"), *geo(0)[:2])
    assert np.linalg.norm(q_to_rotvec(q_mul(q_conj(q_lvlh), q_safe))) > 0.1
    for k in range(0, 30):  # the first command starts at the estimate; the sensor is dark
        g.step(float(k), 1.0, q_safe, geo)
        g.sun_sensor(float(k), None, 0.0)
    for k in range(30, 60):  # albedo explains the reading: no alarm
        g.step(float(k), 1.0, q_safe, geo)
        g.sun_sensor(float(k), math.cos(10 * DEG) + 0.1, 0.1 + math.cos(10 * DEG) - 0.5)
    assert g.alarm_since is None
    for k in range(60, 400):
        out = g.step(float(k), 1.0, q_safe, geo)
        g.sun_sensor(float(k), math.cos(10 * DEG), 0.0)
    assert g.alarm_since == 69.0  # the tenth reading of the average
    assert out.alarm  # held at the last clear command, short of the target
    assert np.linalg.norm(q_to_rotvec(q_mul(q_conj(g.q_clear), out.q_eci_cmd))) < 1e-6
    assert np.linalg.norm(q_to_rotvec(q_mul(q_conj(q_lvlh), out.q_eci_cmd))) > 0.05
    for k in range(400, 480):
        g.sun_sensor(float(k), None, 0.0)
        out = g.step(float(k), 1.0, q_safe, geo)
    assert g.alarm_since is None and not out.alarm
    assert out.slewing  # on its way back to the target


def test_xyzw_helpers_round_trip():  # the scipy reference above relies on the conversion
    q = _unit([0.3, -0.2, 0.5, 0.7])
    assert np.allclose(q_from_xyzw(q_to_xyzw(q)), q)


def test_a_slew_across_the_sun_slides_round_the_cone():
    """Inertial target 40 deg on the far side of the Sun from the start: the shortest path
    passes through the Sun. The commanded boresight never enters the 20 deg cone, the command
    never moves faster than the slew rate (plus 5 %), and it ends on the target."""
    sun = np.array([1.0, 0.0, 0.0])
    geo = _geometry(sun)

    def boresight_at(angle):  # +z on the x-y great circle, `angle` from the Sun
        return q_from_rotvec(_rotvec_z_to(np.array([math.cos(angle), math.sin(angle), 0.0])))
    q_start, q_goal = boresight_at(-40 * DEG), boresight_at(40 * DEG)
    c = GuidanceConfig()
    g = Guidance(c, PointingTarget.parse("inertial", {"q_eci_body": list(q_goal)}))
    prev = None
    for k in range(600):
        out = g.step(float(k), 1.0, q_start, geo)
        b = q_rotate(out.q_eci_cmd, Z)
        assert _angle(b, sun) >= c.keep_out_rad - 1e-6
        if prev is not None:
            moved = np.linalg.norm(q_to_rotvec(q_mul(q_conj(prev), out.q_eci_cmd)))
            assert moved <= 1.05 * c.slew_rate_radps + 1e-9
        prev = out.q_eci_cmd
    assert np.linalg.norm(q_to_rotvec(q_mul(q_conj(q_goal), out.q_eci_cmd))) < 1e-3



def test_a_slew_at_the_cone_brakes_so_that_it_can_stop_on_the_edge():
    """A slew across the Sun about the axis normal to both boresights, so at the full rate
    straight towards it: the commanded boresight's approach to the Sun never outruns what
    braking at the slew acceleration α can stop on the cone's edge, ``dθ/dt ≥ −√(2 α (θ −
    κ))`` (plus one step's acceleration), and once on the edge its commanded rate carries
    (almost) no approach, < 1 % of the slew rate. Before, the command reached the edge at
    the full rate and was stopped there by the final keep-out projection alone, a jump the
    spacecraft overshot by up to 16 deg (fine_sun_exclusion_v1, seeds 61 and 64: the Sun
    6.5 and 4.1 deg from the boresight); this test fails on that design."""
    sun = np.array([1.0, 0.0, 0.0])
    geo = _geometry(sun)
    q_start = q_from_rotvec(_rotvec_z_to(np.array([0.5, -math.sqrt(0.75), 0.0])))  # -60 deg
    q_goal = q_mul(q_from_rotvec([0.0, 0.0, 100 * DEG]), q_start)  # about ECI z: via the Sun
    c = GuidanceConfig()
    g = Guidance(c, PointingTarget.parse("inertial", {"q_eci_body": list(q_goal)}))
    theta_prev, fastest = None, 0.0
    for k in range(600):
        out = g.step(float(k), 1.0, q_start, geo)
        b = q_rotate(out.q_eci_cmd, Z)
        theta = _angle(b, sun)
        if theta_prev is not None:
            approach = theta_prev - theta
            fastest = max(fastest, approach)
            brake = math.sqrt(2 * c.slew_accel_radps2 * max(0.0, theta_prev - c.keep_out_rad))
            assert approach <= brake + 1.05 * c.slew_accel_radps2 + 1e-9, k
        if theta < c.keep_out_rad + 1e-6:  # on the edge: the rate runs along it
            u = sun - float(b @ sun) * b
            u = u / np.linalg.norm(u)
            assert float(np.cross(out.w_cmd_eci_radps, b) @ u) < 0.01 * c.slew_rate_radps, k
        theta_prev = theta
    assert fastest > 0.9 * c.slew_rate_radps  # it did cruise towards the Sun

def _rotvec_z_to(u):
    """Rotation vector taking +z to the unit vector u (about z × u)."""
    axis = np.cross(Z, u)
    return axis / np.linalg.norm(axis) * math.acos(float(np.clip(Z @ u, -1.0, 1.0)))


def test_compiled_brake_is_the_numpy_arithmetic():
    """`guidance._braked` against `Guidance._brake_before_cone`'s numpy form up to commit
    0986702, bit for bit: 20,000 attitudes, rates and Sun directions, a third of them with
    the Sun 20-45 deg from the boresight, near the 20 deg keep-out edge where the cap acts."""
    from bench.astro.vector import cross3
    from bench.fsw.guidance.guidance import _braked

    def reference(q, w, sun, accel, keep_out):
        b = q_rotate(q, BORESIGHT_BODY)
        cos_t = float(b @ sun)
        towards = sun - cos_t * b
        n = float(np.linalg.norm(towards))
        if n < 1e-9:
            return None
        u = towards / n
        approach = float(cross3(w, b) @ u)
        theta = math.acos(min(1.0, max(-1.0, cos_t)))
        allowed = math.sqrt(2.0 * accel * max(0.0, theta - keep_out))
        if approach <= allowed:
            return None
        return w - (approach - allowed) * cross3(b, u)

    rng = np.random.default_rng(12)
    capped = 0
    for i in range(20000):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        if i % 3:
            sun = rng.normal(size=3)
        else:  # near the cone: the Sun 20-45 deg from the boresight
            b = q_rotate(q, BORESIGHT_BODY)
            e = np.cross(b, rng.normal(size=3))
            sun = q_rotate(q_from_rotvec(e / np.linalg.norm(e) * rng.uniform(20, 45) * DEG), b)
        sun /= np.linalg.norm(sun)
        w = rng.normal(size=3) * 0.01
        want = reference(q, w, sun, 8e-4, 20 * DEG)
        is_capped, got = _braked(q, w, sun, BORESIGHT_BODY, 8e-4, 20 * DEG)
        assert is_capped == (want is not None)
        assert np.array_equal(got, w if want is None else want)
        capped += is_capped
    assert capped > 500  # the cap acted on ~4 % of them


def test_the_compiled_hold_is_the_guidance_steps_bit_for_bit():
    """`Guidance._hold` (one compiled call) against `_step` alone, over three orbits of an
    LVLH hold with the Sun in the orbit plane, so the nadir boresight meets the keep-out once
    an orbit: the hold path, and its fallback to `_step` on the slides, brakes and returns,
    give the same commands to the bit."""
    mu, a = 3.986004418e14, 6.878e6
    n = math.sqrt(mu / a ** 3)
    tilt = q_from_rotvec([51.6 * DEG, 0.0, 0.0])
    sun_far = 1.496e11 * q_rotate(tilt, [math.cos(0.3), math.sin(0.3), 0.0])

    def geometry(t):
        r = a * q_rotate(tilt, [math.cos(n * t), math.sin(n * t), 0.0])
        v = a * n * q_rotate(tilt, [-math.sin(n * t), math.cos(n * t), 0.0])
        return r, v, _unit(sun_far - r), None

    held, general = (Guidance(GuidanceConfig(), PointingTarget("lvlh")) for _ in range(2))
    general._hold = lambda *args: None
    hold, taken = held._hold, []

    def counted(*args):
        out = hold(*args)
        taken.append(out is not None)
        return out

    held._hold = counted
    q0 = reference_attitude(PointingTarget("lvlh"), *geometry(0.0)[:2])
    flags = set()
    for k in range(3 * int(2 * math.pi / n)):
        a_out = held.step(float(k), 1.0, q0, geometry)
        b_out = general.step(float(k), 1.0, q0, geometry)
        for x, y in zip((a_out.q_eci_cmd, a_out.w_cmd_eci_radps, a_out.wdot_cmd_eci_radps2),
                        (b_out.q_eci_cmd, b_out.w_cmd_eci_radps, b_out.wdot_cmd_eci_radps2),
                        strict=True):
            assert x.tobytes() == y.tobytes(), k
        assert (a_out.slewing, a_out.excluding, a_out.alarm) == \
            (b_out.slewing, b_out.excluding, b_out.alarm)
        flags.add((a_out.slewing, a_out.excluding))
    assert {(False, False), (True, True)} <= flags  # holds, and slides round the cone
    assert 0.5 * len(taken) < sum(taken) < len(taken)  # the hold path, and its fallbacks
