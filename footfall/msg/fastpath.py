"""Generated decoders: the same validation as footfall.msg.spec, without the per-field overhead.

For each class a small function is generated (once, on first use) that checks every field
inline with conservative tests (``type(v) is float and v - v == 0.0`` is "a finite float") and
checks all float arrays of a message for finiteness with one NumPy call.  Whenever a fast test
fails it hands the field to the reference checker in spec.py, which either accepts it (an int
where a float is allowed, a missing optional field) or raises the exact error; if the combined
finiteness test fails, the whole message goes through the reference decoder to name the
element.  So the fast path can only be faster, never more permissive: the reference decoder is
the authority, and tests compare the two on fuzzed input.
"""

from __future__ import annotations

import dataclasses
import sys
from typing import Any, Callable

import numpy as np

from footfall.msg.spec import (
    MAX_ARRAY_ELEMENTS, UINT64_MAX, INT64_MIN, FieldInfo, InvalidMessage, field_table,
)

_F8, _F4 = np.dtype("<f8"), np.dtype("<f4")
_frombuffer = np.frombuffer
_isfinite = np.isfinite
_LITTLE = sys.byteorder == "little"   # memoryview casts are native-endian; the wire is little
_PENDING = object()   # a fixed-shape float array whose view is cut after the finiteness check


def fast_array(v: Any, dtypes: dict[str, np.dtype], want: tuple, min_rows: int):
    """The array of a well-formed array map, or None (then the reference checker decides).
    Float arrays are *not* checked for finiteness here (done once per message)."""
    if type(v) is not dict:
        return None
    dt = dtypes.get(v.get("dtype"))
    shape = v.get("shape")
    data = v.get("data")
    if dt is None or type(shape) is not list or len(shape) != len(want) or type(data) is not bytes:
        return None
    count = 1
    for got, expected in zip(shape, want):
        if type(got) is not int or got < 0 or (expected is not None and got != expected):
            return None
        count *= got
    if count > MAX_ARRAY_ELEMENTS or len(data) != count * dt.itemsize or (want and shape[0] < min_rows):
        return None
    arr = _frombuffer(data, dtype=dt)
    return arr if len(want) == 1 else arr.reshape(shape)


def _all_finite(chunks: list[bytes], dtype: np.dtype) -> bool:
    """True when every number in the chunks is finite: one check for all the float arrays of a
    message.  (x.x would be half a microsecond faster but overflows, with a warning, on large
    finite values.)"""
    if not chunks:
        return True
    x = _frombuffer(chunks[0] if len(chunks) == 1 else b"".join(chunks), dtype=dtype)
    return bool(_isfinite(x).all())


def _fast_test(row: FieldInfo, i: int) -> str | None:
    """A Python expression true only for a valid value ``v`` that needs no conversion."""
    s = row.spec
    if s.kind == "float":
        cond = "type(v) is float and v - v == 0.0"
        if s.minimum is not None:
            cond += f" and v {'>' if s.exclusive_minimum else '>='} {s.minimum!r}"
        if s.maximum is not None:
            cond += f" and v <= {s.maximum!r}"
        return f"(v is None or ({cond}))" if s.nullable else cond
    if s.kind == "int":
        lo = INT64_MIN if s.minimum is None else int(s.minimum)
        hi = UINT64_MAX if s.maximum is None else int(s.maximum)
        return f"type(v) is int and {lo} <= v <= {hi}"
    if s.kind == "bool":
        return "(v is True or v is False)"
    if s.kind == "str":
        if s.enum:
            return f"type(v) is str and v in E{i}"
        return f"type(v) is str and len(v) <= {s.max_len or 4096}"
    return None


def _plain_slots(cls: type) -> bool:
    """True for a slotted dataclass without __post_init__ (construction is just assignment)."""
    return (hasattr(cls, "__slots__") and not hasattr(cls, "__post_init__")
            and all(type(getattr(cls, f.name, None)).__name__ == "member_descriptor"
                    for f in dataclasses.fields(cls)))


def compile_decoder(cls: type) -> Callable[[Any, str, Any], Any]:
    """``decode(obj, path, header) -> cls instance`` (header ignored for header-less structs)."""
    from footfall.msg.spec import from_wire_reference   # the authority, for the slow path

    table = field_table(cls)
    has_header = any(f.name == "header" for f in dataclasses.fields(cls))
    ns: dict[str, Any] = {"M": dataclasses.MISSING, "cls": cls, "InvalidMessage": InvalidMessage,
                          "fast_array": fast_array, "all_finite": _all_finite, "F8": _F8, "F4": _F4,
                          "reference": from_wire_reference}
    header_default = next((f.default for f in dataclasses.fields(cls) if f.name == "header"), None)
    ns["HD"] = header_default
    ns["P"] = _PENDING
    pending: list[tuple[int, str, int, tuple]] = []   # fixed float arrays: (field, buffer, n, shape)
    lines = ["def decode(obj, path, header):",
             "    if header is None:", "        header = HD",
             "    if type(obj) is not dict:",
             "        return reference(cls, obj, path, header)",
             "    g = obj.get",
             "    f8 = []", "    f4 = []", "    x8 = []", "    x4 = []",
             "    try:"]
    body_start = len(lines)
    args = ["header=header"] if has_header else []
    for i, row in enumerate(table):
        ns[f"C{i}"], ns[f"D{i}"] = row.check, row.default
        name = row.name
        where = f"((path + '.{name}') if path else '{name}')"
        missing = (f"raise InvalidMessage({where}, 'missing', 'required field is missing')"
                   if row.required else f"v = D{i}")
        lines.append(f"    v = g({name!r}, M)")
        s = row.spec
        if s.kind == "array":
            ns[f"T{i}"] = {d: np.dtype(d) for d in s.dtypes}
            ns[f"W{i}"] = tuple(s.shape)
            fixed = len(s.dtypes) == 1 and None not in s.shape and s.shape
            nbytes = int(np.prod(s.shape)) * np.dtype(s.dtypes[0]).itemsize if fixed else 0
            if fixed and nbytes and s.dtypes[0] in ("<f8", "<f4"):
                # Fixed shape, one float dtype (JointFrame's arrays): the well-formed data is only
                # collected here; after the loop ONE frombuffer over all of them is checked for
                # finiteness and sliced into read-only views (fewer NumPy calls per message).
                ints = " and ".join(f"type(sh[{k}]) is int" for k in range(len(s.shape)))
                buf = "x8" if s.dtypes[0] == "<f8" else "x4"
                lines += [f"    if type(v) is dict and v.get('dtype') == {s.dtypes[0]!r} and "
                          f"v.get('shape') == {list(s.shape)!r}:",
                          "        sh = v['shape']", "        d = v.get('data')",
                          f"        ok = {ints} and type(d) is bytes and len(d) == {nbytes}",
                          "    else:", "        ok = False",
                          "    if ok:", f"        {buf}.append(d)", "        v = P",
                          "    elif v is M:", f"        {missing}",
                          "    else:", f"        v = C{i}(v, {where})"]
                pending.append((i, buf, int(np.prod(s.shape)), tuple(s.shape)))
                lines.append(f"    a{i} = v")
                args.append(f"{name}=a{i}")
                continue
            lines.append(f"    a = fast_array(v, T{i}, W{i}, {s.min_rows})")
            lines += ["    if a is None:",
                      f"        if v is M:", f"            {missing}",
                      f"        else:", f"            v = C{i}(v, {where})",
                      "    else:"]
            if any(d in ("<f8", "<f4") for d in s.dtypes):
                lines += ["        if a.dtype.kind == 'f' and a.size:",
                          "            (f8 if a.itemsize == 8 else f4).append(v['data'])"]
            lines.append("        v = a")
        else:
            test = _fast_test(row, i)
            if s.enum:
                ns[f"E{i}"] = frozenset(s.enum)
            if test is None:
                lines += ["    if v is M:", f"        {missing}", "    else:",
                          f"        v = C{i}(v, {where})"]
            else:
                lines += [f"    if not ({test}):", "        if v is M:", f"            {missing}",
                          "        else:", f"            v = C{i}(v, {where})"]
        lines.append(f"    a{i} = v")
        args.append(f"{name}=a{i}")
    # Field checks ran inside `try:`; a later field's error must not hide an earlier array's
    # non-finite element (finiteness is checked last): then the reference names the first error.
    lines[body_start:] = ["    " + line for line in lines[body_start:]]
    lines += ["    except InvalidMessage:",
              "        if f8 or f4 or x8 or x4:",
              "            return reference(cls, obj, path, header)",
              "        raise"]
    lines += ["    if not (all_finite(f8, F8) and all_finite(f4, F4)):",
              "        return reference(cls, obj, path, header)"]
    ns["frombuffer"], ns["isfinite"] = _frombuffer, _isfinite
    for buf, dt in (("x8", "F8"), ("x4", "F4")):
        rows = [p for p in pending if p[1] == buf]
        if not rows:
            continue
        total = sum(n for _, _, n, _ in rows) * (8 if buf == "x8" else 4)
        lines += [f"    if {buf}:",
                  f"        B = {buf}[0] if len({buf}) == 1 else b''.join({buf})",
                  f"        X = frombuffer(B, dtype={dt})"]
        if buf == "x8" and _LITTLE and total <= 4096:
            # A Python float sum is finite only if every term is (NaN and inf propagate), and it
            # is 0.4 us cheaper than isfinite().all() on a few dozen values.  It may overflow on
            # large finite values: then NumPy decides.  Never more permissive, only faster.
            lines += ["        s = sum(memoryview(B).cast('d'))",
                      "        if s - s != 0.0 and not isfinite(X).all():",
                      "            return reference(cls, obj, path, header)"]
        else:
            lines += ["        if not isfinite(X).all():",
                      "            return reference(cls, obj, path, header)"]
        lines.append("        o = 0")
        for i, _, n, shape in rows:
            view = f"X[o:o + {n}]" + (f".reshape{shape!r}" if len(shape) > 1 else "")
            lines += [f"        if a{i} is P:", f"            a{i} = {view}", f"            o += {n}"]
    if _plain_slots(cls):
        # Frozen slotted dataclasses set each field through object.__setattr__ in __init__;
        # the slot descriptors' own setters do the same for less (no __post_init__ exists).
        lines.append("    out = new(cls)")
        for arg in args:
            name, value = arg.split("=")
            ns[f"S_{name}"] = getattr(cls, name).__set__
            lines.append(f"    S_{name}(out, {value})")
        ns["new"] = object.__new__
    else:
        lines.append(f"    out = cls({', '.join(args)})")
    if callable(getattr(cls, "check", None)):
        lines += ["    try:", "        out.check()", "    except InvalidMessage as exc:",
                  "        field = (path + '.' + exc.field) if path else exc.field",
                  "        raise InvalidMessage(field, exc.code, exc.reason) from None"]
    lines.append("    return out")
    exec(compile("\n".join(lines), f"<footfall decoder {cls.__name__}>", "exec"), ns)  # noqa: S102
    return ns["decode"]


def encode_array(value: Any, allowed: frozenset[str], canonical: str) -> dict[str, Any]:
    """The wire map of an array; converts to the field's canonical dtype when not allowed."""
    if type(value) is np.ndarray:
        name = value.dtype.str
        if name in allowed:   # tobytes() is C order whatever the strides
            return {"dtype": name, "shape": list(value.shape), "data": value.tobytes()}
    arr = np.asarray(value)
    name = arr.dtype.newbyteorder("<").str if arr.dtype.byteorder == ">" else arr.dtype.str
    if name not in allowed:
        name = canonical
    arr = np.ascontiguousarray(arr, dtype=np.dtype(name))
    return {"dtype": name, "shape": list(arr.shape), "data": arr.tobytes()}


def compile_encoder(cls: type) -> Callable[[Any], dict[str, Any]]:
    """``encode(obj) -> dict`` of MessagePack-ready values (the header is encoded separately)."""
    from footfall.msg.spec import to_wire

    ns: dict[str, Any] = {"encode_array": encode_array, "to_wire": to_wire}
    items, lines = [], []
    for i, row in enumerate(field_table(cls)):
        s, get = row.spec, f"o.{row.name}"
        if s.kind == "array":
            ns[f"A{i}"], ns[f"K{i}"] = frozenset(s.dtypes), s.dtypes[0]
            expr = f"encode_array({get}, A{i}, K{i})"
            if len(s.dtypes) == 1 and None not in s.shape and s.shape:
                ns[f"SH{i}"], ns[f"SL{i}"] = tuple(s.shape), list(s.shape)
                ns[f"DT{i}"] = np.dtype(s.dtypes[0])
                ns["ndarray"] = np.ndarray
                lines.append(f"    x{i} = {get}")
                # dtype identity (NumPy's built-in descriptors are singletons) is cheaper than
                # building dtype.str; any other array takes the general path.
                expr = (f"({{'dtype': K{i}, 'shape': SL{i}, 'data': x{i}.tobytes()}} "
                        f"if type(x{i}) is ndarray and x{i}.dtype is DT{i} and x{i}.shape == SH{i} "
                        f"else encode_array(x{i}, A{i}, K{i}))")
        elif s.kind == "float":
            expr = f"(None if {get} is None else float({get}))" if s.nullable else f"float({get})"
        elif s.kind == "int":
            expr = f"int({get})"
        elif s.kind == "bool":
            expr = f"bool({get})"
        elif s.kind == "str":
            expr = f"str({get})"
        elif s.kind == "list" and s.items in ("str", "int", "bool"):
            expr = f"[{s.items}(x) for x in {get}]"
        elif s.kind == "list":
            expr = f"[to_wire(x) for x in {get}]"
        else:
            expr = f"to_wire({get})"
        items.append(f"{row.name!r}: {expr}")
    source = "\n".join(["def encode(o):", *lines, "    return {" + ", ".join(items) + "}", ""])
    exec(compile(source, f"<footfall encoder {cls.__name__}>", "exec"), ns)  # noqa: S102
    return ns["encode"]
