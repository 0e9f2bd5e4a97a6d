"""PD gain design (bench.fsw.control.gains), checked from outside its own formulas.

References, none of them the module's gain formulas:
- the linearised equations of motion about LVLH in the textbook form (Wie, Space Vehicle
  Dynamics and Control, 2nd ed., §7.2; Hughes, Spacecraft Attitude Dynamics, §9.3):
      Ix φ'' + 4n²(Iy-Iz)φ - n(Ix-Iy+Iz)ψ' = Tx
      Iy θ'' + 3n²(Ix-Iz)θ                 = Ty
      Iz ψ'' + n²(Iy-Ix)ψ + n(Ix-Iy+Iz)φ'  = Tz
  written out again below (``textbook_A``), itself checked against a central-difference
  linearisation of the nonlinear Euler + gravity-gradient + 3-2-1 kinematics;
- damping ratios from the eigenvalues of that matrix, ζ = -Re(s)/|s|;
- the steady state from solving A x = -B T_d;
- scipy.signal.cont2discrete for the zero-order hold.
"""

import argparse
import json
import math

import numpy as np
import pytest
import scipy.signal

from bench.fsw.control.gains import (
    DAMPING_SQRT2_2,
    PdGains,
    closed_loop_eigen,
    design_pd_gains,
    linear_model,
    mean_motion_radps,
    sampled_data_analysis,
)
from bench.fsw.control.gains_cli import add_gains_parser

J_PAPER = np.array([3.78, 3.80, 1.21])  # Table XVII, kg m^2
N_500 = math.sqrt(3.986004418e14 / (6378137.0 + 500e3) ** 3)  # Eq 14, rad/s
TD_TABLE_IX = (0.4304 + 0.4374 + 50.0077 + 15.8053) * 1e-6  # N m
E_40 = math.radians(40.0)
ZETA = math.sqrt(2.0) / 2.0


# -- the test's own model ------------------------------------------------------------------

def textbook_A(J, n):
    """Open-loop A of the textbook equations above, state [φ, θ, ψ, φ', θ', ψ']."""
    Ix, Iy, Iz = J
    h = n * (Ix - Iy + Iz)
    A = np.zeros((6, 6))
    A[0:3, 3:6] = np.eye(3)
    A[3, 0] = -4 * n**2 * (Iy - Iz) / Ix
    A[3, 5] = +h / Ix
    A[4, 1] = -3 * n**2 * (Ix - Iz) / Iy
    A[5, 2] = -n**2 * (Iy - Ix) / Iz
    A[5, 3] = -h / Iz
    return A


def textbook_B(J):
    return np.vstack([np.zeros((3, 3)), np.diag(1.0 / np.asarray(J))])


def textbook_closed(J, n, g: PdGains):
    K = np.hstack([np.diag(g.kp_Nm_per_rad), np.diag(g.kd_Nms_per_rad)])
    return textbook_A(J, n) - textbook_B(J) @ K


def dampings(A):
    s = np.linalg.eigvals(A)
    return s, -s.real / np.abs(s)


def _R1(x):
    c, s = math.cos(x), math.sin(x)
    return np.array([[1, 0, 0], [0, c, s], [0, -s, c]])


def _R2(x):
    c, s = math.cos(x), math.sin(x)
    return np.array([[c, 0, -s], [0, 1, 0], [s, 0, c]])


def _R3(x):
    c, s = math.cos(x), math.sin(x)
    return np.array([[c, s, 0], [-s, c, 0], [0, 0, 1]])


def nonlinear_f(y, J, n):
    """Full nonlinear dynamics, state [φ, θ, ψ, ω] with ω the inertial body rate:
    R_body_lvlh = R1(φ)R2(θ)R3(ψ); LVLH turns at [0, -n, 0]; Euler's equations with the
    gravity-gradient torque 3n² a3 × J a3 (a3 the local vertical in body axes)."""
    phi, th, psi = y[:3]
    w = y[3:]
    R = _R1(phi) @ _R2(th) @ _R3(psi)
    w_rel = w - R @ np.array([0.0, -n, 0.0])
    M = np.column_stack([[1.0, 0.0, 0.0], _R1(phi) @ [0.0, 1.0, 0.0],
                         _R1(phi) @ _R2(th) @ [0.0, 0.0, 1.0]])  # ω_rel = M [φ', θ', ψ']
    rates = np.linalg.solve(M, w_rel)
    Jm = np.diag(J)
    a3 = R @ np.array([0.0, 0.0, 1.0])
    wdot = np.linalg.solve(Jm, -np.cross(w, Jm @ w) + 3 * n**2 * np.cross(a3, Jm @ a3))
    return np.concatenate([rates, wdot])


def test_textbook_form_is_the_linearised_nonlinear_dynamics():
    """The textbook form (and the module's linear_model) equal a numerical Jacobian of the
    nonlinear equations, after the change of variables ω = rates + N·angles,
    N = [[0,0,-n],[0,0,0],[n,0,0]] (ω ≈ [φ' - nψ, θ' - n, ψ' + nφ])."""
    for J in (J_PAPER, np.array([2.0, 3.0, 2.5]), np.array([5.0, 2.0, 4.0])):
        n = N_500
        y0 = np.array([0.0, 0.0, 0.0, 0.0, -n, 0.0])
        h = 1e-5
        Jac = np.zeros((6, 6))
        for k in range(6):
            dy = np.zeros(6)
            dy[k] = h
            Jac[:, k] = (nonlinear_f(y0 + dy, J, n) - nonlinear_f(y0 - dy, J, n)) / (2 * h)
        N = np.array([[0, 0, -n], [0, 0, 0], [n, 0, 0]])
        T = np.block([[np.eye(3), np.zeros((3, 3))], [N, np.eye(3)]])  # x_ω = T x_rates
        A_rates = np.linalg.solve(T, Jac @ T)
        np.testing.assert_allclose(A_rates, textbook_A(J, n), rtol=0, atol=1e-12)
        A_mod, B_mod = linear_model(J, n)
        np.testing.assert_allclose(A_mod, textbook_A(J, n), rtol=0, atol=1e-15)
        np.testing.assert_allclose(B_mod, textbook_B(J), rtol=0, atol=0)


# -- damping and steady-state error ----------------------------------------------------------

CASES = [
    # (inertia, n, T_d, allowed error, gravity-gradient credit)
    (J_PAPER, N_500, TD_TABLE_IX, E_40, True),  # the CLI defaults
    (J_PAPER, N_500, 50.0077e-6, E_40, True),  # Table X's magnetic-only disturbance
    (J_PAPER, N_500, TD_TABLE_IX, math.radians(3.0), True),  # fine law, ADC-4
    (J_PAPER, mean_motion_radps(300e3), [20e-6, 60e-6, 10e-6],
     np.radians([10.0, 20.0, 5.0]), True),
    (J_PAPER, N_500, TD_TABLE_IX, E_40, False),
    (np.array([1.0, 2.0, 3.0]), N_500, 1e-5, math.radians(1.0), True),  # unstable GG pitch
    (np.array([10.0, 8.0, 4.0]), mean_motion_radps(800e3), 1e-4, math.radians(5.0), False),
]


@pytest.mark.parametrize("J,n,Td,e,credit", CASES)
def test_every_closed_loop_mode_has_damping_sqrt2_over_2(J, n, Td, e, credit):
    g = design_pd_gains(J, n, Td, e, gravity_gradient_credit=credit)
    s, zeta = dampings(textbook_closed(J, n, g))
    assert np.all(s.real < 0)
    np.testing.assert_allclose(zeta, ZETA, rtol=0, atol=1e-6)
    # the module's own eigen listing agrees with the textbook matrix
    mine = np.array([m.eigenvalue for m in closed_loop_eigen(J, n, g)])
    np.testing.assert_allclose(np.sort_complex(mine), np.sort_complex(s), rtol=1e-9, atol=0)


def test_other_damping_ratios():
    for xi in (0.3, 0.5, 0.9):
        g = design_pd_gains(J_PAPER, N_500, TD_TABLE_IX, E_40, damping=xi)
        _, zeta = dampings(textbook_closed(J_PAPER, N_500, g))
        np.testing.assert_allclose(zeta, xi, rtol=0, atol=1e-6)
    for bad in (0.0, 1.0, 1.5, -0.1):
        with pytest.raises(ValueError, match="damping"):
            design_pd_gains(J_PAPER, N_500, TD_TABLE_IX, E_40, damping=bad)


@pytest.mark.parametrize("J,n,Td,e,credit", CASES)
def test_steady_state_error_to_the_design_disturbance(J, n, Td, e, credit):
    """Solve A_cl x = -B T_d in the test. With the gravity-gradient credit (the paper) the
    error equals the allowed error; without it, it is within the allowed error."""
    g = design_pd_gains(J, n, Td, e, gravity_gradient_credit=credit)
    A = textbook_closed(J, n, g)
    B = textbook_B(J)
    Td3, e3 = np.broadcast_to(Td, (3,)), np.broadcast_to(e, (3,))
    for sign in (+1.0, -1.0):
        x = np.linalg.solve(A, -B @ (sign * Td3))  # all three axes at once
        np.testing.assert_allclose(x[3:], 0.0, atol=1e-18)
        if credit and np.all(g.kp_Nm_per_rad > 0):
            np.testing.assert_allclose(np.abs(x[:3]), e3, rtol=1e-9)
        else:
            assert np.all(np.abs(x[:3]) <= e3 * (1 + 1e-9))
        for i in range(3):  # one axis at a time: no cross-axis steady error
            T = np.zeros(3)
            T[i] = sign * Td3[i]
            xi = np.linalg.solve(A, -B @ T)
            assert abs(xi[i]) <= e3[i] * (1 + 1e-9)
            np.testing.assert_allclose(np.delete(xi[:3], i), 0.0, atol=1e-15)


def test_kp_is_clipped_when_gravity_gradient_alone_meets_the_requirement():
    """Roll stiffness a = 4n²(J2-J3) = 1.27e-5 N m/rad; T_d/e = 1e-6 asks for less."""
    g = design_pd_gains(J_PAPER, N_500, 1e-6, 1.0)
    assert g.kp_Nm_per_rad[0] == 0.0 and g.kp_Nm_per_rad[1] == 0.0
    x = np.linalg.solve(textbook_closed(J_PAPER, N_500, g), -textbook_B(J_PAPER) @ np.full(3, 1e-6))
    assert np.all(np.abs(x[:3]) <= 1.0)
    _, zeta = dampings(textbook_closed(J_PAPER, N_500, g))
    np.testing.assert_allclose(zeta, ZETA, atol=1e-6)


def test_no_gravity_gradient_credit_gives_kp_at_least_td_over_e():
    g = design_pd_gains(np.array([1.0, 2.0, 3.0]), N_500, 1e-5, 0.01,
                        gravity_gradient_credit=False)
    assert np.all(g.kp_Nm_per_rad >= 1e-5 / 0.01)


# -- the paper's printed formulas -----------------------------------------------------------

def _paper_roll_yaw_kd(J, n, kp1, kp3, xi, eq33_norm):
    """The paper's Eqs 31-35 as printed, with the Eq 33 normalisation a parameter."""
    J1, J2, J3 = J
    a, b, c = 4 * n**2 * (J2 - J3), -n * (J1 - J2 + J3), n**2 * (J2 - J1)
    u = math.sqrt((kp1 * c + kp1 * kp3 + a * c + a * kp3) / eq33_norm)  # Eq 33
    v = J1 * c + J1 * kp3 + a * J3 + kp1 * J3 + b**2  # Eq 34
    w = (-u * J3 + c + kp3) / (u * J1 - kp1 - a)  # Eq 35
    kd1 = math.sqrt((8 * u * J1**2 * J3**2 * xi**2 + 4 * v * xi**2 * J1 * J3
                     - 16 * xi**4 * u * J1**2 * J3**2)
                    / (J3**2 + J1**2 * w**2 + 2 * J3 * J1 * w - 4 * w * xi**2 * J1 * J3))
    return kd1, w * kd1, w  # Eqs 31, 32


@pytest.mark.parametrize("Td,e", [(TD_TABLE_IX, E_40), (50.0077e-6, E_40),
                                  (TD_TABLE_IX, math.radians(3.0))])
def test_printed_eq33_normalisation_J1J2_makes_roll_yaw_unstable(Td, e):
    J1, J2, J3 = J_PAPER
    g = design_pd_gains(J_PAPER, N_500, Td, e)
    kp1, kp2, kp3 = g.kp_Nm_per_rad
    kd1, kd3, _ = _paper_roll_yaw_kd(J_PAPER, N_500, kp1, kp3, ZETA, J1 * J2)  # as printed
    printed = PdGains([kp1, kp2, kp3], [kd1, g.kd_Nms_per_rad[1], kd3])
    assert kd3 < 0.0
    s, _ = dampings(textbook_closed(J_PAPER, N_500, printed))
    assert s.real.max() > 0.0  # unstable
    # the corrected normalisation J1·J3 reproduces the module's gains
    kd1c, kd3c, _ = _paper_roll_yaw_kd(J_PAPER, N_500, kp1, kp3, ZETA, J1 * J3)
    np.testing.assert_allclose([kd1c, kd3c], g.kd_Nms_per_rad[[0, 2]], rtol=1e-9)


def test_eq35_zero_over_zero_when_the_natural_frequencies_coincide():
    """J1 = J3 with equal T_d/e: (a+kp1)/J1 = (c+kp3)/J3, and the printed Eq 35 is 0/0.
    The gains stay finite and the modes keep ζ = √2/2; with n = 0 (no gravity gradient or
    coupling) the two roll/yaw modes are exactly ω_n1 = ω_n2."""
    J = np.array([2.0, 3.0, 2.0])
    for n in (N_500, 0.0):
        g = design_pd_gains(J, n, 1e-4, math.radians(5.0))
        assert np.all(np.isfinite(g.kd_Nms_per_rad)) and np.all(g.kd_Nms_per_rad > 0)
        s, zeta = dampings(textbook_closed(J, n, g))
        np.testing.assert_allclose(zeta, ZETA, atol=1e-6)
        assert s.real.max() < 0
    # printed Eq 35 here: numerator and denominator both vanish (to rounding)
    n = N_500
    J1, J2, J3 = J
    a, c = 4 * n**2 * (J2 - J3), n**2 * (J2 - J1)
    kp1, _, kp3 = design_pd_gains(J, n, 1e-4, math.radians(5.0)).kp_Nm_per_rad
    u = math.sqrt((a + kp1) * (c + kp3) / (J1 * J3))  # Eq 33 (corrected)
    num, den = -u * J3 + c + kp3, u * J1 - kp1 - a  # Eq 35
    assert abs(num) <= 1e-15 * (c + kp3) and abs(den) <= 1e-15 * (a + kp1)
    # n = 0: the four roll/yaw eigenvalues share ω_n1 = ω_n2 = sqrt((T_d/e)/J1)
    wn = [m.natural_frequency_radps
          for m in closed_loop_eigen(J, 0.0, design_pd_gains(J, 0.0, 1e-4, 0.1))]
    assert sum(abs(w - math.sqrt(1e-3 / J1)) < 1e-12 for w in wn) == 4


def test_eq35_limit_is_continuous_and_matches_the_printed_form_elsewhere():
    """Table XVII inertia: Ω1 = Ω3 when T_d/ψ_ss / J3 = T_d/φ_ss / J1. Approach it."""
    J1, J2, J3 = J_PAPER
    a, c = 4 * N_500**2 * (J2 - J3), N_500**2 * (J2 - J1)
    phi = math.radians(10.0)
    k1 = 1e-4 / phi  # roll stiffness a + kp1
    exact = None
    for rel in (1e-2, 1e-4, 1e-7, 0.0):
        k3 = k1 * J3 / J1 * (1 + rel)  # yaw stiffness c + kp3
        psi = 1e-4 / k3
        g = design_pd_gains(J_PAPER, N_500, 1e-4, [phi, 0.1, psi])
        _, zeta = dampings(textbook_closed(J_PAPER, N_500, g))
        np.testing.assert_allclose(zeta, ZETA, atol=1e-6)
        if rel >= 1e-4:  # printed Eq 35 well conditioned: same w
            kd1, kd3, w = _paper_roll_yaw_kd(J_PAPER, N_500, k1 - a, k3 - c, ZETA, J1 * J3)
            np.testing.assert_allclose([kd1, kd3], g.kd_Nms_per_rad[[0, 2]], rtol=1e-6)
        if rel == 0.0:
            exact = g
    near = design_pd_gains(J_PAPER, N_500, 1e-4, [phi, 0.1, 1e-4 / (k1 * J3 / J1 * (1 + 1e-9))])
    np.testing.assert_allclose(near.kd_Nms_per_rad, exact.kd_Nms_per_rad, rtol=1e-6)


# -- sampled data ---------------------------------------------------------------------------

def _default_gains():
    return design_pd_gains(J_PAPER, N_500, TD_TABLE_IX, E_40)


def _test_discrete_loop(g, T, scale=None):
    """The test's own ZOH + one-period-delay loop: [x; u] -> [Φx + Γu; -K x]."""
    scale = np.ones(3) if scale is None else scale
    A, B = textbook_A(J_PAPER, N_500), textbook_B(J_PAPER)
    Phi, Gam, *_ = scipy.signal.cont2discrete((A, B, np.eye(6), np.zeros((6, 3))), T,
                                              method="zoh")
    K = np.diag(scale) @ np.hstack([np.diag(g.kp_Nm_per_rad), np.diag(g.kd_Nms_per_rad)])
    return np.block([[Phi, Gam], [-K, np.zeros((3, 3))]])


@pytest.mark.parametrize("T,rtol", [(1e-2, 2e-2), (1e-3, 2e-3)])
def test_sampled_poles_approach_the_continuous_poles_as_the_period_shrinks(T, rtol):
    g = _default_gains()
    s_c = np.linalg.eigvals(textbook_closed(J_PAPER, N_500, g))
    r = sampled_data_analysis(J_PAPER, N_500, g, T, delay_periods=1)
    assert r.a_closed.shape == (9, 9) and r.stable
    np.testing.assert_allclose(r.a_closed, _test_discrete_loop(g, T), rtol=0, atol=1e-12)
    slow = sorted([p for p in r.poles if abs(p.z) > 0.5], key=lambda p: (abs(p.s), p.s.imag))
    assert len(slow) == 6
    s_c = sorted(s_c, key=lambda s: (abs(s), s.imag))
    for p, s in zip(slow, s_c, strict=True):
        assert abs(p.z - np.exp(s * T)) <= rtol * abs(s) * T
        assert abs(p.s - s) <= rtol * abs(s)
        assert abs(p.damping_ratio - ZETA) <= rtol
    fast = [p for p in r.poles if abs(p.z) <= 0.5]  # the delay states, near z = 0
    assert len(fast) == 3 and max(abs(p.z) for p in fast) < 1e-2


def test_margins_positive_at_the_default_period_and_consistent():
    g = _default_gains()
    r = sampled_data_analysis(J_PAPER, N_500, g, 1.0)
    assert r.stable
    for i, m in enumerate(r.margins):
        assert m.gain_margin_dB > 6.0
        assert 45.0 < m.phase_margin_deg < 90.0
        assert m.delay_margin_s > 10.0
        assert m.lower_gain_margin_dB == -math.inf
        # independent check of the gain margin: raise axis i's gain by it in the test's
        # own loop and a pole reaches the unit circle
        k = 10 ** (m.gain_margin_dB / 20)
        for f, edge in ((1 - 1e-4, "inside"), (1 + 1e-4, "outside")):
            scale = np.ones(3)
            scale[i] = k * f
            rho = np.abs(np.linalg.eigvals(_test_discrete_loop(g, 1.0, scale))).max()
            assert (rho < 1.0) if edge == "inside" else (rho > 1.0)
    # every extra period of computation delay costs one period of delay margin
    r0 = sampled_data_analysis(J_PAPER, N_500, g, 1.0, delay_periods=0)
    r2 = sampled_data_analysis(J_PAPER, N_500, g, 1.0, delay_periods=2)
    for m0, m1, m2 in zip(r0.margins, r.margins, r2.margins, strict=True):
        assert m0.delay_margin_s - m1.delay_margin_s == pytest.approx(1.0, abs=0.02)
        assert m1.delay_margin_s - m2.delay_margin_s == pytest.approx(1.0, abs=0.02)


def test_sampled_data_bad_input():
    g = _default_gains()
    with pytest.raises(ValueError):
        sampled_data_analysis(J_PAPER, N_500, g, 0.0)
    with pytest.raises(ValueError):
        sampled_data_analysis(J_PAPER, N_500, g, 1.0, delay_periods=-1)


def test_design_bad_input():
    with pytest.raises(ValueError):
        design_pd_gains([1.0, 2.0], N_500, 1e-5, 0.1)
    with pytest.raises(ValueError):
        design_pd_gains(J_PAPER, N_500, 0.0, 0.1)
    with pytest.raises(ValueError):
        design_pd_gains(J_PAPER, N_500, 1e-5, -0.1)
    with pytest.raises(ValueError, match="products of inertia"):
        design_pd_gains([[3.78, 0.2, 0], [0.2, 3.8, 0], [0, 0, 1.21]], N_500, 1e-5, 0.1)
    g3 = design_pd_gains(np.diag(J_PAPER), N_500, TD_TABLE_IX, E_40)
    np.testing.assert_array_equal(g3.kd_Nms_per_rad, _default_gains().kd_Nms_per_rad)


# -- CLI ------------------------------------------------------------------------------------

def _cli(argv):
    p = argparse.ArgumentParser(prog="bench")
    add_gains_parser(p.add_subparsers(dest="command", required=True))
    args = p.parse_args(["gains", *argv])
    return args.func(args)


def test_cli_prints_the_tables_and_returns_0(capsys):
    assert _cli([]) == 0
    out = capsys.readouterr().out
    for text in ("roll", "pitch", "yaw", "kp [N m/rad]", "zeta", "0.707107", "GM [dB]",
                 "PM [deg]", "500.0 km", "66.6808", "stable"):
        assert text in out, text


def test_cli_json_matches_the_library(capsys):
    assert _cli(["--json", "--period-s", "2", "--altitude-km", "600"]) == 0
    r = json.loads(capsys.readouterr().out)
    n = mean_motion_radps(600e3)
    g = design_pd_gains(J_PAPER, n, TD_TABLE_IX, E_40)
    np.testing.assert_allclose([a["kp_Nm_per_rad"] for a in r["axes"]], g.kp_Nm_per_rad)
    np.testing.assert_allclose([a["kd_Nms_per_rad"] for a in r["axes"]], g.kd_Nms_per_rad)
    np.testing.assert_allclose([a["steady_state_error_deg"] for a in r["axes"]], 40.0)
    np.testing.assert_allclose([m["damping_ratio"] for m in r["continuous"]], ZETA, atol=1e-9)
    assert r["sampled"]["stable"] and len(r["sampled"]["margins"]) == 3
    assert r["inputs"]["control_period_s"] == 2.0


def test_cli_period_min_gives_the_same_as_the_equivalent_altitude(capsys):
    assert _cli(["--json", "--period-min", "94.61630047543099"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["inputs"]["altitude_km"] == pytest.approx(500.0, abs=1e-6)
    assert r["inputs"]["mean_motion_radps"] == pytest.approx(N_500, rel=1e-12)


@pytest.mark.parametrize("argv", [
    ["--inertia", "1,2"], ["--inertia", "a,b,c"], ["--inertia", "1,1,5"],
    ["--altitude-km", "x"], ["--altitude-km", "-7000"], ["--period-min", "0"],
    ["--disturbance-uNm", "-1"], ["--disturbance-uNm", "1,2"],
    ["--allowed-error-deg", "0"], ["--allowed-error-deg", "95"], ["--period-s", "0"],
    ["--period-s", "nan"], ["--delay-periods", "1.5"], ["--damping", "1"],
])
def test_cli_bad_input_returns_2_with_one_line(capsys, argv):
    assert _cli(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ")


def test_default_damping_constant():
    assert DAMPING_SQRT2_2 == ZETA
