"""Launch arguments: ``name:=value`` on the command line, ``args:`` defaults, ``{name}`` placeholders.

The one substitution of launch files (STYLE.md point 4): a string value that is exactly
``{name}`` takes the argument's value with its type; ``{name}`` inside a longer string is
replaced by its text.  Substitution keeps the line numbers of footfall.io.yamlfile's nodes.
"""

from __future__ import annotations

import re
from typing import Any

import yaml

from footfall.errors import ConfigError
from footfall.io.yamlfile import YamlMap, YamlSeq, fail, where

_NAME_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_\-]*$")
_PLACEHOLDER_RE = re.compile(r"\{([A-Za-z_][A-Za-z0-9_]*)\}")


def parse_arg_overrides(items: list[str]) -> dict[str, Any]:
    """``["rate:=0", "terrain:=x.yaml"]`` -> ``{"rate": 0, "terrain": "x.yaml"}`` (YAML scalars)."""
    out: dict[str, Any] = {}
    for item in items:
        name, sep, text = item.partition(":=")
        if not sep or not _NAME_RE.match(name):
            raise ConfigError(f"launch argument {item!r}: expected name:=value")
        try:
            value = yaml.safe_load(text) if text.strip() else ""
        except yaml.YAMLError:
            value = text
        out[name] = value if isinstance(value, (str, int, float, bool)) else text
    return out


def resolve_args(top: YamlMap, overrides: dict[str, Any], *, strict: bool) -> dict[str, Any]:
    declared = top.get("args") or YamlMap()
    if not isinstance(declared, dict):
        fail(top, "args", "expected a mapping of argument names to defaults", key="args")
    values: dict[str, Any] = {}
    for name, default in declared.items():
        if not isinstance(name, str) or not _NAME_RE.match(name):
            fail(declared, f"args.{name}", "an argument name is letters, digits and _", key=name)
        if default is not None and not isinstance(default, (str, int, float, bool)):
            fail(declared, f"args.{name}", "a default must be a scalar (text, number, true/false)", key=name)
        values[name] = default
    for name, value in overrides.items():
        if name not in values:
            if strict:
                known = ", ".join(values) or "none"
                raise ConfigError(f"{where(top)}: args: unknown launch argument {name!r} (declared: {known})")
            continue
        values[name] = value
    for name, value in values.items():
        if value is None:
            raise ConfigError(f"{where(declared, name)}: args.{name}: required argument; give {name}:=VALUE")
    return values


def substitute(node: Any, args: dict[str, Any]) -> Any:
    """Replace ``{name}`` placeholders in every string of ``node``, keeping line information."""
    if isinstance(node, YamlMap):
        out = YamlMap((k, substitute(v, args)) for k, v in node.items())
        out.file, out.line = node.file, node.line
        out.key_lines = getattr(node, "key_lines", {})
        for key, value in node.items():
            if isinstance(value, str):
                out[key] = _substitute_text(value, args, node, key)
        return out
    if isinstance(node, YamlSeq):
        out = YamlSeq(substitute(v, args) for v in node)
        out.file, out.line = node.file, node.line
        out.item_lines = getattr(node, "item_lines", [])
        for i, value in enumerate(node):
            if isinstance(value, str):
                out[i] = _substitute_text(value, args, node, i)
        return out
    return node


def _substitute_text(text: str, args: dict[str, Any], parent: Any, key: Any) -> Any:
    whole = _PLACEHOLDER_RE.fullmatch(text)
    for name in _PLACEHOLDER_RE.findall(text):
        if name not in args:
            known = ", ".join(args) or "none"
            fail(parent, str(key), f"{{{name}}} is not a launch argument (declared: {known})", key=key)
    if whole:
        return args[whole.group(1)]
    return _PLACEHOLDER_RE.sub(lambda m: str(args[m.group(1)]), text)
