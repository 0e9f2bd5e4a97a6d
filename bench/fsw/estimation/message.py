"""The `Estimate` message a flight software hands the bench, from its filter and navigator."""

import numpy as np

from bench.fsw.estimation.mag_mekf import MagMekfState
from bench.fsw.interface import Estimate
from bench.fsw.navigation.gps_nav import GpsNavigator
from bench.jit import njit


def estimate_message(st: MagMekfState | None, nav: GpsNavigator, t_s: float) -> Estimate | None:
    """Attitude, rate, their 1-sigma and NIS from the MEKF state; position and velocity (ECEF)
    from the navigator at onboard time t_s. None before the filter starts."""
    if st is None:
        return None
    q, w, sd = _copies_and_sigmas(st.q_eci_body, st.w_body_radps, st.P)
    r_ecef, v_ecef = nav.ecef_state_at(t_s) if nav.initialised else (None, None)
    return Estimate(q_eci_body=q, w_body_radps=w, sigma_att_rad=sd[:3], sigma_w_radps=sd[3:6],
                    nis=st.nis, r_ecef_m=r_ecef, v_ecef_mps=v_ecef)


@njit(cache=True)
def _copies_and_sigmas(q, w, P):
    """Copies of q and ω and the 1-sigma of every state, sqrt(diag P), in one call."""
    return q.copy(), w.copy(), np.sqrt(np.diag(P))
