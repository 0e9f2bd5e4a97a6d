"""Earth shadow (truth side): the fraction of the solar disc a satellite sees, in [0, 1].

Two models, chosen by ``EclipseConfig.model``:

- ``ShadowModel.CONICAL`` (default) — Montenbruck & Gill, *Satellite Orbits* (2000),
  §3.4.2 "Shadow function", p. 80-81: the Sun and the Earth seen from the satellite are
  discs of apparent radii ``a = asin(R_sun/|r_sun - r|)`` and ``b = asin(R_earth/|r|)``,
  their centres ``c = acos(-r·(r_sun - r) / (|r| |r_sun - r|))`` apart; the visible
  fraction is

  * 1 if ``c >= a + b`` (no occultation),
  * 0 if ``c <= b - a`` (umbra, total occultation),
  * ``1 - b²/a²`` if ``c <= a - b`` (annular; only far beyond the Earth's umbra tip),
  * else ``1 - A/(π a²)`` with the overlap area of the two discs
    ``A = a² acos(x/a) + b² acos((c - x)/b) - c y``,
    ``x = (c² + a² - b²)/(2c)``, ``y = sqrt(a² - x²)`` (penumbra).

  The umbra and penumbra boundaries are the cones tangent to both spheres, the same as
  Vallado 4th ed. Algorithm 34 "SHADOW" (half-angles 0.264121687 and 0.269007205 deg).
  The overlap area treats the two discs as plane circles in angle space; across the
  0.27 deg solar disc the Earth's limb is straight to ~1e-3 of the fraction.
- ``ShadowModel.CYLINDRICAL`` — the shadow is the cylinder of radius R_earth behind the
  Earth along the Sun direction (Montenbruck & Gill §3.4.2; Vallado Algorithm 34 in its
  cylindrical form): 0 inside, 1 outside, no penumbra.

Both use a spherical Earth of the WGS-84 equatorial radius and no atmosphere: the polar
radius is 21 km smaller and the atmosphere absorbs and refracts sunlight up to ~50 km
above the surface, each moving the shadow entry and exit by up to a few seconds in LEO.
Positions are geocentric in any common inertial frame (the bench passes ECI = GCRF).
"""

import enum
import math
from dataclasses import dataclass

import numpy as np

from bench.astro.constants import R_EARTH_M
from bench.astro.vector import floats
from bench.jit import njit

# Solar radius, m (Vallado 4th ed., Appendix D / Algorithm 34: 696 000 km). The IAU 2015
# nominal value 695 700 km shortens the LEO penumbra by 0.04 %.
R_SUN_M = 6.96e8


class ShadowModel(enum.Enum):
    """Which Earth-shadow geometry ``sunlit_fraction`` uses."""

    CONICAL = "conical"
    CYLINDRICAL = "cylindrical"


@dataclass(frozen=True)
class EclipseConfig:
    """Shadow model and the radii it uses (m)."""

    model: ShadowModel = ShadowModel.CONICAL
    r_sun_m: float = R_SUN_M
    r_earth_m: float = R_EARTH_M

    def __post_init__(self):
        if not isinstance(self.model, ShadowModel):
            raise ValueError(f"EclipseConfig.model must be a ShadowModel, got {self.model!r}")
        if not (self.r_sun_m > 0.0 and self.r_earth_m > 0.0):
            raise ValueError(f"radii must be positive, got {self.r_sun_m}, {self.r_earth_m}")


DEFAULT_ECLIPSE = EclipseConfig()


def _vec(v) -> tuple[float, float, float]:
    x, y, z = floats(v)
    return x, y, z


def sunlit_fraction_conical(
    r_sat_m, r_sun_m, r_sun_radius_m: float = R_SUN_M, r_earth_m: float = R_EARTH_M
) -> float:
    """Visible fraction of the solar disc, conical (umbra + penumbra) model; see the module
    docstring (Montenbruck & Gill 2000, §3.4.2). ``r_sat_m``, ``r_sun_m``: geocentric (m).

    >>> sunlit_fraction_conical([-6878137.0, 0.0, 0.0], [1.496e11, 0.0, 0.0])  # behind Earth
    0.0
    """
    sx, sy, sz = _vec(r_sat_m)
    px, py, pz = _vec(r_sun_m)
    return _checked(_conical(sx, sy, sz, px, py, pz, float(r_sun_radius_m), float(r_earth_m)),
                    sx, sy, sz)


def _checked(nu: float, sx: float, sy: float, sz: float) -> float:
    if nu < 0.0:
        rs = math.sqrt(sx * sx + sy * sy + sz * sz)
        raise ValueError(f"satellite inside the Earth (|r| = {rs:.1f} m)")
    return nu


@njit(cache=True)
def _conical(sx, sy, sz, px, py, pz, r_sun_radius_m, r_earth_m):
    """`sunlit_fraction_conical` from components, compiled; -1 for a satellite inside the
    Earth."""
    dx, dy, dz = px - sx, py - sy, pz - sz  # satellite -> Sun
    rs = math.sqrt(sx * sx + sy * sy + sz * sz)
    rd = math.sqrt(dx * dx + dy * dy + dz * dz)
    if rs <= r_earth_m:
        return -1.0
    a = math.asin(min(1.0, r_sun_radius_m / rd))
    b = math.asin(r_earth_m / rs)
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
    area = (
        a * a * math.acos(max(-1.0, min(1.0, x / a)))
        + b * b * math.acos(max(-1.0, min(1.0, (c - x) / b)))
        - c * y
    )
    return min(1.0, max(0.0, 1.0 - area / (math.pi * a * a)))


def sunlit_fraction_cylindrical(r_sat_m, r_sun_m, r_earth_m: float = R_EARTH_M) -> float:
    """1 or 0: cylindrical shadow of radius ``r_earth_m`` behind the Earth, along the
    Earth -> Sun direction (Montenbruck & Gill 2000, §3.4.2)."""
    return _cylindrical(*_vec(r_sat_m), *_vec(r_sun_m), float(r_earth_m))


@njit(cache=True)
def _cylindrical(sx, sy, sz, px, py, pz, r_earth_m):
    """`sunlit_fraction_cylindrical` from components, compiled."""
    s = np.array([px, py, pz])
    s /= math.sqrt(s @ s)
    r = np.array([sx, sy, sz])
    along = r @ s
    if along >= 0.0:
        return 1.0
    perp2 = r @ r - along * along
    return 0.0 if perp2 < r_earth_m * r_earth_m else 1.0


def shadow_kernel_args(config: "EclipseConfig") -> tuple[bool, float, float]:
    """(conical?, Sun radius, Earth radius) of ``config`` for `sunlit_fraction_of`."""
    return config.model is ShadowModel.CONICAL, float(config.r_sun_m), float(config.r_earth_m)


@njit(cache=True)
def sunlit_fraction_of(r_sat_m, r_sun_m, conical, r_sun_radius_m, r_earth_m):
    """`sunlit_fraction` in compiled code (arguments from `shadow_kernel_args`); -1 for a
    satellite inside the Earth in the conical model."""
    if conical:
        return _conical(r_sat_m[0], r_sat_m[1], r_sat_m[2], r_sun_m[0], r_sun_m[1], r_sun_m[2],
                        r_sun_radius_m, r_earth_m)
    return _cylindrical(r_sat_m[0], r_sat_m[1], r_sat_m[2], r_sun_m[0], r_sun_m[1], r_sun_m[2],
                        r_earth_m)


def sunlit_fraction(r_sat_eci_m, r_sun_eci_m, config: EclipseConfig = DEFAULT_ECLIPSE) -> float:
    """Fraction of the solar disc visible from the satellite, 0 (umbra) to 1 (full Sun).

    ``r_sat_eci_m``: satellite position, ``r_sun_eci_m``: Sun position (``sun.sun_eci_m``),
    both geocentric ECI, m. The model is ``config.model`` (conical by default).

    >>> sunlit_fraction([6878137.0, 0.0, 0.0], [1.496e11, 0.0, 0.0])  # Sun side
    1.0
    """
    if config.model is ShadowModel.CYLINDRICAL:
        return sunlit_fraction_cylindrical(r_sat_eci_m, r_sun_eci_m, config.r_earth_m)
    return sunlit_fraction_conical(r_sat_eci_m, r_sun_eci_m, config.r_sun_m, config.r_earth_m)
