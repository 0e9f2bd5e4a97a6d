"""bench.astro.frames against published values and frame definitions.

Sources of expected values:
- Vallado, Fundamentals of Astrodynamics and Applications, 4th ed. (2013): Example 3-3
  (geodetic latitude, p. 173) and Example 3-14 (IAU-2006/2000 CIO-based reduction,
  ITRF -> GCRF; the same state as Vallado et al. 2006, AIAA 2006-6753).
- SOFA/ERFA test suite t_sofa_c.c / t_erfa_c.c, test of iauGc2gd with n = 1 (WGS84).
- NIMA TR8350.2 (WGS-84), Table 3.3: semi-minor axis b = 6356752.3142 m.
- IAU 2006 precession (Capitaine et al. 2003; IERS Conventions 2010 Eq. 5.39-5.40):
  general precession in longitude p_A = 5028.796" T, pole angle θ_A = 2004.191903" T.
- The paper's Eq. 46 (NED), typed in from the printed matrices.
"""

import math

import erfa
import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from bench.astro.constants import MU_EARTH_M3PS2, R_EARTH_M, W_EARTH_ERA_RADPS
from bench.astro.elements import ClassicalElements, coe_to_rv
from bench.astro.frames import (
    R3,
    R_ecef_eci,
    R_ecef_eci_gmst,
    R_eci_lvlh,
    R_ned_ecef,
    ecef_to_eci,
    ecef_to_eci_gmst,
    ecef_to_geodetic,
    eci_to_ecef,
    eci_to_ecef_gmst,
    geodetic_to_ecef,
    pole_eci,
    w_ecef_eci_radps,
    w_lvlh_eci_eci_radps,
)
from bench.astro.gmst import gmst82_rad
from bench.astro.time import Epoch

ARCSEC = math.pi / (180.0 * 3600.0)
EPOCH_2026 = Epoch.from_iso("2026-03-20T12:00:00Z")


def rotation_angle_deg(R):
    return math.degrees(math.acos(max(-1.0, min(1.0, (np.trace(R) - 1.0) / 2.0))))


def assert_rotation(R, atol=1e-14):
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=atol)
    assert np.linalg.det(R) == pytest.approx(1.0, abs=atol)


# ---- truth ECI <-> ECEF ------------------------------------------------------------------

# Vallado Ex. 3-14 inputs: 2004-04-06 07:51:28.386009 UTC, ΔUT1 = -0.4399619 s, ΔAT = 32 s,
# xp = -0.140682", yp = 0.333309"; LOD, dX, dY are not modelled here (see tolerances).
VALLADO_314 = dict(
    epoch=Epoch.from_utc(2004, 4, 6, 7, 51, 28.386009, dut1_s=-0.4399619),
    xp_rad=-0.140682 * ARCSEC,
    yp_rad=0.333309 * ARCSEC,
    r_itrf_m=np.array([-1033.4793830, 7901.2952754, 6380.3565958]) * 1e3,
    v_itrf_mps=np.array([-3.225636520, -2.872451450, 5.531924446]) * 1e3,
    # Printed answer, IAU-2006/2000 CIO: r_GCRF km and v_GCRF km/s.
    r_gcrf_m=np.array([5102.508959, 6123.011403, 6378.136925]) * 1e3,
    v_gcrf_mps=np.array([-4.74322016, 0.79053650, 5.53375573]) * 1e3,
)


def test_ecef_to_eci_vallado_example_3_14():
    c = VALLADO_314
    r, v = ecef_to_eci(c["epoch"], c["r_itrf_m"], c["v_itrf_mps"], c["xp_rad"], c["yp_rad"])
    # 3 cm: the book also applies the pole offsets dX = -0.000205", dY = -0.000136" (about
    # 1 cm at this radius) and its printed r differs between editions/sources by ~1 cm.
    assert np.linalg.norm(r - c["r_gcrf_m"]) < 0.03
    # 5e-5 m/s: the printed precision (1e-8 km/s) plus LOD (1.6 ms, ~1e-5 m/s here).
    assert np.linalg.norm(v - c["v_gcrf_mps"]) < 5e-5


def test_eci_to_ecef_vallado_example_3_14_reverse():
    c = VALLADO_314
    r, v = eci_to_ecef(c["epoch"], c["r_gcrf_m"], c["v_gcrf_mps"], c["xp_rad"], c["yp_rad"])
    assert np.linalg.norm(r - c["r_itrf_m"]) < 0.03  # same budget as the forward test
    assert np.linalg.norm(v - c["v_itrf_mps"]) < 5e-5


def test_polar_motion_moves_the_rotation_axis():
    # Without xp, yp the same Ex. 3-14 velocity is off by ~1 mm/s (ω tilted by ~0.36"):
    # a test that the polar-motion term in the velocity transform is not dead code.
    c = VALLADO_314
    _, v0 = ecef_to_eci(c["epoch"], c["r_itrf_m"], c["v_itrf_mps"], 0.0, 0.0)
    assert np.linalg.norm(v0 - c["v_gcrf_mps"]) > 2e-4


def test_eci_to_ecef_position_only_returns_array():
    r = eci_to_ecef(EPOCH_2026, np.array([7e6, 0.0, 0.0]))
    assert isinstance(r, np.ndarray) and r.shape == (3,)
    np.testing.assert_allclose(ecef_to_eci(EPOCH_2026, r), [7e6, 0, 0], atol=1e-8)


def test_truth_rotation_is_proper_and_rate_matches_w():
    R = R_ecef_eci(EPOCH_2026)
    assert_rotation(R)
    # dR/dt = -[ω×] R (ω in ECEF): central difference over ±1 s (truncation (ω dt)²/6 =
    # 9e-10 relative, 7e-14 rad/s). 2e-13 rad/s separates the ERA rate (IERS 2010 Eq. 5.15)
    # from the GMST rate (they differ by 7e-12 rad/s); the x, y parts are precession-
    # nutation (~2.5e-12 rad/s), which the docstring says is neglected.
    dt = 1.0
    dR = (R_ecef_eci(EPOCH_2026.plus_seconds(dt)) - R_ecef_eci(EPOCH_2026.plus_seconds(-dt))) / (
        2 * dt
    )
    W = -dR @ R.T
    w_fd = np.array([W[2, 1], W[0, 2], W[1, 0]])
    assert w_fd[2] == pytest.approx(w_ecef_eci_radps[2], rel=0, abs=2e-13)
    np.testing.assert_allclose(w_fd[:2], 0.0, atol=1e-11)


def test_ground_point_inertial_speed():
    # A point fixed on the equator moves at ω a = 7.292115e-5 * 6378137 = 465.10 m/s.
    r_ecef = np.array([R_EARTH_M, 0.0, 0.0])
    _, v_eci = ecef_to_eci(EPOCH_2026, r_ecef, np.zeros(3))
    assert np.linalg.norm(v_eci) == pytest.approx(465.10, abs=0.01)


def test_w_ecef_eci_is_read_only():
    with pytest.raises(ValueError):
        w_ecef_eci_radps[2] = 0.0
    assert w_ecef_eci_radps[2] == W_EARTH_ERA_RADPS


# ---- onboard (GMST-only) model vs truth ----------------------------------------------------


def test_onboard_model_is_R3_of_gmst():
    # R3(θ) passive (Vallado ROT3; paper Eq. 44): the ECI x axis (mean equinox) seen from
    # ECEF lies at east longitude -GMST in the equator.
    R = R_ecef_eci_gmst(EPOCH_2026)
    th = gmst82_rad(EPOCH_2026)
    np.testing.assert_allclose(R @ [1.0, 0, 0], [math.cos(th), -math.sin(th), 0], atol=1e-9)
    np.testing.assert_allclose(R @ [0, 0, 1.0], [0, 0, 1], atol=0)
    np.testing.assert_allclose(R, R3(th), atol=1e-9)


def test_onboard_model_error_2026_is_precession():
    # GMST-only treats J2000 as mean-of-date: the missing rotation is the precession since
    # J2000, p_A ≈ 5028.8" per century (IAU 2006) -> 0.3665 deg at T = 0.2621 cy, plus
    # nutation (≤ 17" in longitude, ≤ 9" in obliquity ≈ ±0.005 deg). DESIGN §5: ~0.36 deg.
    t_cy = (EPOCH_2026.jd_utc - 2451545.0) / 36525.0
    p_a_deg = 5028.796195 * t_cy / 3600.0
    err = rotation_angle_deg(R_ecef_eci_gmst(EPOCH_2026) @ R_ecef_eci(EPOCH_2026).T)
    assert err == pytest.approx(p_a_deg, abs=0.006)
    assert 0.30 < err < 0.42


def test_onboard_model_error_at_j2000_is_nutation_only():
    # At J2000 precession is zero; what is left is nutation (≤ ~0.005 deg) and frame bias.
    ep = Epoch.from_utc(2000, 1, 1, 11, 58, 55.816)
    err = rotation_angle_deg(R_ecef_eci_gmst(ep) @ R_ecef_eci(ep).T)
    assert err < 0.01


def test_pole_eci_2026():
    # The CIP has moved θ_A = 2004.19" T from the GCRF z axis (IAU 2006), ± 9.2" nutation.
    t_cy = (EPOCH_2026.jd_utc - 2451545.0) / 36525.0
    theta_a_deg = 2004.191903 * t_cy / 3600.0
    p = pole_eci(EPOCH_2026)
    assert np.linalg.norm(p) == pytest.approx(1.0, abs=1e-15)
    assert math.degrees(math.acos(p[2])) == pytest.approx(theta_a_deg, abs=9.3 / 3600)
    np.testing.assert_allclose(p, R_ecef_eci(EPOCH_2026).T[:, 2], atol=0)


def test_onboard_velocity_transform_round_trip():
    r = np.array([7e6, 1e5, -2e5])
    v = np.array([10.0, 7500.0, 30.0])
    r2, v2 = ecef_to_eci_gmst(EPOCH_2026, *eci_to_ecef_gmst(EPOCH_2026, r, v))
    np.testing.assert_allclose(r2, r, atol=1e-8)
    np.testing.assert_allclose(v2, v, atol=1e-11)


# ---- geodetic WGS-84 ---------------------------------------------------------------------


def test_ecef_to_geodetic_vallado_example_3_3():
    # Vallado Ex. 3-3: r = [6524.834, 6862.875, 6448.296] km -> φ_gd = 34.352496 deg,
    # λ = 46.4464 deg, h_ellp = 5085.22 km. The book's iteration stops at ~1e-6 deg; exact
    # WGS-84 gives 34.3524951 (also found by independent implementations), hence 1.5e-6.
    lat, lon, h = ecef_to_geodetic(np.array([6524.834, 6862.875, 6448.296]) * 1e3)
    assert math.degrees(lat) == pytest.approx(34.352496, abs=1.5e-6)
    assert math.degrees(lon) == pytest.approx(46.4464, abs=5e-5)
    assert h == pytest.approx(5085.22e3, abs=5.0)


def test_ecef_to_geodetic_sofa_t_gc2gd():
    # t_sofa_c.c, t_gc2gd, n = 1 (WGS84): xyz = (2e6, 3e6, 5.244e6) m ->
    # e = 0.9827937232473290680, p = 0.97160184819075459, h = 331.4172461426059892 m,
    # tolerances 1e-14, 1e-14, 1e-8 as in the SOFA test.
    lat, lon, h = ecef_to_geodetic(np.array([2e6, 3e6, 5.244e6]))
    assert lon == pytest.approx(0.9827937232473290680, abs=1e-14)
    assert lat == pytest.approx(0.97160184819075459, abs=1e-14)
    assert h == pytest.approx(331.4172461426059892, abs=1e-8)


def test_ecef_to_geodetic_is_erfa_gc2gd():
    """The compiled call (`erfa_kernels.gc2gd`) returns erfa.gc2gd's doubles exactly, from
    the centre and the poles to beyond GEO, for strided and integer input too; a non-vector
    still goes to ERFA's own ufunc, which refuses it."""
    rng = np.random.default_rng(3)
    cases = list(rng.normal(size=(2000, 3)) * rng.choice([1e3, 6.4e6, 7e6, 4.2e7], (2000, 1)))
    cases += [np.zeros(3), np.array([0.0, 0.0, 6.4e6]), np.array([0.0, 0.0, -6.4e6]),
              np.arange(6.0).reshape(3, 2)[:, 0] * 1e6, np.array([7000000, 0, 1])]
    for r in cases:
        elong, phi, h = erfa.gc2gd(1, np.asarray(r, dtype=float))
        assert ecef_to_geodetic(r) == (float(phi), float(elong), float(h))
    with pytest.raises(ValueError):
        ecef_to_geodetic([1.0, 2.0])


def test_geodetic_poles_are_finite():
    # WGS-84 semi-minor axis b = 6356752.3142 m (TR8350.2 Table 3.3).
    r = geodetic_to_ecef(math.pi / 2, 0.3, 0.0)
    np.testing.assert_allclose(r, [0.0, 0.0, 6356752.3142], atol=1e-4)
    lat, _, h = ecef_to_geodetic(np.array([0.0, 0.0, -6356752.3142 - 500e3]))
    assert lat == pytest.approx(-math.pi / 2, abs=1e-15)
    assert h == pytest.approx(500e3, abs=1e-4)


def test_geodetic_equator():
    # On the equator at height h the radius is a + h exactly (a = 6378137 m).
    r = geodetic_to_ecef(0.0, math.pi / 2, 1000.0)
    np.testing.assert_allclose(r, [0.0, 6379137.0, 0.0], atol=1e-6)


@settings(max_examples=200)
@given(
    st.floats(-math.pi / 2, math.pi / 2),
    st.floats(-math.pi + 1e-9, math.pi),
    st.floats(-5e3, 4e7),
)
@example(0.9375, 0.0, 1770577.0)  # 2.0002e-12 rad: above the LEO tolerance
def test_geodetic_round_trip(lat, lon, h):
    lat2, lon2, h2 = ecef_to_geodetic(geodetic_to_ecef(lat, lon, h))
    # SOFA's closed form (Fukushima 2006) is good to ~1e-12 rad in LEO and ~2e-11 rad
    # (1 mm) at GEO height, growing with the height (2.0002e-12 rad at 0.9375 rad and
    # 1,770 km, a case hypothesis found): tolerances 2e-12 rad below 1000 km, 5e-11 above.
    assert lat2 == pytest.approx(lat, abs=2e-12 if h < 1e6 else 5e-11)
    assert h2 == pytest.approx(h, abs=1e-6)
    if abs(lat) < math.pi / 2 - 1e-6:  # longitude is arbitrary at the poles
        assert math.remainder(lon2 - lon, 2 * math.pi) == pytest.approx(0.0, abs=1e-12)


# ---- NED -----------------------------------------------------------------------------------


def test_ned_at_equator_down_is_minus_rhat():
    for lon in (0.0, 1.0, -2.5):
        r = geodetic_to_ecef(0.0, lon, 0.0)
        R = R_ned_ecef(0.0, lon)
        np.testing.assert_allclose(R[2], -r / np.linalg.norm(r), atol=1e-15)
        np.testing.assert_allclose(R @ [0, 0, 1.0], [1, 0, 0], atol=1e-15)  # north = +z


def test_ned_at_north_pole_down_is_minus_z():
    np.testing.assert_allclose(R_ned_ecef(math.pi / 2, 0.7)[2], [0, 0, -1], atol=1e-15)


@settings(max_examples=100)
@given(st.floats(-math.pi / 2, math.pi / 2), st.floats(-math.pi, math.pi))
def test_ned_orthonormal_and_matches_paper_eq46(lat, lon):
    R = R_ned_ecef(lat, lon)
    assert_rotation(R)
    # Paper Eq. 46: R = R2(-90°) R2(-lat) R3(lon), matrices exactly as printed.

    def R2(a):
        return np.array([[math.cos(a), 0, -math.sin(a)], [0, 1, 0], [math.sin(a), 0, math.cos(a)]])

    def R3p(a):
        return np.array([[math.cos(a), math.sin(a), 0], [-math.sin(a), math.cos(a), 0], [0, 0, 1]])

    np.testing.assert_allclose(R, R2(-math.pi / 2) @ R2(-lat) @ R3p(lon), atol=1e-15)


# ---- LVLH ----------------------------------------------------------------------------------


def test_lvlh_circular_x_along_velocity():
    r, v = coe_to_rv(ClassicalElements(7000e3, 0.0, math.radians(51.6), 1.0, 0.0, 0.7))
    R = R_eci_lvlh(r, v)
    np.testing.assert_allclose(R[:, 0], v / np.linalg.norm(v), atol=1e-15)
    np.testing.assert_allclose(R[:, 2], -r / np.linalg.norm(r), atol=1e-15)
    h = np.cross(r, v)
    np.testing.assert_allclose(R[:, 1], -h / np.linalg.norm(h), atol=1e-15)


@settings(max_examples=100)
@given(st.floats(0.0, 0.9), st.floats(0.0, math.pi), st.floats(-math.pi, math.pi))
def test_lvlh_eccentric_is_proper_rotation(e, inc, nu):
    r, v = coe_to_rv(ClassicalElements(2e7, e, inc, 0.3, 1.2, nu))
    R = R_eci_lvlh(r, v)
    assert_rotation(R, atol=1e-14)
    np.testing.assert_allclose(R[:, 2], -r / np.linalg.norm(r), atol=1e-15)
    assert R[:, 0] @ v > 0.0  # x is the along-track direction of motion


def _w_from_frames(r, v, a, dt=1e-2):
    """Angular velocity of the frame from a central difference of R_eci_lvlh along the
    trajectory r(t) ≈ r + v t + a t²/2, v(t) ≈ v + a t (dR/dt = [ω×] R, ω in ECI)."""
    Rp = R_eci_lvlh(r + v * dt + 0.5 * a * dt**2, v + a * dt)
    Rm = R_eci_lvlh(r - v * dt + 0.5 * a * dt**2, v - a * dt)
    W = (Rp - Rm) / (2 * dt) @ R_eci_lvlh(r, v).T
    return np.array([W[2, 1], W[0, 2], W[1, 0]])


def test_w_lvlh_keplerian_matches_frame_derivative():
    r, v = coe_to_rv(ClassicalElements(8000e3, 0.3, 1.0, 0.5, 0.2, 2.0))
    a = -MU_EARTH_M3PS2 * r / np.linalg.norm(r) ** 3
    w = w_lvlh_eci_eci_radps(r, v)
    np.testing.assert_allclose(w, _w_from_frames(r, v, a), rtol=0, atol=1e-12)
    np.testing.assert_allclose(w_lvlh_eci_eci_radps(r, v, a), w, atol=1e-20)  # a ⟂ h


def test_w_lvlh_with_out_of_plane_force_matches_frame_derivative():
    r, v = coe_to_rv(ClassicalElements(7000e3, 0.01, 1.0, 0.5, 0.2, 2.0))
    h_u = np.cross(r, v) / np.linalg.norm(np.cross(r, v))
    a = -MU_EARTH_M3PS2 * r / np.linalg.norm(r) ** 3 + 0.05 * h_u  # 0.05 m/s² out of plane
    w_fd = _w_from_frames(r, v, a)
    np.testing.assert_allclose(w_lvlh_eci_eci_radps(r, v, a), w_fd, rtol=0, atol=1e-12)
    # and the Keplerian-only formula misses that roll term, |r| a_h/|h| ≈ 6.6e-6 rad/s here
    assert np.linalg.norm(w_lvlh_eci_eci_radps(r, v) - w_fd) > 5e-6


def test_paper_eq48_as_printed_reverses_x_and_y():
    # Paper Eq. 48, matrices as printed (passive R1, R2, R3 as in Eqs. 46, 49). The paper's
    # text defines LVLH x along the motion and z to nadir; the printed chain instead gives
    # x = -(along-track), y = +orbit normal: a 180 deg turn about z from R_eci_lvlh.
    def R1(a):
        return np.array([[1, 0, 0], [0, math.cos(a), math.sin(a)], [0, -math.sin(a), math.cos(a)]])

    def R2(a):
        return np.array([[math.cos(a), 0, -math.sin(a)], [0, 1, 0], [math.sin(a), 0, math.cos(a)]])

    def R3p(a):
        return np.array([[math.cos(a), math.sin(a), 0], [-math.sin(a), math.cos(a), 0], [0, 0, 1]])

    raan, inc, argp, nu = 0.4, 0.9, 0.3, 1.1
    r, v = coe_to_rv(ClassicalElements(7e6, 0.2, inc, raan, argp, nu))
    h90 = -math.pi / 2
    R_paper_eci = R3p(h90) @ R2(h90) @ R3p(nu) @ R3p(argp) @ R1(inc) @ R3p(raan)
    np.testing.assert_allclose(
        R_paper_eci @ R_eci_lvlh(r, v), np.diag([-1.0, -1.0, 1.0]), atol=1e-14
    )


def test_rotating_frame_transforms_equal_their_numpy_definitions_bit_for_bit():
    """`to_rotating` / `from_rotating` run compiled; against the numpy expressions
    (transport theorem with the scalar cross product), the same doubles."""
    from bench.astro.frames import from_rotating, to_rotating
    from bench.astro.vector import cross3
    rng = np.random.default_rng(18)
    for k in range(1000):
        R = R_ecef_eci(Epoch.from_iso("2026-03-20T12:00:00Z").plus_seconds(37.0 * k))
        w = np.array([0.0, 0.0, 7.292115e-5]) + rng.normal(size=3) * 1e-9
        r, v = rng.normal(size=3) * 7e6, rng.normal(size=3) * 7.6e3
        r_out = R @ r
        for got, want in zip(to_rotating(R, w, r, v), (r_out, R @ v - cross3(w, r_out)),
                             strict=True):
            assert np.array_equal(got, want)
        for got, want in zip(from_rotating(R, w, r, v), (R.T @ r, R.T @ (v + cross3(w, r))),
                             strict=True):
            assert np.array_equal(got, want)
