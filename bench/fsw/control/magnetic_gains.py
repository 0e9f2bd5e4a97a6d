"""PD gains for LVLH pointing with torque rods only (coarse pointing, paper section V.B).

The paper's gains (Eqs 19-35, `gains.design_pd_gains`) assume a three-axis torque. Realised
by rods, ``m = B × u / |B|²`` drops the torque component along B, and with the paper's
gains (roll/pitch natural frequency ~4n) the loop — periodic with the orbit — is not
stable in the large: a rigid-body simulation with the true attitude and gravity gradient
wanders to 100-180° from a 60/−40/120° start. The energy argument: with
``P = I − b̂ b̂ᵀ``, ``d/dt (½ ωᵀJω + ½ θᵀKpθ) = ωᵀ b̂ b̂ᵀ Kp θ − ωᵀ P Kd ω``; the first term,
the spring's missing along-field part, has no sign, so high stiffness pumps energy as b̂
turns (Lovera & Astolfi, "Spacecraft attitude control using magnetic actuators",
Automatica 40, 2004, stability for small enough gains).

These gains come from a search (docs/fsw.md, "Coarse pointing gains") over 50 random
initial attitudes and rates up to 0.5 deg/s in a rigid-body model of this spacecraft
(500 km, 51.6°, WMM2025, gravity gradient, residual dipole fed forward, aerodynamic
torque), scored on acquisition within one orbit and per-axis error ≤ 40° over the next two:

    Kp = J_max n² (2.1², 2.1², 5.5²),   Kd = J_max n (3.7, 3.7, 35)

Roll and pitch lean on gravity-gradient stiffness: Kp_xy ≈ 1.6 · 4n²(Iy − Iz) and
Kd_xy ≈ 1.4 sqrt((Kp + 4n²(Iy − Iz)) Ix) (ζ ≈ 0.7 had the torque been three-axis); above
~J (2.5n)² the loop goes unstable when the PD law also holds (with the periodic-LQR hold,
`periodic_lqr`, it only acquires, and Kp ×2.2 acquired as well or better in the truth-
attitude study, docs/fsw.md). Yaw, with no gravity-gradient stiffness (Iy − Ix =
0.02 kg m²), needs much more stiffness and very heavy damping (ζ ≈ 5.6 nominal) — the
largest single improvement found. The field strength drops out of the gains (m = B × u/|B|²)
while the steady torque stays well below 0.6 · m_max · B_min ≈ 1e-4 N m.
Measured there: 92 % of the 50 cases pass; 85 % of 20 cases not used in the search. The
search model applied the rods' torque at the flight-rule-1 duty (0.6 of each cycle) without
dividing the PD dipole by it, as `CoarseAdcs` does, so these gains already include the duty.
"""

import numpy as np

from bench.fsw.control.gains import PdGains

_KP_FACTORS = np.array([2.1, 2.1, 5.5]) ** 2  # × J_max n²
_KD_FACTORS = np.array([3.7, 3.7, 35.0])  # × J_max n


def magnetic_pd_gains(inertia_kgm2, mean_motion_radps: float) -> PdGains:
    """Per-axis (roll, pitch, yaw) PD gains for rod-only LVLH pointing (see module)."""
    j_max = float(np.max(np.linalg.eigvalsh(np.asarray(inertia_kgm2, dtype=float))))
    n = float(mean_motion_radps)
    if not (j_max > 0.0 and n > 0.0):
        raise ValueError(f"need a positive inertia and mean motion, got J_max={j_max}, n={n}")
    return PdGains(kp_Nm_per_rad=j_max * n * n * _KP_FACTORS,
                   kd_Nms_per_rad=j_max * n * _KD_FACTORS)
