"""``Bus``: one process's connection to the broker, typed or raw (the public bus API).

    bus = Bus(pub_addr="tcp://127.0.0.1:7600", sub_addr="tcp://127.0.0.1:7601")
    bus.subscribe("planner/footsteps")
    bus.wait_ready()                       # subscriptions provably at the broker; no sleep
    bus.publish("nav/path", PathRequestMsg(waypoints_xy=xy), header=Header(agent="a1"))
    got = bus.recv(timeout_s=1.0)          # Received(topic, msg, raw) or None
    raw = bus.recv_raw(timeout_s=1.0)      # RawMessage(topic, payload, receive_wall_ns, replay)

Raw access (recorder, replayer): ``subscribe_all()``, ``recv_raw`` and ``publish_raw`` move the
exact payload bytes; ``footfall.bus.codec.peek_header`` reads a payload's stamp cheaply.
"""

from __future__ import annotations

import collections
import logging
import os
import time
from dataclasses import dataclass
from typing import Any, Callable, Mapping

from footfall.bus.codec import DEFAULT_LIMITS, Limits, decode, encode, peek_header
from footfall.bus.transport import DEFAULT_PUB_ADDR, DEFAULT_SUB_ADDR, NodeSockets, RawMessage
from footfall.errors import LaunchError, MessageError
from footfall.msg import Header, check_topic

log = logging.getLogger(__name__)

PROBE_PREFIX = "_probe/"
PROBE_INTERVAL_S = 0.02


@dataclass(frozen=True, slots=True)
class Received:
    """A decoded message: the topic it came on, the typed message, and the raw frames."""

    topic: str
    msg: Any
    raw: RawMessage


class ReplayFilter:
    """Accepts a broker cache replay only when this receiver holds nothing yet for that
    (topic, agent): replays exist for late joiners, and a replay may arrive after a newer live
    message (the broker answers subscriptions asynchronously) or be a copy meant for another
    subscriber.  Live messages always pass.  Costs one dict lookup per message on a stream topic;
    headers are peeked only on latched topics and replays."""

    def __init__(self) -> None:
        self._latched: dict[str, bool] = {}
        self._held: set[tuple[str, str]] = set()

    def accept(self, raw: RawMessage) -> bool:
        flag = self._latched.get(raw.topic)
        if flag is False and not raw.replay:
            return True
        try:
            header = peek_header(raw.payload)
        except MessageError:
            return True          # the decoder will count and report it
        if flag is None and not raw.replay:
            self._latched[raw.topic] = header.latched
        if not header.latched:
            return True
        key = (raw.topic, header.agent)
        if raw.replay and key in self._held:
            return False
        self._held.add(key)
        return True


class Bus:
    """PUB + SUB to the broker, with the codec and the replay filter plugged in at one place."""

    def __init__(self, *, pub_addr: str = DEFAULT_PUB_ADDR, sub_addr: str = DEFAULT_SUB_ADDR,
                 limits: Limits = DEFAULT_LIMITS, dedupe_replays: bool = True) -> None:
        self.pub_addr, self.sub_addr = pub_addr, sub_addr
        self.limits = limits
        self._sockets = NodeSockets(pub_addr=pub_addr, sub_addr=sub_addr)
        self._filter = ReplayFilter() if dedupe_replays else None
        self._pending: collections.deque[RawMessage] = collections.deque()
        self._types: dict[str, type] = {}

    # -------------------------------------------------------------- subscriptions

    def subscribe(self, topic: str, msg_type: type | None = None) -> None:
        """Receive exactly ``topic``; ``msg_type`` is what ``recv`` will decode it as."""
        self._sockets.subscribe(check_topic(topic))
        if msg_type is not None:
            self._types[topic] = msg_type

    def unsubscribe(self, topic: str) -> None:
        self._sockets.unsubscribe(topic)
        self._types.pop(topic, None)

    def subscribe_all(self) -> None:
        """Receive every topic (recorders, ``footfall topic``)."""
        self._sockets.subscribe_all()

    def wait_ready(self, timeout_s: float = 10.0, *,
                   cancel: Callable[[], bool] | None = None) -> float:
        """Block until the subscriptions made so far have reached the broker; return the seconds
        it took.  A private probe topic is subscribed *after* them (subscriptions travel in
        order) and probed until one probe comes back through the broker; whatever else arrives
        meanwhile is kept for ``recv``.  Raises ``LaunchError`` after ``timeout_s``; returns
        early (not ready) when ``cancel()`` becomes true."""
        start = time.monotonic()
        topic = f"{PROBE_PREFIX}{os.getpid()}-{os.urandom(6).hex()}"
        token = os.urandom(8)
        self._sockets.subscribe(topic)
        try:
            while True:
                self._sockets.send(topic, token)
                probe_deadline = time.monotonic() + PROBE_INTERVAL_S
                while True:
                    left = probe_deadline - time.monotonic()
                    raw = self._sockets.recv_raw(max(0.0, left))
                    if raw is None:
                        break
                    if raw.topic == topic:
                        if raw.payload == token:
                            return time.monotonic() - start
                        continue
                    self._pending.append(raw)
                if cancel is not None and cancel():
                    return time.monotonic() - start
                if time.monotonic() - start > timeout_s:
                    raise LaunchError(f"no broker answered at {self.pub_addr} / {self.sub_addr} "
                                      f"within {timeout_s:g} s")
        finally:
            self._sockets.unsubscribe(topic)

    # -------------------------------------------------------------- sending

    def publish(self, topic: str, msg: Any, *, header: Header | None = None) -> bytes:
        """Encode and send ``msg``; returns the payload bytes sent."""
        payload = encode(msg, header=header)
        self._sockets.send(topic, payload)
        return payload

    def publish_raw(self, topic: str, payload: bytes) -> None:
        """Send payload bytes unchanged (replayer)."""
        self._sockets.send(topic, payload)

    def publish_frames(self, topic_frame: bytes, payload: bytes) -> None:
        """Send arbitrary frames (tests of malformed traffic)."""
        self._sockets.send_frames(topic_frame, payload)

    # -------------------------------------------------------------- receiving

    def recv_raw(self, timeout_s: float) -> RawMessage | None:
        """The next message's exact bytes within ``timeout_s``, or None."""
        if not self._pending:                  # the common case first: a live stream message
            raw = self._sockets.recv_nowait()
            if raw is not None and not raw.topic.startswith(PROBE_PREFIX) and (
                    self._filter is None or self._filter.accept(raw)):
                return raw
            if raw is None and timeout_s <= 0:
                return None
        deadline = time.monotonic() + timeout_s
        while True:
            if self._pending:
                raw = self._pending.popleft()
            else:
                raw = self._sockets.recv_raw(max(0.0, deadline - time.monotonic()))
                if raw is None:
                    return None
            if raw.topic.startswith(PROBE_PREFIX):
                continue
            if self._filter is None or self._filter.accept(raw):
                return raw
            if time.monotonic() > deadline and not self._pending:
                return None

    def recv_nowait(self) -> RawMessage | None:
        """Like ``recv_raw`` but never waits (for draining in a loop)."""
        return self.recv_raw(0.0)

    def wait(self, timeout_s: float) -> bool:
        """True when a message is (probably) ready within ``timeout_s``."""
        return bool(self._pending) or self._sockets.wait(timeout_s)

    def decode(self, raw: RawMessage, expected: type | None = None) -> Any:
        """Decode a raw message (raises ``InvalidMessage``)."""
        return decode(raw.payload, expected if expected is not None else self._types.get(raw.topic),
                      topic=raw.topic, limits=self.limits)

    def recv(self, timeout_s: float, expected: type | None = None) -> Received | None:
        """The next decoded message within ``timeout_s``, or None; raises ``InvalidMessage``."""
        raw = self.recv_raw(timeout_s)
        if raw is None:
            return None
        return Received(raw.topic, self.decode(raw, expected), raw)

    # -------------------------------------------------------------- lifetime

    def close(self) -> None:
        self._sockets.close()

    @property
    def closed(self) -> bool:
        return self._sockets.closed

    def __enter__(self) -> "Bus":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def topic_types(mapping: Mapping[str, type]) -> dict[str, type]:
    """Checked copy of a ``{topic: message class}`` mapping."""
    out = {}
    for topic, cls in mapping.items():
        check_topic(topic)
        if not hasattr(cls, "WIRE_NAME"):
            raise TypeError(f"{topic}: {cls!r} is not a footfall message type")
        out[topic] = cls
    return out
