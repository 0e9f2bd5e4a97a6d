"""Magnetometer MEKF (bench/fsw/estimation/mag_mekf.py): Jacobians, convergence, consistency.

References nobody here wrote:
- finite differences of the nonlinear measurement and of the RK4 rigid-body propagation
  (the Jacobians H and F, paper Eqs 59, 60, 65 as corrected in DESIGN §5);
- scipy DOP853 on Euler's equations and the quaternion kinematics for the truth;
- a tilted-dipole field B = μ0/4π (3 (m·r̂) r̂ − m)/r³ (Wertz 1978, App. H; m = 8e22 A m²,
  11° from the spin axis, turning with the Earth) computed here, not by the bench;
- chi-square bounds (Bar-Shalom, Li & Kirubarajan 2001, §5.4) for NEES / NIS.
"""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm
from scipy.stats import chi2

from bench.astro.quaternion import (
    error_angles_321,
    q_conj,
    q_from_axis_angle,
    q_from_euler321,
    q_from_rotvec,
    q_mul,
    q_normalize,
    q_rotate,
    q_to_R,
    q_to_rotvec,
)
from bench.fsw.estimation.mag_mekf import (
    MagMekf,
    MagMekfConfig,
    attitude_error_vector,
    discretize,
    environment_torque,
    error_dynamics_matrix,
    linearization_noise,
    measurement_jacobian,
    nees,
    predicted_field_body,
    propagate_rigid_body,
    rate_from_two_field_samples,
    reset_jacobian,
    skew,
)

# --- the truth world of these tests (independent of bench.environment / bench.sim) ---------
MU_EARTH = 3.986004418e14  # m^3/s^2, WGS-84
R_EARTH = 6378137.0  # m
W_EARTH = 7.2921e-5  # rad/s
ALT = 500e3
A_ORBIT = R_EARTH + ALT
N_ORBIT = math.sqrt(MU_EARTH / A_ORBIT**3)  # rad/s
T_ORBIT = 2.0 * math.pi / N_ORBIT  # 5677 s = 94.6 min
INC, RAAN = math.radians(97.4), math.radians(30.0)
DIPOLE_AM2, DIPOLE_TILT, DIPOLE_LON0 = 8e22, math.radians(11.0), math.radians(-72.0)
INERTIA = np.diag([3.78, 3.80, 1.21])  # paper Table XVII
DT_SAMPLE = 10.0
W0_TUMBLE = np.radians([0.05, -0.04, 0.06])  # |ω| = 0.088 deg/s, a slow post-detumble tumble
Q0_TRUE = q_normalize(np.array([0.3, -0.5, 0.2, 0.7]))


def r_eci_m(t):
    """Circular orbit, 500 km, inclination 97.4°, RAAN 30°, argument of latitude n t."""
    u = N_ORBIT * t
    p = np.array([math.cos(RAAN), math.sin(RAAN), 0.0])
    q = np.array([-math.sin(RAAN) * math.cos(INC), math.cos(RAAN) * math.cos(INC), math.sin(INC)])
    return A_ORBIT * (math.cos(u) * p + math.sin(u) * q)


def b_eci_T(t):
    """Tilted dipole (moment towards geographic south, like the Earth's), rotating with Earth."""
    lon = DIPOLE_LON0 + W_EARTH * t
    m = -DIPOLE_AM2 * np.array([math.sin(DIPOLE_TILT) * math.cos(lon),
                                math.sin(DIPOLE_TILT) * math.sin(lon), math.cos(DIPOLE_TILT)])
    r = r_eci_m(t)
    rn = float(np.linalg.norm(r))
    rh = r / rn
    return 1e-7 * (3.0 * (m @ rh) * rh - m) / rn**3


def _rhs(t, x, alpha):
    q, w = x[:4], x[4:]
    qdot = 0.5 * q_mul(q, np.concatenate(([0.0], w)))
    wdot = np.linalg.solve(INERTIA, -np.cross(w, INERTIA @ w)) + alpha
    return np.concatenate((qdot, wdot))


def truth_torque_free(duration_s, q0=Q0_TRUE, w0=W0_TUMBLE):
    """Samples every 10 s of a torque-free tumble, DOP853 (rtol 1e-11)."""
    ts = np.arange(0.0, duration_s + 1e-9, DT_SAMPLE)
    sol = solve_ivp(_rhs, (0.0, ts[-1]), np.concatenate((q0, w0)), method="DOP853",
                    rtol=1e-11, atol=1e-13, t_eval=ts, args=(np.zeros(3),))
    xs = sol.y.T.copy()
    xs[:, :4] /= np.linalg.norm(xs[:, :4], axis=1)[:, None]
    return ts, xs


def truth_random_torque(duration_s, rate_noise, seed, q0=Q0_TRUE, w0=W0_TUMBLE):
    """Tumble driven by a random angular acceleration held over each 10 s sample interval,
    variance rate_noise² / 10 s per axis: the rate random walk the filter's Q describes
    (same rate increment variance q Δt; attitude increment variance q Δt³/4 vs the model's
    q Δt³/3). DOP853 on each interval."""
    rng = np.random.default_rng(seed)
    ts = np.arange(0.0, duration_s + 1e-9, DT_SAMPLE)
    xs = np.empty((len(ts), 7))
    xs[0] = np.concatenate((q0, w0))
    for k in range(len(ts) - 1):
        alpha = rng.normal(0.0, rate_noise / math.sqrt(DT_SAMPLE), 3)
        sol = solve_ivp(_rhs, (ts[k], ts[k + 1]), xs[k], method="DOP853", rtol=1e-10,
                        atol=1e-12, args=(alpha,))
        xs[k + 1] = sol.y[:, -1]
        xs[k + 1, :4] /= np.linalg.norm(xs[k + 1, :4])
    return ts, xs


def run_filter(config, ts, xs, q_init, w_init, sigma_T=0.0, seed=0):
    """Feed the filter one magnetometer sample every 10 s; return per-sample diagnostics."""
    rng = np.random.default_rng(seed)
    f = MagMekf(config, INERTIA)
    f.initialize(q_init, w_init, ts[0])
    err_deg, nees_k, nis_k, resets = [], [], [], []
    for k, t in enumerate(ts):
        f.propagate(t)
        b_model = b_eci_T(t)  # the onboard model = the truth field here
        b_meas = q_rotate(q_conj(xs[k, :4]), b_model)
        if sigma_T > 0.0:
            b_meas = b_meas + rng.normal(0.0, sigma_T, 3)
        f.update_mag(t, b_meas, b_model)
        err_deg.append(np.degrees(error_angles_321(f.state.q_eci_body, xs[k, :4])))
        nees_k.append(nees(f.state, xs[k, :4], xs[k, 4:]))
        nis_k.append(f.state.nis)
        resets.append(f.state.n_covariance_resets)
    return np.array(err_deg), np.array(nees_k), np.array(nis_k), np.array(resets)


def random_unit(rng):
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)


# --- (a) measurement Jacobian ----------------------------------------------------------------

@pytest.mark.parametrize("seed", range(5))
def test_measurement_jacobian_matches_finite_differences_through_the_reset(seed):
    """H = [[b̂×], 0] on δθ, and +2[b̂×] on the vector part of δq (DESIGN §5), where the
    measurement is b(δθ) = R(q̂ ⊗ δq(δθ))ᵀ b_eci: the multiplicative reset the filter uses.
    Central differences, step 1e-6 rad; truncation ~1e-12 relative."""
    rng = np.random.default_rng(seed)
    q_hat = q_normalize(rng.normal(size=4))
    b_eci = 3e-5 * random_unit(rng)
    b_hat = predicted_field_body(q_hat, b_eci)
    assert np.allclose(b_hat, q_to_R(q_hat).T @ b_eci, rtol=0, atol=1e-18)
    H = measurement_jacobian(b_hat)
    assert np.all(H[:, 3:] == 0.0)

    def h_theta(dtheta):
        return predicted_field_body(q_mul(q_hat, q_from_rotvec(dtheta)), b_eci)

    def h_dqv(v):  # Eq. 58 as corrected: δq4 = sqrt(1 − |δq_v|²)
        return predicted_field_body(
            q_mul(q_hat, np.concatenate(([math.sqrt(1.0 - v @ v)], v))), b_eci)

    eps = 1e-6
    H_fd = np.column_stack([(h_theta(eps * e) - h_theta(-eps * e)) / (2 * eps) for e in np.eye(3)])
    H_dqv = np.column_stack([(h_dqv(eps * e) - h_dqv(-eps * e)) / (2 * eps) for e in np.eye(3)])
    scale = np.linalg.norm(b_eci)
    assert np.max(np.abs(H_fd - H[:, :3])) < 1e-8 * scale
    assert np.max(np.abs(H_dqv - 2.0 * skew(b_hat))) < 1e-8 * scale
    # the wrong sign (−[b̂×]) or the paper's printed symmetric Eq. 65 would be off by O(|b|)
    assert np.max(np.abs(H_fd + H[:, :3])) > 0.5 * scale

    # unit-vector measurement (normalize_field): the Jacobian of b/|b| is [u×], u = b̂/|b̂|
    u = b_hat / np.linalg.norm(b_hat)

    def h_unit(dtheta):
        b = h_theta(dtheta)
        return b / np.linalg.norm(b)

    U_fd = np.column_stack([(h_unit(eps * e) - h_unit(-eps * e)) / (2 * eps) for e in np.eye(3)])
    assert np.max(np.abs(U_fd - measurement_jacobian(u)[:, :3])) < 1e-8


@pytest.mark.parametrize("normalize", [False, True])
def test_one_update_removes_a_small_attitude_error_across_the_field(normalize):
    """End to end through update_mag: a 0.1° error perpendicular to the field is removed
    by a noise-free update with a large prior (a sign error in H would double it)."""
    rng = np.random.default_rng(3)
    q_hat = q_normalize(rng.normal(size=4))
    b_eci = np.array([1.5e-5, -2.0e-5, 2.5e-5])
    b_hat = predicted_field_body(q_hat, b_eci)
    dtheta_true = np.radians(0.1) * np.cross(b_hat, random_unit(rng))
    dtheta_true *= np.radians(0.1) / np.linalg.norm(dtheta_true)
    q_true = q_mul(q_hat, q_from_rotvec(dtheta_true))
    f = MagMekf(MagMekfConfig(normalize_field=normalize, linearization_noise=False), INERTIA)
    f.initialize(q_hat, np.zeros(3), 0.0, P=np.diag([0.1**2] * 3 + [1e-8] * 3))
    nu = f.update_mag(0.0, predicted_field_body(q_true, b_eci), b_eci)
    assert np.linalg.norm(nu) > 0.0
    residual = attitude_error_vector(f.state.q_eci_body, q_true)
    assert np.linalg.norm(residual) < 0.01 * np.linalg.norm(dtheta_true)


def test_an_estimate_taken_before_a_reading_keeps_its_values():
    """The compiled readings write the state into its own arrays (MagMekfState): an estimate
    message taken before a reading (the loop keeps one per record) must not change with it,
    while the state itself moves; the same for the innovation a reading returns."""
    from bench.astro.time import Epoch
    from bench.fsw.estimation.message import estimate_message
    from bench.fsw.navigation.gps_nav import GpsNavConfig, GpsNavigator

    rng = np.random.default_rng(5)
    f = MagMekf(MagMekfConfig(), INERTIA)
    f.initialize(q_normalize(rng.normal(size=4)), np.array([1e-3, -2e-3, 5e-4]), 0.0)
    nav = GpsNavigator(GpsNavConfig(), Epoch.from_iso("2026-03-21T12:00:00"))
    b_eci = np.array([1.5e-5, -2.0e-5, 2.5e-5])
    est = estimate_message(f.state, nav, 0.0)
    q0, w0 = est.q_eci_body.copy(), est.w_body_radps.copy()
    q_state = f.state.q_eci_body
    nus = []
    for t in (1.0, 2.0):
        b_meas = q_rotate(q_from_rotvec(rng.normal(scale=0.05, size=3)),
                          predicted_field_body(f.state.q_eci_body, b_eci))
        nus.append(f.update_mag_at(t, b_meas, b_eci))
    assert f.state.q_eci_body is q_state and not np.array_equal(q_state, q0)  # in place
    assert np.array_equal(est.q_eci_body, q0) and np.array_equal(est.w_body_radps, w0)
    assert not np.array_equal(nus[0], nus[1]) and nus[0] is not f.state.innovation


def test_reset_jacobian_matches_the_quaternion_composition():
    """After q̂⁺ = q̂ ⊗ δq(a) the error log(δq(a)⁻¹ ⊗ δq(b)) is (I − ½[a×])(b − a) to second
    order (BCH); the bare b − a leaves the ½ a × b term."""
    rng = np.random.default_rng(11)
    for _ in range(20):
        a = 0.02 * random_unit(rng)
        b = a + 0.02 * random_unit(rng)
        exact = q_to_rotvec(q_mul(q_conj(q_from_rotvec(a)), q_from_rotvec(b)))
        with_g = reset_jacobian(a)[:3, :3] @ (b - a)
        assert np.linalg.norm(exact - with_g) < 2e-6
        assert np.linalg.norm(exact - (b - a)) > 10.0 * np.linalg.norm(exact - with_g)


# --- (b) error dynamics ----------------------------------------------------------------------

INERTIA_FULL = np.array([[3.78, 0.02, -0.01], [0.02, 3.80, 0.03], [-0.01, 0.03, 1.21]])
W_TEST = np.array([0.05, -0.03, 0.04])  # rad/s, large enough for the coupling terms to show
H_WHEELS = np.array([0.02, -0.01, 0.03])  # N m s
TAU = np.array([1e-4, 0.0, -2e-4])  # N m


def numerical_transition(q0, w0, dt, inertia, h, tau, eps=1e-6):
    """Φ by central differences of the nonlinear RK4 propagation of [q, ω], with the error
    state defined as the filter does: q = q̂ ⊗ δq(δθ), ω = ω̂ + δω."""
    q_nom, w_nom = propagate_rigid_body(q0, w0, dt, inertia, tau, h, max_substep_s=0.01)

    def error_after(dx):
        q, w = propagate_rigid_body(q_mul(q0, q_from_rotvec(dx[:3])), w0 + dx[3:], dt,
                                    inertia, tau, h, max_substep_s=0.01)
        return np.concatenate((attitude_error_vector(q_nom, q), w - w_nom))

    cols = [(error_after(eps * e) - error_after(-eps * e)) / (2 * eps) for e in np.eye(6)]
    return np.column_stack(cols)


def test_error_dynamics_matrix_matches_finite_differences_of_the_propagation():
    """expm(F dt) over a short step equals Φ from finite differences of the propagated
    state (gyrostat, full inertia tensor, wheel momentum and torque on). With F at the
    step's mean rate the remainder is the third-order (Magnus) term of F's own variation:
    ~1.6e-4 dt³ here, while a wrong entry of F would show up as O(|δF| dt) ~ 1e-3."""
    q0 = q_normalize(np.array([0.9, 0.1, -0.3, 0.2]))
    mismatch = []
    for dt in (0.2, 0.1):
        phi_fd = numerical_transition(q0, W_TEST, dt, INERTIA_FULL, H_WHEELS, TAU)
        _, w_end = propagate_rigid_body(q0, W_TEST, dt, INERTIA_FULL, TAU, H_WHEELS)
        F = error_dynamics_matrix(0.5 * (W_TEST + w_end), INERTIA_FULL, H_WHEELS)
        mismatch.append(np.max(np.abs(expm(F * dt) - phi_fd)))
    assert mismatch[1] < 3e-7
    assert 6.0 < mismatch[0] / mismatch[1] < 10.0  # third order in dt
    # and as a derivative: (Φ − I)/dt → F (first order in dt)
    dt_small = 1e-3
    phi_small = numerical_transition(q0, W_TEST, dt_small, INERTIA_FULL, H_WHEELS, TAU)
    F0 = error_dynamics_matrix(W_TEST, INERTIA_FULL, H_WHEELS)
    assert np.max(np.abs((phi_small - np.eye(6)) / dt_small - F0)) < 1e-3 * np.max(np.abs(F0))


def test_error_dynamics_entries_are_eq_60_corrected():
    """Diagonal J, no wheels: the rate block is Euler's equations linearised; the (4,6)
    entry divides by J1 (printed J2) and the attitude block is −[ω×] and I (DESIGN §5)."""
    J1, J2, J3 = 3.78, 3.80, 1.21
    w1, w2, w3 = W_TEST
    F = error_dynamics_matrix(W_TEST, np.diag([J1, J2, J3]))
    assert np.allclose(F[:3, :3], -skew(W_TEST), rtol=0, atol=1e-15)
    assert np.array_equal(F[:3, 3:], np.eye(3))
    assert np.array_equal(F[3:, :3], np.zeros((3, 3)))
    expected = np.array([[0.0, (J2 - J3) / J1 * w3, (J2 - J3) / J1 * w2],
                         [(J3 - J1) / J2 * w3, 0.0, (J3 - J1) / J2 * w1],
                         [(J1 - J2) / J3 * w2, (J1 - J2) / J3 * w1, 0.0]])
    assert np.allclose(F[3:, 3:], expected, rtol=0, atol=1e-15)


def test_filter_covariance_propagation_matches_the_finite_difference_transition():
    """MagMekf.propagate over 5 s in 1 s sub-steps, no process noise: P1 = Φ P0 Φᵀ with Φ
    from finite differences of the propagation, and the estimate itself is the RK4 state."""
    q0 = q_normalize(np.array([0.9, 0.1, -0.3, 0.2]))
    P0 = np.diag([1e-4, 2e-4, 3e-4, 1e-6, 2e-6, 3e-6])
    f = MagMekf(MagMekfConfig(rate_noise_radps2_rtHz=0.0, attitude_noise_rad_rts=0.0),
                INERTIA_FULL)
    f.initialize(q0, W_TEST, 0.0, P=P0)
    f.propagate(5.0, torque_body_Nm=TAU, h_wheels_body_Nms=H_WHEELS)
    phi_fd = numerical_transition(q0, W_TEST, 5.0, INERTIA_FULL, H_WHEELS, TAU)
    P_fd = phi_fd @ P0 @ phi_fd.T
    assert np.max(np.abs(f.state.P - P_fd)) < 1e-4 * np.max(np.abs(P_fd))
    q_ref, w_ref = propagate_rigid_body(q0, W_TEST, 5.0, INERTIA_FULL, TAU, H_WHEELS, 0.01)
    # RK4 with 1 s against 0.01 s sub-steps
    assert np.linalg.norm(attitude_error_vector(f.state.q_eci_body, q_ref)) < 1e-7
    assert np.linalg.norm(f.state.w_body_radps - w_ref) < 1e-9


def test_discretization_matches_van_loan_with_scipy_expm():
    """`discretize` (Taylor series of Φ and of the Lyapunov equation, scaling and squaring)
    against Van Loan's block exponential (Van Loan 1978) taken with scipy's Padé expm
    (Al-Mohy & Higham 2009): the 6-state filter at tumbling rates (10 deg/s) and the 12-state
    fine filter (torque-bias and dipole-error columns), sub-steps 0.1-10 s (no squaring to
    several), and a random F of 1-norm ~8."""
    rng = np.random.default_rng(3)
    cases = []
    for dt in (0.1, 1.0, 10.0):
        F = error_dynamics_matrix(np.radians([10.0, -7.0, 4.0]), INERTIA_FULL, H_WHEELS)
        cases.append((F, np.diag([1e-12] * 3 + [1e-10] * 3), dt))
        F12 = error_dynamics_matrix(np.radians([0.06, -0.05, 0.02]), INERTIA_FULL, H_WHEELS,
                                    b_body_T=np.array([2e-5, -1e-5, 3e-5]),
                                    m_res_body_Am2=np.array([0.5, 0.5, 0.5]), n_state=12,
                                    torque_slice=slice(6, 9), dipole_slice=slice(9, 12),
                                    torque_bias_scale=1.1)
        cases.append((F12, np.diag([0.0] * 3 + [1e-12] * 3 + [1e-16] * 3 + [0.0] * 3), dt))
    cases.append((rng.normal(size=(6, 6)) * 1.5, np.diag(rng.uniform(0.1, 1.0, 6)), 1.0))
    for F, Qc, dt in cases:
        n = F.shape[0]
        M = np.zeros((2 * n, 2 * n))
        M[:n, :n], M[:n, n:], M[n:, n:] = -F, Qc, F.T
        E = expm(M * dt)
        Phi_ref = E[n:, n:].T
        Qd_ref = Phi_ref @ E[:n, n:]
        Phi, Qd = discretize(F, Qc, dt)
        assert np.max(np.abs(Phi - Phi_ref)) < 1e-12 * np.max(np.abs(Phi_ref))
        assert np.max(np.abs(Qd - 0.5 * (Qd_ref + Qd_ref.T))) < 1e-11 * np.max(np.abs(Qd_ref))


def test_van_loan_noise_matches_the_closed_form_double_integrator():
    """ω = 0, h = 0: F = [[0, I], [0, 0]] and Qd has the closed form of a double integrator
    (Bar-Shalom et al. 2001, Eq. 6.2.3-7, plus the attitude white noise)."""
    qa, qw, dt = 1e-12, 1e-10, 7.0
    F = error_dynamics_matrix(np.zeros(3), INERTIA)
    Phi, Qd = discretize(F, np.diag([qa] * 3 + [qw] * 3), dt)
    I3 = np.eye(3)
    expected = np.block([[(qa * dt + qw * dt**3 / 3) * I3, qw * dt**2 / 2 * I3],
                         [qw * dt**2 / 2 * I3, qw * dt * I3]])
    assert np.allclose(Phi, np.block([[I3, dt * I3], [0 * I3, I3]]), rtol=0, atol=1e-14)
    assert np.allclose(Qd, expected, rtol=1e-10, atol=0)


# --- (c) convergence on noise-free data ------------------------------------------------------

@pytest.mark.parametrize("axis", [[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [0.3, -0.8, 0.5]])
def test_converges_from_90_deg_and_zero_rate_within_one_orbit(axis):
    """Noise-free magnetometer, onboard field = truth field, slow torque-free tumble
    (0.088 deg/s) in a 500 km orbit; start 90° off about `axis` with ω̂ = 0 and the default
    (lost-in-space) P0. Per-axis 3-2-1 errors ≤ 5° from one orbit (94.6 min) on."""
    ts, xs = truth_torque_free(1.05 * T_ORBIT)
    q_init = q_mul(Q0_TRUE, q_from_axis_angle(np.array(axis), math.pi / 2))
    assert abs(math.degrees(np.linalg.norm(attitude_error_vector(q_init, Q0_TRUE))) - 90) < 1e-9
    err, _, _, _ = run_filter(MagMekfConfig(), ts, xs, q_init, np.zeros(3))
    worst = np.abs(err).max(axis=1)
    after = ts >= T_ORBIT
    above = np.nonzero(worst > 5.0)[0]
    converged_min = ts[above[-1] + 1] / 60.0 if len(above) else 0.0
    print(f"90° about {axis}: within 5° per axis from {converged_min:.1f} min on; "
          f"max after one orbit {worst[after].max():.3f}°")
    assert worst[after].max() <= 5.0


# --- (d) consistency with noise --------------------------------------------------------------

SIGMA_MAG = 100e-9


@pytest.fixture(scope="module")
def noisy_truth():
    """Three orbits with the unmodelled random acceleration the default Q describes."""
    return truth_random_torque(3.0 * T_ORBIT, MagMekfConfig().rate_noise_radps2_rtHz, seed=1)


def _consistency_run(truth, normalize):
    ts, xs = truth
    q_init = q_mul(Q0_TRUE, q_from_euler321(math.radians(30), math.radians(-20),
                                            math.radians(40)))
    cfg = MagMekfConfig(mag_noise_T=SIGMA_MAG, normalize_field=normalize)
    err, nees_k, nis_k, resets = run_filter(cfg, ts, xs, q_init, np.zeros(3),
                                            sigma_T=SIGMA_MAG, seed=101)
    window = ts >= T_ORBIT  # second and third orbit
    return err[window], nees_k[window], nis_k[window], resets


def test_filter_is_consistent_with_noise_nees_and_nis(noisy_truth):
    """100 nT white noise, default tuning, truth driven by the process noise the filter
    assumes, 30/−20/40° initial error, ω̂ = 0. Over orbits 2 and 3 (N = 1136 samples):

    - NIS: innovations of a consistent filter are white, so the time average of N samples
      of a χ²₃ variable must lie in the two-sided 95 % band χ²₃ₙ(0.025, 0.975)/N
      (Bar-Shalom et al. §5.4.2), here [2.86, 3.14];
    - NEES: successive errors are correlated over the filter's memory (~minutes), so the
      χ²₆ₙ band for independent samples ([5.80, 6.20]) is too narrow; the test asks for a
      time-averaged NEES in [4, 8] around the 6 expected for 6 degrees of freedom.
    """
    err, nees_k, nis_k, resets = _consistency_run(noisy_truth, normalize=False)
    n = len(nis_k)
    lo, hi = chi2.ppf([0.025, 0.975], 3 * n) / n
    rms = np.sqrt(np.mean(err**2, axis=0))
    print(f"N={n}: mean NEES {nees_k.mean():.2f}, mean NIS {nis_k.mean():.3f} "
          f"(band [{lo:.3f}, {hi:.3f}]); RMS error per axis {np.round(rms, 2)} deg, "
          f"max {np.round(np.abs(err).max(axis=0), 1)} deg")
    assert lo <= nis_k.mean() <= hi
    assert 4.0 <= nees_k.mean() <= 8.0
    assert resets[-1] == resets[len(resets) - n]  # the divergence guard never fired
    assert np.abs(err).max() < 20.0  # ADC-3.2: 20 deg per axis


def test_normalized_field_measurement_has_two_effective_dof(noisy_truth):
    """The unit-vector measurement: the along-field innovation is second order, so the NIS
    averages to ~2 (2-dof 95 % band), and the NEES is the same as with the full vector."""
    _, nees_k, nis_k, _ = _consistency_run(noisy_truth, normalize=True)
    n = len(nis_k)
    lo, hi = chi2.ppf([0.025, 0.975], 2 * n) / n
    print(f"normalized: mean NEES {nees_k.mean():.2f}, mean NIS {nis_k.mean():.3f}")
    assert lo <= nis_k.mean() <= hi
    assert 4.0 <= nees_k.mean() <= 8.0


# --- (e) rate initialisation (Eq. 68 corrected) ----------------------------------------------

def _perp(w, b):
    bh = b / np.linalg.norm(b)
    return w - (w @ bh) * bh


def test_rate_from_two_samples_in_a_pure_rotation_with_a_constant_field():
    """Constant inertial field, constant body rate: ω⊥ to 1e-3 relative at dt = 10 s and
    second-order convergence in dt; the paper's printed sign returns −ω⊥."""
    w = np.radians([0.08, -0.05, 0.06])  # rad/s
    b_eci = np.array([1.2e-5, -2.5e-5, 3.1e-5])
    q0 = q_normalize(np.array([0.5, 0.1, -0.7, 0.3]))

    def b_body(t):  # ω constant in body axes: q(t) = q0 ⊗ exp(ω t)
        return predicted_field_body(q_mul(q0, q_from_rotvec(w * t)), b_eci)

    errors = []
    for dt in (10.0, 200.0, 100.0):
        b1, b2 = b_body(0.0), b_body(dt)
        expected = _perp(w, 0.5 * (b1 + b2))
        got = rate_from_two_field_samples(b1, b2, dt)
        errors.append(np.linalg.norm(got - expected) / np.linalg.norm(expected))
        assert abs(got @ (b1 + b2)) < 1e-12 * np.linalg.norm(got) * np.linalg.norm(b1 + b2)
    print(f"relative error at dt = 10, 200, 100 s: {errors}")
    assert errors[0] < 1e-3
    assert 3.5 < errors[1] / errors[2] < 4.5  # second order
    b1, b2 = b_body(0.0), b_body(10.0)
    printed = np.cross(b1, (b2 - b1) / 10.0) / (b1 @ b1)  # Eq. 68 as printed (B2 − B1)
    # first order (forward difference at B1): −ω⊥ to 1e-2, not +ω⊥
    assert np.linalg.norm(printed + _perp(w, b1)) < 1e-2 * np.linalg.norm(_perp(w, b1))


def test_rate_from_two_samples_is_its_numpy_expression_bit_for_bit():
    """The compiled core (`mekf_kernels.two_sample_rate`) against the numpy expression it
    replaced, with and without the model's field rate; a zero mean field still raises."""
    from bench.astro.vector import cross3
    rng = np.random.default_rng(19)
    for _ in range(2000):
        b1, b2, bm = rng.normal(size=(3, 3)) * 3e-5
        dt = float(rng.uniform(0.1, 10.0))
        b_mid = 0.5 * (b1 + b2)
        for model in (None, bm):
            bdot = (b2 - b1) / dt if model is None else (b2 - b1) / dt - model
            want = -cross3(b_mid, bdot) / float(b_mid @ b_mid)
            assert np.array_equal(rate_from_two_field_samples(b1, b2, dt, model), want)
    with pytest.raises(ValueError, match="average to zero"):
        rate_from_two_field_samples(np.ones(3), -np.ones(3), 1.0)


def test_rate_from_two_samples_needs_the_model_field_rate_along_the_orbit():
    """The field along the orbit turns at ~2n: without subtracting the model's rate of
    change the rate is biased by that much; with it, ω⊥ is recovered to 1e-3."""
    w = np.radians([0.03, 0.05, -0.04])  # rad/s, post-detumble
    q0 = q_normalize(np.array([0.2, 0.4, -0.1, 0.9]))

    def q_at(t):
        return q_mul(q0, q_from_rotvec(w * t))

    dt = 10.0
    biases = []
    for t1 in np.linspace(0.0, T_ORBIT, 7)[:-1]:
        t2, tm = t1 + dt, t1 + 0.5 * dt
        b1 = predicted_field_body(q_at(t1), b_eci_T(t1))
        b2 = predicted_field_body(q_at(t2), b_eci_T(t2))
        # what the caller passes: R(q̂)ᵀ (b_eci(t2) − b_eci(t1)) / dt at the mid time
        bdot_model = predicted_field_body(q_at(tm), (b_eci_T(t2) - b_eci_T(t1)) / dt)
        expected = _perp(w, 0.5 * (b1 + b2))
        got = rate_from_two_field_samples(b1, b2, dt, bdot_model)
        assert np.linalg.norm(got - expected) < 1e-3 * np.linalg.norm(expected)
        biased = rate_from_two_field_samples(b1, b2, dt)
        bias = np.linalg.norm(biased - expected)
        # the bias is the field direction's own inertial rotation rate |b̂ × ḃ|/|b|
        bm = b_eci_T(tm)
        turn = np.linalg.norm(np.cross(bm, (b_eci_T(t2) - b_eci_T(t1)) / dt)) / (bm @ bm)
        assert bias == pytest.approx(turn, rel=0.02)
        biases.append(bias)
    mean_bias_dps = math.degrees(float(np.mean(biases)))
    print(f"bias without the model-rate term: mean {mean_bias_dps:.3f} deg/s "
          f"(2n = {math.degrees(2 * N_ORBIT):.3f} deg/s), |ω⊥| ~ "
          f"{math.degrees(np.linalg.norm(w)):.3f} deg/s")
    assert 1.0 * N_ORBIT < np.mean(biases) < 3.0 * N_ORBIT


# --- interface ---------------------------------------------------------------------------------

def test_config_and_call_order_are_checked():
    with pytest.raises(ValueError, match="mag_noise_T"):
        MagMekfConfig(mag_noise_T=0.0)
    with pytest.raises(ValueError, match="rate_noise_radps2_rtHz"):
        MagMekfConfig(rate_noise_radps2_rtHz=-1.0)
    f = MagMekf(MagMekfConfig(), INERTIA)
    with pytest.raises(RuntimeError, match="initialize"):
        f.propagate(1.0)
    f.initialize(np.array([1.0, 0.0, 0.0, 0.0]), np.zeros(3), 0.0)
    with pytest.raises(ValueError, match="propagate"):
        f.update_mag(10.0, np.array([2e-5, 0.0, 0.0]), np.array([2e-5, 0.0, 0.0]))
    f.propagate(10.0)
    with pytest.raises(ValueError, match="backwards"):
        f.propagate(5.0)


# --- (d) modelled environment torques and the torque-bias states ----------------------------

def test_environment_torque_jacobians_match_finite_differences():
    """∂τ/∂δθ of gravity gradient + a known residual dipole (the F block of
    `error_dynamics_matrix`) against central differences of `environment_torque` under
    q = q̂ ⊗ δq(δθ); the torques themselves against their closed forms (Eq. 5, m × b); the
    torque-bias block is J⁻¹ and the dipole-error block −J⁻¹[b×]."""
    rng = np.random.default_rng(11)
    q0 = q_normalize(rng.normal(size=4))
    r_eci = A_ORBIT * random_unit(rng)
    b_eci = 40e-6 * random_unit(rng)
    m_res = np.array([2.0, -1.0, 3.0])
    qc = q_conj(q0)
    r_b, b_b = q_rotate(qc, r_eci), q_rotate(qc, b_eci)
    tau = environment_torque(q0, INERTIA_FULL, r_eci, b_eci, m_res)
    gg = 3 * MU_EARTH / A_ORBIT**3 * np.cross(r_b / A_ORBIT, INERTIA_FULL @ (r_b / A_ORBIT))
    assert np.allclose(tau, gg + np.cross(m_res, b_b), rtol=1e-12, atol=0)
    eps = 1e-6
    d_theta = np.column_stack([
        (environment_torque(q_mul(q0, q_from_rotvec(eps * e)), INERTIA_FULL, r_eci, b_eci, m_res)
         - environment_torque(q_mul(q0, q_from_rotvec(-eps * e)), INERTIA_FULL, r_eci, b_eci,
                              m_res)) / (2 * eps) for e in np.eye(3)])
    F = error_dynamics_matrix(W_TEST, INERTIA_FULL, H_WHEELS, r_body_m=r_b, b_body_T=b_b,
                              m_res_body_Am2=m_res, n_state=12, torque_slice=slice(6, 9),
                              dipole_slice=slice(9, 12))
    Jinv = np.linalg.inv(INERTIA_FULL)
    assert np.allclose(F[3:6, 0:3], Jinv @ d_theta, rtol=1e-6, atol=1e-14)
    assert np.allclose(F[3:6, 6:9], Jinv, rtol=1e-15, atol=0)
    assert np.allclose(F[3:6, 9:12], -Jinv @ skew(b_b), rtol=1e-15, atol=0)  # ∂(m × b)/∂m
    assert np.array_equal(F[6:12], np.zeros((6, 12)))
    assert np.allclose(F[:6, :6], error_dynamics_matrix(W_TEST, INERTIA_FULL, H_WHEELS)
                       + np.block([[np.zeros((3, 6))], [Jinv @ d_theta, np.zeros((3, 3))]]),
                       rtol=1e-6, atol=1e-14)


def _tumble_truth(rhs):
    """Three orbits of the slow truth tumble from (Q0_TRUE, W0_TUMBLE), DOP853, sampled every
    DT_SAMPLE; quaternions renormalised."""
    ts = np.arange(0.0, 3.0 * T_ORBIT, DT_SAMPLE)
    sol = solve_ivp(rhs, (0.0, ts[-1]), np.concatenate((Q0_TRUE, W0_TUMBLE)), method="DOP853",
                    rtol=1e-11, atol=1e-13, t_eval=ts)
    xs = sol.y.T.copy()
    xs[:, :4] /= np.linalg.norm(xs[:, :4], axis=1)[:, None]
    return ts, xs


def _worst_over_orbits_2_3(f, ts, xs, offset_T=0.0):
    """Fly filter `f` from a 30° start on noise-free magnetometer samples of the truth `xs`
    (plus a constant body offset): its largest per-axis error over orbits 2-3, deg."""
    f.initialize(q_mul(Q0_TRUE, q_from_axis_angle(np.array([0.6, 0.0, 0.8]), math.radians(30))),
                 W0_TUMBLE, 0.0)
    errs = []
    for k, t in enumerate(ts):
        f.propagate(t)
        b_model = b_eci_T(t)
        f.update_mag(t, q_rotate(q_conj(xs[k, :4]), b_model) + offset_T, b_model)
        if t >= T_ORBIT:
            errs.append(np.abs(np.degrees(error_angles_321(f.state.q_eci_body, xs[k, :4]))))
    return float(np.max(errs))


def test_torque_bias_states_absorb_an_unmodelled_constant_torque():
    """Truth: a slow tumble under a constant body torque of 20 µN m class (the order of the
    aerodynamic torque plus a residual-dipole calibration error), DOP853. A filter without
    the torque-bias states against one with them, 30° start, noise-free magnetometer every
    10 s. Noise-free data and a model that now matches the truth: the 9-state filter's
    error must vanish (≤ 0.05° per axis over orbits 2-3; measured 0.001°) and its bias
    must end within 1 µN m per axis, while the 6-state filter carries a visible error
    (> 0.5°; measured 1.5°)."""
    tau_true = np.array([12e-6, -8e-6, 15e-6])

    def rhs(t, x):
        q, w = x[:4], x[4:]
        qdot = 0.5 * q_mul(q, np.concatenate(([0.0], w)))
        wdot = np.linalg.solve(INERTIA, tau_true - np.cross(w, INERTIA @ w))
        return np.concatenate((qdot, wdot))

    ts, xs = _tumble_truth(rhs)
    worst = {}
    for n_state, sigma in ((6, 0.0), (9, 3e-5)):
        f = MagMekf(MagMekfConfig(torque_bias_sigma_Nm=sigma,
                                  initial_attitude_sigma_rad=math.radians(45)), INERTIA)
        worst[n_state] = _worst_over_orbits_2_3(f, ts, xs)
        if n_state == 9:
            assert np.max(np.abs(f.state.torque_bias_Nm - tau_true)) < 1e-6, f.state.torque_bias_Nm
    print(f"max per-axis error over orbits 2-3: 6 states {worst[6]:.2f}°, 9 states "
          f"{worst[9]:.3f}°")
    assert worst[9] < 0.05
    assert worst[6] > 0.5


# --- (e) attitude (star-tracker) measurements ------------------------------------------------

def test_attitude_update_converges_and_is_consistent():
    """Star-tracker-like measurements of the truth tumble (DOP853, torque-free; the filter
    told so: process noise ~0), 5 Hz with
    15"/15"/70" white noise about the body axes: from a 2° start with zero rate the error
    falls below 0.01° per axis, and the time-averaged attitude NEES (3 DOF) over the last
    2,000 updates lies in [2, 4] around the 3 of a consistent filter (errors correlated over
    the filter memory, cf. the magnetometer consistency test)."""
    arcsec = math.pi / (180 * 3600)
    sig = np.array([15.0, 15.0, 70.0]) * arcsec
    R = np.diag(sig**2)
    rng = np.random.default_rng(21)
    dt = 0.2
    ts = np.arange(0.0, 1200.0, dt)
    sol = solve_ivp(_rhs, (0.0, ts[-1]), np.concatenate((Q0_TRUE, W0_TUMBLE)), method="DOP853",
                    rtol=1e-11, atol=1e-13, t_eval=ts, args=(np.zeros(3),))
    xs = sol.y.T
    f = MagMekf(MagMekfConfig(initial_attitude_sigma_rad=math.radians(2.0),
                              initial_rate_sigma_radps=math.radians(0.1),
                              rate_noise_radps2_rtHz=1e-9, attitude_noise_rad_rts=1e-9),
                 INERTIA)
    q_init = q_mul(xs[0, :4], q_from_rotvec(np.radians([1.5, -1.0, 0.8])))
    f.initialize(q_init, np.zeros(3), 0.0)
    nees_k, err = [], []
    for k, t in enumerate(ts):
        q_true = xs[k, :4] / np.linalg.norm(xs[k, :4])
        f.propagate(t)
        f.update_attitude(t, q_mul(q_true, q_from_rotvec(rng.normal(0.0, sig))), R)
        e = attitude_error_vector(f.state.q_eci_body, q_true)
        nees_k.append(float(e @ np.linalg.solve(f.state.P[:3, :3], e)))
        err.append(np.abs(np.degrees(e)))
    err = np.array(err)
    assert err[-1000:].max() < 0.01
    assert 2.0 <= np.mean(nees_k[-2000:]) <= 4.0
    assert f.state.n_rejected == 0


# --- (f) magnetometer-bias states and run-time changes ------------------------------------------

def test_mag_bias_states_absorb_a_constant_sensor_offset():
    """Truth: torque-free slow tumble (DOP853), magnetometer noise-free but offset by a
    constant 400/-300/250 nT in body axes. The 9-state filter (magnetometer bias) must
    recover the offset within 20 nT per axis and hold the attitude to 0.1° over orbits 2-3,
    while the 6-state filter carries a visible error (> 0.3°)."""
    bias = np.array([400e-9, -300e-9, 250e-9])
    ts, xs = _tumble_truth(lambda t, x: _rhs(t, x, np.zeros(3)))
    worst = {}
    for n_state, sigma in ((6, 0.0), (9, 1e-6)):
        cfg = MagMekfConfig(mag_bias_sigma_T=sigma, initial_attitude_sigma_rad=math.radians(45))
        assert cfg.n_state == n_state
        f = MagMekf(cfg, INERTIA)
        worst[n_state] = _worst_over_orbits_2_3(f, ts, xs, offset_T=bias)
        if n_state == 9:
            assert np.max(np.abs(f.state.mag_bias_T - bias)) < 20e-9, f.state.mag_bias_T
    print(f"max per-axis error over orbits 2-3: 6 states {worst[6]:.2f}°, 9 states "
          f"{worst[9]:.3f}°")
    assert worst[9] < 0.1
    assert worst[6] > 0.3


def test_block_reset_and_noise_changes():
    """reset_block decorrelates one state group and sets its sigma/value; the rate and
    block noise setters change the propagated covariance growth."""
    cfg = MagMekfConfig(torque_bias_sigma_Nm=1e-5, dipole_error_sigma_Am2=0.1,
                        mag_bias_sigma_T=1e-6)
    assert (cfg.torque_slice, cfg.dipole_slice, cfg.mag_bias_slice) == \
        (slice(6, 9), slice(9, 12), slice(12, 15))
    f = MagMekf(cfg, INERTIA)
    f.initialize(np.array([1.0, 0, 0, 0]), np.zeros(3), 0.0)
    f.propagate(100.0)
    f.update_mag(100.0, np.array([2e-5, 1e-6, 1e-5]), np.array([2e-5, 0.0, 1e-5]))
    ts_ = cfg.torque_slice
    f.reset_block(ts_, 2e-6, np.array([1e-6, 0.0, 0.0]))
    P = f.state.P
    assert np.allclose(P[ts_, ts_], np.eye(3) * 4e-12)
    assert not np.any(P[ts_, :6]) and not np.any(P[:6, ts_])
    assert f.state.torque_bias_Nm[0] == 1e-6
    growth = []
    for noise in (1e-5, 1e-6):
        f.set_rate_noise(noise)
        before = np.trace(f.state.P[3:6, 3:6])
        f.reset_block(ts_, 1e-12)
        f.set_block_noise(ts_, 0.0)
        f.propagate(f.state.t_s + 10.0)
        growth.append(np.trace(f.state.P[3:6, 3:6]) - before)
    assert growth[1] < 0.05 * growth[0]
    with pytest.raises(ValueError):
        MagMekfConfig(mag_bias_sigma_T=1e-6, normalize_field=True)


def test_linearization_noise_is_the_covariance_of_the_second_order_term():
    """Sampled: the quadratic term of R(δq)ᵀ b̂ = b̂ + b̂ × δθ + ½ δθ × (δθ × b̂) + ... for
    δθ ~ N(0, P) has the covariance the function gives (Isserlis' theorem for Gaussian fourth
    moments: Cov(δθᵀ M_i δθ, δθᵀ M_j δθ) = 2 tr(M_i P M_j P)). And the compiled form
    equals the per-component form of the definition in numpy bit for bit."""
    rng = np.random.default_rng(7)
    b = np.array([2.1e-5, -0.7e-5, 3.3e-5])
    L = rng.normal(size=(3, 3)) * 0.2
    P = L @ L.T + 0.01 * np.eye(3)
    d = rng.multivariate_normal(np.zeros(3), P, size=400_000)
    quad = 0.5 * np.cross(d, np.cross(d, b))
    sampled = np.cov(quad.T)
    got = linearization_noise(b, P)
    assert np.allclose(got, sampled, rtol=0.02, atol=0.02 * np.abs(sampled).max())
    for _ in range(200):
        b = rng.normal(size=3) * 1e-5
        L = rng.normal(size=(3, 3)) * rng.uniform(1e-3, 1.0)
        P = L @ L.T
        A = []
        for i in range(3):
            e = np.zeros(3)
            e[i] = 1.0
            A.append((0.25 * (np.outer(b, e) + np.outer(e, b)) - 0.5 * b[i] * np.eye(3)) @ P)
        ref = np.array([[2.0 * float(np.sum(A[i] * A[j].T)) for j in range(3)]
                        for i in range(3)])
        assert np.array_equal(linearization_noise(b, P), ref)


def test_an_unscored_update_is_the_same_update():
    """`update_mag(..., score=False)` (a filter with no rivals left) gives the same estimate,
    covariance and NIS as a scored one and leaves the likelihood where it was."""
    rng = np.random.default_rng(23)
    cfg = MagMekfConfig()
    a, b = MagMekf(cfg, np.diag([1.0, 2.0, 3.0])), MagMekf(cfg, np.diag([1.0, 2.0, 3.0]))
    for f in (a, b):
        f.initialize(np.array([0.6, 0.0, 0.8, 0.0]), np.array([1e-3, 0.0, -2e-3]), 0.0)
    for k in range(1, 20):
        b_model, b_meas = rng.normal(size=(2, 3)) * 3e-5
        for f in (a, b):
            f.propagate(float(k))
        nll_b = b.state.neg_log_likelihood
        a.update_mag(float(k), b_meas, b_model)
        b.update_mag(float(k), b_meas, b_model, score=False)
        for x, y in ((a.state.q_eci_body, b.state.q_eci_body), (a.state.P, b.state.P),
                     (a.state.w_body_radps, b.state.w_body_radps)):
            assert np.array_equal(x, y)
        assert a.state.nis == b.state.nis and b.state.neg_log_likelihood == nll_b
    assert a.state.neg_log_likelihood != 0.0
