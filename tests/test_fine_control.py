"""The fine ADCS's compiled control law (`fine.wheel_and_rod_law`) against the chain of
Python functions it replaced in `FineAdcs.control`, bit for bit.

Reference: the quaternion PD law (`pd.pd_torque`, tested against the paper's Eqs 61-63 in
tests/test_coarse_control.py), the dump law's numpy expression (`fine.momentum_dump_dipole`
up to commit 06a61b7), `bdot.saturate_per_axis` and `numpy.clip`, composed as
`FineAdcs.control` composed them up to that commit.
"""

import numpy as np
import pytest

from bench.astro.quaternion import q_conj, q_rotate
from bench.astro.vector import cross3
from bench.fsw.control.bdot import saturate_per_axis
from bench.fsw.control.pd import pd_torque
from bench.fsw.fine import _unit_difference, momentum_dump_dipole, wheel_and_rod_law


def reference_law(q_cmd, q, w, w_cmd, wdot_cmd, kp, kd, J, h_w, b_eci, dumping, gain, duty,
                  m_res, m_max, tau_max):
    ideal = pd_torque(q_cmd, q, w, w_cmd, kp, kd) + J @ q_rotate(q_conj(q), wdot_cmd)
    u = ideal + cross3(w, J @ w + h_w)
    b_body = q_rotate(q_conj(q), b_eci)
    m_ff = -m_res / duty
    m_dump = gain * cross3(h_w, b_body) / float(b_body @ b_body) / duty if dumping \
        else np.zeros(3)
    dipole = saturate_per_axis(m_dump + m_ff, m_max)
    tau_rods = cross3(dipole, b_body) * duty
    tau_mag = tau_rods + cross3(m_res, b_body)
    return ideal, np.clip(tau_mag - u, -tau_max, tau_max), dipole, tau_rods


def unit(rng, n):
    x = rng.normal(size=n)
    return x / np.linalg.norm(x)


@pytest.mark.parametrize("dumping", [False, True])
def test_compiled_control_law_is_the_python_chain(dumping):
    """2,000 random states, commands and fields, from within the wheels' limit to saturated
    (wheel torque up to 10 mN m asked of 3 mN m wheels, dipoles beyond 10 A m²)."""
    rng = np.random.default_rng(7 + dumping)
    J = np.diag([4.0, 5.0, 3.0]) + 0.05 * np.ones((3, 3))
    kp, kd = np.array([2e-3, 2.5e-3, 1.5e-3]), np.array([0.04, 0.05, 0.03])
    for _ in range(1000):
        args = (unit(rng, 4), unit(rng, 4), rng.normal(size=3) * 1e-2,
                rng.normal(size=3) * 1e-3, rng.normal(size=3) * 1e-4, kp, kd, J,
                rng.normal(size=3) * 0.05, rng.normal(size=3) * 3e-5, dumping, 5e-3, 0.6,
                rng.normal(size=3) * 0.5, 10.0, 3e-3)
        for got, want in zip(wheel_and_rod_law(*args), reference_law(*args), strict=True):
            assert np.array_equal(got, want)
        h_w, b = args[8], rng.normal(size=3) * 3e-5
        assert np.array_equal(momentum_dump_dipole(h_w, b, 5e-3),
                              5e-3 * cross3(h_w, b) / float(b @ b))


def test_unit_difference_is_numpys():
    """The guidance geometry's Sun direction (`fine._unit_difference`) against
    ``d / numpy.linalg.norm(d)``, bit for bit: 20,000 Sun and orbit positions."""
    rng = np.random.default_rng(9)
    for _ in range(20000):
        sun, r = rng.normal(size=3) * 1.5e11, rng.normal(size=3) * 7e6
        d = sun - r
        assert np.array_equal(_unit_difference(sun, r), d / np.linalg.norm(d))


def test_interpolation_rows_are_the_per_reading_interpolation():
    """`fine._between_rows` (a cycle's readings at once, from the grid points they lie
    between) against the per-reading arithmetic of `FineAdcs._position_and_field` (up to
    commit 20aa428): `_between` and (1 − w) s0 + w s1, or the start values themselves at
    w < 1e-9; bit for bit."""
    from bench.fsw.fine import _between, _between_rows

    rng = np.random.default_rng(4)
    w = np.array([0.0, 1e-12, 0.2, 0.4, 0.6, 0.8, 0.999])
    i0, i1 = np.array([0, 1, 1, 1, 2, 2, 3]), np.array([0, 1, 2, 2, 3, 3, 4])
    r_grid = rng.normal(size=(5, 3)) * 7e6
    b_grid = rng.normal(size=(5, 3)) * 3e-5
    s_grid = 1.0 + 0.1 * rng.normal(size=5)
    r, b, s = _between_rows(w, i0, i1, r_grid, b_grid, s_grid)
    for i, wi in enumerate(w):
        r0, r1, b0, b1 = r_grid[i0[i]], r_grid[i1[i]], b_grid[i0[i]], b_grid[i1[i]]
        s0, s1 = float(s_grid[i0[i]]), float(s_grid[i1[i]])
        want = (r0, b0, s0) if wi < 1e-9 else \
            (*_between(wi, r0, r1, b0, b1), (1.0 - wi) * s0 + wi * s1)
        assert np.array_equal(r[i], want[0]) and np.array_equal(b[i], want[1])
        assert s[i] == want[2]


def test_grid_point_is_the_navigator_and_field_calls():
    """`FineAdcs._grid`'s compiled path (`fine._grid_point`) against the calls it fuses — the
    navigator's `state_at` and `ecef_state_at`, `dynamic_pressure_ratio` and the onboard
    field's `b_eci_T`, each from an empty cache — bit for bit, at 300 whole seconds after
    fine_nadir_v1's first two minutes; the navigator's and the field's kept answers are the
    same values."""
    from pathlib import Path

    from bench.fsw.fine import dynamic_pressure_ratio
    from bench.scenario.loader import load_scenario
    from bench.sim.loop import Simulation

    path = Path(__file__).resolve().parents[1] / "scenarios" / "fine_nadir_v1.toml"
    sim = Simulation(load_scenario(path, duration_s=120.0), str(path))
    sim.run()
    fine = getattr(sim.fsw, "fine", sim.fsw)
    nav, field, H = fine.nav, fine.field, fine.c.aero_scale_height_km * 1e3
    fused = 0
    for k in range(120, 420):
        t = k * fine.T
        nav._cache.clear()
        fused += nav.state_kernel_args(t) is not None and field.turn_kernel_args(t) is not None
        fine._env_grid.clear()
        r, b, scale = fine._grid(k)
        kept_r, kept_b = nav.state_at(t)[0], field.b_eci_T(t, r)
        nav._cache.clear()
        field._last = None
        want_r, want_v = nav.state_at(t)
        want_scale = dynamic_pressure_ratio(nav.ecef_state_at(t)[0], want_r, want_v, H)
        want_b = field.b_eci_T(t, want_r)
        assert np.array_equal(r, want_r) and np.array_equal(b, want_b) and scale == want_scale
        assert np.array_equal(kept_r, want_r) and np.array_equal(kept_b, want_b)
    assert fused > 250  # the full Earth model is due once a minute


def test_body_attitudes_are_the_per_reading_products():
    """`fine._body_attitudes` (a cycle's tracker readings through the mount at once) against
    `bench.astro.quaternion.q_mul` per reading, bit for bit."""
    from bench.astro.quaternion import q_mul
    from bench.fsw.fine import _body_attitudes

    rng = np.random.default_rng(5)
    Q = rng.normal(size=(7, 4))
    Q /= np.linalg.norm(Q, axis=1, keepdims=True)
    q_mount = unit(rng, 4)
    got = _body_attitudes(Q, q_mount)
    for i in range(7):
        assert np.array_equal(got[i], q_mul(Q[i], q_mount))
