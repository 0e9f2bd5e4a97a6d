"""Scenario loading: every bad input is one `ScenarioError` naming file, key and what was
expected (DESIGN §6) — table-driven cases, good paths, hypothesis fuzzing, and the CLI edge.

The bad files are mutations of scenarios/gg_tumble_v1.toml, written back with tomli_w.
"""

import copy
import math
import re
import tomllib
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

import pytest
import tomli_w
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from bench.scenario.errors import ScenarioError
from bench.scenario.fields import describe
from bench.scenario.loader import load_scenario
from bench.scenario.schema import DEG, Scenario
from bench.verify.metrics import METRICS

REPO = Path(__file__).resolve().parents[1]
GG = REPO / "scenarios" / "gg_tumble_v1.toml"
DOC = REPO / "docs" / "scenarios.md"
BASE: dict = tomllib.loads(GG.read_text(encoding="utf-8"))

RV_500KM = {"r_eci_km": [6878.137, 0.0, 0.0], "v_eci_km_s": [0.0, 4.73, 5.98]}  # ~circular


def _write(path: Path, doc: dict) -> Path:
    path.write_text(tomli_w.dumps(doc), encoding="utf-8")
    return path


def _base() -> dict:
    return copy.deepcopy(BASE)


# ---- mutations of the base dict ---------------------------------------------------------

def put(path: str, value) -> Callable[[dict], None]:
    """Set the value at dotted `path` (``checks.0.metric`` indexes a list)."""
    *parents, last = path.split(".")

    def mutate(d: dict) -> None:
        for p in parents:
            d = d[int(p)] if isinstance(d, list) else d.setdefault(p, {})
        d[int(last) if isinstance(d, list) else last] = value
    return mutate


def drop(path: str) -> Callable[[dict], None]:
    *parents, last = path.split(".")

    def mutate(d: dict) -> None:
        for p in parents:
            d = d[int(p)] if isinstance(d, list) else d[p]
        del d[last]
    return mutate


def orbit(**table) -> Callable[[dict], None]:
    return put("orbit", table)


def both(*mutations) -> Callable[[dict], None]:
    def mutate(d: dict) -> None:
        for m in mutations:
            m(d)
    return mutate


EVENT = {"t_s": 60.0, "action": "set", "target": "environment.j2", "value": False}


@dataclass(frozen=True)
class Bad:
    id: str
    mutate: Callable[[dict], None] | str | bytes  # dict mutation, or the file's raw content
    key: str  # expected err.key ("" for whole-file errors)
    expect: str  # expected in err.message: what was expected


GG_TEXT = GG.read_text(encoding="utf-8")

BAD = [
    # unknown keys: never silently ignored
    Bad("unknown top-level table", put("orbits", {"altitude_km": 500.0}), "orbits",
        "unknown key; expected one of: scenario, time, orbit"),
    Bad("unknown nested key (unit in the name)", orbit(altitude_m=500e3), "orbit.altitude_m",
        "expected one of: altitude_km"),
    Bad("unknown key in a check", put("checks.0.treshold", 1.0), "checks[0].treshold",
        "unknown key"),
    Bad("unknown key in a window", put("checks.0.window", {"start_s": 1.0}),
        "checks[0].window.start_s", "expected one of: from_s, to_s, mode"),
    # wrong types
    Bad("string for a number", put("time.duration_s", "3 h"), "time.duration_s",
        "expected a number, got str '3 h'"),
    Bad("number for a bool", put("environment.j2", 1), "environment.j2",
        "expected true or false, got 1"),
    Bad("bool for a number", put("orbit.altitude_km", True), "orbit.altitude_km",
        "expected a number, got bool"),
    Bad("array of wrong length", put("attitude.rate_body_deg_s", [3.0, 2.5]),
        "attitude.rate_body_deg_s", "expected an array of 3 values, got 2"),
    Bad("string inside an array", put("attitude.euler321_deg", [10.0, "x", 30.0]),
        "attitude.euler321_deg[1]", "expected a number"),
    Bad("scalar for an array", put("attitude.euler321_deg", 10.0), "attitude.euler321_deg",
        "expected an array"),
    Bad("float for an integer", put("scenario.seed", 1.5), "scenario.seed",
        "expected an integer"),
    Bad("scalar for a table", put("orbit", 500.0), "orbit", "expected a table"),
    Bad("table for an array of tables", put("checks", {"metric": "max_rate_norm"}), "checks",
        "expected an array of tables"),
    Bad("unquoted TOML date-time", put("time.epoch_utc", tomllib.loads(
        "t = 2026-03-20T12:00:00Z")["t"]), "time.epoch_utc", "quote the date-time"),
    Bad("choice not in the list", put("attitude.reference", "ned"), "attitude.reference",
        "expected one of lvlh, eci"),
    # missing required keys
    Bad("missing scenario.name", drop("scenario.name"), "scenario.name",
        "missing required key (a string)"),
    Bad("missing time.epoch_utc", drop("time.epoch_utc"), "time.epoch_utc",
        "missing required key"),
    Bad("missing orbit section", drop("orbit"), "orbit", "missing required key (a table)"),
    Bad("orbit with no size", orbit(inclination_deg=51.6), "orbit",
        "altitude_km, semi_major_axis_km or r_eci_km + v_eci_km_s"),
    Bad("missing checks", drop("checks"), "checks", "missing required key (an array of tables)"),
    Bad("empty checks", put("checks", []), "checks", "expected at least one [[checks]] table"),
    Bad("check without metric", drop("checks.1.metric"), "checks[1].metric",
        "missing required key"),
    # out of range
    Bad("negative duration", put("time.duration_s", -10.0), "time.duration_s",
        "expected 0 < x <= 2.592e+06"),
    Bad("eccentricity 1.0", put("orbit.eccentricity", 1.0), "orbit.eccentricity",
        "expected 0 <= x < 1"),
    Bad("eccentricity 1.5", put("orbit.eccentricity", 1.5), "orbit.eccentricity",
        "expected 0 <= x < 1"),
    Bad("inclination 200 deg", put("orbit.inclination_deg", 200.0), "orbit.inclination_deg",
        "expected 0 <= x <= 180"),
    Bad("physics step 0", put("time.physics_step_s", 0.0), "time.physics_step_s",
        "expected 0 < x <= 10"),
    Bad("altitude 50 km", put("orbit.altitude_km", 50.0), "orbit.altitude_km",
        "expected 100 <= x <= 100000"),
    Bad("perigee below 100 km", put("orbit.eccentricity", 0.06), "orbit.eccentricity",
        "expected a perigee altitude a(1 - e) - R_E >= 100 km, got 87.3 km"),
    Bad("nan threshold", put("checks.0.threshold", math.nan), "checks[0].threshold",
        "expected a finite number"),
    Bad("infinite altitude", put("orbit.altitude_km", math.inf), "orbit.altitude_km",
        "expected a finite number"),
    Bad("integer too large for a float", put("checks.0.threshold", 10**400),
        "checks[0].threshold", "expected a finite number"),
    Bad("overflow in the unit conversion", orbit(r_eci_km=[1e308, 0.0, 0.0],
                                                 v_eci_km_s=[0.0, 7.6, 0.0]),
        "orbit.r_eci_km[0]", "overflows in SI units"),
    Bad("indefinite inertia", put("spacecraft.inertia_kgm2", [3.78, -1.0, 1.21]),
        "spacecraft.inertia_kgm2", "expected a positive-definite inertia"),
    Bad("inertia violates the triangle inequality", put("spacecraft.inertia_kgm2",
                                                        [1.0, 1.0, 5.0]),
        "spacecraft.inertia_kgm2", "triangle inequality I1 + I2 >= I3"),
    Bad("inertia of 4 values", put("spacecraft.inertia_kgm2", [1.0, 1.0, 1.0, 0.0]),
        "spacecraft.inertia_kgm2", "expected [Ixx, Iyy, Izz] or [Ixx, Iyy, Izz, Ixy, Ixz, Iyz]"),
    Bad("indefinite full inertia", put("spacecraft.inertia_kgm2",
                                       [1.0, 1.0, 1.0, 2.0, 0.0, 0.0]),
        "spacecraft.inertia_kgm2", "positive-definite"),
    Bad("mass below the rotors", put("spacecraft.mass_kg", 0.5), "spacecraft.mass_kg",
        "expected 1 <= x <= 1000"),
    Bad("negative seed", put("scenario.seed", -1), "scenario.seed", "expected 0 <= x"),
    # task periods must be whole multiples of the physics step
    Bad("fsw period 0.25 s with a 0.1 s step", put("rates.fsw_period_s", 0.25),
        "rates.fsw_period_s", "expected a whole multiple of time.physics_step_s = 0.1 s"),
    Bad("duration 10.05 s", put("time.duration_s", 10.05), "time.duration_s",
        "expected a whole multiple of time.physics_step_s = 0.1 s"),
    Bad("telemetry period below the step", put("rates.telemetry_period_s", 0.05),
        "rates.telemetry_period_s", "whole multiple"),
    Bad("step below 1 us", put("time.physics_step_s", 5e-324), "time.physics_step_s",
        "expected >= 1e-06 s"),
    # epochs
    Bad("epoch not ISO 8601", put("time.epoch_utc", "20 March 2026"), "time.epoch_utc",
        "expected ISO 8601 UTC"),
    Bad("epoch month 13", put("time.epoch_utc", "2026-13-01T00:00:00Z"), "time.epoch_utc",
        "expected ISO 8601 UTC"),
    Bad("epoch in another time zone", put("time.epoch_utc", "2026-03-20T12:00:00+02:00"),
        "time.epoch_utc", "UTC only"),
    Bad("leap second on a day without one", put("time.epoch_utc", "2026-03-20T23:59:60Z"),
        "time.epoch_utc", "expected ISO 8601 UTC"),
    Bad("epoch before 2000", put("time.epoch_utc", "1999-12-31T23:59:59Z"), "time.epoch_utc",
        "expected an epoch in 2000..2035"),
    Bad("epoch after 2035", put("time.epoch_utc", "2036-01-01T00:00:00Z"), "time.epoch_utc",
        "expected an epoch in 2000..2035"),
    Bad("epoch year 0", put("time.epoch_utc", "0000-01-01"), "time.epoch_utc",
        "expected an epoch in 2000..2035"),
    # orbit alternatives
    Bad("both elements and r/v", orbit(altitude_km=500.0, **RV_500KM), "orbit",
        "not both"),
    Bad("altitude and semi-major axis", orbit(altitude_km=500.0, semi_major_axis_km=6878.0),
        "orbit", "not both"),
    Bad("r without v", orbit(r_eci_km=[6878.0, 0.0, 0.0]), "orbit.v_eci_km_s",
        "r_eci_km and v_eci_km_s go together"),
    Bad("v without r", orbit(v_eci_km_s=[0.0, 7.6, 0.0]), "orbit.r_eci_km", "go together"),
    Bad("r/v with an element that would be ignored", orbit(inclination_deg=51.6, **RV_500KM),
        "orbit.inclination_deg", "expected no orbital elements with r_eci_km + v_eci_km_s"),
    Bad("unbound orbit from r/v", orbit(r_eci_km=[6878.0, 0.0, 0.0],
                                        v_eci_km_s=[0.0, 11.0, 0.0]),
        "orbit.v_eci_km_s", "expected a bound (elliptical) orbit"),
    Bad("r inside the Earth", orbit(r_eci_km=[6000.0, 0.0, 0.0], v_eci_km_s=[0.0, 7.6, 0.0]),
        "orbit.r_eci_km", "expected 6478 km <= |r|"),
    Bad("r/v that dives into the atmosphere", orbit(r_eci_km=[6878.0, 0.0, 0.0],
                                                    v_eci_km_s=[1.0, 0.0, 0.0]),
        "orbit.v_eci_km_s", "expected a perigee altitude >= 100 km, got -6378.1 km"),
    # events
    Bad("event after the end", put("events", [EVENT | {"t_s": 20000.0}]), "events[0].t_s",
        "expected <= time.duration_s (10800 s)"),
    Bad("event set with an unknown target", put("events", [EVENT | {"target": "orbit.j2"}]),
        "events[0].target", "expected one of environment.aero, environment.gravity"),
    Bad("event set with a non-bool value", put("events", [EVENT | {"value": 0}]),
        "events[0].value", "expected true or false"),
    Bad("mode event with a value", put("events", [{"t_s": 1.0, "action": "mode",
                                                   "target": "DETUMBLE", "value": 1}]),
        "events[0].value", "expected no value for a mode event"),
    Bad("unknown event action", put("events", [EVENT | {"action": "explode"}]),
        "events[0].action", "expected one of mode, set, fault, target"),
    Bad("dispersion drawing a scalar for a vector key", put("dispersions", [
        {"key": "sensors.magnetometer.bias_nT", "distribution": "normal", "sigma": 200.0}]),
        "dispersions[0]", "a draw gives an invalid sensors.magnetometer.bias_nT: expected an "
        "array"),
    Bad("unknown pointing target", put("events", [{"t_s": 1.0, "action": "target",
                                                   "target": "moon"}]),
        "events[0].target", "expected one of lvlh, inertial, sun, cubesat"),
    Bad("inertial target without an attitude", put("events", [
        {"t_s": 1.0, "action": "target", "target": "inertial"}]),
        "events[0].value", "an inertial target needs q_eci_body or euler321_deg"),
    Bad("unknown key of a target", put("events", [
        {"t_s": 1.0, "action": "target", "target": "lvlh", "value": {"yaw_deg": 3.0}}]),
        "events[0].value.yaw_deg", "unknown for a lvlh target; expected euler321_deg"),
    Bad("sun target on the imagers", put("events", [
        {"t_s": 1.0, "action": "target", "target": "sun",
         "value": {"axis_body": [0.0, 0.0, 1.0]}}]),
        "events[0].value.axis_body", "the imager boresight (+z) must not be pointed at"),
    Bad("cubesat target without a CubeSat", put("events", [
        {"t_s": 1.0, "action": "target", "target": "cubesat"}]),
        "events[0].target", "expected cubesat.enabled = true"),
    # checks
    Bad("unknown metric", put("checks.0.metric", "pointing_error"), "checks[0].metric",
        "unknown metric; expected one of: "),
    Bad("unit of the wrong dimension", put("checks.0", {
        "requirement": "ADC-1", "metric": "max_rate_norm", "comparator": "<=",
        "threshold": 0.1, "unit": "deg"}), "checks[0].unit",
        "expected a unit of angular_rate: rad/s, deg/s"),
    Bad("unknown unit", put("checks.1.unit", "furlong"), "checks[1].unit",
        "expected a unit of angular_momentum: N m s, mN m s"),
    Bad("unknown comparator", put("checks.0.comparator", "=="), "checks[0].comparator",
        "expected one of <, <=, >, >="),
    Bad("window from_s >= to_s", put("checks.0.window", {"from_s": 600.0, "to_s": 600.0}),
        "checks[0].window.to_s", "expected 0 <= from_s < to_s <= time.duration_s"),
    Bad("window starting after the end", put("checks.0.window", {"from_s": 20000.0}),
        "checks[0].window.from_s", "expected 0 <= from_s < to_s"),
    Bad("window ending after the end", put("checks.0.window", {"to_s": 20000.0}),
        "checks[0].window.to_s", "to_s <= time.duration_s (10800 s)"),
    # flight software
    Bad("fsw.entry not importable", put("fsw.entry", "no_such_package.fsw:Controller"),
        "fsw.entry", "expected package.module:Class of an importable flight software "
                     "(No module named 'no_such_package')"),
    Bad("fsw.entry without a class", put("fsw.entry", "bench.fsw.null"), "fsw.entry",
        "is not of the form package.module:Class"),
    Bad("fsw.entry class missing", put("fsw.entry", "bench.fsw.null:Nope"), "fsw.entry",
        "has no attribute 'Nope'"),
    Bad("fsw.entry not a flight software", put("fsw.entry", "bench.fsw.interface:Commands"),
        "fsw.entry", "not a class with a step(measurements) method"),
    Bad("fsw.entry relative import", put("fsw.entry", ".null:NullFlightSoftware"), "fsw.entry",
        "importable flight software"),
    Bad("fsw.config for a FSW without Config", put("fsw.config", {"gain": 1.0}), "fsw.config",
        "expected no table: bench.fsw.null:NullFlightSoftware has no Config"),
    # malformed files
    Bad("malformed TOML (unclosed bracket)", GG_TEXT.replace("[orbit]", "[orbit"), "",
        "malformed TOML"),
    Bad("duplicate table", GG_TEXT + "\n[orbit]\naltitude_km = 600.0\n", "", "malformed TOML"),
    Bad("non-UTF-8 file", GG_TEXT.encode("utf-8").replace(b"Passive", b"Passiv\xe9"), "",
        "expected a UTF-8 TOML file"),
    Bad("arrays nested too deeply", "x = " + "[" * 5000 + "]" * 5000, "",
        "malformed TOML: arrays or inline tables nested too deeply"),
    Bad("integer of 5000 digits", GG_TEXT.replace("seed = 1", "seed = " + "9" * 5000), "",
        "malformed TOML: Exceeds the limit"),
    Bad("empty file", "", "scenario", "missing required key"),
    Bad("empty key name", put("", 1), '""', "unknown key"),
    Bad("key name with a newline", put("time.a\nb", 1), 'time."a\\nb"', "unknown key"),
]


def test_the_table_covers_many_distinct_cases():
    assert len(BAD) >= 30 and len({b.id for b in BAD}) == len(BAD)


@pytest.mark.parametrize("case", BAD, ids=[b.id for b in BAD])
def test_bad_file_gives_one_clear_error(case: Bad, tmp_path: Path):
    path = tmp_path / "bad_v1.toml"
    if isinstance(case.mutate, bytes):
        path.write_bytes(case.mutate)
    elif isinstance(case.mutate, str):
        path.write_text(case.mutate, encoding="utf-8")
    else:
        doc = _base()
        case.mutate(doc)
        _write(path, doc)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    err = info.value
    assert str(err).startswith(f"{path}: "), str(err)
    assert err.file == str(path)
    assert err.key == case.key, str(err)
    assert case.expect in err.message, str(err)
    if case.key:
        assert str(err) == f"{path}: {case.key}: {err.message}"
    assert "\n" not in str(err)


@pytest.mark.parametrize("kind", ["directory", "missing file"])
def test_unreadable_file(kind: str, tmp_path: Path):
    path = tmp_path / "scenarios" if kind == "directory" else tmp_path / "nope_v1.toml"
    if kind == "directory":
        path.mkdir()
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert str(info.value).startswith(f"{path}: cannot read the file (")
    assert info.value.key == ""


def test_mass_below_the_rotors_is_refused_at_build_too():
    """The schema's 1 kg floor is above the rotors' 0.9 kg; the build keeps its own check."""
    import numpy as np

    from bench.sim.build import set_mass_properties
    from bench.sim.plant import load_spec

    with pytest.raises(ScenarioError) as info:
        set_mass_properties(load_spec(), np.diag([3.78, 3.80, 1.21]), 0.5, np.zeros(3), "x.toml")
    assert info.value.key == "spacecraft.mass_kg"
    assert "expected more than the rotors' 0.9 kg" in info.value.message


# ---- good paths ---------------------------------------------------------------------------

@pytest.mark.parametrize("path", sorted((REPO / "scenarios").glob("*.toml")),
                         ids=lambda p: p.name)
def test_shipped_scenarios_load(path: Path):
    s = load_scenario(path)
    assert re.fullmatch(r"[a-z0-9_]+_v\d+", s.scenario.name), s.scenario.name
    assert s.scenario.name == path.stem  # file name = versioned scenario id
    assert s.checks


def test_units_are_converted_once():
    s = load_scenario(GG)
    assert s.orbit.altitude_m == 500e3
    assert s.orbit.inclination_rad == pytest.approx(51.6 * math.pi / 180, rel=1e-15)
    assert s.attitude.rate_body_radps == pytest.approx(
        (3.0 * DEG, 2.5 * DEG, -2.9 * DEG), rel=1e-15)
    assert s.attitude.euler321_rad == pytest.approx((10 * DEG, -20 * DEG, 30 * DEG), rel=1e-15)
    assert s.spacecraft.inertia_kgm2 == (3.78, 3.80, 1.21)  # default, already SI
    assert s.checks[0].threshold == 1.0e-5 and s.checks[0].unit == "N m s"  # in its unit


def test_r_v_orbit_in_km_becomes_metres(tmp_path: Path):
    doc = _base()
    doc["orbit"] = RV_500KM
    s = load_scenario(_write(tmp_path / "rv_v1.toml", doc))
    assert s.orbit.r_eci_m == (6878137.0, 0.0, 0.0)
    assert s.orbit.v_eci_mps == pytest.approx((0.0, 4730.0, 5980.0), rel=1e-15)
    assert s.orbit.altitude_m is None


def test_overrides_apply_in_file_units():
    s = load_scenario(GG, ["orbit.altitude_km=600", "attitude.rate_body_deg_s=[1,2,3]",
                           "scenario.description=quick look", "environment.j2=false",
                           'fsw.entry="bench.fsw.null:NullFlightSoftware"'])
    assert s.orbit.altitude_m == 600e3
    assert s.attitude.rate_body_radps == pytest.approx((1 * DEG, 2 * DEG, 3 * DEG), rel=1e-15)
    assert s.scenario.description == "quick look"  # a bare word is a string
    assert s.environment.j2 is False


def test_override_can_add_a_table_and_an_optional_key():
    s = load_scenario(GG, ["cubesat.enabled=true", "checks=[{requirement='X', "
                           "metric='max_rate_norm', comparator='<', threshold=10, "
                           "unit='deg/s'}]"])
    assert s.cubesat.enabled and [c.metric for c in s.checks] == ["max_rate_norm"]


@pytest.mark.parametrize("override, key, expect", [
    ("orbit.altitude_m=600", "orbit.altitude_m", "expected a key path of the scenario for "
                                                 "--set, one of: orbit.altitude_km"),
    ("orbits.altitude_km=600", "orbits.altitude_km", "for --set, one of: scenario, time"),
    ("time.duration_s.max=1", "time.duration_s.max", "time.duration_s is not a table"),
    ("checks.0.threshold=1", "checks.0.threshold", "checks is not a table"),
    ("fsw.config=1", "fsw.config", "expected a table"),
    ("orbit.altitude_km=high", "orbit.altitude_km", "expected a number, got str 'high'"),
    ("orbit.altitude_km=50", "orbit.altitude_km", "expected 100 <= x"),
    ("orbit.altitude_km", "--set", "expected --set key.path=value, got 'orbit.altitude_km'"),
    ("=600", "--set", "expected a dotted key path"),
    ("orbit..altitude_km=600", "--set", "expected a dotted key path, e.g. orbit.altitude_km, "
                                        "got 'orbit..altitude_km'"),
    ("time.duration=600", "time.duration", "for --set, one of: time.epoch_utc"),
    ("fsw.config.gain=2", "fsw.config", "has no Config"),
])
def test_bad_override_names_its_key_path(override: str, key: str, expect: str):
    with pytest.raises(ScenarioError) as info:
        load_scenario(GG, [override])
    assert info.value.key == key, str(info.value)
    assert expect in info.value.message, str(info.value)
    assert str(info.value).startswith(f"{GG}: ")


def test_duration_override_shortens_the_run():
    s = load_scenario(GG, duration_s=600)
    assert s.time.duration_s == 600.0
    assert load_scenario(GG).time.duration_s == 10800.0  # the file is unchanged


@pytest.mark.parametrize("duration", [0.0, -5.0, math.nan, math.inf, 0.05, 10**9, "600"])
def test_bad_duration_override(duration):
    with pytest.raises(ScenarioError) as info:
        load_scenario(GG, duration_s=duration)
    assert info.value.key == "--duration"
    assert info.value.message.startswith("expected ")


def test_describe_gives_defaults_in_file_units():
    rows = {path: default for path, _, default, _ in describe(Scenario)}
    assert rows["time.physics_step_s"] == "0.1; 0 < x <= 10"
    assert rows["orbit.inclination_deg"] == "0; 0 <= x <= 180"  # not 0 rad
    assert rows["cubesat.offset_lvlh_m"] == "[-100, 0, 0]; -100000 <= x <= 100000"
    assert rows["attitude.reference"] == '"lvlh"; lvlh | eci'
    assert rows["checks[].comparator"] == "required; < | <= | > | >="
    assert rows["orbit.altitude_km"].startswith("(not set); 100 <= x")


# ---- the documentation's examples run -----------------------------------------------------

def _doc_blocks() -> list[str]:
    return re.findall(r"```toml\n(.*?)```", DOC.read_text(encoding="utf-8"), flags=re.S)


def test_doc_documents_every_key_metric_and_unit():
    text = DOC.read_text(encoding="utf-8")
    for path, *_ in describe(Scenario):
        assert f"`{path}`" in text, path
    for name in METRICS:
        assert f"`{name}`" in text, name


def _without_descriptions(s: Scenario) -> Scenario:
    return replace(s, scenario=replace(s.scenario, description=""),
                   checks=[replace(c, description="") for c in s.checks])


def test_doc_complete_example_is_the_shipped_scenario(tmp_path: Path):
    """Same scenario as the file; free-text descriptions may be worded differently."""
    path = tmp_path / "gg_tumble_v1.toml"
    path.write_text(_doc_blocks()[0], encoding="utf-8")
    assert _without_descriptions(load_scenario(path)) == _without_descriptions(load_scenario(GG))


def test_doc_fragment_loads_into_the_base(tmp_path: Path):
    fragment = tomllib.loads(_doc_blocks()[1])
    doc = _base()
    doc["orbit"] = fragment["orbit"]
    doc["events"] = fragment["events"]
    doc["checks"] += fragment["checks"]
    s = load_scenario(_write(tmp_path / "frag_v1.toml", doc))
    assert s.orbit.r_eci_m is not None and s.events and s.checks[-1].window.mode


# ---- fuzzing: only ScenarioError, or a scenario -------------------------------------------

FUZZ = settings(max_examples=250, deadline=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture,
                                       HealthCheck.too_slow])


def _load_or_scenario_error(path: Path, overrides=()) -> ScenarioError | None:
    try:
        load_scenario(path, list(overrides))
    except ScenarioError as err:
        assert str(err).startswith(f"{path}: ")
        assert "\n" not in str(err)
        return err
    return None


@FUZZ
@given(data=st.one_of(st.binary(max_size=300), st.text(max_size=300).map(str.encode)))
def test_fuzz_arbitrary_bytes(data: bytes, tmp_path: Path):
    path = tmp_path / "fuzz_v1.toml"
    path.write_bytes(data)
    _load_or_scenario_error(path)


@FUZZ
@given(cuts=st.lists(st.tuples(st.integers(0, len(GG_TEXT)), st.integers(0, 8),
                               st.text(alphabet="[]{}=\"'.,#\n 0123456789eE+-_abcxyz",
                                       max_size=6)), min_size=1, max_size=4))
def test_fuzz_edits_of_the_file_text(cuts, tmp_path: Path):
    """Delete/insert a few characters of the real file: mostly near-valid TOML."""
    text = GG_TEXT
    for at, n, insert in cuts:
        at = min(at, len(text))
        text = text[:at] + insert + text[at + n:]
    path = tmp_path / "fuzz_v1.toml"
    path.write_text(text, encoding="utf-8")
    _load_or_scenario_error(path)


def _paths(node, prefix=()) -> list[tuple]:
    """Every key path of a TOML document (list items by index)."""
    out = []
    items = node.items() if isinstance(node, dict) else enumerate(node)
    for k, v in items:
        out.append(prefix + (k,))
        if isinstance(v, (dict, list)):
            out.extend(_paths(v, prefix + (k,)))
    return out


BASE_PATHS = _paths(BASE) + [("rates", "environment_period_s"), ("spacecraft", "mass_kg"),
                             ("spacecraft", "inertia_kgm2"), ("events",), ("cubesat",),
                             ("orbit", "r_eci_km"), ("orbit", "eccentricity")]


def _get(doc, path):
    for k in path:
        doc = doc[k]
    return doc


TABLE_PATHS = [()] + [p for p in _paths(BASE) if isinstance(_get(BASE, p), dict)]

scalars = st.one_of(st.integers(min_value=-(10**20), max_value=10**20),
                    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=12),
                    st.booleans(), st.sampled_from([0, 1, -1, 0.1, 500.0, 1e-300, 1e308]),
                    st.sampled_from(sorted(METRICS) + ["deg", "N m s", "<=", "lvlh", "set",
                                                       "mode", "environment.j2",
                                                       "bench.fsw.null:NullFlightSoftware",
                                                       "2026-03-20T12:00:00Z"]))
toml_values = st.recursive(
    scalars, lambda children: st.one_of(
        st.lists(children, max_size=4),
        st.dictionaries(st.text(max_size=8), children, max_size=4)),
    max_leaves=12)


edit = st.one_of(
    st.tuples(st.just("replace"), st.sampled_from(BASE_PATHS), toml_values),
    st.tuples(st.just("insert"), st.sampled_from(TABLE_PATHS),
              st.tuples(st.one_of(st.text(max_size=10), st.sampled_from(
                  ["altitude_km", "r_eci_km", "v_eci_km_s", "window", "config", "to_s",
                   "semi_major_axis_km", "events", "value"])), toml_values)),
    st.tuples(st.just("delete"), st.sampled_from(BASE_PATHS), st.none()),
)


def _has(container, k) -> bool:
    if isinstance(container, dict):
        return k in container
    return isinstance(container, list) and isinstance(k, int) and k < len(container)


@FUZZ
@given(edits=st.lists(edit, min_size=1, max_size=3))
def test_fuzz_structured_edits(edits, tmp_path: Path):
    doc = _base()
    for op, path, arg in edits:
        try:
            target = _get(doc, path[:-1]) if op != "insert" else _get(doc, path)
        except (KeyError, IndexError, TypeError):
            continue  # an earlier edit removed or replaced the parent
        if op == "replace" and _has(target, path[-1]):
            target[path[-1]] = arg
        elif op == "insert" and isinstance(target, dict):
            target[arg[0]] = arg[1]
        elif op == "delete" and _has(target, path[-1]):
            del target[path[-1]]
    path = tmp_path / "fuzz_v1.toml"
    _write(path, doc)
    err = _load_or_scenario_error(path)
    if err is not None:
        assert err.key, str(err)  # valid TOML: every error names a key


@FUZZ
@given(sets=st.lists(st.one_of(
    st.text(max_size=30),
    st.builds(lambda p, v: f"{'.'.join(map(str, p))}={v}", st.sampled_from(BASE_PATHS),
              st.one_of(st.text(max_size=10), toml_values.map(
                  lambda v: tomli_w.dumps({"v": v})[4:] if not isinstance(v, dict)
                  else "{}")))), max_size=3))
def test_fuzz_overrides(sets):
    err = _load_or_scenario_error(GG, sets)
    if err is not None:
        assert err.key, str(err)


# ---- the CLI: exit code 2, one line, nothing written --------------------------------------

@pytest.mark.parametrize("args", [
    ["--out", "{out}"],
    [],  # default output root logs/ under the working directory
    ["--out", "{out}", "--set", "orbit.altitude_m=600"],
    ["--out", "{out}", "--duration", "0.05"],
])
def test_cli_bad_scenario_exits_2_with_one_line(args, tmp_path: Path, monkeypatch, capsys):
    from bench.cli import main

    monkeypatch.chdir(tmp_path)
    bad = tmp_path / "bad_v1.toml"
    doc = _base()
    if "--set" not in args and "--duration" not in args:
        doc["orbit"]["eccentricity"] = 1.5
    _write(bad, doc)
    out = tmp_path / "logs"
    before = sorted(tmp_path.rglob("*"))
    code = main(["run", str(bad), *[a.format(out=out) for a in args], "--quiet"])
    captured = capsys.readouterr()
    assert code == 2
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert str(bad) in lines[0]
    key = {"--set": "orbit.altitude_m", "--duration": "--duration"}.get(
        next((a for a in args if a in ("--set", "--duration")), ""), "orbit.eccentricity")
    assert f"{bad}: {key}: expected" in lines[0]
    assert sorted(tmp_path.rglob("*")) == before  # no run directory, no log root
    assert not out.exists()
