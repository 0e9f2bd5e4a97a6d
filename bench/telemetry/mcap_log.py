"""Incremental MCAP writer for bench telemetry.

Every declared :class:`~bench.telemetry.schema.Channel` gets a protobuf schema (a complete
``FileDescriptorSet``: ``bench/telemetry.proto`` plus ``google/protobuf/timestamp.proto``) and
a channel when the log opens; ``/tf`` carries Foxglove ``FrameTransform`` messages and
``/events`` Foxglove ``Log`` messages. MCAP ``log_time`` and ``publish_time`` are the simulated
instant in UTC Unix nanoseconds, the same instant as each message's ``timestamp`` field.

Durability. Messages are collected in zstd-compressed chunks of ``chunk_size`` bytes
(uncompressed); each finished chunk is pushed to the operating system at once. If the process
dies, the file holds the header, the ``bench`` metadata record, the attachments and every
finished chunk (schemas and channels travel in the first chunk): a sequential reader
(``mcap.stream_reader.StreamReader``, :func:`bench.telemetry.reader.read_mcap`,
``rerun mcap convert --recover``) decodes all of it up to the last finished chunk. Lost are the
messages of the chunk still being filled, and the summary/index, which only :meth:`McapLog.close`
writes. Call ``close()`` from a ``finally`` block so an exception in the run still leaves a
complete, indexed file; :meth:`McapLog.flush` forces the open chunk out (e.g. at checkpoints).
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from types import TracebackType
from typing import Any

from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
from foxglove_schemas_protobuf.Log_pb2 import Log
from mcap.well_known import MessageEncoding, SchemaEncoding
from mcap.writer import LIBRARY_IDENTIFIER, CompressionType
from mcap.writer import Writer as _McapWriter
from mcap_protobuf.schema import build_file_descriptor_set

from bench import __version__
from bench.telemetry.schema import Channel, build, build_messages, fields, quat_wxyz_to_msg

__all__ = ["EVENTS_TOPIC", "METADATA_NAME", "TF_TOPIC", "McapLog", "media_type_for"]

TF_TOPIC = "/tf"
EVENTS_TOPIC = "/events"
METADATA_NAME = "bench"
DEFAULT_CHUNK_SIZE = 1024 * 1024
# Messages are checked and their values converted when written, then built, serialized and
# handed to the MCAP writer this many at a time: that Python then runs for a batch in a row,
# not between every sensor reading (~4 % of a coarse pointing run's time,
# docs/performance.md); the same messages in the same order.
QUEUE_MESSAGES = 64

_EVENT_LEVELS = {name: Log.Level.Value(name) for name in ("DEBUG", "INFO", "WARNING", "ERROR")}
_MEDIA_TYPES = {
    ".xml": "application/xml",
    ".toml": "application/toml",
    ".json": "application/json",
    ".txt": "text/plain",
    ".md": "text/markdown",
    ".csv": "text/csv",
    ".png": "image/png",
}


def media_type_for(name: str) -> str:
    """Media type of an attachment, from its file extension (``model.xml`` -> application/xml)."""
    return _MEDIA_TYPES.get(os.path.splitext(name)[1].lower(), "application/octet-stream")


class _Sink:
    """The file as the MCAP writer sees it, noting when it writes: asking the file for its
    position after every message instead costs a system call (``tell`` seeks the OS file)."""

    def __init__(self, file: Any) -> None:
        self._file = file
        self.wrote = False

    def write(self, data: bytes) -> int:
        self.wrote = True
        return self._file.write(data)

    def tell(self) -> int:
        return self._file.tell()

    def flush(self) -> None:  # the MCAP writer's `flush` ends with its stream's
        self._file.flush()


class McapLog:
    """Write one run's telemetry to an MCAP file, incrementally.

    ``metadata`` (string keys and values: scenario, seed, versions, ...) becomes the metadata
    record named ``bench``; ``attachments`` (name -> bytes, e.g. ``{"prox1.xml": mjcf}``) become
    MCAP attachments with a media type from the name's extension. Use as a context manager, or
    call :meth:`close` in a ``finally`` block.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        channels: Sequence[Channel],
        metadata: Mapping[str, str],
        attachments: Mapping[str, bytes] | None = None,
        chunk_size: int = DEFAULT_CHUNK_SIZE,
        compression: CompressionType = CompressionType.ZSTD,
    ) -> None:
        self.path = Path(path)
        channels = tuple(channels)
        for key, value in metadata.items():
            if not isinstance(key, str) or not isinstance(value, str):
                raise TypeError(f"McapLog metadata must map str to str, got {key!r}: {value!r}")
        reserved = {TF_TOPIC, EVENTS_TOPIC}.intersection(ch.topic for ch in channels)
        if reserved:
            raise ValueError(f"topics {sorted(reserved)} are reserved for transforms and events")
        self._classes = build_messages(channels)
        self._file = open(self.path, "wb")  # closed by close()
        self._sink = _Sink(self._file)
        self._closed = False
        self._pending: list[tuple[int, int, type | None, Any, int]] = []  # `_add`, in order
        try:
            self._writer = _McapWriter(self._sink, chunk_size=chunk_size, compression=compression)
            self._writer.start(
                profile="", library=f"prox1-bench/{__version__} {LIBRARY_IDENTIFIER}"
            )
            self._writer.add_metadata(METADATA_NAME, dict(metadata))
            for name, data in (attachments or {}).items():
                # No clock is known yet: create/log time 0 means "not available" in MCAP.
                self._writer.add_attachment(
                    create_time=0,
                    log_time=0,
                    name=name,
                    media_type=media_type_for(name),
                    data=bytes(data),
                )
            self._channel_ids: dict[str, int] = {}
            self._sequence: dict[str, int] = {}
            for topic, cls in self._classes.items():
                self._register(topic, cls)
            self._register(TF_TOPIC, FrameTransform)
            self._register(EVENTS_TOPIC, Log)
            self._file.flush()
            self._sink.wrote = False
        except BaseException:
            self._file.close()
            self._closed = True
            raise

    def _register(self, topic: str, cls: Any) -> None:
        fds = build_file_descriptor_set(cls)
        schema_id = self._writer.register_schema(
            name=cls.DESCRIPTOR.full_name,
            encoding=SchemaEncoding.Protobuf,
            data=fds.SerializeToString(),
        )
        self._channel_ids[topic] = self._writer.register_channel(
            topic=topic, message_encoding=MessageEncoding.Protobuf, schema_id=schema_id
        )
        self._sequence[topic] = 0

    @property
    def topics(self) -> tuple[str, ...]:
        """Every topic of this log, declared channels first, then ``/tf`` and ``/events``."""
        return tuple(self._channel_ids)

    @property
    def closed(self) -> bool:
        return self._closed

    def _add(self, topic: str, t_unix_ns: int, msg: Any, msg_class: type | None = None) -> None:
        """Queue ``msg`` (a message, or with ``msg_class`` the `schema.fields` of one)."""
        if self._closed:
            raise ValueError(f"McapLog {self.path} is closed")
        t = int(t_unix_ns)
        if t < 0:
            raise ValueError(f"{topic}: time {t} ns is before 1970; MCAP times are unsigned")
        seq = self._sequence[topic]
        self._sequence[topic] = seq + 1
        self._pending.append((self._channel_ids[topic], t, msg_class, msg, seq))
        if len(self._pending) >= QUEUE_MESSAGES:
            self._drain()

    def _drain(self) -> None:
        """Hand the queued messages to the MCAP writer, in order."""
        add = self._writer.add_message
        for channel_id, t, msg_class, msg, seq in self._pending:
            if msg_class is not None:
                msg = build(msg_class, t, msg)
            add(channel_id=channel_id, log_time=t, data=msg.SerializeToString(),
                publish_time=t, sequence=seq)
        self._pending.clear()
        # The MCAP writer writes to the file only when a chunk is full; push that chunk to the
        # OS at once, so a process that dies leaves every finished chunk on disk.
        if self._sink.wrote:
            self._file.flush()
            self._sink.wrote = False

    def write(self, topic: str, t_unix_ns: int, values: Mapping[str, Any]) -> None:
        """Log one message on a declared channel (see :func:`~bench.telemetry.schema.fill`)."""
        cls = self._classes.get(topic)
        if cls is None:
            raise KeyError(f"topic {topic!r} is not declared; declared: {sorted(self._classes)}")
        self._add(topic, t_unix_ns, fields(cls, values), cls)

    def write_transform(
        self,
        t_unix_ns: int,
        parent_frame: str,
        child_frame: str,
        translation_m: Sequence[float],
        q_parent_child_wxyz: Sequence[float],
    ) -> None:
        """Log the pose of ``child_frame`` in ``parent_frame`` on ``/tf`` (Foxglove FrameTransform).

        ``translation_m`` is the child origin in parent components; ``q_parent_child_wxyz`` maps
        child components to parent components (scalar first), e.g. ``q_eci_body``.
        """
        msg = FrameTransform(parent_frame_id=parent_frame, child_frame_id=child_frame)
        t = int(t_unix_ns)
        msg.timestamp.seconds, msg.timestamp.nanos = divmod(t, 1_000_000_000)
        tx, ty, tz = (float(c) for c in translation_m)
        msg.translation.x, msg.translation.y, msg.translation.z = tx, ty, tz
        quat_wxyz_to_msg(q_parent_child_wxyz, msg.rotation)
        self._add(TF_TOPIC, t, msg)

    def write_event(self, t_unix_ns: int, level: str, name: str, message: str) -> None:
        """Log an event on ``/events`` (Foxglove Log); ``level`` is INFO, WARNING or ERROR."""
        level_value = _EVENT_LEVELS.get(level)
        if level_value is None:
            raise ValueError(f"event level {level!r}: expected one of {sorted(_EVENT_LEVELS)}")
        msg = Log(level=level_value, name=name, message=message)
        t = int(t_unix_ns)
        msg.timestamp.seconds, msg.timestamp.nanos = divmod(t, 1_000_000_000)
        self._add(EVENTS_TOPIC, t, msg)

    def flush(self) -> None:
        """Finish the chunk being filled and push everything written so far to the OS."""
        if not self._closed:
            self._drain()
            self._writer.flush()
            self._file.flush()
            self._sink.wrote = False

    def close(self) -> None:
        """Write the last chunk, the summary and the index, and close the file (idempotent)."""
        if self._closed:
            return
        self._closed = True
        try:
            self._drain()
            self._writer.finish()
        finally:
            self._file.close()

    def __enter__(self) -> McapLog:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()
