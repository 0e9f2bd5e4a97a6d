"""Coarse control laws against independent expectations: B-dot dissipates rotational energy,
the rod dipole respects its limits and reproduces the ideal torque when that is possible, and
the quaternion PD law behaves as the linear design assumes (paper Eqs 61-63)."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bench.astro.quaternion import q_from_axis_angle, q_from_rotvec, q_mul, q_rotate
from bench.fsw.control.bdot import bdot_dipole, bdot_gain, saturate_per_axis
from bench.fsw.control.pd import pd_torque
from bench.fsw.control.rods import dipole_for_torque

vec = st.lists(st.floats(-1.0, 1.0, allow_subnormal=False), min_size=3, max_size=3).map(np.array)


def _rotate_field(b_body, w_body, dt):
    """Body-frame field after dt of rigid rotation at w with a fixed inertial field:
    b(t+dt) = R(w dt)^T b(t) (the body turns by w dt, the field appears to turn back)."""
    return q_rotate(q_from_rotvec(-w_body * dt), b_body)


@settings(max_examples=200, deadline=None)
@given(vec, vec)
def test_bdot_dipole_opposes_dbdt_and_does_negative_work(b_dir, w_dir):
    """Stickler & Alfriend 1974: m ∝ −dB/dt, so for a pure rotation (dB/dt = −ω × B) the
    torque m × B has τ · ω = −(k/|B|) |B| |ω⊥|² ≤ 0: B-dot can only remove energy."""
    if np.linalg.norm(b_dir) < 0.1 or np.linalg.norm(w_dir) < 0.1:
        return
    b0 = 30e-6 * b_dir / np.linalg.norm(b_dir)
    w = math.radians(5.0) * w_dir / np.linalg.norm(w_dir)
    dt = 1.0
    b1 = _rotate_field(b0, w, dt)
    m = bdot_dipole(b0, b1, dt, gain=1e-3, m_max_Am2=10.0)
    bdot = (b1 - b0) / dt
    assert m @ bdot <= 1e-12 * np.linalg.norm(m) * np.linalg.norm(bdot)
    tau = np.cross(m, b1)
    assert tau @ w <= 1e-15
    assert np.max(np.abs(m)) <= 10.0 + 1e-12


def test_bdot_unsaturated_matches_the_continuous_law():
    """Small step, no saturation: m = −(k/|B|) d(b̂)/dt with d(b̂)/dt = −ω × b̂ (exact rigid
    rotation of a constant field); the two-sample difference is the derivative at the
    interval's midpoint, to second order in ω dt."""
    b0 = np.array([20e-6, -10e-6, 25e-6])
    w = np.radians([0.3, -0.2, 0.1])
    dt = 0.1
    b1 = _rotate_field(b0, w, dt)
    k = bdot_gain(0.0011, math.radians(60.0), 1.21)
    m = bdot_dipole(b0, b1, dt, k, 1e6)
    u_mid = (b0 + b1) / np.linalg.norm(b0 + b1)
    expected = -(k / np.linalg.norm(b1)) * (-np.cross(w, u_mid))
    assert np.allclose(m, expected, rtol=1e-5, atol=0)


def test_bdot_gain_is_avanzini_giulietti():
    """k = 2 n (1 + sin ξm) J_min: at ξm = 0 it is 2 n J_min (Avanzini & Giulietti 2012,
    Eq. 30), and it doubles from the equatorial to the polar geomagnetic orbit."""
    n, j = 1.1e-3, 1.21
    assert bdot_gain(n, 0.0, j) == pytest.approx(2 * n * j, rel=1e-15)
    assert bdot_gain(n, math.pi / 2, j) == pytest.approx(2 * bdot_gain(n, 0.0, j), rel=1e-15)


def test_saturation_keeps_direction():
    m = np.array([30.0, -5.0, 12.0])
    s = saturate_per_axis(m, 10.0)
    assert np.max(np.abs(s)) == pytest.approx(10.0)
    assert np.allclose(np.cross(s, m), 0.0, atol=1e-12) and s @ m > 0


@settings(max_examples=300, deadline=None)
@given(vec, vec, st.floats(1e-6, 1e-2), st.sampled_from(["projection", "clip"]))
def test_rod_dipole_never_exceeds_its_limit(u_dir, b_dir, u_mag, method):
    if np.linalg.norm(b_dir) < 1e-3 or np.linalg.norm(u_dir) < 1e-6:
        return
    b = 40e-6 * b_dir / np.linalg.norm(b_dir)
    m = dipole_for_torque(u_mag * u_dir, b, 10.0, method)
    assert np.max(np.abs(m)) <= 10.0 * (1 + 1e-12)
    # a dipole's torque has no component along the field
    assert abs(np.cross(m, b) @ b) <= 1e-12 * np.linalg.norm(m) * (b @ b) + 1e-300


@pytest.mark.parametrize("method", ["projection", "clip"])
def test_rod_torque_equals_the_ideal_torque_when_u_is_perpendicular_to_b(method):
    """u ⊥ B and |B × u| / |B|² within limits: m × B = u exactly (both methods)."""
    rng = np.random.default_rng(5)
    for _ in range(100):
        b = rng.normal(size=3) * 20e-6
        u = np.cross(b, rng.normal(size=3))
        u *= 1e-4 / np.linalg.norm(u)  # 100 µN m: ≤ 10 A m² at |B| ≥ 10 µT
        m = dipole_for_torque(u, b, 10.0, method)
        if np.max(np.abs(np.cross(b, u))) / (b @ b) > 10.0:
            continue
        assert np.allclose(np.cross(m, b), u, rtol=1e-12, atol=1e-18)


def test_rod_torque_is_the_projection_of_u_off_the_field():
    """u with a component along B: the achieved torque is u − (u·b̂) b̂ (least squares)."""
    b = np.array([10e-6, 20e-6, -15e-6])
    u = np.array([3e-5, -1e-5, 2e-5])
    m = dipole_for_torque(u, b, 100.0)
    bh = b / np.linalg.norm(b)
    assert np.allclose(np.cross(m, b), u - (u @ bh) * bh, rtol=1e-12, atol=1e-20)


def test_clip_changes_direction_projection_does_not():
    b = np.array([1e-6, 0.0, 30e-6])  # field near z: large x/y dipoles needed
    u = np.array([2e-3, 1e-3, 0.0])
    m_p = dipole_for_torque(u, b, 10.0, "projection")
    m_c = dipole_for_torque(u, b, 10.0, "clip")
    m_ideal = np.cross(b, u) / (b @ b)
    assert np.allclose(np.cross(m_p, m_ideal), 0.0, atol=1e-9)
    assert np.linalg.norm(np.cross(m_c, m_ideal)) > 1e-3 * np.linalg.norm(m_c) ** 2


KP = np.array([8.3e-5, 8.6e-5, 9.5e-5])
KD = np.array([2.0e-2, 2.1e-2, 1.1e-2])


def test_pd_small_error_is_the_linear_law():
    """A small rotation δθ of the body from the reference: u ≈ −Kp δθ (2 q_e,vec = δθ to
    first order), the linear design of Eqs 21-22."""
    q_ref = q_from_axis_angle(np.array([0.3, 0.5, -0.8]) / np.linalg.norm([0.3, 0.5, -0.8]), 1.0)
    dtheta = np.radians([0.5, -0.3, 0.2])
    q_body = q_mul(q_ref, q_from_rotvec(dtheta))
    u = pd_torque(q_ref, q_body, np.zeros(3), np.zeros(3), KP, KD)
    assert np.allclose(u, -KP * dtheta, rtol=1e-4, atol=0)


def test_pd_is_sign_invariant_and_acts_on_rate_relative_to_the_reference():
    """q and −q are the same attitude; a body aligned with and co-rotating with the
    reference frame gets zero torque (derivative on ω − ω_ref, DESIGN §5)."""
    q_ref = q_from_axis_angle(np.array([0.0, 0.0, 1.0]), 0.4)
    q_body = q_mul(q_ref, q_from_rotvec(np.radians([10.0, -20.0, 5.0])))
    w_body = np.radians([0.1, 0.2, -0.05])
    w_ref_eci = np.radians([0.0, -0.06, 0.0])
    u1 = pd_torque(q_ref, q_body, w_body, w_ref_eci, KP, KD)
    u2 = pd_torque(-q_ref, -q_body, w_body, w_ref_eci, KP, KD)
    assert np.allclose(u1, u2, rtol=1e-14, atol=0)
    w_ref_body = q_rotate(np.array([q_ref[0], *-q_ref[1:]]), w_ref_eci)
    assert np.allclose(pd_torque(q_ref, q_ref, w_ref_body, w_ref_eci, KP, KD), 0.0, atol=1e-20)


def test_momentum_dump_reduces_the_stored_momentum_in_a_constant_field():
    """Cross-product law (e.g. Sidi, Spacecraft Dynamics and Control, 1997, momentum
    dumping): with B constant the rod torque m × B = −k h⊥, so when the wheels absorb it
    dh/dt = −k h⊥: |h| never grows, the component across B decays as (1 − k dt)^n (exp(−k t))
    and the one along B is untouched (the law cannot act on it)."""
    from bench.fsw.fine import momentum_dump_dipole

    rng = np.random.default_rng(8)
    for _ in range(20):
        b = rng.normal(size=3) * 25e-6
        h0 = rng.normal(size=3) * 0.03
        k, dt, h = 2e-3, 1.0, h0.copy()
        norms = [np.linalg.norm(h)]
        for _ in range(2000):
            tau = np.cross(momentum_dump_dipole(h, b, k), b)  # torque on the bus
            h = h + tau * dt  # the wheels take the torque: their momentum follows
            norms.append(np.linalg.norm(h))
        assert np.all(np.diff(norms) <= 1e-15)
        bh = b / np.linalg.norm(b)
        perp0, perp = h0 - (h0 @ bh) * bh, h - (h @ bh) * bh
        assert np.linalg.norm(perp) == pytest.approx(np.linalg.norm(perp0) * (1 - k * dt) ** 2000,
                                                     rel=1e-9)
        assert h @ bh == pytest.approx(h0 @ bh, rel=1e-12)


def test_pointing_gate_hysteresis_and_pointing_phase_states():
    """CoarseAdcs: with `point_sigma_exit_deg` the PD law, once acting, keeps acting while
    the attitude sigma is between the entry (15°) and exit (45°) thresholds, and the held
    torque-bias / dipole-error states are released (sigma from the config) when it starts;
    without the exit threshold the law falls back to B-dot at 15°."""
    import math

    from bench.fsw.coarse import CoarseAdcs, Config
    from bench.fsw.interface import FswContext

    J = np.diag([3.78, 3.80, 1.21])
    R, mu = 6878137.0, 3.986004418e14
    r = np.array([R, 0.0, 0.0])
    v = math.sqrt(mu / R) * np.array([0.0, math.cos(0.9), math.sin(0.9)])
    for exit_deg, keeps in ((45.0, True), (None, False)):
        cfg = Config(initial_mode="COARSE_POINT", point_sigma_exit_deg=exit_deg,
                     torque_bias_sigma_Nm=5e-6, torque_bias_in_pointing_only=True,
                     dipole_error_sigma_Am2=0.15, dipole_error_in_pointing_only=True,
                     filter_torque_noise_point_Nm=5e-6)
        a = CoarseAdcs(cfg, FswContext("2026-03-20T12:00:00Z", 1.0, J))
        a.nav.update(0.0, r, v)  # (taken as ECEF: the geometry does not matter here)
        a._design(r, v, 0.0)
        a.mekf.initialize(np.array([1.0, 0.0, 0.0, 0.0]), np.zeros(3), 0.0)
        a.filter_start_s = 0.0
        a._hold_torque_bias()
        ts_, ds_ = a.mekf.config.torque_slice, a.mekf.config.dipole_slice
        a.mekf.state.P[:3, :3] = np.eye(3) * math.radians(5.0) ** 2
        a._control(1.0)
        assert a.pointing_since_s == 1.0
        assert math.isclose(math.sqrt(a.mekf.state.P[ts_, ts_][0, 0]), 5e-6)
        assert math.isclose(math.sqrt(a.mekf.state.P[ds_, ds_][0, 0]), 0.15)
        a.mekf.state.P[:3, :3] = np.eye(3) * math.radians(25.0) ** 2
        a._control(2.0)
        assert (a.pointing_since_s is not None) == keeps
        if not keeps:  # back to the acquisition set-up: states held again
            assert a.mekf.state.P[ts_, ts_][0, 0] < 1e-20


def test_filter_bank_prunes_unlikely_filters_and_resolves_when_the_rest_agree():
    """CoarseAdcs with 4 lost-in-space hypotheses: the most likely filter is the estimate;
    one more than `hypothesis_prune_nll` less likely is dropped; the bank stays while a
    likely rival disagrees by more than `hypothesis_agree_deg`, and resolves once they agree
    (or the window is over); the PD law waits for the resolution."""
    import math

    from bench.astro.quaternion import q_from_axis_angle
    from bench.fsw.coarse import CoarseAdcs, Config
    from bench.fsw.interface import FswContext

    J = np.diag([3.78, 3.80, 1.21])
    a = CoarseAdcs(Config(initial_mode="COARSE_POINT", lost_in_space_hypotheses=4,
                          hypothesis_prune_nll=50.0, hypothesis_agree_deg=20.0,
                          hypothesis_window_s=3000.0),
                   FswContext("2026-03-20T12:00:00Z", 1.0, J))
    from bench.fsw.coarse import _Clean

    a.prev = _Clean(-1.0, np.array([2e-5, 0.0, 1e-5]))
    a.last = _Clean(0.0, np.array([2e-5, 1e-8, 1e-5]))
    a._start_filters(0.0)
    bank = [a.mekf] + a.rivals
    assert len(bank) == 4 and a.filter_start_s == 0.0
    z = np.array([0.0, 0.0, 1.0])
    for f, nll, angle in zip(bank, (30.0, 10.0, 70.0, 12.0), (0.0, 100.0, 40.0, 130.0),
                             strict=True):
        f.state.neg_log_likelihood = nll
        f.state.q_eci_body = q_from_axis_angle(z, math.radians(angle))
    a._resolve_bank(100.0)
    assert a.mekf is bank[1]  # the most likely
    assert a.rivals == [bank[3], bank[0]]  # bank[2]: 60 above the best, pruned
    assert a._note == ""
    bank[3].state.neg_log_likelihood = 100.0  # now 90 above: pruned; bank[0] 80° off stays
    bank[0].state.q_eci_body = q_from_axis_angle(z, math.radians(20.0))
    a._resolve_bank(200.0)
    assert a.rivals == [bank[0]]
    bank[0].state.q_eci_body = q_from_axis_angle(z, math.radians(85.0))  # 15° from the best
    a._resolve_bank(300.0)
    assert a.rivals == [] and a.mekf is bank[1]
    assert a._take_note() == ("lost-in-space filter bank resolved 300 s after the start: "
                              "the likely filters agree") and a._note == ""
    # the window: a disagreeing likely rival is dropped once it is over
    a._start_filters(1000.0)
    for f in [a.mekf] + a.rivals:
        f.state.neg_log_likelihood = 0.0
    a._resolve_bank(3999.0)
    assert len(a.rivals) == 3
    a._resolve_bank(4000.0)
    assert a.rivals == [] and a._note.endswith("window over")


def test_a_diverged_filter_hands_the_reading_to_the_next_hypothesis():
    """When the bank's estimate diverges, the next hypothesis becomes the estimate and takes
    the same reading (it used to skip it, left behind at its last time); with none left the
    filter restarts."""
    from bench.fsw.coarse import CoarseAdcs, Config, _Clean
    from bench.fsw.interface import FswContext
    from bench.fsw.messages import MagnetometerReading

    a = CoarseAdcs(Config(initial_mode="COARSE_POINT", lost_in_space_hypotheses=4),
                   FswContext("2026-03-20T12:00:00Z", 1.0, np.diag([3.78, 3.80, 1.21])))
    a.nav.update(0.0, np.array([6.9e6, 0.0, 0.0]), np.array([0.0, 7.6e3, 0.0]))
    a.prev = _Clean(-1.0, np.array([2e-5, 0.0, 1e-5]))
    a.last = _Clean(0.0, np.array([2e-5, 1e-8, 1e-5]))
    a._start_filters(0.0)
    bank = [a.mekf] + a.rivals
    bank[0].state.P[:] = np.nan  # diverged
    a._filter(MagnetometerReading(1.0, np.array([2e-5, 2e-8, 1e-5]), True))
    live = [a.mekf] + a.rivals  # the bank re-ranked after the reading
    assert bank[0] not in live and all(f.state.t_s == 1.0 for f in live)
    assert a.mekf.state.nis == a.mekf.state.nis  # updated: a NIS, not the initial NaN
    for f in [a.mekf] + a.rivals:
        f.state.P[:] = np.nan
    a._filter(MagnetometerReading(2.0, np.array([2e-5, 3e-8, 1e-5]), True))
    assert a.mekf.state is None and a.filter_restarts == 1


def test_periodic_lqr_hold_is_entered_and_left_with_hysteresis():
    """CoarseAdcs with `hold_law = "periodic_lqr"`: the PD law acquires; once every estimated
    error is below `hold_enter_deg` (and the relative rate small) the dipole is the periodic
    LQR's −K(t) x plus the residual-dipole cancellation; it stays so up to `hold_exit_deg`
    and hands back to PD above it; both changes are events in the log."""
    import math

    from bench.astro.frames import R_eci_lvlh, w_lvlh_eci_eci_radps
    from bench.astro.quaternion import R_to_q, q_conj
    from bench.fsw.coarse import CoarseAdcs, Config, _Clean
    from bench.fsw.control.pd import attitude_rate_errors
    from bench.fsw.interface import FswContext

    J = np.diag([3.78, 3.80, 1.21])
    R, mu = 6878137.0, 3.986004418e14
    r = np.array([R, 0.0, 0.0])
    v = math.sqrt(mu / R) * np.array([0.0, math.cos(0.9), math.sin(0.9)])
    a = CoarseAdcs(Config(initial_mode="COARSE_POINT", hold_law="periodic_lqr",
                          point_sigma_exit_deg=45.0),
                   FswContext("2026-03-20T12:00:00Z", 1.0, J))
    a.nav.update(0.0, r, v)  # (taken as ECEF: the geometry does not matter here)
    a._design(r, v, 0.0)
    a.last = _Clean(0.0, np.array([2e-5, 0.0, 1e-5]))
    a.filter_start_s = 0.0
    z = np.array([0.0, 0.0, 1.0])

    def fly(t, error_deg):
        ri, vi = a.nav.state_at(t)
        q_ref = R_to_q(R_eci_lvlh(ri, vi))
        q = q_mul(q_ref, q_from_axis_angle(z, math.radians(error_deg)))
        w = q_rotate(q_conj(q), w_lvlh_eci_eci_radps(ri, vi))  # at rest relative to LVLH
        a.mekf.initialize(q, w, t)
        a.mekf.state.P[:3, :3] = np.eye(3) * math.radians(5.0) ** 2
        cmd = a._control(t)
        return cmd, attitude_rate_errors(q_ref, q, w, w_lvlh_eci_eci_radps(ri, vi))

    cmd, _ = fly(1.0, 40.0)
    assert not a.holding and cmd.note == ""  # acquiring with PD
    cmd, (angle, rate) = fly(2.0, 20.0)
    assert a.holding and cmd.note.startswith("periodic-LQR hold entered")
    t0, K = a._hold_gains
    m_ff = -np.asarray(a.c.residual_dipole_Am2) / a._duty()
    np.testing.assert_allclose(cmd.dipole_body_Am2,
                               -K[round((2.0 - t0) / 10.0)] @ np.concatenate((angle, rate)) + m_ff)
    cmd, _ = fly(3.0, 50.0)  # between the thresholds: still holding
    assert a.holding and cmd.note == ""
    cmd, _ = fly(4.0, 70.0)
    assert not a.holding and cmd.note.startswith("periodic-LQR hold left")


def test_attitude_rate_errors_equal_their_numpy_definition_bit_for_bit():
    """The PD law's errors run compiled; against the numpy helpers' expression, the same
    doubles (both signs of q_e,w)."""
    from bench.astro.quaternion import q_conj, q_mul, q_rotate
    from bench.fsw.control.pd import attitude_rate_errors
    rng = np.random.default_rng(14)
    for _ in range(1000):
        q_ref, q = (x / np.linalg.norm(x) for x in rng.normal(size=(2, 4)))
        w, w_ref = rng.normal(size=(2, 3)) * 1e-3
        q_e = q_mul(q_conj(q_ref), q)
        want = (2.0 * np.sign(q_e[0] if q_e[0] != 0 else 1.0) * q_e[1:],
                w - q_rotate(q_conj(q), w_ref))
        for g, x in zip(attitude_rate_errors(q_ref, q, w, w_ref), want, strict=True):
            assert np.array_equal(g, x)


def test_lvlh_errors_kernel_equals_the_python_functions_bit_for_bit():
    """The coarse PD law's inputs in one compiled call (`coarse._lvlh_errors`): the same
    doubles as R_to_q(R_eci_lvlh), w_lvlh_eci_eci_radps, attitude_rate_errors and q_rotate
    on random LEO states and attitudes."""
    from bench.astro.frames import R_eci_lvlh, w_lvlh_eci_eci_radps
    from bench.astro.quaternion import R_to_q, q_conj, q_rotate
    from bench.fsw.coarse import _lvlh_errors
    from bench.fsw.control.pd import attitude_rate_errors
    rng = np.random.default_rng(15)
    for _ in range(1000):
        r = rng.normal(size=3) * 7.0e6
        v = rng.normal(size=3) * 7.5e3
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        w = rng.normal(size=3) * 1e-2
        b = rng.normal(size=3) * 3e-5
        q_ref = R_to_q(R_eci_lvlh(r, v))
        want = (q_ref, *attitude_rate_errors(q_ref, q, w, w_lvlh_eci_eci_radps(r, v)),
                q_rotate(q_conj(q), b))
        for g, x in zip(_lvlh_errors(r, v, q, w, b), want, strict=True):
            assert np.array_equal(g, x)


def test_pointing_dipole_is_the_numpy_laws_bit_for_bit():
    """The pointing laws' dipole in one compiled call (`coarse._pointing_dipole`) against the
    numpy form it replaced in `CoarseAdcs._control`: the periodic-LQR hold, the asymptotic
    LQR and the PD law, the least-squares dipole clipped or scaled (`dipole_for_torque`), the
    torque-bias feed-forward and the residual dipole's cancellation with and without the
    estimated error, saturated or not."""
    from bench.astro.vector import cross3
    from bench.fsw.coarse import _HOLD, _LQR, _PD, _pointing_dipole
    rng = np.random.default_rng(19)
    for i in range(3000):
        law = (_PD, _LQR, _HOLD)[i % 3]
        K = rng.normal(size=(3, 6)) * 10.0 ** rng.uniform(-3, 2)
        kp, kd = rng.uniform(1e-5, 1e-3, size=3), rng.uniform(1e-3, 1e-1, size=3)
        angle, rate = rng.normal(size=3) * 0.3, rng.normal(size=3) * 1e-3
        b = rng.normal(size=3) * 3e-5
        duty, m_max = float(rng.uniform(0.3, 1.0)), float(rng.uniform(1.0, 20.0))
        clip, ff, cancel, cancel_error = (bool(x) for x in rng.integers(0, 2, size=4))
        tb, m_cal, de = rng.normal(size=3) * 1e-6, rng.normal(size=3), rng.normal(size=3) * 0.1
        x = np.concatenate((angle, rate))
        if law == _HOLD:
            m_law = -K @ x
            ideal = cross3(m_law, b) * duty
        else:
            ideal = -K @ x if law == _LQR else -kp * angle - kd * rate
            if ff:
                ideal = ideal - tb
            m_law = dipole_for_torque(ideal, b, m_max, "clip" if clip else "projection")
        m_ff = -(m_cal + de if cancel_error else m_cal) / duty if cancel else np.zeros(3)
        want = (ideal, saturate_per_axis(m_law + m_ff, m_max))
        got = _pointing_dipole(law, K, kp, kd, angle, rate, b, duty, m_max, clip, ff, tb,
                               cancel, m_cal, cancel_error, de)
        for g, w in zip(got, want, strict=True):
            assert g.tobytes() == w.tobytes(), (i, law)


def test_bdot_dipole_is_the_numpy_expression_bit_for_bit():
    """The compiled B-dot law against its numpy form (unit vectors by np.linalg.norm, the
    per-axis saturation), saturated or not, and with a NaN reading."""
    rng = np.random.default_rng(16)
    for _ in range(2000):
        b1, b2 = rng.normal(size=(2, 3)) * 3e-5
        dt, k = float(rng.uniform(0.2, 2.0)), float(10.0 ** rng.uniform(-5, -2))
        u1, n2 = b1 / np.linalg.norm(b1), float(np.linalg.norm(b2))
        want = saturate_per_axis(-(k / n2) * (b2 / n2 - u1) / dt, 0.2)
        assert np.array_equal(bdot_dipole(b1, b2, dt, k, 0.2), want)
    b1, b2 = np.array([1e-5, 1e-5, 0.0]), np.array([np.nan, 1e-5, 0.0])
    n2 = float(np.linalg.norm(b2))
    want = saturate_per_axis(-(1.0 / n2) * (b2 / n2 - b1 / np.linalg.norm(b1)) / 1.0, 0.2)
    assert np.array_equal(bdot_dipole(b1, b2, 1.0, 1.0, 0.2), want, equal_nan=True)


def test_coarse_norm_helpers_are_numpys():
    """`compiled.norm`, `_max_attitude_variance` and `vector.max_abs` give numpy's values (NaN
    propagating)."""
    from bench.astro.compiled import norm as _norm
    from bench.astro.vector import max_abs as _max_abs
    from bench.fsw.coarse import _max_attitude_variance
    rng = np.random.default_rng(18)
    for _ in range(1000):
        v = rng.normal(size=3) * 10.0 ** rng.uniform(-6, 3)
        P = rng.normal(size=(6, 6))
        assert _norm(v) == float(np.linalg.norm(v))
        assert _max_abs(v) == float(np.max(np.abs(v)))
        assert _max_attitude_variance(P) == float(np.max(np.diag(P)[:3]))
    P[1, 1] = v[2] = np.nan
    assert math.isnan(_max_attitude_variance(P)) and math.isnan(_max_abs(v))


def test_saturate_per_axis_is_the_numpy_expression_bit_for_bit():
    """Scalar peak search, numpy's result: m (m_max / max|m_i|) above the limit, a NaN axis
    scaling nothing."""
    rng = np.random.default_rng(17)
    cases = list(rng.normal(size=(2000, 3)) * 10.0 ** rng.uniform(-1, 2, size=(2000, 1)))
    cases += [np.array([np.nan, 50.0, 1.0]), np.array([-30.0, 30.0, 0.0])]
    for m in cases:
        peak = float(np.max(np.abs(m)))
        want = m * (10.0 / peak) if peak > 10.0 else m
        assert saturate_per_axis(m, 10.0).tobytes() == want.tobytes()


def test_compiled_norm_is_numpys():
    """The compiled vector magnitude of the mode logic and the guidance
    (`bench.astro.compiled.norm`) equals `numpy.linalg.norm` bit for bit (both take the dot
    product through BLAS), on 20,000 vectors over twelve decades."""
    from bench.astro.compiled import norm as _norm

    rng = np.random.default_rng(21)
    for i in range(20000):
        v = rng.normal(size=3) * 10.0 ** (i % 12 - 8)
        assert _norm(v) == np.linalg.norm(v)
