"""Load a scenario file: read, apply --set overrides, parse, cross-check. One clear error."""

import math
import tomllib
from dataclasses import replace
from pathlib import Path

import numpy as np

from bench.astro.time import Epoch
from bench.fsw.interface import load_flight_software
from bench.scenario.errors import ScenarioError
from bench.scenario.fields import parse_table
from bench.scenario.schema import Scenario
from bench.scenario.units import UNITS
from bench.verify.metrics import METRICS

# Parameters a scripted `set` event may change while the run goes on.
SETTABLE = {"environment.gravity", "environment.j2", "environment.gravity_gradient"}
EPOCH_RANGE_YEARS = (2000.0, 2035.0)  # UTC/leap-second handling verified in this span


def _read(path: Path) -> dict:
    try:
        text = path.read_bytes().decode("utf-8")
    except OSError as exc:
        raise ScenarioError(str(path), "", f"cannot read the file ({exc.strerror})") from None
    except UnicodeDecodeError:
        raise ScenarioError(str(path), "", "expected a UTF-8 TOML file") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(str(path), "", f"malformed TOML: {exc}") from None


def parse_override(text: str, file: str) -> tuple[list[str], object]:
    """`key.path=value` with a TOML value (a bare word is taken as a string)."""
    if "=" not in text:
        raise ScenarioError(file, text, "expected --set key.path=value")
    path, _, raw = text.partition("=")
    keys = [k.strip() for k in path.strip().split(".")]
    if not all(keys):
        raise ScenarioError(file, path, "expected a dotted key path, e.g. orbit.altitude_km")
    try:
        value = tomllib.loads(f"v = {raw.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw.strip()
    return keys, value


def _apply_override(raw: dict, keys: list[str], value, file: str) -> None:
    table = raw
    for i, k in enumerate(keys[:-1]):
        nxt = table.setdefault(k, {})
        if not isinstance(nxt, dict):
            raise ScenarioError(file, ".".join(keys[: i + 1]), "is not a table; cannot --set "
                                                                  "inside it")
        table = nxt
    table[keys[-1]] = value


def _is_multiple(period_s: float, step_s: float) -> bool:
    n = period_s / step_s
    return round(n) >= 1 and abs(n - round(n)) < 1e-9 * max(1.0, n)


def _check_orbit(s: Scenario, f: str) -> None:
    o = s.orbit
    has_state = o.r_eci_m is not None or o.v_eci_mps is not None
    has_elements = o.altitude_m is not None or o.semi_major_axis_m is not None
    if has_state and has_elements:
        raise ScenarioError(f, "orbit", "give either elements (altitude_km or "
                                        "semi_major_axis_km) or r_eci_km + v_eci_km_s, not both")
    if has_state:
        if o.r_eci_m is None or o.v_eci_mps is None:
            raise ScenarioError(f, "orbit", "r_eci_km and v_eci_km_s go together")
        r = float(np.linalg.norm(o.r_eci_m))
        if r < 6478e3:
            raise ScenarioError(f, "orbit.r_eci_km", f"expected |r| >= 6478 km, got {r / 1e3:g}")
        energy = float(np.dot(o.v_eci_mps, o.v_eci_mps)) / 2 - 3.986004418e14 / r
        if energy >= 0:
            raise ScenarioError(f, "orbit.v_eci_km_s", "expected a bound (elliptical) orbit")
        return
    if o.altitude_m is not None and o.semi_major_axis_m is not None:
        raise ScenarioError(f, "orbit", "give altitude_km or semi_major_axis_km, not both")
    if not has_elements:
        raise ScenarioError(f, "orbit", "missing required key: altitude_km, semi_major_axis_km "
                                        "or r_eci_km + v_eci_km_s")
    a = o.semi_major_axis_m if o.semi_major_axis_m is not None else 6378137.0 + o.altitude_m
    perigee_alt_km = (a * (1 - o.eccentricity) - 6378137.0) / 1e3
    if perigee_alt_km < 100.0:
        raise ScenarioError(f, "orbit.eccentricity", f"perigee altitude {perigee_alt_km:.1f} km "
                                                     "is below 100 km")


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
    eig = np.linalg.eigvalsh(full)
    if eig.min() <= 0:
        raise ScenarioError(f, k, f"expected a positive-definite inertia, got moments {eig}")
    if eig[0] + eig[1] < eig[2] * (1 - 1e-12):
        raise ScenarioError(f, k, "principal moments violate the triangle inequality "
                                  f"(I1 + I2 >= I3): {eig}")


def _check_timing(s: Scenario, f: str) -> None:
    step = s.time.physics_step_s
    if not _is_multiple(s.time.duration_s, step):
        raise ScenarioError(f, "time.duration_s", f"expected a whole multiple of "
                                                  f"time.physics_step_s = {step:g} s")
    for name in ("environment_period_s", "fsw_period_s", "record_period_s",
                 "telemetry_period_s"):
        if not _is_multiple(getattr(s.rates, name), step):
            raise ScenarioError(f, f"rates.{name}", f"expected a whole multiple of "
                                                    f"time.physics_step_s = {step:g} s")
    try:
        epoch = Epoch.from_iso(s.time.epoch_utc)
    except ValueError as exc:
        raise ScenarioError(f, "time.epoch_utc", f"expected ISO 8601 UTC ({exc})") from None
    lo, hi = EPOCH_RANGE_YEARS
    if not lo <= epoch.decimal_year <= hi:
        raise ScenarioError(f, "time.epoch_utc", f"expected an epoch in {lo:g}..{hi:g}, "
                                                 f"got {s.time.epoch_utc}")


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
            raise ScenarioError(f, f"{k}.window", f"expected 0 <= from_s < to_s <= "
                                                  f"time.duration_s ({s.time.duration_s:g} s)")


def load_scenario(path: str | Path, overrides: list[str] = (), duration_s: float | None = None
                  ) -> Scenario:
    """Read and validate a scenario file; raise `ScenarioError` on any bad input."""
    path = Path(path)
    f = str(path)
    raw = _read(path)
    for text in overrides:
        keys, value = parse_override(text, f)
        _apply_override(raw, keys, value, f)
    s = parse_table(Scenario, raw, f)
    _check_timing(s, f)
    _check_orbit(s, f)
    _check_inertia(s, f)
    _check_events(s, f)
    _check_checks(s, f)
    if duration_s is not None:
        # A shorter run for a quick look: checks whose window starts after the new end are
        # reported as not evaluated (verify/checks.py); events after it never fire.
        if not (math.isfinite(duration_s) and duration_s > 0):
            raise ScenarioError(f, "--duration", "expected a positive number of seconds")
        s = replace(s, time=replace(s.time, duration_s=float(duration_s)))
        _check_timing(s, f)
    try:
        fsw_cls = load_flight_software(s.fsw.entry)
    except (ImportError, AttributeError, ValueError, TypeError) as exc:
        raise ScenarioError(f, "fsw.entry", f"expected package.module:Class of an importable "
                                            f"flight software ({exc})") from None
    config_cls = getattr(fsw_cls, "Config", None)
    if config_cls is not None:
        parse_table(config_cls, s.fsw.config, f, "fsw.config")
    elif s.fsw.config:
        raise ScenarioError(f, "fsw.config", f"{s.fsw.entry} takes no configuration")
    return s
