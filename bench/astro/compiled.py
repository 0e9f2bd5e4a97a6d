"""Compiled (numba) counterparts of the small-vector helpers of `bench.astro.quaternion` and
`bench.astro.vector`, for use inside compiled kernels (flight software and truth models
alike; numba cannot call the numpy versions).

Each is the same formula as its Python original; `q_mul`, `q_conj`, `q_rotate`,
`q_from_rotvec`, `angle_between` and `cross3` keep its order of operations too, so they give
the same doubles (tests/test_astro_quaternion.py checks them bit for bit). Quaternions are
scalar-first Hamilton.
"""

import math

import numpy as np
from numba import njit

_TINY = 1e-12  # as bench.astro.quaternion.q_normalize


@njit(cache=True)
def cross3(a, b):
    """a × b (`bench.astro.vector.cross3`)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


@njit(cache=True)
def q_conj(q):
    """Conjugate (`bench.astro.quaternion.q_conj`)."""
    return np.array([q[0], -q[1], -q[2], -q[3]])


@njit(cache=True)
def q_rotate(q, v):
    """``q ⊗ v ⊗ q*`` as ``v + w t + u × t``, ``t = 2 u × v``
    (`bench.astro.quaternion.q_rotate`)."""
    w, ux, uy, uz = q[0], q[1], q[2], q[3]
    vx, vy, vz = v[0], v[1], v[2]
    tx, ty, tz = 2.0 * (uy * vz - uz * vy), 2.0 * (uz * vx - ux * vz), 2.0 * (ux * vy - uy * vx)
    return np.array([vx + w * tx + (uy * tz - uz * ty), vy + w * ty + (uz * tx - ux * tz),
                     vz + w * tz + (ux * ty - uy * tx)])


@njit(cache=True)
def q_mul(a, b):
    """Hamilton product ``a ⊗ b`` (`bench.astro.quaternion.q_mul`)."""
    aw, ax, ay, az = a[0], a[1], a[2], a[3]
    bw, bx, by, bz = b[0], b[1], b[2], b[3]
    return np.array([aw * bw - ax * bx - ay * by - az * bz,
                     aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw])


@njit(cache=True)
def q_to_rotvec(q):
    """Rotation vector, θ in [0, π] (`bench.astro.quaternion.q_to_rotvec`)."""
    if q[0] < 0.0:
        q = -q
    u = q[1:4]
    s = math.sqrt(u @ u)
    if s < 1e-8:
        return (2.0 / q[0]) * u
    return (2.0 * math.atan2(s, q[0]) / s) * u


@njit(cache=True)
def q_from_rotvec(v):
    """``[cos(θ/2), sin(θ/2) n̂]`` (`bench.astro.quaternion.q_from_rotvec`)."""
    th = math.sqrt(v @ v)
    if th < 1e-8:
        k = 0.5 - th * th / 48.0
    else:
        k = math.sin(0.5 * th) / th
    out = np.empty(4)
    out[0] = math.cos(0.5 * th)
    out[1:] = k * v
    return out


@njit(cache=True)
def q_normalize(q):
    """``q / |q|`` (`bench.astro.quaternion.q_normalize`; |q| summed in index order)."""
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    if not (n > _TINY and math.isfinite(n)):
        raise ValueError("cannot normalise a zero or non-finite quaternion")
    return q / n


@njit(cache=True)
def angle_between(a, b):
    """Angle (rad) between two non-zero 3-vectors (`bench.hardware.common.angle_between`)."""
    ax, ay, az = a[0], a[1], a[2]
    bx, by, bz = b[0], b[1], b[2]
    cx, cy, cz = ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx
    return math.atan2(math.sqrt(cx * cx + cy * cy + cz * cz), ax * bx + ay * by + az * bz)
