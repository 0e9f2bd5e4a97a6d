"""Compiled spherical-harmonic field kernel: B = -grad V in Earth-fixed Cartesian components.

The main field is the gradient of the scalar potential (WMM2025 Technical Report, Eqs. 2-4;
Langel 1987, "The main field", in Geomagnetism vol. 1, Eq. 4.8):

    V(r, θ, λ) = a Σ_{n=1}^{N} (a/r)^{n+1} Σ_{m=0}^{n} (g_n^m cos mλ + h_n^m sin mλ) P̆_n^m(cos θ),
    B = -∇V,

with a = 6371.2 km and P̆_n^m the Schmidt semi-normalised associated Legendre functions,
P̆_n^m = sqrt(2 (n-m)!/(n+m)!) P_n^m for m > 0 and P̆_n^0 = P_n^0 (no Condon-Shortley phase).

Pole-safe form. Instead of the spherical components, whose east component carries
P̆_n^m / sin θ (singular-looking at the poles), the kernel evaluates the gradient directly in
ECEF Cartesian components with the solid-harmonic recursions of Cunningham (1970), as given
for the gravity field by Montenbruck & Gill, "Satellite Orbits" (2000), section 3.2.4-3.2.5,
Eqs. 3.27-3.33. With V_nm + i W_nm = (a/r)^{n+1} P_nm(sin φ) e^{imλ} (unnormalised P_nm)

    V_mm = (2m-1) [x a/r² V_{m-1,m-1} - y a/r² W_{m-1,m-1}]
    W_mm = (2m-1) [x a/r² W_{m-1,m-1} + y a/r² V_{m-1,m-1}]
    V_nm = (2n-1)/(n-m) z a/r² V_{n-1,m} - (n+m-1)/(n-m) a²/r² V_{n-2,m}    (same for W)

starting from V_00 = a/r, W_00 = 0, and ∂V/∂x etc. follow from Eq. 3.33 with GM/R replaced
by a (so that the derivative comes out in nT). These polynomials in x, y, z are regular
everywhere outside the origin, so the poles need no special case and cost no accuracy. The
Schmidt coefficients are converted to the unnormalised ones once, when a model is loaded
(``unnormalise``).

Components in other frames are rotations of this vector: geocentric (X north, Y east, Z down)
is ``R_ned_ecef(φ', λ) @ B_ecef`` with φ' the geocentric latitude; geodetic NED is
``R_ned_ecef(φ, λ) @ B_ecef`` with φ the WGS-84 geodetic latitude — the WMM report's
rotation X = X' cos(φ'-φ) - Z' sin(φ'-φ), Z = X' sin(φ'-φ) + Z' cos(φ'-φ) (Eq. 17).
"""

import math

import numpy as np

from bench.jit import njit

# Reference radius of WMM and IGRF, m (WMM2025 Technical Report Table 1; IGRF-14).
A_REF_M = 6371200.0


def schmidt_factors(nmax: int) -> np.ndarray:
    """S[n, m] = P̆_n^m / P_n^m = sqrt(2 (n-m)!/(n+m)!) for m > 0, 1 for m = 0 (0 for m > n)."""
    s = np.zeros((nmax + 1, nmax + 1))
    for n in range(nmax + 1):
        s[n, 0] = 1.0
        for m in range(1, n + 1):
            s[n, m] = math.sqrt(2.0 * math.factorial(n - m) / math.factorial(n + m))
    return s


def unnormalise(g_nT, h_nT, gdot_nT_yr, hdot_nT_yr, nmax: int) -> np.ndarray:
    """Pack Schmidt coefficients truncated at ``nmax`` into the kernel's layout.

    Returns ``coef[4, nmax + 1, nmax + 1]`` = (C, S, Cdot, Sdot), the unnormalised
    coefficients ``C_nm = S[n, m] g_n^m`` etc. (nT, nT/yr), C-contiguous and read-only.
    """
    f = schmidt_factors(nmax)
    k = nmax + 1
    coef = np.empty((4, k, k))
    for i, a in enumerate((g_nT, h_nT, gdot_nT_yr, hdot_nT_yr)):
        coef[i] = f * np.asarray(a, dtype=float)[:k, :k]
    coef[:, 0, 0] = 0.0  # no monopole
    coef.flags.writeable = False
    return coef


@njit(cache=True)
def b_ecef_nT(coef, dt_yr, nmax, x_m, y_m, z_m):
    """Field (nT) in ECEF components at the ECEF point (x, y, z) in metres.

    ``coef`` from ``unnormalise``; the coefficients used are ``C + dt_yr Cdot`` (likewise S),
    degrees 1..nmax (nmax <= coef.shape[1] - 1). Regular at the poles; undefined at r = 0.
    """
    a = A_REF_M
    nn = nmax + 2
    V = np.empty((nn, nn))
    W = np.empty((nn, nn))
    r2 = x_m * x_m + y_m * y_m + z_m * z_m
    rho = a * a / r2
    x0 = a * x_m / r2
    y0 = a * y_m / r2
    z0 = a * z_m / r2
    # Zonal terms (m = 0).
    V[0, 0] = a / math.sqrt(r2)
    W[0, 0] = 0.0
    V[1, 0] = z0 * V[0, 0]
    W[1, 0] = 0.0
    for n in range(2, nn):
        V[n, 0] = ((2 * n - 1) * z0 * V[n - 1, 0] - (n - 1) * rho * V[n - 2, 0]) / n
        W[n, 0] = 0.0
    # Tesseral and sectorial terms.
    for m in range(1, nn):
        V[m, m] = (2 * m - 1) * (x0 * V[m - 1, m - 1] - y0 * W[m - 1, m - 1])
        W[m, m] = (2 * m - 1) * (x0 * W[m - 1, m - 1] + y0 * V[m - 1, m - 1])
        if m + 1 < nn:
            V[m + 1, m] = (2 * m + 1) * z0 * V[m, m]
            W[m + 1, m] = (2 * m + 1) * z0 * W[m, m]
        for n in range(m + 2, nn):
            V[n, m] = ((2 * n - 1) * z0 * V[n - 1, m] - (n + m - 1) * rho * V[n - 2, m]) / (n - m)
            W[n, m] = ((2 * n - 1) * z0 * W[n - 1, m] - (n + m - 1) * rho * W[n - 2, m]) / (n - m)
    # Gradient of the potential (Montenbruck & Gill Eq. 3.33 with GM/R -> a), then B = -grad V.
    gx = 0.0
    gy = 0.0
    gz = 0.0
    for n in range(1, nmax + 1):
        C = coef[0, n, 0] + dt_yr * coef[2, n, 0]
        gx -= C * V[n + 1, 1]
        gy -= C * W[n + 1, 1]
        gz -= (n + 1) * C * V[n + 1, 0]
        for m in range(1, n + 1):
            C = coef[0, n, m] + dt_yr * coef[2, n, m]
            S = coef[1, n, m] + dt_yr * coef[3, n, m]
            fac = (n - m + 1) * (n - m + 2)
            gx += 0.5 * ((-C * V[n + 1, m + 1] - S * W[n + 1, m + 1])
                         + fac * (C * V[n + 1, m - 1] + S * W[n + 1, m - 1]))
            gy += 0.5 * ((-C * W[n + 1, m + 1] + S * V[n + 1, m + 1])
                         + fac * (-C * W[n + 1, m - 1] + S * V[n + 1, m - 1]))
            gz += (n - m + 1) * (-C * V[n + 1, m] - S * W[n + 1, m])
    out = np.empty(3)
    out[0] = -gx
    out[1] = -gy
    out[2] = -gz
    return out


@njit(cache=True)
def b_ecef_T_vec(coef, dt_yr, nmax, r_ecef_m):
    """As ``b_ecef_nT`` for a position 3-vector (m), result in tesla (the hot path)."""
    b = b_ecef_nT(coef, dt_yr, nmax, r_ecef_m[0], r_ecef_m[1], r_ecef_m[2])
    b *= 1e-9
    return b
