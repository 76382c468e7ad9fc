"""Which schema a recorded channel carries: the message type's file from ``messages/``.

The type is the one the first payload on a topic names in its header (``header.type``), so a
remapped or namespaced topic gets its schema too.  The recording attaches the schema file's
bytes to the channel, so a recording made today still says, later, what its payloads meant
(and which revision of the type wrote them); standard MCAP tools list the type name.
"""

from __future__ import annotations

import dataclasses
import functools
import logging
import pathlib

_log = logging.getLogger(__name__)

# The wire payload is MessagePack (SPEC §2); MCAP has no well-known name for it.
MESSAGE_ENCODING = "msgpack"
# messages/<Type>.json describes fields, types, units (footfall.msg writes them); it is not
# JSON Schema proper, so it gets a name of its own.
SCHEMA_ENCODING = "footfall-msg/json"
MESSAGES_DIR = pathlib.Path(__file__).resolve().parents[2] / "messages"


@dataclasses.dataclass(frozen=True, slots=True, kw_only=True)
class TopicSchema:
    """The schema attached to a channel: ``name`` is the message type (``GroundProfile``)."""

    name: str
    encoding: str
    data: bytes
    revision: int = 0


def _revision(type_name: str) -> int:
    try:
        from footfall.msg import TYPES_BY_NAME
    except ImportError:
        return 0
    cls = TYPES_BY_NAME.get(type_name)
    return int(getattr(cls, "REVISION", 0)) if cls is not None else 0


@functools.cache
def schema_for_type(type_name: str) -> TopicSchema | None:
    """The schema of message type ``type_name`` (None when it has no file in messages/)."""
    if not type_name or "/" in type_name or type_name.startswith("."):
        return None
    path = MESSAGES_DIR / f"{type_name}.json"
    if not path.is_file():
        _log.warning("no schema file %s for message type %s", path, type_name)
        return None
    return TopicSchema(name=type_name, encoding=SCHEMA_ENCODING, data=path.read_bytes(),
                       revision=_revision(type_name))


def schema_for(topic: str, type_name: str) -> TopicSchema | None:
    """The ``BagWriter`` hook: a channel's schema from its first message's header type."""
    del topic  # the header names the type; the topic table is not needed
    return schema_for_type(type_name)
