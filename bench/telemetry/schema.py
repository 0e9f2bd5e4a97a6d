"""Telemetry channels declared as data, turned into protobuf message classes at run time.

A :class:`Channel` names a topic (``/truth/state``), a protobuf message name (``TruthState``)
and its fields; :func:`build_messages` compiles every channel into one protobuf file
``bench/telemetry.proto`` (package ``bench``) in a fresh descriptor pool, with no ``protoc``
step. Every message starts with ``google.protobuf.Timestamp timestamp`` (the simulated instant,
UTC), then the declared fields in order. Vectors use the shared ``bench.Vector3 {x, y, z}``,
quaternions ``bench.Quaternion {x, y, z, w}`` (scalar last, field order as Foxglove's). The
bench itself keeps quaternions scalar-first ``[w, x, y, z]`` (DESIGN §4); :func:`quat_wxyz_fields`
and :func:`quat_msg_to_wxyz` are the only places that reorder them.

Units are SI and named in the field (``r_eci_m``, ``w_body_radps``); :func:`describe_markdown`
turns the declarations into the per-channel tables of ``docs/telemetry.md``.

>>> ch = Channel("/truth/state", "TruthState", (Field("r_eci_m", Kind.VEC3, "m", "ECI"),))
>>> cls = build_messages([ch])["/truth/state"]
>>> cls.DESCRIPTOR.full_name
'bench.TruthState'
>>> msg = fill(cls, 1_700_000_000_123_456_789, {"r_eci_m": [7.0e6, 0.0, 1.5]})
>>> (msg.timestamp.seconds, msg.timestamp.nanos, msg.r_eci_m.x, msg.r_eci_m.z)
(1700000000, 123456789, 7000000.0, 1.5)
"""

from __future__ import annotations

import enum
import functools
import keyword
import re
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from google.protobuf import descriptor_pb2, descriptor_pool, message_factory, timestamp_pb2

__all__ = [
    "PACKAGE",
    "PROTO_FILE_NAME",
    "Channel",
    "Field",
    "Kind",
    "build_messages",
    "describe_markdown",
    "file_descriptor_proto",
    "fill",
    "quat_msg_to_wxyz",
    "quat_wxyz_fields",
    "quat_wxyz_to_msg",
]

PACKAGE = "bench"
PROTO_FILE_NAME = "bench/telemetry.proto"
_VECTOR3 = "Vector3"
_QUATERNION = "Quaternion"
_TIMESTAMP_FIELD = "timestamp"
_NS_PER_S = 1_000_000_000


class Kind(enum.Enum):
    """Type of one telemetry field (how it is encoded in protobuf)."""

    DOUBLE = "double"
    INT = "int64"
    BOOL = "bool"
    STRING = "string"
    VEC3 = f"{PACKAGE}.{_VECTOR3}"
    QUAT = f"{PACKAGE}.{_QUATERNION}"


@dataclass(frozen=True)
class Field:
    """One field of a telemetry message.

    ``name`` carries quantity, frame and unit (``w_body_radps``); ``unit`` and ``frame`` repeat
    them for the docs (``"rad/s"``, ``"body"``). A QUAT field ``q_a_b`` is written from a
    scalar-first ``[w, x, y, z]`` array and maps b-frame components to a-frame components.
    """

    name: str
    kind: Kind
    unit: str = ""
    frame: str = ""
    doc: str = ""


@dataclass(frozen=True)
class Channel:
    """One telemetry topic and its message type."""

    topic: str
    message: str
    fields: tuple[Field, ...]
    doc: str = ""


_IDENT = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
_MESSAGE_NAME = re.compile(r"^[A-Z][A-Za-z0-9]*$")
_TOPIC = re.compile(r"^(/[A-Za-z0-9_]+)+$")

_FDP = descriptor_pb2.FieldDescriptorProto
_SCALAR_TYPES = {
    Kind.DOUBLE: _FDP.TYPE_DOUBLE,
    Kind.INT: _FDP.TYPE_INT64,
    Kind.BOOL: _FDP.TYPE_BOOL,
    Kind.STRING: _FDP.TYPE_STRING,
}


def _validate(channels: Sequence[Channel]) -> None:
    """Raise ValueError naming the channel and field when a declaration cannot be compiled."""
    topics: set[str] = set()
    messages: set[str] = {_VECTOR3, _QUATERNION}
    for ch in channels:
        if not _TOPIC.match(ch.topic):
            raise ValueError(
                f"channel topic {ch.topic!r}: expected '/word/word' (letters, digits, _)"
            )
        if ch.topic in topics:
            raise ValueError(f"channel topic {ch.topic!r} is declared twice")
        topics.add(ch.topic)
        if not _MESSAGE_NAME.match(ch.message):
            raise ValueError(
                f"channel {ch.topic!r}: message name {ch.message!r} must be CamelCase "
                "(letters and digits)"
            )
        if ch.message in messages:
            raise ValueError(f"channel {ch.topic!r}: message name {ch.message!r} is already used")
        messages.add(ch.message)
        names: set[str] = {_TIMESTAMP_FIELD}
        for f in ch.fields:
            if not isinstance(f.kind, Kind):
                raise ValueError(f"channel {ch.topic!r} field {f.name!r}: kind must be a Kind")
            if not _IDENT.match(f.name) or keyword.iskeyword(f.name):
                raise ValueError(
                    f"channel {ch.topic!r}: field name {f.name!r} is not an identifier"
                )
            if f.name in names:
                raise ValueError(
                    f"channel {ch.topic!r}: field name {f.name!r} is reserved or declared twice"
                )
            names.add(f.name)


def _add_field(msg: Any, name: str, number: int, kind: Kind | None) -> None:
    fd = msg.field.add(name=name, number=number, label=_FDP.LABEL_OPTIONAL)
    if kind is None:  # the shared timestamp field
        fd.type = _FDP.TYPE_MESSAGE
        fd.type_name = ".google.protobuf.Timestamp"
    elif kind in _SCALAR_TYPES:
        fd.type = _SCALAR_TYPES[kind]
    else:
        fd.type = _FDP.TYPE_MESSAGE
        fd.type_name = "." + kind.value


def file_descriptor_proto(channels: Sequence[Channel]) -> descriptor_pb2.FileDescriptorProto:
    """The one ``bench/telemetry.proto`` file describing every channel's message."""
    _validate(channels)
    fdp = descriptor_pb2.FileDescriptorProto(
        name=PROTO_FILE_NAME,
        package=PACKAGE,
        syntax="proto3",
        dependency=[timestamp_pb2.DESCRIPTOR.name],
    )
    for name, comps in ((_VECTOR3, "xyz"), (_QUATERNION, "xyzw")):
        m = fdp.message_type.add(name=name)
        for i, c in enumerate(comps, start=1):
            m.field.add(name=c, number=i, type=_FDP.TYPE_DOUBLE, label=_FDP.LABEL_OPTIONAL)
    for ch in channels:
        m = fdp.message_type.add(name=ch.message)
        _add_field(m, _TIMESTAMP_FIELD, 1, None)
        for i, f in enumerate(ch.fields, start=2):
            _add_field(m, f.name, i, f.kind)
    return fdp


@functools.lru_cache(maxsize=16)
def _build(channels: tuple[Channel, ...]) -> tuple[tuple[str, type], ...]:
    # A fresh pool per distinct channel list: building twice in one process (tests, a second
    # scenario with other channels) never collides with an earlier bench/telemetry.proto.
    pool = descriptor_pool.DescriptorPool()
    pool.AddSerializedFile(timestamp_pb2.DESCRIPTOR.serialized_pb)
    pool.Add(file_descriptor_proto(channels))
    return tuple(
        (
            ch.topic,
            message_factory.GetMessageClass(pool.FindMessageTypeByName(f"{PACKAGE}.{ch.message}")),
        )
        for ch in channels
    )


def build_messages(channels: Iterable[Channel]) -> dict[str, type]:
    """Compile the channels into protobuf message classes, keyed by topic.

    Classes are cached by the (frozen, hashable) channel declarations, so calling this twice
    with the same channels returns the same classes.
    """
    return dict(_build(tuple(channels)))


# --- filling messages ------------------------------------------------------------------------

_MSG_VEC3 = f"{PACKAGE}.{_VECTOR3}"
_MSG_QUAT = f"{PACKAGE}.{_QUATERNION}"


@functools.lru_cache(maxsize=256)
def _plan(msg_class: type) -> tuple[tuple[tuple[str, Callable[[Any, str], Any]], ...],
                                    frozenset[str]]:
    """(field name, converter to the constructor's value) for every field after the
    timestamp, read once per class."""
    plan = tuple((fd.name, _CONVERTERS[_kind_of(fd)]) for fd in msg_class.DESCRIPTOR.fields[1:])
    return plan, frozenset(name for name, _ in plan)


_GENERATED_SCALARS = {Kind.DOUBLE: "float", Kind.INT: "int", Kind.BOOL: "bool", Kind.STRING: "str"}


@functools.lru_cache(maxsize=256)
def _converter(msg_class: type) -> tuple[Callable[[Mapping[str, Any]], dict | None], int]:
    """(`fields`' conversion for this class as one generated function, its field count):
    the plan's converters written out in line (the same operations: ``tolist`` and
    ``float`` per component, ``float``/``int``/``bool``/``str``) at about half the plan's
    cost in the loop (7–8 µs a message against 11–18, docs/performance.md). It returns None
    where a value does not convert, for the plan to raise the error. Field names are
    identifiers (`_validate`), so the source is made of them and the kinds alone (the way
    `dataclasses` and `collections.namedtuple` build their methods)."""
    lines, items = ["def convert(values):", "    try:"], []
    for i, fd in enumerate(msg_class.DESCRIPTOR.fields[1:]):
        name, kind = fd.name, _kind_of(fd)
        lines.append(f"        v{i} = values[{name!r}]")
        if kind in (Kind.VEC3, Kind.QUAT):
            comps = "xyz" if kind is Kind.VEC3 else "wxyz"  # QUAT: [w, x, y, z] in, x y z w out
            lines.append(f"        {', '.join(f'{c}{i}' for c in comps)}, = "
                         f"v{i}.tolist() if hasattr(v{i}, 'tolist') else v{i}")
            items.append(f"{name!r}: {{{', '.join(f'{c!r}: float({c}{i})' for c in 'xyz')}"
                         + (f", 'w': float(w{i})}}" if kind is Kind.QUAT else "}"))
        else:
            items.append(f"{name!r}: {_GENERATED_SCALARS[kind]}(v{i})")
    lines += ["        return {" + ", ".join(items) + "}",
              "    except (KeyError, TypeError, ValueError):",
              "        return None"]
    namespace: dict[str, Any] = {}
    exec("\n".join(lines), namespace)  # noqa: S102 - source built from validated names
    return namespace["convert"], len(items)


def _kind_of(fd: Any) -> Kind:
    """A field descriptor's `Kind`."""
    if fd.message_type is None:
        return {fd.TYPE_DOUBLE: Kind.DOUBLE, fd.TYPE_INT64: Kind.INT, fd.TYPE_BOOL: Kind.BOOL,
                fd.TYPE_STRING: Kind.STRING}[fd.type]
    return {_MSG_VEC3: Kind.VEC3, _MSG_QUAT: Kind.QUAT}[fd.message_type.full_name]


def _vec3_fields(v: Any, name: str) -> dict[str, float]:
    try:
        x, y, z = v.tolist() if hasattr(v, "tolist") else v
    except ValueError:
        raise ValueError(f"field {name!r}: expected 3 components") from None
    return {"x": float(x), "y": float(y), "z": float(z)}


def _quat_fields(v: Any, name: str) -> dict[str, float]:
    try:
        return quat_wxyz_fields(v)
    except ValueError:
        raise ValueError(f"field {name!r}: expected 4 components [w, x, y, z]") from None


_CONVERTERS: dict[Kind, Callable[[Any, str], Any]] = {
    Kind.DOUBLE: lambda v, name: float(v),
    Kind.VEC3: _vec3_fields,
    Kind.QUAT: _quat_fields,
    Kind.INT: lambda v, name: int(v),
    Kind.BOOL: lambda v, name: bool(v),
    Kind.STRING: lambda v, name: str(v),
}


def quat_wxyz_fields(q_wxyz: Sequence[float]) -> dict[str, float]:
    """The scalar-last ``{x, y, z, w}`` fields of a scalar-first ``[w, x, y, z]`` quaternion:
    the one place where the bench's convention meets the wire format (ValueError unless
    there are four components)."""
    w, x, y, z = q_wxyz.tolist() if hasattr(q_wxyz, "tolist") else q_wxyz
    return {"x": float(x), "y": float(y), "z": float(z), "w": float(w)}


def quat_wxyz_to_msg(q_wxyz: Sequence[float], msg: Any) -> Any:
    """Set a scalar-last ``{x, y, z, w}`` quaternion message from scalar-first ``[w, x, y, z]``
    (`quat_wxyz_fields`); works for ``bench.Quaternion`` and ``foxglove.Quaternion`` alike.
    """
    f = quat_wxyz_fields(q_wxyz)
    msg.x = f["x"]
    msg.y = f["y"]
    msg.z = f["z"]
    msg.w = f["w"]
    return msg


def quat_msg_to_wxyz(msg: Any) -> tuple[float, float, float, float]:
    """``(w, x, y, z)`` from a scalar-last ``{x, y, z, w}`` quaternion message."""
    return (msg.w, msg.x, msg.y, msg.z)


def fill(msg_class: type, t_unix_ns: int, values: Mapping[str, Any]) -> Any:
    """A new ``msg_class`` message at ``t_unix_ns`` (simulated UTC) with every field set.

    ``values`` must hold exactly the declared fields: floats for DOUBLE, ints, bools, strings,
    length-3 arrays for VEC3 and scalar-first ``[w, x, y, z]`` arrays for QUAT. Missing or
    unknown names raise KeyError (a misspelt field must not vanish silently).
    ``build(msg_class, t, fields(msg_class, values))``.
    """
    return build(msg_class, t_unix_ns, fields(msg_class, values))


def fields(msg_class: type, values: Mapping[str, Any]) -> dict[str, Any]:
    """`fill`'s checks and conversions: the constructor's keyword arguments (Python numbers,
    strings and dicts of them, so later changes to the arrays in ``values`` do not reach
    them). Through the class's generated converter (`_converter`), and where that fails
    through the field-by-field plan, which says what is wrong."""
    convert, n_fields = _converter(msg_class)
    if len(values) == n_fields:
        kwargs = convert(values)
        if kwargs is not None:
            return kwargs
    plan, names = _plan(msg_class)
    if len(values) != len(names) or not names.issuperset(values):
        missing = sorted(names.difference(values))
        unknown = sorted(set(values).difference(names))
        raise KeyError(
            f"{msg_class.DESCRIPTOR.full_name}: missing fields {missing}, unknown fields {unknown}"
        )
    return {name: convert(values[name], name) for name, convert in plan}


def build(msg_class: type, t_unix_ns: int, kwargs: Mapping[str, Any]) -> Any:
    """The message from `fields`' output. One constructor call with every field (sub-messages
    as dicts): the same message as setting the fields one by one, at less than half the
    cost."""
    t = int(t_unix_ns)
    return msg_class(timestamp={"seconds": t // _NS_PER_S, "nanos": t % _NS_PER_S}, **kwargs)


# --- documentation ---------------------------------------------------------------------------

_TYPE_NAMES = {
    Kind.DOUBLE: "double",
    Kind.INT: "int64",
    Kind.BOOL: "bool",
    Kind.STRING: "string",
    Kind.VEC3: "Vector3 (x, y, z)",
    Kind.QUAT: "Quaternion (x, y, z, w)",
}


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ") if text else "—"


def describe_markdown(channels: Iterable[Channel]) -> str:
    """One Markdown section with a table (field, type, frame, unit, doc) per channel."""
    out: list[str] = []
    for ch in channels:
        out.append(f"### `{ch.topic}` — `{PACKAGE}.{ch.message}`\n")
        if ch.doc:
            out.append(f"{ch.doc}\n")
        out.append("| field | type | frame | unit | doc |")
        out.append("|---|---|---|---|---|")
        out.append(
            f"| `{_TIMESTAMP_FIELD}` | google.protobuf.Timestamp | — | UTC | "
            "simulated instant (same as the MCAP log time) |"
        )
        for f in ch.fields:
            doc = f.doc
            if f.kind is Kind.QUAT:
                doc = (doc + "; " if doc else "") + "given to the writer scalar-first [w, x, y, z]"
            out.append(
                f"| `{f.name}` | {_TYPE_NAMES[f.kind]} | {_cell(f.frame)} | {_cell(f.unit)} "
                f"| {_cell(doc)} |"
            )
        out.append("")
    return "\n".join(out)
