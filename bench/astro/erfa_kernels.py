"""ERFA routines for numba kernels: the C functions compiled into pyerfa's extension module
(the same code every ``erfa.<name>`` call runs), declared to numba as external symbols, so a
kernel calls them with no Python in between (~0.1 us a call instead of ~4 us). The kernels
stay cacheable: the symbols are looked up by name when a kernel loads, in the table this
module fills at import from the extension's exports (an ImportError if one is missing: a
kernel calling an unresolved symbol would crash the process).

Each returns the routine's outputs and its status. A kernel that gets a non-zero status
leaves the case to the Python path, which raises or warns as ``erfa`` does.
"""

import ctypes

import erfa.ufunc
import numpy as np
from llvmlite import binding
from numba import types

from bench.jit import njit

_ROUTINES = ("eraTaiutc", "eraUtcut1", "eraJd2cal", "eraCal2jd", "eraGc2gd")


def _register(library_path: str) -> None:
    library = ctypes.CDLL(library_path)
    for name in _ROUTINES:
        try:
            address = ctypes.cast(getattr(library, name), ctypes.c_void_p).value
        except AttributeError:
            raise ImportError(f"{library_path} does not export {name}: the compiled ERFA "
                              "calls need pyerfa's bundled ERFA") from None
        binding.add_symbol(name, address)


_register(erfa.ufunc.__file__)

_F8 = types.float64
_PF8 = types.CPointer(types.float64)
_PI = types.CPointer(types.intc)

_taiutc = types.ExternalFunction("eraTaiutc", types.intc(_F8, _F8, _PF8, _PF8))
_utcut1 = types.ExternalFunction("eraUtcut1", types.intc(_F8, _F8, _F8, _PF8, _PF8))
_jd2cal = types.ExternalFunction("eraJd2cal", types.intc(_F8, _F8, _PI, _PI, _PI, _PF8))
_cal2jd = types.ExternalFunction("eraCal2jd", types.intc(types.intc, types.intc, types.intc,
                                                         _PF8, _PF8))
_gc2gd = types.ExternalFunction("eraGc2gd", types.intc(types.intc, _PF8, _PF8, _PF8, _PF8))


@njit(cache=True)
def taiutc(tai1, tai2):
    """SOFA iauTaiutc: TAI -> UTC split Julian dates; (utc1, utc2, status)."""
    out = np.empty(2)
    status = _taiutc(tai1, tai2, out[0:].ctypes, out[1:].ctypes)
    return out[0], out[1], status


@njit(cache=True)
def utcut1(utc1, utc2, dut1_s):
    """SOFA iauUtcut1: UTC -> UT1 with DUT1 = UT1 - UTC (s); (ut11, ut12, status)."""
    out = np.empty(2)
    status = _utcut1(utc1, utc2, dut1_s, out[0:].ctypes, out[1:].ctypes)
    return out[0], out[1], status


@njit(cache=True)
def jd2cal(dj1, dj2):
    """SOFA iauJd2cal: Julian date -> (year, month, day, fraction of day, status)."""
    ymd = np.empty(3, np.intc)
    fd = np.empty(1)
    status = _jd2cal(dj1, dj2, ymd[0:].ctypes, ymd[1:].ctypes, ymd[2:].ctypes, fd.ctypes)
    return ymd[0], ymd[1], ymd[2], fd[0], status


@njit(cache=True)
def cal2jd(iy, im, iday):
    """SOFA iauCal2jd: calendar date -> (2400000.5, MJD at 0h, status)."""
    out = np.empty(2)
    status = _cal2jd(iy, im, iday, out[0:].ctypes, out[1:].ctypes)
    return out[0], out[1], status


@njit(cache=True)
def gc2gd(n, x_m, y_m, z_m):
    """SOFA iauGc2gd: geocentric (m) -> geodetic on ellipsoid n (1 = WGS84);
    (elong_rad, phi_rad, height_m, status)."""
    xyz = np.array([x_m, y_m, z_m])
    out = np.empty(3)
    status = _gc2gd(n, xyz.ctypes, out[0:].ctypes, out[1:].ctypes, out[2:].ctypes)
    return out[0], out[1], out[2], status
