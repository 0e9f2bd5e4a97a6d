"""The `Estimate` message a flight software hands the bench, from its filter and navigator."""

import numpy as np

from bench.fsw.estimation.mag_mekf import MagMekfState
from bench.fsw.interface import Estimate
from bench.fsw.navigation.gps_nav import GpsNavigator


def estimate_message(st: MagMekfState | None, nav: GpsNavigator, t_s: float) -> Estimate | None:
    """Attitude, rate, their 1-sigma and NIS from the MEKF state; position and velocity (ECEF)
    from the navigator at onboard time t_s. None before the filter starts."""
    if st is None:
        return None
    sd = np.sqrt(np.diag(st.P))
    r_ecef = v_ecef = None
    if nav.initialised:
        r, v = nav.state_at(t_s)
        r_ecef, v_ecef = nav.to_ecef(t_s, r, v)
    return Estimate(q_eci_body=st.q_eci_body.copy(), w_body_radps=st.w_body_radps.copy(),
                    sigma_att_rad=sd[:3], sigma_w_radps=sd[3:6], nis=st.nis,
                    r_ecef_m=r_ecef, v_ecef_mps=v_ecef)
