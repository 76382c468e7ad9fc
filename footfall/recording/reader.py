"""Read a footfall MCAP recording by streaming its records, closed cleanly or not.

We do not use the file's index: a recorder killed with SIGKILL leaves a file with no summary or
footer, and reading it must still give every message up to the last flushed chunk.  So the
reader walks the records from the start (MCAP's own order, which is the order the recorder
received the messages) and stops at a record that runs past the end of the file.  Anything
else that does not parse (bad magic, an unknown record, a chunk that fails its CRC or does not
decompress) is a ``ConfigError`` naming the file and the byte offset.

Decoding is bounded: a length field is checked against the bytes actually present before any
allocation, and a chunk's declared uncompressed size is capped.
"""

from __future__ import annotations

import dataclasses
import os
import struct
import zlib
from collections.abc import Iterator
from typing import BinaryIO

import zstandard

from footfall.errors import ConfigError

MAGIC = b"\x89MCAP0\r\n"
MAX_CHUNK_BYTES = 1 << 30

OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK = 0x01, 0x02, 0x03, 0x04, 0x05, 0x06
OP_METADATA, OP_DATA_END = 0x0C, 0x0F
KNOWN_OPCODES = frozenset(range(0x01, 0x10))

_REC = struct.Struct("<BQ")
_MSG = struct.Struct("<HIQQ")
_U16, _U32, _U64 = struct.Struct("<H"), struct.Struct("<I"), struct.Struct("<Q")
_CHUNK_HEAD = struct.Struct("<QQQI")


@dataclasses.dataclass(frozen=True, slots=True, kw_only=True)
class BagChannel:
    """One recorded topic: its MCAP channel and the schema attached to it."""

    channel_id: int
    topic: str
    message_encoding: str
    schema_name: str
    schema_encoding: str
    schema_data: bytes
    metadata: dict[str, str]


@dataclasses.dataclass(frozen=True, slots=True, kw_only=True)
class BagMessage:
    """One recorded message: exact ``payload`` bytes, receive time and header stamp (ns)."""

    topic: str
    payload: bytes
    log_time_ns: int
    publish_time_ns: int
    sequence: int
    channel: BagChannel


@dataclasses.dataclass(slots=True, kw_only=True)
class ScanState:
    """What streaming a file found out besides the messages (filled in as it goes)."""

    profile: str = ""
    library: str = ""
    metadata: dict[str, dict[str, str]] = dataclasses.field(default_factory=dict)
    channels: dict[int, BagChannel] = dataclasses.field(default_factory=dict)
    chunk_count: int = 0
    data_end: bool = False
    footer: bool = False
    trailing_magic: bool = False
    readable_bytes: int = 0
    size_bytes: int = 0

    @property
    def closed_cleanly(self) -> bool:
        """The writer wrote its footer: it was closed, not killed."""
        return self.data_end and self.footer and self.trailing_magic


class _Cursor:
    """A bounded view of bytes: every read checks the length first."""

    __slots__ = ("buf", "pos", "end", "where")

    def __init__(self, buf: bytes, where: str, pos: int = 0, end: int | None = None):
        self.buf, self.pos, self.where = buf, pos, where
        self.end = len(buf) if end is None else end

    def take(self, n: int) -> bytes:
        if n < 0 or self.pos + n > self.end:
            raise ConfigError(f"{self.where}: record field runs past its record (offset {self.pos})")
        out = self.buf[self.pos:self.pos + n]
        self.pos += n
        return out

    def u16(self) -> int:
        return _U16.unpack(self.take(2))[0]

    def u32(self) -> int:
        return _U32.unpack(self.take(4))[0]

    def u64(self) -> int:
        return _U64.unpack(self.take(8))[0]

    def string(self) -> str:
        raw = self.take(self.u32())
        try:
            return raw.decode("utf-8")
        except UnicodeDecodeError:
            raise ConfigError(f"{self.where}: a string is not UTF-8 (offset {self.pos})") from None

    def string_map(self) -> dict[str, str]:
        length = self.u32()
        stop = self.pos + length
        if stop > self.end:
            raise ConfigError(f"{self.where}: a map runs past its record (offset {self.pos})")
        out: dict[str, str] = {}
        while self.pos < stop:
            key = self.string()
            out[key] = self.string()
        return out


class BagScanner:
    """Streams one file's records; ``messages()`` yields them, ``state`` collects the rest."""

    def __init__(self, path: str | os.PathLike) -> None:
        self.path = os.fspath(path)
        self.state = ScanState()
        self._schemas: dict[int, tuple[str, str, bytes]] = {}

    def messages(self) -> Iterator[BagMessage]:
        try:
            with open(self.path, "rb") as handle:
                size = os.fstat(handle.fileno()).st_size
                self.state.size_bytes = size
                if size == 0:
                    raise ConfigError(f"{self.path}: file is empty (0 bytes), not an MCAP recording")
                yield from self._records(handle, size)
        except FileNotFoundError:
            raise ConfigError(f"{self.path}: no such recording") from None
        except IsADirectoryError:
            raise ConfigError(f"{self.path}: is a directory, not a recording") from None
        except PermissionError:
            raise ConfigError(f"{self.path}: permission denied") from None

    def _records(self, handle: BinaryIO, size: int) -> Iterator[BagMessage]:
        # ``size`` is taken once: a file still being written is read up to that point.
        if size < len(MAGIC) or handle.read(len(MAGIC)) != MAGIC:
            raise ConfigError(f"{self.path}: not an MCAP file (bad magic at byte 0)")
        pos = len(MAGIC)
        self.state.readable_bytes = pos
        while pos + _REC.size <= size:
            head = handle.read(_REC.size)
            opcode, length = _REC.unpack(head)
            if opcode not in KNOWN_OPCODES:
                raise ConfigError(f"{self.path}: corrupted: unknown record opcode {opcode:#04x} "
                                  f"at byte {pos}")
            body_start = pos + _REC.size
            if length > size - body_start:
                # The writer was stopped in the middle of this record: the end of what we read.
                return
            body = handle.read(length)
            where = f"{self.path}: record at byte {pos}"
            cur = _Cursor(body, where)
            if opcode == OP_CHUNK:
                yield from self._chunk(cur, pos)
            elif opcode in (OP_SCHEMA, OP_CHANNEL, OP_MESSAGE):
                message = self._plain(opcode, cur)
                if message is not None:
                    yield message
            elif opcode == OP_HEADER:
                self.state.profile, self.state.library = cur.string(), cur.string()
            elif opcode == OP_METADATA:
                name = cur.string()
                self.state.metadata[name] = cur.string_map()
            elif opcode == OP_DATA_END:
                self.state.data_end = True
            elif opcode == OP_FOOTER:
                self.state.footer = True
            pos = body_start + length
            self.state.readable_bytes = pos
            if self.state.footer:
                break
        if self.state.footer and handle.read(len(MAGIC)) == MAGIC:
            self.state.trailing_magic = True
            self.state.readable_bytes = pos + len(MAGIC)

    def _plain(self, opcode: int, cur: _Cursor) -> BagMessage | None:
        if opcode == OP_SCHEMA:
            schema_id = cur.u16()
            name, encoding = cur.string(), cur.string()
            self._schemas[schema_id] = (name, encoding, cur.take(cur.u32()))
            return None
        if opcode == OP_CHANNEL:
            channel_id, schema_id = cur.u16(), cur.u16()
            topic, encoding = cur.string(), cur.string()
            meta = cur.string_map()
            name, schema_encoding, data = self._schemas.get(schema_id, ("", "", b""))
            if schema_id and schema_id not in self._schemas:
                raise ConfigError(f"{cur.where}: channel {topic!r} names unknown schema {schema_id}")
            self.state.channels[channel_id] = BagChannel(
                channel_id=channel_id, topic=topic, message_encoding=encoding, schema_name=name,
                schema_encoding=schema_encoding, schema_data=data, metadata=meta,
            )
            return None
        channel_id, sequence, log_time, publish_time = _MSG.unpack(cur.take(_MSG.size))
        channel = self.state.channels.get(channel_id)
        if channel is None:
            raise ConfigError(f"{cur.where}: message on unknown channel {channel_id}")
        return BagMessage(topic=channel.topic, payload=cur.take(cur.end - cur.pos),
                          log_time_ns=log_time, publish_time_ns=publish_time, sequence=sequence,
                          channel=channel)

    def _chunk(self, cur: _Cursor, offset: int) -> Iterator[BagMessage]:
        _start, _end, raw_size, crc = _CHUNK_HEAD.unpack(cur.take(_CHUNK_HEAD.size))
        compression = cur.string()
        data = cur.take(cur.u64())
        if raw_size > MAX_CHUNK_BYTES:
            raise ConfigError(f"{self.path}: corrupted: chunk at byte {offset} claims "
                              f"{raw_size} bytes uncompressed")
        if compression == "zstd":
            try:
                raw = zstandard.ZstdDecompressor().decompress(data, max_output_size=raw_size)
            except zstandard.ZstdError as exc:
                raise ConfigError(f"{self.path}: corrupted: chunk at byte {offset} does not "
                                  f"decompress ({exc})") from None
        elif compression == "":
            raw = data
        else:
            raise ConfigError(f"{self.path}: chunk at byte {offset} uses unsupported "
                              f"compression {compression!r}")
        if len(raw) != raw_size or (crc and zlib.crc32(raw) != crc):
            raise ConfigError(f"{self.path}: corrupted: chunk at byte {offset} fails its CRC")
        self.state.chunk_count += 1
        where = f"{self.path}: chunk at byte {offset}"
        pos, end = 0, len(raw)
        while pos < end:
            if pos + _REC.size > end:
                raise ConfigError(f"{where}: truncated record inside the chunk")
            opcode, length = _REC.unpack_from(raw, pos)
            body = pos + _REC.size
            if length > end - body:
                raise ConfigError(f"{where}: record runs past the chunk")
            if opcode in (OP_SCHEMA, OP_CHANNEL, OP_MESSAGE):
                message = self._plain(opcode, _Cursor(raw, where, body, body + length))
                if message is not None:
                    yield message
            pos = body + length


def iter_messages(path: str | os.PathLike, *, topics: set[str] | None = None) -> Iterator[BagMessage]:
    """Every message of the recording in file order (receive order), optionally some topics."""
    for message in BagScanner(path).messages():
        if topics is None or message.topic in topics:
            yield message
