"""Centred tilted dipole: the degree-1 part of a main-field model, written in closed form.

    B(r) = μ0/(4π) (3 (m·r̂) r̂ - m) / |r|³                         (Griffiths, Eq. 5.89)

The degree-1 potential V = a (a/r)² (g_1^0 cos θ + (g_1^1 cos λ + h_1^1 sin λ) sin θ)
= a³ (g·r̂)/r² with g = (g_1^1, h_1^1, g_1^0) in ECEF components, and the dipole potential
is μ0/(4π) (m·r̂)/r², so m = (4π/μ0) a³ (g_1^1, h_1^1, g_1^0) (Langel 1987, section 4.2;
WMM2025 Technical Report section 2.1). For 2025, g_1^0 < 0: m points to the southern
hemisphere, |m| ≈ 7.7e22 A m², axis ~9.2 deg from the rotation axis.
"""

import math

import numpy as np

from bench.geomag.sh_kernel import A_REF_M
from bench.jit import njit

# Vacuum permeability, N/A² (CODATA 2018). It cancels between m and B; kept for the formula.
MU0_NPA2 = 1.25663706212e-6


def dipole_moment_ecef_Am2(g10_nT: float, g11_nT: float, h11_nT: float) -> np.ndarray:
    """Dipole moment (A m², ECEF components) of the degree-1 Gauss coefficients (nT)."""
    g_T = 1e-9 * np.array([g11_nT, h11_nT, g10_nT], dtype=float)
    return (4.0 * math.pi / MU0_NPA2) * A_REF_M**3 * g_T


@njit(cache=True)
def dipole_b_T(m_Am2, r_m):
    """B (T) of a dipole ``m_Am2`` at the origin, at ``r_m`` (same frame, m). r != 0."""
    x, y, z = r_m[0], r_m[1], r_m[2]
    r2 = x * x + y * y + z * z
    r = math.sqrt(r2)
    k = MU0_NPA2 / (4.0 * math.pi) / (r2 * r)
    mr = (m_Am2[0] * x + m_Am2[1] * y + m_Am2[2] * z) / r2  # (m·r̂)/|r|
    out = np.empty(3)
    out[0] = k * (3.0 * mr * x - m_Am2[0])
    out[1] = k * (3.0 * mr * y - m_Am2[1])
    out[2] = k * (3.0 * mr * z - m_Am2[2])
    return out
