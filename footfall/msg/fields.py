"""Field constructors for the message classes: ``t_s: float = f64("...", unit="s")``.

Each returns a ``dataclasses.field`` carrying its wire ``Spec`` (footfall.msg.spec).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from footfall.msg.spec import ARRAY_DTYPES, INT64_MAX, INT64_MIN, MAX_LIST_LEN, UINT64_MAX, Spec


def frozen_array(values: object, dtype: str = "<f8") -> np.ndarray:
    """A read-only array (for defaults and constants)."""
    arr = np.array(values, dtype=np.dtype(dtype))
    arr.setflags(write=False)
    return arr
_FLOAT_DTYPES = ("<f8", "<f4")


def wire(spec: Spec, default: Any = dataclasses.MISSING) -> Any:
    """A dataclass field carrying its wire spec (``default`` may be omitted = required)."""
    if isinstance(default, (list, dict, set)):
        raise TypeError("use a tuple, not a mutable default")
    if isinstance(default, np.ndarray):
        if default.flags.writeable:
            raise TypeError("an array default must be read-only")
        return dataclasses.field(default_factory=lambda: default, metadata={"wire": spec})
    return dataclasses.field(default=default, metadata={"wire": spec})


# ------------------------------------------ constructors used by msg/types.py, gait.py, header.py

def f64(doc: str = "", *, unit: str = "", ge: float | None = None, gt: float | None = None,
        le: float | None = None, nullable: bool = False, default: Any = dataclasses.MISSING) -> Any:
    minimum, exclusive = (gt, True) if gt is not None else (ge, False)
    return wire(Spec(kind="float", doc=doc, unit=unit, minimum=minimum, exclusive_minimum=exclusive,
                     maximum=le, nullable=nullable), default)


def i64(doc: str = "", *, unit: str = "", ge: int | None = INT64_MIN, le: int | None = INT64_MAX,
        default: Any = dataclasses.MISSING) -> Any:
    return wire(Spec(kind="int", doc=doc, unit=unit, minimum=ge, maximum=le), default)


def u64(doc: str = "", *, unit: str = "", default: Any = dataclasses.MISSING) -> Any:
    return i64(doc, unit=unit, ge=0, le=UINT64_MAX, default=default)


def boolean(doc: str = "", *, default: Any = dataclasses.MISSING) -> Any:
    return wire(Spec(kind="bool", doc=doc), default)


def text(doc: str = "", *, enum: tuple[str, ...] = (), max_len: int = 256,
         default: Any = dataclasses.MISSING) -> Any:
    return wire(Spec(kind="str", doc=doc, enum=enum, max_len=max_len), default)


def array(doc: str = "", *, dtypes: tuple[str, ...] = ("<f8",), shape: tuple[int | None, ...],
          unit: str = "", min_rows: int = 0, default: Any = dataclasses.MISSING) -> Any:
    for dt in dtypes:
        if dt not in ARRAY_DTYPES:
            raise ValueError(f"unsupported wire dtype {dt!r}")
    return wire(Spec(kind="array", doc=doc, dtypes=dtypes, shape=shape, unit=unit,
                     min_rows=min_rows), default)


def items(kind: str, doc: str = "", *, max_len: int = MAX_LIST_LEN, default: Any = ()) -> Any:
    return wire(Spec(kind="list", doc=doc, items=kind, max_len=max_len), default)


def struct(type_name: str, doc: str = "", *, default: Any = dataclasses.MISSING) -> Any:
    return wire(Spec(kind="struct", doc=doc, items=type_name), default)
