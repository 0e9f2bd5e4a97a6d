"""B-dot detumbling (Stickler & Alfriend 1974; gain of Avanzini & Giulietti, "Magnetic
detumbling of a rigid spacecraft", JGCD 35(4), 2012).

    m = -(k / |B|) d(b_hat)/dt,   k = 2 n (1 + sin xi_m) J_min

with b_hat = B/|B| the measured field direction in body axes, n the orbital mean motion,
xi_m the inclination of the orbit to the geomagnetic equator and J_min the smallest principal
moment of inertia. The unit-vector derivative makes the law insensitive to the field's
magnitude changes along the orbit; Avanzini & Giulietti show this gain gives the fastest
decay of the rate for a rigid body in a dipole field (the decay time constant is
~1 / (n (1 + sin xi_m)) per unit of J_max/J_min). The derivative comes from successive
magnetometer samples one control period apart (flight rule 1: samples from the measurement
window only). The dipole is saturated at m_max per axis by scaling the whole vector, so its
direction is kept.
"""

import math

import numpy as np

from bench.jit import njit


def bdot_gain(mean_motion_radps: float, inclination_geomag_rad: float, j_min_kgm2: float
              ) -> float:
    """k = 2 n (1 + sin xi_m) J_min (Avanzini & Giulietti 2012), kg m^2 / s."""
    return 2.0 * mean_motion_radps * (1.0 + math.sin(inclination_geomag_rad)) * j_min_kgm2


def saturate_per_axis(m_Am2: np.ndarray, m_max_Am2: float) -> np.ndarray:
    """Scale the vector so no axis exceeds m_max (direction kept; a NaN axis: nothing
    scaled). Compiled: `_saturate`."""
    return _saturate(np.asarray(m_Am2, dtype=float), float(m_max_Am2))


@njit(cache=True)
def _saturate(m, m_max):
    """``m (m_max / max|m_i|)`` above the limit, else m itself; a NaN axis scales nothing."""
    peak = 0.0
    for x in m:
        if x != x:
            return m
        peak = max(peak, abs(x))
    return m * (m_max / peak) if peak > m_max else m


def bdot_dipole(b_prev_body_T: np.ndarray, b_now_body_T: np.ndarray, dt_s: float,
                gain: float, m_max_Am2: float) -> np.ndarray:
    """The B-dot dipole (A m^2, body axes) from two field samples dt_s apart:
    ``u = b/|b|``, ``m = -(k/|b_now|) (u_now - u_prev)/dt``, saturated (compiled)."""
    return _bdot(np.ascontiguousarray(b_prev_body_T, dtype=float),
                 np.ascontiguousarray(b_now_body_T, dtype=float), float(dt_s), float(gain),
                 float(m_max_Am2))


@njit(cache=True)
def _bdot(b_prev, b_now, dt_s, gain, m_max):
    """`bdot_dipole` in the numpy expressions' order (``norm = sqrt(b·b)``, as numpy's)."""
    u_prev = b_prev / np.sqrt(b_prev @ b_prev)
    b_norm = np.sqrt(b_now @ b_now)
    u_now = b_now / b_norm
    return _saturate(-(gain / b_norm) * (u_now - u_prev) / dt_s, m_max)
