"""Turn a recorded payload into plain data for ``footfall bag cat`` (text or JSON).

With the message types of ``footfall.msg`` the payload decodes (and validates) as its type, old
schema versions included; a topic footfall does not know is shown as its raw MessagePack.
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


def _typed_decoder():
    try:
        from footfall.msg import decode_topic  # the bus's decode entry (docs/bus.md)
    except ImportError:
        return None
    return decode_topic


def decode_payload(topic: str, payload: bytes) -> Any:
    """The message as plain data: dicts, lists, numbers, strings (arrays become lists).

    Raises ``MessageError`` naming the topic when the payload does not decode.
    """
    if len(payload) > MAX_PAYLOAD_BYTES:
        raise MessageError(f"{topic}: payload of {len(payload)} bytes exceeds the limit")
    decoder = _typed_decoder()
    if decoder is not None:
        message = decoder(topic, payload)
        if message is not None:
            return to_plain(message)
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
