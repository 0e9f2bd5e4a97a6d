"""Turn a bench log (:class:`~bench.telemetry.reader.Telemetry`) into a Rerun recording.

Two 3D views and a set of plots, on two timelines: ``sim_utc`` (timestamp, the simulated UTC
instant) and ``sim_time`` (duration since the first message of the log).

* ``orbit/`` — ECI in **km**: the Earth (WGS-84 ellipsoid at the origin), ECI axes, the orbit
  trace and the spacecraft position.
* ``spacecraft/`` — ECI axes in **m**, centred on the spacecraft and *not* translated by the
  orbit position (Rerun stores positions as float32: at 7000 km that is ~0.5 m steps, so a
  view that follows the orbit would jitter). Body axes rotate with ``q_eci_body``; under them
  (body frame) the imager boresight and the sun-exclusion cone; beside them (ECI) the unit
  vectors of the magnetic field, the sun, nadir, velocity and the line of sight to the CubeSat.
* ``timeseries/<topic>/<field>`` — every DOUBLE/INT/BOOL/VEC3 field. Angles and rates are
  shown in degrees and deg/s *for display only* and renamed so (``w_body_radps`` ->
  ``w_body_degps``); the log itself stays SI.
* ``text/<topic>/<field>`` — STRING fields (e.g. the FSW mode), one line per change;
  ``events`` — the ``/events`` log.

Channels that are absent are skipped. Everything time-varying is sent with ``send_columns``,
so a 3 h run at 10 Hz builds in seconds.
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from bench.telemetry.mcap_log import EVENTS_TOPIC, TF_TOPIC
from bench.telemetry.reader import Telemetry
from bench.telemetry.schema import Kind

__all__ = ["ViewConfig", "build_recording", "build_blueprint", "quat_wxyz_to_xyzw"]

TRUTH_STATE = "/truth/state"
TRUTH_ENVIRONMENT = "/truth/environment"
TRUTH_CUBESAT = "/truth/cubesat"
ERRORS = "/errors"
FSW_COMMAND = "/fsw/command"
FSW_STATUS = "/fsw/status"

UTC_TIMELINE = "sim_utc"
SIM_TIMELINE = "sim_time"

# WGS-84 (NIMA TR8350.2): a = 6378.137 km, b = a (1 - f), 1/f = 298.257223563.
EARTH_HALF_SIZES_KM = (6378.137, 6378.137, 6378.137 * (1.0 - 1.0 / 298.257223563))
_RAD_TO_DEG = 180.0 / math.pi

_RED, _GREEN, _BLUE = (230, 60, 60), (60, 200, 60), (70, 110, 240)
_GREY, _YELLOW, _MAGENTA, _CYAN, _ORANGE = (
    (150, 150, 150),
    (250, 210, 40),
    (220, 60, 220),
    (60, 210, 220),
    (250, 140, 30),
)


@dataclass(frozen=True)
class ViewConfig:
    """What the 3D views draw; lengths in the spacecraft view are metres."""

    sun_exclusion_half_angle_rad: float = math.radians(15.0)  # ADC-5
    boresight_body: tuple[float, float, float] = (0.0, 0.0, 1.0)  # imagers on the +z face
    body_axis_length_m: float = 1.0
    boresight_length_m: float = 2.0
    vector_length_m: float = 1.5
    cone_generators: int = 12


def quat_wxyz_to_xyzw(q_wxyz: np.ndarray) -> np.ndarray:
    """Scalar-first ``[w, x, y, z]`` (bench) -> scalar-last ``[x, y, z, w]`` (Rerun), (..., 4)."""
    q = np.asarray(q_wxyz, dtype=np.float64)
    return q[..., [1, 2, 3, 0]]


# --- time ------------------------------------------------------------------------------------


def _indexes(t_unix_ns: np.ndarray, t0_unix_ns: int) -> list[rr.TimeColumn]:
    t = np.asarray(t_unix_ns, dtype=np.int64)
    return [
        rr.TimeColumn(UTC_TIMELINE, timestamp=t.astype("datetime64[ns]")),
        rr.TimeColumn(SIM_TIMELINE, duration=(t - t0_unix_ns).astype("timedelta64[ns]")),
    ]


def _display(name: str, values: np.ndarray) -> tuple[str, np.ndarray]:
    """Entity name and values for display: radians -> degrees, named so."""
    for suffix, new in (("_radps", "_degps"), ("_rad", "_deg")):
        if name.endswith(suffix):
            return name[: -len(suffix)] + new, values * _RAD_TO_DEG
    return name, values


def _entity(prefix: str, topic: str, name: str) -> str:
    return f"{prefix}/{topic.strip('/')}/{name}"


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return np.divide(v, n, out=np.zeros_like(v), where=n > 0)


# --- content ---------------------------------------------------------------------------------


def _log_timeseries(rec: rr.RecordingStream, tel: Telemetry, t0: int) -> list[str]:
    """Every scalar and vector field as rr.Scalars; return the entity paths logged."""
    paths = []
    for topic, fields in tel.fields.items():
        if topic in (TF_TOPIC, EVENTS_TOPIC):
            continue
        t = tel[topic]["t_unix_ns"]
        if len(t) == 0:
            continue
        indexes = _indexes(t, t0)
        for name, (kind, _) in fields.items():
            if kind not in (Kind.DOUBLE, Kind.INT, Kind.BOOL, Kind.VEC3):
                continue
            values = tel.columns(topic, name).astype(np.float64)
            shown, values = _display(name, values)
            path = _entity("timeseries", topic, shown)
            if kind is Kind.VEC3:
                axes = ("roll", "pitch", "yaw") if "_321_" in name else ("x", "y", "z")
                names = [f"{shown} {a}" for a in axes]
                lines = rr.SeriesLines(colors=[_RED, _GREEN, _BLUE], names=names)
                rec.log(path, lines, static=True)
            else:
                rec.log(path, rr.SeriesLines(names=[shown]), static=True)
            rec.send_columns(path, indexes=indexes, columns=rr.Scalars.columns(scalars=values))
            paths.append(path)
            if kind is Kind.VEC3 and name.startswith("w_body"):  # |w| for ADC-2 (0.5 deg/s)
                norm_path = _entity("timeseries", topic, shown.replace("w_body", "w_body_norm", 1))
                rec.log(norm_path, rr.SeriesLines(names=["|w|"], colors=[_ORANGE]), static=True)
                rec.send_columns(
                    norm_path,
                    indexes=indexes,
                    columns=rr.Scalars.columns(scalars=np.linalg.norm(values, axis=1)),
                )
                paths.append(norm_path)
    return paths


def _log_text(rec: rr.RecordingStream, tel: Telemetry, t0: int) -> list[str]:
    """STRING fields as text logs, one line whenever the value changes."""
    paths = []
    for topic, fields in tel.fields.items():
        if topic in (TF_TOPIC, EVENTS_TOPIC) or len(tel[topic]["t_unix_ns"]) == 0:
            continue
        t = tel[topic]["t_unix_ns"]
        for name, (kind, cols) in fields.items():
            if kind is not Kind.STRING:
                continue
            values = tel[topic][cols[0]]
            changed = np.ones(len(values), dtype=bool)
            changed[1:] = values[1:] != values[:-1]
            idx = np.flatnonzero(changed)
            path = _entity("text", topic, name)
            rec.send_columns(
                path,
                indexes=_indexes(t[idx], t0),
                columns=rr.TextLog.columns(
                    text=[f"{name} = {v}" for v in values[idx]], level=["INFO"] * len(idx)
                ),
            )
            paths.append(path)
    return paths


_LEVELS = {"WARNING": "WARN", "FATAL": "CRITICAL", "UNKNOWN": "INFO"}


def _log_events(rec: rr.RecordingStream, tel: Telemetry, t0: int) -> bool:
    if not tel.has(EVENTS_TOPIC, "message"):
        return False
    ev = tel[EVENTS_TOPIC]
    rec.send_columns(
        "events",
        indexes=_indexes(ev["t_unix_ns"], t0),
        columns=rr.TextLog.columns(
            text=[f"[{n}] {m}" for n, m in zip(ev["name"], ev["message"], strict=True)],
            level=[_LEVELS.get(lv, lv) for lv in ev["level"]],
        ),
    )
    return True


def _cone_strips(cfg: ViewConfig) -> list[np.ndarray]:
    """Outline of the exclusion cone around the boresight: rim circle and generators (body)."""
    b = _unit(np.asarray(cfg.boresight_body, dtype=np.float64))
    helper = np.array([1.0, 0.0, 0.0]) if abs(b[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = _unit(np.cross(b, helper))
    e2 = np.cross(b, e1)
    length = cfg.boresight_length_m
    a = cfg.sun_exclusion_half_angle_rad
    phi = np.linspace(0.0, 2.0 * math.pi, 73)
    rim = length * (
        math.cos(a) * b + math.sin(a) * (np.cos(phi)[:, None] * e1 + np.sin(phi)[:, None] * e2)
    )
    step = max(1, (len(phi) - 1) // cfg.cone_generators)
    generators = [np.stack([np.zeros(3), p]) for p in rim[:-1:step]]
    return [rim, *generators]


def _aligned(t_a: np.ndarray, t_b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Indices of the instants common to two time columns."""
    _, ia, ib = np.intersect1d(t_a, t_b, assume_unique=False, return_indices=True)
    return ia, ib


def _log_arrows(
    rec: rr.RecordingStream,
    path: str,
    t: np.ndarray,
    t0: int,
    vectors: np.ndarray,
    color: tuple[int, int, int],
    label: str,
) -> None:
    rec.log(path, rr.Arrows3D.from_fields(colors=[color], labels=[label]), static=True)
    rec.send_columns(path, indexes=_indexes(t, t0), columns=rr.Arrows3D.columns(vectors=vectors))


def _log_3d(rec: rr.RecordingStream, tel: Telemetry, t0: int, cfg: ViewConfig) -> list[str]:
    """The two 3D scenes and the quantities derived from them; return the view roots and plots."""
    if not tel.has(TRUTH_STATE, "r_eci_m"):
        return []
    paths = ["orbit", "spacecraft"]
    t = tel[TRUTH_STATE]["t_unix_ns"]
    r_eci_m = tel.columns(TRUTH_STATE, "r_eci_m")
    r_km = r_eci_m / 1000.0

    # Orbit view, km.
    rec.log("orbit", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    rec.log(
        "orbit/earth",
        rr.Ellipsoids3D(
            half_sizes=[EARTH_HALF_SIZES_KM],
            colors=[(40, 90, 170)],
            fill_mode="MajorWireframe",
            labels=["Earth (WGS-84)"],
        ),
        static=True,
    )
    axis_km = 1.3 * EARTH_HALF_SIZES_KM[0]
    rec.log(
        "orbit/eci_axes",
        rr.Arrows3D(
            vectors=np.eye(3) * axis_km, colors=[_RED, _GREEN, _BLUE], labels=["X", "Y", "Z"]
        ),
        static=True,
    )
    rec.log("orbit/trace", rr.LineStrips3D([r_km], colors=[_GREY]), static=True)
    rec.log(
        "orbit/spacecraft",
        rr.Points3D.from_fields(colors=[_ORANGE], radii=rr.Radius.ui_points(6.0)),
        static=True,
    )
    rec.send_columns(
        "orbit/spacecraft", indexes=_indexes(t, t0), columns=rr.Points3D.columns(positions=r_km)
    )

    # Spacecraft view: ECI axes in m, centred on the spacecraft, never translated.
    rec.log("spacecraft", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    rec.log(
        "spacecraft/eci_axes",
        rr.Arrows3D(
            vectors=np.eye(3) * 0.5,
            colors=[_GREY] * 3,
            labels=["ECI x", "ECI y", "ECI z"],
        ),
        static=True,
    )
    if tel.has(TRUTH_STATE, "q_eci_body"):
        q_xyzw = quat_wxyz_to_xyzw(tel.columns(TRUTH_STATE, "q_eci_body"))
        rec.log("spacecraft/body", rr.TransformAxes3D(cfg.body_axis_length_m), static=True)
        rec.send_columns(
            "spacecraft/body",
            indexes=_indexes(t, t0),
            columns=rr.Transform3D.columns(quaternion=q_xyzw),
        )
        boresight = _unit(np.asarray(cfg.boresight_body, dtype=np.float64))
        rec.log(
            "spacecraft/body/boresight",
            rr.Arrows3D(
                vectors=[boresight * cfg.boresight_length_m],
                colors=[_CYAN],
                labels=["imager boresight"],
            ),
            static=True,
        )
        rec.log(
            "spacecraft/body/sun_exclusion_cone",
            rr.LineStrips3D(_cone_strips(cfg), colors=[_YELLOW], radii=rr.Radius.ui_points(1.0)),
            static=True,
        )
    length = cfg.vector_length_m
    _log_arrows(rec, "spacecraft/nadir", t, t0, -_unit(r_eci_m) * length, _GREY, "nadir")
    if tel.has(TRUTH_STATE, "v_eci_mps"):
        v = _unit(tel.columns(TRUTH_STATE, "v_eci_mps")) * length
        _log_arrows(rec, "spacecraft/velocity", t, t0, v, _GREEN, "velocity")
    if tel.has(TRUTH_ENVIRONMENT, "b_eci_T"):
        te = tel[TRUTH_ENVIRONMENT]["t_unix_ns"]
        b = _unit(tel.columns(TRUTH_ENVIRONMENT, "b_eci_T")) * length
        _log_arrows(rec, "spacecraft/b_field", te, t0, b, _MAGENTA, "B")
    if tel.has(TRUTH_ENVIRONMENT, "sun_eci_unit"):
        te = tel[TRUTH_ENVIRONMENT]["t_unix_ns"]
        s = _unit(tel.columns(TRUTH_ENVIRONMENT, "sun_eci_unit"))
        _log_arrows(rec, "spacecraft/sun", te, t0, s * length, _YELLOW, "sun")
        if tel.has(TRUTH_STATE, "q_eci_body"):
            paths += _log_sun_angle(rec, tel, t0, te, s, cfg)
    if tel.has(TRUTH_CUBESAT, "r_eci_m"):
        tc = tel[TRUTH_CUBESAT]["t_unix_ns"]
        ia, ic = _aligned(t, tc)
        if len(ia):
            los = tel.columns(TRUTH_CUBESAT, "r_eci_m")[ic] - r_eci_m[ia]
            los_unit = _unit(los) * length
            _log_arrows(rec, "spacecraft/cubesat_los", t[ia], t0, los_unit, _RED, "CubeSat")
            path = "timeseries/derived/cubesat_range_m"
            rec.log(path, rr.SeriesLines(names=["range to CubeSat (m)"]), static=True)
            rec.send_columns(
                path,
                indexes=_indexes(t[ia], t0),
                columns=rr.Scalars.columns(scalars=np.linalg.norm(los, axis=1)),
            )
            paths.append(path)
    return paths


def _log_sun_angle(
    rec: rr.RecordingStream,
    tel: Telemetry,
    t0: int,
    t_env: np.ndarray,
    sun_eci_unit: np.ndarray,
    cfg: ViewConfig,
) -> list[str]:
    """True sun angle to the boresight (ADC-5), at the instants both channels share."""
    t = tel[TRUTH_STATE]["t_unix_ns"]
    ia, ie = _aligned(t, t_env)
    if not len(ia):
        return []
    w, x, y, z = tel.columns(TRUTH_STATE, "q_eci_body")[ia].T
    bx, by, bz = _unit(np.asarray(cfg.boresight_body, dtype=np.float64))
    # Boresight in ECI: R(q_eci_body) @ b_body, Hamilton scalar-first quaternion.
    r = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )  # (3, 3, N)
    bore_eci = np.einsum("ijn,j->ni", r, np.array([bx, by, bz]))
    cos_angle = np.clip(np.einsum("ni,ni->n", bore_eci, sun_eci_unit[ie]), -1.0, 1.0)
    angle_deg = np.degrees(np.arccos(cos_angle))
    path = "timeseries/derived/sun_boresight_angle_deg"
    limit = math.degrees(cfg.sun_exclusion_half_angle_rad)
    rec.log(path, rr.SeriesLines(names=[f"sun to boresight (deg), limit {limit:g}"]), static=True)
    rec.send_columns(
        path, indexes=_indexes(t[ia], t0), columns=rr.Scalars.columns(scalars=angle_deg)
    )
    return [path]


# --- blueprint -------------------------------------------------------------------------------


def _ts_view(name: str, paths: Sequence[str]) -> rrb.TimeSeriesView:
    return rrb.TimeSeriesView(name=name, origin="/timeseries", contents=[f"+ /{p}" for p in paths])


def build_blueprint(entity_paths: Sequence[str]) -> rrb.Blueprint:
    """The default layout: 3D views left, plots (tabs) and text logs right.

    ``entity_paths`` are the roots that were logged: ``orbit``, ``spacecraft``, every
    ``timeseries/...`` and ``text/...`` entity, and ``events``.
    """
    present = set(entity_paths)

    def pick(*patterns: str) -> list[str]:
        return [p for p in entity_paths if any(re.fullmatch(pat, p) for pat in patterns)]

    panels = [
        ("Body rates (deg/s)", pick(r"timeseries/truth/state/w_body(_norm)?_degps")),
        ("Attitude error 3-2-1 (deg)", pick(r"timeseries/errors/attitude_error_321_deg")),
        ("Estimation error 3-2-1 (deg)", pick(r"timeseries/errors/estimation_error_321_deg")),
        ("Wheel speeds (deg/s)", pick(r"timeseries/truth/state/wheel_speed_degps")),
        ("Momentum (N m s)", pick(r"timeseries/.*_Nms")),
        ("Dipole command (A m^2)", pick(r"timeseries/fsw/command/dipole_body_Am2")),
        ("Sun to boresight (deg)", pick(r"timeseries/derived/sun_boresight_angle_deg")),
        ("Range to CubeSat (m)", pick(r"timeseries/derived/cubesat_range_m")),
    ]
    plots = [_ts_view(name, paths) for name, paths in panels if paths]
    by_topic: dict[str, list[str]] = {}
    for p in entity_paths:
        if p.startswith("timeseries/"):
            by_topic.setdefault(p.rsplit("/", 1)[0], []).append(p)
    tabs: list[rrb.Container | rrb.View] = []
    if plots:
        tabs.append(rrb.Grid(*plots, name="ADCS"))
    for topic, paths in by_topic.items():  # one tab per channel, one plot per field
        views = [rrb.TimeSeriesView(name=p.rsplit("/", 1)[1], origin=f"/{p}") for p in paths]
        tabs.append(rrb.Grid(*views, name=topic.removeprefix("timeseries/")))
    views_3d: list[rrb.View] = []
    if "orbit" in present:
        views_3d.append(rrb.Spatial3DView(name="Orbit (ECI, km)", origin="/orbit"))
    if "spacecraft" in present:
        views_3d.append(
            rrb.Spatial3DView(name="Spacecraft (ECI axes, m, centred)", origin="/spacecraft")
        )
    texts: list[rrb.View] = []
    if any(p.startswith("text/") for p in present):
        texts.append(rrb.TextLogView(name="Modes and status", origin="/text"))
    if "events" in present:
        texts.append(rrb.TextLogView(name="Events", origin="/events"))
    right: list[rrb.Container | rrb.View] = []
    if tabs:
        right.append(rrb.Tabs(*tabs))
    if texts:
        right.append(rrb.Horizontal(*texts))
    columns: list[rrb.Container | rrb.View] = []
    if views_3d:
        columns.append(rrb.Vertical(*views_3d))
    if right:
        shares = [3, 1] if len(right) == 2 else None
        columns.append(rrb.Vertical(*right, row_shares=shares))
    return rrb.Blueprint(rrb.Horizontal(*columns), collapse_panels=False)


# --- entry point -----------------------------------------------------------------------------


def build_recording(
    telemetry: Telemetry,
    rrd_path: str | os.PathLike[str] | None,
    spawn: bool = False,
    application_id: str = "prox1_bench",
    config: ViewConfig | None = None,
    recording_id: str | None = None,
) -> rr.RecordingStream:
    """Log ``telemetry`` into a new Rerun recording; save it to ``rrd_path`` and/or spawn a viewer.

    The blueprint (layout) is sent with the data and made the default. Returns the recording
    stream, already flushed and disconnected.
    """
    if rrd_path is None and not spawn:
        raise ValueError("build_recording needs an rrd_path, spawn=True, or both")
    cfg = config or ViewConfig()
    rec = rr.RecordingStream(application_id, recording_id=recording_id)
    t0 = telemetry.t0_unix_ns or 0
    sinks: list[rr.FileSink | rr.GrpcSink] = []
    if spawn:
        rec.spawn(connect=False)
        sinks.append(rr.GrpcSink())
    if rrd_path is not None:
        Path(rrd_path).parent.mkdir(parents=True, exist_ok=True)
        sinks.append(rr.FileSink(str(rrd_path)))
    rec.set_sinks(*sinks)
    name = telemetry.metadata.get("scenario")
    if name:
        rec.send_recording_name(name)
    if telemetry.t0_unix_ns is not None:
        rec.send_recording_start_time_nanos(telemetry.t0_unix_ns)

    paths = _log_3d(rec, telemetry, t0, cfg)
    paths += _log_timeseries(rec, telemetry, t0)
    paths += _log_text(rec, telemetry, t0)
    if _log_events(rec, telemetry, t0):
        paths.append("events")
    rec.send_blueprint(build_blueprint(paths), make_active=True, make_default=True)
    rec.flush()
    rec.disconnect()  # closes the file sink: the .rrd is complete when this returns
    return rec
