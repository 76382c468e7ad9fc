"""An in-memory bus with the same API as ``footfall.bus.client.Bus``, and a harness that runs a
node's handlers and timers through the real runner without sockets (a dora ``MockNode``).

    h = NodeHarness(Doubler, params={"factor": 3})
    h.start()
    h.feed("test/in", ClockMsg(stamp_ns=2), agent="a1")
    assert h.published("test/out")[0].stamp_ns == 6
    h.advance(0.5)                                   # fires timers due within 0.5 s

Messages fed in are encoded and decoded by the real codec, so handlers only ever see validated
messages, exactly as on the wire; ``feed_raw`` injects arbitrary payload bytes.
"""

from __future__ import annotations

import collections
import time
from typing import Any, Callable, Mapping

from footfall.bus.client import Received, ReplayFilter
from footfall.bus.codec import DEFAULT_LIMITS, Limits, decode, encode
from footfall.bus.runtime import Runner
from footfall.bus.transport import RawMessage
from footfall.msg import DiagnosticMsg, Header, HeartbeatMsg, check_topic


class FakeBus:
    """Loops published messages back to its own subscriptions (like a broker with one client)
    and records everything sent in ``sent``."""

    def __init__(self, *, limits: Limits = DEFAULT_LIMITS, loopback: bool = True,
                 wall_ns: Callable[[], int] = time.time_ns) -> None:
        self.limits = limits
        self.loopback = loopback
        self.sent: list[RawMessage] = []
        self._inbox: collections.deque[RawMessage] = collections.deque()
        self._topics: set[str] = set()
        self._all = False
        self._types: dict[str, type] = {}
        self._filter = ReplayFilter()
        self._wall = wall_ns
        self.closed = False

    def subscribe(self, topic: str, msg_type: type | None = None) -> None:
        self._topics.add(check_topic(topic))
        if msg_type is not None:
            self._types[topic] = msg_type

    def unsubscribe(self, topic: str) -> None:
        self._topics.discard(topic)

    def subscribe_all(self) -> None:
        self._all = True

    def wait_ready(self, timeout_s: float = 10.0, *, cancel: Callable[[], bool] | None = None) -> float:
        return 0.0

    def publish(self, topic: str, msg: Any, *, header: Header | None = None) -> bytes:
        payload = encode(msg, header=header)
        self.publish_raw(topic, payload)
        return payload

    def publish_raw(self, topic: str, payload: bytes) -> None:
        raw = RawMessage(topic, bytes(payload), self._wall())
        self.sent.append(raw)
        if self.loopback:
            self.inject(raw)

    def inject(self, raw: RawMessage) -> None:
        """Deliver ``raw`` to this bus's subscribers (as if it came from the broker)."""
        if self._all or raw.topic in self._topics:
            self._inbox.append(raw)

    def wait(self, timeout_s: float) -> bool:
        return bool(self._inbox)

    def recv_raw(self, timeout_s: float = 0.0) -> RawMessage | None:
        while self._inbox:
            raw = self._inbox.popleft()
            if self._filter.accept(raw):
                return raw
        return None

    def recv_nowait(self) -> RawMessage | None:
        return self.recv_raw(0.0)

    def decode(self, raw: RawMessage, expected: type | None = None) -> Any:
        return decode(raw.payload, expected if expected is not None else self._types.get(raw.topic),
                      topic=raw.topic, limits=self.limits)

    def recv(self, timeout_s: float = 0.0, expected: type | None = None) -> Received | None:
        raw = self.recv_raw(timeout_s)
        return None if raw is None else Received(raw.topic, self.decode(raw, expected), raw)

    def close(self) -> None:
        self.closed = True


class FakeClock:
    """Monotonic and wall time that only move when told to."""

    def __init__(self, start_ns: int = 1_000_000_000) -> None:
        self.mono_ns = start_ns
        self.wall_ns = 1_700_000_000_000_000_000 + start_ns

    def monotonic(self) -> int:
        return self.mono_ns

    def wall(self) -> int:
        return self.wall_ns

    def advance(self, seconds: float) -> None:
        step = round(seconds * 1e9)
        self.mono_ns += step
        self.wall_ns += step


class NodeHarness:
    """Runs one node over a FakeBus with a FakeClock; the real Runner does the work."""

    def __init__(self, node_cls: type, *, params: Mapping[str, Any] | None = None, name: str = "test",
                 namespace: str = "", remaps: Mapping[str, str] | None = None,
                 strict: bool = True) -> None:
        self.clock = FakeClock()
        self.bus = FakeBus(loopback=False, wall_ns=self.clock.wall)
        self.runner = Runner(node_cls, bus=self.bus, name=name, params=params, namespace=namespace,
                             remaps=remaps, strict=strict, monotonic_ns=self.clock.monotonic,
                             wall_ns=self.clock.wall)
        self.node = self.runner.node

    def start(self) -> "NodeHarness":
        self.runner.start()
        return self

    def feed(self, topic: str, msg: Any, *, agent: str = "", stamp_ns: int | None = None,
             latched: bool = False, seq: int = 0, frame_id: str = "") -> None:
        """Encode ``msg`` as a publisher would and dispatch it (``topic`` = wire name)."""
        header = Header(seq=seq, stamp_ns=self.clock.wall_ns if stamp_ns is None else stamp_ns,
                        wall_ns=self.clock.wall_ns, agent=agent, frame_id=frame_id, latched=latched)
        self.feed_raw(topic, encode(msg, header=header))

    def feed_raw(self, topic: str, payload: bytes) -> None:
        self.bus.inject(RawMessage(topic, payload, self.clock.wall_ns))
        self.runner.spin_once(0.0)

    def advance(self, seconds: float, *, step_s: float | None = None) -> None:
        """Move time forward, firing timers as they fall due (in steps of the shortest period)."""
        periods = [t.period_ns for t in self.runner.timers if t.period_ns > 0]
        left = round(seconds * 1e9)
        step = round(step_s * 1e9) if step_s else (min(periods) if periods else left)
        while left > 0:
            dt = min(step, left) if step > 0 else left
            self.clock.advance(dt / 1e9)
            left -= dt
            self.runner.spin_once(0.0)

    def published(self, topic: str) -> list[Any]:
        """Decoded messages the node sent on ``topic`` (wire name), in order."""
        return [decode(r.payload, topic=r.topic) for r in self.bus.sent if r.topic == topic]

    def diagnostics(self) -> list[DiagnosticMsg]:
        return self.published("diagnostics")

    def heartbeats(self) -> list[HeartbeatMsg]:
        return self.published("heartbeat")

    def stop(self) -> None:
        self.runner.shutdown()
