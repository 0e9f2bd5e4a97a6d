"""Reference frames: ECI (GCRF), ECEF (ITRS), geodetic WGS-84, NED and LVLH.

Definitions are in docs/conventions.md. ``R_a_b`` maps b-frame components to a-frame
components (``v_a = R_a_b @ v_b``). Two Earth-orientation models live here:

- truth: ``R_ecef_eci`` — IAU 2006/2000A precession-nutation, Earth rotation angle and
  polar motion (SOFA ``iauC2t06a``), from the epoch's TT and UT1;
- onboard: ``R_ecef_eci_gmst`` — the paper's Eq. 44 rotation R3(GMST) with the corrected
  GMST of Eqs. 41-43, and no precession-nutation (~0.36 deg off the truth in 2026).
"""

import math

import erfa
import numpy as np

from bench.astro import compiled, erfa_kernels
from bench.astro.constants import W_EARTH_ERA_RADPS, W_EARTH_RADPS
from bench.astro.gmst import gmst_paper_after_rad, gmst_paper_rad
from bench.astro.time import Epoch, erfa_call
from bench.astro.vector import cross3

# Angular velocity of the ITRS relative to the GCRS, in ITRS (ECEF) components, rad/s: the
# Earth-rotation-angle rate about the CIP (IERS Conventions 2010 Eq. 5.15). Precession-
# nutation adds < 1e-11 rad/s and polar motion less; both are neglected. Read-only.
w_ecef_eci_radps = np.array([0.0, 0.0, W_EARTH_ERA_RADPS])
w_ecef_eci_radps.flags.writeable = False

# The onboard GMST model's rotation rate (paper Eq. 43, corrected), same components.
w_ecef_eci_gmst_radps = np.array([0.0, 0.0, W_EARTH_RADPS])
w_ecef_eci_gmst_radps.flags.writeable = False


def R3(angle_rad: float) -> np.ndarray:
    """Passive rotation about z (Vallado ROT3): components in a frame turned by +angle."""
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])


def R_ecef_eci(epoch: Epoch, xp_rad: float = 0.0, yp_rad: float = 0.0) -> np.ndarray:
    """TRUTH rotation GCRF -> ITRS, ``r_ecef = R_ecef_eci @ r_eci`` (3x3).

    IAU 2006/2000A, CIO based: ``erfa.c2t06a(TT, UT1, xp, yp)`` (SOFA iauC2t06a; the
    CIO-based reduction of IERS Conventions 2010 ch. 5 and Vallado 4th ed. Example 3-14).
    Polar motion xp, yp (rad, IERS Bulletin A) default to 0; the celestial-pole offsets
    dX, dY (typically 0.1-0.3 mas, ~1 cm at LEO radius) are neglected.
    """
    tt1, tt2 = epoch.tt()
    u1, u2 = epoch.ut1()
    return np.asarray(erfa.c2t06a(tt1, tt2, u1, u2, xp_rad, yp_rad), dtype=float)


def pole_eci(epoch: Epoch) -> np.ndarray:
    """Unit vector of the ITRS z axis (the CIP, with no polar motion) in GCRF components;
    the J2 symmetry axis. ``= R_ecef_eci(epoch).T[:, 2]``."""
    return R_ecef_eci(epoch)[2, :].copy()


def R_ecef_eci_gmst(epoch: Epoch) -> np.ndarray:
    """ONBOARD rotation ECI -> ECEF: ``R3(GMST)``, paper Eq. 44 with the GMST of
    ``gmst.gmst_paper_rad`` (Eqs. 41-43 corrected). No precession, nutation or polar motion:
    it treats J2000 as the mean equator and equinox of date, an error of about 50 arcsec
    per year since 2000 (~0.36 deg in 2026)."""
    return R3(gmst_paper_rad(epoch))


def R_ecef_eci_gmst_after(epoch: Epoch, dt_s: float) -> np.ndarray:
    """``R_ecef_eci_gmst(epoch.plus_seconds(dt_s))``, with GMST in one compiled call
    (`gmst.gmst_paper_after_rad`): the onboard Earth model at a time since the epoch."""
    return compiled.R3(gmst_paper_after_rad(epoch, dt_s))


def to_rotating(R, w, r_in, v_in=None):
    """Inertial -> rotating frame with the rotation ``R`` (rotating <- inertial) and the
    rotating frame's rate ``w`` in its own components: ``r = R r_in`` and, with a velocity,
    ``(r, R v_in − w × r)`` (transport theorem)."""
    if v_in is None:
        return R @ np.asarray(r_in, dtype=float)
    return compiled.to_rotating(np.asarray(R, dtype=float), _vector(w), _vector(r_in),
                                _vector(v_in))


def from_rotating(R, w, r_in, v_in=None):
    """Rotating -> inertial, the inverse of `to_rotating`: ``r = Rᵀ r_in`` and, with a
    velocity, ``(r, Rᵀ (v_in + w × r_in))``."""
    r_in = np.asarray(r_in, dtype=float)
    if v_in is None:
        return R.T @ r_in
    return compiled.from_rotating(np.asarray(R, dtype=float), _vector(w), _vector(r_in),
                                  _vector(v_in))


def _vector(x) -> np.ndarray:
    """A float vector for the compiled functions (contiguous: numba's fast layout)."""
    return np.ascontiguousarray(x, dtype=float)


def _w_ecef_eci(epoch: Epoch, xp_rad: float, yp_rad: float) -> np.ndarray:
    """Earth rotation vector in ITRS components: along the CIP, which polar motion moves off
    the ITRS z axis by (xp, -yp) (SOFA iauPom00: CIP_itrs = W @ [0, 0, 1])."""
    if xp_rad == 0.0 and yp_rad == 0.0:
        return w_ecef_eci_radps
    W = erfa.pom00(xp_rad, yp_rad, erfa.sp00(*epoch.tt()))
    return W_EARTH_ERA_RADPS * np.asarray(W, dtype=float)[:, 2]


def eci_to_ecef(epoch: Epoch, r_eci_m, v_eci_mps=None, xp_rad: float = 0.0, yp_rad: float = 0.0):
    """GCRF -> ITRS (truth model). Returns ``r_ecef_m``, or ``(r_ecef_m, v_ecef_mps)`` when a
    velocity is given: ``v_ecef = R v_eci - ω × r_ecef`` (transport theorem), with ω the
    Earth-rotation-angle rate about the CIP (``w_ecef_eci_radps`` when xp = yp = 0). Checked
    against Vallado 4th ed. Example 3-14 (IAU-2006/2000 CIO reduction)."""
    R = R_ecef_eci(epoch, xp_rad, yp_rad)
    return to_rotating(R, _w_ecef_eci(epoch, xp_rad, yp_rad), r_eci_m, v_eci_mps)


def ecef_to_eci(epoch: Epoch, r_ecef_m, v_ecef_mps=None, xp_rad: float = 0.0, yp_rad: float = 0.0):
    """ITRS -> GCRF (truth model). Returns ``r_eci_m``, or ``(r_eci_m, v_eci_mps)`` when a
    velocity is given: ``v_eci = Rᵀ (v_ecef + ω × r_ecef)`` (inverse of ``eci_to_ecef``)."""
    R = R_ecef_eci(epoch, xp_rad, yp_rad)
    return from_rotating(R, _w_ecef_eci(epoch, xp_rad, yp_rad), r_ecef_m, v_ecef_mps)


def eci_to_ecef_gmst(epoch: Epoch, r_eci_m, v_eci_mps=None):
    """As ``eci_to_ecef`` with the ONBOARD model ``R_ecef_eci_gmst`` and the GMST rate."""
    return to_rotating(R_ecef_eci_gmst(epoch), w_ecef_eci_gmst_radps, r_eci_m, v_eci_mps)


def ecef_to_eci_gmst(epoch: Epoch, r_ecef_m, v_ecef_mps=None):
    """As ``ecef_to_eci`` with the ONBOARD model ``R_ecef_eci_gmst`` and the GMST rate."""
    return from_rotating(R_ecef_eci_gmst(epoch), w_ecef_eci_gmst_radps, r_ecef_m, v_ecef_mps)


def geodetic_to_ecef(lat_rad: float, lon_rad: float, h_m: float) -> np.ndarray:
    """WGS-84 geodetic latitude, east longitude (rad) and ellipsoidal height (m) -> ECEF
    position (m). SOFA ``iauGd2gc`` / ``iauGd2gce`` (n = 1, WGS84).

    >>> np.round(geodetic_to_ecef(0.0, 0.0, 0.0), 6) + 0.0
    array([6378137.,       0.,       0.])
    """
    return np.asarray(erfa.gd2gc(1, lon_rad, lat_rad, h_m), dtype=float)


def ecef_to_geodetic(r_ecef_m) -> tuple[float, float, float]:
    """ECEF position (m) -> WGS-84 ``(lat_rad, lon_rad, h_m)``, longitude in (-π, π].

    SOFA ``iauGc2gde`` (Fukushima 2006 closed form; exact to < 1 nm, finite at the poles
    and at the centre). Compare Vallado 4th ed. Algorithm 12. Called through
    `erfa_kernels` (the same C routine, without Python's ufunc machinery).
    """
    r = _vector(r_ecef_m)
    if r.shape == (3,):
        elong, phi, height, status = erfa_kernels.gc2gd(1, float(r[0]), float(r[1]),
                                                        float(r[2]))
        if status == 0:
            return phi, elong, height
    elong, phi, height = erfa_call("gc2gd", 1, r)  # raises as erfa does
    return float(phi), float(elong), float(height)


def R_ned_ecef(lat_rad: float, lon_rad: float) -> np.ndarray:
    """Rotation ECEF -> NED at geodetic (lat, lon): ``v_ned = R_ned_ecef @ v_ecef``.

    Rows are the North, East, Down unit vectors in ECEF components; Down is along the
    inward ellipsoid normal (not exactly -r̂ off the equator and poles). Equals the paper's
    Eq. 46, ``R2(-90°) R2(-lat) R3(lon)`` with passive elementary rotations.
    """
    sp, cp = math.sin(lat_rad), math.cos(lat_rad)
    sl, cl = math.sin(lon_rad), math.cos(lon_rad)
    return np.array(
        [
            [-sp * cl, -sp * sl, cp],
            [-sl, cl, 0.0],
            [-cp * cl, -cp * sl, -sp],
        ]
    )


def R_eci_lvlh(r_eci_m, v_eci_mps) -> np.ndarray:
    """Rotation LVLH -> ECI, ``v_eci = R_eci_lvlh @ v_lvlh``; columns are the LVLH axes in ECI.

    From the state, valid for any eccentricity (DESIGN §4, replacing the paper's Eq. 48,
    which swaps x and y): z = -r̂ (nadir), y = -(r × v)/|r × v| (negative orbit normal),
    x = y × z (along-track; equal to v̂ on a circular orbit).
    """
    r, v = _vector(r_eci_m), _vector(v_eci_mps)
    if r.shape != (3,) or v.shape != (3,):
        raise ValueError(f"R_eci_lvlh needs 3-vectors, got shapes {r.shape}, {v.shape}")
    return compiled.R_eci_lvlh(r, v)  # the same arithmetic, compiled (bench.astro.compiled)


def w_lvlh_eci_eci_radps(r_eci_m, v_eci_mps, a_eci_mps2=None) -> np.ndarray:
    """Angular velocity of LVLH relative to ECI, in ECI components (rad/s).

    ``ω = (r × v)/|r|²`` is the rotation about the orbit normal; it is exact for Keplerian
    motion. If the acceleration ``a_eci_mps2`` is given, the roll term from a force out of
    the orbit plane (which turns the orbit normal) is added: ``+ (|r| (a·ĥ)/|h|) r̂``
    (Schaub & Junkins, Hill-frame kinematics). For J2 in LEO that term is ~1e-6 rad/s.
    """
    r = np.asarray(r_eci_m, dtype=float)
    h = cross3(r, np.asarray(v_eci_mps, dtype=float))
    r2 = float(r @ r)
    w = h / r2
    if a_eci_mps2 is not None:
        nh = math.sqrt(float(h @ h))
        a_h = float(np.asarray(a_eci_mps2, dtype=float) @ h) / nh
        w = w + (a_h / nh) * r  # |r| a_h/|h| * r̂
    return w
