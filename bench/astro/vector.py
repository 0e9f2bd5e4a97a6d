"""Small-vector helpers for the per-step paths (numpy's general routines cost ~15 µs a call
on 3-vectors)."""

import math

import numpy as np


def floats(x) -> list[float]:
    """The components of a small vector as Python floats, for scalar arithmetic (a float64
    array's ``tolist()``: ~0.1 µs, against ~1 µs for a generator of ``float()`` calls). The
    values are the same doubles either way."""
    if isinstance(x, np.ndarray) and x.dtype == np.float64:
        return x.tolist()
    return [float(c) for c in x]


def cross3(a, b) -> np.ndarray:
    """a × b for 3-vectors."""
    ax, ay, az = floats(a)
    bx, by, bz = floats(b)
    return np.array([ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx])


def nan_max(values) -> float:
    """The largest of some floats, NaN if one is NaN (``np.max``'s rule)."""
    return math.nan if any(x != x for x in values) else max(values)


def max_abs(x) -> float:
    """``np.max(np.abs(x))`` of a small vector (NaN if a component is NaN)."""
    return nan_max([abs(c) for c in floats(x)])
