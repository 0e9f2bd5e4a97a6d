"""Load a scenario file: read, apply --set overrides, parse, cross-check. One clear error."""

import copy
import dataclasses
import math
import tomllib
import types
import typing
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np

from bench.astro.constants import MU_EARTH_M3PS2, R_EARTH_M
from bench.astro.time import Epoch
from bench.fsw.guidance.targets import PointingTarget
from bench.fsw.interface import load_flight_software
from bench.geomag.models import load_field_model
from bench.hardware import FaultKind, ReactionWheels, RodFault, TorqueRods, WheelFault
from bench.scenario.errors import ScenarioError
from bench.scenario.fields import _key_text, key_of, parse_table
from bench.scenario.schema import SENSOR_NAMES, Scenario, Time
from bench.scenario.units import UNITS
from bench.verify.metrics import METRICS

# Parameters a scripted `set` event may change while the run goes on.
SETTABLE = {f"environment.{n}" for n in ("gravity", "j2", "gravity_gradient", "aero", "srp",
                                         "residual_dipole")}
# Fault events: target -> fault kinds, and the parameters each target's faults take.
FAULT_KINDS = {f"sensors.{n}": tuple(k.value for k in FaultKind) for n in SENSOR_NAMES} | {
    "actuators.torque_rods": tuple(k.value for k in RodFault),
    "actuators.reaction_wheels": tuple(k.value for k in WheelFault),
}
FAULT_PARAMS = {f"sensors.{n}": {"bias"} for n in SENSOR_NAMES} | {
    "sensors.gps": {"bias", "velocity_bias"},
    "actuators.torque_rods": {"axis"},
    "actuators.reaction_wheels": {"wheel"},
}
EPOCH_RANGE_YEARS = (2000.0, 2035.0)  # UTC/leap-second handling verified in this span
MIN_PERIGEE_ALT_M = 100e3
MIN_PHYSICS_STEP_S = 1e-6
ELEMENT_KEYS = ("eccentricity", "inclination_deg", "raan_deg", "arg_perigee_deg",
                "true_anomaly_deg")


def _one_line(exc: BaseException) -> str:
    """An exception's text on one line (the CLI prints one line per bad input)."""
    return " ".join(str(exc).split()) or type(exc).__name__


def _loads(text: str) -> dict:
    """tomllib.loads, with every way it can fail turned into TOMLDecodeError."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError:
        raise
    except RecursionError:  # tomllib recurses on nested arrays / inline tables
        raise tomllib.TOMLDecodeError("arrays or inline tables nested too deeply") from None
    except ValueError as exc:  # e.g. an integer of more than 4300 digits
        raise tomllib.TOMLDecodeError(_one_line(exc)) from None


def _read(path: Path) -> dict:
    try:
        text = path.read_bytes().decode("utf-8")
    except OSError as exc:
        raise ScenarioError(str(path), "", f"cannot read the file ({exc.strerror})") from None
    except UnicodeDecodeError:
        raise ScenarioError(str(path), "", "expected a UTF-8 TOML file") from None
    try:
        return _loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(str(path), "", f"malformed TOML: {_one_line(exc)}") from None


def load_raw(path: str | Path, overrides: list[str] = ()) -> dict:
    """The file's TOML table (file units) with the ``--set`` overrides applied, for tools that
    need nominal values."""
    f = str(path)
    raw = _read(Path(path))
    for text in overrides:
        keys, value = parse_override(text, f)
        _check_override_path(keys, f)
        _apply_override(raw, keys, value, f)
    return raw


def _join(keys: list[str]) -> str:
    return ".".join(map(_key_text, keys))


def parse_override(text: str, file: str) -> tuple[list[str], object]:
    """`key.path=value` with a TOML value (a bare word is taken as a string)."""
    if "=" not in text:
        raise ScenarioError(file, "--set", f"expected --set key.path=value, got {text!r}")
    path, _, raw = text.partition("=")
    keys = [k.strip() for k in path.strip().split(".")]
    if not all(keys):
        raise ScenarioError(file, "--set", f"expected a dotted key path, e.g. "
                                           f"orbit.altitude_km, got {path.strip()!r}")
    try:
        value = _loads(f"v = {raw.strip()}")["v"]
    except (tomllib.TOMLDecodeError, KeyError):
        value = raw.strip()
    return keys, value


def _check_override_path(keys: list[str], file: str) -> None:
    """The --set path must name a key of the schema (free-form tables: any key inside)."""
    tp = Scenario
    for i, k in enumerate(keys):
        if tp is dict or typing.get_origin(tp) is dict or tp is typing.Any:
            return  # e.g. fsw.config.*: checked against the FSW's Config later
        parent = _join(keys[:i])
        if not dataclasses.is_dataclass(tp):
            raise ScenarioError(file, _join(keys), f"expected a key of a table for --set; "
                                                   f"{parent} is not a table")
        fields = {key_of(fl, tp).name: fl for fl in dataclasses.fields(tp) if fl.init}
        if k not in fields:
            known = ", ".join(f"{parent}.{n}" if parent else n for n in fields)
            raise ScenarioError(file, _join(keys), f"expected a key path of the scenario "
                                                   f"for --set, one of: {known}")
        tp = typing.get_type_hints(tp)[fields[k].name]
        if typing.get_origin(tp) in (typing.Union, types.UnionType):
            tp = next(a for a in typing.get_args(tp) if a is not type(None))


def _apply_override(raw: dict, keys: list[str], value, file: str) -> None:
    table = raw
    for i, k in enumerate(keys[:-1]):
        nxt = table.setdefault(k, {})
        if not isinstance(nxt, dict):
            raise ScenarioError(file, _join(keys[: i + 1]), "expected a table to --set "
                                                            "inside, got a value")
        table = nxt
    table[keys[-1]] = value


def _is_multiple(period_s: float, step_s: float) -> bool:
    n = period_s / step_s
    return math.isfinite(n) and round(n) >= 1 and abs(n - round(n)) < 1e-9 * max(1.0, n)


def _check_orbit(s: Scenario, f: str, given: set[str] = frozenset()) -> None:
    """`given`: the keys written in the file's [orbit] table (to catch ignored elements)."""
    o = s.orbit
    has_state = o.r_eci_m is not None or o.v_eci_mps is not None
    has_elements = o.altitude_m is not None or o.semi_major_axis_m is not None
    if has_state and has_elements:
        raise ScenarioError(f, "orbit", "give either elements (altitude_km or "
                                        "semi_major_axis_km) or r_eci_km + v_eci_km_s, not both")
    if has_state:
        if o.r_eci_m is None or o.v_eci_mps is None:
            missing = "v_eci_km_s" if o.v_eci_mps is None else "r_eci_km"
            raise ScenarioError(f, f"orbit.{missing}", "r_eci_km and v_eci_km_s go together; "
                                                       f"expected {missing} too")
        for name in ELEMENT_KEYS:
            if name in given:  # it would be silently ignored
                raise ScenarioError(f, f"orbit.{name}", "expected no orbital elements with "
                                                        "r_eci_km + v_eci_km_s")
        r_vec, v_vec = np.asarray(o.r_eci_m), np.asarray(o.v_eci_mps)
        r = float(np.linalg.norm(r_vec))
        if not R_EARTH_M + MIN_PERIGEE_ALT_M <= r <= 500000e3:
            raise ScenarioError(f, "orbit.r_eci_km", f"expected 6478 km <= |r| <= 500000 km, "
                                                     f"got {r / 1e3:g}")
        energy = float(v_vec @ v_vec) / 2 - MU_EARTH_M3PS2 / r
        if not energy < 0:
            raise ScenarioError(f, "orbit.v_eci_km_s", "expected a bound (elliptical) orbit: "
                                                       "|v|^2/2 - mu/|r| < 0")
        a = -MU_EARTH_M3PS2 / (2 * energy)
        h2 = float(np.sum(np.cross(r_vec, v_vec) ** 2))
        e = math.sqrt(max(0.0, 1.0 + 2.0 * energy * h2 / MU_EARTH_M3PS2**2))
        perigee_alt_km = (a * (1 - e) - R_EARTH_M) / 1e3
        if perigee_alt_km < MIN_PERIGEE_ALT_M / 1e3:
            raise ScenarioError(f, "orbit.v_eci_km_s", f"expected a perigee altitude >= 100 "
                                                       f"km, got {perigee_alt_km:.1f} km")
        return
    if o.altitude_m is not None and o.semi_major_axis_m is not None:
        raise ScenarioError(f, "orbit", "give altitude_km or semi_major_axis_km, not both")
    if not has_elements:
        raise ScenarioError(f, "orbit", "missing required key: altitude_km, semi_major_axis_km "
                                        "or r_eci_km + v_eci_km_s")
    a = o.semi_major_axis_m if o.semi_major_axis_m is not None else R_EARTH_M + o.altitude_m
    perigee_alt_km = (a * (1 - o.eccentricity) - R_EARTH_M) / 1e3
    if perigee_alt_km < MIN_PERIGEE_ALT_M / 1e3:
        raise ScenarioError(f, "orbit.eccentricity", f"expected a perigee altitude a(1 - e) - R_E "
                                                     f">= 100 km, got {perigee_alt_km:.1f} km")


def _check_inertia(s: Scenario, f: str) -> None:
    i = s.spacecraft.inertia_kgm2
    k = "spacecraft.inertia_kgm2"
    if len(i) not in (3, 6):
        raise ScenarioError(f, k, "expected [Ixx, Iyy, Izz] or [Ixx, Iyy, Izz, Ixy, Ixz, Iyz]")
    full = np.diag(i[:3]).astype(float)
    if len(i) == 6:
        full[0, 1] = full[1, 0] = i[3]
        full[0, 2] = full[2, 0] = i[4]
        full[1, 2] = full[2, 1] = i[5]
    scale = float(np.max(np.abs(full)))
    if not (math.isfinite(scale) and scale > 0):
        raise ScenarioError(f, k, "expected a positive-definite inertia, got all zeros")
    eig = np.linalg.eigvalsh(full / scale)  # scaled: no overflow for huge entries
    moments = ", ".join(f"{float(m) * scale:.6g}" for m in eig)
    if not np.all(np.isfinite(eig)) or eig.min() <= 0:
        raise ScenarioError(f, k, f"expected a positive-definite inertia, got principal "
                                  f"moments [{moments}] kg m2")
    if eig[0] + eig[1] < eig[2] * (1 - 1e-12):
        raise ScenarioError(f, k, "expected principal moments that satisfy the triangle "
                                  f"inequality I1 + I2 >= I3, got [{moments}] kg m2")


def _check_timing(s: Scenario, f: str) -> None:
    step = s.time.physics_step_s
    if step < MIN_PHYSICS_STEP_S:  # the scheduler counts integer nanoseconds (sim/loop.py)
        raise ScenarioError(f, "time.physics_step_s", f"expected >= {MIN_PHYSICS_STEP_S:g} s, "
                                                      f"got {step:g}")
    if not _is_multiple(s.time.duration_s, step):
        raise ScenarioError(f, "time.duration_s", f"expected a whole multiple of "
                                                  f"time.physics_step_s = {step:g} s")
    for name in s.sensors.enabled:
        rate = getattr(s.sensors, name).rate_hz
        if not (rate > 0 and _is_multiple(1.0 / rate, step)):
            raise ScenarioError(f, f"sensors.{name}.rate_hz", f"expected a rate whose period "
                                f"is a whole multiple of time.physics_step_s = {step:g} s")
    for name in ("environment_period_s", "fsw_period_s", "record_period_s",
                 "telemetry_period_s"):
        if not _is_multiple(getattr(s.rates, name), step):
            raise ScenarioError(f, f"rates.{name}", f"expected a whole multiple of "
                                                    f"time.physics_step_s = {step:g} s")
    lo, hi = EPOCH_RANGE_YEARS
    with warnings.catch_warnings():  # erfa's "dubious year" for e.g. 9999: rejected below
        warnings.simplefilter("ignore")
        try:
            epoch = Epoch.from_iso(s.time.epoch_utc)
        except ValueError as exc:
            raise ScenarioError(f, "time.epoch_utc",
                                f"expected ISO 8601 UTC ({_one_line(exc)})") from None
        try:
            year = epoch.decimal_year
        except ValueError:  # year 0000: outside what datetime can hold
            year = -math.inf
    if not lo <= year <= hi:
        raise ScenarioError(f, "time.epoch_utc", f"expected an epoch in {lo:g}..{hi:g}, "
                                                 f"got {s.time.epoch_utc}")


def _check_environment(s: Scenario, f: str) -> None:
    env = s.environment
    model = load_field_model(env.field_model)
    year = Epoch.from_iso(s.time.epoch_utc).decimal_year
    end_year = year + s.time.duration_s / (365.25 * 86400.0)
    lo, hi = model.valid_years
    if not env.field_extrapolate and not (lo <= year and end_year <= hi):
        raise ScenarioError(f, "time.epoch_utc", f"expected an epoch within "
                            f"{env.field_model}'s validity {lo:g}-{hi:g} (environment."
                            f"field_model), got {year:.3f}; set environment.field_extrapolate "
                            f"= true to extrapolate")
    if env.field_degree is not None and env.field_degree > model.nmax:
        raise ScenarioError(f, "environment.field_degree", f"expected at most "
                            f"{env.field_model}'s degree {model.nmax}")
    if env.specular + env.diffuse > 1.0:
        raise ScenarioError(f, "environment.diffuse", "expected specular + diffuse <= 1")


def _check_sensor_tables(s: Scenario, raw_sensors, f: str) -> None:
    """A configured sensor that is not fitted would be silently ignored: refuse it."""
    if not isinstance(raw_sensors, dict):
        return
    for name in SENSOR_NAMES:
        if name in raw_sensors and name not in s.sensors.enabled:
            raise ScenarioError(f, f"sensors.{name}", f"expected {name} in sensors.enabled "
                                "(the table would have no effect)")


def _check_fault_params(s: Scenario, f: str, key: str, target: str, value: dict) -> None:
    """Dry-run the fault on a throwaway unit so bad parameters fail here, not mid-run."""
    group, unit = target.split(".", 1)
    params = {k: v for k, v in value.items() if k != "kind"}
    try:
        if group == "sensors":
            from bench.sim.devices import make_sensor

            sensor = make_sensor(unit, getattr(s.sensors, unit), np.random.default_rng(0))
            sensor.inject_fault(value["kind"], **{k: np.asarray(v, dtype=float)
                                                  for k, v in params.items()})
        elif unit == "torque_rods":
            TorqueRods(s.actuators.torque_rods).inject_fault(value["kind"], **params)
        else:
            ReactionWheels(s.actuators.reaction_wheels).inject_fault(value["kind"], **params)
    except (ValueError, TypeError, IndexError) as exc:
        raise ScenarioError(f, f"{key}.value", f"expected valid fault parameters ({exc})") \
            from None


def _check_events(s: Scenario, f: str) -> None:
    for n, e in enumerate(s.events):
        k = f"events[{n}]"
        if e.t_s > s.time.duration_s:
            raise ScenarioError(f, f"{k}.t_s", f"expected <= time.duration_s "
                                               f"({s.time.duration_s:g} s)")
        if e.action == "set":
            if e.target not in SETTABLE:
                raise ScenarioError(f, f"{k}.target",
                                    f"expected one of {', '.join(sorted(SETTABLE))}")
            if not isinstance(e.value, bool):
                raise ScenarioError(f, f"{k}.value", "expected true or false")
        elif e.action == "fault":
            kinds = FAULT_KINDS.get(e.target)
            if kinds is None:
                raise ScenarioError(f, f"{k}.target", f"expected one of "
                                                      f"{', '.join(FAULT_KINDS)}")
            unit = e.target.split(".", 1)[1]
            if e.target.startswith("sensors.") and unit not in s.sensors.enabled:
                raise ScenarioError(f, f"{k}.target", f"expected a fitted sensor "
                                                      f"(sensors.enabled); {unit} is not")
            if not isinstance(e.value, dict) or e.value.get("kind") not in kinds:
                raise ScenarioError(f, f"{k}.value", f"expected a table {{ kind = ... }} with "
                                                     f"kind one of {', '.join(kinds)}")
            extra = set(e.value) - {"kind"} - FAULT_PARAMS[e.target]
            if extra:
                allowed = ", ".join(sorted(FAULT_PARAMS[e.target]))
                raise ScenarioError(f, f"{k}.value.{sorted(extra)[0]}",
                                    f"unknown fault parameter; expected {allowed}")
            _check_fault_params(s, f, k, e.target, e.value)
        elif e.action == "target":
            try:
                PointingTarget.parse(e.target, e.value)
            except ValueError as exc:
                name, _, msg = str(exc).partition(": ")
                raise ScenarioError(f, f"{k}.{name}", msg) from None
            if e.target == "cubesat" and not s.cubesat.enabled:
                raise ScenarioError(f, f"{k}.target", "expected cubesat.enabled = true for a "
                                                      "cubesat target")
        elif e.value is not None:  # it would be silently ignored
            raise ScenarioError(f, f"{k}.value", "expected no value for a mode event (the "
                                                 "mode name is the target)")


def _check_checks(s: Scenario, f: str) -> None:
    if not s.checks:
        raise ScenarioError(f, "checks", "expected at least one [[checks]] table")
    for n, c in enumerate(s.checks):
        k = f"checks[{n}]"
        if c.metric not in METRICS:
            raise ScenarioError(f, f"{k}.metric", f"unknown metric; expected one of: "
                                                  f"{', '.join(sorted(METRICS))}")
        dim = METRICS[c.metric].dimension
        if c.unit not in UNITS or UNITS[c.unit][0] != dim:
            ok = [u for u, (d, _) in UNITS.items() if d == dim]
            raise ScenarioError(f, f"{k}.unit", f"expected a unit of {dim}: {', '.join(ok)}")
        if not math.isfinite(c.threshold):
            raise ScenarioError(f, f"{k}.threshold", "expected a finite number")
        w = c.window
        end = s.time.duration_s if w.to_s is None else w.to_s
        if w.from_s >= end or end > s.time.duration_s:
            bad = "to_s" if w.to_s is not None else "from_s"
            raise ScenarioError(f, f"{k}.window.{bad}", f"expected 0 <= from_s < to_s <= "
                                                        f"time.duration_s "
                                                        f"({s.time.duration_s:g} s)")


def _check_dispersions(s: Scenario, raw: dict, f: str) -> None:
    """Key paths exist, once each, and can be read back from a running simulation;
    parameters make sense (one draw, docs/montecarlo.md)."""
    from bench.montecarlo.audit import auditable
    from bench.montecarlo.dispersions import sample

    seen = set()
    for i, d in enumerate(s.dispersions):
        keys = d.path.split(".")
        if not all(keys):
            raise ScenarioError(f, f"dispersions[{i}].key", f"expected a dotted key path, got "
                                                            f"{d.path!r}")
        try:
            _check_override_path(keys, f)
        except ScenarioError as exc:
            raise ScenarioError(f, f"dispersions[{i}].key", exc.message) from None
        if not auditable(d.path):
            raise ScenarioError(f, f"dispersions[{i}].key", f"expected a key the bench can read "
                                                            f"back from the simulation "
                                                            f"(docs/montecarlo.md); {d.path} "
                                                            "is not one")
        if d.path in seen:
            raise ScenarioError(f, f"dispersions[{i}].key", f"expected each key once; "
                                                            f"{d.path} is dispersed twice")
        seen.add(d.path)
    if s.dispersions:
        # one draw, flown through the same validation as the file: a dispersion that cannot
        # give a valid scenario (e.g. a scalar draw for a vector key) fails here, once,
        # rather than in every run of a campaign
        spec = sample(raw, s.dispersions, f, 0, 0)
        drawn = copy.deepcopy(raw)
        for text in spec.overrides:
            keys, value = parse_override(text, f)
            _apply_override(drawn, keys, value, f)
        try:
            parse_table(Scenario, drawn, f)
        except ScenarioError as exc:
            i = next((i for i, d in enumerate(s.dispersions) if exc.key.startswith(d.path)),
                     None)
            where = "dispersions" if i is None else f"dispersions[{i}]"
            raise ScenarioError(f, where, f"a draw gives an invalid {exc.key}: {exc.message} "
                                          "(set the key in the file to give its shape, or "
                                          "give per-component bounds)") from None


def _check_duration_override(s: Scenario, duration_s, f: str) -> Scenario:
    k = next(fl.metadata["key"] for fl in dataclasses.fields(Time) if fl.name == "duration_s")
    ok = isinstance(duration_s, (int, float)) and not isinstance(duration_s, bool) and \
        math.isfinite(duration_s) and 0 < duration_s <= k.hi
    if not ok:
        raise ScenarioError(f, "--duration", f"expected 0 < seconds <= {k.hi:g}, "
                                             f"got {duration_s!r}")
    step = s.time.physics_step_s
    if not _is_multiple(float(duration_s), step):
        raise ScenarioError(f, "--duration", f"expected a whole multiple of "
                                             f"time.physics_step_s = {step:g} s")
    # A shorter run for a quick look: checks whose window starts after the new end are
    # reported as not evaluated (verify/checks.py); events after it never fire.
    return replace(s, time=replace(s.time, duration_s=float(duration_s)))


def _check_fsw(s: Scenario, f: str) -> None:
    try:
        fsw_cls = load_flight_software(s.fsw.entry)
    except Exception as exc:  # importing runs module code: SyntaxError, NameError, ...
        raise ScenarioError(f, "fsw.entry", f"expected package.module:Class of an importable "
                                            f"flight software ({_one_line(exc)})") from None
    config_cls = getattr(fsw_cls, "Config", None)
    if config_cls is not None:
        if not (isinstance(config_cls, type) and dataclasses.is_dataclass(config_cls)):
            raise ScenarioError(f, "fsw.entry", f"expected {s.fsw.entry}.Config to be a "
                                                "dataclass (docs/fsw.md)")
        parse_table(config_cls, s.fsw.config, f, "fsw.config")
    elif s.fsw.config:
        raise ScenarioError(f, "fsw.config", f"expected no table: {s.fsw.entry} has no Config "
                                             "and takes no configuration")


def load_scenario(path: str | Path, overrides: list[str] = (), duration_s: float | None = None
                  ) -> Scenario:
    """Read and validate a scenario file; raise `ScenarioError` on any bad input.

    `overrides` are ``key.path=value`` strings (``--set``), applied to the file's table
    before validation; `duration_s` shortens (or lengthens) the run after validation.

    >>> s = load_scenario("scenarios/gg_tumble_v1.toml", ["orbit.altitude_km=600"])
    >>> s.orbit.altitude_m
    600000.0
    """
    path = Path(path)
    f = str(path)
    raw = _read(path)
    for text in overrides:
        keys, value = parse_override(text, f)
        _check_override_path(keys, f)
        _apply_override(raw, keys, value, f)
    s = parse_table(Scenario, raw, f)
    _check_timing(s, f)
    orbit_raw = raw.get("orbit")
    _check_orbit(s, f, set(orbit_raw) if isinstance(orbit_raw, dict) else set())
    _check_inertia(s, f)
    _check_environment(s, f)
    _check_sensor_tables(s, raw.get("sensors"), f)
    _check_events(s, f)
    _check_checks(s, f)
    _check_dispersions(s, raw, f)
    if duration_s is not None:
        s = _check_duration_override(s, duration_s, f)
    _check_fsw(s, f)
    return s
