"""A small typed-table parser: dataclass fields that know their TOML key, unit and range.

Each field of a schema dataclass carries `key(...)` metadata: the key name in the file (with
its unit, e.g. ``altitude_km``), the factor to SI, and the allowed range. `parse_table` checks
every key of a TOML table against the dataclass and raises `ScenarioError` naming the file, the
key path and what was expected; it never lets a Python error escape for any TOML input.
"""

import dataclasses
import datetime
import enum
import json
import math
import types
import typing
from dataclasses import MISSING, dataclass, field
from typing import Any

from bench.scenario.errors import ScenarioError


@dataclass(frozen=True)
class Key:
    name: str  # key in the file
    scale: float = 1.0  # file value * scale = SI value stored in the dataclass
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False  # lo < x instead of lo <= x
    hi_open: bool = False
    choices: tuple[str, ...] = ()
    length: int | None = None  # for vectors
    doc: str = ""


def key(name, default=MISSING, *, default_factory=MISSING, **kw) -> Any:
    """A dataclass field read from TOML key `name` (see `Key` for the options)."""
    meta = {"key": Key(name, **kw)}
    if default_factory is not MISSING:
        return field(default_factory=default_factory, metadata=meta)
    return field(default=default, metadata=meta)


def _type_name(tp) -> str:
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        return _type_name(args[0]) if len(args) == 1 else " or ".join(map(_type_name, args))
    if tp is float:
        return "a number"
    if tp is int:
        return "an integer"
    if tp is bool:
        return "true or false"
    if tp is str:
        return "a string"
    if tp is typing.Any:
        return "any value"
    if origin is tuple:
        args = typing.get_args(tp)
        item = {float: "numbers", int: "integers", str: "strings", bool: "booleans"}.get(
            args[0] if args else None, "values")
        return f"an array of {item}" if not args or args[-1] is Ellipsis else \
            f"an array of {len(args)} {item}"
    if origin is list:
        args = typing.get_args(tp)
        return "an array of tables" if args and dataclasses.is_dataclass(args[0]) else \
            "an array"
    if origin is dict or tp is dict:
        return "a table"
    if dataclasses.is_dataclass(tp):
        return "a table"
    return str(tp)


def _range_text(k: Key) -> str:
    lo = "" if k.lo is None else f"{k.lo:g} {'<' if k.lo_open else '<='} "
    hi = "" if k.hi is None else f" {'<' if k.hi_open else '<='} {k.hi:g}"
    return f"{lo}x{hi}"


def _show(raw, limit: int = 60) -> str:
    """repr of a file value for a message: one line, cut to `limit` characters."""
    text = repr(raw)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _number(raw, k: Key, file: str, path: str, integer: bool = False) -> float:
    if isinstance(raw, bool) or not isinstance(raw, (int, float)):
        raise ScenarioError(file, path, f"expected {'an integer' if integer else 'a number'}, "
                                        f"got {type(raw).__name__} {_show(raw)}")
    if integer and not isinstance(raw, int):
        raise ScenarioError(file, path, f"expected an integer, got {_show(raw)}")
    if not integer:
        try:  # TOML integers are unbounded: 10**400 has no float
            raw = float(raw)
        except OverflowError:
            raise ScenarioError(file, path, f"expected a finite number, got {_show(raw)}") from None
        if not math.isfinite(raw):
            raise ScenarioError(file, path, f"expected a finite number, got {raw!r}")
    bad = (k.lo is not None and (raw <= k.lo if k.lo_open else raw < k.lo)) or \
          (k.hi is not None and (raw >= k.hi if k.hi_open else raw > k.hi))
    if bad:
        raise ScenarioError(file, path, f"expected {_range_text(k)}, got {_show(raw)}")
    return raw


def _value(tp, raw, k: Key, file: str, path: str):
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        return _value(args[0], raw, k, file, path)
    if isinstance(tp, type) and issubclass(tp, enum.Enum):
        names = {str(m.value).lower(): m for m in tp} | {m.name.lower(): m for m in tp}
        if not isinstance(raw, str) or raw.lower() not in names:
            raise ScenarioError(file, path, f"expected one of {', '.join(str(m.value) for m in tp)}"
                                            f"; got {_show(raw)}")
        return names[raw.lower()]
    if tp is bool:
        if not isinstance(raw, bool):
            raise ScenarioError(file, path, f"expected true or false, got {raw!r}")
        return raw
    if tp is int:
        return int(_number(raw, k, file, path, integer=True))
    if tp is float:
        si = _number(raw, k, file, path) * k.scale
        if not math.isfinite(si):  # e.g. 1e306 km
            raise ScenarioError(file, path, f"expected a finite number, got {_show(raw)} "
                                            "(overflows in SI units)")
        return si
    if tp is str:
        if isinstance(raw, (datetime.date, datetime.time)):  # TOML date-times are not strings
            raise ScenarioError(file, path, f"expected a string; quote the date-time: "
                                            f"\"{raw.isoformat()}\"")
        if not isinstance(raw, str):
            raise ScenarioError(file, path, f"expected a string, got {_show(raw)}")
        if k.choices and raw not in k.choices:
            raise ScenarioError(file, path, f"expected one of {', '.join(k.choices)}; "
                                            f"got {_show(raw)}")
        return raw
    if origin is tuple:
        args = typing.get_args(tp)
        item = args[0]
        if not isinstance(raw, list):
            raise ScenarioError(file, path, f"expected an array, got {_show(raw)}")
        n = k.length if k.length is not None else (len(args) if args[-1] is not Ellipsis else None)
        if n is not None and len(raw) != n:
            raise ScenarioError(file, path, f"expected an array of {n} values, got {len(raw)}")
        return tuple(_value(item, v, k, file, f"{path}[{i}]") for i, v in enumerate(raw))
    if origin is list:
        (item,) = typing.get_args(tp)
        if not isinstance(raw, list):
            raise ScenarioError(file, path, f"expected an array of tables, got {_show(raw)}")
        return [_value(item, v, k, file, f"{path}[{i}]") for i, v in enumerate(raw)]
    if origin is dict or tp is dict:
        if not isinstance(raw, dict):
            raise ScenarioError(file, path, f"expected a table, got {_show(raw)}")
        return dict(raw)
    if tp is typing.Any:
        return raw
    if dataclasses.is_dataclass(tp):
        return parse_table(tp, raw, file, path)
    raise TypeError(f"unsupported schema type {tp}")  # a schema bug, not an input error


def _key_text(name: str) -> str:
    """A TOML key as written in a key path: bare if it can be, else quoted (``""``)."""
    if name and all(c.isascii() and (c.isalnum() or c in "_-") for c in name):
        return name
    return json.dumps(name, ensure_ascii=False)  # TOML basic-string escapes are JSON's


# A plain dataclass field named with an SI unit suffix is read from the file under the
# engineer's unit (e.g. field noise_T <- file key noise_nT): SI suffix -> (file suffix, scale).
FILE_UNITS = {
    "_T": ("_nT", 1e-9),
    "_rad": ("_deg", math.pi / 180.0),
    "_radps": ("_deg_s", math.pi / 180.0),
}


def key_of(f: dataclasses.Field, cls=None) -> Key:
    """The field's `key(...)` metadata; a plain dataclass field is read from its own name, with
    the unit suffix of `FILE_UNITS` swapped for the file's unit, unless the class maps the
    field to a file key itself (``FILE_KEYS = {field: (file_key, scale)}``)."""
    k = f.metadata.get("key")
    if isinstance(k, Key):
        return k
    own = getattr(cls, "FILE_KEYS", {}).get(f.name)
    if own is not None:
        return Key(own[0], scale=own[1])
    for si, (unit, scale) in FILE_UNITS.items():
        if f.name.endswith(si) and not f.name[: -len(si)].endswith("_per"):  # not "N m per rad"
            return Key(f.name[: -len(si)] + unit, scale=scale)
    return Key(f.name)


def parse_table(cls, raw, file: str, path: str = ""):
    """Build dataclass `cls` from TOML table `raw`, converting units, checking every key.

    Fields declared with `key(...)` get its name, unit scale and range; plain dataclass
    fields (e.g. a flight software's own ``Config``) are read from their field name.
    """
    where = path or "(top level)"
    if not isinstance(raw, dict):
        raise ScenarioError(file, where, f"expected a table, got {_show(raw)}")
    hints = typing.get_type_hints(cls)
    by_key = {key_of(f, cls).name: f for f in dataclasses.fields(cls) if f.init}
    for name in raw:
        if name not in by_key:
            sub = f"{path}.{_key_text(name)}" if path else _key_text(name)
            raise ScenarioError(file, sub, f"unknown key; expected one of: {', '.join(by_key)}")
    values = {}
    for name, f in by_key.items():
        sub = f"{path}.{name}" if path else name
        if name in raw:
            values[f.name] = _value(hints[f.name], raw[name], key_of(f, cls), file, sub)
        elif f.default is MISSING and f.default_factory is MISSING:
            raise ScenarioError(file, sub, f"missing required key ({_type_name(hints[f.name])})")
    try:
        return cls(**values)
    except (ValueError, TypeError) as exc:  # a config's own __post_init__ validation
        raise ScenarioError(file, where, f"expected a consistent table ({exc})") from None


def _file_units(value, scale: float):
    """A default as written in the file: SI value / scale, numbers shown with :g."""
    if value is None:
        return "(not set)"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, (int, float)):
        return f"{value / scale:g}" if scale != 1.0 else f"{value:g}"
    if isinstance(value, (tuple, list)):
        return "[" + ", ".join(_file_units(v, scale) for v in value) + "]"
    if isinstance(value, dict):
        return "{}" if not value else repr(value)
    return repr(value)


def describe(cls, prefix: str = "") -> list[tuple[str, str, str, str]]:
    """(key path, type, default/range, doc) rows for the documentation of a schema.

    Defaults and ranges are in the file's units (the unit is in the key name), not SI.

    >>> from bench.scenario.schema import Orbit
    >>> [r[2] for r in describe(Orbit) if r[0] == "inclination_deg"]
    ['0; 0 <= x <= 180']
    """
    rows = []
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        k = key_of(f, cls)
        tp = hints[f.name]
        path = f"{prefix}{k.name}"
        if typing.get_origin(tp) is list and dataclasses.is_dataclass(typing.get_args(tp)[0]):
            rows.extend(describe(typing.get_args(tp)[0], path + "[]."))
            continue
        inner = [a for a in typing.get_args(tp) if a is not type(None)] or [tp]
        if len(inner) == 1 and dataclasses.is_dataclass(inner[0]):  # a (possibly optional) table
            rows.extend(describe(inner[0], path + "."))
            continue
        if f.default is MISSING and f.default_factory is MISSING:
            default = "required"
        else:
            value = f.default if f.default is not MISSING else f.default_factory()
            default = _file_units(value, k.scale)
        rng = _range_text(k) if (k.lo is not None or k.hi is not None) else ""
        rng = " | ".join(k.choices) if k.choices else rng
        rows.append((path, _type_name(tp), f"{default}; {rng}" if rng else default, k.doc))
    return rows
