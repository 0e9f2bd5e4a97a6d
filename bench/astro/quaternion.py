"""Unit quaternions and rotation matrices, the bench's one rotation convention.

Convention (STYLE.md, DESIGN §4):
- ``q_a_b`` / ``R_a_b`` maps b-frame components to a-frame components:
  ``v_a = R_a_b @ v_b = q_a_b ⊗ [0, v_b] ⊗ q_a_b*``. Composition: ``q_a_c = q_a_b ⊗ q_b_c``.
- Scalar-first ``[w, x, y, z]``, Hamilton product (i j = k), exactly as MuJoCo (``xquat`` of
  the spacecraft is ``q_eci_body``; ``mju_mulQuat``, ``mju_quat2Mat``).
- Equivalently, ``q_a_b`` is the *active* rotation that carries frame a's axes onto frame
  b's axes (the columns of ``R_a_b`` are b's axes in a-components).

The paper's quaternions are scalar-last with the JPL (left-handed) product; none of that
appears here. Inputs are numpy arrays of shape (4,) or (3,); no batching.
"""

import math

import numpy as np

from bench.astro import compiled
from bench.astro.vector import floats

_TINY = 1e-12


def q_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a ⊗ b`` (scalar-first), as ``mujoco.mju_mulQuat``.

    >>> q_mul(np.array([0.0, 1.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0, 0.0]))  # i j = k
    array([0., 0., 0., 1.])
    """
    aw, ax, ay, az = floats(a)
    bw, bx, by, bz = floats(b)
    return np.array(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ]
    )


def q_conj(q: np.ndarray) -> np.ndarray:
    """Conjugate ``[w, -x, -y, -z]``: the inverse of a unit quaternion (``q_b_a`` of ``q_a_b``)."""
    return np.array([q[0], -q[1], -q[2], -q[3]], dtype=float)


def q_normalize(q: np.ndarray) -> np.ndarray:
    """Return ``q / |q|``; raises ValueError for a zero or non-finite quaternion."""
    q = np.asarray(q, dtype=float)
    n = math.sqrt(float(q @ q))
    if not (n > _TINY and math.isfinite(n)):
        raise ValueError(f"cannot normalise quaternion {q!r} (norm {n})")
    return q / n


def q_rotate(q_a_b: np.ndarray, v_b: np.ndarray) -> np.ndarray:
    """Rotate b-frame components into the a frame: ``v_a = q_a_b ⊗ v_b ⊗ q_a_b*``.

    Uses ``v + w t + u × t``, ``t = 2 u × v``, with ``u`` the vector part (unit ``q_a_b``).

    >>> q_z90 = q_from_axis_angle(np.array([0.0, 0.0, 1.0]), np.pi / 2)
    >>> np.round(q_rotate(q_z90, np.array([1.0, 0.0, 0.0])), 12) + 0.0
    array([0., 1., 0.])
    """
    w, ux, uy, uz = floats(q_a_b)
    vx, vy, vz = floats(v_b)
    # t = 2 u × v; v_a = v + w t + u × t (scalar arithmetic: np.cross costs ~15 µs per call)
    tx, ty, tz = 2.0 * (uy * vz - uz * vy), 2.0 * (uz * vx - ux * vz), 2.0 * (ux * vy - uy * vx)
    return np.array(
        [
            vx + w * tx + (uy * tz - uz * ty),
            vy + w * ty + (uz * tx - ux * tz),
            vz + w * tz + (ux * ty - uy * tx),
        ]
    )


def q_to_R(q_a_b: np.ndarray) -> np.ndarray:
    """Rotation matrix ``R_a_b`` of a unit quaternion ``q_a_b`` (same as ``mju_quat2Mat``)."""
    w, x, y, z = q_a_b
    return np.array(
        [
            [1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)],
            [2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x)],
            [2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)],
        ]
    )


def R_to_q(R_a_b: np.ndarray) -> np.ndarray:
    """Unit quaternion ``q_a_b`` (w >= 0) of a rotation matrix, Shepperd's method.

    Shepperd (1978), "Quaternion from rotation matrix", J. Guidance Control 1(3): pick the
    largest of trace, R00, R11, R22 to avoid dividing by a small number.
    """
    R = np.asarray(R_a_b, dtype=float)
    if R.shape != (3, 3):
        raise ValueError(f"R_to_q needs a 3x3 matrix, got shape {R.shape}")
    return compiled.R_to_q(R)  # compiled, the same arithmetic (bench.astro.compiled)


def q_from_axis_angle(axis: np.ndarray, angle_rad: float) -> np.ndarray:
    """``[cos(θ/2), sin(θ/2) n̂]``: ``q_a_b`` where frame b is frame a turned by θ about n̂.

    The axis need not be unit length; a zero axis raises ValueError.
    """
    axis = np.asarray(axis, dtype=float)
    n = math.sqrt(float(axis @ axis))
    if not n > _TINY:
        raise ValueError(f"rotation axis {axis!r} has zero length")
    h = 0.5 * angle_rad
    return np.concatenate(([math.cos(h)], math.sin(h) / n * axis))


def q_to_rotvec(q: np.ndarray) -> np.ndarray:
    """Rotation vector θ n̂ (rad) of a unit quaternion, with θ in [0, π] (sign of q ignored)."""
    q = np.asarray(q, dtype=float)
    if q[0] < 0.0:
        q = -q
    u = q[1:4]
    s = math.sqrt(float(u @ u))
    if s < 1e-8:
        # θ/s = 2/w (1 + O(s²)): exact to double precision below 1e-8.
        return (2.0 / q[0]) * u
    return (2.0 * math.atan2(s, q[0]) / s) * u


def q_from_rotvec(rotvec_rad: np.ndarray) -> np.ndarray:
    """Unit quaternion of a rotation vector θ n̂ (rad): ``[cos(θ/2), sin(θ/2) n̂]``."""
    v = np.asarray(rotvec_rad, dtype=float)
    th = math.sqrt(float(v @ v))
    if th < 1e-8:
        k = 0.5 - th * th / 48.0  # sin(θ/2)/θ series
    else:
        k = math.sin(0.5 * th) / th
    return np.concatenate(([math.cos(0.5 * th)], k * v))


def q_from_euler321(roll_rad: float, pitch_rad: float, yaw_rad: float) -> np.ndarray:
    """Quaternion ``q_ref_x`` of 3-2-1 Euler angles (rad): yaw ψ about z, then pitch θ about
    the new y, then roll φ about the newest x.

    Active form: ``R_ref_x = Rz(ψ) Ry(θ) Rx(φ)`` (elementary active rotations; frame x is
    frame ref turned by ψ, θ, φ in that order about the moving axes). Passive form:
    ``R_x_ref = R1(φ) R2(θ) R3(ψ)``, the paper's Eq. 49 for ``ref = LVLH``, ``x = body``.
    Same as ``scipy.spatial.transform.Rotation.from_euler("ZYX", [yaw, pitch, roll])``.

    >>> q = q_from_euler321(0.0, 0.0, np.pi / 2)  # pure yaw of 90 deg
    >>> np.round(q_rotate(q, np.array([1.0, 0.0, 0.0])), 12) + 0.0  # body x seen in ref
    array([0., 1., 0.])
    """
    cr, sr = math.cos(0.5 * roll_rad), math.sin(0.5 * roll_rad)
    cp, sp = math.cos(0.5 * pitch_rad), math.sin(0.5 * pitch_rad)
    cy, sy = math.cos(0.5 * yaw_rad), math.sin(0.5 * yaw_rad)
    # qz(ψ) ⊗ qy(θ) ⊗ qx(φ), expanded.
    return np.array(
        [
            cy * cp * cr + sy * sp * sr,
            cy * cp * sr - sy * sp * cr,
            cy * sp * cr + sy * cp * sr,
            sy * cp * cr - cy * sp * sr,
        ]
    )


def euler321_from_q(q_ref_x: np.ndarray) -> np.ndarray:
    """3-2-1 angles ``[roll, pitch, yaw]`` (rad) of ``q_ref_x``; inverse of q_from_euler321.

    Ranges: roll, yaw in (-π, π], pitch in [-π/2, π/2]. From ``R = Rz(ψ)Ry(θ)Rx(φ)``: roll
    φ = atan2(R21, R22); then ``M = R Rx(φ)ᵀ = Rz(ψ)Ry(θ)`` gives yaw ψ = atan2(-M01, M11) and
    pitch θ = atan2(-M20, M22) from entries of order one, so the angles recompose R to rounding
    even next to gimbal lock (|θ| → π/2), where roll and yaw are individually ill-defined
    (there roll is set to 0 and yaw takes the whole rotation about z).
    """
    return compiled.euler321_from_q(_quaternion(q_ref_x))  # the same arithmetic, compiled


def error_angles_321(q_ref: np.ndarray, q_true: np.ndarray) -> np.ndarray:
    """Per-axis errors ``[roll, pitch, yaw]`` (rad): the 3-2-1 angles of
    ``q_err = q_ref⁻¹ ⊗ q_true`` (DESIGN §4).

    ``q_ref`` and ``q_true`` are both ``q_eci_body``-style (same parent frame); ``q_ref``
    is the desired attitude (control error) or the estimate (determination error). So
    ``q_err`` maps true-body components to reference-body components.
    """
    return compiled.error_angles_321(_quaternion(q_ref), _quaternion(q_true))


def _quaternion(q) -> np.ndarray:
    q = np.ascontiguousarray(q, dtype=float)  # contiguous: numba's fast layout
    if q.shape != (4,):
        raise ValueError(f"expected a quaternion [w, x, y, z], got shape {q.shape}")
    return q


def q_to_xyzw(q: np.ndarray) -> np.ndarray:
    """Scalar-last ``[x, y, z, w]`` copy for Rerun / Foxglove / scipy (the telemetry edge)."""
    return np.array([q[1], q[2], q[3], q[0]], dtype=float)


def q_from_xyzw(q_xyzw: np.ndarray) -> np.ndarray:
    """Scalar-first ``[w, x, y, z]`` from a scalar-last ``[x, y, z, w]`` quaternion."""
    return np.array([q_xyzw[3], q_xyzw[0], q_xyzw[1], q_xyzw[2]], dtype=float)
