"""Truth-side environment models (sun, eclipse, atmosphere, disturbance torques) against
published values and closed-form textbook expressions.

Sources of expected values:
- Vallado, Fundamentals of Astrodynamics and Applications, 4th ed. (2013): Example 5-1
  (p. 280; 2006 April 2, 0h UTC, JD_UT1 ~ 2453827.5: r_sun = 0.9771945 I + 0.1924424 J +
  0.0834308 K AU, mean equator and equinox of date); Algorithm 34 "SHADOW" (umbra and
  penumbra half-angles 0.264121687 and 0.269007205 deg); Table 8-4 (exponential atmosphere).
- ERFA/SOFA ``epv00`` (Earth heliocentric and barycentric position-velocity, BCRS, accurate
  to km over 1900-2100) and ``ab`` (stellar aberration); IAU 2006 general precession in
  longitude p_A = 5028.796195" T (Capitaine et al. 2003; IERS Conventions 2010 Eq. 5.39).
- Montenbruck & Gill, Satellite Orbits (2000), §3.4.2 (conical shadow function) — used for
  the geometry the penumbra tests derive analytically.
- Wertz & Larson, Space Mission Analysis and Design, 3rd ed. (1999), §11.1, Table 11-9:
  closed-form disturbance torques (aerodynamic 0.5 ρ Cd A V² d, solar (Fs/c) A (1 + q) cos i d,
  magnetic D B, gravity gradient 3μ/(2R³)|Iz - Iy| sin 2θ).
"""

import doctest
import math

import erfa
import numpy as np
import pytest

from bench.astro import sun_almanac
from bench.astro.constants import MU_EARTH_M3PS2, R_EARTH_M, W_EARTH_ERA_RADPS
from bench.astro.quaternion import q_from_axis_angle
from bench.astro.time import Epoch
from bench.environment import atmosphere, disturbance_budget, disturbances, eclipse, sun
from bench.environment.atmosphere import ExponentialAtmosphereConfig, density_kgpm3
from bench.environment.disturbances import (
    P_SRP_1AU_NPM2,
    DisturbanceConfig,
    Facet,
    aero_torque_body_Nm,
    aero_wrench_body,
    box_facets,
    disturbance_torques,
    residual_dipole_torque_body_Nm,
    solar_pressure_Npm2,
    srp_torque_body_Nm,
    srp_wrench_body,
    v_rel_eci_mps,
)
from bench.environment.eclipse import (
    R_SUN_M,
    EclipseConfig,
    ShadowModel,
    sunlit_fraction,
)
from bench.environment.sun import AU_M, sun_eci_m, sun_mod_m

R_500_M = R_EARTH_M + 500e3
SUN_X_M = np.array([AU_M, 0.0, 0.0])


def _angle_deg(a, b) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    return math.degrees(math.atan2(np.linalg.norm(np.cross(a, b)), float(a @ b)))


# ---- sun ---------------------------------------------------------------------------------


def test_sun_matches_vallado_example_5_1_in_mean_of_date():
    """Vallado 4th ed. Example 5-1 (p. 280): 2006-04-02 00:00 UTC, JD_UT1 ≈ JD_UTC =
    2453827.5, r_MOD = [0.9771945, 0.1924424, 0.0834308] AU. Printed to 7 digits; Vallado's
    own rounding of T leaves 1.1e-6 AU in y (SatelliteToolbox.jl tests this example at 2e-6)."""
    r_au = sun_mod_m(Epoch.from_utc(2006, 4, 2)) / AU_M
    np.testing.assert_allclose(r_au, [0.9771945, 0.1924424, 0.0834308], rtol=0, atol=2e-6)


# ERFA flags UTC before 1960 and years past its leap-second table as "dubious": expected.
@pytest.mark.filterwarnings("ignore::erfa.ErfaWarning")
def test_sun_eci_matches_erfa_epv00_1960_to_2050():
    """GCRF result vs ERFA: the Sun from the Earth is minus the Earth's heliocentric position
    (epv00, BCRS ≈ GCRS in direction to < 1 mas here). The Almanac formula gives the apparent
    (aberrated) direction to 0.01 deg: ≤ 0.012 deg from ERFA's aberrated direction
    (erfa.ab with the Earth's barycentric velocity) and ≤ 0.016 deg from the geometric one."""
    start = Epoch.from_utc(1960, 1, 1)
    worst_app = worst_geo = worst_dist = 0.0
    for k in range(0, 32872, 23):
        ep = start.plus_seconds(k * 86400.0)
        r = sun_eci_m(ep)
        pvh, pvb = erfa.epv00(*ep.tt())
        geo_au = -np.asarray(pvh[0])
        d_au = float(np.linalg.norm(geo_au))
        v_c = np.asarray(pvb[1]) / erfa.DC  # au/day -> units of c
        app = erfa.ab(geo_au / d_au, v_c, d_au, math.sqrt(1.0 - float(v_c @ v_c)))
        worst_app = max(worst_app, _angle_deg(r, app))
        worst_geo = max(worst_geo, _angle_deg(r, geo_au))
        worst_dist = max(worst_dist, abs(np.linalg.norm(r) / (d_au * AU_M) - 1.0))
    assert worst_app < 0.012
    assert worst_geo < 0.016
    assert worst_dist < 1e-4


@pytest.mark.filterwarnings("ignore::erfa.ErfaWarning")  # 2040: beyond the leap-second table
@pytest.mark.parametrize("iso", ["2026-03-20T12:00:00Z", "2026-09-23T00:00:00Z", "2040-01-01"])
def test_mod_to_gcrf_rotation_is_the_precession_since_j2000(iso):
    """The Sun lies on the ecliptic, so precession moves its direction by the general
    precession in longitude p_A = 5028.796195" T (IAU 2006; 0.366 deg in March 2026)."""
    ep = Epoch.from_iso(iso)
    tt1, tt2 = ep.tt()
    T = ((tt1 - 2451545.0) + tt2) / 36525.0
    p_A_deg = 5028.796195 * T / 3600.0
    assert _angle_deg(sun_mod_m(ep), sun_eci_m(ep)) == pytest.approx(p_A_deg, abs=0.003)


# ---- eclipse -----------------------------------------------------------------------------


@pytest.mark.parametrize("model", list(ShadowModel))
def test_sun_side_and_terminator_are_sunlit_and_behind_the_earth_is_dark(model):
    cfg = EclipseConfig(model=model)
    assert sunlit_fraction([R_500_M, 0.0, 0.0], SUN_X_M, cfg) == 1.0
    assert sunlit_fraction([0.0, R_500_M, 0.0], SUN_X_M, cfg) == 1.0  # over the terminator
    assert sunlit_fraction([-R_500_M, 0.0, 0.0], SUN_X_M, cfg) == 0.0  # Sun-Earth line, 500 km


def test_cylindrical_shadow_edge_is_the_earth_radius():
    cfg = EclipseConfig(model=ShadowModel.CYLINDRICAL)
    assert sunlit_fraction([-R_500_M, R_EARTH_M - 1.0, 0.0], SUN_X_M, cfg) == 0.0
    assert sunlit_fraction([-R_500_M, 0.0, R_EARTH_M + 1.0], SUN_X_M, cfg) == 1.0


def _bisect(pred, lo, hi, n=80):
    """Boundary of a predicate that is True at lo and False at hi."""
    for _ in range(n):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if pred(mid) else (lo, mid)
    return 0.5 * (lo + hi)


def test_penumbra_at_500_km_lasts_2a_over_n_and_is_centred_on_the_shadow_cylinder():
    """Circular 500 km orbit in the Sun's plane (β = 0), φ = angle from the anti-Sun point.
    Seen from the satellite the Earth's centre and the Sun are φ apart (to the parallax
    r/AU ~ 5e-5 rad) and the Earth's apparent radius b = asin(R_E/r) is constant, so the
    penumbra runs from c = b - a to c = b + a: it spans Δφ = 2a, a = asin(R_sun/AU), and
    is centred on φ = b, the edge of the cylindrical shadow (Montenbruck & Gill §3.4.2).
    Δt = 2a/n = 8.41 s."""

    def frac(phi):
        return sunlit_fraction([-R_500_M * math.cos(phi), R_500_M * math.sin(phi), 0.0], SUN_X_M)

    b = math.asin(R_EARTH_M / R_500_M)
    a = math.asin(R_SUN_M / AU_M)
    phi_umbra = _bisect(lambda p: frac(p) == 0.0, b - 0.1, b)
    phi_full = _bisect(lambda p: frac(p) < 1.0, b, b + 0.1)
    n = math.sqrt(MU_EARTH_M3PS2 / R_500_M**3)
    dt_s = (phi_full - phi_umbra) / n
    assert dt_s == pytest.approx(2.0 * a / n, rel=1e-3)
    assert 8.0 < dt_s < 9.0
    assert 0.5 * (phi_umbra + phi_full) == pytest.approx(b, abs=1e-4)
    assert 0.0 < frac(b) < 1.0
    assert frac(b) == pytest.approx(0.5, abs=0.01)  # half the disc at the limb (straight limb)


def test_shadow_boundaries_match_vallado_algorithm_34_cones():
    """Vallado 4th ed. Algorithm 34: with the Sun at 1 AU, the penumbra is the cone of
    half-angle 0.269007205 deg with its vertex R_E/sin α_pen sunward of the Earth, the umbra
    the cone of 0.264121687 deg with its vertex R_E/sin α_umb behind it. At a distance x behind
    the Earth their radii are tan α_pen (x_p + x) and tan α_umb (x_u - x). Points 2 km inside
    and outside each surface must be dark / partial / full as the cones say."""
    a_pen, a_umb = math.radians(0.269007205), math.radians(0.264121687)
    for x in (R_500_M, 7.5e6, 4.2164e7):
        pen = math.tan(a_pen) * (R_EARTH_M / math.sin(a_pen) + x)
        umb = math.tan(a_umb) * (R_EARTH_M / math.sin(a_umb) - x)
        assert sunlit_fraction([-x, pen + 2e3, 0.0], SUN_X_M) == 1.0
        assert 0.0 < sunlit_fraction([-x, 0.0, pen - 2e3], SUN_X_M) < 1.0
        assert 0.0 < sunlit_fraction([-x, umb + 2e3, 0.0], SUN_X_M) < 1.0
        assert sunlit_fraction([-x, -(umb - 2e3), 0.0], SUN_X_M) == 0.0


def test_annular_eclipse_beyond_the_umbra_tip_hides_b2_over_a2():
    """Beyond the umbra tip (R_E/sin α_umb = 1.38e6 km) on the axis, the Earth's disc lies
    inside the Sun's: the visible fraction is 1 - b²/a² (Montenbruck & Gill §3.4.2)."""
    x = 3.0e9
    a = math.asin(R_SUN_M / (AU_M + x))
    b = math.asin(R_EARTH_M / x)
    assert sunlit_fraction([-x, 0.0, 0.0], SUN_X_M) == pytest.approx(
        1.0 - b * b / (a * a), rel=1e-12
    )


# ---- atmosphere --------------------------------------------------------------------------

VALLADO_TABLE_8_4_SAMPLES = [  # (h0 km, ρ0 kg/m^3) from Vallado 4th ed. Table 8-4
    (0.0, 1.225),
    (100.0, 5.297e-7),
    (150.0, 2.070e-9),
    (200.0, 2.789e-10),
    (300.0, 2.418e-11),
    (400.0, 3.725e-12),
    (450.0, 1.585e-12),
    (500.0, 6.967e-13),
    (600.0, 1.454e-13),
    (700.0, 3.614e-14),
    (800.0, 1.170e-14),
    (1000.0, 3.019e-15),
]


@pytest.mark.parametrize("h_km, rho0", VALLADO_TABLE_8_4_SAMPLES)
def test_density_at_band_bases_is_the_table_value(h_km, rho0):
    assert density_kgpm3(h_km * 1e3) == pytest.approx(rho0, rel=1e-12)


def test_density_is_continuous_at_every_band_edge():
    """Vallado's scale heights join the bands (0.14 % at 25 km, < 0.02 % elsewhere); a
    mistyped ρ0 or H would break this by percent."""
    for h0, rho0, _ in atmosphere.BANDS_SI[1:]:
        assert density_kgpm3(h0 - 1e-6) == pytest.approx(rho0, rel=2e-3)


def test_density_between_bases_above_the_table_and_scaled():
    # 550 km: the 500 km band, H = 63.822 km (Table 8-4).
    assert density_kgpm3(550e3) == pytest.approx(6.967e-13 * math.exp(-50.0 / 63.822), rel=1e-12)
    # Above 1000 km the last band is extended (Vallado).
    assert density_kgpm3(1100e3) == pytest.approx(3.019e-15 * math.exp(-100.0 / 268.0), rel=1e-12)
    cfg = ExponentialAtmosphereConfig(density_scale=3.0)
    assert density_kgpm3(500e3, cfg) == pytest.approx(3.0 * 6.967e-13, rel=1e-12)
    with pytest.raises(ValueError, match="altitude"):
        density_kgpm3(-1.0)


# ---- disturbance torques ---------------------------------------------------------------

RHO = 6.967e-13
V = 7612.6
D = 0.05
A = 0.2368


def test_aero_flat_plate_at_normal_incidence_is_smad_closed_form():
    """SMAD Table 11-9: T = F (cpa - cm), F = 0.5 ρ Cd A V² — exact for one plate facing the
    flow, lever arm d perpendicular to it."""
    plate = (Facet((1.0, 0.0, 0.0), A, (0.0, D, 0.0)),)
    F, T = aero_wrench_body(plate, [V, 0.0, 0.0], RHO, 2.2)
    F_smad = 0.5 * RHO * 2.2 * A * V**2
    np.testing.assert_allclose(F, [-F_smad, 0.0, 0.0], rtol=1e-14)
    np.testing.assert_allclose(T, [0.0, 0.0, F_smad * D], rtol=1e-14, atol=1e-25)
    # the same plate with the flow on its back is not wetted
    assert not np.any(aero_torque_body_Nm(plate, [-V, 0.0, 0.0], RHO))


def test_aero_oblique_plate_sees_its_projected_area():
    th = math.radians(35.0)
    plate = (Facet((1.0, 0.0, 0.0), A, (0.0, 0.0, D)),)
    v = V * np.array([math.cos(th), math.sin(th), 0.0])
    F, _ = aero_wrench_body(plate, v, RHO, 2.2)
    np.testing.assert_allclose(F, -0.5 * RHO * 2.2 * A * math.cos(th) * V * v, rtol=1e-14)


def test_box_torque_is_the_offset_times_the_total_force():
    """For a box under uniform flow the wetted faces' forces are parallel and their line of
    action passes through the box centre (Σ A_k cos θ_k (s_k/2) ê_k = (volume/2) v̂ ∥ v̂),
    so τ = cp_offset × F_total exactly; with no offset, no torque. Likewise for an absorbing
    box in sunlight (all forces along -ŝ)."""
    rng = np.random.default_rng(7)
    off = np.array([0.02, -0.03, 0.05])
    box = box_facets(cp_offset_m=off, specular=0.0, diffuse=0.0)
    centred = box_facets(cp_offset_m=(0.0, 0.0, 0.0))
    for _ in range(20):
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        F, T = aero_wrench_body(box, V * u, RHO)
        np.testing.assert_allclose(T, np.cross(off, F), rtol=1e-12, atol=1e-22)
        F, T = srp_wrench_body(box, u, 1.0)
        np.testing.assert_allclose(T, np.cross(off, F), rtol=1e-12, atol=1e-22)
        assert np.linalg.norm(aero_torque_body_Nm(centred, V * u, RHO)) < 1e-20
        assert np.linalg.norm(srp_torque_body_Nm(centred, u, 1.0)) < 1e-20


def test_srp_absorbing_plate_is_smad_closed_form_at_any_incidence():
    """SMAD Table 11-9 with q = 0: T = (Fs/c) A cos i d. For an absorbing plate the force is
    along -ŝ for every incidence i, so with the lever arm ⟂ ŝ the formula is exact."""
    plate = (Facet((1.0, 0.0, 0.0), A, (0.0, D, 0.0), specular=0.0, diffuse=0.0),)
    for i_deg in (0.0, 30.0, 60.0):
        i = math.radians(i_deg)
        T = srp_torque_body_Nm(plate, [math.cos(i), 0.0, math.sin(i)], 1.0)
        assert np.linalg.norm(T) == pytest.approx(P_SRP_1AU_NPM2 * A * math.cos(i) * D, rel=1e-13)


@pytest.mark.parametrize("q", [0.0, 0.3, 0.6, 1.0])
def test_srp_specular_plate_at_normal_incidence_is_smad_one_plus_q(q):
    """SMAD's (1 + q) at normal incidence is exact for q = specular reflectance (ρs = q,
    ρd = 0): absorbed momentum 1 - q plus reflected 2q. A diffuse ρd counts as q = 2ρd/3."""
    spec = (Facet((0.0, 0.0, 1.0), A, (D, 0.0, 0.0), specular=q, diffuse=0.0),)
    T = srp_torque_body_Nm(spec, [0.0, 0.0, 1.0], 1.0)
    assert np.linalg.norm(T) == pytest.approx(P_SRP_1AU_NPM2 * A * (1.0 + q) * D, rel=1e-13)
    diff = (Facet((0.0, 0.0, 1.0), A, (D, 0.0, 0.0), specular=0.0, diffuse=q),)
    T = srp_torque_body_Nm(diff, [0.0, 0.0, 1.0], 1.0)
    assert np.linalg.norm(T) == pytest.approx(P_SRP_1AU_NPM2 * A * (1.0 + 2 * q / 3) * D, rel=1e-13)


def test_srp_is_zero_in_eclipse_and_linear_in_the_sunlit_fraction():
    box = box_facets()
    s = np.array([0.3, -0.5, 0.8])
    full = srp_torque_body_Nm(box, s, 1.0)
    assert np.linalg.norm(full) > 0.0
    assert not np.any(srp_torque_body_Nm(box, s, 0.0))
    for nu in (0.1, 0.5, 0.9):
        np.testing.assert_allclose(srp_torque_body_Nm(box, s, nu), nu * full, rtol=1e-14)
    # only the sunlit side of a plate is pushed
    plate = (Facet((1.0, 0.0, 0.0), A, (0.0, D, 0.0)),)
    assert not np.any(srp_torque_body_Nm(plate, [-1.0, 0.0, 0.0], 1.0))
    with pytest.raises(ValueError, match="sunlit_fraction"):
        srp_torque_body_Nm(box, s, 1.5)


def test_solar_pressure_scales_with_inverse_square_distance():
    assert solar_pressure_Npm2([0.0, 0.0, 0.0], SUN_X_M) == pytest.approx(4.56e-6, rel=1e-15)
    assert solar_pressure_Npm2([0.5 * AU_M, 0.0, 0.0], SUN_X_M) == pytest.approx(4 * 4.56e-6)
    # SMAD: Fs/c with Fs = 1367 W/m^2
    assert P_SRP_1AU_NPM2 == pytest.approx(1367.0 / 299792458.0, rel=1e-3)


def test_residual_dipole_torque_is_D_B_when_perpendicular():
    """SMAD Table 11-9: T_m = D B (m ⟂ B); m × B in general."""
    B = 3.5e-5
    T = residual_dipole_torque_body_Nm([0.0, 1.0, 0.0], [B, 0.0, 0.0])
    np.testing.assert_allclose(T, [0.0, 0.0, -1.0 * B], rtol=1e-15)
    assert not np.any(residual_dipole_torque_body_Nm([0.0, 0.0, 2.0], [0.0, 0.0, B]))


def test_facet_validation():
    with pytest.raises(ValueError, match="unit"):
        Facet((1.0, 1.0, 0.0), 1.0, (0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="specular"):
        Facet((1.0, 0.0, 0.0), 1.0, (0.0, 0.0, 0.0), specular=0.7, diffuse=0.4)
    with pytest.raises(ValueError, match="area"):
        Facet((1.0, 0.0, 0.0), 0.0, (0.0, 0.0, 0.0))
    box = box_facets()
    assert len(box) == 6 and sum(f.area_m2 for f in box) == pytest.approx(
        2 * (0.32 * 0.32 + 2 * 0.32 * 0.74)
    )


def test_v_rel_removes_the_co_rotating_atmosphere():
    """Vallado §8.6.2: v_rel = v - ω⊕ × r; prograde equatorial circular orbit: |v| - ω⊕ r."""
    v = math.sqrt(MU_EARTH_M3PS2 / R_500_M)
    vr = v_rel_eci_mps([R_500_M, 0.0, 0.0], [0.0, v, 0.0])
    np.testing.assert_allclose(vr, [0.0, v - W_EARTH_ERA_RADPS * R_500_M, 0.0], rtol=1e-15)


def test_disturbance_torques_rotates_inputs_into_body_axes():
    """A 90 deg yaw (body x = ECI y): the along-track (ECI +y) flow hits the body +x face, and
    the result equals the kernels called with hand-rotated body vectors."""
    cfg = DisturbanceConfig()
    v = math.sqrt(MU_EARTH_M3PS2 / R_500_M)
    r, vel = [R_500_M, 0.0, 0.0], [0.0, v, 0.0]
    q = q_from_axis_angle(np.array([0.0, 0.0, 1.0]), math.pi / 2)  # q_eci_body
    r_sun = SUN_X_M + np.array([0.0, 0.0, 0.3 * AU_M])
    b_body = [1e-5, -2e-5, 3e-5]
    out = disturbance_torques(cfg, r, vel, q, r_sun, b_body, 500e3)
    v_rel = v - W_EARTH_ERA_RADPS * R_500_M
    np.testing.assert_allclose(
        out.aero_body_Nm,
        aero_torque_body_Nm(cfg.facets, [v_rel, 0.0, 0.0], RHO),
        rtol=1e-9,
        atol=1e-20,
    )
    d = r_sun - np.array(r)  # ECI (dx, 0, dz) -> body (0, -dx, dz)
    np.testing.assert_allclose(
        out.srp_body_Nm,
        srp_torque_body_Nm(cfg.facets, [0.0, -d[0], d[2]], 1.0, solar_pressure_Npm2(r, r_sun)),
        rtol=1e-9,
        atol=1e-20,
    )
    np.testing.assert_allclose(
        out.residual_dipole_body_Nm,
        residual_dipole_torque_body_Nm(cfg.residual_dipole_body_Am2, b_body),
        rtol=1e-15,
    )
    assert out.sunlit_fraction == 1.0 and out.rho_kgpm3 == pytest.approx(RHO, rel=1e-12)
    np.testing.assert_allclose(
        out.total_body_Nm, out.aero_body_Nm + out.srp_body_Nm + out.residual_dipole_body_Nm
    )
    # in the Earth's shadow there is no solar torque; switched-off torques are zero
    dark = disturbance_torques(cfg, [-R_500_M, 0.0, 0.0], [0.0, -v, 0.0], q, SUN_X_M, b_body, 500e3)
    assert dark.sunlit_fraction == 0.0 and not np.any(dark.srp_body_Nm)
    off = DisturbanceConfig(aero_on=False, srp_on=False, residual_dipole_on=False)
    assert not np.any(disturbance_torques(off, r, vel, q, r_sun, b_body, 500e3).total_body_Nm)


# ---- Table IX budget -------------------------------------------------------------------


def test_gravity_gradient_closed_form_equals_the_vector_torque_at_45_deg():
    """SMAD Table 11-9's 3μ/(2R³)|Iz - Iy| sin 2θ is the magnitude of 3μ/R³ r̂ × I r̂ (the
    torque the plant applies, Wie 1998 / paper Eq. 5) for r̂ in the y-z principal plane at θ
    from z."""
    I = np.diag([3.78, 3.80, 1.21])
    th = math.radians(45.0)
    r_hat = np.array([0.0, math.sin(th), math.cos(th)])
    vec = 3.0 * MU_EARTH_M3PS2 / R_500_M**3 * np.cross(r_hat, I @ r_hat)
    cf = disturbance_budget.gravity_gradient_closed_form_Nm(R_500_M, 1.21 - 3.80, th)
    assert np.linalg.norm(vec) == pytest.approx(cf, rel=1e-14)


def test_table_ix_comparison_rows_follow_their_closed_forms():
    a = disturbance_budget.BudgetAssumptions()
    rows = {row.name: row for row in disturbance_budget.table_ix_comparison(a)}
    assert set(rows) == set(disturbance_budget.TABLE_IX_UNM)
    gg = rows["gravity gradient"]
    assert gg.bench_model_Nm == pytest.approx(gg.closed_form_Nm, rel=1e-6)  # attitude max = 45°
    d = math.hypot(*a.cp_offset_m)
    assert rows["aerodynamic"].closed_form_Nm == pytest.approx(
        0.5 * RHO * 2.2 * A * a.speed_mps**2 * d, rel=1e-12
    )
    assert rows["magnetic field"].bench_model_Nm == pytest.approx(
        1.0 * 2 * 7.96e15 / R_500_M**3, rel=1e-12
    )
    assert rows["solar radiation"].closed_form_Nm == pytest.approx(4.56e-6 * A * 1.6 * d)
    for row in rows.values():
        assert row.bench_model_Nm > 0.0
    assert "| gravity gradient |" in disturbance_budget.format_markdown(rows.values())


@pytest.mark.parametrize("module", [sun, sun_almanac, eclipse, atmosphere, disturbances])
def test_doctests(module):
    assert doctest.testmod(module).failed == 0
