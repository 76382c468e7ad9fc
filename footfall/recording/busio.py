"""The recorder's and the replay's side of the bus: raw frames in, raw frames out.

Everything goes through ``footfall.bus.Bus`` (raw access: ``subscribe_all``, ``recv_raw``,
``publish_raw``, ``wait_ready``); this file only adds what recording needs on top:

- readiness without sleeps: ``Bus.wait_ready`` probes through the broker until the probe comes
  back, which proves our subscriptions are live and our publishing path is open.
- back-pressure for ``--fast``: the broker forwards without blocking (a full queue drops), so
  the replay subscribes to what it publishes and keeps at most ``window`` messages in flight
  (sent, not yet seen coming back through the broker).  The broker's queues never fill, and at
  the end the replay knows everything it sent has gone through before it closes (its sockets
  linger 0, which would discard anything still queued).
"""

from __future__ import annotations

import collections
import itertools
import logging
import os
import time

from footfall.bus import codec, transport
from footfall.bus.client import Bus
from footfall.errors import ConfigError, LaunchError
from footfall.msg import ClockMsg, Header, InvalidMessage

_log = logging.getLogger(__name__)

DEFAULT_PUBLISH_ADDRESS = transport.DEFAULT_PUB_ADDR
DEFAULT_SUBSCRIBE_ADDRESS = transport.DEFAULT_SUB_ADDR
STATS_TOPIC = "broker/stats"
# Topics the recorder leaves out of --all: the broker's own counters describe this bus, not the
# run, and replaying them would confuse `footfall topic list`.
NOT_RECORDED_BY_ALL = frozenset({STATS_TOPIC})
FAST_WINDOW = 2_000
SCHEDULED_WINDOW = transport.DEFAULT_HWM // 2
READY_ENV = "FOOTFALL_READY_FD"


def _connect(pub_addr: str, sub_addr: str, *, dedupe_replays: bool) -> Bus:
    try:
        return Bus(pub_addr=pub_addr, sub_addr=sub_addr, dedupe_replays=dedupe_replays)
    except ValueError as exc:
        raise LaunchError(str(exc)) from None


def _subscribe(bus: Bus, topic: str) -> None:
    try:
        bus.subscribe(topic)
    except ValueError as exc:
        raise ConfigError(f"topic {topic!r}: {exc}") from None


def add_broker_arguments(parser) -> None:
    """``--broker-pub`` / ``--broker-sub``, as ``footfall topic`` has them (``--pub-addr`` /
    ``--sub-addr`` are accepted too: the launcher's replay entries use them)."""
    parser.add_argument("--broker-pub", "--pub-addr", dest="broker_pub", metavar="ADDR",
                        help="broker publisher address (default: FOOTFALL_BROKER, else "
                             f"{DEFAULT_PUBLISH_ADDRESS})")
    parser.add_argument("--broker-sub", "--sub-addr", dest="broker_sub", metavar="ADDR",
                        help="broker subscriber address (default: FOOTFALL_BROKER, else "
                             f"{DEFAULT_SUBSCRIBE_ADDRESS})")


def broker_addresses(args) -> tuple[str, str]:
    """(publisher, subscriber) addresses: the options, else FOOTFALL_BROKER, else loopback."""
    from footfall.cli.broker import broker_addresses as resolve

    return resolve(args.broker_pub, args.broker_sub)


def signal_ready() -> None:
    """Write ``ready\\n`` to the fd named by FOOTFALL_READY_FD (as nodes do), if set."""
    fd_text = os.environ.get(READY_ENV, "")
    if not fd_text:
        return
    try:
        fd = int(fd_text)
        os.write(fd, b"ready\n")
        os.close(fd)
    except (ValueError, OSError) as exc:
        _log.warning("cannot signal readiness on %s=%r: %s", READY_ENV, fd_text, exc)


def peek_header(payload: bytes) -> tuple[int, int, str, str] | None:
    """``(seq, stamp_ns, agent, type)`` of a payload's header, or None when it has none."""
    try:
        header = codec.peek_header(payload)
    except InvalidMessage:
        return None
    return header.seq, header.stamp_ns, header.agent, header.type


class RawSubscriber:
    """Receives topics (or every topic) as raw frames: exact payload bytes and receive time.

    Broker cache replays of latched topics are kept (a late recorder still gets the terrain)
    unless byte-identical to what it already holds.
    """

    def __init__(self, topics: list[str] | None, *, pub_addr: str = DEFAULT_PUBLISH_ADDRESS,
                 sub_addr: str = DEFAULT_SUBSCRIBE_ADDRESS) -> None:
        self.topics = None if topics is None else frozenset(topics)
        self._bus = _connect(pub_addr, sub_addr, dedupe_replays=True)
        try:
            if topics is None:
                self._bus.subscribe_all()
            else:
                for topic in topics:
                    _subscribe(self._bus, topic)
        except ConfigError:
            self._bus.close()
            raise

    def wait_connected(self, *, timeout_s: float) -> None:
        """Block until our subscriptions are live at the broker (``LaunchError`` if none)."""
        self._bus.wait_ready(timeout_s)

    def settle(self, timeout_s: float = 2.0) -> None:
        """Return once everything the broker forwarded before now has reached us (a probe
        round trip: the broker forwards in order), so a stop loses nothing in flight."""
        try:
            self._bus.wait_ready(timeout_s)
        except LaunchError:
            _log.warning("recorder: the broker did not answer the final probe; messages still "
                         "in flight may be missing")

    def _wanted(self, raw: transport.RawMessage) -> bool:
        if self.topics is None:
            return raw.topic not in NOT_RECORDED_BY_ALL
        return raw.topic in self.topics

    def recv_batch(self, timeout_s: float, max_batch: int = 4096) -> list[tuple[str, bytes, int]]:
        """Everything waiting (up to ``max_batch``), or what arrives within ``timeout_s``."""
        bus = self._bus
        raw = bus.recv_raw(timeout_s)
        out: list[tuple[str, bytes, int]] = []
        while raw is not None:
            if self._wanted(raw):
                out.append((raw.topic, raw.payload, raw.receive_wall_ns))
                if len(out) >= max_batch:
                    break
            raw = bus.recv_raw(0.0)
        return out

    def close(self) -> None:
        self._bus.close()


class RawPublisher:
    """Publishes exact payload bytes; watches its own messages come back through the broker."""

    def __init__(self, topics: list[str], *, pub_addr: str = DEFAULT_PUBLISH_ADDRESS,
                 sub_addr: str = DEFAULT_SUBSCRIBE_ADDRESS, window: int = SCHEDULED_WINDOW) -> None:
        self._bus = _connect(pub_addr, sub_addr, dedupe_replays=False)
        self._topics = set(topics)
        try:
            for topic in sorted(self._topics):
                _subscribe(self._bus, topic)
        except ConfigError:
            self._bus.close()
            raise
        self.window = window
        self._inflight: collections.deque[tuple[str, bytes]] = collections.deque()
        self.sent = 0
        self.echoed = 0
        self.unconfirmed = 0

    def wait_connected(self, *, timeout_s: float) -> None:
        """Block until the broker passes our messages on and our subscriptions are live."""
        self._bus.wait_ready(timeout_s)

    def _take_echoes(self, timeout_s: float) -> bool:
        """Consume echoes of our in-flight messages; False when nothing came within timeout."""
        bus = self._bus
        raw = bus.recv_raw(timeout_s)
        if raw is None:
            return False
        while raw is not None:
            if self._inflight and not raw.replay:
                # Other publishers may use the same topics: only our own messages count, in
                # order.  Normally the echo is the oldest in flight; a gap means a loss.
                key = (raw.topic, raw.payload)
                for k, candidate in enumerate(itertools.islice(self._inflight, 256)):
                    if candidate == key:
                        for _ in range(k + 1):
                            self._inflight.popleft()
                        self.unconfirmed += k
                        self.echoed += 1
                        break
            raw = bus.recv_raw(0.0)
        return True

    def publish(self, topic: str, payload: bytes) -> None:
        """Send; when ``window`` messages are in flight, wait for the broker to pass some on."""
        if topic not in self._topics:
            raise ConfigError(f"replay: topic {topic!r} was not announced to the publisher")
        while len(self._inflight) >= self.window:
            if not self._take_echoes(2.0):
                _log.warning("replay: %s messages sent were not seen back through the broker "
                             "within 2 s; continuing", len(self._inflight))
                self.unconfirmed += len(self._inflight)
                self._inflight.clear()
        self._bus.publish_raw(topic, payload)
        self._inflight.append((topic, payload))
        self.sent += 1
        if len(self._inflight) > 256:
            self._take_echoes(0.0)

    def drain(self, *, timeout_s: float) -> bool:
        """Wait until everything sent has gone through the broker (True) or ``timeout_s``."""
        deadline = time.monotonic() + timeout_s
        while self._inflight:
            left = deadline - time.monotonic()
            if left <= 0:
                self.unconfirmed += len(self._inflight)
                self._inflight.clear()
                return False
            self._take_echoes(min(left, 0.5))
        return True

    def close(self) -> None:
        self._bus.close()


class ClockPublisher:
    """Publishes ``clock`` (sim time); a reset (time going back) is marked ``frame_id='reset'``."""

    def __init__(self, publisher: RawPublisher, *, topic: str = "clock") -> None:
        self._publisher = publisher
        self._topic = topic
        self._seq = 0

    def publish(self, sim_ns: int, reset: bool) -> None:
        header = Header(type="Clock", seq=self._seq, stamp_ns=sim_ns, wall_ns=time.time_ns(),
                        frame_id="reset" if reset else "")
        self._publisher.publish(self._topic, codec.encode(ClockMsg(header=header, stamp_ns=sim_ns)))
        self._seq += 1
