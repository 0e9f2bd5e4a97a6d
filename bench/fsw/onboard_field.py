"""The onboard geomagnetic model: a truncated spherical-harmonic model at the onboard position,
rotated to the flight software's inertial frame with its onboard Earth model.

By default the onboard model is not the truth model: WMM2020 truncated at degree 8 (an older
model carried in flight code, used past its 2025 validity), where the bench's truth is the
full WMM2025; the difference at 500 km is a few hundred nT, which the filter's measurement
noise must cover.
"""

from dataclasses import dataclass

import numpy as np

from bench.astro import compiled
from bench.astro.constants import W_EARTH_ERA_RADPS, W_EARTH_RADPS
from bench.astro.frames import R_ecef_eci, R_ecef_eci_gmst
from bench.astro.time import Epoch
from bench.geomag.models import field_ecef_T, load_field_model
from bench.jit import njit


@dataclass(frozen=True)
class OnboardFieldConfig:
    model: str = "WMM2020"
    degree: int = 8
    frame: str = "gmst"  # onboard Earth model: "gmst" (paper) or "iau2006"


class OnboardField:
    def __init__(self, config: OnboardFieldConfig, epoch: Epoch):
        self.epoch = epoch
        self.frame = config.frame
        model = load_field_model(config.model, config.degree)
        self.year = model.at_year(epoch.decimal_year, allow_extrapolation=True)
        self._field_args = self.year.kernel_args()
        self._anchor: tuple[float, np.ndarray] | None = None
        self._last: tuple[tuple[float, bytes], np.ndarray] | None = None  # b_eci_T
        # the onboard Earth model's rotation rate between full evaluations
        self._w_earth = W_EARTH_RADPS if self.frame == "gmst" else W_EARTH_ERA_RADPS

    def _anchor_due(self, t_s: float) -> bool:
        return self._anchor is None or abs(t_s - self._anchor[0]) > 60.0

    def R_ecef_eci(self, t_s: float) -> np.ndarray:
        """The onboard Earth rotation at t_s: the full model once a minute, in between its
        rotation about the pole at the Earth's rate, R3(ω Δt) R(t0) (1.5e-10 rad at 60 s:
        precession-nutation and the rate's change are that slow)."""
        if self._anchor_due(t_s):
            e = self.epoch.plus_seconds(t_s)
            R = R_ecef_eci_gmst(e) if self.frame == "gmst" else R_ecef_eci(e)
            self._anchor = (t_s, R)
            return R
        return compiled.R3_turned(self._w_earth * (t_s - self._anchor[0]), self._anchor[1])

    def b_eci_T(self, t_s: float, r_eci_m: np.ndarray) -> np.ndarray:
        """Model field at onboard ECI position r (onboard frame), T. The last answer is kept:
        a cycle asks for the same instant and position up to three times (the reading's
        update, the propagation to the cycle, the control law)."""
        r = np.asarray(r_eci_m, dtype=float)
        key = (t_s, r.tobytes())
        if self._last is not None and self._last[0] == key:
            return self._last[1].copy()
        turn = self.turn_kernel_args(t_s)
        if turn is None:
            R = self.R_ecef_eci(t_s)
            b = R.T @ self.year.b_ecef_T(R @ r)
        else:
            b = _turned_field(turn[0], turn[1], r, *turn[2:])
        self._last = (key, b)
        return b.copy()

    def turn_kernel_args(self, t_s: float) -> tuple | None:
        """For a compiled caller of `_turned_field` (the fine ADCS's grid, `fine._grid_point`):
        (angle, anchor rotation, the model's kernel arguments...) at t_s, as `b_eci_T` gives
        them; None when the full Earth model is due at t_s. The caller hands the field back
        with `keep`."""
        if self._anchor_due(t_s):
            return None
        return (self._w_earth * (t_s - self._anchor[0]), self._anchor[1], *self._field_args)

    def keep(self, t_s: float, r_eci_m: np.ndarray, b_eci_T: np.ndarray) -> None:
        """The field at (t_s, r) computed from `turn_kernel_args`, kept as `b_eci_T`'s last
        answer."""
        self._last = ((t_s, np.asarray(r_eci_m, dtype=float).tobytes()), b_eci_T)


@njit(cache=True)
def _turned_field(angle_rad, R_anchor, r_eci_m, dipole, m_ecef_Am2, coef, dt_yr, nmax):
    """`OnboardField.b_eci_T` between full Earth-model evaluations, compiled: the field at
    ``R r`` in ECI with ``R = R3(angle) R_anchor``."""
    R = compiled.R3_turned(angle_rad, R_anchor)
    return R.T @ field_ecef_T(dipole, m_ecef_Am2, coef, dt_yr, nmax, R @ r_eci_m)
