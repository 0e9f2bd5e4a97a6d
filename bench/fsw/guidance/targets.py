"""Pointing targets: the attitude a target asks for, from the geometry it is given.

A target is a ground command (a scenario ``target`` event) with one of four kinds:

- ``lvlh``: nadir hold, ``q_eci_ref = q_eci_lvlh ⊗ q_lvlh_body`` with an optional fixed
  offset ``euler321_deg`` (3-2-1 angles of the body from LVLH; default none: imagers nadir);
- ``inertial``: a fixed ``q_eci_body`` (scalar first) or ``euler321_deg`` from the ECI axes;
- ``sun``: the body axis ``axis_body`` (default −z, the face opposite the imagers: never the
  imager boresight) on the Sun, body +y (+x if the axis is near ±y) as close as possible to
  LVLH +y (−orbit normal). With −z on the Sun the star tracker (30° from −z) sits on the edge
  of its own 30° sun exclusion;
- ``cubesat``: the imager boresight (+z) on the line of sight to the CubeSat, body −y as
  close as possible to the zenith, which turns the star tracker (boresight (0, −0.5, −0.866),
  30° from −z towards −y) 30° above the horizon whenever the CubeSat is off the vertical,
  clear of the Earth's limb.

The same functions serve the flight software (with its onboard position, ephemeris and
relative-navigation estimate) and the bench's truth reference (with the true ones).
"""

import math
from dataclasses import dataclass, field

import numpy as np

from bench.astro import compiled
from bench.astro.frames import R_eci_lvlh
from bench.astro.quaternion import R_to_q, q_from_euler321, q_normalize
from bench.astro.vector import cross3

KINDS = ("lvlh", "inertial", "sun", "cubesat")
DEG = math.pi / 180.0
BORESIGHT_BODY = np.array([0.0, 0.0, 1.0])  # imagers and sun sensor (nadir face)
_KEYS = {"lvlh": {"euler321_deg"}, "inertial": {"q_eci_body", "euler321_deg"},
         "sun": {"axis_body"}, "cubesat": set()}


@dataclass(frozen=True)
class PointingTarget:
    kind: str = "lvlh"
    q_fixed: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0, 0.0]))
    # lvlh: q_lvlh_body offset; inertial: q_eci_body
    axis_body: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, -1.0]))  # sun

    @classmethod
    def parse(cls, kind: str, value: dict | None) -> "PointingTarget":
        """From a target event (``target = kind``, ``value = {...}``); ValueError names the
        bad key."""
        if kind not in KINDS:
            raise ValueError(f"target: expected one of {', '.join(KINDS)}, got {kind!r}")
        value = {} if value is None else value
        if not isinstance(value, dict):
            raise ValueError("value: expected a table of the target's parameters")
        extra = set(value) - _KEYS[kind]
        if extra:
            allowed = ", ".join(sorted(_KEYS[kind])) or "none"
            raise ValueError(f"value.{sorted(extra)[0]}: unknown for a {kind} target; "
                             f"expected {allowed}")
        q = np.array([1.0, 0.0, 0.0, 0.0])
        if "q_eci_body" in value and "euler321_deg" in value:
            raise ValueError("value: give q_eci_body or euler321_deg, not both")
        if "euler321_deg" in value:
            e = _vector(value["euler321_deg"], 3, "value.euler321_deg") * DEG
            q = q_from_euler321(*e)
        if "q_eci_body" in value:
            q = _vector(value["q_eci_body"], 4, "value.q_eci_body")
            if not 0.5 < float(np.linalg.norm(q)) < 2.0:
                raise ValueError("value.q_eci_body: expected a unit quaternion (w, x, y, z)")
            q = q_normalize(q)
        if kind == "inertial" and not value:
            raise ValueError("value: an inertial target needs q_eci_body or euler321_deg")
        axis = np.array([0.0, 0.0, -1.0])
        if "axis_body" in value:
            axis = _vector(value["axis_body"], 3, "value.axis_body")
            n = float(np.linalg.norm(axis))
            if not n > 0.0:
                raise ValueError("value.axis_body: expected a non-zero vector")
            axis = axis / n
            if axis @ BORESIGHT_BODY > math.cos(30.0 * DEG):
                raise ValueError("value.axis_body: the imager boresight (+z) must not be "
                                 "pointed at the Sun; expected an axis > 30 deg from +z")
        return cls(kind, q, axis)


def _vector(x, n: int, name: str) -> np.ndarray:
    try:
        v = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected {n} numbers") from None
    if v.shape != (n,) or not np.all(np.isfinite(v)):
        raise ValueError(f"{name}: expected {n} finite numbers")
    return v


def two_axis_attitude(primary_body: np.ndarray, primary_eci: np.ndarray,
                      secondary_body: np.ndarray, secondary_eci: np.ndarray) -> np.ndarray:
    """``q_eci_body`` with ``primary_body`` exactly on ``primary_eci`` and ``secondary_body``
    as close as the constraint allows to ``secondary_eci`` (TRIAD with the primary pair
    exact: Markley & Crassidis, *Fundamentals of Spacecraft Attitude Determination and
    Control*, 2014, §5.2.3). If the two inertial directions are parallel any perpendicular
    secondary is taken."""
    def triad(a, b):
        a = a / np.linalg.norm(a)
        c = cross3(a, b)
        nc = float(np.linalg.norm(c))
        if nc < 1e-9:  # degenerate: any direction perpendicular to a
            e = np.zeros(3)
            e[int(np.argmin(np.abs(a)))] = 1.0
            c = cross3(a, e)
            nc = float(np.linalg.norm(c))
        c = c / nc
        return np.column_stack((a, c, cross3(a, c)))
    R = triad(np.asarray(primary_eci, float), np.asarray(secondary_eci, float)) @ \
        triad(np.asarray(primary_body, float), np.asarray(secondary_body, float)).T
    return R_to_q(R)


def reference_attitude(target: PointingTarget, r_eci_m: np.ndarray, v_eci_mps: np.ndarray,
                       sun_eci_unit: np.ndarray | None = None,
                       los_eci_unit: np.ndarray | None = None) -> np.ndarray:
    """``q_eci_ref`` the target asks for, from the position/velocity (LVLH), the Sun's unit
    vector (sun) and the line of sight to the CubeSat from the imager (cubesat)."""
    if target.kind == "lvlh":  # compiled: the same doubles as the steps of the other kinds
        r, v = np.asarray(r_eci_m, dtype=float), np.asarray(v_eci_mps, dtype=float)
        if r.shape != (3,) or v.shape != (3,):
            raise ValueError(f"reference_attitude needs 3-vectors, got {r.shape}, {v.shape}")
        return compiled.lvlh_attitude(r, v, target.q_fixed)
    R_lvlh = R_eci_lvlh(r_eci_m, v_eci_mps)
    if target.kind == "inertial":
        return target.q_fixed
    if target.kind == "sun":
        # secondary: body +y (body +x if the Sun axis is near ±y) towards LVLH +y
        y = np.array([0.0, 1.0, 0.0])
        second = y if abs(float(target.axis_body @ y)) < 0.9 else np.array([1.0, 0.0, 0.0])
        return two_axis_attitude(target.axis_body, sun_eci_unit, second, R_lvlh[:, 1])
    return two_axis_attitude(BORESIGHT_BODY, los_eci_unit, np.array([0.0, -1.0, 0.0]),
                             -R_lvlh[:, 2])
