"""The simulation loop: stages at their own rates from one integer-nanosecond clock.

Order at each task instant (DESIGN §3): scripted events -> environment -> sensors -> flight
software -> actuators -> record/telemetry; then the plant steps to the next task instant in one
`mj_step` call. Every task period is a whole multiple of the physics step (checked at load), so
all instants are exact integers of nanoseconds.
"""

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from bench.fsw.interface import Commands, FswContext, Measurements, load_flight_software
from bench.scenario.fields import parse_table
from bench.scenario.schema import Scenario
from bench.sim.build import build_plant, gravity_config, inertia_matrix
from bench.verify.checks import evaluate
from bench.verify.history import History
from bench.verify.results import RunResult

NS = 1_000_000_000


def _ns(seconds: float) -> int:
    return int(round(seconds * NS))


@dataclass(frozen=True)
class Schedule:
    """Task periods in physics steps."""

    step_ns: int
    n_steps: int
    environment: int
    fsw: int
    record: int
    telemetry: int

    @classmethod
    def from_scenario(cls, s: Scenario) -> "Schedule":
        step = _ns(s.time.physics_step_s)
        r = s.rates
        return cls(step, _ns(s.time.duration_s) // step,
                   *(_ns(p) // step for p in (r.environment_period_s, r.fsw_period_s,
                                              r.record_period_s, r.telemetry_period_s)))

    def next_stop(self, k: int, event_steps: list[int]) -> int:
        """The first step index after k at which any task or event is due."""
        nxt = [k + p - k % p for p in (self.environment, self.fsw, self.record, self.telemetry)]
        nxt += [e for e in event_steps if e > k]
        return min(min(nxt), self.n_steps)


class Abort(Exception):
    """The run cannot go on (non-finite state)."""


class Simulation:
    """One scenario run: plant, flight software, recording and telemetry."""

    def __init__(self, s: Scenario, file: str = "<scenario>"):
        self.s = s
        self.file = file
        self.schedule = Schedule.from_scenario(s)
        self.plant, self.init, self._xml = build_plant(s, file)
        self.epoch_unix_ns = self.init.epoch.unix_ns()
        fsw_cls = load_flight_software(s.fsw.entry)
        config_cls = getattr(fsw_cls, "Config", None)
        config = parse_table(config_cls, s.fsw.config, file, "fsw.config") if config_cls else None
        context = FswContext(epoch_utc_iso=s.time.epoch_utc, fsw_period_s=s.rates.fsw_period_s,
                             inertia_kgm2=inertia_matrix(s.spacecraft.inertia_kgm2))
        self.fsw = fsw_cls(config, context)
        self.env = s.environment
        self.commands = Commands()
        self.mode = None
        self.history = History()
        self.events: list[tuple[float, str, str]] = []
        self.telemetry = None
        step_s = s.time.physics_step_s
        self._event_steps = sorted({math.ceil(e.t_s / step_s - 1e-9) for e in s.events})
        self._pending = sorted(s.events, key=lambda e: e.t_s)

    def model_xml(self) -> str:
        """MJCF of the model flown (with the scenario's mass properties)."""
        return self._xml

    # -- stages ---------------------------------------------------------------------------
    def _log_event(self, t_s: float, level: str, name: str, message: str) -> None:
        self.events.append((t_s, name, message))
        if self.telemetry is not None:
            self.telemetry.write_event(self.epoch_unix_ns + _ns(t_s), level, name, message)

    def _apply_events(self, k: int, t_s: float) -> None:
        step_s = self.s.time.physics_step_s
        while self._pending and math.ceil(self._pending[0].t_s / step_s - 1e-9) <= k:
            e = self._pending.pop(0)
            if e.action == "mode":
                self.fsw.command_mode(e.target)
                self._log_event(t_s, "INFO", "command", f"mode {e.target} commanded")
            elif e.action == "set":
                field = e.target.split(".", 1)[1]
                self.env = replace(self.env, **{field: e.value})
                self.plant.set_gravity(gravity_config(replace(self.s, environment=self.env),
                                                      self.init.epoch))
                self._log_event(t_s, "INFO", "set", f"{e.target} = {e.value}")

    def _run_fsw(self, t_s: float) -> None:
        self.commands = self.fsw.step(Measurements(time_s=t_s))
        if self.commands.mode != self.mode:
            self._log_event(t_s, "INFO", "mode", f"{self.mode} -> {self.commands.mode}")
            self.mode = self.commands.mode
        self.plant.set_wheel_torque(self.commands.wheel_torque_Nm)

    def _sample(self, t_s: float) -> dict:
        p = self.plant
        p.forward()
        q = p.q_eci_body
        if not (np.all(np.isfinite(p.data.qpos)) and np.all(np.isfinite(p.data.qvel))):
            raise Abort(f"non-finite state at t = {t_s:g} s")
        R = p.data.xmat[p.bus_id].reshape(3, 3)
        tau_gravity_body = p.gravity_torque_about_com_body_Nm()
        wheel_ctrl = p.data.ctrl[p._wheel_u].copy()
        return {
            "t_s": t_s,
            "r_eci_m": p.r_eci_m,
            "v_eci_mps": p.v_eci_mps,
            "q_eci_body": q,
            "w_body_radps": p.w_body_radps,
            "wheel_speed_radps": p.wheel_speed_radps,
            "h_total_eci_Nms": p.spacecraft_angular_momentum_eci_Nms(),
            "tau_gravity_body_Nm": tau_gravity_body,
            "tau_ext_eci_Nm": R @ tau_gravity_body,
            "tau_wheels_body_Nm": -wheel_ctrl,
            "tau_rods_body_Nm": np.zeros(3),
            "dipole_cmd_body_Am2": np.asarray(self.commands.dipole_body_Am2, dtype=float),
            "wheel_torque_cmd_Nm": np.asarray(self.commands.wheel_torque_Nm, dtype=float),
            "mode": self.mode,
        }

    def _write_telemetry(self, t_s: float, x: dict) -> None:
        tm, t = self.telemetry, self.epoch_unix_ns + _ns(t_s)
        tm.write("/truth/state", t, {k: x[k] for k in (
            "r_eci_m", "v_eci_mps", "q_eci_body", "w_body_radps", "wheel_speed_radps",
            "h_total_eci_Nms")})
        tm.write("/truth/torques", t, {"gravity_gradient_body_Nm": x["tau_gravity_body_Nm"],
                                       "rods_body_Nm": x["tau_rods_body_Nm"],
                                       "wheels_body_Nm": x["tau_wheels_body_Nm"]})
        tm.write("/fsw/command", t, {"dipole_body_Am2": x["dipole_cmd_body_Am2"],
                                     "wheel_torque_Nm": x["wheel_torque_cmd_Nm"]})
        tm.write("/fsw/status", t, {"mode": x["mode"]})
        tm.write_transform(t, "eci", "body", x["r_eci_m"], x["q_eci_body"])
        p = self.plant
        if p.cubesat_id >= 0:
            r_c = p.r_cubesat_eci_m
            tm.write("/truth/cubesat", t, {"r_eci_m": r_c, "v_eci_mps": p.v_cubesat_eci_mps,
                                           "q_eci_cubesat": p.q_eci_cubesat,
                                           "range_m": float(np.linalg.norm(r_c - x["r_eci_m"]))})
            tm.write_transform(t, "eci", "cubesat", r_c, p.q_eci_cubesat)

    # -- the loop ---------------------------------------------------------------------------
    def run(self, progress: Callable[[float, float], None] | None = None,
            telemetry=None) -> RunResult:
        """Fly the scenario to its end (or an abort); `telemetry` is an open McapLog or None.
        `progress(sim_s, duration_s)` is called at every record instant."""
        self.telemetry = telemetry
        sch, s = self.schedule, self.s
        step_s = s.time.physics_step_s
        status, reason = "passed", None
        t0 = time.perf_counter()
        k = 0
        try:
            while True:
                t_s = k * step_s
                if self._pending:
                    self._apply_events(k, t_s)
                if k % sch.fsw == 0:
                    self._run_fsw(t_s)
                record = k % sch.record == 0 or k == sch.n_steps
                telemetry = self.telemetry is not None and k % sch.telemetry == 0
                if record or telemetry:
                    x = self._sample(t_s)
                    if record:
                        self.history.append(x)
                    if telemetry:
                        self._write_telemetry(t_s, x)
                    if progress is not None:
                        progress(t_s, s.time.duration_s)
                if k >= sch.n_steps:
                    break
                nxt = sch.next_stop(k, self._event_steps)
                self.plant.step(nxt - k)
                k = nxt
        except Abort as exc:
            status, reason = "aborted", str(exc)
        except KeyboardInterrupt:
            status, reason = "aborted", "interrupted"
        wall = time.perf_counter() - t0
        sim_s = k * step_s
        checks = [evaluate(c, self.history, sim_s) for c in s.checks] \
            if len(self.history) >= 2 else []
        if status == "passed" and any(c.status == "failed" for c in checks):
            status = "failed"
        for c in checks:
            level = "INFO" if c.status != "failed" else "ERROR"
            self._log_event(sim_s, level, "check", f"{c.requirement} {c.metric}: {c.status} "
                            f"(value {c.value!r} {c.unit}, {c.comparator} {c.threshold:g})")
        return RunResult(
            scenario=s.scenario.name, scenario_file=self.file,
            description=s.scenario.description, seed=s.scenario.seed, status=status,
            abort_reason=reason, sim_s=sim_s, duration_s=s.time.duration_s, wall_s=wall,
            checks=checks, history=self.history, events=self.events, out_dir=None,
            metadata={"epoch_utc": s.time.epoch_utc})


def output_dir(root: Path, name: str) -> Path:
    """logs/<scenario>/<UTC timestamp>/ (a suffix is added if it already exists)."""
    stamp = time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())
    base = root / name / stamp
    path, n = base, 1
    while path.exists():
        path = base.with_name(f"{stamp}_{n}")
        n += 1
    return path
