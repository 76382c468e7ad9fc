"""Gait settings files (``config/gait/*.yaml``) -> ``footfall.core.gait.GaitParams``.

A flat mapping of ``GaitParams`` fields; ``flat``/``up``/``down`` are Table 1 rows.  Angles may
be written in degrees (``turn_threshold_deg``) instead of radians (``turn_threshold_rad``), not
both; the same inside the ``level_push_off`` block.  Errors are one line: ``file:line: field: message``.
"""

from __future__ import annotations

import dataclasses
import math
import pathlib
from typing import Any

from footfall.core.gait import GaitParams
from footfall.core.gait_keys_pushoff import LevelPushOff
from footfall.errors import ConfigError
from footfall.io.yamlfile import YamlMap, decode_dataclass, fail, load_yaml

GAIT_DIR = pathlib.Path(__file__).resolve().parents[2] / "config" / "gait"
DEFAULT_GAIT_FILE = GAIT_DIR / "default.yaml"
_RAD_FIELDS = {f.name for f in dataclasses.fields(GaitParams) if f.name.endswith("_rad")}
_PUSH_RAD_FIELDS = {f.name for f in dataclasses.fields(LevelPushOff) if f.name.endswith("_rad")}


def resolve_gait_path(path: str | pathlib.Path | None) -> pathlib.Path:
    """None -> the default file; a bare name (``brisk``) -> ``config/gait/brisk.yaml``."""
    if path is None:
        return DEFAULT_GAIT_FILE
    p = pathlib.Path(path)
    if p.suffix == "" and not p.exists():
        p = GAIT_DIR / f"{p}.yaml"
    return p


def load_gait(path: str | pathlib.Path | None = None) -> GaitParams:
    p = resolve_gait_path(path)
    if not p.is_file():
        raise ConfigError(f"{p}: gait file not found")
    return gait_from_mapping(load_yaml(p, what="gait file"))


def gait_from_mapping(doc: Any) -> GaitParams:
    if not isinstance(doc, dict):
        raise ConfigError("gait file: expected a mapping of gait settings")
    converted = _degrees(doc, _RAD_FIELDS, "")
    if "level_push_off" in converted:
        block = converted["level_push_off"]
        if not isinstance(block, dict):   # (a scalar carries no line of its own: name the key's)
            fail(doc, "gait.level_push_off", f"expected a mapping of push-off settings, got {block!r}",
                 key="level_push_off")
        converted["level_push_off"] = _degrees(block, _PUSH_RAD_FIELDS, "level_push_off")
    return decode_dataclass(GaitParams, converted, field="gait")


def _degrees(doc: dict, rad_fields: set, field: str) -> YamlMap:
    """A copy of mapping ``doc`` (keeping its lines) with every ``*_deg`` key as ``*_rad``."""
    converted = YamlMap(doc)
    for attr in ("file", "line", "key_lines"):
        if hasattr(doc, attr):
            setattr(converted, attr, getattr(doc, attr))
    prefix = f"{field}." if field else ""
    for key in list(doc):
        if isinstance(key, str) and key.endswith("_deg"):
            rad = key[: -len("_deg")] + "_rad"
            if rad not in rad_fields:
                fail(doc, prefix + key, "unknown setting", key=key)
            if rad in doc:
                fail(doc, prefix + key, f"give either {key} or {rad}, not both", key=key)
            value = doc[key]
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                fail(doc, prefix + key, f"expected a finite number of degrees, got {value!r}", key=key)
            del converted[key]
            converted[rad] = math.radians(value)
            if hasattr(converted, "key_lines"):
                converted.key_lines = {**converted.key_lines, rad: converted.key_lines.get(key, converted.line)}
    return converted
