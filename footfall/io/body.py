"""Humanoid body files (``config/humanoid/*.yaml``) -> ``footfall.core.body.Body``.

A body file is a flat mapping of ``Body`` fields.  ``height_m`` scales the default lengths
(thigh, shank, ankle height, heel, toe, hip width) from the 1.75 m reference figure; any length
given explicitly then overrides the scaled value.  Joint limits may be written in radians
(``hip_max_rad``) or, for readability, in degrees (``hip_max_deg``), not both.  ``name`` and
``description`` are free text.  Errors are one line: ``file:line: field: message``.
"""

from __future__ import annotations

import dataclasses
import math
import pathlib
from typing import Any

from footfall.core.body import Body
from footfall.errors import ConfigError
from footfall.io.yamlfile import check_keys, decode_value, fail, load_yaml

HUMANOID_DIR = pathlib.Path(__file__).resolve().parents[2] / "config" / "humanoid"
DEFAULT_BODY_FILE = HUMANOID_DIR / "default.yaml"

_BODY_FIELDS = tuple(f.name for f in dataclasses.fields(Body))
_DEG_ALIASES = {name[: -len("_rad")] + "_deg": name for name in _BODY_FIELDS if name.endswith("_rad")}
_TEXT_FIELDS = ("name", "description")


def resolve_body_path(path: str | pathlib.Path | None) -> pathlib.Path:
    """None -> the default body; a bare name (``child``) -> ``config/humanoid/child.yaml``."""
    if path is None:
        return DEFAULT_BODY_FILE
    p = pathlib.Path(path)
    if not p.exists() and p.suffix == "" and len(p.parts) == 1:
        candidate = HUMANOID_DIR / f"{p}.yaml"
        if candidate.exists():
            return candidate
        known = ", ".join(sorted(f.stem for f in HUMANOID_DIR.glob("*.yaml")))
        raise ConfigError(f"{p}: no such humanoid file or body name (bodies: {known})")
    return p


def load_body(path: str | pathlib.Path | None = None) -> Body:
    """Load a humanoid body file; ``None`` = ``config/humanoid/default.yaml``."""
    p = resolve_body_path(path)
    doc = load_yaml(p, what="humanoid file")
    return body_from_mapping(doc, name_hint=str(p))


def body_from_mapping(doc: Any, *, name_hint: str = "<input>") -> Body:
    """Decode a body mapping (see the module docstring); an empty mapping is the default body."""
    try:
        return _decode(doc)
    except ConfigError as exc:
        text = str(exc)
        if text.startswith("<input>") and name_hint != "<input>":
            raise ConfigError(name_hint + text[len("<input>"):]) from None
        raise


def _decode(doc: Any) -> Body:
    if doc is None:
        doc = {}
    allowed = (*_TEXT_FIELDS, *_BODY_FIELDS, *_DEG_ALIASES)
    check_keys(doc, "", allowed=allowed)
    values: dict[str, float] = {}
    for key, raw in doc.items():
        if key in _TEXT_FIELDS:
            decode_value(str, raw, field=key, parent=doc, key=key)
            continue
        number = decode_value(float, raw, field=key, parent=doc, key=key)
        if key in _DEG_ALIASES:
            target = _DEG_ALIASES[key]
            if target in doc:
                fail(doc, key, f"give either {key} or {target}, not both", key=key)
            values[target] = math.radians(number)
        else:
            values[key] = number
    height = values.pop("height_m", Body().height_m)
    if height <= 0.0:
        fail(doc, "height_m", f"must be > 0, got {height!r}", key="height_m")
    try:
        return Body.scaled(height, **values)
    except ValueError as exc:
        # Body names the field as ``body.<field>``; point at that key's line when we can.
        message = str(exc)
        field = message.split(" ", 1)[0].removeprefix("body.")
        key = field if field in doc else next((a for a, t in _DEG_ALIASES.items() if t == field and a in doc), None)
        fail(doc, field, message.split(" ", 1)[1] if " " in message else message, key=key)
