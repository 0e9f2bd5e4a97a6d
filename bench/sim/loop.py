"""The simulation loop: stages at their own rates from one integer-nanosecond clock.

Order at each task instant (DESIGN §3): scripted events -> environment -> sensors -> flight
software -> actuator commands -> record/telemetry; then the plant advances to the next
instant. Every task period is a whole multiple of the physics step (checked at load), so all
instants are exact step counts.

The loop stops (returns to Python) at events and at the environment, flight-software, record
and telemetry instants. The plant is stepped from one stop to the next in one compiled call
(`bench.sim.actuation`), which records the truth after every step; sensors due in between
(a 5 Hz star tracker, 10 Hz tachometers) are then sampled from that record, each sensor's
instants in one call (`SensorModel.sample_rows`: the same messages as sampling them one by
one, tests/test_hardware.py). Nothing they produce can be used before the next stop (the
flight software runs only at stops), and each sensor has its own state and noise stream, so
this is the same as stopping at each of them (tests/test_actuation.py).

Between instants (sensor instants included), while the torque rods are energised (or
decaying) or a wheel is commanded, every physics step gets its own torques: the rod torque
m x B uses the rods' mean moment over the step and the field interpolated to the step's
midpoint in the current body attitude, and the wheel hinge torque (motor minus friction,
speed-limited) uses the current wheel speed; both are then held over the step (zero-order
hold, DESIGN §4). Otherwise there is no rod torque, and the wheels' friction torque is
evaluated at the start of the interval and held over it.
"""

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from bench.astro import compiled
from bench.astro.constants import W_EARTH_ERA_RADPS
from bench.astro.quaternion import error_angles_321
from bench.astro.vector import cross3, floats
from bench.fsw.guidance.targets import PointingTarget, reference_attitude
from bench.fsw.interface import Commands, FswContext, Measurements, load_flight_software
from bench.hardware import Truth, TruthRows
from bench.hardware.common import angle_between, site_mount
from bench.scenario.errors import ScenarioError
from bench.scenario.fields import parse_table
from bench.scenario.schema import SENSOR_NAMES, Scenario
from bench.sim import actuation, names
from bench.sim.actuation import Actuation
from bench.sim.build import build_plant, gravity_config, inertia_matrix
from bench.sim.devices import build_devices
from bench.sim.environment_stage import EnvironmentStage
from bench.verify.checks import evaluate
from bench.verify.history import History
from bench.verify.results import RunResult

NS = 1_000_000_000
NAN3 = np.full(3, np.nan)
W_EARTH_ECEF_RADPS = np.array([0.0, 0.0, W_EARTH_ERA_RADPS])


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
    sensors: dict[str, int]
    sensor_log: int  # sensor messages are logged at most every this many steps (1 s)

    @classmethod
    def from_scenario(cls, s: Scenario) -> "Schedule":
        step = _ns(s.time.physics_step_s)
        r = s.rates
        periods = [_ns(p) // step for p in (r.environment_period_s, r.fsw_period_s,
                                              r.record_period_s, r.telemetry_period_s)]
        sensors = {n: _ns(1.0 / getattr(s.sensors, n).rate_hz) // step
                   for n in s.sensors.enabled}
        return cls(step, _ns(s.time.duration_s) // step, *periods, sensors,
                   max(1, _ns(1.0) // step))

    def next_stop(self, k: int, event_steps: list[int]) -> int:
        """The first step index after k at which the loop stops: an event, or a task other
        than a sensor sample (the sensors between stops are sampled from the truth of the
        steps, `Simulation._sample_between`)."""
        periods = (self.environment, self.fsw, self.record, self.telemetry)
        nxt = [k + p - k % p for p in periods]
        nxt += [e for e in event_steps if e > k]
        return min(min(nxt), self.n_steps)

    def interval_starts(self, k0: int, k1: int) -> np.ndarray:
        """Steps k0 .. k1 - 1 (bool): True at k0 and where some sensor is due in between,
        the starts of `actuation.advance_steps`' inter-instant intervals."""
        starts = np.zeros(k1 - k0, dtype=bool)
        starts[0] = True
        for p in self.sensors.values():
            starts[p - k0 % p::p] = True
        return starts


class Abort(Exception):
    """The run cannot go on (non-finite state)."""


class Simulation:
    """One scenario run: plant, environment, sensors, flight software, actuators, records."""

    def __init__(self, s: Scenario, file: str = "<scenario>",
                 fsw_inertia_kgm2: np.ndarray | None = None):
        """`fsw_inertia_kgm2`: the flight software's onboard inertia, if not the scenario's
        (a Monte Carlo run disperses the plant's inertia, not the design value)."""
        self.s = s
        self.file = file
        self.schedule = Schedule.from_scenario(s)
        self.plant, self.init, self._xml = build_plant(s, file)
        self.epoch_unix_ns = self.init.epoch.unix_ns()
        self.env_stage = EnvironmentStage(s.environment, self.init.epoch,
                                          s.rates.environment_period_s)
        self.devices = build_devices(s, self.plant.model)
        self._actuation = Actuation(self.plant, self.devices.rods, self.devices.wheels,
                                    s.time.physics_step_s)
        fsw_cls = load_flight_software(s.fsw.entry)
        config_cls = getattr(fsw_cls, "Config", None)
        config = parse_table(config_cls, s.fsw.config, file, "fsw.config") if config_cls else None
        self._p_imager_body = site_mount(self.plant.model, names.IMAGER_SITES[0]).pos_body_m
        context = FswContext(epoch_utc_iso=s.time.epoch_utc, fsw_period_s=s.rates.fsw_period_s,
                             inertia_kgm2=inertia_matrix(s.spacecraft.inertia_kgm2)
                             if fsw_inertia_kgm2 is None else np.asarray(fsw_inertia_kgm2),
                             q_body_star_tracker=site_mount(self.plant.model,
                                                            names.STAR_TRACKER_SITE).q_body_sensor,
                             p_body_imager_m=self._p_imager_body)
        self.target = PointingTarget()  # the commanded target, for the truth reference
        try:
            self.fsw = fsw_cls(config, context)
        except (ValueError, TypeError) as exc:  # the flight software refused its config
            raise ScenarioError(file, "fsw.config", f"rejected by {s.fsw.entry}: {exc}") \
                from None
        self.env = s.environment
        self.commands = Commands()
        self.mode = None
        self.flags: tuple[str, ...] = ()
        self.history = History()
        self.events: list[tuple[float, str, str]] = []
        self.telemetry = None
        step_s = s.time.physics_step_s
        self._event_steps = sorted({math.ceil(e.t_s / step_s - 1e-9) for e in s.events})
        self._pending = sorted(s.events, key=lambda e: e.t_s)
        self._inbox: dict[str, list] = {n: [] for n in SENSOR_NAMES}
        self._rod_off_step: int | None = None
        self._dist_body_Nm = np.zeros(3)
        self._truth_cache: tuple[float, Truth] | None = None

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
            elif e.action == "target":
                self.target = PointingTarget.parse(e.target, e.value)
                command = getattr(self.fsw, "command_target", None)
                if command is None:
                    raise Abort(f"{self.s.fsw.entry} takes no target commands (target event "
                                f"at t = {e.t_s:g} s)")
                try:
                    command(self.target)
                except Exception as exc:
                    raise Abort(f"flight software refused the {e.target} target at t = "
                                f"{e.t_s:g} s: {exc}") from exc
                self._log_event(t_s, "INFO", "command", f"target {e.target} commanded")
            elif e.action == "set":
                field = e.target.split(".", 1)[1]
                self.env = replace(self.env, **{field: e.value})
                self.env_stage.set_environment(self.env)
                self.plant.set_gravity(gravity_config(replace(self.s, environment=self.env),
                                                      self.init.epoch))
                self._log_event(t_s, "INFO", "set", f"{e.target} = {e.value}")
            elif e.action == "fault":
                group, unit = e.target.split(".", 1)
                params = {k: v for k, v in e.value.items() if k != "kind"}
                if group == "sensors":
                    params = {k: np.asarray(v, dtype=float) for k, v in params.items()}
                    self.devices.sensors[unit].inject_fault(e.value["kind"], **params)
                elif unit == "torque_rods":
                    self.devices.rods.inject_fault(e.value["kind"], **params)
                else:
                    self.devices.wheels.inject_fault(e.value["kind"], **params)
                self._log_event(t_s, "WARNING", "fault", f"{e.target}: {e.value}")

    def _update_environment(self, t_s: float) -> None:
        p = self.plant
        r, v, q, _, _ = p.bus_state()
        sample = self.env_stage.update(t_s, r, v, q)
        d = sample.disturbances
        self._dist_body_Nm = np.zeros(3) if d is None else d.total_body_Nm
        p.set_disturbance_torque(self._dist_body_Nm)

    def _truth(self, t_s: float) -> Truth:
        if self._truth_cache is not None and self._truth_cache[0] == t_s:
            return self._truth_cache[1]
        p, env = self.plant, self.env_stage
        r, v, q, w, ws = p.bus_state()
        truth = Truth(
            t_s=t_s, r_eci_m=r, v_eci_mps=v, q_eci_body=q, w_body_radps=w, wheel_speed_radps=ws,
            sun_eci_m=env.sample.sun_eci_m, sunlit=env.sample.sunlit,
            r_cubesat_eci_m=p.r_cubesat_eci_m if p.cubesat_id >= 0 else None,
            rod_moment_body_Am2=self.devices.rods.moment_body_Am2,
            environment=env.sample)
        self._truth_cache = (t_s, truth)
        return truth

    def _truth_rows(self, k0: int, instants: range, tape: np.ndarray) -> TruthRows:
        """The truth at sensor instants (a range) between stop k0 and the next, from the
        rows the steps recorded (bench.sim.actuation T_* layout; row m - k0 - 1 after step m,
        copied: the next steps overwrite them) and the environment's present sample."""
        a, step_s, env = actuation, self.s.time.physics_step_s, self.env_stage.sample
        rows = tape[instants.start - k0 - 1:instants.stop - k0 - 1:instants.step].copy()
        return TruthRows(
            t_s=[m * step_s for m in instants], r_eci_m=rows[:, a.T_R:a.T_R + 3],
            v_eci_mps=rows[:, a.T_V:a.T_V + 3], q_eci_body=rows[:, a.T_Q:a.T_Q + 4],
            w_body_radps=rows[:, a.T_W:a.T_W + 3], wheel_speed_radps=rows[:, a.T_WS:],
            rod_moment_body_Am2=rows[:, a.T_M:a.T_M + 3],
            r_cubesat_eci_m=rows[:, a.T_RC:a.T_RC + 3] if self.plant.cubesat_id >= 0 else None,
            sun_eci_m=env.sun_eci_m, sunlit=env.sunlit, environment=env)

    def _sample_sensors(self, k: int, t_s: float) -> None:
        """The sensors due at the stop k (t_s), from the plant's present state."""
        for name, sensor in self.devices.sensors.items():
            if k % self.schedule.sensors[name]:
                continue
            msg = sensor.sample(self._truth(t_s))
            if msg is not None:
                self._inbox[name].append(msg)
            if self.telemetry is not None and k % self.schedule.sensor_log == 0:
                self._write_sensor(name, sensor.truth_and_measured())

    def _run_fsw(self, k: int, t_s: float) -> None:
        meas = Measurements(time_s=t_s, **{n: tuple(v) for n, v in self._inbox.items()})
        for v in self._inbox.values():
            v.clear()
        try:
            self.commands = c = self.fsw.step(meas)
        except Exception as exc:  # the flight code under test failed: end the run, say why
            raise Abort(f"flight software raised {type(exc).__name__} at t = {t_s:g} s: "
                        f"{exc}") from exc
        if c.note:
            self._log_event(t_s, "INFO", "fsw", c.note)
        if c.mode != self.mode:
            self._log_event(t_s, "INFO", "mode", f"{self.mode} -> {c.mode}")
            self.mode = c.mode
        if c.flags != self.flags:
            for f in sorted(set(c.flags) ^ set(self.flags)):
                self._log_event(t_s, "INFO", "guidance", f"{f} {'on' if f in c.flags else 'off'}")
            self.flags = c.flags
        self.devices.rods.command(np.asarray(c.dipole_body_Am2, dtype=float))
        self._rod_off_step = None if c.rod_on_s is None else \
            k + int(round(c.rod_on_s / self.s.time.physics_step_s))
        self.devices.wheels.command(np.asarray(c.wheel_torque_Nm, dtype=float))

    # -- between stops ----------------------------------------------------------------------
    def _advance(self, k0: int, k1: int) -> None:
        """Step the plant from stop k0 to stop k1 (bench.sim.actuation), then sample the
        sensors due in between from the truth after each step (`_sample_between`)."""
        starts = self.schedule.interval_starts(k0, k1)
        tape = self._actuation.advance(k0, k1, starts, self._rod_off_step, self.env_stage)
        step_s = self.s.time.physics_step_s
        d = self.plant.data
        if not all(map(math.isfinite, d.qpos.tolist() + d.qvel.tolist())):
            # NaN stays NaN (the model disables MuJoCo's automatic reset): stop before any
            # sensor, environment or record reads the state
            raise Abort(f"non-finite state at t = {k1 * step_s:g} s")
        self._sample_between(k0, k1, tape)

    def _sample_between(self, k0: int, k1: int, tape: np.ndarray) -> None:
        """The sensors due at the instants between stops k0 and k1, from the truth the steps
        recorded: each sensor's instants in one call (`SensorModel.sample_rows`), in runs
        that end at the instants whose samples are logged (each logged record is its
        instant's)."""
        sched, log = self.schedule, self.schedule.sensor_log
        lo = k0
        while lo < k1 - 1:
            hi = min(lo + log - lo % log, k1 - 1)  # the run (lo, hi]
            for name, sensor in self.devices.sensors.items():
                p = sched.sensors[name]
                due = range(lo + p - lo % p, hi + 1, p)
                if due:
                    self._inbox[name].extend(sensor.sample_rows(self._truth_rows(k0, due, tape)))
            if self.telemetry is not None and hi % log == 0:
                for name, sensor in self.devices.sensors.items():
                    if hi % sched.sensors[name] == 0:
                        self._write_sensor(name, sensor.truth_and_measured())
            lo = hi

    # -- records --------------------------------------------------------------------------
    def _sample(self, t_s: float) -> dict:
        p = self.plant
        p.forward()
        truth = self._truth(t_s)
        q, r, v = truth.q_eci_body, truth.r_eci_m, truth.v_eci_mps
        R_eci_body = compiled.q_to_R(q)  # the compiled forms: the same arithmetic, less overhead
        tau_gravity_body = p.gravity_torque_about_com_body_Nm()
        env = self.env_stage.sample
        d = env.disturbances
        b_body = R_eci_body.T @ truth.b_eci_T
        sun_dir = truth.sun_eci_m - r
        sun_dir = sun_dir / compiled.norm(sun_dir)
        wheels, rods = self.devices.wheels, self.devices.rods
        ws = truth.wheel_speed_radps
        q_lvlh = compiled.R_to_q(compiled.R_eci_lvlh(r, v))
        x = {
            "t_s": t_s, "r_eci_m": r, "v_eci_mps": v, "q_eci_body": q,
            "w_body_radps": truth.w_body_radps, "wheel_speed_radps": ws,
            "h_total_eci_Nms": p.spacecraft_angular_momentum_eci_Nms(),
            "tau_gravity_body_Nm": tau_gravity_body,
            "tau_ext_eci_Nm": R_eci_body @ (tau_gravity_body + p.rod_torque_body_Nm
                                            + self._dist_body_Nm),
            "tau_wheels_body_Nm": -p.wheel_hinge_torque_Nm,
            "tau_rods_body_Nm": p.rod_torque_body_Nm,
            "tau_aero_body_Nm": NAN3 if d is None else d.aero_body_Nm,
            "tau_srp_body_Nm": NAN3 if d is None else d.srp_body_Nm,
            "tau_residual_body_Nm": NAN3 if d is None else d.residual_dipole_body_Nm,
            "density_kgpm3": np.nan if d is None else d.rho_kgpm3,
            "b_eci_T": truth.b_eci_T, "b_body_T": b_body, "sun_eci_unit": sun_dir,
            "sunlit": truth.sunlit,
            "sun_angle_rad": math.acos(min(1.0, max(-1.0, float(R_eci_body[:, 2] @ sun_dir)))),
            "rod_moment_body_Am2": rods.moment_body_Am2, "rod_power_W": rods.power_W(),
            "wheel_momentum_Nms": wheels.momentum_Nms(ws),
            "wheel_motor_Nm": wheels.motor_torque_Nm(ws),
            "wheel_power_W": float(np.sum(wheels.power_W(ws))),
            "dipole_cmd_body_Am2": np.asarray(self.commands.dipole_body_Am2, dtype=float),
            "wheel_torque_cmd_Nm": np.asarray(self.commands.wheel_torque_Nm, dtype=float),
            "ideal_torque_cmd_Nm": NAN3 if self.commands.ideal_torque_body_Nm is None else
            np.asarray(self.commands.ideal_torque_body_Nm, dtype=float),
            "mode": self.mode,
            "att_err_321_rad": compiled.error_angles_321(q_lvlh, q),
            "ref_err_321_rad": NAN3 if self.commands.q_ref_eci_body is None else
            error_angles_321(np.asarray(self.commands.q_ref_eci_body, dtype=float), q),
            "guidance_flags": " ".join(self.commands.flags),
        }
        x.update(self._target_columns(truth, R_eci_body, sun_dir))
        x.update(self._estimate_columns(truth))
        return x

    def _target_columns(self, truth: Truth, R_eci_body: np.ndarray, sun_dir: np.ndarray
                        ) -> dict:
        """The true error to the commanded target, and the CubeSat geometry (truth only)."""
        r, v, q = truth.r_eci_m, truth.v_eci_mps, truth.q_eci_body
        x = {"los_pointing_error_rad": np.nan, "cubesat_range_m": np.nan,
             "los_estimate_error_rad": np.nan, "range_estimate_error_m": np.nan}
        los = None
        if truth.r_cubesat_eci_m is not None:
            rho = truth.r_cubesat_eci_m - r
            d = rho - R_eci_body @ self._p_imager_body
            los = d / np.linalg.norm(d)
            x["cubesat_range_m"] = float(np.linalg.norm(rho))
            x["los_pointing_error_rad"] = angle_between(R_eci_body[:, 2], los)
            est = self.commands.estimate
            if est is not None and est.target_rel_eci_m is not None:
                rho_est = np.asarray(est.target_rel_eci_m, dtype=float)
                x["los_estimate_error_rad"] = angle_between(rho_est, rho)
                x["range_estimate_error_m"] = float(np.linalg.norm(rho_est)
                                                    - np.linalg.norm(rho))
        if self.target.kind == "cubesat" and los is None:
            x["target_err_321_rad"] = NAN3
        else:
            x["target_err_321_rad"] = error_angles_321(
                reference_attitude(self.target, r, v, sun_dir, los), q)
        return x

    def _estimate_columns(self, truth: Truth) -> dict:
        """The FSW estimate against truth; NaN columns while there is none (columns stay
        aligned over the run)."""
        est = self.commands.estimate
        if est is None:
            return {"est_q_eci_body": np.full(4, np.nan), "est_w_body_radps": NAN3,
                    "est_err_321_rad": NAN3, "est_sigma_321_rad": NAN3,
                    "est_sigma_w_radps": NAN3, "est_nis": np.nan, "est_nees": np.nan,
                    "nav_pos_err_m": np.nan,
                    "nav_vel_err_mps": np.nan}
        q_est = np.asarray(est.q_eci_body, dtype=float)
        x = {"est_q_eci_body": q_est,
             "est_w_body_radps": np.asarray(est.w_body_radps, dtype=float),
             "est_err_321_rad": error_angles_321(q_est, truth.q_eci_body),
             "est_sigma_321_rad": np.asarray(est.sigma_att_rad, dtype=float),
             "est_sigma_w_radps": np.asarray(est.sigma_w_radps, dtype=float),
             "est_nis": float(est.nis), "nav_pos_err_m": np.nan, "nav_vel_err_mps": np.nan}
        # attitude NEES with the reported 1-sigma (the covariance's diagonal): the error
        # rotation vector of q_est^-1 q_true in body axes, normalised per axis
        # (scalar code in numpy's order: its sum of three terms adds from the left)
        sig = floats(est.sigma_att_rad)
        e = [a / b for a, b in zip(compiled.error_rotvec(q_est, truth.q_eci_body).tolist(), sig,
                                   strict=True)]
        x["est_nees"] = (e[0] * e[0] + e[1] * e[1]) + e[2] * e[2] \
            if all(b > 0 for b in sig) else np.nan
        if est.r_ecef_m is not None:
            R, r, v = truth.R_ecef_eci, truth.r_eci_m, truth.v_eci_mps
            r_ecef = R @ r
            v_ecef = R @ v - cross3(W_EARTH_ECEF_RADPS, r_ecef)
            x["nav_pos_err_m"] = compiled.norm(est.r_ecef_m - r_ecef)
            x["nav_vel_err_mps"] = compiled.norm(est.v_ecef_mps - v_ecef)
        return x

    def _write_telemetry(self, t_s: float, x: dict) -> None:
        tm, t = self.telemetry, self.epoch_unix_ns + _ns(t_s)
        tm.write("/truth/state", t, {k: x[k] for k in (
            "r_eci_m", "v_eci_mps", "q_eci_body", "w_body_radps", "wheel_speed_radps",
            "h_total_eci_Nms")})
        tm.write("/truth/torques", t, {"gravity_gradient_body_Nm": x["tau_gravity_body_Nm"],
                                       "rods_body_Nm": x["tau_rods_body_Nm"],
                                       "wheels_body_Nm": x["tau_wheels_body_Nm"]})
        tm.write("/truth/environment", t, {k: x[k] for k in (
            "b_eci_T", "b_body_T", "sun_eci_unit", "sunlit", "sun_angle_rad")})
        tm.write("/truth/disturbances", t, {
            "aero_body_Nm": x["tau_aero_body_Nm"], "srp_body_Nm": x["tau_srp_body_Nm"],
            "residual_dipole_body_Nm": x["tau_residual_body_Nm"],
            "density_kgpm3": x["density_kgpm3"]})
        tm.write("/truth/actuators", t, {k: x[k] for k in (
            "rod_moment_body_Am2", "rod_power_W", "wheel_momentum_Nms", "wheel_motor_Nm",
            "wheel_power_W")})
        tm.write("/fsw/command", t, {"dipole_body_Am2": x["dipole_cmd_body_Am2"],
                                     "wheel_torque_Nm": x["wheel_torque_cmd_Nm"],
                                     "ideal_torque_body_Nm": x["ideal_torque_cmd_Nm"]})
        tm.write("/fsw/status", t, {"mode": x["mode"], "guidance_flags": x["guidance_flags"]})
        if self.commands.q_ref_eci_body is not None:
            tm.write("/fsw/guidance", t, {
                "q_eci_ref": np.asarray(self.commands.q_ref_eci_body, dtype=float),
                "tracking_error_321_rad": x["ref_err_321_rad"]})
        if self.commands.estimate is not None:
            tm.write("/fsw/estimate", t, {
                "q_eci_body": x["est_q_eci_body"], "w_body_radps": x["est_w_body_radps"],
                "sigma_att_rad": x["est_sigma_321_rad"],
                "sigma_w_radps": x["est_sigma_w_radps"], "nis": x["est_nis"],
                "nees_att": x["est_nees"]})
        tm.write("/errors", t, {
            "attitude_error_321_rad": x["att_err_321_rad"],
            "estimation_error_321_rad": x["est_err_321_rad"],
            "nav_position_error_m": x["nav_pos_err_m"],
            "nav_velocity_error_mps": x["nav_vel_err_mps"],
            "target_error_321_rad": x["target_err_321_rad"],
            "los_pointing_error_rad": x["los_pointing_error_rad"],
            "los_estimate_error_rad": x["los_estimate_error_rad"],
            "range_estimate_error_m": x["range_estimate_error_m"]})
        tm.write_transform(t, "eci", "body", x["r_eci_m"], x["q_eci_body"])
        p = self.plant
        if p.cubesat_id >= 0:
            r_c = p.r_cubesat_eci_m
            tm.write("/truth/cubesat", t, {"r_eci_m": r_c, "v_eci_mps": p.v_cubesat_eci_mps,
                                           "q_eci_cubesat": p.q_eci_cubesat,
                                           "range_m": float(np.linalg.norm(r_c - x["r_eci_m"]))})
            tm.write_transform(t, "eci", "cubesat", r_c, p.q_eci_cubesat)

    def _write_sensor(self, name: str, rec) -> None:
        if rec is None:
            return
        t = self.epoch_unix_ns + _ns(rec.t_s)
        m, tr, status = rec.measured, rec.truth, str(rec.status)
        if name == "magnetometer":
            values = {"b_sensor_T": m.b_sensor_T, "true_b_sensor_T": tr["b_sensor_T"],
                      "valid": m.valid}
        elif name == "star_tracker":
            values = {"q_eci_sensor": m.q_eci_sensor, "true_q_eci_sensor": tr["q_eci_sensor"],
                      "valid": m.valid}
        elif name == "gps":
            values = {"r_ecef_m": m.r_ecef_m, "v_ecef_mps": m.v_ecef_mps,
                      "true_r_ecef_m": tr["r_ecef_m"], "true_v_ecef_mps": tr["v_ecef_mps"],
                      "valid": m.valid}
        elif name == "sun_sensor":
            values = {"cos_angle": m.cos_angle, "true_cos_angle": tr["cos_angle"],
                      "albedo": tr["albedo"], "valid": m.valid}
        elif name == "wheel_tach":
            values = {"speed_radps": NAN3 if m is None else m.speed_radps,
                      "true_speed_radps": tr["speed_radps"]}
        else:
            values = {"u_body": m.u_body, "true_u_body": tr.get("u_body", NAN3),
                      "range_m": tr.get("range_m", np.nan), "valid": m.valid}
        self.telemetry.write(f"/sensors/{name}", t, values | {"status": status})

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
                if k % sch.environment == 0:
                    self._update_environment(t_s)
                self._sample_sensors(k, t_s)
                if k % sch.fsw == 0:
                    self._run_fsw(k, t_s)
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
                self._advance(k, nxt)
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


def output_dir(root, name: str):
    """logs/<scenario>/<UTC timestamp>/ (a suffix is added if it already exists)."""
    stamp = time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())
    base = root / name / stamp
    path, n = base, 1
    while path.exists():
        path = base.with_name(f"{stamp}_{n}")
        n += 1
    return path
