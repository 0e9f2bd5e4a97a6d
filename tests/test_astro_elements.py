"""bench.astro.elements against Vallado's worked examples and two-body invariants.

Sources of expected values:
- Vallado, Fundamentals of Astrodynamics and Applications, 4th ed. (2013), Example 2-5
  (RV2COE) and Example 2-6 (COE2RV). Example 2-6's answer is the 4th-edition value as
  corrected in the author's errata (ErrataVer4.pdf, celestrak.org); the 2nd/3rd editions
  print 6525.344, 6861.535, 6449.125 km with older constants.
- Geostationary radius 42164.17 km <-> one sidereal day 86164.09 s (Vallado 4th ed.
  section 2.2 / Astronomical Almanac): Kepler's third law with μ = 398600.4418 km³/s².
"""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bench.astro.constants import MU_EARTH_M3PS2, R_EARTH_M
from bench.astro.elements import (
    ClassicalElements,
    circular_orbit,
    coe_to_rv,
    orbit_period_s,
    rv_to_coe,
)

KM = 1e3
VALLADO_R_M = np.array([6524.834, 6862.875, 6448.296]) * KM
VALLADO_V_MPS = np.array([4.901327, 5.533756, -1.976341]) * KM


def wrap(a):
    return math.remainder(a, 2 * math.pi)


def test_rv_to_coe_vallado_example_2_5():
    # Printed: p = 11067.790 km, a = 36127.343 km, e = 0.832853, i = 87.870 deg,
    # Ω = 227.898 deg, ω = 53.38 deg, ν = 92.335 deg. Vallado rounds intermediate values to
    # about 7 figures: a double-precision evaluation gives p = 11067.798, a = 36127.338 km
    # and i = 87.8691 deg (also reported by independent implementations), so p and a carry
    # 0.01 km and i 0.001 deg; the rest are held to their printed digits.
    c = rv_to_coe(VALLADO_R_M, VALLADO_V_MPS)
    assert c.p_m / KM == pytest.approx(11067.790, abs=0.01)
    assert c.a_m / KM == pytest.approx(36127.343, abs=0.01)
    assert c.e == pytest.approx(0.832853, abs=1e-6)
    assert math.degrees(c.i_rad) == pytest.approx(87.870, abs=1e-3)
    assert math.degrees(c.raan_rad) == pytest.approx(227.898, abs=1e-3)
    assert math.degrees(c.argp_rad) == pytest.approx(53.38, abs=0.01)
    assert math.degrees(c.nu_rad) == pytest.approx(92.335, abs=1e-3)


def test_coe_to_rv_vallado_example_2_6():
    # Inputs p = 11067.790 km, e = 0.83285, i = 87.87, Ω = 227.89, ω = 53.38, ν = 92.335 deg;
    # answer r = [6525.368, 6861.532, 6449.119] km, v = [4.902279, 5.533140, -1.975710] km/s
    # (4th ed. with errata). Tolerances: half a unit of the last printed digit.
    p, e = 11067.790 * KM, 0.83285
    coe = ClassicalElements(
        p / (1 - e * e), e, *(math.radians(x) for x in (87.87, 227.89, 53.38, 92.335))
    )
    r, v = coe_to_rv(coe)
    np.testing.assert_allclose(r / KM, [6525.368, 6861.532, 6449.119], rtol=0, atol=5e-4)
    np.testing.assert_allclose(v / KM, [4.902279, 5.533140, -1.975710], rtol=0, atol=5e-7)


def test_coe_to_rv_perifocal_directions():
    # Paper Eqs. 37-38 corrected: at periapsis (ν = 0) r points along the node line rotated
    # by ω in the orbit plane; with Ω = ω = 0, i = 90 deg, velocity is along +z.
    a, e = 7000e3, 0.1
    r, v = coe_to_rv(ClassicalElements(a, e, math.pi / 2, 0.0, 0.0, 0.0))
    np.testing.assert_allclose(r, [a * (1 - e), 0, 0], atol=1e-6)
    vp = math.sqrt(MU_EARTH_M3PS2 / (a * (1 - e * e))) * (1 + e)  # vis-viva at periapsis
    np.testing.assert_allclose(v, [0, 0, vp], atol=1e-9)
    # Ω = 90 deg moves the node (and periapsis, with ω = 0) to +y
    r, _ = coe_to_rv(ClassicalElements(a, e, 0.3, math.pi / 2, 0.0, 0.0))
    np.testing.assert_allclose(r, [0, a * (1 - e), 0], atol=1e-6)


elliptic = st.builds(
    ClassicalElements,
    a_m=st.floats(6.6e6, 5e7),
    e=st.floats(1e-6, 0.95),
    i_rad=st.floats(1e-6, math.pi - 1e-6),
    raan_rad=st.floats(0.0, 2 * math.pi),
    argp_rad=st.floats(0.0, 2 * math.pi),
    nu_rad=st.floats(-math.pi, math.pi),
)


@settings(max_examples=300)
@given(elliptic)
def test_round_trip_elements_to_state_to_elements(coe):
    r, v = coe_to_rv(coe)
    back = rv_to_coe(r, v)
    assert back.a_m == pytest.approx(coe.a_m, rel=1e-9)
    assert back.e == pytest.approx(coe.e, abs=1e-9)
    assert back.i_rad == pytest.approx(coe.i_rad, abs=1e-9)
    # the state is the real invariant: ill-conditioned angles (near-circular ω and ν,
    # near-equatorial Ω) are checked through it
    r2, v2 = coe_to_rv(back)
    np.testing.assert_allclose(r2, r, rtol=0, atol=1e-6 * np.linalg.norm(r))
    np.testing.assert_allclose(v2, v, rtol=0, atol=1e-6 * np.linalg.norm(v))
    if coe.e > 1e-3 and 1e-3 < coe.i_rad < math.pi - 1e-3:
        assert wrap(back.raan_rad - coe.raan_rad) == pytest.approx(0.0, abs=1e-8)
        assert wrap(back.argp_rad - coe.argp_rad) == pytest.approx(0.0, abs=1e-6)
        assert wrap(back.nu_rad - coe.nu_rad) == pytest.approx(0.0, abs=1e-6)


@settings(max_examples=200)
@given(
    st.floats(6.6e6, 5e7),
    st.floats(0.0, 0.9),
    st.floats(0.0, math.pi),
    st.floats(0.0, 2 * math.pi),
    st.floats(0.0, 2 * math.pi),
    st.floats(0.0, 2 * math.pi),
)
def test_state_round_trip_including_singular_orbits(a, e, inc, raan, argp, nu):
    # Includes e = 0 and i = 0 / π exactly (hypothesis tries the bounds): the documented
    # alternate-angle conventions must still reproduce the state.
    r, v = coe_to_rv(ClassicalElements(a, e, inc, raan, argp, nu))
    r2, v2 = coe_to_rv(rv_to_coe(r, v))
    np.testing.assert_allclose(r2, r, rtol=0, atol=1e-7 * np.linalg.norm(r))
    np.testing.assert_allclose(v2, v, rtol=0, atol=1e-7 * np.linalg.norm(v))


def test_circular_equatorial_conventions():
    # Vallado Algorithm 9 special cases: circular equatorial -> Ω = ω = 0, ν = true longitude.
    r = np.array([math.cos(1.0), math.sin(1.0), 0.0]) * 7e6
    v = np.array([-math.sin(1.0), math.cos(1.0), 0.0]) * math.sqrt(MU_EARTH_M3PS2 / 7e6)
    c = rv_to_coe(r, v)
    assert (c.e, c.raan_rad, c.argp_rad) == (0.0, 0.0, 0.0)
    assert c.nu_rad == pytest.approx(1.0, abs=1e-12)
    # retrograde (i = 180 deg): same position, reversed velocity; true longitude from x
    # measured in the direction of motion is then 2π - 1.
    c = rv_to_coe(r, -v)
    assert c.i_rad == pytest.approx(math.pi, abs=1e-12)
    assert c.nu_rad == pytest.approx(2 * math.pi - 1.0, abs=1e-12)


def test_circular_inclined_uses_argument_of_latitude():
    coe = circular_orbit(500e3, math.radians(97.4), raan_rad=0.5, arg_lat_rad=2.0)
    assert coe.a_m == R_EARTH_M + 500e3 and coe.e == 0.0 and coe.argp_rad == 0.0
    c = rv_to_coe(*coe_to_rv(coe))
    assert c.argp_rad == 0.0
    assert c.nu_rad == pytest.approx(2.0, abs=1e-12)
    assert c.raan_rad == pytest.approx(0.5, abs=1e-12)
    r, v = coe_to_rv(coe)
    # circular speed sqrt(μ/r) (vis-viva with r = a)
    assert np.linalg.norm(v) == pytest.approx(math.sqrt(MU_EARTH_M3PS2 / coe.a_m), rel=1e-14)


def test_orbit_period():
    # GEO: a = 42164.17 km gives one sidereal day, 86164.09 s.
    assert orbit_period_s(42164.17e3) == pytest.approx(86164.09, abs=0.1)
    # A 500 km LEO is inside the paper's 90-97 min band (DESIGN §2): 94.6 min.
    assert orbit_period_s(R_EARTH_M + 500e3) / 60 == pytest.approx(94.6, abs=0.05)


@pytest.mark.parametrize(
    "kwargs",
    [
        dict(a_m=-7e6, e=0.1),
        dict(a_m=0.0, e=0.1),
        dict(a_m=7e6, e=1.0),
        dict(a_m=7e6, e=-0.1),
        dict(a_m=7e6, e=1.5),
        dict(a_m=float("nan"), e=0.1),
    ],
)
def test_non_elliptic_elements_raise(kwargs):
    with pytest.raises(ValueError):
        ClassicalElements(i_rad=0.1, raan_rad=0, argp_rad=0, nu_rad=0, **kwargs)


def test_non_elliptic_state_raises():
    r = np.array([7e6, 0.0, 0.0])
    v_esc = math.sqrt(2 * MU_EARTH_M3PS2 / 7e6)
    with pytest.raises(ValueError, match="not elliptic"):
        rv_to_coe(r, np.array([0.0, 1.01 * v_esc, 0.0]))
    with pytest.raises(ValueError, match="parallel"):
        rv_to_coe(r, np.array([1000.0, 0.0, 0.0]))
    with pytest.raises(ValueError):
        orbit_period_s(-1.0)
