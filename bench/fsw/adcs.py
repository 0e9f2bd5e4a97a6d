"""The complete ADCS flight software: the mode manager over the coarse and the fine ADCS
(paper sections IV.C.2, V; docs/fsw.md "Mode manager").

Modes and transitions (each logged by the bench as a mode change, with the reason as an
FSW note):

    SAFE ──(ground command)──> DETUMBLE ──(coarse logic)──> COARSE_POINT
    COARSE_POINT ──(tracker valid ``fine_entry_s``, fine |ω̂| < ``fine_entry_rate``, wheels
                    healthy)──> FINE_POINT (DESAT while dumping momentum)
    FINE_POINT ──(no valid tracker reading for ``tracker_timeout_s``)──> COARSE_POINT
    FINE_POINT ──(wheel fault)──> COARSE_POINT (wheels off; no return to FINE until a
                                  ground command)

SAFE: B-dot damping only (the coarse detumble law), wheels off, no autonomous exit. DETUMBLE
and COARSE_POINT are `coarse.CoarseAdcs` (B-dot, magnetometer MEKF, rod PD), its own
DETUMBLE → COARSE_POINT logic with hysteresis included. FINE_POINT is `fine.FineAdcs`.

The fine ADCS ingests every cycle whatever the mode — GPS, tachometers, star tracker — so its
star-tracker MEKF is running (with the rods' torque from the coarse cycle and the idle wheels'
measured reaction) and converged when the fine entry conditions are met; the guidance starts
from that estimate and slews to the target within its limits. On a fall-back the coarse MEKF
starts from the fine estimate.

Wheel fault: a wheel's measured momentum change (Δh/T from the tachometers) differs from its
command by more than ``wheel_fault_torque_Nm`` for ``wheel_fault_s`` (an unpowered or
stuck wheel does not follow the command), or is larger than any motor could give (twice the
wheels' torque limit: a rotor seizing at speed), at once. A stuck wheel at rest in a quiet
hold is found only once the attitude error on its axis has grown enough for the command to
exceed the threshold.
"""

import math
from dataclasses import dataclass, field, replace

import numpy as np

from bench.astro import compiled
from bench.fsw.coarse import CoarseAdcs
from bench.fsw.coarse import Config as CoarseConfig
from bench.fsw.fine import Config as FineConfig
from bench.fsw.fine import FineAdcs
from bench.fsw.guidance.targets import PointingTarget
from bench.fsw.interface import Commands, FswContext, Measurements

DEG = math.pi / 180.0
MODES = ("SAFE", "DETUMBLE", "COARSE_POINT", "FINE_POINT")


@dataclass(frozen=True)
class Config:
    """[fsw.config] of the full ADCS: the two sub-configs as tables ``coarse`` and ``fine``."""

    coarse: CoarseConfig = field(default_factory=lambda: CoarseConfig(onboard_frame="iau2006"))
    fine: FineConfig = field(default_factory=FineConfig)
    initial_mode: str = "DETUMBLE"
    fine_entry_s: float = 30.0  # star tracker valid without a gap this long
    fine_entry_rate_deg_s: float = 0.5  # and the fine estimate's rate below this
    tracker_timeout_s: float = 1800.0  # beyond fine_nadir_v1's 1,400 s sun outage
    # |command - measured dh/dt| beyond this (2.5x the largest friction, docs/hardware.md)
    wheel_fault_torque_Nm: float = 2e-4
    wheel_fault_s: float = 20.0

    def __post_init__(self):
        if self.initial_mode not in MODES:
            raise ValueError(f"initial_mode must be one of {', '.join(MODES)}")
        if not (self.fine_entry_s >= 0 and self.tracker_timeout_s > 0 and
                self.wheel_fault_torque_Nm > 0 and self.wheel_fault_s > 0):
            raise ValueError("mode-manager times and thresholds must be > 0")


class Adcs:
    """Mode manager: `step(Measurements) -> Commands` (docs/fsw.md)."""

    Config = Config

    def __init__(self, config: Config | None, context: FswContext):
        c = config or Config()
        self.c = c
        coarse_mode = "COARSE_POINT" if c.initial_mode == "COARSE_POINT" else "DETUMBLE"
        self.coarse = CoarseAdcs(replace(c.coarse, initial_mode=coarse_mode), context)
        self.fine = FineAdcs(c.fine, context)
        self.mode = c.initial_mode
        self.fine_since = 0.0  # when FINE_POINT was last entered
        self.tracker_valid_since: float | None = None
        self.tracker_last_valid: float | None = None
        self.wheel_bad_since: float | None = None
        self.wheels_failed = False
        self._note = ""

    # -- ground commands --------------------------------------------------------------------
    def command_mode(self, mode: str) -> None:
        if mode not in MODES:
            raise ValueError(f"unknown mode {mode!r}; expected one of {', '.join(MODES)}")
        if mode in ("DETUMBLE", "COARSE_POINT"):
            self.coarse.command_mode(mode)
        if mode == "FINE_POINT":
            self.wheels_failed = False
            self.fine.enter()
        self._switch(mode, "ground command")

    def command_target(self, target: PointingTarget) -> None:
        self.fine.command_target(target)

    # -- the cycle ----------------------------------------------------------------------------
    def _switch(self, mode: str, why: str) -> None:
        if mode != self.mode:
            self._note = f"{self.mode} -> {mode}: {why}"
            self.mode = mode
            if mode == "FINE_POINT":
                self.fine_since = self._t

    def _watch(self, meas: Measurements) -> None:
        """Tracker validity and wheel health from this cycle's messages."""
        for st in meas.star_tracker:
            if st.valid:
                self.tracker_last_valid = st.t_s
                if self.tracker_valid_since is None:
                    self.tracker_valid_since = st.t_s
            else:
                self.tracker_valid_since = None
        hdot = self.fine.wheel_hdot_Nm  # measured over the cycle just flown
        if self.mode == "FINE_POINT" and hdot is not None:
            if np.any(np.abs(hdot) > 2.0 * self.fine.c.wheel_max_torque_Nm):
                # a momentum change no motor can give: a seized rotor, at once
                self.wheel_bad_since = meas.time_s - self.c.wheel_fault_s
                return
            bad = np.any(np.abs(self.fine.wheel_cmd - hdot) > self.c.wheel_fault_torque_Nm)
            if not bad:
                self.wheel_bad_since = None
            elif self.wheel_bad_since is None:
                self.wheel_bad_since = meas.time_s

    def _fine_ready(self, t: float) -> bool:
        st = self.fine.mekf.state
        return (not self.wheels_failed and st is not None and self.fine.gains is not None
                and self.tracker_valid_since is not None
                and t - self.tracker_valid_since >= self.c.fine_entry_s
                and compiled.norm(st.w_body_radps) < self.c.fine_entry_rate_deg_s * DEG)

    def _fall_back(self, t: float, why: str) -> None:
        st = self.fine.mekf.state
        if st is None:  # nothing to hand over: start the coarse ADCS from B-dot
            self.coarse.command_mode("DETUMBLE")
            self._switch("DETUMBLE", why)
            return
        self.coarse.start_pointing(st.q_eci_body, st.w_body_radps, t)
        self._switch("COARSE_POINT", why)

    def step(self, meas: Measurements) -> Commands:
        t = self._t = meas.time_s
        self._note = ""
        self.fine.ingest(meas)
        self._watch(meas)
        if self.mode == "COARSE_POINT" and self._fine_ready(t):
            self.fine.enter()
            rate = math.degrees(float(np.linalg.norm(self.fine.mekf.state.w_body_radps)))
            valid_s = t - self.tracker_valid_since
            self._switch("FINE_POINT", f"star tracker valid for {valid_s:.0f} s, "
                                       f"rate {rate:.2f} deg/s")
        elif self.mode == "FINE_POINT":
            last = max(self.tracker_last_valid or -math.inf, self.fine_since)
            if t - last > self.c.tracker_timeout_s:
                self._fall_back(t, f"no star-tracker attitude for {self.c.tracker_timeout_s:g} s")
            elif self.wheel_bad_since is not None and \
                    t - self.wheel_bad_since >= self.c.wheel_fault_s:
                self.wheels_failed = True
                self._fall_back(t, "wheel fault: tachometers do not follow the command")
        if self.mode == "FINE_POINT":
            cmd = self.fine.control(t)
        else:
            cmd = self.coarse.step(meas)
            if self.mode == "SAFE" and self.coarse.modes.mode != "DETUMBLE":
                self.coarse.command_mode("DETUMBLE")  # SAFE keeps damping only
            elif self.mode != "SAFE":
                self._switch(self.coarse.modes.mode, "coarse mode logic")
            self.fine.coast(cmd, self.coarse.torque_est)
        mode = self.mode if self.mode != "FINE_POINT" else cmd.mode  # FINE_POINT or DESAT
        cmd.mode = mode
        cmd.note = self._note
        return cmd
