"""Realising an ideal control torque with torque rods (paper section V.B, Eq. 36 discussion).

A dipole m produces tau = m x B, which has no component along B. The least-squares dipole
for an ideal torque u is m = (B x u) / |B|^2, giving tau = u - (u . b_hat) b_hat: exactly u
when u is perpendicular to B. It is then limited to m_max per axis:
- "projection" (default): scale the whole vector (direction kept);
- "clip": the paper's approach, clip each axis to its limit (changes the direction).
"""

import numpy as np

from bench.astro.vector import cross3
from bench.fsw.control.bdot import saturate_per_axis


def dipole_for_torque(u_body_Nm: np.ndarray, b_body_T: np.ndarray, m_max_Am2: float,
                      method: str = "projection") -> np.ndarray:
    m = cross3(b_body_T, u_body_Nm) / float(b_body_T @ b_body_T)
    if method == "clip":
        return np.clip(m, -m_max_Am2, m_max_Am2)
    return saturate_per_axis(m, m_max_Am2)
