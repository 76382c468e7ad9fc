"""Field specifications of the wire messages, and the checks that turn decoded MessagePack into them.

Every message field is declared once, with ``dataclasses.field(metadata={"wire": Spec})``; the
same ``Spec`` drives (1) validation on decode (type, shape, dtype, finite numbers, ranges),
(2) encoding to plain MessagePack values, and (3) the language-neutral schema files in
``messages/`` (``footfall.msg.schema`` writes them and a test checks they have not drifted).

Nothing here imports msgpack or zmq: these are plain Python values in and typed values out.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from footfall.errors import MessageError

INT64_MIN = -(2**63)
INT64_MAX = 2**63 - 1
UINT64_MAX = 2**64 - 1

# Bounds on what one message may make us allocate (a hostile length field must not cost memory).
MAX_STR_LEN = 4096
MAX_LIST_LEN = 100_000
MAX_ARRAY_ELEMENTS = 16_000_000
MAX_ARRAY_DIMS = 4

ARRAY_DTYPES = ("<f8", "<f4", "<u8", "<i8", "<u4", "<i4", "|u1")


class InvalidMessage(MessageError):
    """A message failed to decode or validate.

    ``field`` is a dotted path (``steps[3].s_m``), ``code`` a short cause used to count and
    report each distinct problem once (``not_finite``, ``range``, ``shape``, ...).
    """

    def __init__(self, field: str, code: str, reason: str, *, topic: str = "") -> None:
        self.field = field
        self.code = code
        self.reason = reason
        self.topic = topic
        where = f"topic {topic!r} " if topic else ""
        super().__init__(f"{where}field {field or '<message>'}: {reason}")

    def with_topic(self, topic: str) -> "InvalidMessage":
        return InvalidMessage(self.field, self.code, self.reason, topic=topic)


def _fail(path: str, code: str, reason: str) -> InvalidMessage:
    return InvalidMessage(path, code, reason)


def _describe(value: object) -> str:
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


@dataclass(frozen=True, slots=True, kw_only=True)
class Spec:
    """How one field looks on the wire.

    ``kind``: bool | int | float | str | array | list | struct.  For ``array``: allowed
    little-endian ``dtypes`` and ``shape`` (``None`` = any length along that axis).  For
    ``list``: ``items`` is a kind name (``str``/``int``) or a struct class name.  ``nullable``
    allows ``nil`` (Python ``None``).
    """

    kind: str
    doc: str = ""
    unit: str = ""
    minimum: float | None = None
    maximum: float | None = None
    exclusive_minimum: bool = False
    enum: tuple[str, ...] = ()
    max_len: int | None = None
    dtypes: tuple[str, ...] = ()
    shape: tuple[int | None, ...] = ()
    min_rows: int = 0
    items: str = ""
    nullable: bool = False

    def as_schema(self) -> dict[str, Any]:
        """The language-neutral description of this field (for ``messages/*.json``)."""
        out: dict[str, Any] = {"type": self.kind}
        if self.unit:
            out["unit"] = self.unit
        if self.minimum is not None:
            out["exclusive_minimum" if self.exclusive_minimum else "minimum"] = self.minimum
        if self.maximum is not None:
            out["maximum"] = self.maximum
        if self.enum:
            out["enum"] = list(self.enum)
        if self.max_len is not None:
            out["max_len"] = self.max_len
        if self.kind == "array":
            out["dtype"] = list(self.dtypes)
            out["shape"] = [-1 if d is None else d for d in self.shape]
            if self.min_rows:
                out["min_rows"] = self.min_rows
        if self.items:
            out["items"] = self.items
        if self.nullable:
            out["nullable"] = True
        if self.doc:
            out["doc"] = self.doc
        return out


# ---------------------------------------------------------------- checkers (wire value -> python value)

Checker = Callable[[Any, str], Any]


def _check_bool(spec: Spec) -> Checker:
    def check(v: Any, path: str) -> bool:
        if v is True or v is False:
            return v
        raise _fail(path, "type", f"expected a bool, got {_describe(v)}")
    return check


def _check_int(spec: Spec) -> Checker:
    lo = INT64_MIN if spec.minimum is None else int(spec.minimum)
    hi = UINT64_MAX if spec.maximum is None else int(spec.maximum)

    def check(v: Any, path: str) -> int:
        if type(v) is not int:
            raise _fail(path, "type", f"expected an integer, got {_describe(v)}")
        if not lo <= v <= hi:
            raise _fail(path, "range", f"{v} is outside [{lo}, {hi}]")
        return v
    return check


def _check_float(spec: Spec) -> Checker:
    lo, hi, excl, nullable = spec.minimum, spec.maximum, spec.exclusive_minimum, spec.nullable
    isfinite = math.isfinite

    def check(v: Any, path: str) -> float | None:
        t = type(v)
        if t is not float:
            if t is int:
                v = float(v)
            elif v is None and nullable:
                return None
            else:
                raise _fail(path, "type", f"expected a number, got {_describe(v)}")
        if not isfinite(v):
            raise _fail(path, "not_finite", f"{v} is not finite")
        if lo is not None and (v <= lo if excl else v < lo):
            raise _fail(path, "range", f"{v} is below the minimum {lo}{' (exclusive)' if excl else ''}")
        if hi is not None and v > hi:
            raise _fail(path, "range", f"{v} is above the maximum {hi}")
        return v
    return check


def _check_str(spec: Spec) -> Checker:
    max_len = spec.max_len or MAX_STR_LEN
    enum = frozenset(spec.enum)

    def check(v: Any, path: str) -> str:
        if type(v) is not str:
            raise _fail(path, "type", f"expected a string, got {_describe(v)}")
        if len(v) > max_len:
            raise _fail(path, "too_long", f"string of {len(v)} characters exceeds {max_len}")
        if enum and v not in enum:
            raise _fail(path, "enum", f"{_describe(v)} is not one of {sorted(enum)}")
        return v
    return check


def _check_array(spec: Spec) -> Checker:
    dtypes = {d: np.dtype(d) for d in spec.dtypes}
    want = spec.shape
    rank = len(want)
    min_rows = spec.min_rows

    def check(v: Any, path: str) -> np.ndarray:
        if type(v) is not dict:
            raise _fail(path, "type", "expected an array map {dtype, shape, data}")
        try:
            dt_name, shape, data = v["dtype"], v["shape"], v["data"]
        except KeyError as exc:
            raise _fail(path, "array", f"array map lacks {exc.args[0]!r}") from None
        dt = dtypes.get(dt_name) if type(dt_name) is str else None
        if dt is None:
            raise _fail(path, "dtype", f"dtype {_describe(dt_name)} is not one of {list(dtypes)}")
        if type(shape) is not list or len(shape) != rank:
            raise _fail(path, "shape", f"expected a shape of rank {rank}, got {_describe(shape)}")
        count = 1
        for got, expected in zip(shape, want):
            if type(got) is not int or got < 0 or (expected is not None and got != expected):
                raise _fail(path, "shape", f"shape {shape} does not match {list(want)}")
            count *= got
        if count > MAX_ARRAY_ELEMENTS:
            raise _fail(path, "too_large", f"{count} elements exceeds {MAX_ARRAY_ELEMENTS}")
        if rank and shape[0] < min_rows:
            raise _fail(path, "shape", f"needs at least {min_rows} rows, got {shape[0]}")
        if type(data) is not bytes or len(data) != count * dt.itemsize:
            size = len(data) if isinstance(data, (bytes, bytearray)) else _describe(data)
            raise _fail(path, "size", f"data has {size} bytes, shape {shape} of {dt_name} needs "
                                      f"{count * dt.itemsize}")
        arr = np.frombuffer(data, dtype=dt).reshape(shape)
        if dt.kind == "f" and count and not np.isfinite(arr).all():
            flat = int(np.argmax(~np.isfinite(arr.reshape(-1))))
            raise _fail(path, "not_finite", f"element {flat} is not finite")
        return arr
    return check


def _check_list(spec: Spec, struct_lookup: Callable[[str], type]) -> Checker:
    max_len = spec.max_len or MAX_LIST_LEN
    kind = spec.items
    if kind == "str":
        inner = _check_str(Spec(kind="str", max_len=256))
    elif kind == "int":
        inner = _check_int(Spec(kind="int", minimum=INT64_MIN, maximum=INT64_MAX))
    elif kind == "bool":
        inner = _check_bool(spec)
    else:
        inner = None

    def check(v: Any, path: str) -> tuple:
        if type(v) is not list:
            raise _fail(path, "type", f"expected a list, got {_describe(v)}")
        if len(v) > max_len:
            raise _fail(path, "too_long", f"list of {len(v)} items exceeds {max_len}")
        if inner is not None:
            return tuple(inner(x, f"{path}[{i}]") for i, x in enumerate(v))
        cls = struct_lookup(kind)
        return tuple(from_wire(cls, x, f"{path}[{i}]") for i, x in enumerate(v))
    return check


def make_checker(spec: Spec, struct_lookup: Callable[[str], type]) -> Checker:
    if spec.kind == "bool":
        return _check_bool(spec)
    if spec.kind == "int":
        return _check_int(spec)
    if spec.kind == "float":
        return _check_float(spec)
    if spec.kind == "str":
        return _check_str(spec)
    if spec.kind == "array":
        return _check_array(spec)
    if spec.kind == "list":
        return _check_list(spec, struct_lookup)
    if spec.kind == "struct":
        def check(v: Any, path: str) -> Any:
            return from_wire(struct_lookup(spec.items), v, path)
        return check
    raise ValueError(f"unknown wire kind {spec.kind!r}")


# ---------------------------------------------------------------- per-class tables

@dataclass(frozen=True, slots=True)
class FieldInfo:
    name: str
    spec: Spec
    required: bool
    default: Any
    check: Checker


_TABLES: dict[type, tuple[FieldInfo, ...]] = {}
_STRUCTS: dict[str, type] = {}


def register_struct(cls: type) -> type:
    """Class decorator: make ``cls`` usable as a nested struct / message by its wire name."""
    _STRUCTS[getattr(cls, "WIRE_NAME", cls.__name__)] = cls
    return cls


def _lookup(name: str) -> type:
    return _STRUCTS[name]


def field_table(cls: type) -> tuple[FieldInfo, ...]:
    """The wire fields of a message class, in declaration order (built once, cached)."""
    table = _TABLES.get(cls)
    if table is None:
        rows = []
        for f in dataclasses.fields(cls):
            spec = f.metadata.get("wire")
            if spec is None:
                continue
            required = f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
            default = f.default_factory() if f.default_factory is not dataclasses.MISSING else f.default
            rows.append(FieldInfo(f.name, spec, required, default, make_checker(spec, _lookup)))
        table = tuple(rows)
        _TABLES[cls] = table
    return table


_ENCODERS: dict[type, Callable[[Any], dict[str, Any]]] = {}


def to_wire(obj: Any) -> dict[str, Any]:
    """A message or struct as a plain map of MessagePack-ready values (header excluded)."""
    encoder = _ENCODERS.get(type(obj))
    if encoder is None:
        from footfall.msg.fastpath import compile_encoder
        encoder = _ENCODERS[type(obj)] = compile_encoder(type(obj))
    return encoder(obj)


_DECODERS: dict[type, Callable[[Any, str, Any], Any]] = {}


def from_wire(cls: type, obj: Any, path: str = "", header: Any = None) -> Any:
    """Validate a decoded map and build ``cls``; raises ``InvalidMessage`` naming the field.

    Missing fields that have defaults take them (schema evolution: fields are only added, at the
    end, with defaults); unknown keys are ignored so that old readers accept newer writers.
    ``header`` fills the ``header`` field of message classes.  Runs the generated decoder of
    footfall.msg.fastpath, which defers to ``from_wire_reference`` whenever in doubt.
    """
    return decoder_for(cls)(obj, path, header)


def decoder_for(cls: type) -> Callable[[Any, str, Any], Any]:
    """The generated ``decode(obj, path, header)`` of ``cls`` (compiled once, on first use)."""
    decoder = _DECODERS.get(cls)
    if decoder is None:
        from footfall.msg.fastpath import compile_decoder
        decoder = _DECODERS[cls] = compile_decoder(cls)
    return decoder


def from_wire_reference(cls: type, obj: Any, path: str = "", header: Any = None) -> Any:
    """The reference decoder: one checker call per field, the authority on what is valid."""
    if type(obj) is not dict:
        raise _fail(path, "type", f"expected a map for {cls.__name__}, got {_describe(obj)}")
    kwargs = {} if header is None else {"header": header}
    prefix = f"{path}." if path else ""
    for row in field_table(cls):
        value = obj.get(row.name, dataclasses.MISSING)
        if value is dataclasses.MISSING:
            if row.required:
                raise _fail(prefix + row.name, "missing", "required field is missing")
            kwargs[row.name] = row.default
            continue
        kwargs[row.name] = row.check(value, prefix + row.name)
    out = cls(**kwargs)
    check = getattr(out, "check", None)
    if check is not None:
        try:
            check()
        except InvalidMessage as exc:
            raise _fail(prefix + exc.field, exc.code, exc.reason) from None
    return out


def cross_check(ok: bool, field: str, code: str, reason: str) -> None:
    """For ``check()`` methods of message classes: raise ``InvalidMessage`` unless ``ok``."""
    if not ok:
        raise InvalidMessage(field, code, reason)
