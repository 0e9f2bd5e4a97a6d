"""numpy's own LAPACK for numba kernels: the ``dgesv`` that ``numpy.linalg.inv`` calls, from the
OpenBLAS numpy's wheel bundles (``numpy.libs/libscipy_openblas64_*``), declared to numba as an
external symbol, so a kernel inverts a small matrix with no Python in between and gets
numpy's doubles bit for bit (the same routine on the same column-major copy; numba's own
``np.linalg`` calls scipy's OpenBLAS, another build, which rounds differently).

``inv`` reproduces ``numpy.linalg.inv``: A is S column-major, B the identity, ``dgesv``
overwrites B with S⁻¹ column-major (numpy's umath_linalg ``inv``). ``AVAILABLE`` is False when
numpy's bundled OpenBLAS or its ``dgesv`` cannot be found (a numpy built against another
LAPACK): callers then take ``numpy.linalg.inv`` itself; a kernel calling ``inv`` must not run
then (an unresolved symbol would crash the process).
"""

import ctypes
import glob
import os

import numpy as np
from llvmlite import binding
from numba import types

from bench.jit import njit

_SYMBOL = "scipy_dgesv_64_"  # numpy >= 2's scipy-openblas64: ILP64, prefixed and suffixed


def _register() -> bool:
    root = os.path.dirname(np.__file__)
    paths = sorted(glob.glob(os.path.join(root, os.pardir, "numpy.libs", "libscipy_openblas64_*"))
                   + glob.glob(os.path.join(root, ".dylibs", "libscipy_openblas64_*")))
    for path in paths:
        try:
            address = ctypes.cast(getattr(ctypes.CDLL(path), _SYMBOL), ctypes.c_void_p).value
        except (OSError, AttributeError):
            continue
        binding.add_symbol(_SYMBOL, address)
        return True
    return False


AVAILABLE = _register()

_PI8 = types.CPointer(types.int64)
_PF8 = types.CPointer(types.float64)
# dgesv(n, nrhs, a, lda, ipiv, b, ldb, info), every argument by reference
_dgesv = types.ExternalFunction(_SYMBOL, types.void(_PI8, _PI8, _PF8, _PI8, _PI8, _PF8, _PI8,
                                                     _PI8))


@njit(cache=True)
def inv(S):
    """S⁻¹ (C order) and LAPACK's info (> 0: S is singular, the result is not valid), as
    ``numpy.linalg.inv`` computes it. Only when ``AVAILABLE``."""
    n = S.shape[0]
    a = np.ascontiguousarray(S.T)  # S column-major
    b = np.eye(n)
    ipiv = np.empty(n, np.int64)
    ints = np.array([n, 0], np.int64)  # n (= nrhs = lda = ldb), info
    _dgesv(ints[0:].ctypes, ints[0:].ctypes, a.ctypes, ints[0:].ctypes, ipiv.ctypes, b.ctypes,
           ints[0:].ctypes, ints[1:].ctypes)
    return np.ascontiguousarray(b.T), ints[1]
