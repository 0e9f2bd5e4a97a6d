"""Environmental disturbance torques on a faceted spacecraft (truth side), body axes, N m.

Three models, each a pure function of a tuple of ``Facet`` s (flat plates, outward unit
normal, area, centre of pressure relative to the spacecraft centre of mass, optical
coefficients):

- **aerodynamic** (``aero_torque_body_Nm``): free-molecular flat plates, all incident
  momentum absorbed, drag coefficient Cd (Wertz 1978 §17.2; SMAD 3rd ed. §11.1, Table 11-9
  "F = 0.5 ρ Cd A V²"; Vallado 4th ed. §8.6.2 for v_rel and Cd = 2.2). A facet is wetted when
  it faces the motion, ``cos θ = n̂ · v̂ > 0`` with ``v`` the spacecraft velocity *relative to
  the atmosphere*; it feels ``F = -0.5 ρ Cd A |v|² cos θ v̂`` at its centre, so
  ``τ = Σ c × F``.
- **solar radiation pressure** (``srp_torque_body_Nm``): each sunlit facet
  (``cos θ = n̂ · ŝ > 0``, ŝ the unit vector from the spacecraft to the Sun) feels
  ``F = -ν P A cos θ [(1 - ρs) ŝ + 2 (ρs cos θ + ρd/3) n̂]``
  with ρs, ρd the specular and diffuse (Lambertian) reflectivities, absorptivity
  1 - ρs - ρd, ν the sunlit fraction (``eclipse.sunlit_fraction``) and P the radiation
  pressure at the spacecraft (Montenbruck & Gill 2000 §3.4.1, written there for specular
  reflection; the diffuse term as in Wertz 1978 §17.2 and Wöske et al. 2019, Adv. Space
  Res. 63(3)). P = 4.56e-6 N/m² at 1 AU (Montenbruck & Gill §3.4.1; = 1367 W/m² / c, SMAD)
  scaled by (1 AU / d)².
- **residual magnetic dipole** (``residual_dipole_torque_body_Nm``): ``τ = m × B``
  (SMAD Table 11-9, T = D B for m ⟂ B).

SMAD's closed forms follow from these for one plate at normal incidence: aerodynamic
``T = 0.5 ρ Cd A V² d`` exactly; solar ``T = (Fs/c) A (1 + q) cos i d`` exactly when the
plate's reflectance is specular, ``ρs = q, ρd = 0`` (at normal incidence a diffuse ρd acts
as ``q = 2ρd/3``; away from normal incidence SMAD's ``(1 + q) cos i`` is exact only for an
absorbing plate, q = 0). Tests check each.

The body is treated as convex: no facet shadows another (true for the box bus), and each
facet's pressure is uniform, so its centre of pressure is its centroid. Gravity gradient is
not here: the plant applies it in the passive-force callback (bench/sim/gravity_kernel.py).

Where they are evaluated: the loop evaluates ``disturbance_torques`` at the environment rate
and holds the resulting body-axis torque (zero-order hold) over that period; it does not
follow the attitude inside the period (DESIGN §4). At the bench's ≤ 0.5 deg/s slew rates and
1-10 Hz environment rates the attitude moves ≤ 0.5 deg per hold.
"""

import functools
import math
from dataclasses import dataclass, field

import numpy as np

from bench.astro import compiled
from bench.astro.constants import W_EARTH_ERA_RADPS
from bench.astro.vector import floats
from bench.environment.atmosphere import (
    BANDS_ARRAY,
    DEFAULT_ATMOSPHERE,
    ExponentialAtmosphereConfig,
    band_density,
)
from bench.environment.eclipse import (
    DEFAULT_ECLIPSE,
    EclipseConfig,
    shadow_kernel_args,
    sunlit_fraction,
    sunlit_fraction_of,
)
from bench.environment.sun import AU_M
from bench.jit import njit

# Solar radiation pressure at 1 AU, N/m^2 (Montenbruck & Gill 2000 §3.4.1: 4.56e-6;
# SMAD: Fs/c = 1367 W/m^2 / 299 792 458 m/s = 4.560e-6).
P_SRP_1AU_NPM2 = 4.56e-6

# Free-molecular drag coefficient of a flat plate (Vallado 4th ed. §8.6.2; SMAD: 2 to 2.5).
CD_DEFAULT = 2.2

# Bus outline, m: the 0.32 x 0.32 x 0.74 box of models/prox1 (body x, y, z).
BUS_SIZE_M = (0.32, 0.32, 0.74)

# Position of the bus box's geometric centre relative to the spacecraft centre of mass, m,
# body axes (ASSUMPTION: the paper gives no centre-of-mass tolerance). 2 cm across (6 % of
# the 0.32 m sides) and 5 cm along the long axis (7 % of 0.74 m), all axes non-zero so no
# flow or Sun direction is spared: a few centimetres, the usual small-spacecraft allowance
# for integration tolerances and a propellant load. The MuJoCo mass model keeps the CoM at
# the bus origin; this offset places the *surface* model relative to it.
DEFAULT_CP_OFFSET_M = (0.02, 0.02, 0.05)

# Optical properties of every bus face (ASSUMPTION): specular reflectance 0.6, no diffuse
# part, i.e. SMAD's reflectance q = 0.6 under the mapping that makes SMAD's (1 + q) exact
# at normal incidence.
DEFAULT_SPECULAR = 0.6
DEFAULT_DIFFUSE = 0.0

# Residual dipole, A m^2, body axes (ASSUMPTION): magnitude 1 A m^2, SMAD's value for a small
# uncompensated spacecraft; direction unknown, equal components.
DEFAULT_RESIDUAL_DIPOLE_BODY_AM2 = (1.0 / math.sqrt(3.0),) * 3


def _triple(v, what: str) -> tuple[float, float, float]:
    try:
        x, y, z = floats(v)
    except (TypeError, ValueError):
        raise ValueError(f"{what} must be a 3-vector, got {v!r}") from None
    if not all(math.isfinite(c) for c in (x, y, z)):
        raise ValueError(f"{what} must be finite, got {v!r}")
    return x, y, z


def _unit(v, what: str) -> tuple[float, float, float]:
    x, y, z = _triple(v, what)
    n = math.sqrt(x * x + y * y + z * z)
    if n == 0.0:
        raise ValueError(f"{what} must be non-zero")
    return x / n, y / n, z / n


@dataclass(frozen=True)
class Facet:
    """One flat plate of the surface model, body axes.

    ``normal_body``: outward unit normal; ``area_m2``: area; ``centre_body_m``: the facet's
    centre of pressure (its centroid) relative to the spacecraft centre of mass;
    ``specular``, ``diffuse``: reflectivities ρs, ρd (absorptivity = 1 - ρs - ρd).
    """

    normal_body: tuple[float, float, float]
    area_m2: float
    centre_body_m: tuple[float, float, float]
    specular: float = 0.0
    diffuse: float = 0.0

    def __post_init__(self):
        n = _triple(self.normal_body, "Facet.normal_body")
        if abs(math.sqrt(n[0] ** 2 + n[1] ** 2 + n[2] ** 2) - 1.0) > 1e-9:
            raise ValueError(f"Facet.normal_body must be a unit vector, got {n}")
        object.__setattr__(self, "normal_body", n)
        object.__setattr__(self, "centre_body_m", _triple(self.centre_body_m, "Facet.centre"))
        if not (self.area_m2 > 0.0 and math.isfinite(self.area_m2)):
            raise ValueError(f"Facet.area_m2 must be positive, got {self.area_m2}")
        rs, rd = float(self.specular), float(self.diffuse)
        if not (0.0 <= rs and 0.0 <= rd and rs + rd <= 1.0):
            raise ValueError(
                f"need 0 <= specular, diffuse and specular + diffuse <= 1, got {rs}, {rd}"
            )

    @property
    def absorbed(self) -> float:
        """Absorptivity 1 - ρs - ρd."""
        return 1.0 - self.specular - self.diffuse


def box_facets(
    size_m=BUS_SIZE_M,
    cp_offset_m=DEFAULT_CP_OFFSET_M,
    specular: float = DEFAULT_SPECULAR,
    diffuse: float = DEFAULT_DIFFUSE,
) -> tuple[Facet, ...]:
    """The six faces of a box of edges ``size_m`` (body x, y, z) whose geometric centre is at
    ``cp_offset_m`` from the centre of mass (body axes; a CoM offset of ``-cp_offset_m``).

    Order: +x, -x, +y, -y, +z, -z.

    >>> [round(f.area_m2, 4) for f in box_facets()]
    [0.2368, 0.2368, 0.2368, 0.2368, 0.1024, 0.1024]
    """
    s = _triple(size_m, "size_m")
    if min(s) <= 0.0:
        raise ValueError(f"box edges must be positive, got {s}")
    o = _triple(cp_offset_m, "cp_offset_m")
    facets = []
    for k in range(3):
        area = s[(k + 1) % 3] * s[(k + 2) % 3]
        for sign in (1.0, -1.0):
            n = [0.0, 0.0, 0.0]
            n[k] = sign
            c = list(o)
            c[k] += sign * 0.5 * s[k]
            facets.append(Facet(tuple(n), area, tuple(c), specular, diffuse))
    return tuple(facets)


# ---- aerodynamic -----------------------------------------------------------------------


def v_rel_eci_mps(r_eci_m, v_eci_mps, pole_eci=(0.0, 0.0, 1.0)) -> np.ndarray:
    """Velocity relative to an atmosphere co-rotating with the Earth, ECI (m/s):
    ``v - ω⊕ × r`` with ω⊕ = ``W_EARTH_ERA_RADPS`` about ``pole_eci`` (Vallado 4th ed.
    §8.6.2). The default pole is the GCRF z axis; ``frames.pole_eci(epoch)`` is the CIP,
    0.36 deg from it in 2026, which changes v_rel by ~3 m/s (0.04 %). Winds are neglected.
    """
    _unit(pole_eci, "pole_eci")  # raises for a zero or non-finite pole
    return _v_rel(np.array(_triple(r_eci_m, "r_eci_m")),
                  np.array(_triple(v_eci_mps, "v_eci_mps")),
                  np.array(_triple(pole_eci, "pole_eci")))


@njit(cache=True)
def _v_rel(r, v, pole):
    """`v_rel_eci_mps`, compiled (the pole normalised here, as `_unit` does)."""
    n = math.sqrt(pole[0] * pole[0] + pole[1] * pole[1] + pole[2] * pole[2])
    w0, w1, w2 = (W_EARTH_ERA_RADPS * (pole[0] / n), W_EARTH_ERA_RADPS * (pole[1] / n),
                  W_EARTH_ERA_RADPS * (pole[2] / n))
    return np.array([v[0] - (w1 * r[2] - w2 * r[1]), v[1] - (w2 * r[0] - w0 * r[2]),
                     v[2] - (w0 * r[1] - w1 * r[0])])


def aero_wrench_body(facets, v_rel_body_mps, rho_kgpm3: float, cd: float = CD_DEFAULT):
    """Aerodynamic force (N) and torque about the CoM (N m), body axes; see the module
    docstring. ``v_rel_body_mps``: spacecraft velocity relative to the air, body axes."""
    vx, vy, vz = _triple(v_rel_body_mps, "v_rel_body_mps")
    return _aero_wrench(*facet_arrays(facets)[:3], vx, vy, vz, float(rho_kgpm3), float(cd))


@njit(cache=True)
def _aero_wrench(normals, areas, centres, vx, vy, vz, rho, cd):
    """`aero_wrench_body` on the facets as arrays (`facet_arrays`), compiled."""
    F = np.zeros(3)
    T = np.zeros(3)
    speed = math.sqrt(vx * vx + vy * vy + vz * vz)
    if speed == 0.0 or rho == 0.0:
        return F, T
    u0, u1, u2 = vx / speed, vy / speed, vz / speed
    q_dyn = 0.5 * rho * cd * speed * speed
    for i in range(areas.shape[0]):
        cos_t = normals[i, 0] * u0 + normals[i, 1] * u1 + normals[i, 2] * u2
        if cos_t <= 0.0:
            continue  # facing away from the flow
        s = -q_dyn * areas[i] * cos_t
        _add_force(F, T, centres[i], s * u0, s * u1, s * u2)
    return F, T


@njit(cache=True)
def _add_force(F, T, c, f0, f1, f2):
    """F += f and T += c × f (one facet's force at its centre c)."""
    F[0] += f0
    F[1] += f1
    F[2] += f2
    T[0] += c[1] * f2 - c[2] * f1
    T[1] += c[2] * f0 - c[0] * f2
    T[2] += c[0] * f1 - c[1] * f0


def aero_torque_body_Nm(
    facets, v_rel_body_mps, rho_kgpm3: float, cd: float = CD_DEFAULT
) -> np.ndarray:
    """Aerodynamic torque about the CoM, body axes (N m): ``Σ c × (-0.5 ρ Cd A v² cos θ v̂)``
    over the facets with ``cos θ = n̂·v̂ > 0`` (SMAD Table 11-9 per facet).

    >>> plate = (Facet((1.0, 0.0, 0.0), 1.0, (0.0, 0.1, 0.0)),)
    >>> aero_torque_body_Nm(plate, [7500.0, 0.0, 0.0], 1e-12, 2.0)  # 0.5 ρ Cd A V² d about z
    array([0.000e+00, 0.000e+00, 5.625e-06])
    """
    return aero_wrench_body(facets, v_rel_body_mps, rho_kgpm3, cd)[1]


# ---- solar radiation pressure ----------------------------------------------------------


def solar_pressure_Npm2(r_sat_eci_m, r_sun_eci_m, p_1au_Npm2: float = P_SRP_1AU_NPM2) -> float:
    """Radiation pressure at the spacecraft, ``P_1AU (1 AU / |r_sun - r_sat|)²`` (N/m²)."""
    return _solar_pressure(np.array(_triple(r_sat_eci_m, "r_sat_eci_m")),
                           np.array(_triple(r_sun_eci_m, "r_sun_eci_m")), float(p_1au_Npm2),
                           2.0)


@njit(cache=True)
def _solar_pressure(r_sat, r_sun, p_1au, two):
    """`solar_pressure_Npm2`, compiled. ``two`` is 2.0, an argument so that the squares stay
    libm's ``pow`` as in Python (a constant exponent would be compiled into products)."""
    d = r_sun - r_sat
    return p_1au * AU_M * AU_M / (math.pow(d[0], two) + math.pow(d[1], two)
                                  + math.pow(d[2], two))


def srp_wrench_body(
    facets, sun_body_unit, sunlit_fraction: float, p_srp_Npm2: float = P_SRP_1AU_NPM2
):
    """Solar-radiation force (N) and torque about the CoM (N m), body axes; see the module
    docstring. ``sun_body_unit``: direction from the spacecraft to the Sun, body axes
    (normalised here); ``sunlit_fraction`` ν in [0, 1]; ``p_srp_Npm2`` the pressure there."""
    nu = float(sunlit_fraction)
    if not 0.0 <= nu <= 1.0:
        raise ValueError(f"sunlit_fraction must be in [0, 1], got {sunlit_fraction}")
    if nu == 0.0:
        return np.zeros(3), np.zeros(3)
    s0, s1, s2 = _unit(sun_body_unit, "sun_body_unit")
    return _srp_wrench(*facet_arrays(facets), s0, s1, s2, nu, float(p_srp_Npm2))


@njit(cache=True)
def _srp_wrench(normals, areas, centres, specular, diffuse, s0, s1, s2, nu, p_srp):
    """`srp_wrench_body` on the facets as arrays, ŝ a unit vector and ν > 0, compiled."""
    F = np.zeros(3)
    T = np.zeros(3)
    for i in range(areas.shape[0]):
        n0, n1, n2 = normals[i, 0], normals[i, 1], normals[i, 2]
        cos_t = n0 * s0 + n1 * s1 + n2 * s2
        if cos_t <= 0.0:
            continue  # not lit
        k = -nu * p_srp * areas[i] * cos_t
        a_s = k * (1.0 - specular[i])
        a_n = k * 2.0 * (specular[i] * cos_t + diffuse[i] / 3.0)
        _add_force(F, T, centres[i], a_s * s0 + a_n * n0, a_s * s1 + a_n * n1,
                   a_s * s2 + a_n * n2)
    return F, T


def srp_torque_body_Nm(
    facets, sun_body_unit, sunlit_fraction: float, p_srp_Npm2: float = P_SRP_1AU_NPM2
) -> np.ndarray:
    """Solar-radiation-pressure torque about the CoM, body axes (N m); zero in umbra and
    linear in the sunlit fraction (Montenbruck & Gill §3.4.1 facet force, see module)."""
    return srp_wrench_body(facets, sun_body_unit, sunlit_fraction, p_srp_Npm2)[1]


# ---- residual dipole -------------------------------------------------------------------


def residual_dipole_torque_body_Nm(m_residual_body_Am2, b_body_T) -> np.ndarray:
    """``τ = m × B`` (N m) of the spacecraft's residual dipole in the geomagnetic field,
    body axes (SMAD Table 11-9: T = D B when m ⟂ B).

    >>> residual_dipole_torque_body_Nm([1.0, 0.0, 0.0], [0.0, 3e-5, 0.0])
    array([0.e+00, 0.e+00, 3.e-05])
    """
    return compiled.cross3(np.array(_triple(m_residual_body_Am2, "m_residual_body_Am2")),
                           np.array(_triple(b_body_T, "b_body_T")))


# ---- all three, for the loop -----------------------------------------------------------


@dataclass(frozen=True)
class DisturbanceConfig:
    """Surface model, coefficients and switches for ``disturbance_torques``."""

    facets: tuple[Facet, ...] = field(default_factory=box_facets)
    cd: float = CD_DEFAULT
    p_srp_1au_Npm2: float = P_SRP_1AU_NPM2
    residual_dipole_body_Am2: tuple[float, float, float] = DEFAULT_RESIDUAL_DIPOLE_BODY_AM2
    aero_on: bool = True
    srp_on: bool = True
    residual_dipole_on: bool = True
    atmosphere: ExponentialAtmosphereConfig = DEFAULT_ATMOSPHERE
    eclipse: EclipseConfig = DEFAULT_ECLIPSE

    def __post_init__(self):
        object.__setattr__(self, "facets", tuple(self.facets))
        if not all(isinstance(f, Facet) for f in self.facets):
            raise ValueError("DisturbanceConfig.facets must be Facet objects")
        object.__setattr__(
            self,
            "residual_dipole_body_Am2",
            _triple(self.residual_dipole_body_Am2, "residual_dipole_body_Am2"),
        )
        if not (self.cd >= 0.0 and self.p_srp_1au_Npm2 >= 0.0):
            raise ValueError(
                f"cd and p_srp_1au_Npm2 must be >= 0, got {self.cd}, {self.p_srp_1au_Npm2}"
            )


@dataclass(frozen=True)
class DisturbanceTorques:
    """The three disturbance torques (N m, body axes) and the inputs worth logging."""

    aero_body_Nm: np.ndarray
    srp_body_Nm: np.ndarray
    residual_dipole_body_Nm: np.ndarray
    rho_kgpm3: float
    sunlit_fraction: float

    @property
    def total_body_Nm(self) -> np.ndarray:
        return self.aero_body_Nm + self.srp_body_Nm + self.residual_dipole_body_Nm


def disturbance_torques(
    config: DisturbanceConfig,
    r_eci_m,
    v_eci_mps,
    q_eci_body,
    r_sun_eci_m,
    b_body_T,
    h_m: float,
    pole_eci=(0.0, 0.0, 1.0),
) -> DisturbanceTorques:
    """Evaluate aerodynamic, solar-pressure and residual-dipole torques at one instant.

    Inputs: spacecraft ECI state (m, m/s), attitude ``q_eci_body``, Sun position
    (``sun.sun_eci_m``), true field in body axes (T), height above the ellipsoid (m) for the
    density, and optionally the Earth's pole in ECI (``frames.pole_eci``) for the
    co-rotating atmosphere. Switched-off torques are zero. One compiled call
    (`_torques`) of the functions above, in the same arithmetic
    (tests/test_disturbance_kernels.py holds it to their Python definitions bit for bit).
    """
    vectors = [np.asarray(x, dtype=float) for x in
               (r_eci_m, v_eci_mps, q_eci_body, r_sun_eci_m, b_body_T, pole_eci)]
    if [x.shape for x in vectors] != _SHAPES:
        raise ValueError("disturbance_torques needs 3-vectors r, v, r_sun, b, pole and a "
                         f"quaternion q, got shapes {[x.shape for x in vectors]}")
    aero, srp, dip, rho, nu, status = _torques(*config_args(config), *vectors, float(h_m),
                                               2.0)
    raise_for_status(status, config, vectors, h_m)
    return DisturbanceTorques(aero, srp, dip, rho, nu)


def raise_for_status(status: int, config: DisturbanceConfig, vectors: list, h_m: float
                     ) -> None:
    """The error `_torques`'s status stands for, if any (vectors: r, v, q, r_sun, b, pole)."""
    if status == _NOT_FINITE:
        raise ValueError(f"disturbance_torques needs finite inputs, got {vectors}, h {h_m}")
    if status == _BAD_ALTITUDE:
        raise ValueError(f"altitude must be finite and >= 0 m, got {h_m!r}")
    if status == _INSIDE_EARTH:
        sunlit_fraction(vectors[0], vectors[3], config.eclipse)  # raises, saying where


_SHAPES = [(3,), (3,), (4,), (3,), (3,), (3,)]
_NOT_FINITE, _BAD_ALTITUDE, _INSIDE_EARTH = 1, 2, 3  # `_torques`'s status
_ARGS: dict[int, tuple] = {}


def config_args(config: DisturbanceConfig) -> tuple:
    """The config's arguments of `_torques`, kept per config object."""
    hit = _ARGS.get(id(config))
    if hit is None or hit[0] is not config:
        if len(_ARGS) > 16:
            _ARGS.clear()
        hit = _ARGS[id(config)] = (config, (
            *facet_arrays(config.facets), config.cd, config.p_srp_1au_Npm2,
            np.array(config.residual_dipole_body_Am2), config.aero_on, config.srp_on,
            config.residual_dipole_on, config.atmosphere.density_scale, BANDS_ARRAY,
            *shadow_kernel_args(config.eclipse)))
    return hit[1]


def facet_arrays(facets) -> tuple[np.ndarray, ...]:
    """The facets as read-only arrays for the compiled models: normals (n, 3), areas (n,),
    centres (n, 3), specular (n,), diffuse (n,)."""
    return _facet_arrays(tuple(facets))


@functools.lru_cache(maxsize=64)
def _facet_arrays(facets: tuple[Facet, ...]) -> tuple[np.ndarray, ...]:
    out = (np.array([f.normal_body for f in facets], dtype=float).reshape(-1, 3),
           np.array([f.area_m2 for f in facets], dtype=float),
           np.array([f.centre_body_m for f in facets], dtype=float).reshape(-1, 3),
           np.array([f.specular for f in facets], dtype=float),
           np.array([f.diffuse for f in facets], dtype=float))
    for a in out:
        a.flags.writeable = False
    return out


@njit(cache=True)
def _torques(normals, areas, centres, specular, diffuse, cd, p_srp_1au, m_res, aero_on,
             srp_on, dipole_on, density_scale, bands, conical, r_sun_radius_m, r_earth_m,
             r, v, q, r_sun, b_body, pole, h, two):
    """`disturbance_torques` compiled: (aero, srp, dipole torques, ρ, ν, status), status 0,
    or `_NOT_FINITE`, `_BAD_ALTITUDE`, `_INSIDE_EARTH` with nothing evaluated. ``two`` is
    2.0, an argument so that the solar pressure's squares stay libm's ``pow`` as in Python
    (a constant exponent would be compiled into a product, which rounds differently)."""
    zero = np.zeros(3)
    finite = math.isfinite(h)
    for x in (r, v, r_sun, b_body, pole):
        finite = finite and math.isfinite(x[0]) and math.isfinite(x[1]) \
            and math.isfinite(x[2])
    for c in q:
        finite = finite and math.isfinite(c)
    if not finite:
        return zero, zero, zero, 0.0, 0.0, _NOT_FINITE
    if aero_on and not h >= 0.0:
        return zero, zero, zero, 0.0, 0.0, _BAD_ALTITUDE
    nu = sunlit_fraction_of(r, r_sun, conical, r_sun_radius_m, r_earth_m)
    if nu < 0.0:
        return zero, zero, zero, 0.0, 0.0, _INSIDE_EARTH
    R_body_eci = compiled.q_to_R(q).T
    rho = band_density(h, density_scale, bands) if aero_on else 0.0
    aero = zero
    if aero_on:
        v_rel_body = R_body_eci @ _v_rel(r, v, pole)
        aero = _aero_wrench(normals, areas, centres, v_rel_body[0], v_rel_body[1],
                            v_rel_body[2], rho, cd)[1]
    srp = zero
    if srp_on and nu > 0.0:
        p = _solar_pressure(r, r_sun, p_srp_1au, two)
        s = R_body_eci @ (r_sun - r)
        n = math.sqrt(s[0] * s[0] + s[1] * s[1] + s[2] * s[2])
        srp = _srp_wrench(normals, areas, centres, specular, diffuse, s[0] / n, s[1] / n,
                          s[2] / n, nu, p)[1]
    dip = compiled.cross3(m_res, b_body) if dipole_on else zero  # the residual dipole's
    return aero, srp, dip, rho, nu, 0
