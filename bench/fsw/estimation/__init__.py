"""Onboard attitude estimation (flight software; measurements in, estimates out).

- `mag_mekf`: the coarse, magnetometer-only multiplicative EKF of the paper's section V.B
  (Eqs 50-69), completed: state [attitude error δθ, body rate ω] with the full quaternion
  kept outside the filter and reset after every update, plus the two-sample rate
  initialisation (Eq. 68, corrected). Equations and departures from the paper:
  docs/estimation.md.
- `mekf_kernels`: its propagation (RK4, F, Φ and Van Loan's Qd) and measurement correction compiled
  with numba; `mag_mekf` calls them.

Nothing here reads truth: the bench passes measurements and onboard model values in.
"""
