"""The loop's environment stage and actuation: Earth orientation between full evaluations,
field interpolation along an orbit, and the rods' torque in the plant.

References: ERFA c2t06a (SOFA) for the Earth orientation; the WMM2025 field evaluated exactly
at the spacecraft's position (bench.geomag, itself tested against NOAA's tables) for the
interpolation; m x B for the rods (Wertz §19.1)."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from bench.astro.constants import MU_EARTH_M3PS2, W_EARTH_ERA_RADPS
from bench.astro.elements import ClassicalElements, coe_to_rv
from bench.astro.frames import R3, R_ecef_eci, ecef_to_geodetic
from bench.astro.quaternion import q_conj, q_rotate
from bench.astro.time import Epoch
from bench.environment.atmosphere import BANDS_SI
from bench.scenario.schema import Environment
from bench.sim.environment_stage import SLOW_PERIOD_S, EnvironmentStage, _body_field_and_height

EPOCH = Epoch.from_iso("2026-03-20T12:00:00Z")


def _rotation_angle(R):
    return float(np.arccos(np.clip((np.trace(R) - 1) / 2, -1, 1)))


def test_earth_orientation_between_full_evaluations():
    stage = EnvironmentStage(Environment(aero=False, srp=False, residual_dipole=False), EPOCH,
                             1.0)
    r, v = coe_to_rv(ClassicalElements(6878137.0, 0.0, 0.9, 0.1, 0.0, 0.0))
    stage.update(0.0, r, v, [1, 0, 0, 0])
    for dt in (0.5, 1.0, 17.3, SLOW_PERIOD_S - 0.1):
        exact = R_ecef_eci(EPOCH.plus_seconds(dt))
        assert _rotation_angle(stage.R_ecef_eci_at(dt) @ exact.T) < 1e-7


def _two_body(t_end, r0, v0, t_eval):
    def rhs(_t, y):
        return np.concatenate([y[3:], -MU_EARTH_M3PS2 * y[:3] / np.linalg.norm(y[:3]) ** 3])
    sol = solve_ivp(rhs, (0, t_end), np.concatenate([r0, v0]), t_eval=t_eval, rtol=1e-12,
                    atol=1e-6, method="DOP853")
    return sol.y[:3].T, sol.y[3:].T


def test_field_interpolation_stays_within_1_nT_along_a_leo_orbit():
    """Issue 4: a cheaper scheme than evaluating the field at the physics rate must stay
    within 1 nT of the exact field along a LEO orbit. The stage evaluates at 1 s instants and
    interpolates linearly; compare with the exact field at the true position every 0.1 s."""
    env = Environment(aero=False, srp=False, residual_dipole=False)
    stage = EnvironmentStage(env, EPOCH, 1.0)
    r0, v0 = coe_to_rv(ClassicalElements(6878137.0, 0.0, np.radians(97.4), 0.3, 0.0, 0.0))
    t = np.arange(0.0, 600.0 + 1e-9, 0.1)
    rs, vs = _two_body(600.0, r0, v0, t)
    worst = 0.0
    for i, ti in enumerate(t):
        if i % 10 == 0:
            stage.update(ti, rs[i], vs[i], [1, 0, 0, 0])
        R = stage.R_ecef_eci_at(ti)
        exact = R.T @ stage.field_year.b_ecef_T(R @ rs[i])
        worst = max(worst, float(np.linalg.norm(stage.b_eci_at(ti) - exact)))
    assert worst < 1e-9, f"{worst * 1e9:.3f} nT"  # measured 2026-12-13: see docs/performance.md


def test_update_equals_its_numpy_definition_bit_for_bit():
    """The compiled arithmetic of `update` against the numpy expressions it replaced, for the
    spherical-harmonic and the dipole field models, over a minute of 1 s instants: the Earth
    rotation, the field now and at t + T, and the disturbance inputs must be identical (a
    round-off difference would move every closed-loop figure)."""
    for field_model in ("WMM2025", "dipole"):
        env = Environment(field_model=field_model)
        stage = EnvironmentStage(env, EPOCH, 1.0)
        r0, v0 = coe_to_rv(ClassicalElements(6878137.0, 0.001, 0.9, 0.1, 0.2, 0.3))
        for k in range(61):
            t = float(k)
            r = r0 + v0 * t
            s = stage.update(t, r, v0, [0.5, 0.5, -0.5, 0.5])
            R = R3(W_EARTH_ERA_RADPS * (t - stage._slow_t_s)) @ stage._R_slow
            g = -MU_EARTH_M3PS2 * r / np.linalg.norm(r) ** 3
            r_next = r + v0 * 1.0 + 0.5 * g * 1.0 * 1.0
            fy = stage.field_year
            b = R.T @ fy.b_ecef_T(R @ r)
            R_next = R3(W_EARTH_ERA_RADPS * 1.0) @ R
            b_next = R_next.T @ fy.b_ecef_T(R_next @ r_next)
            assert np.array_equal(s.R_ecef_eci, R)
            assert np.array_equal(s.R_ecef_eci_at(t + 0.3),
                                  R3(W_EARTH_ERA_RADPS * ((t + 0.3) - t)) @ R)
            assert np.array_equal(s.b_eci_T, b) and np.array_equal(s.b_next_eci_T, b_next)
            assert s.disturbances.rho_kgpm3 > 0.0  # the height came from R r
            h = ecef_to_geodetic(R @ r)[2]
            assert s.disturbances.rho_kgpm3 == stage.disturbance.atmosphere.density_scale * \
                _density_ref(h)
            q = np.array([0.5, 0.5, -0.5, 0.5])
            b_body, h_k, ok = _body_field_and_height(q, b, R @ r)
            assert ok and h_k == h and np.array_equal(b_body, q_rotate(q_conj(q), b))


def _density_ref(h):
    i = len(BANDS_SI) - 1
    while BANDS_SI[i][0] > h:
        i -= 1
    h0, rho0, H = BANDS_SI[i]
    return rho0 * math.exp(-(h - h0) / H)


def test_a_scenario_flies_in_the_dipole_field_model():
    """`field_model = "dipole"` reaches the loop (FieldModel.at_year used to fail on the
    dipole, which has no coefficient pieces) and gives the dipole's field: |B| at 500 km
    between the dipole's equatorial and polar values, B0 (R/r)³ and 2 B0 (R/r)³."""
    from pathlib import Path

    from bench.scenario.loader import load_scenario
    from bench.sim.loop import Simulation
    path = Path(__file__).resolve().parents[1] / "scenarios" / "coarse_detumble_v1.toml"
    s = load_scenario(path, ['environment.field_model="dipole"'], duration_s=60.0)
    result = Simulation(s, str(path)).run()
    b = np.linalg.norm(np.asarray(result.history.columns["b_eci_T"]), axis=1)
    b0, ratio = 29.4e-6, (6371.2e3 / 6878.0e3) ** 3  # IGRF-14 g10 ~ -29.4 µT at 2025
    assert np.all((0.95 * b0 * ratio < b) & (b < 2.05 * b0 * ratio))


def test_disturbances_below_the_surface_are_refused():
    """The stage's one compiled call keeps `disturbance_torques`' errors: a position 1000 km
    from the centre (below the ellipsoid: a negative height for the density) is refused
    with the height named, not flown with made-up torques."""
    stage = EnvironmentStage(Environment(), EPOCH, 1.0)
    r, v = np.array([1.0e6, 0.0, 0.0]), np.array([0.0, 7.6e3, 0.0])
    with pytest.raises(ValueError, match="altitude must be finite and >= 0 m, got -5"):
        stage.update(0.0, r, v, [1, 0, 0, 0])
