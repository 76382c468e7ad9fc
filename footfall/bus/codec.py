"""The one codec of the bus: typed message <-> MessagePack payload, bounded and validated.

Payload layout (messages/README.md has the full contract)::

    [header, body]        a MessagePack array of two maps
    header = {"version": 1, "type": "JointFrame", "seq": 12, "stamp_ns": ..., "wall_ns": ...,
              "agent": "a1", "frame_id": "world", "latched": false}
    body   = {"t_s": 0.5, ..., "points_m": {"dtype": "<f8", "shape": [11, 3], "data": <bin>}}

Decoding is bounded before anything is allocated: the payload size is checked first, and the
unpacker's own limits (string, bin, array and map lengths) are set from it, so a hostile length
field fails instead of allocating.  Then every field is validated (footfall.msg.spec).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import msgpack

from footfall.msg import TYPES_BY_NAME, WIRE_VERSION, Header, InvalidMessage
from footfall.msg.spec import MAX_LIST_LEN, decoder_for, from_wire, to_wire

MAX_MESSAGE_BYTES = 256 * 1024 * 1024
"""Default largest payload a receiver accepts (a 4M-triangle mesh fits)."""


@dataclass(frozen=True, slots=True, kw_only=True)
class Limits:
    """Receiver-side bounds; ``max_message_bytes`` is checked before unpacking."""

    max_message_bytes: int = MAX_MESSAGE_BYTES
    max_container_len: int = max(MAX_LIST_LEN, 1024)


DEFAULT_LIMITS = Limits()
_SMALL = min(DEFAULT_LIMITS.max_message_bytes, DEFAULT_LIMITS.max_container_len)
_unpackb = msgpack.unpackb


def _header_decoder():
    global _HEADER
    if _HEADER is None:
        _HEADER = decoder_for(Header)
    return _HEADER


_HEADER = None


def _header_map(msg: Any, header: Header) -> dict[str, Any]:
    return {
        "version": header.version, "type": type(msg).WIRE_NAME, "seq": header.seq,
        "stamp_ns": header.stamp_ns, "wall_ns": header.wall_ns, "agent": header.agent,
        "frame_id": header.frame_id, "latched": header.latched,
    }


def encode(msg: Any, *, header: Header | None = None) -> bytes:
    """The payload bytes of ``msg`` with ``header`` (default: ``msg.header``)."""
    head = msg.header if header is None else header
    return msgpack.packb([_header_map(msg, head), to_wire(msg)], use_bin_type=True)


def encode_struct(obj: Any) -> bytes:
    """A header-less struct (Header, Footstep) alone, for golden samples and tests."""
    return msgpack.packb(to_wire(obj), use_bin_type=True)


def _unpack(payload: Any, limits: Limits) -> Any:
    if not isinstance(payload, (bytes, bytearray, memoryview)):
        raise InvalidMessage("", "type", f"payload must be bytes, got {type(payload).__name__}")
    size = len(payload)
    if size > limits.max_message_bytes:
        raise InvalidMessage("", "too_large", f"payload of {size} bytes exceeds "
                                              f"{limits.max_message_bytes}")
    # No container or string can be longer than the payload itself, nor than our own limit.
    n = min(size, limits.max_container_len)
    try:
        return msgpack.unpackb(
            payload, raw=False, strict_map_key=True, use_list=True,
            max_str_len=size, max_bin_len=size, max_array_len=n, max_map_len=n, max_ext_len=0,
        )
    except msgpack.ExtraData:
        raise InvalidMessage("", "malformed", "trailing bytes after the payload") from None
    except (ValueError, TypeError, msgpack.UnpackException) as exc:
        raise _not_msgpack(exc) from None


def _not_msgpack(exc: Exception) -> InvalidMessage:
    # Truncated data, bad UTF-8, invalid type bytes, over-deep nesting, limits exceeded.
    reason = str(exc).splitlines()[0][:80] if str(exc) else type(exc).__name__
    return InvalidMessage("", "malformed", f"not valid MessagePack ({reason})")


def _split(obj: Any) -> tuple[Header, Any]:
    if type(obj) is not list or len(obj) != 2:
        raise InvalidMessage("", "framing", "payload is not a [header, body] array")
    header = _header_decoder()(obj[0], "header", None)
    if header.version != WIRE_VERSION:
        raise InvalidMessage("header.version", "version",
                             f"wire version {header.version} is not {WIRE_VERSION}")
    return header, obj[1]


def decode(payload: Any, expected: type | None = None, *, topic: str = "",
           limits: Limits = DEFAULT_LIMITS) -> Any:
    """Validate ``payload`` and return the typed message, its ``header`` filled in.

    ``expected``: the class the topic carries; a message of another type is rejected.  Without
    it the header's ``type`` picks the class.  Raises ``InvalidMessage`` (a ``MessageError``)
    naming ``topic`` and the field.
    """
    try:
        if type(payload) is bytes and len(payload) <= _SMALL and limits is DEFAULT_LIMITS:
            # The common case inlined (one call less per layer): a small payload under the
            # default limits, where every container and string is bounded by the payload size.
            # msgpack >= 1.0 derives unpackb's max_str/bin/array_len from the buffer length (and
            # max_map_len = half of it), exactly the bounds _unpack passes, so they are not
            # parsed as keywords on every message; raw=False, strict_map_key, use_list are the
            # defaults.  (tests/msg checks that a hostile length field still fails at once.)
            try:
                obj = _unpackb(payload, max_ext_len=0)
            except msgpack.ExtraData:
                raise InvalidMessage("", "malformed", "trailing bytes after the payload") from None
            except (ValueError, TypeError, msgpack.UnpackException) as exc:
                raise _not_msgpack(exc) from None
        else:
            obj = _unpack(payload, limits)
        header, body = _split(obj)
        cls = expected
        if cls is None:
            cls = TYPES_BY_NAME.get(header.type)
            if cls is None or cls is Header:
                raise InvalidMessage("header.type", "type", f"unknown message type {header.type!r}")
        elif header.type != cls.WIRE_NAME:
            raise InvalidMessage("header.type", "wrong_type",
                                 f"expected {cls.WIRE_NAME}, got {header.type!r}")
        return decoder_for(cls)(body, "", header)
    except InvalidMessage as exc:
        raise exc.with_topic(topic) if topic else exc from None
    except RecursionError:
        raise InvalidMessage("", "malformed", "nesting too deep", topic=topic) from None


def decode_struct(cls: type, payload: bytes, *, limits: Limits = DEFAULT_LIMITS) -> Any:
    """The inverse of ``encode_struct``."""
    return from_wire(cls, _unpack(payload, limits))


def peek_header(payload: Any, *, limits: Limits = DEFAULT_LIMITS) -> Header:
    """The header alone, without decoding the body (cheap for large messages).

    Raises ``InvalidMessage`` when the payload does not start with a valid header.
    """
    if not isinstance(payload, (bytes, bytearray, memoryview)):
        raise InvalidMessage("", "type", "payload must be bytes")
    if len(payload) > limits.max_message_bytes:
        raise InvalidMessage("", "too_large", f"payload of {len(payload)} bytes is too large")
    n = min(len(payload), 64)
    unpacker = msgpack.Unpacker(raw=False, strict_map_key=True, max_buffer_size=max(len(payload), 1),
                                max_str_len=4096, max_bin_len=0, max_array_len=n, max_map_len=n,
                                max_ext_len=0)
    try:
        unpacker.feed(payload)
        if unpacker.read_array_header() != 2:
            raise InvalidMessage("", "framing", "payload is not a [header, body] array")
        head = unpacker.unpack()
    except InvalidMessage:
        raise
    except (ValueError, TypeError, msgpack.UnpackException, msgpack.OutOfData) as exc:
        raise InvalidMessage("header", "malformed", f"unreadable header ({type(exc).__name__})") from None
    return from_wire(Header, head, "header")


def peek_stamp_ns(payload: Any) -> int:
    """The header's ``stamp_ns`` (sim time) of a payload, for recorders and replayers."""
    return peek_header(payload).stamp_ns
