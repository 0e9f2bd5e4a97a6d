"""Compiled (numba) kernels of the MEKF's propagation and measurement correction.

The filter of `mag_mekf` (coarse and fine ADCS) propagates to every measurement: the fine
ADCS five times a second to the star tracker's readings plus once at the cycle's end, each
time an RK4 step of the gyrostat with the attitude-dependent torques at every stage, the
error-dynamics matrix F, Φ = exp(F dt) with the process noise's integral Qd, and
P = Φ P Φᵀ + Qd. In numpy
on these small matrices that cost ~0.4 ms a call, nearly all of it per-call overhead; compiled
it is a few tens of µs. The mathematics is the one `mag_mekf` documents (Markley & Crassidis
2014 §6.2.4; Eq. 60 corrected, DESIGN §5; Van Loan 1978; Moler & Van Loan 2003, method 3;
Gelb 1974 §4.4);
`mag_mekf`'s public functions are thin wrappers over these kernels.

Optional inputs (position, field, residual dipole, the torque-bias and dipole-error states)
are passed as arrays with flags or column indices (−1: absent), since a compiled function
cannot take None the way the wrappers do. The quaternion helpers are `bench.astro.compiled`'s;
tests/test_mekf_kernels.py checks the kernels against the previous numpy implementation.

Units are SI (rad, rad/s, N m, N m s, m, T, A m², s); quaternions scalar-first Hamilton,
``q_eci_body`` maps body components to ECI.
"""

import math

import numpy as np

from bench.astro.compiled import cross3 as _cross
from bench.astro.compiled import q_conj as _conj
from bench.astro.compiled import q_from_rotvec as _from_rotvec
from bench.astro.compiled import q_mul as _mul
from bench.astro.compiled import q_normalize as _normalize_dot
from bench.astro.compiled import q_normalize_summed as _normalize
from bench.astro.compiled import q_rotate as _rotate
from bench.astro.compiled import q_to_rotvec as _to_rotvec
from bench.astro.constants import MU_EARTH_M3PS2
from bench.jit import njit


@njit(cache=True)
def skew(v):
    """Cross-product matrix: ``skew(a) @ b == np.cross(a, b)``."""
    S = np.zeros((3, 3))
    S[0, 1], S[0, 2] = -v[2], v[1]
    S[1, 0], S[1, 2] = v[2], -v[0]
    S[2, 0], S[2, 1] = -v[1], v[0]
    return S


@njit(cache=True)
def _rotate_conj(q, v):
    """``q* ⊗ v ⊗ q`` (`q_rotate` by the conjugate: ECI to body) as three floats."""
    w, ux, uy, uz = q[0], -q[1], -q[2], -q[3]
    vx, vy, vz = v[0], v[1], v[2]
    tx, ty, tz = 2.0 * (uy * vz - uz * vy), 2.0 * (uz * vx - ux * vz), 2.0 * (ux * vy - uy * vx)
    return (vx + w * tx + (uy * tz - uz * ty), vy + w * ty + (uz * tx - ux * tz),
            vz + w * tz + (ux * ty - uy * tx))


@njit(cache=True)
def _mv(A, x0, x1, x2):
    """A x for a 3 x 3 A, as three floats."""
    return (A[0, 0] * x0 + A[0, 1] * x1 + A[0, 2] * x2,
            A[1, 0] * x0 + A[1, 1] * x1 + A[1, 2] * x2,
            A[2, 0] * x0 + A[2, 1] * x1 + A[2, 2] * x2)


@njit(cache=True)
def _m3(A, B):
    """A B for 3 x 3 matrices, in loops (a BLAS call costs more than the product)."""
    C = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            C[i, j] = A[i, 0] * B[0, j] + A[i, 1] * B[1, j] + A[i, 2] * B[2, j]
    return C


@njit(cache=True)
def _environment_torque(q_eci_body, J, r_eci_m, b_eci_T, m_res_body_Am2, use_gravity,
                        use_dipole):
    """`environment_torque` as three floats."""
    tx = ty = tz = 0.0
    if use_gravity:
        rx, ry, rz = _rotate_conj(q_eci_body, r_eci_m)
        jx, jy, jz = _mv(J, rx, ry, rz)
        k = 3.0 * MU_EARTH_M3PS2 / (rx * rx + ry * ry + rz * rz) ** 2.5
        tx, ty, tz = k * (ry * jz - rz * jy), k * (rz * jx - rx * jz), k * (rx * jy - ry * jx)
    if use_dipole:
        bx, by, bz = _rotate_conj(q_eci_body, b_eci_T)
        mx, my, mz = m_res_body_Am2[0], m_res_body_Am2[1], m_res_body_Am2[2]
        tx, ty, tz = tx + (my * bz - mz * by), ty + (mz * bx - mx * bz), tz + (mx * by - my * bx)
    return tx, ty, tz


@njit(cache=True)
def environment_torque(q_eci_body, J, r_eci_m, b_eci_T, m_res_body_Am2, use_gravity,
                       use_dipole):
    """Gravity gradient ``3μ/r⁵ r_b × J r_b`` (paper Eq. 5; ``use_gravity``) plus the
    residual-dipole torque ``m × b_b`` (``use_dipole``), body axes, N m."""
    return np.array(_environment_torque(q_eci_body, J, r_eci_m, b_eci_T, m_res_body_Am2,
                                        use_gravity, use_dipole))


@njit(cache=True)
def _derivative(x, J, Jinv, tau, h, r_eci, b_eci, m_res, use_gravity, use_dipole, out):
    """x = [q, ω] (7): ``q̇ = ½ q ⊗ [0, ω]``, ``J ω̇ = −ω × (J ω + h_w) + τ`` (+ the
    attitude-dependent torques) into out (7), scalar code (no temporaries)."""
    q0, q1, q2, q3 = x[0], x[1], x[2], x[3]
    w0, w1, w2 = x[4], x[5], x[6]
    out[0] = 0.5 * (-q1 * w0 - q2 * w1 - q3 * w2)
    out[1] = 0.5 * (q0 * w0 + q2 * w2 - q3 * w1)
    out[2] = 0.5 * (q0 * w1 - q1 * w2 + q3 * w0)
    out[3] = 0.5 * (q0 * w2 + q1 * w1 - q2 * w0)
    tx, ty, tz = tau[0], tau[1], tau[2]
    if use_gravity or use_dipole:
        ex, ey, ez = _environment_torque(x[0:4], J, r_eci, b_eci, m_res, use_gravity,
                                         use_dipole)
        tx, ty, tz = tx + ex, ty + ey, tz + ez
    lx, ly, lz = _mv(J, w0, w1, w2)
    lx, ly, lz = lx + h[0], ly + h[1], lz + h[2]
    out[4], out[5], out[6] = _mv(Jinv, tx - (w1 * lz - w2 * ly), ty - (w2 * lx - w0 * lz),
                                 tz - (w0 * ly - w1 * lx))


@njit(cache=True)
def rk4_step(q, w, dt, J, Jinv, tau, h, r_eci, b_eci, m_res, use_gravity, use_dipole):
    """One RK4 step of ``q̇ = ½ q ⊗ [0, ω]``, ``J ω̇ = −ω × (J ω + h_w) + τ + τ_env(q)``
    (torque, wheel momentum, position and field held); the quaternion renormalised."""
    x0 = np.empty(7)
    x0[0:4] = q
    x0[4:7] = w
    k = np.empty((4, 7))
    x = np.empty(7)
    _derivative(x0, J, Jinv, tau, h, r_eci, b_eci, m_res, use_gravity, use_dipole, k[0])
    for stage in range(1, 4):
        c = dt if stage == 3 else 0.5 * dt
        for i in range(7):
            x[i] = x0[i] + c * k[stage - 1, i]
        _derivative(x, J, Jinv, tau, h, r_eci, b_eci, m_res, use_gravity, use_dipole,
                    k[stage])
    for i in range(7):
        x[i] = x0[i] + dt / 6.0 * (k[0, i] + 2.0 * k[1, i] + 2.0 * k[2, i] + k[3, i])
    return _normalize(x[0:4]), x[4:7].copy()


@njit(cache=True)
def error_dynamics(w, J, h, Jinv, r_body_m, b_body_T, m_res_body_Am2, use_gravity, use_field,
                   use_dipole, n_state, torque_col, dipole_col, torque_bias_scale):
    """F (n x n) of ``ẋ = F x``, x = [δθ, δω(, δτ_b)(, δm)] (`mag_mekf.error_dynamics_matrix`):
    ``δθ̇ = −[ω×] δθ + δω``; ``J δω̇ = ([(J ω + h_w)×] − [ω×] J) δω + (∂τ/∂δθ) δθ + s δτ_b
    − [b×] δm`` with ``∂τ/∂δθ = 3μ/r⁵ ([r×] J − [(J r)×]) [r×]`` (gravity gradient) +
    ``[m×][b×]`` (residual dipole, ``use_dipole``: field and dipole given). torque_col /
    dipole_col: first column of the torque-bias / dipole-error states, −1 if absent (the
    dipole-error block needs ``use_field``)."""
    W = skew(w)
    F = np.zeros((n_state, n_state))
    F[0:3, 0:3] = -W
    for i in range(3):
        F[i, 3 + i] = 1.0
    lx, ly, lz = _mv(J, w[0], w[1], w[2])
    F[3:6, 3:6] = _m3(Jinv, skew(np.array([lx + h[0], ly + h[1], lz + h[2]])) - _m3(W, J))
    dtau = np.zeros((3, 3))
    if use_gravity:
        r = r_body_m
        k = 3.0 * MU_EARTH_M3PS2 / (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]) ** 2.5
        R = skew(r)
        dtau += k * _m3(_m3(R, J) - skew(np.array(_mv(J, r[0], r[1], r[2]))), R)
    if use_dipole:
        dtau += _m3(skew(m_res_body_Am2), skew(b_body_T))
    F[3:6, 0:3] = _m3(Jinv, dtau)
    if torque_col >= 0:
        F[3:6, torque_col:torque_col + 3] = Jinv * torque_bias_scale
    if dipole_col >= 0 and use_field:  # τ = m × b: ∂τ/∂m = −[b×]
        F[3:6, dipole_col:dipole_col + 3] = -_m3(Jinv, skew(b_body_T))
    return F


@njit(cache=True)
def row_pattern(A):
    """The non-zero entries of each row of A (n x m): (count per row (n), their columns in
    order (n x m, the first count[i] of row i))."""
    n, m = A.shape
    count = np.zeros(n, dtype=np.int64)
    cols = np.empty((n, m), dtype=np.int64)
    for i in range(n):
        for j in range(m):
            if A[i, j] != 0.0:
                cols[i, count[i]] = j
                count[i] += 1
    return count, cols


@njit(cache=True)
def sparse_rows_dot(A, count, cols, B, out):
    """out = A B over A's non-zero entries (`row_pattern`), each row a sum of B's rows in
    column order. The fine filter's F has six zero rows of twelve (the bias states' own
    dynamics) and three of three entries: at most 45 of 144 entries, a third of a dense
    product's multiplications."""
    m = B.shape[1]
    for i in range(A.shape[0]):
        for j in range(m):
            out[i, j] = 0.0
        for k in range(count[i]):
            c = cols[i, k]
            a = A[i, c]
            for j in range(m):
                out[i, j] += a * B[c, j]


@njit(cache=True)
def discretize(F, Qc, dt_s, order=12):
    """Φ = expm(F dt) and Qd = ∫₀^dt Φ(s) Qc Φ(s)ᵀ ds (F held constant; the integral Van
    Loan's 2n x 2n block exponential gives, Van Loan 1978), symmetrised.

    Both as Taylor series with scaling and squaring (Moler & Van Loan 2003, method 3): with
    h = dt/2^s so that ‖F h‖₁ ≤ 1/4, ``Φ(h) = Σ Uₖ``, ``Uₖ = Uₖ₋₁ F h / k``, and Qd(h) the
    series of the Lyapunov equation ``Q̇ = F Q + Q Fᵀ + Qc``, Q(0) = 0 (Gelb 1974 §4.4):
    ``Qd(h) = Σₖ≥₁ Yₖ``, ``Y₁ = Qc h``, ``Yₖ = (F h Yₖ₋₁ + (F h Yₖ₋₁)ᵀ) / k`` (each term
    symmetric), to ``order`` terms (truncation ≤ 0.5^12/13! ≈ 4e-14 relative); then s times
    ``Qd(2h) = Qd(h) + Φ(h) Qd(h) Φ(h)ᵀ``, ``Φ(2h) = Φ(h)²``. Since F h commutes with its
    powers, ``Uₖ₋₁ F h = F h Uₖ₋₁`` and one n x 2n product a term, ``F h [Yₖ₋₁, Uₖ₋₁]``,
    gives both series, where the block exponential takes a 2n x 2n by 2n x 2n one. The
    terms' products run over F's non-zero entries (`sparse_rows_dot`)."""
    n = F.shape[0]
    X = F * dt_s
    norm = np.max(np.sum(np.abs(X), axis=0))
    s = max(0, math.ceil(math.log2(norm / 0.25))) if norm > 0.25 else 0
    X = X / (2.0 ** s)
    count, cols = row_pattern(X)
    YU = np.empty((n, 2 * n))  # [Yₖ, Uₖ]: X Uₖ₋₁ = Uₖ₋₁ X, so one product gives both
    YU[:, :n] = Qc * (dt_s / (2.0 ** s))
    YU[:, n:] = X
    Qd = YU[:, :n].copy()
    Phi = np.eye(n) + X
    Z = np.empty((n, 2 * n))
    for k in range(2, order + 1):
        sparse_rows_dot(X, count, cols, YU, Z)
        inv_k = 1.0 / k
        for i in range(n):
            for j in range(n):
                y = (Z[i, j] + Z[j, i]) * inv_k
                YU[i, j] = y
                Qd[i, j] += y
            if count[i]:  # Uₖ's row i is zero where X's is
                for j in range(n):
                    u = Z[i, n + j] * inv_k
                    YU[i, n + j] = u
                    Phi[i, j] += u
    for _ in range(s):
        Qd = Qd + Phi @ Qd @ np.ascontiguousarray(Phi.T)
        Phi = Phi @ Phi
    return Phi, 0.5 * (Qd + Qd.T)


@njit(cache=True)
def propagate(q, w, P, dt_s, max_substep_s, J, Jinv, Qc, tau, h, r_eci_m, b_eci_T,
              m_res_body_Am2, torque_bias, dipole_error, use_gravity, use_field, use_dipole,
              torque_col, dipole_col, torque_bias_scale):
    """The MEKF's prediction over dt_s (`mag_mekf.MagMekf.propagate`): the known torque plus
    the torque bias times its scale (torque-bias states at ``torque_col``), the calibrated
    residual dipole plus its estimated error (dipole-error states at ``dipole_col``), then on
    each of ``ceil(dt/max_substep)`` equal sub-steps, RK4 of the estimate (`rk4_step`), F at
    the sub-step's mean rate with the position and field rotated by the sub-step's initial
    attitude (`error_dynamics`), Φ and Qd (`discretize`), ``P ← Φ P Φᵀ + Qd``.
    Returns (q, w, P symmetrised)."""
    if torque_col >= 0:
        tau = tau + torque_bias_scale * torque_bias
    if dipole_col >= 0:
        m_res_body_Am2 = m_res_body_Am2 + dipole_error
    n = max(1, math.ceil(dt_s / max_substep_s - 1e-9))
    step = dt_s / n
    nx = P.shape[0]
    r_body = np.zeros(3)
    b_body = np.zeros(3)
    for _ in range(n):
        q_next, w_next = rk4_step(q, w, step, J, Jinv, tau, h, r_eci_m, b_eci_T,
                                  m_res_body_Am2, use_gravity, use_dipole)
        qc = _conj(q)
        if use_gravity:
            r_body = _rotate(qc, r_eci_m)
        if use_field:
            b_body = _rotate(qc, b_eci_T)
        F = error_dynamics(0.5 * (w + w_next), J, h, Jinv, r_body, b_body, m_res_body_Am2,
                           use_gravity, use_field, use_dipole, nx, torque_col, dipole_col,
                           torque_bias_scale)
        Phi, Qd = discretize(F, Qc, step)
        P = Phi @ P @ np.ascontiguousarray(Phi.T) + Qd
        q, w = q_next, w_next
    return q, w, 0.5 * (P + P.T)


@njit(cache=True)
def reset_jacobian(dtheta_rad, n_state):
    """G (n x n) mapping the post-update error onto the reset estimate's error.

    After ``q̂⁺ = q̂ ⊗ δq(a)`` the true error is ``log(δq(a)⁻¹ ⊗ δq(b))``
    ``= (b − a) − ½ a × b + O(3) = (I − ½[a×])(b − a) + O(3)`` (BCH, Hamilton product), so
    ``G = diag(I − ½[a×], I(, I))`` with ``a`` the applied correction δθ.
    """
    G = np.eye(n_state)
    G[0:3, 0:3] -= 0.5 * skew(dtheta_rad)
    return G


@njit(cache=True)
def correct(P, nu, H, S, R, gate_nis):
    """Kalman correction (`mag_update`, `attitude_update`): ``nis = νᵀ S⁻¹ ν``; if nis ≤ gate,
    ``K = P Hᵀ S⁻¹`` (Eq. 53; S symmetric), ``dx = K ν``, the Joseph form
    ``P = (I − KH) P (I − KH)ᵀ + K R Kᵀ``, then the reset ``P ← G P Gᵀ`` (`reset_jacobian`)
    and symmetrised. Returns (nis, applied, dx, P); not applied: dx zero, P unchanged.

    In loops over H's non-zero columns (the attitude's three, and the magnetometer bias's):
    S⁻¹ [ν, H P] in one solve, ``B = (I − KH) P = P − K (H P)``, ``(I − KH) P (I − KH)ᵀ =
    B − (B Hᵀ) Kᵀ``, and G, the identity but for its attitude block, applied to three rows
    and three columns."""
    nx = P.shape[0]
    m = nu.shape[0]
    used = np.zeros(nx, dtype=np.bool_)
    for i in range(m):
        for j in range(nx):
            if H[i, j] != 0.0:
                used[j] = True
    cols = np.nonzero(used)[0]
    rhs = np.zeros((m, nx + 1))  # [ν, H P]
    for i in range(m):
        rhs[i, 0] = nu[i]
        for c in cols:
            a = H[i, c]
            for j in range(nx):
                rhs[i, 1 + j] += a * P[c, j]
    X = np.linalg.solve(S, rhs)
    nis = 0.0
    for i in range(m):
        nis += nu[i] * X[i, 0]
    if nis > gate_nis:
        return nis, False, np.zeros(nx), P
    K = np.ascontiguousarray(X[:, 1:].T)
    dx = np.zeros(nx)
    B = P.copy()
    for i in range(nx):
        for l in range(m):
            dx[i] += K[i, l] * nu[l]
            kil = K[i, l]
            for j in range(nx):
                B[i, j] -= kil * rhs[l, 1 + j]
    BHt = np.zeros((nx, m))
    KR = np.zeros((nx, m))
    for i in range(nx):
        for l in range(m):
            for c in cols:
                BHt[i, l] += B[i, c] * H[l, c]
            for j in range(m):
                KR[i, l] += K[i, j] * R[j, l]
    Pn = B
    for i in range(nx):
        for j in range(nx):
            a = 0.0
            kr = 0.0
            for l in range(m):
                a += BHt[i, l] * K[j, l]
                kr += KR[i, l] * K[j, l]
            Pn[i, j] = (Pn[i, j] - a) + kr
    M = np.eye(3) - 0.5 * skew(dx[0:3])  # G's attitude block
    top = Pn[0:3, :].copy()
    for i in range(3):
        for j in range(nx):
            Pn[i, j] = M[i, 0] * top[0, j] + M[i, 1] * top[1, j] + M[i, 2] * top[2, j]
    for i in range(nx):
        p0, p1, p2 = Pn[i, 0], Pn[i, 1], Pn[i, 2]
        for j in range(3):
            Pn[i, j] = p0 * M[j, 0] + p1 * M[j, 1] + p2 * M[j, 2]
    return nis, True, dx, 0.5 * (Pn + Pn.T)


@njit(cache=True)
def attitude_update(q_eci_body, w_body_radps, P, q_meas_eci_body, R_body_rad2, gate_nis,
                    extra_states, extra_cols):
    """A measured attitude (`mag_mekf.MagMekf.update_attitude`): innovation
    ``ν = log(q̂⁻¹ ⊗ q_meas)`` (body, rad), H = [I 0], ``S = P_θθ + R``, then `correct`;
    if applied, the reset ``q̂ ← normalize(q̂ ⊗ δq(δθ))``, ``ω̂ ← ω̂ + δω`` and the extra
    states' share (`add_extra_states`). Returns (ν, nis, applied, dx, q, w, P, extra
    states); not applied: the state unchanged."""
    nx = P.shape[0]
    nu = _to_rotvec(_mul(_conj(q_eci_body), q_meas_eci_body))
    H = np.zeros((3, nx))
    for i in range(3):
        H[i, i] = 1.0
    S = P[0:3, 0:3] + R_body_rad2
    nis, applied, dx, P = correct(P, nu, H, S, R_body_rad2, gate_nis)
    if not applied:
        return nu, nis, False, dx, q_eci_body, w_body_radps, P, extra_states
    q = _normalize(_mul(q_eci_body, _from_rotvec(dx[0:3])))
    return (nu, nis, True, dx, q, w_body_radps + dx[3:6], P,
            add_extra_states(extra_states, extra_cols, dx))


@njit(cache=True)
def guard_window(recent_nis, n_recent, nis, reset_nis_mean):
    """The divergence guard's window (`mag_mekf.MagMekf._guard`), in place: the NIS joins
    ``recent_nis[:n_recent]`` (its length the config's reset window, the oldest dropped);
    a full window whose mean (summed in order) exceeds reset_nis_mean asks for P0 and is
    emptied. Returns (the window's new count, whether to reset)."""
    window = recent_nis.shape[0]
    if n_recent < window:
        recent_nis[n_recent] = nis
        n_recent += 1
    else:
        recent_nis[:window - 1] = recent_nis[1:].copy()
        recent_nis[window - 1] = nis
    if n_recent == window:
        total = 0.0
        for j in range(window):
            total += recent_nis[j]
        if total / window > reset_nis_mean:
            return 0, True
    return n_recent, False


@njit(cache=True)
def attitude_readings(q, w, P, t_s, times_s, q_meas_eci_body, r_eci_m, b_eci_T, scale,
                      use_env, max_substep_s, J, Jinv, Qc, tau, h, m_res_body_Am2, with_dipole,
                      torque_col, dipole_col, R_body_rad2, gate_nis, extra_states, extra_cols,
                      recent_nis, n_recent, reset_nis_mean, P0):
    """Measured attitudes in time order (`mag_mekf.MagMekf.update_attitudes`): for reading i,
    `propagate` from the estimate's time to ``times_s[i]`` (not when within 1e-9 s) with row i
    of the position, field and torque-bias scale (``use_env`` False: neither position nor
    field), then `attitude_update` with ``q_meas_eci_body[i]``, then the divergence guard
    (`guard_window` on the window ``recent_nis[:n_recent]``; a reset sets P to P0). Returns
    (q, w, P, extra states, t, innovations (n x 3), NIS (n), applied (n), the window, its
    count, resets)."""
    n = times_s.shape[0]
    recent = recent_nis.copy()
    tb, de, mb = extra_states
    zero = np.zeros(3)
    nus = np.empty((n, 3))
    nis_out = np.empty(n)
    applied_out = np.empty(n, dtype=np.bool_)
    resets = 0
    for i in range(n):
        dt = times_s[i] - t_s
        if dt > 1e-9:
            r = r_eci_m[i] if use_env else zero
            b = b_eci_T[i] if use_env else zero
            q, w, P = propagate(q, w, P, dt, max_substep_s, J, Jinv, Qc, tau, h, r, b,
                                m_res_body_Am2, tb, de, use_env, use_env,
                                use_env and with_dipole, torque_col, dipole_col, scale[i])
            t_s = times_s[i]
        nu, nis, applied, _, q, w, P, (tb, de, mb) = attitude_update(
            q, w, P, q_meas_eci_body[i], R_body_rad2, gate_nis, (tb, de, mb), extra_cols)
        nus[i] = nu
        nis_out[i] = nis
        applied_out[i] = applied
        n_recent, reset = guard_window(recent, n_recent, nis, reset_nis_mean)
        if reset:
            P = P0.copy()
            resets += 1
    return (q, w, P, (tb, de, mb), t_s, nus, nis_out, applied_out, recent, n_recent, resets)


@njit(cache=True)
def attitude_readings_into(q, w, P, extra_states, t_s, times_s, q_meas_eci_body, r_eci_m,
                           b_eci_T, scale, use_env, max_substep_s, J, Jinv, Qc, tau, h,
                           m_res_body_Am2, with_dipole, torque_col, dipole_col, R_body_rad2,
                           gate_nis, extra_cols, recent_nis, n_recent, reset_nis_mean, P0):
    """`attitude_readings` (at least one reading) with the state written back into its own
    arrays, as `mag_reading_into`: q, ω, P, the extra states and the guard's window in place.
    Returns (t, innovations (n x 3), the last NIS, readings not applied, the window's count,
    resets)."""
    q1, w1, P1, extra, t, nus, nis, applied, recent, n_recent, resets = attitude_readings(
        q, w, P, t_s, times_s, q_meas_eci_body, r_eci_m, b_eci_T, scale, use_env,
        max_substep_s, J, Jinv, Qc, tau, h, m_res_body_Am2, with_dipole, torque_col,
        dipole_col, R_body_rad2, gate_nis, extra_states, extra_cols, recent_nis, n_recent,
        reset_nis_mean, P0)
    _write_state(q, w, P, extra_states, recent_nis, q1, w1, P1, extra, recent)
    return t, nus, nis[-1], applied.shape[0] - np.count_nonzero(applied), n_recent, resets


@njit(cache=True)
def _write_state(q, w, P, extra_states, recent_nis, q1, w1, P1, extra, recent):
    """The in-place readings' write-back: the new estimate into the state's own arrays."""
    q[:] = q1
    w[:] = w1
    P[:, :] = P1
    for i in range(3):
        extra_states[i][:] = extra[i]
    recent_nis[:] = recent


@njit(cache=True)
def add_extra_states(extra_states, extra_cols, dx):
    """The torque-bias, dipole-error and magnetometer-bias estimates (a tuple of three
    3-vectors) after an applied correction: each plus its share of dx, from its column in
    ``extra_cols`` (−1: not estimated, left as it is)."""
    tb, de, mb = extra_states
    ct, cd, cb = extra_cols
    if ct >= 0:
        tb = tb + dx[ct:ct + 3]
    if cd >= 0:
        de = de + dx[cd:cd + 3]
    if cb >= 0:
        mb = mb + dx[cb:cb + 3]
    return tb, de, mb


@njit(cache=True)
def mag_innovation(q, b_meas, b_model_eci, P, mag_noise_T, normalize, mag_bias_col, mag_bias,
                   with_linearization_noise, two):
    """The magnetometer update's measurement model (`mag_mekf.MagMekf.update_mag`): the
    predicted field ``b̂ = R(q̂)ᵀ b_model``, with ``normalize`` both fields as unit vectors and
    ``r = (σ/|b_meas|)²`` (else ``r = σ²``), ``H = [[b̂×], 0(, I at the magnetometer-bias
    columns)]``, the innovation ν and ``S = H P Hᵀ + r I``, plus the linearisation noise if
    asked (`linearization_noise`). Returns (ν, H, S, r, ok); ok False for a zero field.
    ``two`` is 2.0, an argument so that the squares stay libm's ``pow`` as in Python."""
    b_pred = _rotate(_conj(q), b_model_eci)
    if normalize:
        n_meas = math.sqrt(b_meas @ b_meas)
        n_pred = math.sqrt(b_pred @ b_pred)
        if n_meas <= 0.0 or n_pred <= 0.0:
            return b_meas, np.zeros((3, P.shape[0])), np.zeros((3, 3)), 0.0, False
        z, h_pred = b_meas / n_meas, b_pred / n_pred
        r = math.pow(mag_noise_T / n_meas, two)
    else:
        z, h_pred, r = b_meas, b_pred, math.pow(mag_noise_T, two)
    H = np.zeros((3, P.shape[0]))
    H[:, 0:3] = skew(h_pred)
    if mag_bias_col >= 0:  # b_meas = R(q)ᵀ b_model + β + noise
        H[:, mag_bias_col:mag_bias_col + 3] = np.eye(3)
        nu = z - (h_pred + mag_bias)
    else:
        nu = z - h_pred
    S = H @ P @ H.T + r * np.eye(3)
    if with_linearization_noise:
        S = S + linearization_noise(h_pred, np.ascontiguousarray(P[0:3, 0:3]))
    return nu, H, S, r, True


@njit(cache=True)
def mag_update(q, w, P, b_meas, b_model_eci, mag_noise_T, normalize, mag_bias_col, mag_bias,
               with_linearization_noise, gate_nis, two, extra_states, extra_cols):
    """One magnetometer update (`mag_mekf.MagMekf.update_mag`): `mag_innovation`, `correct`
    with R = r I and, if applied, the reset of q (`reset_attitude`) and ω and the extra
    states' share (`add_extra_states`). Returns (ok, ν, S, nis, applied, dx, q, w, P, extra
    states); ok False for a zero field (nothing else valid)."""
    nu, H, S, r, ok = mag_innovation(q, b_meas, b_model_eci, P, mag_noise_T, normalize,
                                     mag_bias_col, mag_bias, with_linearization_noise, two)
    if not ok:
        return False, nu, S, 0.0, False, np.zeros(P.shape[0]), q, w, P, extra_states
    nis, applied, dx, P = correct(P, nu, H, S, r * np.eye(3), gate_nis)
    if applied:
        q = reset_attitude(q, dx[0:3])
        w = w + dx[3:6]
        extra_states = add_extra_states(extra_states, extra_cols, dx)
    return True, nu, S, nis, applied, dx, q, w, P, extra_states


@njit(cache=True)
def mag_reading(q, w, P, t_s, t_meas_s, max_substep_s, J, Jinv, Qc, tau, r_eci_m, b_eci_T,
                m_res_body_Am2, use_gravity, use_dipole, torque_col, dipole_col, b_meas,
                mag_noise_T, normalize, mag_bias_col, with_linearization_noise, gate_nis, two,
                extra_states, extra_cols, recent_nis, n_recent, reset_nis_mean, P0):
    """A magnetometer reading (`mag_mekf.MagMekf.update_mag_at`): `propagate` from the
    estimate's time to ``t_meas_s`` (not when within 1e-9 s; no wheels, the torque-bias scale
    1, the field ``b_eci_T`` in the models), then `mag_update` with ``b_meas`` and that field,
    then the divergence guard (`guard_window` on ``recent_nis[:n_recent]``; a reset sets P to
    P0). Returns (ok, q, w, P, extra states, t, ν, S, nis, applied, the window, its count,
    reset); ok False for a zero field: the state then is the propagated one."""
    tb, de, mb = extra_states
    if t_meas_s - t_s > 1e-9:
        q, w, P = propagate(q, w, P, t_meas_s - t_s, max_substep_s, J, Jinv, Qc, tau,
                            np.zeros(3), r_eci_m, b_eci_T, m_res_body_Am2, tb, de, use_gravity,
                            True, use_dipole, torque_col, dipole_col, 1.0)
        t_s = t_meas_s
    recent = recent_nis.copy()
    ok, nu, S, nis, applied, _, q1, w1, P1, extra = mag_update(
        q, w, P, b_meas, b_eci_T, mag_noise_T, normalize, mag_bias_col, mb,
        with_linearization_noise, gate_nis, two, (tb, de, mb), extra_cols)
    if not ok:
        return False, q, w, P, (tb, de, mb), t_s, nu, S, nis, False, recent, n_recent, False
    if applied:
        q, w, P, (tb, de, mb) = q1, w1, P1, extra
    n_recent, reset = guard_window(recent, n_recent, nis, reset_nis_mean)
    if reset:
        P = P0.copy()
    return True, q, w, P, (tb, de, mb), t_s, nu, S, nis, applied, recent, n_recent, reset


@njit(cache=True)
def mag_reading_into(q, w, P, extra_states, t_s, t_meas_s, max_substep_s, J, Jinv, Qc, tau,
                     r_eci_m, b_eci_T, m_res_body_Am2, use_gravity, use_dipole, torque_col,
                     dipole_col, b_meas, mag_noise_T, normalize, mag_bias_col,
                     with_linearization_noise, gate_nis, two, extra_cols, recent_nis, n_recent,
                     reset_nis_mean, P0, nu_out, S_out):
    """`mag_reading` with the state written back into its own arrays: q, ω, P, the extra
    states (torque bias, dipole error, magnetometer bias) and the guard's window
    ``recent_nis`` in place, ν and S into ``nu_out`` and ``S_out``. Returns (ok, t, nis,
    applied, the window's count, reset): no new array crosses back into Python, whose
    boxing cost more than the reading's arithmetic (docs/performance.md, sixteenth round)."""
    ok, q1, w1, P1, extra, t, nu, S, nis, applied, recent, n_recent, reset = mag_reading(
        q, w, P, t_s, t_meas_s, max_substep_s, J, Jinv, Qc, tau, r_eci_m, b_eci_T,
        m_res_body_Am2, use_gravity, use_dipole, torque_col, dipole_col, b_meas, mag_noise_T,
        normalize, mag_bias_col, with_linearization_noise, gate_nis, two, extra_states,
        extra_cols, recent_nis, n_recent, reset_nis_mean, P0)
    _write_state(q, w, P, extra_states, recent_nis, q1, w1, P1, extra, recent)
    nu_out[:] = nu
    S_out[:, :] = S
    return ok, t, nis, applied, n_recent, reset


@njit(cache=True)
def linearization_noise(b, P_att):
    """`mag_mekf.linearization_noise`: ``[i, j] = 2 tr(M_i P M_j P)`` with
    ``M_i = ½ (sym(b̂ e_iᵀ) − b̂_i I)``, in numpy's order of operations (its stacked
    expression: the products by BLAS, each trace's nine terms by numpy's pairwise sum)."""
    E = np.eye(3)
    M = np.empty((3, 3, 3))
    for i in range(3):
        for r in range(3):
            for c in range(3):
                M[i, r, c] = 0.25 * (b[r] * E[i, c] + E[i, r] * b[c]) - 0.5 * b[i] * E[r, c]
    A = np.empty((3, 3, 3))
    for i in range(3):
        A[i] = M[i] @ P_att
    out = np.empty((3, 3))
    terms = np.empty(9)
    for i in range(3):
        for j in range(3):
            for r in range(3):
                for c in range(3):
                    terms[3 * r + c] = A[i, r, c] * A[j, c, r]
            out[i, j] = 2.0 * _pairwise_sum_9(terms)
    return out


@njit(cache=True)
def _pairwise_sum_9(a):
    """numpy's pairwise summation of nine terms: eight partial sums, a tree, the ninth."""
    return ((a[0] + a[1]) + (a[2] + a[3])) + ((a[4] + a[5]) + (a[6] + a[7])) + a[8]


@njit(cache=True)
def reset_attitude(q, dtheta_rad):
    """The multiplicative reset ``q̂ ← normalize(q̂ ⊗ δq(δθ))``."""
    return _normalize_dot(_mul(q, _from_rotvec(dtheta_rad)))


@njit(cache=True)
def two_sample_rate(b1, b2, dt_s, bdot_model, use_model):
    """`mag_mekf.rate_from_two_field_samples` after its argument checks: (ω⊥, ok), ok False
    when the samples average to zero."""
    b_mid = 0.5 * (b1 + b2)
    n2 = b_mid @ b_mid
    if not n2 > 0.0:
        return np.zeros(3), False
    bdot = (b2 - b1) / dt_s
    if use_model:
        bdot = bdot - bdot_model
    return -_cross(b_mid, bdot) / n2, True
