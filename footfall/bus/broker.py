"""The broker: an XSUB/XPUB forwarder with a last-value cache for latched topics (SPEC §1).

Publishers connect to the XSUB side, subscribers to the XPUB side; every node knows one address
and there is no discovery.  Forwarding runs in C (``zmq.proxy_steerable`` in a thread, see
footfall.bus.transport.BrokerSockets); this module reads the proxy's capture copy to cache and
count, and answers subscriptions by publishing replays through the broker itself.  Latched topics (the header's ``latched`` flag, set by publishers from
the topic table) keep their last message per (topic, agent); when a subscription notice arrives
(XPUB verbose), every cached message the new subscription matches is sent at once, marked as a
replay (topic frame ``topic\\0L``), so a late joiner gets the terrain, profile, plan, model and
skeleton without anyone sleeping.  XPUB cannot address one subscriber, so existing subscribers
of the same topic see the replay too; receivers keep a replay only when they hold nothing yet
(footfall.bus.client.ReplayFilter).

The broker does not validate payloads (receivers do) and forwards malformed frames too (it counts
them; receivers ignore them); it only peeks at headers of latched topics to learn the agent.
Counters go out on ``broker/stats`` every ``stats_period_s`` and at once to a new subscriber of
that topic.  The capture copy is bounded (``capture_hwm`` messages): when this side falls that far
behind, the copy drops (forwarding never waits) and ``capture_dropped`` counts the frames lost.
"""

from __future__ import annotations

import logging
import os
import threading
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from footfall.bus.codec import encode, peek_header
from footfall.bus.transport import CAPTURE_HWM, REPLAY_SUFFIX, TERMINATOR, BrokerSockets, topic_frame
from footfall.errors import MessageError
from footfall.msg import BrokerStatsMsg, Header

log = logging.getLogger(__name__)

STATS_TOPIC = "broker/stats"
_STATS_FRAME = topic_frame(STATS_TOPIC)
MAX_CACHE_ENTRIES = 100_000
_DRAIN = 2000       # messages forwarded per poll before looking at notices again
BATCH_S = 0.005     # the cache and counters read the capture at most this often
_GIVE_UP = 100      # unreadable headers before a topic of unknown kind counts as a stream


@dataclass(slots=True)
class _Topic:
    name: str
    messages: int = 0
    bytes: int = 0
    type: str = ""
    latched: bool | None = None          # unknown until a readable header arrives
    unreadable: int = 0                  # headers that could not be read while still unknown
    cache: dict[str, bytes] = field(default_factory=dict)
    last_count: int = 0
    rate_hz: float = 0.0


class Broker:
    """Bind both sides and forward until ``stop()``.

    ``pub_bind``/``sub_bind`` are ZeroMQ endpoints (``tcp://127.0.0.1:*`` = a random port);
    ``pub_addr``/``sub_addr`` are the endpoints actually bound, for clients to connect to.
    """

    def __init__(self, *, pub_bind: str, sub_bind: str, stats_period_s: float = 1.0,
                 max_cache_entries: int = MAX_CACHE_ENTRIES, capture_hwm: int = CAPTURE_HWM,
                 batch_s: float = BATCH_S) -> None:
        self._sockets = BrokerSockets(pub_bind=pub_bind, sub_bind=sub_bind, capture_hwm=capture_hwm)
        self.pub_addr = self._sockets.pub_addr
        self.sub_addr = self._sockets.sub_addr
        self.stats_period_s = stats_period_s
        self.batch_s = batch_s
        self.max_cache_entries = max_cache_entries
        self._topics: dict[bytes, _Topic] = {}
        self._cache_entries = 0
        self.malformed = 0
        self.cache_full = 0
        self.capture_dropped = 0         # frames the capture queue dropped (lower bound)
        self._stats_seq = 0
        self._started = time.monotonic()
        self._stop = threading.Event()
        self._early: list[list[bytes]] = []
        try:
            self._handshake()
        except BaseException:
            self._sockets.close()
            raise

    def _handshake(self, timeout_s: float = 10.0) -> None:
        """Prove the inject socket's subscription from the XSUB has arrived (a PUB drops what
        it sends before that): send a private probe until the capture shows it forwarded.
        Whatever else is captured meanwhile is kept for ``run``."""
        frame, token = b"_broker/probe" + TERMINATOR, os.urandom(8)
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            self._sockets.inject(frame, token)
            if not self._sockets.poll(0.02):
                continue
            while (parts := self._sockets.recv_captured()) is not None:
                if parts == [frame, token]:
                    return
                self._early.append(parts)
        raise ValueError("broker: its own inproc publisher never connected")

    # ------------------------------------------------------------------ loop

    def stop(self) -> None:
        """Ask ``run`` to return (thread- and signal-safe)."""
        self._stop.set()

    def run(self, *, poll_s: float = 0.05) -> None:
        """Cache, count and answer subscriptions until ``stop()``; closes the sockets after."""
        next_stats = time.monotonic() + self.stats_period_s
        try:
            for parts in self._early:
                self._handle(parts)
            self._early.clear()
            while not self._stop.is_set():
                timeout = min(poll_s, max(0.0, next_stats - time.monotonic()))
                if self._sockets.poll(timeout) and self._drain() < _DRAIN and self.batch_s > 0:
                    # Let the copy queue up a little before reading it again: at 1 kHz one wake-up
                    # per message cost more CPU (and signalling in the proxy thread, on the
                    # forwarding path) than the bookkeeping itself; replays wait at most batch_s.
                    self._stop.wait(self.batch_s)
                now = time.monotonic()
                if now >= next_stats:
                    self._count_capture_drops()
                    self._update_rates(now - next_stats + self.stats_period_s)
                    self._send_stats()
                    next_stats += self.stats_period_s
                    if next_stats < now:   # a long stall: skip, do not burst
                        next_stats = now + self.stats_period_s
        finally:
            self.close()

    def close(self) -> None:
        self._sockets.close()

    # ------------------------------------------------------------------ captured traffic

    def _drain(self) -> int:
        """Handle what the capture holds (at most ``_DRAIN`` messages); returns how many."""
        handle, get = self._handle, self._topics.get
        batch = self._sockets.drain_captured(_DRAIN)
        for parts in batch:
            if len(parts) == 2:                 # the common case inline: a known stream topic
                t = get(parts[0])
                if t is not None and t.latched is False:
                    t.messages += 1
                    t.bytes += len(parts[1])
                    continue
            handle(parts)
        return len(batch)

    def _count_capture_drops(self) -> None:
        """Frames the proxy forwarded that never reached this side (capture queue full).

        Asked after the stats period: the proxy's count covers everything it forwarded before
        answering; draining the capture afterwards reads all of that still queued (plus some
        later frames), so ``forwarded - read`` is a lower bound, exact whenever traffic pauses."""
        forwarded = self._sockets.proxy_frames()
        if forwarded is None:
            return
        for _ in range(100):                    # bounded: a flood cannot keep us here
            if self._drain() < _DRAIN:
                break
        lost = forwarded - self._sockets.captured_frames
        if lost > self.capture_dropped:
            log.warning("broker: the cache/counter copy lost %d frames (capture queue full); "
                        "counters undercount", lost - self.capture_dropped)
            self.capture_dropped = lost

    def _handle(self, parts: list[bytes]) -> None:
        """One captured message: traffic ``[topic, payload]`` or a subscription notice."""
        if len(parts) == 2:
            frame, payload = parts
            t = self._topics.get(frame)
            if t is None:
                # Private topics (probes), our own replays and stats: forwarded, not counted.
                if frame[:1] == b"_" or frame.endswith(REPLAY_SUFFIX) or frame == _STATS_FRAME:
                    return
                t = self._new_topic(frame)
                if t is None:
                    self.malformed += 1
                    return
            t.messages += 1
            t.bytes += len(payload)
            if t.latched is not False:
                self._observe(t, payload)
        elif len(parts) == 1 and parts[0][:1] in (b"\x00", b"\x01"):
            if parts[0][:1] == b"\x01":
                self._on_subscribe(parts[0][1:])
        else:
            self.malformed += 1

    def _new_topic(self, frame: bytes) -> _Topic | None:
        if not frame.endswith(TERMINATOR) or len(frame) < 2 or TERMINATOR in frame[:-1]:
            return None
        try:
            name = frame[:-1].decode("ascii")
        except UnicodeDecodeError:
            return None
        t = _Topic(name=name)
        self._topics[frame] = t
        return t

    def _observe(self, t: _Topic, payload: bytes) -> None:
        """Learn a topic's type and latched flag from its first readable header; cache latched."""
        try:
            header = peek_header(payload)
        except MessageError:
            if t.latched is None:
                t.unreadable += 1
                if t.unreadable >= _GIVE_UP:   # not footfall traffic: stop peeking, never cache
                    t.latched = False
                    log.warning("topic %s: %d unreadable headers, treated as a stream", t.name, _GIVE_UP)
            return
        if t.latched is None:
            t.latched, t.type = header.latched, header.type
            log.debug("topic %s: %s, %s", t.name, t.type, "latched" if t.latched else "stream")
        if not t.latched or not header.latched:
            return
        if header.agent not in t.cache:
            if self._cache_entries >= self.max_cache_entries:
                self.cache_full += 1
                return
            self._cache_entries += 1
        t.cache[header.agent] = payload

    # ------------------------------------------------------------------ subscriptions

    def _on_subscribe(self, prefix: bytes) -> None:
        self._replay(prefix)
        if prefix and _STATS_FRAME.startswith(prefix):
            self._send_stats()

    def _replay(self, prefix: bytes) -> None:
        """Send every cached message whose topic frame the new subscription matches."""
        for frame, t in self._topics.items():
            if t.cache and frame.startswith(prefix):
                replay_frame = frame[:-1] + REPLAY_SUFFIX
                for payload in list(t.cache.values()):
                    self._sockets.inject(replay_frame, payload)

    # ------------------------------------------------------------------ stats

    def _update_rates(self, period_s: float) -> None:
        for t in self._topics.values():
            t.rate_hz = (t.messages - t.last_count) / period_s if period_s > 0 else 0.0
            t.last_count = t.messages

    def stats(self) -> BrokerStatsMsg:
        """The counters as a message (also what ``broker/stats`` carries)."""
        ts = sorted(self._topics.values(), key=lambda t: t.name)
        return BrokerStatsMsg(
            topics=tuple(t.name for t in ts), types=tuple(t.type for t in ts),
            messages=np.array([t.messages for t in ts], dtype="<u8"),
            bytes=np.array([t.bytes for t in ts], dtype="<u8"),
            rate_hz=np.array([t.rate_hz for t in ts], dtype="<f8"),
            latched=np.array([1 if t.latched else 0 for t in ts], dtype="|u1"),
            cached=np.array([len(t.cache) for t in ts], dtype="<u4"),
            malformed=self.malformed, uptime_s=time.monotonic() - self._started,
            capture_dropped=self.capture_dropped,
        )

    def _send_stats(self) -> None:
        header = Header(seq=self._stats_seq, stamp_ns=time.time_ns(), wall_ns=time.time_ns(),
                        frame_id="", agent="")
        self._stats_seq += 1
        self._sockets.inject(_STATS_FRAME, encode(self.stats(), header=header))


def serve(*, pub_bind: str, sub_bind: str, on_ready: Callable[[Broker], None] | None = None,
          stop_event: threading.Event | None = None, stats_period_s: float = 1.0) -> int:
    """Run a broker in this thread until ``stop_event`` (or the broker's own stop) is set."""
    broker = Broker(pub_bind=pub_bind, sub_bind=sub_bind, stats_period_s=stats_period_s)
    if stop_event is not None:
        broker._stop = stop_event
    log.info("broker: publishers connect to %s, subscribers to %s", broker.pub_addr, broker.sub_addr)
    if on_ready is not None:
        on_ready(broker)
    broker.run()
    return 0
