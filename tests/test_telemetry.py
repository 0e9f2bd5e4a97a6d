"""Telemetry: schema compilation, MCAP round trip, Rerun conversion, CSV export, crash safety.

The external authority here is the tooling itself: the installed ``rerun`` CLI (``rerun mcap
convert``, ``rerun rrd verify``) and mcap's own stream reader must decode what the bench
writes, with no bench code in the loop.
"""

from __future__ import annotations

import csv
import doctest
import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import rerun as rr
from mcap.exceptions import EndOfFile
from mcap.records import Message
from mcap.stream_reader import StreamReader

from bench.telemetry import schema
from bench.telemetry.mcap_log import EVENTS_TOPIC, TF_TOPIC, McapLog
from bench.telemetry.reader import Telemetry, csv_name, export_csv, read_mcap
from bench.telemetry.rerun_view import build_recording, quat_wxyz_to_xyzw
from bench.telemetry.schema import (
    Channel,
    Field,
    Kind,
    build_messages,
    describe_markdown,
    fill,
)

RERUN = Path(sys.executable).with_name("rerun")
T0_UNIX_NS = 1_767_225_600_000_000_000  # 2026-01-01T00:00:00Z
STEP_NS = 1_000_000_000  # 1 Hz
N_STEPS = 240
V, Q = Kind.VEC3, Kind.QUAT

CHANNELS = (
    Channel(
        "/truth/state",
        "TruthState",
        (
            Field("r_eci_m", V, "m", "ECI", "position of the spacecraft centre of mass"),
            Field("v_eci_mps", V, "m/s", "ECI", "velocity"),
            Field("q_eci_body", Q, "", "body→ECI", "attitude (MuJoCo xquat)"),
            Field("w_body_radps", V, "rad/s", "body", "body rate relative to ECI"),
            Field("wheel_speed_radps", V, "rad/s", "wheel axes", "wheel speeds relative to bus"),
            Field("h_total_eci_Nms", V, "N m s", "ECI", "total angular momentum"),
        ),
        "Truth state of the spacecraft.",
    ),
    Channel(
        "/truth/environment",
        "TruthEnvironment",
        (
            Field("b_eci_T", V, "T", "ECI", "geomagnetic field at the spacecraft"),
            Field("sun_eci_unit", V, "1", "ECI", "unit vector to the sun"),
        ),
    ),
    Channel("/truth/cubesat", "TruthCubesat", (Field("r_eci_m", V, "m", "ECI", "position"),)),
    Channel(
        "/errors",
        "Errors",
        (
            Field("attitude_error_321_rad", V, "rad", "3-2-1", "control error"),
            Field("estimation_error_321_rad", V, "rad", "3-2-1", "determination error"),
        ),
    ),
    Channel(
        "/fsw/command",
        "FswCommand",
        (Field("dipole_body_Am2", V, "A m^2", "body", "torque rod dipole command"),),
    ),
    Channel(
        "/fsw/status",
        "FswStatus",
        (
            Field("mode", Kind.STRING, "", "", "FSW mode"),
            Field("cycle", Kind.INT, "1", "", "FSW cycle counter"),
            Field("st_valid", Kind.BOOL, "", "", "star tracker solution valid"),
            Field("p_att_trace_rad2", Kind.DOUBLE, "rad^2", "body", "attitude covariance trace"),
        ),
    ),
)
METADATA = {"scenario": "telemetry_test_v1", "seed": "7", "bench_version": "0.1.0"}
MJCF = b'<mujoco model="prox1"><option integrator="RK4"/></mujoco>'


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def _samples(n: int = N_STEPS, seed: int = 7) -> list[tuple[int, dict[str, dict]]]:
    """Deterministic values with all mantissa bits used (exact round trip is a real test)."""
    rng = np.random.default_rng(seed)
    out = []
    mu, r0 = 3.986004418e14, 6_878_137.0
    n_orbit = math.sqrt(mu / r0**3)
    for i in range(n):
        t = T0_UNIX_NS + i * STEP_NS
        th = n_orbit * i
        r = r0 * np.array([math.cos(th), 0.6 * math.sin(th), 0.8 * math.sin(th)])
        v = r0 * n_orbit * np.array([-math.sin(th), 0.6 * math.cos(th), 0.8 * math.cos(th)])
        q = _unit(rng.standard_normal(4))
        w = rng.standard_normal(3) * 0.01
        if i == 3:
            w[2] = -0.0  # the sign of zero survives too
        values = {
            "/truth/state": {
                "r_eci_m": r + rng.standard_normal(3),
                "v_eci_mps": v,
                "q_eci_body": q,
                "w_body_radps": w,
                "wheel_speed_radps": rng.standard_normal(3) * 300.0,
                "h_total_eci_Nms": rng.standard_normal(3) * 0.01,
            },
            "/truth/environment": {
                "b_eci_T": rng.standard_normal(3) * 3e-5,
                "sun_eci_unit": _unit(rng.standard_normal(3)),
            },
            "/truth/cubesat": {"r_eci_m": r + 100.0 * _unit(rng.standard_normal(3))},
            "/errors": {
                "attitude_error_321_rad": rng.standard_normal(3) * 0.02,
                "estimation_error_321_rad": rng.standard_normal(3) * 0.002,
            },
            "/fsw/command": {"dipole_body_Am2": rng.uniform(-10.0, 10.0, 3)},
            "/fsw/status": {
                "mode": "DETUMBLE" if i < n // 2 else "FINE_POINT",
                "cycle": i,
                "st_valid": i % 3 != 0,
                "p_att_trace_rad2": float(rng.uniform(0.0, 1e-3)),
            },
        }
        out.append((t, values))
    return out


def _write_all(log: McapLog, samples: list[tuple[int, dict[str, dict]]]) -> None:
    for i, (t, values) in enumerate(samples):
        for topic, v in values.items():
            log.write(topic, t, v)
        state = values["/truth/state"]
        log.write_transform(t, "eci", "body", state["r_eci_m"], state["q_eci_body"])
        if i % 60 == 0:
            log.write_event(t, "INFO" if i == 0 else "WARNING", "fsw", f"cycle {i}")


@pytest.fixture(scope="module")
def samples() -> list[tuple[int, dict[str, dict]]]:
    return _samples()


@pytest.fixture(scope="module")
def mcap_path(tmp_path_factory: pytest.TempPathFactory, samples) -> Path:
    path = tmp_path_factory.mktemp("telemetry") / "run.mcap"
    with McapLog(path, CHANNELS, METADATA, {"prox1.xml": MJCF}, chunk_size=16 * 1024) as log:
        _write_all(log, samples)
    return path


@pytest.fixture(scope="module")
def telemetry(mcap_path: Path) -> Telemetry:
    return read_mcap(mcap_path)


# --- (a) schema, fill, round trip ------------------------------------------------------------


def test_schema_doctests() -> None:
    result = doctest.testmod(schema, raise_on_error=False)
    assert result.attempted > 0 and result.failed == 0


def test_build_messages_twice_and_with_other_channels() -> None:
    first = build_messages(CHANNELS)
    again = build_messages(list(CHANNELS))
    assert first["/truth/state"] is again["/truth/state"]  # cached by content
    other = build_messages([Channel("/truth/state", "TruthState", (Field("x_m", Kind.DOUBLE),))])
    assert [f.name for f in other["/truth/state"].DESCRIPTOR.fields] == ["timestamp", "x_m"]
    names = [f.name for f in first["/truth/state"].DESCRIPTOR.fields]
    assert names[0] == "timestamp" and names[1:] == [f.name for f in CHANNELS[0].fields]
    quat = first["/truth/state"].DESCRIPTOR.fields_by_name["q_eci_body"].message_type
    assert quat.full_name == "bench.Quaternion"
    assert [f.name for f in quat.fields] == ["x", "y", "z", "w"]


def test_fill_sets_timestamp_and_reorders_quaternion() -> None:
    cls = build_messages(CHANNELS)["/truth/state"]
    values = {f.name: np.zeros(3) for f in CHANNELS[0].fields}
    values["q_eci_body"] = np.array([0.5, -0.5, 0.25, 0.75])  # [w, x, y, z]
    msg = fill(cls, T0_UNIX_NS + 123_456_789, values)
    assert (msg.timestamp.seconds, msg.timestamp.nanos) == (T0_UNIX_NS // 10**9, 123_456_789)
    q = msg.q_eci_body
    assert (q.x, q.y, q.z, q.w) == (-0.5, 0.25, 0.75, 0.5)


def test_fill_equals_setting_each_field() -> None:
    """`fill` builds each message in one constructor call; on every declared channel, with
    random values (NaN among them) as arrays, lists and tuples, zero vectors and scalars and a
    zero timestamp (where proto3's field presence could differ), the bytes equal a message
    whose fields were set one by one through the protobuf API."""
    rng = np.random.default_rng(5)
    classes = build_messages(CHANNELS)
    for ch in CHANNELS:
        cls = classes[ch.topic]
        for trial in range(20):
            values, ref = {}, cls()
            zero = trial == 7
            t_s, t_ns = (0, 0) if zero else (1_700_000_000 + trial, 123_456_789)
            ref.timestamp.seconds, ref.timestamp.nanos = t_s, t_ns
            for f in ch.fields:
                if f.kind in (Kind.VEC3, Kind.QUAT):
                    n = 3 if f.kind is Kind.VEC3 else 4
                    a = np.zeros(n) if zero else rng.normal(size=n)
                    a[trial % n] = np.nan if trial % 5 == 0 else a[trial % n]
                    values[f.name] = (a, a.tolist(), tuple(a.tolist()))[trial % 3]
                    sub = getattr(ref, f.name)
                    if f.kind is Kind.VEC3:
                        sub.x, sub.y, sub.z = a.tolist()
                    else:
                        sub.w, sub.x, sub.y, sub.z = a.tolist()
                else:
                    v = {Kind.DOUBLE: float(rng.normal()), Kind.INT: int(rng.integers(-9, 9)),
                         Kind.BOOL: bool(trial % 2), Kind.STRING: f"s{trial}"}[f.kind]
                    v = type(v)() if zero else v
                    values[f.name] = v
                    setattr(ref, f.name, v)
            got = fill(cls, t_s * 10**9 + t_ns, values)
            assert got.SerializeToString() == ref.SerializeToString(), ch.topic


def test_generated_conversion_is_the_plans() -> None:
    """`fields` converts through one generated function per class (`schema._converter`);
    on every channel the bench declares, with arrays, lists, numpy scalars, ints for
    doubles, NaN and -0.0, its keyword arguments equal the field-by-field plan's (the same
    keys in the same order, the same Python types and values)."""
    from bench.telemetry.channels import CHANNELS as BENCH_CHANNELS

    rng = np.random.default_rng(11)
    classes = build_messages(BENCH_CHANNELS)
    for ch in BENCH_CHANNELS:
        cls = classes[ch.topic]
        plan, _ = schema._plan(cls)
        for trial in range(12):
            values = {}
            for f in ch.fields:
                if f.kind in (Kind.VEC3, Kind.QUAT):
                    a = rng.normal(size=3 if f.kind is Kind.VEC3 else 4)
                    a[0] = (np.nan, -0.0, a[0])[trial % 3]
                    values[f.name] = (a, a.tolist())[trial % 2]
                else:
                    values[f.name] = {Kind.DOUBLE: (np.float64(rng.normal()), 3)[trial % 2],
                                      Kind.INT: np.int64(trial), Kind.BOOL: np.bool_(trial % 2),
                                      Kind.STRING: f"s{trial}"}[f.kind]
            want = {name: convert(values[name], name) for name, convert in plan}
            got = schema.fields(cls, values)
            assert list(got) == list(want) and repr(got) == repr(want), ch.topic
            assert [type(v) for v in got.values()] == [type(v) for v in want.values()]


def test_fill_rejects_missing_unknown_and_misshaped_fields() -> None:
    cls = build_messages(CHANNELS)["/fsw/command"]
    with pytest.raises(KeyError, match="missing fields"):
        fill(cls, 0, {})
    with pytest.raises(KeyError, match="unknown fields \\['dipole_Am2'\\]"):
        fill(cls, 0, {"dipole_Am2": np.zeros(3)})
    with pytest.raises(ValueError, match="'dipole_body_Am2': expected 3 components"):
        fill(cls, 0, {"dipole_body_Am2": np.zeros(4)})
    with pytest.raises(ValueError, match="'dipole_body_Am2': expected 3 components"):
        fill(cls, 0, {"dipole_body_Am2": (x for x in range(2))})


@pytest.mark.parametrize(
    "bad, match",
    [
        (Channel("truth", "Truth", ()), "expected '/word/word'"),
        (Channel("/a", "lower", ()), "CamelCase"),
        (Channel("/a", "Vector3", ()), "already used"),
        (Channel("/a", "A", (Field("timestamp", Kind.INT),)), "reserved"),
        (Channel("/a", "A", (Field("x", Kind.INT), Field("x", Kind.INT))), "declared twice"),
        (Channel("/a", "A", (Field("1x", Kind.INT),)), "not an identifier"),
    ],
)
def test_bad_channel_declarations_are_named(bad: Channel, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        build_messages([bad])


def test_round_trip_is_exact(telemetry: Telemetry, samples) -> None:
    assert telemetry.complete
    assert telemetry.metadata == METADATA
    assert telemetry.attachments == {"prox1.xml": MJCF}
    assert telemetry.schema_names["/truth/state"] == "bench.TruthState"
    assert set(telemetry.topics) == {ch.topic for ch in CHANNELS} | {TF_TOPIC, EVENTS_TOPIC}
    times = np.array([t for t, _ in samples], dtype=np.int64)
    for ch in CHANNELS:
        cols = telemetry[ch.topic]
        np.testing.assert_array_equal(cols["t_unix_ns"], times)
        for f in ch.fields:
            written = np.array([v[ch.topic][f.name] for _, v in samples])
            read = telemetry.columns(ch.topic, f.name)
            assert telemetry.fields[ch.topic][f.name][0] is f.kind
            if f.kind is Kind.STRING:
                assert list(read) == list(written)
            else:
                # Exact: same doubles, same sign of zero.
                assert read.dtype == written.dtype or f.kind is Kind.INT
                assert np.array_equal(read, written)
                if f.kind in (Kind.VEC3, Kind.QUAT, Kind.DOUBLE):
                    assert np.array_equal(np.signbit(read), np.signbit(written))
    assert list(telemetry["/truth/state"])[:5] == [
        "t_unix_ns",
        "r_eci_m_x",
        "r_eci_m_y",
        "r_eci_m_z",
        "v_eci_mps_x",
    ]
    q_cols = telemetry.fields["/truth/state"]["q_eci_body"][1]
    assert q_cols == ("q_eci_body_w", "q_eci_body_x", "q_eci_body_y", "q_eci_body_z")


def test_transforms_and_events_round_trip(telemetry: Telemetry, samples) -> None:
    tf = telemetry[TF_TOPIC]
    assert set(tf["parent_frame_id"]) == {"eci"} and set(tf["child_frame_id"]) == {"body"}
    r = np.array([v["/truth/state"]["r_eci_m"] for _, v in samples])
    q = np.array([v["/truth/state"]["q_eci_body"] for _, v in samples])
    assert np.array_equal(telemetry.columns(TF_TOPIC, "translation"), r)
    assert np.array_equal(telemetry.columns(TF_TOPIC, "rotation"), q)  # back to [w, x, y, z]
    ev = telemetry[EVENTS_TOPIC]
    assert list(ev["level"]) == ["INFO", "WARNING", "WARNING", "WARNING"]
    assert list(ev["message"]) == ["cycle 0", "cycle 60", "cycle 120", "cycle 180"]
    assert list(ev["name"]) == ["fsw"] * 4
    assert ev["t_unix_ns"][1] == T0_UNIX_NS + 60 * STEP_NS


def test_writer_rejects_bad_input(tmp_path: Path) -> None:
    with McapLog(tmp_path / "x.mcap", CHANNELS[:1], {}) as log:
        with pytest.raises(KeyError, match="not declared"):
            log.write("/nope", 0, {})
        with pytest.raises(ValueError, match="event level"):
            log.write_event(0, "LOUD", "x", "y")
    with pytest.raises(ValueError, match="closed"):
        log.write_event(0, "INFO", "x", "y")
    log.close()  # idempotent
    with pytest.raises(TypeError, match="str to str"):
        McapLog(tmp_path / "y.mcap", CHANNELS[:1], {"seed": 7})  # type: ignore[dict-item]


def test_write_checks_and_takes_the_values_at_once(tmp_path: Path) -> None:
    """Messages reach the MCAP writer in batches (`QUEUE_MESSAGES`), but `write` checks its
    values when called and keeps them as they were then: an array changed afterwards does
    not change the logged message."""
    ch = CHANNELS[0]
    values = {f.name: (np.array([1.0, 0.0, 0.0, 0.0]) if f.kind is Kind.QUAT else np.ones(3))
              for f in ch.fields}
    path = tmp_path / "q.mcap"
    with McapLog(path, CHANNELS[:1], {}) as log:
        with pytest.raises(ValueError, match="'r_eci_m': expected 3 components"):
            log.write(ch.topic, T0_UNIX_NS, values | {"r_eci_m": np.ones(4)})
        for k in range(3):
            log.write(ch.topic, T0_UNIX_NS + k * STEP_NS, values)
            values["r_eci_m"][:] = k + 2.0  # the caller reuses its array
    r = read_mcap(path).columns(ch.topic, "r_eci_m")
    np.testing.assert_array_equal(r[:, 0], [1.0, 2.0, 3.0])


def test_describe_markdown_lists_every_field() -> None:
    text = describe_markdown(CHANNELS)
    assert text.count("| field | type | frame | unit | doc |") == len(CHANNELS)
    for ch in CHANNELS:
        assert f"### `{ch.topic}` — `bench.{ch.message}`" in text
        for f in ch.fields:
            assert f"| `{f.name}` |" in text
    assert "| `w_body_radps` | Vector3 (x, y, z) | body | rad/s |" in text


# --- (b) stock tooling: rerun mcap convert ---------------------------------------------------


def _chunks_by_entity(rrd: Path) -> dict[str, list]:
    out: dict[str, list] = {}
    for chunk in rr.chunk.RrdReader(rrd).stream():
        out.setdefault(chunk.entity_path, []).append(chunk)
    return out


def _component_rows(chunks: list, component: str) -> list:
    rows = []
    for chunk in chunks:
        batch = chunk.to_record_batch()
        if component in batch.schema.names:
            rows.extend(batch.column(component).to_pylist())
    return rows


def test_rerun_mcap_convert_decodes_every_channel(mcap_path: Path, samples, tmp_path: Path) -> None:
    rrd = tmp_path / "converted.rrd"
    cmd = [
        str(RERUN),
        "mcap",
        "convert",
        "--disable-raw-fallback",
        "--application-id",
        "prox1_bench",
        str(mcap_path),
        "-o",
        str(rrd),
    ]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    # A schema rerun cannot parse aborts the whole conversion with an ERROR line but exit 0.
    assert "ERROR" not in proc.stderr, proc.stderr
    chunks = _chunks_by_entity(rrd)
    for entity, entity_chunks in chunks.items():
        for chunk in entity_chunks:
            names = chunk.to_record_batch().schema.names
            assert "McapMessage:data" not in names, f"{entity} fell back to raw bytes"
    for ch in CHANNELS:
        rows = _component_rows(chunks.get(ch.topic, []), f"bench.{ch.message}:message")
        assert len(rows) == N_STEPS, f"{ch.topic}: {len(rows)} decoded rows"
        first = rows[0][0]  # one message per row
        written = samples[0][1][ch.topic]
        for f in ch.fields:
            got = first[f.name]
            if f.kind is Kind.VEC3:
                assert [got["x"], got["y"], got["z"]] == list(written[f.name]), ch.topic
            elif f.kind is Kind.QUAT:
                w, x, y, z = written[f.name]
                assert [got["w"], got["x"], got["y"], got["z"]] == [w, x, y, z]
            else:
                assert got == written[f.name], (ch.topic, f.name)
    assert len(_component_rows(chunks[TF_TOPIC], "Transform3D:translation")) == N_STEPS
    assert len(_component_rows(chunks[EVENTS_TOPIC], "TextLog:text")) == 4
    assert _component_rows(chunks["/__mcap_metadata"], "bench")  # the metadata record
    assert _component_rows(chunks["/__mcap_attachments"], "data")  # the MJCF attachment


# --- (c) the bench's own Rerun recording -----------------------------------------------------


def test_build_recording_writes_a_verified_rrd(telemetry: Telemetry, samples, tmp_path) -> None:
    rrd = tmp_path / "view" / "run.rrd"
    build_recording(telemetry, rrd)
    assert rrd.stat().st_size > 10_000
    proc = subprocess.run(
        [str(RERUN), "rrd", "verify", str(rrd)], capture_output=True, text=True, timeout=120
    )
    assert proc.returncode == 0, proc.stderr
    reader = rr.chunk.RrdReader(rrd)
    assert len(reader.recordings()) == 1 and len(reader.blueprints()) == 1
    chunks = _chunks_by_entity(rrd)
    for entity in (
        "/orbit/earth",
        "/orbit/trace",
        "/orbit/spacecraft",
        "/spacecraft/body",
        "/spacecraft/body/boresight",
        "/spacecraft/body/sun_exclusion_cone",
        "/spacecraft/b_field",
        "/spacecraft/sun",
        "/spacecraft/cubesat_los",
        "/timeseries/truth/state/w_body_degps",
        "/timeseries/errors/attitude_error_321_deg",
        "/timeseries/errors/estimation_error_321_deg",
        "/timeseries/fsw/command/dipole_body_Am2",
        "/timeseries/truth/state/wheel_speed_degps",
        "/timeseries/truth/state/h_total_eci_Nms",
        "/timeseries/fsw/status/p_att_trace_rad2",
        "/timeseries/derived/sun_boresight_angle_deg",
        "/text/fsw/status/mode",
        "/events",
    ):
        assert entity in chunks, entity
    # The spacecraft view is never translated by the orbit position (float32 positions).
    for entity, entity_chunks in chunks.items():
        if entity.startswith("/spacecraft"):
            assert not _component_rows(entity_chunks, "Transform3D:translation"), entity
    # Quaternions go to Rerun scalar-last; the rates are shown in deg/s.
    q_rr = np.array(
        [row[0] for row in _component_rows(chunks["/spacecraft/body"], "Transform3D:quaternion")]
    )
    q = np.array([v["/truth/state"]["q_eci_body"] for _, v in samples])
    np.testing.assert_allclose(q_rr, quat_wxyz_to_xyzw(q), rtol=0, atol=1e-7)  # float32
    w = np.array(_component_rows(chunks["/timeseries/truth/state/w_body_degps"], "Scalars:scalars"))
    rates = np.array([v["/truth/state"]["w_body_radps"] for _, v in samples])
    np.testing.assert_allclose(w, np.degrees(rates), rtol=1e-15)
    # True sun angle to the +z boresight (ADC-5), against v' = v + 2w(u x v) + 2u x (u x v).
    angle = np.array(
        _component_rows(chunks["/timeseries/derived/sun_boresight_angle_deg"], "Scalars:scalars")
    )[:, 0]
    expected = []
    for _, v in samples:
        w, u = v["/truth/state"]["q_eci_body"][0], v["/truth/state"]["q_eci_body"][1:]
        t = 2.0 * np.cross(u, [0.0, 0.0, 1.0])
        bore_eci = np.array([0.0, 0.0, 1.0]) + w * t + np.cross(u, t)
        expected.append(math.degrees(math.acos(bore_eci @ v["/truth/environment"]["sun_eci_unit"])))
    np.testing.assert_allclose(angle, expected, rtol=0, atol=1e-9)
    blueprint = rr.chunk.RrdReader(rrd).stream(store=reader.blueprints()[0])
    view_names = {
        str(name[0])
        for chunk in blueprint
        for col in chunk.to_record_batch().schema.names
        if col.endswith("display_name")
        for name in chunk.to_record_batch().column(col).to_pylist()
        if name
    }
    assert {
        "Orbit (ECI, km)",
        "Spacecraft (ECI axes, m, centred)",
        "Body rates (deg/s)",
        "Attitude error 3-2-1 (deg)",
        "Estimation error 3-2-1 (deg)",
        "Wheel speeds (deg/s)",
        "Momentum (N m s)",
        "Dipole command (A m^2)",
        "Sun to boresight (deg)",
        "Modes and status",
        "Events",
    } <= view_names
    modes = [r[0] for r in _component_rows(chunks["/text/fsw/status/mode"], "TextLog:text")]
    assert modes == ["mode = DETUMBLE", "mode = FINE_POINT"]  # one line per change


def test_build_recording_skips_missing_channels(tmp_path: Path) -> None:
    path = tmp_path / "events_only.mcap"
    with McapLog(path, (), {"scenario": "empty"}) as log:
        log.write_event(T0_UNIX_NS, "ERROR", "sim", "diverged")
    rrd = tmp_path / "events_only.rrd"
    build_recording(read_mcap(path), rrd)
    chunks = _chunks_by_entity(rrd)
    assert "/events" in chunks and "/orbit/earth" not in chunks
    with pytest.raises(ValueError, match="rrd_path"):
        build_recording(read_mcap(path), None)


# --- (d) CSV ---------------------------------------------------------------------------------


def test_export_csv_one_file_per_topic(mcap_path: Path, telemetry: Telemetry, tmp_path) -> None:
    paths = export_csv(mcap_path, tmp_path / "csv")
    assert [p.name for p in paths] == [csv_name(t) for t in telemetry.topics]
    assert {p.name for p in paths} == {
        "truth_state.csv",
        "truth_environment.csv",
        "truth_cubesat.csv",
        "errors.csv",
        "fsw_command.csv",
        "fsw_status.csv",
        "tf.csv",
        "events.csv",
    }
    for path, topic in zip(paths, telemetry.topics, strict=True):
        with open(path, newline="", encoding="utf-8") as f:
            rows = list(csv.reader(f))
        header, body = rows[0], rows[1:]
        assert header[:2] == ["t_unix_ns", "t_s"]
        assert header[2:] == [c for c in telemetry[topic] if c != "t_unix_ns"]
        assert len(body) == len(telemetry[topic]["t_unix_ns"])
        assert [int(r[0]) for r in body] == telemetry[topic]["t_unix_ns"].tolist()
    with open(tmp_path / "csv" / "truth_state.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert rows[0]["t_s"] == "0.0" and float(rows[-1]["t_s"]) == N_STEPS - 1
    x = np.array([float(r["w_body_radps_x"]) for r in rows])
    assert np.array_equal(x, telemetry["/truth/state"]["w_body_radps_x"])  # shortest repr


# --- (e) interrupted runs --------------------------------------------------------------------


def test_exception_then_close_in_finally_leaves_complete_file(tmp_path: Path, samples) -> None:
    path = tmp_path / "interrupted.mcap"
    log = McapLog(path, CHANNELS, METADATA, {"prox1.xml": MJCF}, chunk_size=4096)
    with pytest.raises(RuntimeError, match="diverged"):
        try:
            for i, (t, values) in enumerate(samples):
                if i == 100:
                    raise RuntimeError("integrator diverged")
                for topic, v in values.items():
                    log.write(topic, t, v)
        finally:
            log.close()
    tel = read_mcap(path)
    assert tel.complete and tel.metadata == METADATA and tel.attachments
    assert len(tel["/truth/state"]["t_unix_ns"]) == 100
    last = samples[99][1]["/truth/state"]["r_eci_m"]
    assert np.array_equal(tel.columns("/truth/state", "r_eci_m")[-1], last)


def test_file_of_a_killed_process_reads_up_to_the_last_chunk(tmp_path: Path, samples) -> None:
    path, crashed = tmp_path / "live.mcap", tmp_path / "crashed.mcap"
    log = McapLog(path, CHANNELS, METADATA, {"prox1.xml": MJCF}, chunk_size=4096)
    try:
        for t, values in samples[:150]:
            for topic, v in values.items():
                log.write(topic, t, v)
        shutil.copy(path, crashed)  # what the disk holds if the process dies now
    finally:
        log.close()
    # mcap's own non-seeking reader decodes every finished chunk, then hits the end.
    n_stream = 0
    with pytest.raises(EndOfFile):
        for record in StreamReader(str(crashed)).records:
            n_stream += isinstance(record, Message)
    written = 150 * len(CHANNELS)
    assert 0.8 * written < n_stream < written  # only the chunk being filled is lost
    tel = read_mcap(crashed)
    assert not tel.complete
    assert tel.metadata == METADATA and tel.attachments == {"prox1.xml": MJCF}
    assert sum(len(c["t_unix_ns"]) for c in tel.topics.values()) == n_stream
    n = len(tel["/truth/state"]["t_unix_ns"])
    expected = np.array([v["/truth/state"]["w_body_radps"] for _, v in samples[:n]])
    assert np.array_equal(tel.columns("/truth/state", "w_body_radps"), expected)
    # rerun rebuilds the missing summary and decodes the same messages.
    rrd = tmp_path / "crashed.rrd"
    cmd = [str(RERUN), "mcap", "convert", "--recover", "--disable-raw-fallback"]
    proc = subprocess.run(
        [*cmd, str(crashed), "-o", str(rrd)], capture_output=True, text=True, timeout=120
    )
    assert proc.returncode == 0 and "ERROR" not in proc.stderr, proc.stderr
    state_rows = _component_rows(_chunks_by_entity(rrd)["/truth/state"], "bench.TruthState:message")
    assert len(state_rows) == n
    # A file cut inside a chunk reads up to the chunk before.
    data = crashed.read_bytes()
    (tmp_path / "cut.mcap").write_bytes(data[: len(data) - 1000])
    cut = read_mcap(tmp_path / "cut.mcap")
    assert not cut.complete
    assert 0 < len(cut["/truth/state"]["t_unix_ns"]) <= n


def test_flush_puts_every_message_written_on_disk(tmp_path: Path, samples) -> None:
    """`McapLog.flush` ends the open chunk and pushes it and the queue to the OS: a copy of
    the file taken just after holds every message written so far (read as an incomplete
    log, without the summary), and the log goes on to a complete file."""
    path, copy = tmp_path / "live.mcap", tmp_path / "copy.mcap"
    with McapLog(path, CHANNELS, METADATA, {"prox1.xml": MJCF}) as log:
        for t, values in samples[:30]:
            for topic, v in values.items():
                log.write(topic, t, v)
        log.flush()
        shutil.copy(path, copy)
        for t, values in samples[30:40]:
            for topic, v in values.items():
                log.write(topic, t, v)
    flushed = read_mcap(copy)
    assert not flushed.complete and len(flushed["/truth/state"]["t_unix_ns"]) == 30
    assert read_mcap(path).complete and len(read_mcap(path)["/truth/state"]["t_unix_ns"]) == 40
