"""Small-vector helpers for the per-step paths (numpy's general routines cost ~15 µs a call
on 3-vectors)."""

import numpy as np


def cross3(a, b) -> np.ndarray:
    """a × b for 3-vectors."""
    ax, ay, az = (float(c) for c in a)
    bx, by, bz = (float(c) for c in b)
    return np.array([ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx])
