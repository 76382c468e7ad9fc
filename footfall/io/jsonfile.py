"""Reading a JSON file at the boundary: one-line errors naming the file (and line)."""

from __future__ import annotations

import json
import pathlib
from typing import Any

from footfall.errors import ConfigError
from footfall.io.yamlfile import read_text


def load_json(path: str | pathlib.Path, *, what: str = "file") -> Any:
    """Parse a JSON file; a missing file, unreadable file or syntax error is a ConfigError."""
    text = read_text(path, what=what)
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise ConfigError(f"{path}:{exc.lineno}: not valid JSON: {exc.msg}") from None
