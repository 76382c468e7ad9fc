"""YAML loading that remembers line numbers, and typed decoding into frozen dataclasses.

Every config, terrain, humanoid and launch file goes through here so that every error is one
line naming the file, the line and the field: ``config/terrains/x.yaml:7: pieces[2].stairs.rise_m:
expected a number, got 'high'``.  Loaded mappings are ``YamlMap`` (a dict) and sequences
``YamlSeq`` (a list) that carry ``file``, ``line`` and the line of every key or item.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import pathlib
import types
import typing
from typing import Any

import yaml

from footfall.errors import ConfigError


class YamlMap(dict):
    """A mapping from a YAML file; ``line`` is 1-based, ``key_lines[key]`` the line of each key."""

    file: str = "<string>"
    line: int = 0
    key_lines: dict

    def where(self, key: object = None) -> str:
        line = self.key_lines.get(key, self.line) if key is not None else self.line
        return f"{self.file}:{line}"


class YamlSeq(list):
    """A sequence from a YAML file; ``item_lines[i]`` is the line of item i."""

    file: str = "<string>"
    line: int = 0
    item_lines: list

    def where(self, index: int | None = None) -> str:
        line = self.item_lines[index] if index is not None and index < len(self.item_lines) else self.line
        return f"{self.file}:{line}"


class _Loader(yaml.SafeLoader):
    pass


def _construct_map(loader: _Loader, node: yaml.MappingNode) -> YamlMap:
    out = YamlMap()
    out.file, out.line, out.key_lines = loader.name, node.start_mark.line + 1, {}
    for key_node, value_node in node.value:
        key = loader.construct_object(key_node, deep=True)
        try:
            hash(key)
        except TypeError:
            raise ConfigError(f"{loader.name}:{key_node.start_mark.line + 1}: a key must be a scalar") from None
        if key in out:
            raise ConfigError(f"{loader.name}:{key_node.start_mark.line + 1}: duplicate key {key!r}")
        out[key] = loader.construct_object(value_node, deep=True)
        out.key_lines[key] = key_node.start_mark.line + 1
    return out


def _construct_seq(loader: _Loader, node: yaml.SequenceNode) -> YamlSeq:
    out = YamlSeq(loader.construct_object(child, deep=True) for child in node.value)
    out.file, out.line = loader.name, node.start_mark.line + 1
    out.item_lines = [child.start_mark.line + 1 for child in node.value]
    return out


_Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_map)
_Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_SEQUENCE_TAG, _construct_seq)


def loads_yaml(text: str, *, name: str = "<string>") -> Any:
    """Parse YAML text; a syntax error becomes a ConfigError naming ``name`` and the line."""
    loader = _Loader(text)
    loader.name = name
    try:
        return loader.get_single_data()
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line = mark.line + 1 if mark else 0
        raise ConfigError(f"{name}:{line}: YAML syntax error: {exc.problem or exc.context}") from None
    except yaml.YAMLError as exc:
        raise ConfigError(f"{name}: YAML error: {exc}") from None
    finally:
        loader.dispose()


def read_text(path: str | pathlib.Path, *, what: str = "file") -> str:
    """A UTF-8 text file's contents; a missing or unreadable file is a one-line ConfigError."""
    p = pathlib.Path(path)
    try:
        return p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(f"{p}: no such {what}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{p}: cannot read {what}: {getattr(exc, 'strerror', None) or exc}") from None


def load_yaml(path: str | pathlib.Path, *, what: str = "file") -> Any:
    """Read and parse a YAML file; a missing or unreadable file is a one-line ConfigError."""
    return loads_yaml(read_text(path, what=what), name=str(path))


def where(node: object, key: object = None, *, default: str = "<input>") -> str:
    """``file:line`` of ``node`` (or of ``key`` inside it) when it came from a file."""
    if isinstance(node, (YamlMap, YamlSeq)):
        return node.where(key)
    return default


def fail(node: object, field: str, message: str, *, key: object = None) -> typing.NoReturn:
    """Raise the one-line ConfigError ``file:line: field: message``."""
    raise ConfigError(f"{where(node, key)}: {field}: {message}")


def check_keys(node: object, field: str, *, allowed: typing.Iterable[str], required: typing.Iterable[str] = (),
               parent: object = None, key: object = None) -> YamlMap:
    """``node`` must be a mapping with only ``allowed`` keys and every ``required`` one.
    ``parent[key]`` is where ``node`` sits: a scalar has no line of its own, so an error about
    one names the line of its key in the parent."""
    if not isinstance(node, dict):
        if parent is not None:
            fail(parent, field or "document", f"expected a mapping, got {_kind(node)}", key=key)
        fail(node, field or "document", f"expected a mapping, got {_kind(node)}")
    allowed = list(allowed)
    for key in node:
        if key not in allowed:
            hint = difflib.get_close_matches(str(key), allowed, n=1)
            extra = f" (did you mean {hint[0]!r}?)" if hint else f" (allowed: {', '.join(allowed)})"
            fail(node, _join(field, str(key)), f"unknown key{extra}", key=key)
    for key in required:
        if key not in node:
            fail(node, field or "document", f"missing required key {key!r}")
    return node  # type: ignore[return-value]


def _join(prefix: str, name: str) -> str:
    return f"{prefix}.{name}" if prefix else name


def _kind(value: object) -> str:
    if value is None:
        return "nothing"
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, list):
        return "a list"
    return f"{type(value).__name__} {value!r}"


def decode_value(tp: Any, value: object, *, field: str, parent: object, key: object = None) -> Any:
    """Convert ``value`` to type ``tp`` (float, int, bool, str, Literal, tuple, Optional, dataclass)."""
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        args = typing.get_args(tp)
        if value is None and type(None) in args:
            return None
        inner = [a for a in args if a is not type(None)]
        if len(inner) == 1:
            return decode_value(inner[0], value, field=field, parent=parent, key=key)
    if origin is typing.Literal:
        choices = typing.get_args(tp)
        if value not in choices:
            fail(parent, field, f"expected one of {', '.join(map(repr, choices))}, got {value!r}", key=key)
        return value
    if tp is bool:
        if not isinstance(value, bool):
            fail(parent, field, f"expected true or false, got {_kind(value)}", key=key)
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            fail(parent, field, f"expected a number, got {_kind(value)}", key=key)
        if not math.isfinite(value):
            fail(parent, field, f"expected a finite number, got {value!r}", key=key)
        return float(value)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            fail(parent, field, f"expected a whole number, got {_kind(value)}", key=key)
        return value
    if tp is str:
        if not isinstance(value, str):
            fail(parent, field, f"expected text, got {_kind(value)}", key=key)
        return value
    if origin in (tuple, list):
        args = typing.get_args(tp)
        if not isinstance(value, list):
            fail(parent, field, f"expected a list, got {_kind(value)}", key=key)
        if origin is tuple and args and args[-1] is not Ellipsis and len(args) != len(value):
            fail(parent, field, f"expected {len(args)} items, got {len(value)}", key=key)
        item_types = [args[0]] * len(value) if (origin is list or args[-1:] == (Ellipsis,)) else list(args)
        return origin(
            decode_value(t, v, field=f"{field}[{i}]", parent=value, key=i)
            for i, (t, v) in enumerate(zip(item_types, value))
        )
    if dataclasses.is_dataclass(tp):
        return decode_dataclass(tp, value, field=field, parent=parent, key=key)
    if tp is typing.Any or tp is object:
        return value
    raise TypeError(f"decode_value: unsupported type {tp!r} for {field}")


def decode_dataclass(cls: type, node: object, *, field: str = "", parent: object = None, key: object = None) -> Any:
    """Build dataclass ``cls`` from a mapping: unknown keys, missing keys and wrong types fail
    with ``file:line: field: message``; fields not given keep their defaults."""
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    required = [n for n, f in fields.items()
                if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING]
    mapping = check_keys(node, field, allowed=fields, required=required, parent=parent, key=key)
    kwargs = {name: decode_value(hints[name], value, field=_join(field, name), parent=mapping, key=name)
              for name, value in mapping.items()}
    try:
        return cls(**kwargs)
    except (ValueError, TypeError) as exc:
        raise ConfigError(f"{where(mapping)}: {field or cls.__name__}: {exc}") from None
