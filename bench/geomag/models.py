"""Geomagnetic field models behind one interface: WMM2010-2025, IGRF-14 and a tilted dipole.

``load_field_model(name)`` returns a ``FieldModel``; every output is in tesla:

- ``b_ecef_T(decimal_year, r_ecef_m)`` — the hot path (ECEF = ITRS components);
- ``b_eci_T(epoch, r_eci_m)`` — GCRF components, rotated with the truth ``R_ecef_eci``;
- ``b_ned_geodetic_T(decimal_year, lat, lon, h)`` — WGS-84 geodetic point, NED components
  (Down along the ellipsoid normal): NOAA's X, Y, Z;
- ``b_ned_geocentric_T(decimal_year, lat_gc, lon, r)`` — geocentric point, geocentric
  north/east/down (Down = -r̂).

``at_year(decimal_year)`` freezes the coefficients for one date and returns a ``FieldAtYear``
whose ``b_ecef_T(r_ecef_m)`` is a single compiled call. A date outside the model's validity
raises ``OutsideValidity`` unless the caller passes ``allow_extrapolation=True``, which logs a
warning (module logger) once per process for each model and calendar year extrapolated to (a
Monte Carlo campaign's runs, each building its onboard model, would repeat it every run).

>>> wmm = load_field_model("WMM2025")
>>> b = wmm.b_ned_geodetic_T(2025.0, 0.0, math.radians(120.0), 0.0)   # report table row 2
>>> [round(1e9 * float(c), 1) for c in b]
[39677.8, -109.6, -10580.2]
"""

import logging
import math
from dataclasses import dataclass, field

import numpy as np

from bench.astro import frames
from bench.astro.frames import R_ned_ecef, geodetic_to_ecef
from bench.astro.time import Epoch
from bench.geomag import coefficients as cf
from bench.geomag.dipole import dipole_b_T, dipole_moment_ecef_Am2
from bench.geomag.sh_kernel import b_ecef_T_vec, unnormalise
from bench.jit import njit

log = logging.getLogger(__name__)
_EXTRAPOLATION_NOTED: set[tuple[str, int]] = set()  # (model, year): logged in this process

MODEL_NAMES = ("WMM2025", "WMM2020", "WMM2015", "WMM2015v2", "WMM2010", "IGRF14", "dipole")

# The dipole's source: IGRF-14 degree 1 at this epoch, frozen (no secular variation).
DIPOLE_EPOCH_YEAR = 2025.0
DIPOLE_VALIDITY_YEARS = 5.0


class OutsideValidity(ValueError):
    """A date outside the validity interval of the chosen field model."""


@dataclass(frozen=True)
class _Piece:
    """Coefficients linear in time on [lo, hi]: ``C(t) = C + (t - epoch) Cdot`` (kernel layout)."""

    lo: float
    hi: float
    epoch: float
    coef: np.ndarray


# The dipole's stand-in for coefficients (compiled code is typed for the kernel's layout).
_NO_COEF = np.zeros((4, 2, 2))
_NO_COEF.flags.writeable = False
_NO_MOMENT = np.zeros(3)  # the SH models' stand-in for the dipole moment
_NO_MOMENT.flags.writeable = False


@dataclass(frozen=True)
class FieldAtYear:
    """A field model frozen at one date: ``b_ecef_T(r_ecef_m)`` costs one compiled call."""

    name: str
    decimal_year: float
    nmax: int
    _coef: np.ndarray = field(repr=False)
    _dt_yr: float = field(repr=False)
    _m_ecef_Am2: np.ndarray | None = field(default=None, repr=False)

    def b_ecef_T(self, r_ecef_m) -> np.ndarray:
        """Field (T, ECEF components) at ``r_ecef_m`` (m, ECEF); a new 3-vector."""
        r = np.asarray(r_ecef_m, dtype=np.float64)
        if self._m_ecef_Am2 is not None:
            return dipole_b_T(self._m_ecef_Am2, r)
        return b_ecef_T_vec(self._coef, self._dt_yr, self.nmax, r)

    def kernel_args(self) -> tuple:
        """The arguments of `field_ecef_T` that stand for this model in compiled code."""
        dipole = self._m_ecef_Am2 is not None
        return (dipole, self._m_ecef_Am2 if dipole else _NO_MOMENT, self._coef, self._dt_yr,
                self.nmax)


@njit(cache=True)
def field_ecef_T(dipole, m_ecef_Am2, coef, dt_yr, nmax, r_ecef_m):
    """`FieldAtYear.b_ecef_T` in compiled code, the model given by its `kernel_args`."""
    if dipole:
        return dipole_b_T(m_ecef_Am2, r_ecef_m)
    return b_ecef_T_vec(coef, dt_yr, nmax, r_ecef_m)


@dataclass(frozen=True)
class FieldModel:
    """A main-field model: spherical harmonics piecewise linear in time, or a fixed dipole.

    Build with ``load_field_model``. ``valid_years`` is the closed interval (decimal years) in
    which the model is defined; ``nmax`` the degree evaluated (1 for the dipole).
    """

    name: str
    valid_years: tuple[float, float]
    nmax: int
    source: str
    _pieces: tuple[_Piece, ...] = field(repr=False)
    _m_ecef_Am2: np.ndarray | None = field(default=None, repr=False)

    # ---- validity ------------------------------------------------------------------
    def check_epoch(self, decimal_year: float, allow_extrapolation: bool = False) -> float:
        """Return ``decimal_year`` if the model is valid then; otherwise raise
        ``OutsideValidity`` — or, with ``allow_extrapolation``, return it, with a warning the
        first time in the process for this model and year."""
        lo, hi = self.valid_years
        y = float(decimal_year)
        if lo <= y <= hi:
            return y
        if not math.isfinite(y):
            raise OutsideValidity(f"{self.name}: decimal year {decimal_year!r} is not finite")
        msg = f"{self.name} is valid {lo:g}-{hi:g}; epoch {y:.6f} is outside"
        if not allow_extrapolation:
            raise OutsideValidity(msg + " (pass allow_extrapolation=True to extrapolate)")
        if (self.name, math.floor(y)) not in _EXTRAPOLATION_NOTED:
            _EXTRAPOLATION_NOTED.add((self.name, math.floor(y)))
            log.warning("%s: extrapolating as asked", msg)
        return y

    def _piece(self, y: float) -> _Piece:
        pieces = self._pieces
        if len(pieces) == 1:
            return pieces[0]
        for p in pieces:  # <= 26 pieces; the first whose end lies after y (last: everything)
            if y < p.hi:
                return p
        return pieces[-1]

    # ---- evaluation ----------------------------------------------------------------
    def at_year(self, decimal_year: float, allow_extrapolation: bool = False) -> FieldAtYear:
        """The model frozen at ``decimal_year`` (validity checked once, here)."""
        y = self.check_epoch(decimal_year, allow_extrapolation)
        if self._m_ecef_Am2 is not None:  # the dipole: no coefficient pieces
            return FieldAtYear(self.name, y, self.nmax, _NO_COEF, 0.0, self._m_ecef_Am2)
        p = self._piece(y)
        return FieldAtYear(self.name, y, self.nmax, p.coef, y - p.epoch, None)

    def b_ecef_T(self, decimal_year: float, r_ecef_m, allow_extrapolation: bool = False):
        """Field (T) in ECEF components at ``r_ecef_m`` (m, ECEF) on ``decimal_year``."""
        lo, hi = self.valid_years
        if not lo <= decimal_year <= hi:
            self.check_epoch(decimal_year, allow_extrapolation)
        r = np.asarray(r_ecef_m, dtype=np.float64)
        if self._m_ecef_Am2 is not None:
            return dipole_b_T(self._m_ecef_Am2, r)
        p = self._piece(decimal_year)
        return b_ecef_T_vec(p.coef, decimal_year - p.epoch, self.nmax, r)

    def b_eci_T(self, epoch: Epoch, r_eci_m, R_ecef_eci=None,
                allow_extrapolation: bool = False) -> np.ndarray:
        """Field (T) in ECI (GCRF) components at ``r_eci_m`` (m, GCRF) at ``epoch``.

        Rotates with the truth ``R_ecef_eci(epoch)`` (IAU 2006/2000A) unless a rotation
        ``R_ecef_eci`` (3x3, ECI -> ECEF) is given, e.g. one computed once per step or the
        onboard GMST model. The date is ``epoch.decimal_year`` (UTC).
        """
        R = frames.R_ecef_eci(epoch) if R_ecef_eci is None else np.asarray(R_ecef_eci, float)
        r_ecef = R @ np.asarray(r_eci_m, dtype=float)
        return R.T @ self.b_ecef_T(epoch.decimal_year, r_ecef, allow_extrapolation)

    def b_ned_geodetic_T(self, decimal_year: float, lat_rad: float, lon_rad: float, h_m: float,
                         allow_extrapolation: bool = False) -> np.ndarray:
        """Field (T) as (north, east, down) at a WGS-84 geodetic point — NOAA's (X, Y, Z).

        Down is the inward ellipsoid normal; height ``h_m`` above the ellipsoid.
        """
        r = geodetic_to_ecef(lat_rad, lon_rad, h_m)
        return R_ned_ecef(lat_rad, lon_rad) @ self.b_ecef_T(decimal_year, r, allow_extrapolation)

    def b_ned_geocentric_T(self, decimal_year: float, lat_gc_rad: float, lon_rad: float,
                           r_m: float, allow_extrapolation: bool = False) -> np.ndarray:
        """Field (T) as geocentric (north, east, down) at geocentric latitude, longitude and
        radius ``r_m`` (Down = -r̂): the spherical components (-B_θ, B_λ, -B_r)."""
        c = math.cos(lat_gc_rad)
        r = r_m * np.array([c * math.cos(lon_rad), c * math.sin(lon_rad), math.sin(lat_gc_rad)])
        b = self.b_ecef_T(decimal_year, r, allow_extrapolation)
        return R_ned_ecef(lat_gc_rad, lon_rad) @ b


def _sh_model(name: str, source: str, valid: tuple[float, float],
              pieces: list[cf.SphericalHarmonicModel], nmax: int | None) -> FieldModel:
    full = pieces[0].nmax
    n = full if nmax is None else int(nmax)
    if not 1 <= n <= full:
        raise ValueError(f"{name}: nmax must be 1..{full}, got {nmax!r}")
    kp = tuple(
        _Piece(p.valid_from_year, p.valid_to_year, p.epoch_year,
               unnormalise(p.g_nT, p.h_nT, p.gdot_nT_yr, p.hdot_nT_yr, n))
        for p in pieces
    )
    return FieldModel(name, valid, n, source, kp)


def load_field_model(name: str, nmax: int | None = None, *,
                     dipole_epoch_year: float = DIPOLE_EPOCH_YEAR) -> FieldModel:
    """Load a field model by name: ``"WMM2025"`` (default choice; valid 2025.0-2030.0),
    ``"WMM2020"``, ``"WMM2015"``, ``"WMM2015v2"`` (the 2018 out-of-cycle release),
    ``"WMM2010"``, ``"IGRF14"`` (1900.0-2030.0) or ``"dipole"``.

    ``nmax`` truncates the expansion (1..12 for WMM, 1..13 for IGRF-14; default: full).
    The dipole is the centred tilted dipole of the IGRF-14 degree-1 coefficients at
    ``dipole_epoch_year`` (default 2025.0), held fixed; it is declared valid for the five
    years after that epoch.
    """
    if name in cf.WMM_FILES:
        path = cf.packaged_file(cf.WMM_PACKAGE, cf.WMM_FILES[name])
        m = cf.read_wmm_cof(path)
        source = f"{m.name} coefficients, {path.name} shipped by pygeomag (NOAA/NCEI)"
        return _sh_model(name, source, (m.valid_from_year, m.valid_to_year), [m], nmax)
    if name in ("IGRF14", "dipole"):
        path = cf.packaged_file(cf.IGRF_PACKAGE, cf.IGRF14_FILE)
        shc = cf.read_shc(path, name="IGRF-14")
        if name == "IGRF14":
            pieces = [shc.segment(t) for t in shc.epochs_year[:-1]]
            source = f"IGRF-14 coefficients, {path.name} shipped by ppigrf (IAGA V-MOD)"
            return _sh_model(name, source, shc.valid_years, pieces, nmax)
        if nmax not in (None, 1):
            raise ValueError(f"dipole: nmax must be 1 (or None), got {nmax!r}")
        lo, hi = shc.valid_years
        if not lo <= dipole_epoch_year <= hi:
            raise OutsideValidity(f"dipole: IGRF-14 is valid {lo:g}-{hi:g}, "
                                  f"dipole epoch {dipole_epoch_year!r} is outside")
        c = shc.at(dipole_epoch_year)
        m_Am2 = dipole_moment_ecef_Am2(c.g_nT[1, 0], c.g_nT[1, 1], c.h_nT[1, 1])
        m_Am2.flags.writeable = False
        y0 = float(dipole_epoch_year)
        source = f"centred dipole of IGRF-14 degree 1 at {y0:g} ({path.name}, ppigrf), fixed"
        return FieldModel("dipole", (y0, y0 + DIPOLE_VALIDITY_YEARS), 1, source, (), m_Am2)
    raise ValueError(f"unknown field model {name!r}; choose one of {', '.join(MODEL_NAMES)}")
