"""Messages as JSON-ready values and back (``footfall topic echo --json`` / ``topic pub``).

Arrays become nested lists; JSON input is converted to the wire form and then validated exactly
like a received message, so ``topic pub`` rejects what a node would reject, naming the field.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from footfall.msg.spec import InvalidMessage, Spec, field_table, from_wire
from footfall.msg.types import Header


def to_jsonable(msg: Any, *, header: bool = True) -> dict[str, Any]:
    """``msg`` as plain dicts, lists, numbers and strings (arrays as nested lists)."""
    out: dict[str, Any] = {}
    if header and hasattr(msg, "header"):
        out["header"] = to_jsonable(msg.header, header=False)
    for row in field_table(type(msg)):
        out[row.name] = _value(row.spec, getattr(msg, row.name))
    return out


def _value(spec: Spec, value: Any) -> Any:
    if spec.kind == "array":
        return np.asarray(value).tolist()
    if spec.kind == "list":
        return [to_jsonable(v, header=False) if spec.items not in ("str", "int", "bool") else v
                for v in value]
    if spec.kind == "struct":
        return to_jsonable(value, header=False)
    return value


def _to_wire(cls: type, obj: Any, path: str) -> Any:
    if not isinstance(obj, dict):
        raise InvalidMessage(path, "type", f"expected a JSON object for {cls.__name__}")
    out = dict(obj)
    prefix = f"{path}." if path else ""
    for row in field_table(cls):
        if row.name not in obj:
            continue
        value, spec = obj[row.name], row.spec
        if spec.kind == "array":
            try:
                arr = np.asarray(value, dtype=np.dtype(spec.dtypes[0]))
            except (TypeError, ValueError, OverflowError):
                raise InvalidMessage(prefix + row.name, "type",
                                     f"expected a (nested) list of numbers, got {str(value)[:40]}") from None
            if arr.ndim != len(spec.shape) and arr.size == 0:
                arr = arr.reshape((0,) + tuple(d or 0 for d in spec.shape[1:]))
            out[row.name] = {"dtype": arr.dtype.str, "shape": list(arr.shape), "data": arr.tobytes()}
        elif spec.kind == "list" and spec.items not in ("str", "int", "bool") and isinstance(value, list):
            from footfall.msg.spec import _lookup
            out[row.name] = [_to_wire(_lookup(spec.items), v, f"{prefix}{row.name}[{i}]")
                             for i, v in enumerate(value)]
    return out


def from_jsonable(cls: type, obj: Any, *, header: Header | None = None) -> Any:
    """Build and validate ``cls`` from JSON values; raises ``InvalidMessage`` naming the field.

    A ``header`` key in ``obj`` is ignored in favour of ``header`` (publishers fill headers).
    """
    body = {k: v for k, v in obj.items() if k != "header"} if isinstance(obj, dict) else obj
    extra = {"header": header} if header is not None and "header" in {f.name for f in _fields(cls)} else {}
    return from_wire(cls, _to_wire(cls, body, ""), "", **extra)


def _fields(cls: type) -> tuple:
    import dataclasses
    return dataclasses.fields(cls)
