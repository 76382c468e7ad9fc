"""Which schema a recorded topic carries: the message type's file from ``messages/``.

The recording attaches the schema file's bytes to the topic's channel, so a recording made
today still says, years later, what its payloads meant; and standard MCAP tools list the type.
"""

from __future__ import annotations

import dataclasses
import functools
import logging
import pathlib

_log = logging.getLogger(__name__)

# The wire payload is MessagePack (SPEC §2); MCAP has no well-known name for it.
MESSAGE_ENCODING = "msgpack"
MESSAGES_DIR = pathlib.Path(__file__).resolve().parents[2] / "messages"


@dataclasses.dataclass(frozen=True, slots=True, kw_only=True)
class TopicSchema:
    """The schema attached to a channel: ``name`` is the message type (``GroundProfile``)."""

    name: str
    encoding: str
    data: bytes
    version: int = 0
    latched: bool = False


def _schema_encoding(path: pathlib.Path) -> str:
    return {".json": "jsonschema"}.get(path.suffix, f"footfall{path.suffix or '-schema'}")


@functools.cache
def _type_files() -> dict[str, pathlib.Path]:
    """Message type name -> schema file, from ``messages/`` (one file per type)."""
    if not MESSAGES_DIR.is_dir():
        return {}
    files: dict[str, pathlib.Path] = {}
    for path in sorted(MESSAGES_DIR.iterdir()):
        if path.is_file() and not path.name.startswith(("_", ".")):
            files.setdefault(path.stem, path)
    return files


def _topic_type(topic: str) -> tuple[str, bool] | None:
    """(type name, latched) of a registered topic, from the footfall.msg topic registry."""
    try:
        from footfall.msg import topic_info  # the bus's topic registry (docs/bus.md)
    except ImportError:
        return None
    info = topic_info(topic)
    if info is None:
        return None
    return info.type_name, bool(info.latched)


@functools.cache
def schema_for_topic(topic: str) -> TopicSchema | None:
    """The schema of ``topic`` (None for an unregistered topic: it records with no schema)."""
    found = _topic_type(topic)
    if found is None:
        return None
    type_name, latched = found
    path = _type_files().get(type_name)
    if path is None:
        for stem, candidate in _type_files().items():
            if stem.replace("_", "").lower() == type_name.lower():
                path = candidate
                break
    if path is None:
        _log.warning("no schema file for %s (topic %s) in %s", type_name, topic, MESSAGES_DIR)
        return TopicSchema(name=type_name, encoding="", data=b"", latched=latched)
    data = path.read_bytes()
    return TopicSchema(name=type_name, encoding=_schema_encoding(path), data=data,
                       version=_schema_version(type_name), latched=latched)


def _schema_version(type_name: str) -> int:
    try:
        from footfall.msg import SCHEMA_VERSION
    except ImportError:
        return 0
    return int(SCHEMA_VERSION)
