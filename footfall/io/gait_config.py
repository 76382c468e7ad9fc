"""Gait settings files (``config/gait/*.yaml``) -> ``footfall.core.gait.GaitParams``.

A flat mapping of ``GaitParams`` fields; ``flat``/``up``/``down`` are Table 1 rows.  Angles may
be written in degrees (``turn_threshold_deg``) instead of radians (``turn_threshold_rad``), not
both.  Errors are one line: ``file:line: field: message``.
"""

from __future__ import annotations

import dataclasses
import math
import pathlib
from typing import Any

from footfall.core.gait import GaitParams
from footfall.errors import ConfigError
from footfall.io.yamlfile import YamlMap, decode_dataclass, fail, load_yaml

GAIT_DIR = pathlib.Path(__file__).resolve().parents[2] / "config" / "gait"
DEFAULT_GAIT_FILE = GAIT_DIR / "default.yaml"
_RAD_FIELDS = {f.name for f in dataclasses.fields(GaitParams) if f.name.endswith("_rad")}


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
    converted = YamlMap(doc)
    for attr in ("file", "line", "key_lines"):
        if hasattr(doc, attr):
            setattr(converted, attr, getattr(doc, attr))
    for key in list(doc):
        if isinstance(key, str) and key.endswith("_deg"):
            rad = key[: -len("_deg")] + "_rad"
            if rad not in _RAD_FIELDS:
                fail(doc, key, "unknown setting", key=key)
            if rad in doc:
                fail(doc, key, f"give either {key} or {rad}, not both", key=key)
            value = doc[key]
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                fail(doc, key, f"expected a finite number of degrees, got {value!r}", key=key)
            del converted[key]
            converted[rad] = math.radians(value)
    return decode_dataclass(GaitParams, converted, field="gait")
