"""Write bus traffic to an MCAP file that stays readable if the writer is killed.

One channel per topic, the topic's schema file from ``messages/`` attached as the channel's
schema, chunks compressed with zstd.  Each record holds the exact payload bytes that crossed the
bus: ``log_time`` is the receive wall time and ``publish_time`` the header's ``stamp_ns``.

Crash safety: an MCAP file only gets its index (the summary and footer) at the end, so a
SIGKILLed writer leaves a file with no footer.  We close a chunk and hand it to the kernel at
least every ``flush_period_s`` (1 s), so what a crash loses is at most the chunk in progress;
``footfall.recording.reader`` reads such a file by streaming its chunks.
"""

from __future__ import annotations

import logging
import os
import time
from collections.abc import Callable
from typing import BinaryIO

from mcap.writer import CompressionType, IndexType, Writer

from footfall import __version__
from footfall.errors import ConfigError
from footfall.recording.schemas import MESSAGE_ENCODING, TopicSchema

_log = logging.getLogger(__name__)

PROFILE = "footfall"
LIBRARY = f"footfall-recorder/{__version__}"
# The recorder checks every 0.1 s: 0.9 s keeps every message on disk within 1 s of its arrival.
DEFAULT_FLUSH_PERIOD_S = 0.9
# A chunk also closes when it reaches this many uncompressed bytes (the mcap default).
DEFAULT_CHUNK_SIZE_BYTES = 1 << 20


class BagWriter:
    """An open MCAP recording.  Not thread-safe: one writer thread owns it.

    ``schema_for(topic, type_name)`` returns the ``TopicSchema`` to attach to a new channel (the
    type is the first message's header type), or ``None`` for no known schema (the channel then
    has schema id 0, as MCAP allows).
    """

    def __init__(
        self,
        path: str | os.PathLike,
        *,
        schema_for: Callable[[str, str], TopicSchema | None] | None = None,
        flush_period_s: float = DEFAULT_FLUSH_PERIOD_S,
        chunk_size_bytes: int = DEFAULT_CHUNK_SIZE_BYTES,
        metadata: dict[str, str] | None = None,
    ) -> None:
        if not flush_period_s > 0:
            raise ValueError(f"flush_period_s must be > 0, got {flush_period_s!r}")
        self.path = os.fspath(path)
        try:
            self._file: BinaryIO = open(self.path, "wb")  # noqa: SIM115 (closed in close())
        except OSError as exc:
            raise ConfigError(f"{self.path}: cannot write the recording: {exc.strerror}") from None
        self._writer = Writer(
            self._file, chunk_size=chunk_size_bytes, compression=CompressionType.ZSTD,
            # Chunk indexes are enough for standard tools; per-message indexes would add
            # 16 bytes a message to every flush (20,000 a second) for lookups we never do.
            index_types=IndexType.CHUNK | IndexType.ATTACHMENT | IndexType.METADATA,
        )
        self._writer.start(profile=PROFILE, library=LIBRARY)
        if metadata:
            self._writer.add_metadata("footfall", dict(metadata))
        self._schema_for = schema_for or (lambda _topic, _type: None)
        self._channels: dict[str, int] = {}
        self._schemas: dict[tuple[str, bytes], int] = {}
        self._flush_period_ns = int(flush_period_s * 1e9)
        self._last_flush_ns = time.monotonic_ns()
        self._pending = 0
        self.message_count = 0
        self.payload_bytes = 0
        self.closed = False
        # The header (and metadata) reach the disk at once, so even an instant crash leaves
        # a file that reads as an empty, unclosed recording.
        try:
            self._file.flush()
        except OSError as exc:
            self.closed = True
            try:
                self._file.close()
            except OSError:
                pass  # the same failure again; the first one is what we report
            raise self._write_failed(exc) from None

    def _channel(self, topic: str, type_name: str) -> int:
        channel_id = self._channels.get(topic)
        if channel_id is not None:
            return channel_id
        schema = self._schema_for(topic, type_name)
        schema_id = 0
        meta: dict[str, str] = {}
        if schema is not None:
            key = (schema.name, schema.data)
            schema_id = self._schemas.get(key, 0)
            if not schema_id:
                schema_id = self._writer.register_schema(schema.name, schema.encoding, schema.data)
                self._schemas[key] = schema_id
            meta = {"type": schema.name, "revision": str(schema.revision)}
        elif type_name:
            meta = {"type": type_name}
        channel_id = self._writer.register_channel(topic, MESSAGE_ENCODING, schema_id, meta)
        self._channels[topic] = channel_id
        return channel_id

    def write(
        self,
        topic: str,
        payload: bytes,
        *,
        log_time_ns: int,
        publish_time_ns: int,
        sequence: int = 0,
        type_name: str = "",
    ) -> None:
        """Append one message (exact ``payload`` bytes) to the chunk in progress.

        ``type_name`` (the header's type) picks the schema when this is the topic's first message.
        """
        try:
            self._writer.add_message(
                self._channel(topic, type_name), log_time=log_time_ns, data=payload,
                publish_time=publish_time_ns, sequence=sequence & 0xFFFFFFFF,
            )
        except OSError as exc:  # a full chunk is written here: the disk may be full
            raise self._write_failed(exc) from None
        self.message_count += 1
        self.payload_bytes += len(payload)
        self._pending += 1
        if self._pending >= 256:
            self.maybe_flush()

    def maybe_flush(self, now_ns: int | None = None) -> bool:
        """Flush if the last flush is ``flush_period_s`` old; call this every 0.1 s or more often."""
        now_ns = time.monotonic_ns() if now_ns is None else now_ns
        self._pending = 0
        if now_ns - self._last_flush_ns < self._flush_period_ns:
            return False
        self.flush()
        return True

    def flush(self) -> None:
        """Close the chunk in progress and hand everything written to the kernel.

        No fsync here (it would cost a disk round trip every flush period): a killed process
        loses nothing the kernel holds; only a power cut would, and ``close`` syncs the file.
        """
        try:
            self._writer.flush()
        except OSError as exc:
            raise self._write_failed(exc) from None
        self._last_flush_ns = time.monotonic_ns()

    def _write_failed(self, exc: OSError) -> ConfigError:
        return ConfigError(f"{self.path}: writing the recording failed: {exc.strerror or exc} "
                           f"({self.message_count} messages written before)")

    def close(self) -> None:
        """Write the index, statistics and footer, and sync the file to disk: it is then
        'closed cleanly', and a power cut after ``close`` returns loses nothing."""
        if self.closed:
            return
        self.closed = True
        try:
            self._writer.finish()
            self._file.flush()
            os.fsync(self._file.fileno())
        except OSError as exc:
            raise self._write_failed(exc) from None
        finally:
            try:
                self._file.close()
            except OSError:
                pass  # already reported by finish()
        _log.info("closed %s: %s messages, %s payload bytes", self.path, self.message_count,
                  self.payload_bytes)

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()
