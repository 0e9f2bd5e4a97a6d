"""Sun exclusion for the imagers (ADC-5, INS-1.3.1): keep the boresight out of a cone about
the Sun.

If the commanded boresight b (unit, ECI) is closer than the keep-out angle κ to the Sun ŝ,
the nearest allowed boresight lies on the cone's edge in the plane of ŝ and b::

    d̂ = (b − (b·ŝ) ŝ)/|…|,   b' = cos κ ŝ + sin κ d̂

and the attitude is turned by the smallest rotation taking b to b' (about b × b'), so the
rest of the target (its secondary axis) changes as little as possible. When b is almost on
the Sun (|b − (b·ŝ)ŝ| < sin 0.5°) the plane is undefined; the previous push direction
carries on (continuity through the crossing), else any perpendicular.

κ is the requirement (15°, DESIGN ADC-5) plus a margin for the pointing and knowledge
errors (ADC-4: 3°); the output boresight is never inside κ (property test).
"""

import math

import numpy as np

from bench.astro import compiled
from bench.astro.quaternion import q_from_axis_angle, q_mul
from bench.astro.vector import cross3
from bench.jit import njit

_DEGENERATE = math.sin(0.5 * math.pi / 180.0)


def exclude_sun(q_eci_body: np.ndarray, boresight_body: np.ndarray, sun_eci_unit: np.ndarray,
                keep_out_rad: float, push_prev_eci: np.ndarray | None = None
                ) -> tuple[np.ndarray, bool, np.ndarray | None]:
    """``(q_eci_body', active, push_eci)``: the attitude with the boresight moved to the
    keep-out cone's edge if it was inside (``active``), and the push direction d̂ used."""
    s = np.asarray(sun_eci_unit, dtype=float)
    b, cos_bs = _boresight_and_cos(np.asarray(q_eci_body, dtype=float),
                                   np.asarray(boresight_body, dtype=float), s)
    if cos_bs <= math.cos(keep_out_rad):
        return q_eci_body, False, None
    d = b - cos_bs * s
    nd = compiled.norm(d)
    if nd < _DEGENERATE:
        if push_prev_eci is not None:
            d = push_prev_eci - float(push_prev_eci @ s) * s
        else:
            e = np.zeros(3)
            e[int(np.argmin(np.abs(s)))] = 1.0
            d = cross3(s, e)
        nd = compiled.norm(d)
    d = d / nd
    b_new = math.cos(keep_out_rad) * s + math.sin(keep_out_rad) * d
    axis = cross3(b, b_new)
    na = compiled.norm(axis)
    if na < 1e-12:  # b on the Sun exactly: turn about d x s (its perpendicular)
        axis = cross3(s, d)
        na = compiled.norm(axis)
    angle = math.acos(min(1.0, max(-1.0, float(b @ b_new))))
    return q_mul(q_from_axis_angle(axis / na, angle), q_eci_body), True, d


@njit(cache=True)
def _boresight_and_cos(q_eci_body, boresight_body, sun_eci_unit):
    """The boresight in ECI (`quaternion.q_rotate`) and its cosine to the Sun, compiled (the
    test of every call; the same doubles)."""
    b = compiled.q_rotate(q_eci_body, boresight_body)
    return b, b @ sun_eci_unit
