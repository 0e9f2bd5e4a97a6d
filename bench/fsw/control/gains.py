"""PD gain design for the Prox-1 attitude control law, and the linear analysis of its loop.

Source: Pietruszewski & Spencer, "Prox-1 Attitude Determination and Control", section V.B
"Coarse Control Law Development", Eqs 7-35 (the fine law of section V.C reuses the same
gains, Eqs 16, 21, 22); the quaternion form is Eqs 61-63.

Model (Eqs 7-14, corrected; DESIGN §5)
--------------------------------------
Body axes are principal axes; at the nominal attitude they coincide with LVLH (x along
track, y = negative orbit normal, z = nadir; docs/conventions.md). The attitude is the
3-2-1 Euler angles (roll φ about x, pitch θ about y, yaw ψ about z) of the body relative to
LVLH, ``R_body_lvlh = R1(φ) R2(θ) R3(ψ)``. ω is the body rate relative to the *inertial*
frame (DESIGN §5, Eq 4); LVLH turns at ``w_lvlh = [0, -n, 0]`` (LVLH components) on a
circular orbit, so to first order ``ω ≈ [φ' - nψ, θ' - n, ψ' + nφ]``. Linearising Euler's
equations with the gravity-gradient torque 3n² a3 × J a3 (Eq 5) about that attitude gives,
with J1, J2, J3 the principal moments:

    J1 φ'' + a φ + b ψ' = T1          a = 4n²(J2 - J3)       (Eqs 7, 10)
    J2 θ'' + d θ        = T2          d = 3n²(J1 - J3)       (Eqs 8, 13)
    J3 ψ'' + c ψ - b φ' = T3          c = n²(J2 - J1)        (Eqs 9, 12)
                                      b = -n(J1 - J2 + J3)   (Eq 11)
                                      n = sqrt(μ / (Re + h)³) (Eq 14)

i.e. the standard form of Wie (Space Vehicle Dynamics and Control, 2nd ed., §7.2; Hughes,
Spacecraft Attitude Dynamics, §9.3): ``Ix φ'' + 4n²(Iy-Iz)φ - n(Ix-Iy+Iz)ψ' = Tx``,
``Iy θ'' + 3n²(Ix-Iz)θ = Ty``, ``Iz ψ'' + n²(Iy-Ix)ψ + n(Ix-Iy+Iz)φ' = Tz``. That textbook
form is what this module was checked against, and tests/test_gains.py also checks it
against a numerical linearisation of the full nonlinear equations (Euler + gravity gradient
+ 3-2-1 kinematics). With the paper's b (Eq 11) Eq 7 matches it as printed; Eq 9 does not
(see departures).

Control law (Eqs 15, 16, 21, 22): ``u_i = -kp_i·angle_i - kd_i·angle_rate_i``, the rates
being the Euler-angle rates relative to LVLH, i.e. ``ω - ω_lvlh`` in body axes to first
order (DESIGN §5: the derivative acting on the inertial rate biases pitch by kd·n/kp).
With a quaternion error ``δq`` of the body relative to LVLH (or to the commanded attitude),
Eqs 61-63 read ``u = -2 kp δq_vec - 2 kd δq_vec'``; since ``δq_vec ≈ angles/2`` and
``2 δq_vec' ≈ ω - ω_ref`` for small errors, the same gains apply.

Gain design (Eqs 17-35)
-----------------------
Requirement 1: a constant disturbance T_di gives a steady-state error no larger than the
allowed error e_i on each axis. Requirement 2: every closed-loop mode has damping ξ (√2/2).

1. Pitch (decoupled), Eqs 17-20: ``kp2 = T_d2/θ_ss - d`` (Eq 19) and
   ``kd2 = 2 ξ J2 sqrt((kp2 + d)/J2)`` (Eq 20).
2. Roll/yaw proportional gains from the final-value theorem, Eqs 26-29:
   ``φ_ss = T_d1/(a + kp1)``, ``ψ_ss = T_d3/(c + kp3)`` so ``kp1 = T_d1/φ_ss - a`` (Eq 28),
   ``kp3 = T_d3/ψ_ss - c`` (Eq 29). (The coupling drops out of the steady state: it acts
   through the rates only.)
3. Roll/yaw derivative gains, Eqs 25, 30-35: match the closed-loop characteristic
   polynomial Δ(s) (Eq 25) to ``(s² + 2ξω1 s + ω1²)(s² + 2ξω2 s + ω2²)`` (Eq 30) --
   four equations in kd1, kd3, ω1, ω2. Writing Ω1² = (a + kp1)/J1, Ω3² = (c + kp3)/J3:
   the s⁰ terms give ``u = ω1 ω2 = Ω1 Ω3`` (Eq 33); the s³ and s¹ terms give
   ``w = kd3/kd1`` (Eq 35); the s² term then gives kd1 (Eq 31, with v of Eq 34) and
   ``kd3 = w kd1`` (Eq 32).

   For 0 < ξ < 1 this closed form always exists and is exact: ω1 and ω2 come out real
   (ω1 + ω2 ≥ Ω1 + Ω3 ≥ 2 sqrt(Ω1Ω3)), so both roll/yaw modes have damping exactly ξ and
   no numerical solution is needed. ``design_pd_gains`` nevertheless checks the damping of
   every mode from the eigenvalues of the closed-loop matrix and raises if it is off.

Departures from the printed paper
---------------------------------
- Eq 9: the coupling term is ``-b φ'`` (printed ``+b φ'``). The gyroscopic coupling is
  skew (Wie); Eq 25's ``+b²`` already assumes it (with ``+b φ'`` Δ would have ``-b²``).
- Eq 9 (and Eq 7): the disturbance on the yaw equation is T_d3 (printed T_d2, T_d.).
- Eqs 16, 21 (62, 63) print k_n2, k_n1 (k_v1, k_n3): they are kp2, kp1 (kp1, kp3). Eq 20
  writes k_2d, k_2p for kd2, kp2.
- Eq 27: numerator is ``a + kp1`` (printed ``c + kp1``), giving ψ_ss = T_d3/(c + kp3).
- Eq 30: the s¹ coefficient is ``2 ω1 ω2 (ξ1 ω2 + ξ2 ω1)`` (printed ξ2 ω_n1 twice).
- Eq 33: ``u = sqrt((kp1 c + kp1 kp3 + a c + a kp3)/(J1 J3))`` (printed J1 J2, which gives
  kd3 < 0 and an unstable roll/yaw loop for the Table XVII inertia; tests/test_gains.py
  demonstrates it).
- Eq 35: ``w = (c + kp3 - u J3)/(u J1 - kp1 - a)`` is 0/0 when Ω1 = Ω3 (the roll and yaw
  axes' own stiffness frequencies coincide; with no coupling these are ω1 = ω2). With u =
  Ω1Ω3 the numerator is J3 Ω3 (Ω3 - Ω1) and the denominator J1 Ω1 (Ω3 - Ω1), so the
  removable factor cancels: ``w = J3 Ω3 / (J1 Ω1)``. That form is used always (it equals
  Eq 35 wherever Eq 35 is defined, and is well conditioned near Ω1 = Ω3).
- Eq 4 / the derivative term: ω is inertial; the PD derivative uses ω - ω_lvlh (above).
- Negative kp: if gravity-gradient stiffness alone meets the requirement (T_d/e below the
  axis stiffness), Eqs 19/28/29 give kp < 0; it is clipped to 0 (the error is then within
  the allowed error). With ``gravity_gradient_credit=False`` the requirement is met without
  counting on the gravity-gradient stiffness, ``kp = T_d/e - min(k_gg, 0) >= T_d/e``, which
  stays valid at large angles where the gravity-gradient torque is no longer linear and for
  pointing references that are not LVLH-fixed.

Sampled-data analysis
---------------------
The flight computer samples the state every T seconds, needs one full period to compute,
and holds the command (zero-order hold, DESIGN §4). ``sampled_data_analysis`` discretises
the plant exactly (``expm``), augments the state with the queued commands, and reports the
z-plane poles with their equivalent s-plane ``s = ln(z)/T`` frequency and damping, and the
gain/phase/delay margins per axis with the loop broken at that axis' plant input (the
other two axes closed).

Limitations: linear model about LVLH on a circular orbit; principal axes = body axes
(products of inertia are rejected above 1 % of the smallest principal moment); no actuator
saturation, no magnetic-torque geometry (the rods cannot produce torque along B), no
estimator dynamics -- those are what the 6-DOF bench is for.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import scipy.linalg
import scipy.optimize

from bench.astro.constants import MU_EARTH_M3PS2, R_EARTH_M

#: The paper's closed-loop damping ratio, √2/2 (section V.B, second design rule).
DAMPING_SQRT2_2 = math.sqrt(2.0) / 2.0

AXES = ("roll", "pitch", "yaw")

_PRODUCT_OF_INERTIA_TOL = 0.01  # relative to the smallest principal moment


def mean_motion_radps(altitude_m: float, mu_m3ps2: float = MU_EARTH_M3PS2,
                      r_earth_m: float = R_EARTH_M) -> float:
    """Circular-orbit mean motion n = sqrt(μ/(Re + h)³), rad/s (paper Eq 14).

    >>> round(mean_motion_radps(500e3), 8)
    0.00110678
    """
    a_m = r_earth_m + altitude_m
    if not (math.isfinite(a_m) and a_m > 0.0):
        raise ValueError(f"altitude gives a non-positive orbit radius: {altitude_m} m")
    return math.sqrt(mu_m3ps2 / a_m**3)


def principal_moments(inertia_kgm2) -> np.ndarray:
    """(J1, J2, J3) from a (3,) diagonal or a (3, 3) inertia, kg m².

    The linear model assumes the body axes are principal; products of inertia larger than
    1 % of the smallest principal moment raise ValueError rather than being ignored.
    """
    I = np.asarray(inertia_kgm2, dtype=float)
    if I.shape == (3, 3):
        if not np.allclose(I, I.T, rtol=0.0, atol=1e-12 * np.abs(I).max()):
            raise ValueError("inertia matrix is not symmetric")
        J = np.diag(I).copy()
        off = np.abs(I - np.diag(J)).max()
        if J.min() > 0.0 and off > _PRODUCT_OF_INERTIA_TOL * J.min():
            raise ValueError(f"products of inertia up to {off:g} kg m^2: the linear model "
                             "needs principal body axes; pass the principal moments")
    elif I.shape == (3,):
        J = I.copy()
    else:
        raise ValueError(f"inertia must be (3,) or (3, 3), got shape {I.shape}")
    if not (np.all(np.isfinite(J)) and np.all(J > 0.0)):
        raise ValueError(f"principal moments must be finite and > 0, got {J.tolist()}")
    if J[0] + J[1] < J[2] or J[1] + J[2] < J[0] or J[0] + J[2] < J[1]:
        raise ValueError(f"principal moments {J.tolist()} violate the triangle inequality")
    return J


@dataclass(frozen=True)
class OrbitCoefficients:
    """The constants of the linearised equations (paper Eqs 10-13), SI units.

    a, c, d are gravity-gradient stiffnesses (N m/rad) on roll, yaw, pitch; b is the
    gyroscopic roll/yaw coupling (N m s/rad), b = -n(J1 - J2 + J3).
    """

    a: float
    b: float
    c: float
    d: float

    @property
    def stiffness_Nm_per_rad(self) -> np.ndarray:
        """Gravity-gradient stiffness per axis (roll, pitch, yaw) = (a, d, c)."""
        return np.array([self.a, self.d, self.c])


def orbit_coefficients(inertia_kgm2, mean_motion_radps: float) -> OrbitCoefficients:
    """a, b, c, d of Eqs 10-13 for the principal moments and mean motion n."""
    J1, J2, J3 = principal_moments(inertia_kgm2)
    n = float(mean_motion_radps)
    if not (math.isfinite(n) and n >= 0.0):
        raise ValueError(f"mean motion must be finite and >= 0, got {n} rad/s")
    return OrbitCoefficients(a=4.0 * n**2 * (J2 - J3), b=-n * (J1 - J2 + J3),
                             c=n**2 * (J2 - J1), d=3.0 * n**2 * (J1 - J3))


@dataclass(frozen=True, eq=False)
class PdGains:
    """PD gains per axis (roll x, pitch y, yaw z): u = -kp·angle - kd·(rate relative to LVLH).

    ``kp_Nm_per_rad`` and ``kd_Nms_per_rad`` are read-only float arrays of shape (3,).
    (``eq=False``: arrays do not compare to a single bool; compare the arrays.)
    """

    kp_Nm_per_rad: np.ndarray
    kd_Nms_per_rad: np.ndarray

    def __post_init__(self):
        for name in ("kp_Nm_per_rad", "kd_Nms_per_rad"):
            v = np.array(getattr(self, name), dtype=float).reshape(-1)
            if v.shape != (3,) or not np.all(np.isfinite(v)):
                raise ValueError(f"{name} must be 3 finite numbers, got {v.tolist()}")
            v.setflags(write=False)
            object.__setattr__(self, name, v)

    def to_dict(self) -> dict:
        return {"kp_Nm_per_rad": self.kp_Nm_per_rad.tolist(),
                "kd_Nms_per_rad": self.kd_Nms_per_rad.tolist()}


def _per_axis(value, name: str) -> np.ndarray:
    v = np.broadcast_to(np.asarray(value, dtype=float), (3,)).copy()
    if not (np.all(np.isfinite(v)) and np.all(v > 0.0)):
        raise ValueError(f"{name} must be finite and > 0 (scalar or per axis), got {v.tolist()}")
    return v


def design_pd_gains(inertia_kgm2, mean_motion_radps: float, disturbance_torque_Nm,
                    allowed_error_rad, damping: float = DAMPING_SQRT2_2, *,
                    gravity_gradient_credit: bool = True) -> PdGains:
    """PD gains meeting a steady-state error bound and a damping ratio (paper Eqs 19-35).

    Args:
        inertia_kgm2: principal moments (3,) or a (3, 3) inertia with principal body axes.
        mean_motion_radps: orbit rate n (Eq 14; ``mean_motion_radps(altitude_m)``).
        disturbance_torque_Nm: constant disturbance T_d, scalar or per axis (roll, pitch, yaw).
        allowed_error_rad: allowed steady-state error e, scalar or per axis.
        damping: closed-loop damping ratio ξ of every mode, 0 < ξ < 1 (paper: √2/2).
        gravity_gradient_credit: True (the paper): the gravity-gradient stiffness counts
            toward the stiffness T_d/e the requirement needs, kp = T_d/e - k_gg (Eqs 19, 28,
            29; clipped at 0). False: kp = T_d/e - min(k_gg, 0) >= T_d/e.

    Steps (module docstring for the derivation and every departure from the print):
    Eq 19 kp2; Eq 20 kd2; Eqs 28-29 kp1, kp3; Eq 33 u (normalised by J1·J3, not J1·J2);
    Eq 34 v; Eq 35 w in its cancelled form J3Ω3/(J1Ω1) (no 0/0 at Ω1 = Ω3); Eq 31 kd1;
    Eq 32 kd3 = w·kd1. The result is checked from the closed-loop eigenvalues.

    >>> g = design_pd_gains([3.78, 3.80, 1.21], mean_motion_radps(500e3), 66.6808e-6,
    ...                     math.radians(40.0))
    >>> [round(float(k), 7) for k in g.kp_Nm_per_rad]
    [8.28e-05, 8.61e-05, 9.55e-05]
    """
    J = principal_moments(inertia_kgm2)
    J1, J2, J3 = J
    co = orbit_coefficients(J, mean_motion_radps)
    a, b, c, d = co.a, co.b, co.c, co.d
    Td = _per_axis(disturbance_torque_Nm, "disturbance torque")
    e = _per_axis(allowed_error_rad, "allowed error")
    xi = float(damping)
    if not 0.0 < xi < 1.0:
        raise ValueError(f"damping ratio must be in (0, 1), got {xi}")

    k_gg = co.stiffness_Nm_per_rad  # (a, d, c)
    needed = Td / e  # total stiffness the steady-state requirement needs, N m/rad
    if gravity_gradient_credit:
        kp = np.maximum(needed - k_gg, 0.0)  # Eqs 19, 28, 29 (clipped)
    else:
        kp = needed - np.minimum(k_gg, 0.0)
    kp1, kp2, kp3 = kp

    # Pitch, Eq 20.
    kd2 = 2.0 * xi * J2 * math.sqrt((kp2 + d) / J2)

    # Roll/yaw, Eqs 31-35 (corrected).
    k1, k3 = a + kp1, c + kp3  # closed-loop roll, yaw stiffness, > 0
    u = math.sqrt((kp1 * c + kp1 * kp3 + a * c + a * kp3) / (J1 * J3))  # Eq 33, J1·J3
    v = J1 * c + J1 * kp3 + a * J3 + kp1 * J3 + b**2  # Eq 34
    Om1, Om3 = math.sqrt(k1 / J1), math.sqrt(k3 / J3)
    w = (J3 * Om3) / (J1 * Om1)  # Eq 35 with the common factor (Ω3 - Ω1) cancelled
    num = 8.0 * u * J1**2 * J3**2 * xi**2 + 4.0 * v * xi**2 * J1 * J3 \
        - 16.0 * xi**4 * u * J1**2 * J3**2
    den = J3**2 + J1**2 * w**2 + 2.0 * J3 * J1 * w - 4.0 * w * xi**2 * J1 * J3
    if not (num > 0.0 and den > 0.0):  # cannot happen for 0 < ξ < 1 (module docstring)
        raise RuntimeError(f"Eq 31 has no real solution (numerator {num:g}, denominator "
                           f"{den:g})")
    kd1 = math.sqrt(num / den)  # Eq 31
    kd3 = w * kd1  # Eq 32

    gains = PdGains(kp_Nm_per_rad=kp, kd_Nms_per_rad=[kd1, kd2, kd3])
    modes = closed_loop_eigen(J, mean_motion_radps, gains)
    worst = max(abs(m.damping_ratio - xi) for m in modes)
    if worst > 1e-6 or any(m.eigenvalue.real >= 0.0 for m in modes):
        raise RuntimeError(f"closed-form gains missed damping {xi} by {worst:g}")
    return gains


def feedback_matrix(gains: PdGains) -> np.ndarray:
    """K (3x6) with u = -K x for the state x = [φ, θ, ψ, φ', θ', ψ']."""
    return np.hstack([np.diag(gains.kp_Nm_per_rad), np.diag(gains.kd_Nms_per_rad)])


def linear_model(inertia_kgm2, mean_motion_radps: float,
                 gains: PdGains | None = None) -> tuple[np.ndarray, np.ndarray]:
    """State-space (A, B) of the linearised attitude dynamics about LVLH (Eqs 7-14, corrected).

    State x = [φ, θ, ψ, φ', θ', ψ'] (3-2-1 angles of the body relative to LVLH, rad, and
    their rates, rad/s); input: body torque [T1, T2, T3], N m; ``x' = A x + B T``.
    Without ``gains`` A is the open loop; with ``gains`` A is the closed loop ``A0 - B K``
    under u = -kp·angles - kd·rates (``feedback_matrix``) and B is the disturbance input.
    """
    J = principal_moments(inertia_kgm2)
    co = orbit_coefficients(J, mean_motion_radps)
    stiffness = np.diag([co.a, co.d, co.c])
    gyro = np.array([[0.0, 0.0, co.b],  # J1 φ'' + a φ + b ψ' = T1   (Eq 7)
                     [0.0, 0.0, 0.0],
                     [-co.b, 0.0, 0.0]])  # J3 ψ'' + c ψ - b φ' = T3  (Eq 9 corrected)
    Jinv = np.diag(1.0 / J)
    A = np.block([[np.zeros((3, 3)), np.eye(3)], [-Jinv @ stiffness, -Jinv @ gyro]])
    B = np.vstack([np.zeros((3, 3)), Jinv])
    if gains is not None:
        A = A - B @ feedback_matrix(gains)
    return A, B


class Mode(NamedTuple):
    """One closed-loop eigenvalue (1/s) with its natural frequency (rad/s) and damping."""

    eigenvalue: complex
    natural_frequency_radps: float
    damping_ratio: float


def _mode(s: complex) -> Mode:
    s = complex(s)
    wn = abs(s)
    if math.isinf(wn):
        return Mode(s, math.inf, 1.0)
    return Mode(s, wn, -s.real / wn if wn > 0.0 else math.nan)


def _sorted_modes(eigs) -> list[Mode]:
    modes = [_mode(s) for s in eigs]
    return sorted(modes, key=lambda m: (m.natural_frequency_radps, -m.eigenvalue.imag))


def closed_loop_eigen(inertia_kgm2, mean_motion_radps: float, gains: PdGains) -> list[Mode]:
    """Eigenvalues of the continuous closed loop, slowest first, with ω_n = |s| and
    ζ = -Re(s)/|s| (conjugate pairs both listed)."""
    A, _ = linear_model(inertia_kgm2, mean_motion_radps, gains)
    return _sorted_modes(np.linalg.eigvals(A))


class SampledPole(NamedTuple):
    """A z-plane pole and its equivalent s = ln(z)/T, ω_n = |s|, ζ = -Re(s)/|s|.

    A pole at z = 0 (pure delay) has s = -inf, ω_n = inf and ζ = 1."""

    z: complex
    s: complex
    natural_frequency_radps: float
    damping_ratio: float


@dataclass(frozen=True)
class AxisMargins:
    """Stability margins with the loop broken at one axis' plant input, other axes closed.

    Loop gain L(z) with the closed loop 1 + k L = 0 at k = 1. ``gain_margin_dB`` is how much
    the loop gain may rise before a pole reaches the unit circle (+inf if never);
    ``lower_gain_margin_dB`` how much it may fall (-inf if it may fall to zero).
    ``phase_margin_deg`` is the smallest at any unity-gain crossover, ``delay_margin_s`` the
    extra pure delay that closes it (PM/ω_c, the smallest over crossovers).
    """

    axis: str
    gain_margin_dB: float
    phase_crossover_radps: float
    lower_gain_margin_dB: float
    phase_margin_deg: float
    gain_crossover_radps: float
    delay_margin_s: float


@dataclass(frozen=True, eq=False)
class SampledDataAnalysis:
    """Discrete closed loop: ZOH plant, ``delay_periods`` of computation delay.

    State ``[x_k, q_1 .. q_D]``: the plant state and the D queued torque commands (q_1 is
    the one held over the current period). ``phi``/``gamma`` are the ZOH plant matrices,
    ``a_closed`` the closed-loop transition matrix.
    """

    period_s: float
    delay_periods: int
    phi: np.ndarray
    gamma: np.ndarray
    a_closed: np.ndarray
    poles: list[SampledPole]
    margins: tuple[AxisMargins, AxisMargins, AxisMargins]

    @property
    def stable(self) -> bool:
        return max(abs(p.z) for p in self.poles) < 1.0


def zoh_discretise(A: np.ndarray, B: np.ndarray, period_s: float):
    """(Φ, Γ) = (e^{AT}, ∫₀ᵀ e^{Aτ} dτ B) for a zero-order-held input (Van Loan block expm)."""
    n, m = B.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n], M[:n, n:] = A, B
    E = scipy.linalg.expm(M * period_s)
    return E[:n, :n], E[:n, n:]


def _closed_and_broken(phi, gamma, K, D, axis):
    """Closed-loop matrix, and the broken loop (F, G, H) at plant input ``axis`` (or None)."""
    nx, nu = gamma.shape
    N = nx + D * nu
    P = np.eye(nu)
    if axis is not None:
        P[axis, axis] = 0.0
    F = np.zeros((N, N))
    G = np.zeros((N, 1))
    H = np.zeros((1, N))
    if D == 0:
        F[:, :] = phi - gamma @ P @ K
        if axis is not None:
            G[:, 0] = gamma[:, axis]
            H[0, :] = -K[axis]
    else:
        F[:nx, :nx] = phi
        F[:nx, nx:nx + nu] = gamma @ P
        for j in range(D - 1):  # the queue shifts: q_j <- q_{j+1}
            F[nx + j * nu:nx + (j + 1) * nu, nx + (j + 1) * nu:nx + (j + 2) * nu] = np.eye(nu)
        F[nx + (D - 1) * nu:, :nx] = -K  # newest command computed from x_k
        if axis is not None:
            G[:nx, 0] = gamma[:, axis]
            H[0, nx + axis] = 1.0
    return F, G, H


def _loop_gain(F, G, H, omega, T):
    """L(e^{jωT}) = -H (zI - F)^-1 G, vectorised over ω."""
    z = np.exp(1j * np.asarray(omega) * T)
    N = F.shape[0]
    M = z[:, None, None] * np.eye(N)[None] - F[None]
    rhs = np.broadcast_to(G.astype(complex), (len(z), N, 1))
    x = np.linalg.solve(M, rhs)
    return -(H[None] @ x)[:, 0, 0]


def _margins(F, G, H, T, axis_name) -> AxisMargins:
    nyq = math.pi / T
    z_open = np.linalg.eigvals(F)
    z_open = z_open[np.abs(z_open) > 0.0]
    freqs = np.abs(np.log(z_open.astype(complex))) / T
    freqs = freqs[freqs > 0.0]
    # Start three decades below the slowest broken-loop pole; dense log grid to Nyquist.
    w_lo = max(1e-3 * (freqs.min() if freqs.size else nyq * 1e-6), nyq * 1e-9)
    w = np.geomspace(w_lo, nyq, 20001)
    L = _loop_gain(F, G, H, w, T)

    def Lof(x):
        return _loop_gain(F, G, H, [x], T)[0]

    def refine(f, lo, hi):
        try:
            return scipy.optimize.brentq(f, lo, hi, xtol=1e-15, rtol=1e-13)
        except ValueError:  # no sign change after all (a grid value exactly 0)
            return None

    up, down = [math.inf], [0.0]  # gain factors at which a pole reaches |z| = 1
    w_pc, pm_best, w_gc, dm_best = math.nan, math.inf, math.nan, math.inf
    im = L.imag
    # The last interval ends at z = -1, where L is real (handled below).
    for i in range(len(w) - 2):
        if np.sign(im[i]) != np.sign(im[i + 1]):
            wr = refine(lambda x: Lof(x).imag, w[i], w[i + 1])
            if wr is None:
                continue
            Lr = Lof(wr)
            # Im(L) also changes sign through a pole on the unit circle (an undamped
            # broken-loop mode, |L| -> inf): that is not a crossing of the real axis.
            if Lr.real < 0.0 and abs(Lr.imag) <= 1e-6 * abs(Lr):
                k = 1.0 / abs(Lr.real)
                (up if k > 1.0 else down).append(k)
                if k > 1.0 and k <= min(up):
                    w_pc = wr
    if L[-1].real < 0.0:  # z = -1 is always on the real axis
        k = 1.0 / abs(L[-1].real)
        (up if k > 1.0 else down).append(k)
        if k > 1.0 and k <= min(up):
            w_pc = nyq
    mag = np.log(np.abs(L))
    for i in range(len(w) - 1):
        if np.sign(mag[i]) != np.sign(mag[i + 1]):
            wr = refine(lambda x: math.log(abs(Lof(x))), w[i], w[i + 1])
            if wr is None:
                continue
            pm = math.degrees(np.angle(-Lof(wr)))
            if pm < pm_best:
                pm_best, w_gc = pm, wr
            if pm > 0.0:
                dm_best = min(dm_best, math.radians(pm) / wr)
    return AxisMargins(axis=axis_name,
                       gain_margin_dB=20.0 * math.log10(min(up)),
                       phase_crossover_radps=w_pc,
                       lower_gain_margin_dB=(20.0 * math.log10(max(down)) if max(down) > 0
                                             else -math.inf),
                       phase_margin_deg=pm_best, gain_crossover_radps=w_gc,
                       delay_margin_s=dm_best)


def sampled_data_analysis(inertia_kgm2, mean_motion_radps: float, gains: PdGains,
                          period_s: float, delay_periods: int = 1) -> SampledDataAnalysis:
    """The PD loop as the flight computer runs it: sample, compute, hold.

    The state is sampled at t_k, the command computed from it is applied ``delay_periods``
    periods later and held for one period (zero-order hold). Returns the discrete closed
    loop, its poles (with equivalent s-plane frequency and damping) and per-axis margins
    (loop broken at that axis' plant input, other axes closed; frequency response evaluated
    on the unit circle up to the Nyquist rate π/T).
    """
    T = float(period_s)
    if not (math.isfinite(T) and T > 0.0):
        raise ValueError(f"control period must be > 0 s, got {period_s}")
    D = int(delay_periods)
    if D != delay_periods or D < 0:
        raise ValueError(f"delay_periods must be a whole number >= 0, got {delay_periods}")
    A, B = linear_model(inertia_kgm2, mean_motion_radps)
    K = feedback_matrix(gains)
    phi, gamma = zoh_discretise(A, B, T)
    a_cl, _, _ = _closed_and_broken(phi, gamma, K, D, None)
    poles = []
    for z in np.linalg.eigvals(a_cl):
        z = complex(z)
        if abs(z) == 0.0:
            poles.append(SampledPole(z, complex(-math.inf, 0.0), math.inf, 1.0))
            continue
        m = _mode(np.log(z) / T)
        poles.append(SampledPole(z, m.eigenvalue, m.natural_frequency_radps, m.damping_ratio))
    poles.sort(key=lambda p: (p.natural_frequency_radps, -p.s.imag))
    margins = tuple(_margins(*_closed_and_broken(phi, gamma, K, D, i), T, AXES[i])
                    for i in range(3))
    return SampledDataAnalysis(period_s=T, delay_periods=D, phi=phi, gamma=gamma,
                               a_closed=a_cl, poles=poles, margins=margins)
