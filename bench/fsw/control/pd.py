"""Quaternion PD attitude law (paper Eqs 61-63, Hamilton scalar-first form).

    q_e = q_ref^-1 (x) q_hat,   u = -Kp (2 sgn(q_e,w) q_e,vec) - Kd (w_hat - w_ref)

with q_ref the desired attitude (e.g. LVLH, q_eci_lvlh), w_ref the reference frame's rate in
body axes (so the derivative acts on the rate relative to LVLH, DESIGN §5), and the per-axis
gains of `gains.design_pd_gains` (2 q_e,vec equals the error angles to first order, so the
linear design carries over). The sign flip picks the shorter rotation.
"""

import numpy as np

from bench.astro import compiled
from bench.jit import njit


def attitude_rate_errors(q_eci_ref: np.ndarray, q_eci_body: np.ndarray,
                         w_body_radps: np.ndarray, w_ref_eci_radps: np.ndarray
                         ) -> tuple[np.ndarray, np.ndarray]:
    """(2 sgn(q_e,w) q_e,vec, ω̂ − ω_ref in body axes): the error angles (first order) and
    the rate relative to the reference."""
    return errors_kernel(*(np.ascontiguousarray(x, dtype=float) for x in (
        q_eci_ref, q_eci_body, w_body_radps, w_ref_eci_radps)))


@njit(cache=True)
def errors_kernel(q_ref, q, w, w_ref):
    """`attitude_rate_errors`, compiled (the same arithmetic as with the numpy helpers)."""
    q_e = compiled.q_mul(compiled.q_conj(q_ref), q)
    angle_vec = 2.0 * np.sign(q_e[0] if q_e[0] != 0 else 1.0) * q_e[1:]
    return angle_vec, w - compiled.q_rotate(compiled.q_conj(q), w_ref)


def pd_torque(q_eci_ref: np.ndarray, q_eci_body: np.ndarray, w_body_radps: np.ndarray,
              w_ref_eci_radps: np.ndarray, kp_Nm_per_rad: np.ndarray,
              kd_Nms_per_rad: np.ndarray) -> np.ndarray:
    """Ideal control torque, N m, body axes."""
    angle_vec, rate_rel = attitude_rate_errors(q_eci_ref, q_eci_body, w_body_radps,
                                               w_ref_eci_radps)
    return -kp_Nm_per_rad * angle_vec - kd_Nms_per_rad * rate_rel
