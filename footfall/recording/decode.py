"""Turn a recorded payload into plain data for ``footfall bag cat`` (text or JSON).

A payload whose header names a ``footfall.msg`` type decodes (and validates) as that type, older
revisions included (fields are only ever added, with defaults); anything else is shown as its
raw MessagePack.
"""

from __future__ import annotations

import base64
import dataclasses
import enum
import math
from typing import Any

import msgpack
import numpy as np

from footfall.errors import MessageError

# Decoding is bounded (SPEC §2): no hostile length field makes us allocate more than this.
MAX_PAYLOAD_BYTES = 256 << 20


def _known_type(payload: bytes) -> bool:
    """True when the payload's header names a footfall message type."""
    from footfall.bus.codec import peek_header
    from footfall.msg import MESSAGE_TYPES

    try:
        header = peek_header(payload)
    except MessageError:
        return False
    return any(cls.WIRE_NAME == header.type for cls in MESSAGE_TYPES)


def decode_payload(topic: str, payload: bytes) -> Any:
    """The message as plain data: dicts, lists, numbers, strings (arrays become lists).

    Raises ``MessageError`` naming the topic when the payload does not decode.
    """
    if len(payload) > MAX_PAYLOAD_BYTES:
        raise MessageError(f"{topic}: payload of {len(payload)} bytes exceeds the limit")
    if _known_type(payload):
        from footfall.bus.codec import decode

        # Validated as its type; fields an older revision did not have take their defaults.
        return to_plain(decode(payload, topic=topic))
    try:
        raw = msgpack.unpackb(payload, raw=False, strict_map_key=False,
                              max_bin_len=MAX_PAYLOAD_BYTES, max_str_len=MAX_PAYLOAD_BYTES)
    except (ValueError, msgpack.ExtraData, msgpack.FormatError, msgpack.StackError) as exc:
        raise MessageError(f"{topic}: payload is not MessagePack ({exc})") from None
    return to_plain(raw)


def to_plain(value: Any) -> Any:
    """Dataclasses, numpy arrays, enums and bytes -> JSON-compatible data."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: to_plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, enum.Enum):
        return to_plain(value.value)
    if isinstance(value, dict):
        return {str(k): to_plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [to_plain(v) for v in value]
    if isinstance(value, bytes | bytearray | memoryview):
        return {"$base64": base64.b64encode(bytes(value)).decode("ascii")}
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    return value
