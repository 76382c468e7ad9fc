"""Reading a JSON file at the boundary: one-line errors naming the file (and line)."""

from __future__ import annotations

import json
import pathlib
from typing import Any

from footfall.errors import ConfigError


def load_json(path: str | pathlib.Path, *, what: str = "file") -> Any:
    """Parse a JSON file; a missing file, unreadable file or syntax error is a ConfigError."""
    p = pathlib.Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(f"{p}: no such {what}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{p}: cannot read {what}: {getattr(exc, 'strerror', None) or exc}") from None
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise ConfigError(f"{p}:{exc.lineno}: not valid JSON: {exc.msg}") from None
