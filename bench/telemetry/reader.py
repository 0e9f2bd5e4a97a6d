"""Read a bench MCAP log back into numpy columns, and export it as CSV.

Decoding uses only the schemas stored in the file (``mcap_protobuf``'s decoder factory), so
any protobuf MCAP reads, including logs written by an older bench with other channels.
Columns per topic: ``t_unix_ns`` (MCAP log time = simulated UTC, int64 ns), then one column per
field, flattened: a double/int/bool/string field keeps its name, a vector ``v`` gives
``v_x, v_y, v_z``, a quaternion ``q`` gives ``q_w, q_x, q_y, q_z`` (scalar first again, the
bench convention), an enum gives its value name (``level`` = ``"INFO"``), other nested
messages are flattened as ``<field>_<subfield>``. The leading ``timestamp`` field of each
message repeats the log time and is not a column.

The file is read front to back, so a log whose writer died (no summary, last chunk cut off)
reads up to its last complete record; :attr:`Telemetry.complete` tells which case it was.
"""

from __future__ import annotations

import csv
import io
import operator
import os
import re
import struct
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from google.protobuf.descriptor import FieldDescriptor
from mcap.exceptions import EndOfFile
from mcap.records import Attachment, Channel, Footer, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap_protobuf.decoder import DecoderFactory

from bench.telemetry.mcap_log import METADATA_NAME
from bench.telemetry.schema import Kind

__all__ = ["Telemetry", "csv_name", "export_csv", "read_mcap"]

_MAGIC = b"\x89MCAP0\r\n"
_QUATERNIONS = {"bench.Quaternion", "foxglove.Quaternion"}


@dataclass
class Telemetry:
    """Everything in one log: metadata, attachments and per-topic numpy columns.

    ``topics[topic]`` maps column name to a 1-D array (same length for one topic);
    ``fields[topic]`` maps each message field to its :class:`Kind` and its column names,
    e.g. ``{"r_eci_m": (Kind.VEC3, ("r_eci_m_x", "r_eci_m_y", "r_eci_m_z"))}``.
    """

    metadata: dict[str, str]
    attachments: dict[str, bytes]
    topics: dict[str, dict[str, np.ndarray]]
    fields: dict[str, dict[str, tuple[Kind, tuple[str, ...]]]]
    schema_names: dict[str, str] = field(default_factory=dict)
    metadata_records: dict[str, dict[str, str]] = field(default_factory=dict)
    complete: bool = True

    def __contains__(self, topic: object) -> bool:
        return topic in self.topics

    def __getitem__(self, topic: str) -> dict[str, np.ndarray]:
        return self.topics[topic]

    def has(self, topic: str, name: str) -> bool:
        """True if ``topic`` exists, has at least one message and a field ``name``."""
        cols = self.topics.get(topic)
        return bool(cols) and len(cols["t_unix_ns"]) > 0 and name in self.fields[topic]

    def columns(self, topic: str, name: str) -> np.ndarray:
        """A field as (N,) array; (N, 3) for a vector, (N, 4) ``[w, x, y, z]`` for a quaternion."""
        kind, names = self.fields[topic][name]
        cols = self.topics[topic]
        if len(names) == 1:
            return cols[names[0]]
        return np.column_stack([cols[n] for n in names])

    @property
    def t0_unix_ns(self) -> int | None:
        """The first log time over all topics (None for a log without messages)."""
        firsts = [int(c["t_unix_ns"][0]) for c in self.topics.values() if len(c["t_unix_ns"])]
        return min(firsts) if firsts else None


# --- the column plan of one message type -----------------------------------------------------

_TIMESTAMP = "google.protobuf.Timestamp"
_NS = 1_000_000_000


def _objects(values: Sequence[Any]) -> np.ndarray:
    arr = np.empty(len(values), dtype=object)
    arr[:] = values
    return arr


def _numbers(dtype: Any) -> Callable[[Sequence[Any]], np.ndarray]:
    return lambda values: np.asarray(values, dtype=dtype)


def _enum_names(names: dict[int, str]) -> Callable[[Sequence[int]], np.ndarray]:
    return lambda values: _objects([names.get(v, str(v)) for v in values])


def _unix_ns(seconds: Sequence[int], nanos: Sequence[int]) -> np.ndarray:
    return np.asarray(seconds, dtype=np.int64) * _NS + np.asarray(nanos, dtype=np.int64)


@dataclass(frozen=True)
class _Column:
    """One output column: the dotted attribute paths it reads, and how the values combine."""

    name: str
    paths: tuple[str, ...]
    finish: Callable[..., np.ndarray]


_FieldMap = dict[str, tuple[Kind, tuple[str, ...]]]


def _walk(fds: list[Any], prefix: str, path: str, plan: list[_Column], fmap: _FieldMap) -> None:
    for fd in fds:
        if fd.is_repeated:
            continue  # not a column; no bench or Foxglove field used here is repeated
        name, fpath, mt = prefix + fd.name, path + fd.name, fd.message_type
        if mt is None:
            if fd.type in (FieldDescriptor.TYPE_DOUBLE, FieldDescriptor.TYPE_FLOAT):
                kind, finish = Kind.DOUBLE, _numbers(np.float64)
            elif fd.type == FieldDescriptor.TYPE_BOOL:
                kind, finish = Kind.BOOL, _numbers(np.bool_)
            elif fd.type == FieldDescriptor.TYPE_ENUM:
                names = {v.number: v.name for v in fd.enum_type.values}
                kind, finish = Kind.STRING, _enum_names(names)
            elif fd.type in (FieldDescriptor.TYPE_STRING, FieldDescriptor.TYPE_BYTES):
                kind, finish = Kind.STRING, _objects
            else:
                kind, finish = Kind.INT, _numbers(np.int64)
            plan.append(_Column(name, (fpath,), finish))
            fmap[name] = (kind, (name,))
        elif mt.full_name == _TIMESTAMP:
            col = f"{name}_unix_ns"
            plan.append(_Column(col, (f"{fpath}.seconds", f"{fpath}.nanos"), _unix_ns))
            fmap[name] = (Kind.INT, (col,))
        elif mt.full_name in _QUATERNIONS or [f.name for f in mt.fields] == ["x", "y", "z"]:
            quat = mt.full_name in _QUATERNIONS
            kind, comps = (Kind.QUAT, "wxyz") if quat else (Kind.VEC3, "xyz")
            cols = tuple(f"{name}_{c}" for c in comps)
            for c, col in zip(comps, cols, strict=True):
                plan.append(_Column(col, (f"{fpath}.{c}",), _numbers(np.float64)))
            fmap[name] = (kind, cols)
        else:  # any other nested message: flatten it, one field per leaf column
            _walk(list(mt.fields), f"{name}_", f"{fpath}.", plan, fmap)


def _plan(descriptor: Any) -> tuple[list[_Column], _FieldMap]:
    """Columns of one message type, skipping the leading timestamp (it equals the log time)."""
    fds = list(descriptor.fields)
    if (
        fds
        and fds[0].name == "timestamp"
        and getattr(fds[0].message_type, "full_name", "") == _TIMESTAMP
    ):
        fds = fds[1:]
    plan: list[_Column] = []
    fmap: _FieldMap = {}
    _walk(fds, "", "", plan, fmap)
    return plan, fmap


class _TopicRows:
    """Raw values of one channel, read with one C-level attrgetter call per message."""

    def __init__(self, decoder: Callable[[bytes], Any]) -> None:
        self.decoder = decoder
        self.plan, self.fields = _plan(decoder(b"").DESCRIPTOR)
        paths = [p for col in self.plan for p in col.paths]
        self.n_paths = len(paths)
        self.get = operator.attrgetter(*paths) if paths else None
        self.times: list[int] = []
        self.rows: list[Any] = []

    def add(self, log_time: int, data: bytes) -> None:
        self.times.append(log_time)
        if self.get is not None:
            self.rows.append(self.get(self.decoder(data)))

    def columns(self) -> dict[str, np.ndarray]:
        t = np.asarray(self.times, dtype=np.int64)
        if self.n_paths == 1:
            raw = [self.rows]
        elif self.rows:
            raw = [list(c) for c in zip(*self.rows, strict=True)]
        else:
            raw = [[] for _ in range(self.n_paths)]
        out = {"t_unix_ns": t}
        i = 0
        for col in self.plan:
            n = len(col.paths)
            out[col.name] = col.finish(*raw[i : i + n])
            i += n
        order = np.argsort(t, kind="stable")
        if np.any(order != np.arange(len(t))):  # messages written out of time order
            out = {k: v[order] for k, v in out.items()}
        return out


# --- reading ---------------------------------------------------------------------------------


def _readable_length(f: Any) -> tuple[int, bool]:
    """Bytes of ``f`` made of whole records, and whether the file ends with a footer + magic."""
    size = f.seek(0, os.SEEK_END)
    f.seek(0)
    if f.read(8) != _MAGIC:
        raise ValueError(f"{getattr(f, 'name', 'stream')}: not an MCAP file (bad magic)")
    pos = 8
    while pos + 9 <= size:
        f.seek(pos)
        opcode, length = struct.unpack("<BQ", f.read(9))
        end = pos + 9 + length
        if end > size:
            break
        pos = end
        if opcode == 0x02:  # Footer: the closing magic follows
            if size >= pos + 8:
                f.seek(pos)
                if f.read(8) == _MAGIC:
                    return pos + 8, True
            break
    f.seek(0)
    return pos, False


def _records(path: Path) -> tuple[Iterator[Any], bool]:
    """Records of the readable part of the file, and whether the file is complete."""
    with open(path, "rb") as f:
        end, complete = _readable_length(f)
        f.seek(0)
        stream = io.BytesIO(f.read(end))

    def gen() -> Iterator[Any]:
        try:
            yield from StreamReader(stream, validate_crcs=True).records
        except EndOfFile:
            if complete:
                raise
            # An unfinished log: the stream stops after its last whole record.

    return gen(), complete


def read_mcap(path: str | os.PathLike[str]) -> Telemetry:
    """Read a bench MCAP log (complete or cut off by a crash) into a :class:`Telemetry`."""
    path = Path(path)
    records, complete = _records(path)
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    factory = DecoderFactory()
    readers: dict[int, _TopicRows] = {}
    metadata_records: dict[str, dict[str, str]] = {}
    attachments: dict[str, bytes] = {}

    def open_channel(ch: Channel) -> _TopicRows:
        decoder = factory.decoder_for(ch.message_encoding, schemas.get(ch.schema_id))
        if decoder is None:
            raise ValueError(
                f"{path}: channel {ch.topic!r} ({ch.message_encoding}) is not protobuf "
                "with a protobuf schema"
            )
        readers[ch.id] = _TopicRows(decoder)
        return readers[ch.id]

    for record in records:
        if isinstance(record, Message):
            rows = readers.get(record.channel_id)
            if rows is None:
                ch = channels.get(record.channel_id)
                if ch is None:
                    raise ValueError(f"{path}: message on unknown channel {record.channel_id}")
                rows = open_channel(ch)
            rows.add(record.log_time, record.data)
        elif isinstance(record, Schema):
            schemas.setdefault(record.id, record)
        elif isinstance(record, Channel):
            if record.id not in channels:
                channels[record.id] = record
                open_channel(record)
        elif isinstance(record, Metadata):
            metadata_records[record.name] = dict(record.metadata)
        elif isinstance(record, Attachment):
            attachments[record.name] = bytes(record.data)
        elif isinstance(record, Footer):
            break

    topics = {channels[cid].topic: rows.columns() for cid, rows in readers.items()}
    fields = {channels[cid].topic: rows.fields for cid, rows in readers.items()}
    schema_names = {
        ch.topic: schemas[ch.schema_id].name if ch.schema_id in schemas else ""
        for ch in channels.values()
    }
    return Telemetry(
        metadata=metadata_records.get(METADATA_NAME, {}),
        attachments=attachments,
        topics=topics,
        fields=fields,
        schema_names=schema_names,
        metadata_records=metadata_records,
        complete=complete,
    )


# --- CSV -------------------------------------------------------------------------------------


def csv_name(topic: str) -> str:
    """File name for a topic: ``/truth/state`` -> ``truth_state.csv``."""
    stem = re.sub(r"[^A-Za-z0-9]+", "_", topic).strip("_")
    return f"{stem or 'root'}.csv"


def export_csv(
    source: str | os.PathLike[str] | Telemetry, out_dir: str | os.PathLike[str]
) -> list[Path]:
    """Write one CSV per topic into ``out_dir``; return the paths, in topic order.

    Columns: ``t_unix_ns`` (simulated UTC, ns), ``t_s`` (seconds since the first message of
    the whole log), then the topic's columns as in :func:`read_mcap`. Floats are written with
    Python's shortest round-trip repr, so reading them back gives the same doubles.
    """
    tel = source if isinstance(source, Telemetry) else read_mcap(source)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    names = {topic: csv_name(topic) for topic in tel.topics}
    if len(set(names.values())) != len(names):
        raise ValueError(f"topics map to clashing CSV names: {names}")
    t0 = tel.t0_unix_ns or 0
    paths = []
    for topic, cols in tel.topics.items():
        t = cols["t_unix_ns"]
        data_names = [n for n in cols if n != "t_unix_ns"]
        columns = [t.tolist(), ((t - t0) / 1e9).tolist()] + [cols[n].tolist() for n in data_names]
        path = out / names[topic]
        with open(path, "w", newline="", encoding="utf-8") as f:
            w = csv.writer(f)
            w.writerow(["t_unix_ns", "t_s", *data_names])
            w.writerows(zip(*columns, strict=True))
        paths.append(path)
    return paths
