"""Compiled (numba) counterparts of the small-vector helpers of `bench.astro.quaternion` and
`bench.astro.vector`, for use inside compiled kernels (flight software and truth models
alike; numba cannot call the numpy versions).

Each is the same formula as its Python original in the same order of operations (dot
products through BLAS, as numpy's), so they give the same doubles
(tests/test_astro_quaternion.py checks them bit for bit); `q_normalize_summed` is the MEKF
kernels' variant. Quaternions are scalar-first Hamilton.
"""

import math

import numpy as np

from bench.jit import njit

_TINY = 1e-12  # as bench.astro.quaternion.q_normalize


@njit(cache=True)
def cross3(a, b):
    """a × b (`bench.astro.vector.cross3`)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


@njit(cache=True)
def norm(v):
    """``numpy.linalg.norm`` of a vector, which is ``sqrt(v·v)``: the dot product through
    BLAS as numpy's, the same doubles (tests/test_coarse_control.py), at a fifth of its
    call's cost (0.3 against 1.6 µs)."""
    return math.sqrt(v @ v)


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
def q_to_R(q):
    """Rotation matrix of a unit quaternion (`bench.astro.quaternion.q_to_R`)."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    return np.array([
        [1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)],
        [2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x)],
        [2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)]])


@njit(cache=True)
def R3(angle_rad):
    """Passive rotation about z (`bench.astro.frames.R3`)."""
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])


@njit(cache=True)
def R3_turned(angle_rad, R):
    """``R3(angle) @ R``: a rotation turned about the pole (an Earth orientation advanced at
    the Earth rotation angle's rate)."""
    return R3(angle_rad) @ R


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
def error_rotvec(q_a, q_b):
    """Rotation vector of ``q_a⁻¹ ⊗ q_b`` (the error of estimate a against b, in a's axes):
    `q_to_rotvec`, `q_mul`, `q_conj` in one call."""
    return q_to_rotvec(q_mul(q_conj(q_a), q_b))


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
    """``q / |q|`` (`bench.astro.quaternion.q_normalize`, |q| from the same dot product)."""
    n = math.sqrt(q @ q)
    if not (n > _TINY and math.isfinite(n)):
        raise ValueError("cannot normalise a zero or non-finite quaternion")
    return q / n


@njit(cache=True)
def q_normalize_summed(q):
    """``q / |q|`` with |q|² summed in index order (the MEKF kernels' normalisation; it can
    differ from `q_normalize` in the last bit, where BLAS's dot product rounds otherwise)."""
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


@njit(cache=True)
def R_eci_lvlh(r, v):
    """Rotation LVLH -> ECI, columns the LVLH axes in ECI (`bench.astro.frames.R_eci_lvlh`)."""
    h = cross3(r, v)
    nr, nh = math.sqrt(r @ r), math.sqrt(h @ h)
    if not (nr > 0.0 and nh > 0.0):
        raise ValueError("LVLH is undefined for r = 0 or r parallel to v")
    z = -r / nr
    y = -h / nh
    x = cross3(y, z)
    R = np.empty((3, 3))
    R[:, 0], R[:, 1], R[:, 2] = x, y, z
    return R


@njit(cache=True)
def lvlh_attitude(r, v, q_lvlh_body):
    """``q_eci_body`` of an attitude fixed in LVLH: ``R_to_q(R_eci_lvlh(r, v)) ⊗ q_lvlh_body``
    (`bench.fsw.guidance.targets.reference_attitude`'s LVLH target) in one call."""
    return q_mul(R_to_q(R_eci_lvlh(r, v)), q_lvlh_body)


@njit(cache=True)
def R_to_q(R):
    """Unit quaternion (w >= 0) of a rotation matrix, Shepperd's method
    (`bench.astro.quaternion.R_to_q`)."""
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    k, best = 0, tr
    for i in range(3):  # np.argmax: the first of equal maxima
        if R[i, i] > best:
            k, best = i + 1, R[i, i]
    if k == 0:
        s = 2.0 * math.sqrt(1.0 + tr)  # s = 4w
        q = np.array([0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s,
                      (R[1, 0] - R[0, 1]) / s])
    elif k == 1:
        s = 2.0 * math.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])  # s = 4x
        q = np.array([(R[2, 1] - R[1, 2]) / s, 0.25 * s, (R[0, 1] + R[1, 0]) / s,
                      (R[0, 2] + R[2, 0]) / s])
    elif k == 2:
        s = 2.0 * math.sqrt(1.0 - R[0, 0] + R[1, 1] - R[2, 2])  # s = 4y
        q = np.array([(R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, 0.25 * s,
                      (R[1, 2] + R[2, 1]) / s])
    else:
        s = 2.0 * math.sqrt(1.0 - R[0, 0] - R[1, 1] + R[2, 2])  # s = 4z
        q = np.array([(R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s,
                      (R[1, 2] + R[2, 1]) / s, 0.25 * s])
    q = q_normalize(q)
    return -q if q[0] < 0.0 else q


@njit(cache=True)
def euler321_from_q(q):
    """3-2-1 angles [roll, pitch, yaw] of q (`bench.astro.quaternion.euler321_from_q`)."""
    qn = q_normalize(q)
    w, x, y, z = qn[0], qn[1], qn[2], qn[3]
    r01 = 2.0 * (x * y - w * z)
    r02 = 2.0 * (x * z + w * y)
    r11 = 1.0 - 2.0 * (x * x + z * z)
    r12 = 2.0 * (y * z - w * x)
    r20 = 2.0 * (x * z - w * y)
    r21 = 2.0 * (y * z + w * x)
    r22 = 1.0 - 2.0 * (x * x + y * y)
    roll = math.atan2(r21, r22) if math.hypot(r21, r22) > 1e-12 else 0.0
    c, s = math.cos(roll), math.sin(roll)
    yaw = math.atan2(-(c * r01 - s * r02), c * r11 - s * r12)
    pitch = math.atan2(-r20, s * r21 + c * r22)
    return np.array([roll, pitch, yaw])


@njit(cache=True)
def error_angles_321(q_ref, q_true):
    """Per-axis errors, the 3-2-1 angles of ``q_ref⁻¹ ⊗ q_true``
    (`bench.astro.quaternion.error_angles_321`)."""
    return euler321_from_q(q_mul(q_conj(q_ref), q_true))


@njit(cache=True)
def to_rotating(R, w, r, v):
    """Inertial -> rotating state, ``(R r, R v − w × R r)`` (`bench.astro.frames.to_rotating`)."""
    r_out = R @ r
    return r_out, R @ v - cross3(w, r_out)


@njit(cache=True)
def from_rotating(R, w, r, v):
    """Rotating -> inertial state, ``(Rᵀ r, Rᵀ (v + w × r))``
    (`bench.astro.frames.from_rotating`)."""
    return R.T @ r, R.T @ (v + cross3(w, r))
