"""The one module that talks to ZeroMQ: node sockets (PUB/SUB) and broker sockets (XSUB/XPUB).

Wire frames are ``[topic_frame, payload]``.  ZeroMQ filters subscriptions by *prefix*, so the
topic frame is the topic name followed by a NUL byte: subscribing to ``b"planner/footsteps\\0"``
cannot match ``planner/footsteps_debug`` (names never contain NUL).  The broker re-sends cached
latched messages with the frame ``topic\\0L`` (still matched by the subscription ``topic\\0``) so a
receiver can tell a cache replay from a live message.  Subscribing to ``b""`` receives all.

One ``zmq.Context`` per process (``zmq.Context.instance()``); every socket has linger 0 and
large high-water marks so that bursts (10,000 frames in a row, a recorder at 20 kHz) are queued
rather than dropped.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass
from typing import Iterable

import zmq

log = logging.getLogger(__name__)

TERMINATOR = b"\x00"
REPLAY_SUFFIX = b"\x00L"
DEFAULT_HWM = 100_000
DEFAULT_PUB_ADDR = "tcp://127.0.0.1:7600"   # publishers connect here (broker XSUB binds)
DEFAULT_SUB_ADDR = "tcp://127.0.0.1:7601"   # subscribers connect here (broker XPUB binds)

Again = zmq.Again
ZMQError = zmq.ZMQError

# Plain ints: pyzmq's send_multipart/recv_multipart and enum flag arithmetic cost more than the
# socket calls themselves (bench/bus.py); the hot paths below call send/recv directly.
_NOBLOCK = int(zmq.NOBLOCK)
_SNDMORE = int(zmq.SNDMORE)
_RCVMORE = zmq.RCVMORE
_EVENTS = zmq.EVENTS
_POLLIN = int(zmq.POLLIN)
_COPY_LIMIT = 65536       # zero-copy sends above this size


def topic_frame(topic: str) -> bytes:
    return topic.encode("ascii") + TERMINATOR


def split_topic_frame(frame: bytes) -> tuple[str, bool] | None:
    """``(topic, replay)`` of a topic frame, or None when it is not a footfall frame."""
    if frame.endswith(TERMINATOR):
        body, replay = frame[:-1], False
    elif frame.endswith(REPLAY_SUFFIX):
        body, replay = frame[:-2], True
    else:
        return None
    if not body or TERMINATOR in body:
        return None
    try:
        return body.decode("ascii"), replay
    except UnicodeDecodeError:
        return None


def context() -> zmq.Context:
    """The process's one ZeroMQ context."""
    return zmq.Context.instance()


def _socket(kind: int, *, hwm: int) -> zmq.Socket:
    sock = context().socket(kind)
    sock.setsockopt(zmq.LINGER, 0)
    sock.setsockopt(zmq.SNDHWM, hwm)
    sock.setsockopt(zmq.RCVHWM, hwm)
    return sock


@dataclass(frozen=True, slots=True)
class RawMessage:
    """A message as it came off the wire: ``topic`` (no terminator), the exact payload bytes, the
    wall-clock receive time (ns since the epoch), and whether it was a broker cache replay."""

    topic: str
    payload: bytes
    receive_wall_ns: int
    replay: bool = False


class NodeSockets:
    """A node's two sockets: PUB connected to the broker's XSUB, SUB connected to its XPUB."""

    def __init__(self, *, pub_addr: str = DEFAULT_PUB_ADDR, sub_addr: str = DEFAULT_SUB_ADDR,
                 hwm: int = DEFAULT_HWM) -> None:
        self.pub_addr, self.sub_addr = pub_addr, sub_addr
        self._pub = _socket(zmq.PUB, hwm=hwm)
        self._sub = _socket(zmq.SUB, hwm=hwm)
        try:
            self._pub.connect(pub_addr)
            self._sub.connect(sub_addr)
        except zmq.ZMQError as exc:
            self.close()
            raise ValueError(f"cannot connect to broker {pub_addr} / {sub_addr}: {exc}") from None
        self._poller = zmq.Poller()
        self._poller.register(self._sub, zmq.POLLIN)
        self._frames: dict[str, bytes] = {}
        self.closed = False

    def subscribe(self, topic: str) -> None:
        """Receive exactly ``topic`` (live and cache replays)."""
        self._sub.setsockopt(zmq.SUBSCRIBE, topic_frame(topic))

    def unsubscribe(self, topic: str) -> None:
        self._sub.setsockopt(zmq.UNSUBSCRIBE, topic_frame(topic))

    def subscribe_all(self) -> None:
        self._sub.setsockopt(zmq.SUBSCRIBE, b"")

    def send(self, topic: str, payload: bytes) -> None:
        """Publish ``payload`` unchanged on ``topic`` (never blocks; queued up to the HWM)."""
        frame = self._frames.get(topic)
        if frame is None:
            frame = self._frames[topic] = topic_frame(topic)
        self.send_frames(frame, payload)

    def send_frames(self, frame: bytes, payload: bytes) -> None:
        """Publish with a pre-built topic frame (raw tools, fuzz tests)."""
        pub = self._pub
        pub.send(frame, _SNDMORE)
        pub.send(payload, 0, copy=len(payload) < _COPY_LIMIT)

    def wait(self, timeout_s: float) -> bool:
        """True when a message can be received within ``timeout_s``."""
        return bool(self._poller.poll(max(0, int(timeout_s * 1000.0 + 0.999))))

    def recv_frames(self) -> list[bytes] | None:
        """One multipart message without waiting, or None."""
        # EVENTS is cheaper than a failed NOBLOCK recv (an exception) when nothing is queued.
        if not self._sub.getsockopt(_EVENTS) & _POLLIN:
            return None
        return _recv_parts(self._sub)

    def recv_raw(self, timeout_s: float) -> RawMessage | None:
        """The next footfall message within ``timeout_s`` (foreign frames are skipped)."""
        deadline = time.monotonic() + timeout_s
        while True:
            frames = self.recv_frames()
            if frames is None:
                left = deadline - time.monotonic()
                if left <= 0 or not self.wait(left):
                    return None
                continue
            raw = to_raw(frames)
            if raw is not None:
                return raw

    def close(self) -> None:
        for sock in (getattr(self, "_pub", None), getattr(self, "_sub", None)):
            if sock is not None and not sock.closed:
                sock.close(linger=0)
        self.closed = True


def _recv_parts(sock: zmq.Socket) -> list[bytes] | None:
    """All parts of one message without waiting (parts of a message arrive together)."""
    try:
        parts = [sock.recv(_NOBLOCK)]
    except zmq.Again:
        return None
    while sock.getsockopt(_RCVMORE):
        parts.append(sock.recv(0))
    return parts


def to_raw(frames: list[bytes]) -> RawMessage | None:
    if len(frames) != 2:
        return None
    split = split_topic_frame(frames[0])
    if split is None:
        return None
    return RawMessage(split[0], frames[1], time.time_ns(), split[1])


class BrokerSockets:
    """The broker's XSUB (publishers connect) and XPUB (subscribers connect), bound.

    The XSUB subscribes to everything at once, so every publisher sends everything to the
    broker: the broker can cache latched topics before anyone asks, count every topic, and no
    subscription ever has to travel upstream (no slow-joiner race at the publishers).
    """

    def __init__(self, *, pub_bind: str, sub_bind: str, hwm: int = DEFAULT_HWM) -> None:
        self._xsub = _socket(zmq.XSUB, hwm=hwm)
        self._xpub = _socket(zmq.XPUB, hwm=hwm)
        self._xpub.setsockopt(zmq.XPUB_VERBOSE, 1)   # every subscription notice, not only the first
        try:
            self._xsub.bind(pub_bind)
            self._xpub.bind(sub_bind)
        except zmq.ZMQError as exc:
            self.close()
            raise ValueError(f"cannot bind {pub_bind} / {sub_bind}: {exc}") from None
        self.pub_addr = self._xsub.getsockopt_string(zmq.LAST_ENDPOINT)
        self.sub_addr = self._xpub.getsockopt_string(zmq.LAST_ENDPOINT)
        self._xsub.send(b"\x01")
        self._poller = zmq.Poller()
        self._poller.register(self._xsub, zmq.POLLIN)
        self._poller.register(self._xpub, zmq.POLLIN)

    def poll(self, timeout_s: float) -> tuple[bool, bool]:
        """(traffic waiting, subscription notices waiting) within ``timeout_s``."""
        events = dict(self._poller.poll(max(0, int(timeout_s * 1000.0 + 0.999))))
        return self._xsub in events, self._xpub in events

    def recv_traffic(self) -> list[bytes] | None:
        return _recv_parts(self._xsub)

    def recv_notice(self) -> bytes | None:
        try:
            return self._xpub.recv(zmq.NOBLOCK)
        except zmq.Again:
            return None

    def forward(self, frames: Iterable[bytes]) -> None:
        """Send a message on to the subscribers (XPUB drops at the HWM, it never blocks)."""
        frames = list(frames)
        xpub = self._xpub
        for f in frames[:-1]:
            xpub.send(f, _SNDMORE)
        last = frames[-1]
        xpub.send(last, 0, copy=len(last) < _COPY_LIMIT)

    def forward_pair(self, frame: bytes, payload: bytes) -> None:
        """``forward`` for the usual two frames, without building a list."""
        xpub = self._xpub
        xpub.send(frame, _SNDMORE)
        xpub.send(payload, 0, copy=len(payload) < _COPY_LIMIT)

    def close(self) -> None:
        for sock in (getattr(self, "_xsub", None), getattr(self, "_xpub", None)):
            if sock is not None and not sock.closed:
                sock.close(linger=0)



def parse_broker_spec(text: str) -> tuple[str, str]:
    """``FOOTFALL_BROKER`` / ``--broker`` value -> (publisher address, subscriber address).

    Either ``PUB,SUB`` (two endpoints) or one ``tcp://HOST`` / ``tcp://HOST:PORT``: the
    publisher side at PORT (default 7600), the subscriber side at PORT + 1.
    """
    text = text.strip()
    if "," in text:
        pub, _, sub = text.partition(",")
        pub, sub = pub.strip(), sub.strip()
        if not pub or not sub:
            raise ValueError(f"broker address {text!r}: expected PUB_ADDR,SUB_ADDR")
        return pub, sub
    if not text.startswith("tcp://"):
        raise ValueError(f"broker address {text!r}: expected tcp://HOST[:PORT] or PUB_ADDR,SUB_ADDR")
    host = text[len("tcp://"):]
    port = 7600
    if host.rsplit(":", 1)[-1].isdigit() and ":" in host:
        host, _, p = host.rpartition(":")
        port = int(p)
    if not host or not 0 < port < 65535:
        raise ValueError(f"broker address {text!r}: bad host or port")
    return f"tcp://{host}:{port}", f"tcp://{host}:{port + 1}"
