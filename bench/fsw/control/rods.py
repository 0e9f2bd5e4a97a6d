"""Realising an ideal control torque with torque rods (paper section V.B, Eq. 36 discussion).

A dipole m produces tau = m x B, which has no component along B. The least-squares dipole
for an ideal torque u is m = (B x u) / |B|^2, giving tau = u - (u . b_hat) b_hat: exactly u
when u is perpendicular to B. It is then limited to m_max per axis:
- "projection" (default): scale the whole vector (direction kept);
- "clip": the paper's approach, clip each axis to its limit (changes the direction).
"""

import numpy as np

from bench.astro import compiled
from bench.fsw.control.bdot import _saturate
from bench.jit import njit


def dipole_for_torque(u_body_Nm: np.ndarray, b_body_T: np.ndarray, m_max_Am2: float,
                      method: str = "projection") -> np.ndarray:
    """The least-squares dipole for the ideal torque, limited per axis ("projection" or
    "clip"); compiled: `_dipole_for_torque`."""
    return _dipole_for_torque(np.asarray(u_body_Nm, dtype=float),
                              np.asarray(b_body_T, dtype=float), float(m_max_Am2),
                              method == "clip")


@njit(cache=True)
def _dipole_for_torque(u, b, m_max, clip):
    """``m = (b × u) / |b|²``, then clipped per axis (clip) or scaled (`bdot._saturate`)."""
    m = compiled.cross3(b, u) / (b @ b)
    return np.clip(m, -m_max, m_max) if clip else _saturate(m, m_max)
