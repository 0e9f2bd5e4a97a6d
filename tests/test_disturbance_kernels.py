"""The compiled environment models (disturbances, shadow, density) against their scalar
Python definitions, bit for bit.

The reference functions below are the bench's pure-Python implementations as they were
before the models were compiled (the same formulas as the physics tests in
tests/test_environment.py check against SMAD, Vallado and Montenbruck & Gill). Compiled
code performs the same IEEE operations in the same order, so the results must be identical,
not merely close: a round-off difference would move every closed-loop figure.
"""

import math

import numpy as np
import pytest

from bench.astro.constants import R_EARTH_M, W_EARTH_ERA_RADPS
from bench.astro.quaternion import q_to_R
from bench.environment import atmosphere
from bench.environment.disturbances import (
    DisturbanceConfig,
    aero_wrench_body,
    box_facets,
    disturbance_torques,
    residual_dipole_torque_body_Nm,
    solar_pressure_Npm2,
    srp_wrench_body,
    v_rel_eci_mps,
)
from bench.environment.eclipse import (
    EclipseConfig,
    ShadowModel,
    sunlit_fraction_conical,
    sunlit_fraction_cylindrical,
)
from bench.environment.sun import AU_M


def _cross(a, b):
    ax, ay, az = a
    bx, by, bz = b
    return ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx


def ref_aero(facets, v, rho, cd):
    vx, vy, vz = (float(c) for c in v)
    speed = math.sqrt(vx * vx + vy * vy + vz * vz)
    F, T = [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]
    if speed == 0.0 or rho == 0.0:
        return np.array(F), np.array(T)
    u = (vx / speed, vy / speed, vz / speed)
    q_dyn = 0.5 * float(rho) * float(cd) * speed * speed
    for f in facets:
        n = f.normal_body
        cos_t = n[0] * u[0] + n[1] * u[1] + n[2] * u[2]
        if cos_t <= 0.0:
            continue
        s = -q_dyn * f.area_m2 * cos_t
        Fi = (s * u[0], s * u[1], s * u[2])
        Ti = _cross(f.centre_body_m, Fi)
        for k in range(3):
            F[k] += Fi[k]
            T[k] += Ti[k]
    return np.array(F), np.array(T)


def ref_srp(facets, sun_body, nu, p):
    F, T = [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]
    if nu == 0.0:
        return np.array(F), np.array(T)
    x, y, z = (float(c) for c in sun_body)
    n_ = math.sqrt(x * x + y * y + z * z)
    s = (x / n_, y / n_, z / n_)
    for f in facets:
        n = f.normal_body
        cos_t = n[0] * s[0] + n[1] * s[1] + n[2] * s[2]
        if cos_t <= 0.0:
            continue
        k = -nu * p * f.area_m2 * cos_t
        a_s = k * (1.0 - f.specular)
        a_n = k * 2.0 * (f.specular * cos_t + f.diffuse / 3.0)
        Fi = (a_s * s[0] + a_n * n[0], a_s * s[1] + a_n * n[1], a_s * s[2] + a_n * n[2])
        Ti = _cross(f.centre_body_m, Fi)
        for j in range(3):
            F[j] += Fi[j]
            T[j] += Ti[j]
    return np.array(F), np.array(T)


def ref_conical(r_sat, r_sun, r_sun_radius, r_earth):
    sx, sy, sz = (float(c) for c in r_sat)
    px, py, pz = (float(c) for c in r_sun)
    dx, dy, dz = px - sx, py - sy, pz - sz
    rs = math.sqrt(sx * sx + sy * sy + sz * sz)
    rd = math.sqrt(dx * dx + dy * dy + dz * dz)
    a = math.asin(min(1.0, r_sun_radius / rd))
    b = math.asin(r_earth / rs)
    cos_c = -(sx * dx + sy * dy + sz * dz) / (rs * rd)
    c = math.acos(max(-1.0, min(1.0, cos_c)))
    if c >= a + b:
        return 1.0
    if c <= b - a:
        return 0.0
    if c <= a - b:
        return 1.0 - (b * b) / (a * a)
    x = (c * c + a * a - b * b) / (2.0 * c)
    y = math.sqrt(max(0.0, a * a - x * x))
    area = (a * a * math.acos(max(-1.0, min(1.0, x / a)))
            + b * b * math.acos(max(-1.0, min(1.0, (c - x) / b))) - c * y)
    return min(1.0, max(0.0, 1.0 - area / (math.pi * a * a)))


def ref_cylindrical(r_sat, r_sun, r_earth):
    s = np.array([float(c) for c in r_sun])
    s /= math.sqrt(float(s @ s))
    r = np.array([float(c) for c in r_sat])
    along = float(r @ s)
    if along >= 0.0:
        return 1.0
    perp2 = float(r @ r) - along * along
    return 0.0 if perp2 < r_earth * r_earth else 1.0


def ref_density(h, scale):
    bands = atmosphere.BANDS_SI
    i = len(bands) - 1
    while bands[i][0] > h:
        i -= 1
    h0, rho0, H = bands[i]
    return scale * rho0 * math.exp(-(h - h0) / H)


def ref_disturbances(config, r, v, q, r_sun, b_body, h, pole):
    R_body_eci = q_to_R(np.asarray(q, dtype=float)).T
    zero = np.zeros(3)
    rho = ref_density(h, config.atmosphere.density_scale) if config.aero_on else 0.0
    aero = zero
    if config.aero_on:
        px, py, pz = pole
        n = math.sqrt(px * px + py * py + pz * pz)
        w = tuple(W_EARTH_ERA_RADPS * c for c in (px / n, py / n, pz / n))
        wr = _cross(w, [float(c) for c in r])
        v_rel = np.array([v[0] - wr[0], v[1] - wr[1], v[2] - wr[2]])
        aero = ref_aero(config.facets, R_body_eci @ v_rel, rho, config.cd)[1]
    e = config.eclipse
    nu = ref_conical(r, r_sun, e.r_sun_m, e.r_earth_m) if e.model is ShadowModel.CONICAL \
        else ref_cylindrical(r, r_sun, e.r_earth_m)
    srp = zero
    if config.srp_on and nu > 0.0:
        d = np.asarray(r_sun, dtype=float) - np.asarray(r, dtype=float)
        d2 = (r_sun[0] - r[0]) ** 2 + (r_sun[1] - r[1]) ** 2 + (r_sun[2] - r[2]) ** 2
        p = config.p_srp_1au_Npm2 * AU_M * AU_M / d2
        srp = ref_srp(config.facets, R_body_eci @ d, nu, p)[1]
    dip = zero
    if config.residual_dipole_on:
        dip = np.array(_cross(config.residual_dipole_body_Am2, [float(c) for c in b_body]))
    return aero, srp, dip, float(rho), float(nu)


def random_case(rng):
    u = rng.normal(size=3)
    r = (R_EARTH_M + rng.uniform(300e3, 900e3)) * u / np.linalg.norm(u)
    v = np.cross(r, rng.normal(size=3))
    v *= 7600.0 / np.linalg.norm(v)
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    # the Sun anywhere, and often just behind the limb (penumbra)
    d = rng.normal(size=3)
    if rng.uniform() < 0.5:
        d = -r + rng.normal(size=3) * 0.02 * np.linalg.norm(r)
    r_sun = 1.496e11 * d / np.linalg.norm(d)
    b = rng.normal(size=3) * 3e-5
    return r, v, q, r_sun, b, float(np.linalg.norm(r) - R_EARTH_M)


@pytest.mark.parametrize("model", list(ShadowModel))
def test_disturbance_torques_equal_the_scalar_definitions_bit_for_bit(model):
    rng = np.random.default_rng(3)
    configs = [DisturbanceConfig(eclipse=EclipseConfig(model=model)),
               DisturbanceConfig(facets=box_facets(cp_offset_m=(-0.03, 0.01, 0.07),
                                                   specular=0.3, diffuse=0.4),
                                 cd=2.4, residual_dipole_body_Am2=(0.2, -0.1, 0.05),
                                 eclipse=EclipseConfig(model=model)),
               DisturbanceConfig(aero_on=False, srp_on=True, residual_dipole_on=False,
                                 eclipse=EclipseConfig(model=model)),
               DisturbanceConfig(aero_on=True, srp_on=False, residual_dipole_on=True,
                                 eclipse=EclipseConfig(model=model))]
    pole = (0.0025, -0.0061, 0.99998)
    partial = 0
    for k in range(400):
        r, v, q, r_sun, b, h = random_case(rng)
        config = configs[k % len(configs)]
        got = disturbance_torques(config, r, v, q, r_sun, b, h, pole)
        want = ref_disturbances(config, r, v, q, r_sun, b, h, pole)
        for g, w in zip((got.aero_body_Nm, got.srp_body_Nm, got.residual_dipole_body_Nm,
                         got.rho_kgpm3, got.sunlit_fraction), want, strict=True):
            assert np.array_equal(g, w)
        partial += 0.0 < want[4] < 1.0
    assert partial > 0 or model is ShadowModel.CYLINDRICAL  # the penumbra was exercised


def test_the_public_models_equal_the_scalar_definitions_bit_for_bit():
    rng = np.random.default_rng(4)
    facets = box_facets(cp_offset_m=(0.01, -0.02, 0.04), specular=0.5, diffuse=0.2)
    for _ in range(300):
        v, s = rng.normal(size=3) * 7600.0, rng.normal(size=3)
        rho, nu = 10 ** rng.uniform(-14, -11), rng.uniform()
        for g, w in zip(aero_wrench_body(facets, v, rho, 2.2), ref_aero(facets, v, rho, 2.2),
                        strict=True):
            assert np.array_equal(g, w)
        for g, w in zip(srp_wrench_body(facets, s, nu, 4.5e-6),
                        ref_srp(facets, s, nu, 4.5e-6), strict=True):
            assert np.array_equal(g, w)
        r, _, _, r_sun, _, h = random_case(rng)
        assert sunlit_fraction_conical(r, r_sun) == ref_conical(r, r_sun, 6.96e8, R_EARTH_M)
        assert sunlit_fraction_cylindrical(r, r_sun) == ref_cylindrical(r, r_sun, R_EARTH_M)
        h_any = rng.uniform(0.0, 1.2e6)
        assert atmosphere.density_kgpm3(h_any) == ref_density(h_any, 1.0)
        vel, pole, b = rng.normal(size=3) * 7.6e3, rng.normal(size=3), rng.normal(size=3) * 3e-5
        n = math.sqrt(pole[0] * pole[0] + pole[1] * pole[1] + pole[2] * pole[2])
        w = tuple(W_EARTH_ERA_RADPS * (c / n) for c in pole)
        wr = _cross(w, [float(c) for c in r])
        assert np.array_equal(v_rel_eci_mps(r, vel, pole),
                              np.array([vel[0] - wr[0], vel[1] - wr[1], vel[2] - wr[2]]))
        d2 = (r_sun[0] - r[0]) ** 2 + (r_sun[1] - r[1]) ** 2 + (r_sun[2] - r[2]) ** 2
        assert solar_pressure_Npm2(r, r_sun) == 4.56e-6 * AU_M * AU_M / d2
        m = (0.2, -0.1, 0.05)
        assert np.array_equal(residual_dipole_torque_body_Nm(m, b), np.array(_cross(m, b)))


def test_inside_the_earth_and_bad_inputs_still_raise():
    config = DisturbanceConfig()
    r, v, q = np.array([6.0e6, 0.0, 0.0]), np.array([0.0, 7600.0, 0.0]), np.array([1.0, 0, 0, 0])
    with pytest.raises(ValueError, match="inside the Earth"):
        disturbance_torques(config, r, v, q, [1.496e11, 0, 0], [0, 3e-5, 0], 1e5)
    with pytest.raises(ValueError, match="finite"):
        disturbance_torques(config, [7e6, np.nan, 0], v, q, [1.496e11, 0, 0], [0, 3e-5, 0], 5e5)
    with pytest.raises(ValueError, match="altitude"):
        disturbance_torques(config, [7e6, 0, 0], v, q, [1.496e11, 0, 0], [0, 3e-5, 0], -1.0)
