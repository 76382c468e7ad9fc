"""Typed node parameters: a frozen dataclass per node, filled from strings or JSON values.

``--param rate_hz=30`` arrives as the string ``"30"``, a launch file or ``--params-json`` gives
JSON values; both convert to the field's declared type (float, int, bool, str, a ``Literal``
choice, a tuple) or fail with one line naming the node and the parameter.
"""

from __future__ import annotations

import dataclasses
import json
import math
import types
import typing
from dataclasses import dataclass
from typing import Any, Literal, Mapping, get_args, get_origin

from footfall.errors import ConfigError


@dataclass(frozen=True, slots=True, kw_only=True)
class NoParams:
    """For nodes without parameters."""


@dataclass(frozen=True, slots=True, kw_only=True)
class RuntimeParams:
    """Parameters every node has, consumed by the runner (not by the node's ``Params``)."""

    use_sim_time: bool = False          # now_ns() and timers follow the `clock` topic
    heartbeat_period_s: float = 1.0
    ready_timeout_s: float = 30.0       # how long to wait for the broker before failing


RUNTIME_PARAM_NAMES = frozenset(f.name for f in dataclasses.fields(RuntimeParams))
_TRUE = {"true", "1", "yes", "on"}
_FALSE = {"false", "0", "no", "off"}


def _convert(value: Any, hint: Any, where: str) -> Any:
    origin = get_origin(hint)
    if origin is Literal:
        choices = get_args(hint)
        for choice in choices:
            if value == choice or (isinstance(value, str) and str(choice) == value):
                return choice
        raise ConfigError(f"{where}: {value!r} is not one of {list(choices)}")
    if origin in (typing.Union, types.UnionType):
        args = [a for a in get_args(hint) if a is not type(None)]
        if value is None or (isinstance(value, str) and value.lower() in ("none", "null")):
            if len(args) < len(get_args(hint)):
                return None
        errors = []
        for arg in args:
            try:
                return _convert(value, arg, where)
            except ConfigError as exc:
                errors.append(str(exc))
        raise ConfigError(errors[0] if errors else f"{where}: bad value {value!r}")
    if origin is tuple:
        args = get_args(hint)
        if isinstance(value, str):
            text = value.strip()
            value = json.loads(text) if text.startswith("[") else [v for v in text.split(",") if v.strip()]
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{where}: expected a list, got {value!r}")
        inner = args[0] if args else Any
        return tuple(_convert(v, inner, f"{where}[{i}]") for i, v in enumerate(value))
    if hint is bool:
        if isinstance(value, bool):
            return value
        if isinstance(value, str) and value.lower() in _TRUE | _FALSE:
            return value.lower() in _TRUE
        raise ConfigError(f"{where}: expected true or false, got {value!r}")
    if hint is int:
        if isinstance(value, bool):
            raise ConfigError(f"{where}: expected an integer, got {value!r}")
        if isinstance(value, int):
            return value
        if isinstance(value, str):
            try:
                return int(value.strip())
            except ValueError:
                pass
        if isinstance(value, float) and value.is_integer():
            return int(value)
        raise ConfigError(f"{where}: expected an integer, got {value!r}")
    if hint is float:
        if isinstance(value, bool):
            raise ConfigError(f"{where}: expected a number, got {value!r}")
        try:
            out = float(value) if isinstance(value, (int, float, str)) else None
        except ValueError:
            out = None
        if out is None or not math.isfinite(out):
            raise ConfigError(f"{where}: expected a finite number, got {value!r}")
        return out
    if hint is str:
        if isinstance(value, str):
            return value
        raise ConfigError(f"{where}: expected a string, got {value!r}")
    return value   # Any or a type we do not convert: passed as given


def parse_params(params_cls: type, values: Mapping[str, Any], *, node: str = "node") -> Any:
    """Build ``params_cls`` from ``values`` (strings or JSON values); ``ConfigError`` if wrong."""
    hints = typing.get_type_hints(params_cls)
    fields = {f.name: f for f in dataclasses.fields(params_cls)}
    kwargs = {}
    for key, value in values.items():
        if key not in fields:
            known = ", ".join(sorted(fields)) or "none"
            raise ConfigError(f"{node}: unknown parameter {key!r} (known: {known})")
        kwargs[key] = _convert(value, hints.get(key, Any), f"{node}: parameter {key}")
    try:
        return params_cls(**kwargs)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{node}: {exc}") from None


def split_params(params_cls: type, values: Mapping[str, Any], *,
                 node: str = "node") -> tuple[Any, RuntimeParams]:
    """(the node's typed Params, the runner's RuntimeParams) from one mapping."""
    own = {k: v for k, v in values.items() if k not in RUNTIME_PARAM_NAMES}
    runtime = {k: v for k, v in values.items() if k in RUNTIME_PARAM_NAMES}
    rt = parse_params(RuntimeParams, runtime, node=node)
    if rt.heartbeat_period_s <= 0 or rt.ready_timeout_s <= 0:
        raise ConfigError(f"{node}: heartbeat_period_s and ready_timeout_s must be > 0")
    return parse_params(params_cls, own, node=node), rt


def parse_assignments(items: list[str], *, what: str = "--param") -> dict[str, str]:
    """``["a=1", "b=x"]`` -> ``{"a": "1", "b": "x"}`` (CLI)."""
    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ConfigError(f"{what} {item!r}: expected key=value")
        out[key.strip()] = value
    return out
