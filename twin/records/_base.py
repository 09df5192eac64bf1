"""Base machinery for records: frozen dataclasses with JSON round trip and a schema tag.

A record class sets ``SCHEMA = "twin.<name>/<version>"``.  :meth:`Record.to_dict` gives
plain JSON types (tuples become lists, nested records become dicts, enums their value,
numpy arrays lists); :meth:`Record.from_dict` checks the schema tag and rebuilds the
record, turning lists back into tuples and nested dicts into records by the field's type
annotation.  Records are immutable: use :func:`dataclasses.replace` to derive new ones.
"""

from __future__ import annotations

import dataclasses
import enum
import json
import types
import typing
from pathlib import Path
from typing import Any, ClassVar, TypeVar

from twin.errors import RecordError

__all__ = ["Record", "to_jsonable", "compact_json", "write_json_atomic", "read_json"]

R = TypeVar("R", bound="Record")

_HINTS: dict[type, tuple[dict[str, Any], tuple[str, ...]]] = {}


def _hints(cls: type) -> tuple[dict[str, Any], tuple[str, ...]]:
    """Resolved field type hints and field names of a record class (cached: resolving
    hints costs about a millisecond, and stages read thousands of records)."""
    got = _HINTS.get(cls)
    if got is None:
        got = (typing.get_type_hints(cls), tuple(f.name for f in dataclasses.fields(cls)))
        _HINTS[cls] = got
    return got


def to_jsonable(value: Any) -> Any:
    """Convert ``value`` (records, tuples, enums, numpy scalars/arrays) to JSON types."""
    t = type(value)
    if t is float:
        return None if value != value else value  # NaN is not JSON
    if t is int or t is str or t is bool or value is None:
        return value
    if t is tuple or t is list:  # the bulk of a record (vertex lists): plain items inline
        out = []
        for v in value:
            tv = type(v)
            if tv is float:
                out.append(None if v != v else v)
            elif tv is int or tv is str or tv is bool or v is None:
                out.append(v)
            else:
                out.append(to_jsonable(v))
        return out
    if isinstance(value, Record):
        return value.to_dict()
    if isinstance(value, enum.Enum):
        return value.value
    if isinstance(value, dict):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_jsonable(v) for v in value]
    if hasattr(value, "tolist"):  # numpy array or scalar, without importing numpy
        return to_jsonable(value.tolist())
    if isinstance(value, float) and value != value:  # NaN is not JSON
        return None
    return value


def _from_jsonable(tp: Any, value: Any, ctx: str) -> Any:
    """Rebuild a value of annotated type ``tp`` from its JSON form."""
    if value is None:
        return None
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if origin in (typing.Union, types.UnionType):
        non_none = [a for a in args if a is not type(None)]
        if len(non_none) == 1:
            return _from_jsonable(non_none[0], value, ctx)
        for a in non_none:  # first type that accepts the value
            try:
                return _from_jsonable(a, value, ctx)
            except (TypeError, ValueError, RecordError):
                continue
        return value
    if isinstance(tp, type) and issubclass(tp, Record):
        if not isinstance(value, dict):
            raise RecordError(f"{ctx}: expected an object for {tp.__name__}, got {value!r}")
        return tp.from_dict(value)
    if isinstance(tp, type) and issubclass(tp, enum.Enum):
        try:
            return tp(value)
        except ValueError:
            valid = ", ".join(repr(m.value) for m in tp)
            raise RecordError(f"{ctx}: {value!r} is not one of {valid}") from None
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise RecordError(f"{ctx}: expected a list, got {value!r}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_from_jsonable(args[0], v, ctx) for v in value)
        if args:
            if len(args) != len(value):
                raise RecordError(f"{ctx}: expected {len(args)} values, got {len(value)}")
            return tuple(_from_jsonable(a, v, ctx) for a, v in zip(args, value))
        return tuple(value)
    if origin is list:
        return [_from_jsonable(args[0], v, ctx) for v in value] if args else list(value)
    if origin is dict:
        vt = args[1] if len(args) == 2 else Any
        return {k: _from_jsonable(vt, v, ctx) for k, v in value.items()}
    if tp is float and isinstance(value, (int, float)) and not isinstance(value, bool):
        return float(value)
    return value


class Record:
    """Mixin for frozen dataclass records with a schema tag and JSON round trip."""

    SCHEMA: ClassVar[str] = ""

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON dict of this record, with ``"schema"`` first."""
        out: dict[str, Any] = {"schema": self.SCHEMA}
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            out[f.name] = to_jsonable(getattr(self, f.name))
        return out

    @classmethod
    def from_dict(cls: type[R], data: dict[str, Any]) -> R:
        """Rebuild from :meth:`to_dict` output; refuses a foreign schema or unknown fields."""
        if not isinstance(data, dict):
            raise RecordError(f"{cls.__name__}: expected a JSON object, got {type(data).__name__}")
        schema = data.get("schema", cls.SCHEMA)
        if schema != cls.SCHEMA:
            raise RecordError(
                f"{cls.__name__}: schema {schema!r} is not supported (expected {cls.SCHEMA!r})"
            )
        hints, names = _hints(cls)
        unknown = set(data) - set(names) - {"schema"}
        if unknown:
            raise RecordError(
                f"{cls.__name__}: unknown field(s) {sorted(unknown)}; valid fields are {sorted(names)}"
            )
        kwargs = {}
        for name in names:
            if name in data:
                kwargs[name] = _from_jsonable(hints[name], data[name], f"{cls.__name__}.{name}")
        try:
            return cls(**kwargs)
        except TypeError as exc:
            raise RecordError(f"{cls.__name__}: {exc}") from None

    def to_json(self, **kw: Any) -> str:
        return json.dumps(self.to_dict(), **kw)

    @classmethod
    def from_json(cls: type[R], text: str) -> R:
        try:
            return cls.from_dict(json.loads(text))
        except json.JSONDecodeError as exc:
            raise RecordError(f"{cls.__name__}: malformed JSON at line {exc.lineno}: {exc.msg}") from None


_PLAIN = (tuple, list, float, int, str, bool, type(None))


def _shallow(rec: Record, schema: bool = True, bare: tuple[str, ...] = ()) -> dict[str, Any]:
    """``rec``'s fields as they are (tuples, numbers, nested records) for the C encoder;
    other values (dicts, enums, numpy arrays) converted by :func:`to_jsonable`; the nested
    records of the fields in ``bare`` without their schema tag."""
    out: dict[str, Any] = {"schema": rec.SCHEMA} if schema else {}
    for name in _hints(type(rec))[1]:
        v = getattr(rec, name)
        if name in bare:
            v = [_shallow(r, schema=False) if isinstance(r, Record) else r for r in v]
        elif not isinstance(v, _PLAIN) and not isinstance(v, Record):
            v = to_jsonable(v)
        out[name] = v
    return out


def _default(o: Any) -> Any:
    if isinstance(o, Record):
        return _shallow(o) if type(o).to_dict is Record.to_dict else o.to_dict()
    return to_jsonable(o)


def compact_json(rec: Record, bare: tuple[str, ...] = ()) -> str:
    """Compact JSON text of ``rec``: the same text as ``json.dumps(rec.to_dict(),
    separators=(",", ":"))``, about 3x faster (the C encoder walks the record's tuples
    itself instead of :func:`to_jsonable` copying them into lists first).

    ``bare``: fields whose nested records go without their schema tag (a record class
    whose ``to_dict`` drops them, as ``FormFound.pieces``); a class that overrides
    ``to_dict`` otherwise goes through its ``to_dict``.  NaN anywhere: the slow path
    (NaN becomes ``null`` there).  Dicts inside tuples must have string keys (the C
    encoder writes ``True`` as ``true``, ``str()`` as ``True``).
    """
    if type(rec).to_dict is not Record.to_dict and not bare:
        return json.dumps(rec.to_dict(), separators=(",", ":"))
    try:
        return json.dumps(_shallow(rec, bare=bare), separators=(",", ":"), allow_nan=False, default=_default)
    except ValueError:  # NaN: null, as to_jsonable writes it
        return json.dumps(rec.to_dict(), separators=(",", ":"))


def write_json_atomic(path: str | Path, data: Any, indent: int | None = 1) -> Path:
    """Write ``data`` as JSON to ``path`` via a temporary file and rename (never half-written)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(json.dumps(to_jsonable(data), indent=indent) + "\n")
    tmp.replace(path)
    return path


def read_json(path: str | Path) -> Any:
    """Read a JSON file; a missing file or malformed JSON is a :class:`RecordError` naming it."""
    path = Path(path)
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise RecordError(f"{path}: no such file") from None
    except OSError as exc:
        raise RecordError(f"{path}: cannot read ({exc.strerror})") from None
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise RecordError(f"{path}:{exc.lineno}: malformed JSON: {exc.msg}") from None
