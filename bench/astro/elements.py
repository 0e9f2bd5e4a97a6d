"""Classical (Keplerian) orbital elements <-> ECI position and velocity, elliptic orbits."""

import math
from dataclasses import dataclass

import numpy as np

from bench.astro.constants import MU_EARTH_M3PS2, R_EARTH_M

_TWO_PI = 2.0 * math.pi
# Below these, the orbit is treated as circular / equatorial (see rv_to_coe).
E_CIRCULAR = 1e-11
I_EQUATORIAL_RAD = 1e-11


@dataclass(frozen=True)
class ClassicalElements:
    """Osculating elements of an elliptic orbit, SI: semi-major axis (m), eccentricity
    [0, 1), inclination, RAAN, argument of periapsis and true anomaly (rad), in ECI."""

    a_m: float
    e: float
    i_rad: float
    raan_rad: float
    argp_rad: float
    nu_rad: float

    def __post_init__(self):
        vals = (self.a_m, self.e, self.i_rad, self.raan_rad, self.argp_rad, self.nu_rad)
        if not all(math.isfinite(x) for x in vals):
            raise ValueError(f"non-finite orbital elements {self!r}")
        if not self.a_m > 0.0:
            raise ValueError(f"semi-major axis must be > 0 (elliptic orbit), got {self.a_m} m")
        if not 0.0 <= self.e < 1.0:
            raise ValueError(f"eccentricity must be in [0, 1) (elliptic orbit), got {self.e}")

    @property
    def p_m(self) -> float:
        """Semi-latus rectum p = a (1 - e²), m."""
        return self.a_m * (1.0 - self.e * self.e)


def _R_eci_pqw(raan: float, inc: float, argp: float) -> np.ndarray:
    """Perifocal -> ECI: R3(-Ω) R1(-i) R3(-ω) (passive elementary rotations), i.e. the
    active rotation Rz(Ω) Rx(i) Rz(ω) (Vallado 4th ed. Algorithm 10, COE2RV)."""
    cO, sO = math.cos(raan), math.sin(raan)
    ci, si = math.cos(inc), math.sin(inc)
    cw, sw = math.cos(argp), math.sin(argp)
    return np.array(
        [
            [cO * cw - sO * sw * ci, -cO * sw - sO * cw * ci, sO * si],
            [sO * cw + cO * sw * ci, -sO * sw + cO * cw * ci, -cO * si],
            [sw * si, cw * si, ci],
        ]
    )


def coe_to_rv(coe: ClassicalElements, mu: float = MU_EARTH_M3PS2) -> tuple[np.ndarray, np.ndarray]:
    """Elements -> ``(r_eci_m, v_eci_mps)``. Paper Eqs. 37-38 corrected (DESIGN §5), as
    Vallado 4th ed. Algorithm 10 (COE2RV):

    ``r_pqw = p/(1 + e cos ν) [cos ν, sin ν, 0]``, ``v_pqw = √(μ/p) [-sin ν, e + cos ν, 0]``,
    p = a(1 - e²), rotated to ECI by R3(-Ω) R1(-i) R3(-ω). (The paper prints R3(+Ω), R3(+ω)
    and a garbled velocity.)

    >>> r, v = coe_to_rv(ClassicalElements(7000e3, 0.0, 0.0, 0.0, 0.0, 0.0))
    >>> r.tolist(), np.round(v, 3).tolist()
    ([7000000.0, 0.0, 0.0], [0.0, 7546.053, 0.0])
    """
    p = coe.p_m
    c, s = math.cos(coe.nu_rad), math.sin(coe.nu_rad)
    r_pqw = (p / (1.0 + coe.e * c)) * np.array([c, s, 0.0])
    v_pqw = math.sqrt(mu / p) * np.array([-s, coe.e + c, 0.0])
    R = _R_eci_pqw(coe.raan_rad, coe.i_rad, coe.argp_rad)
    return R @ r_pqw, R @ v_pqw


def _angle(from_u: np.ndarray, to_u: np.ndarray, normal_u: np.ndarray) -> float:
    """Angle in [0, 2π) from one in-plane direction to another, positive about normal_u."""
    return math.atan2(float(np.cross(from_u, to_u) @ normal_u), float(from_u @ to_u)) % _TWO_PI


def rv_to_coe(r_eci_m, v_eci_mps, mu: float = MU_EARTH_M3PS2) -> ClassicalElements:
    """``(r_eci_m, v_eci_mps)`` -> elements, Vallado 4th ed. Algorithm 9 (RV2COE), with
    atan2 for every angle instead of acos plus quadrant checks.

    Special cases use Vallado's alternate angles stored in the six fields, so that
    ``coe_to_rv(rv_to_coe(r, v))`` always returns (r, v):

    - circular (e < 1e-11): argp = 0 and nu = argument of latitude u (from the node);
    - equatorial (i < 1e-11 or π - i < 1e-11): raan = 0 and argp = true longitude of
      periapsis measured from ECI x in the direction of motion;
    - circular equatorial: raan = argp = 0 and nu = true longitude λ_true.

    Raises ValueError if the orbit is not elliptic (e >= 1, a <= 0) or r ∥ v.
    """
    r = np.asarray(r_eci_m, dtype=float)
    v = np.asarray(v_eci_mps, dtype=float)
    rn = math.sqrt(float(r @ r))
    h = np.cross(r, v)
    hn = math.sqrt(float(h @ h))
    if not (rn > 0.0 and hn > 0.0):
        raise ValueError("rv_to_coe: r must be non-zero and not parallel to v (rectilinear)")
    h_u = h / hn
    e_vec = ((float(v @ v) - mu / rn) * r - float(r @ v) * v) / mu
    e = math.sqrt(float(e_vec @ e_vec))
    energy = 0.5 * float(v @ v) - mu / rn
    if e >= 1.0 or energy >= 0.0:
        raise ValueError(f"rv_to_coe: orbit is not elliptic (e = {e:.6g}, energy = {energy:.6g})")
    a = -mu / (2.0 * energy)
    inc = math.atan2(math.hypot(h[0], h[1]), h[2])

    equatorial = inc < I_EQUATORIAL_RAD or math.pi - inc < I_EQUATORIAL_RAD
    if equatorial:
        raan = 0.0
        node_u = np.array([1.0, 0.0, 0.0])
    else:
        n = np.array([-h[1], h[0], 0.0])  # z × h
        node_u = n / math.sqrt(float(n @ n))
        raan = math.atan2(node_u[1], node_u[0]) % _TWO_PI

    r_u = r / rn
    if e < E_CIRCULAR:
        return ClassicalElements(a, 0.0, inc, raan, 0.0, _angle(node_u, r_u, h_u))
    e_u = e_vec / e
    return ClassicalElements(a, e, inc, raan, _angle(node_u, e_u, h_u), _angle(e_u, r_u, h_u))


def circular_orbit(
    altitude_m: float, i_rad: float, raan_rad: float = 0.0, arg_lat_rad: float = 0.0
) -> ClassicalElements:
    """Elements of a circular orbit at ``altitude_m`` above R_EARTH_M (the WGS-84 equatorial
    radius); argp = 0 so ``nu_rad`` is the argument of latitude. Use ``coe_to_rv`` for r, v.
    """
    return ClassicalElements(R_EARTH_M + altitude_m, 0.0, i_rad, raan_rad, 0.0, arg_lat_rad)


def orbit_period_s(a_m: float, mu: float = MU_EARTH_M3PS2) -> float:
    """Keplerian period 2π √(a³/μ), s (Kepler's third law)."""
    if not a_m > 0.0:
        raise ValueError(f"semi-major axis must be > 0, got {a_m} m")
    return _TWO_PI * math.sqrt(a_m**3 / mu)
