"""Record raw bus traffic to MCAP with two threads: one drains the socket, one writes.

Why two threads: compressing and writing a chunk takes milliseconds; if the same thread also
received, the socket's queue would fill meanwhile and, past the high-water mark, the broker
would drop.  The receiver thread only moves raw frames into a queue of batches (pyzmq releases
the GIL while it waits), the writer thread does the MCAP work.  If the writer falls behind, the
queue grows; past ``backlog_warn`` messages the recorder says so, with the counts.

Loss is measured, not assumed: each (topic, agent) stream's header ``seq`` should go up by one;
a jump is counted as that many messages missed (a restart of the publisher, seq going back,
is counted as a restart, not a loss).
"""

from __future__ import annotations

import collections
import dataclasses
import logging
import threading
import time
from collections.abc import Callable

from footfall.recording.writer import BagWriter

_log = logging.getLogger(__name__)

# (topic, payload bytes, receive wall time ns)
RawMessage = tuple[str, bytes, int]


@dataclasses.dataclass(slots=True)
class RecordStats:
    """Counts of one recording session."""

    received: int = 0
    written: int = 0
    payload_bytes: int = 0
    missed: int = 0
    restarts: int = 0
    backlog_max: int = 0
    behind_warnings: int = 0
    elapsed_s: float = 0.0

    def summary(self) -> str:
        rate = self.written / self.elapsed_s if self.elapsed_s > 0 else 0.0
        text = (f"{self.written} messages ({self.payload_bytes} payload bytes) in "
                f"{self.elapsed_s:.2f} s, {rate:.0f} msg/s")
        if self.missed:
            text += f"; {self.missed} messages MISSED (sequence gaps)"
        if self.backlog_max:
            text += f"; largest backlog {self.backlog_max}"
        return text


class SeqTracker:
    """Counts missed messages from header sequence numbers, per (topic, agent) stream."""

    def __init__(self) -> None:
        self._last: dict[tuple[str, str], int] = {}
        self.missed = 0
        self.restarts = 0

    def see(self, topic: str, agent: str, seq: int) -> None:
        key = (topic, agent)
        last = self._last.get(key)
        self._last[key] = seq
        if last is None:
            return
        if seq > last + 1:
            self.missed += seq - last - 1
        elif seq <= last:
            self.restarts += 1


class Recorder:
    """Moves raw messages from ``receive`` into ``writer`` until ``stop`` is set.

    ``receive(timeout_s)`` returns a list of raw messages (empty on timeout) and is called only
    from the receiver thread.  ``settle()``, called once on stop, returns when everything the
    broker forwarded before the stop has arrived (a probe round trip); what arrived is then
    drained, so a graceful stop loses nothing in flight.  ``peek(payload)`` returns ``(seq, stamp_ns, agent, type_name)``
    of a payload's header, or ``None`` when it has none (it is then recorded all the same).
    """

    def __init__(
        self,
        writer: BagWriter,
        receive: Callable[[float], list[RawMessage]],
        *,
        peek: Callable[[bytes], tuple[int, int, str, str] | None] = lambda _p: None,
        settle: Callable[[], None] | None = None,
        backlog_warn: int = 50_000,
        stop: threading.Event | None = None,
    ) -> None:
        self.writer = writer
        self._receive = receive
        self._settle = settle
        self._peek = peek
        self._backlog_warn = backlog_warn
        self.stop = stop or threading.Event()
        self.stats = RecordStats()
        self.seq = SeqTracker()
        self._batches: collections.deque[list[RawMessage]] = collections.deque()
        self._queued = 0
        self._lock = threading.Lock()
        self._wake = threading.Event()
        self._receiver_done = threading.Event()
        self._receiver_error: BaseException | None = None

    def _receiver(self) -> None:
        try:
            while not self.stop.is_set():
                self._queue(self._receive(0.05))
            if self._settle is not None:
                self._settle()
            while self._queue(self._receive(0.0)):
                pass
        except Exception as exc:  # noqa: BLE001 (re-raised in the writer thread)
            self._receiver_error = exc
        finally:
            self._receiver_done.set()
            self._wake.set()

    def _queue(self, batch: list[RawMessage]) -> bool:
        if not batch:
            return False
        with self._lock:
            self._batches.append(batch)
            self._queued += len(batch)
            self.stats.received += len(batch)
        self._wake.set()
        return True

    def _write_batch(self, batch: list[RawMessage]) -> None:
        writer, peek, seq = self.writer, self._peek, self.seq
        for topic, payload, wall_ns in batch:
            header = peek(payload)
            if header is None:
                stamp_ns, number, type_name = wall_ns, 0, ""
            else:
                number, stamp_ns, agent, type_name = header
                seq.see(topic, agent, number)
            writer.write(topic, payload, log_time_ns=wall_ns, publish_time_ns=stamp_ns,
                         sequence=number, type_name=type_name)
            self.stats.payload_bytes += len(payload)
        self.stats.written += len(batch)

    def run(self, *, duration_s: float | None = None) -> RecordStats:
        """Record until ``stop`` is set (or ``duration_s`` passes); the writer is not closed."""
        started = time.monotonic()
        deadline = None if duration_s is None else started + duration_s
        thread = threading.Thread(target=self._receiver, name="recorder-receive", daemon=True)
        thread.start()
        next_warning = 0.0
        try:
            while True:
                if deadline is not None and time.monotonic() >= deadline:
                    self.stop.set()
                if self._batches:
                    with self._lock:
                        batch = self._batches.popleft()
                        backlog = self._queued
                        self._queued -= len(batch)
                    self.stats.backlog_max = max(self.stats.backlog_max, backlog)
                    now = time.monotonic()
                    if backlog > self._backlog_warn and now >= next_warning:
                        # Once a second at most: a long stall must not flood the log.
                        next_warning = now + 1.0
                        self.stats.behind_warnings += 1
                        _log.warning("recorder falling behind: %s messages queued, %s received, "
                                     "%s written", backlog, self.stats.received, self.stats.written)
                    self._write_batch(batch)
                    self.writer.maybe_flush()
                    continue
                if self._receiver_done.is_set():
                    break
                self.writer.maybe_flush()
                # Woken by the next batch; the timeout keeps flushes at least every 0.1 s.
                self._wake.wait(0.1 if deadline is None else max(0.0, min(0.1, deadline - time.monotonic())))
                self._wake.clear()
        finally:
            self.stop.set()
            thread.join(timeout=5.0)
            self.stats.elapsed_s = time.monotonic() - started
            self.stats.missed, self.stats.restarts = self.seq.missed, self.seq.restarts
        if self._receiver_error is not None:
            raise self._receiver_error
        return self.stats
