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
import os
import sys
import threading
import time
from typing import NamedTuple

import zmq

log = logging.getLogger(__name__)

TERMINATOR = b"\x00"
REPLAY_SUFFIX = b"\x00L"
DEFAULT_HWM = 100_000
CAPTURE_HWM = DEFAULT_HWM  # broker: captured messages queued for the cache/counters before drops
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
_UNSEEN = object()
_time_ns = time.time_ns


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


class RawMessage(NamedTuple):
    """A message as it came off the wire: ``topic`` (no terminator), the exact payload bytes, the
    wall-clock receive time (ns since the epoch), and whether it was a broker cache replay.
    (A NamedTuple: built for every message received, it must be cheap.)"""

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
        self._splits: dict[bytes, tuple[str, bool] | None] = {}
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

    def recv_nowait(self) -> RawMessage | None:
        """The next footfall message already queued, or None; foreign frames are skipped.

        The hot path of every subscriber, so written flat: per message one EVENTS check (cheaper
        than the exception of a failed NOBLOCK recv when the queue is empty) and two frame
        receives whose ``more`` flags keep framing exact (a 1- or 3-part message is foreign).
        Frames rather than ``getsockopt(RCVMORE)``: pyzmq builds an enum per getsockopt call,
        which made the two checks cost more than the receives (0.5 us a message)."""
        sub = self._sub
        get, recv = sub.getsockopt, sub.recv
        while get(_EVENTS) & _POLLIN:
            try:
                first = recv(_NOBLOCK, copy=False)
            except zmq.Again:
                return None
            if not first.more:
                continue
            second = recv(0, copy=False)
            if second.more:
                while get(_RCVMORE):
                    recv(0)
                continue
            first, payload = first.bytes, second.bytes
            split = self._splits.get(first, _UNSEEN)
            if split is _UNSEEN:
                if len(self._splits) > 4096:      # bounded: a stream of random topics cannot grow it
                    self._splits.clear()
                split = self._splits[first] = split_topic_frame(first)
            if split is not None:
                return RawMessage(split[0], payload, _time_ns(), split[1])
        return None

    def recv_raw(self, timeout_s: float) -> RawMessage | None:
        """The next footfall message within ``timeout_s`` (foreign frames are skipped)."""
        raw = self.recv_nowait()
        if raw is not None or timeout_s <= 0:
            return raw
        deadline = time.monotonic() + timeout_s
        while True:
            left = deadline - time.monotonic()
            if left <= 0 or not self.wait(left):
                return None
            raw = self.recv_nowait()
            if raw is not None:
                return raw

    def to_raw(self, frames: list[bytes]) -> RawMessage | None:
        """``to_raw`` with the topic frames seen so far remembered (they repeat)."""
        if len(frames) != 2:
            return None
        split = self._splits.get(frames[0], _UNSEEN)
        if split is _UNSEEN:
            if len(self._splits) > 4096:      # bounded: a stream of random topics cannot grow it
                self._splits.clear()
            split = self._splits[frames[0]] = split_topic_frame(frames[0])
        if split is None:
            return None
        return RawMessage(split[0], frames[1], time.time_ns(), split[1])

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
    """The broker's sockets: XSUB (publishers connect) and XPUB (subscribers connect), bound,
    forwarded by ``zmq.proxy_steerable`` in a thread of its own (C speed, GIL released), with a
    copy of everything it forwards in both directions on an inproc capture socket.

    The capture is a PUB -> SUB pair bounded by ``capture_hwm`` messages: the proxy's capture
    send is blocking, so a bounded PUSH would stall forwarding whenever the Python side falls
    behind; a PUB drops instead (whole messages).  What was dropped is counted from the proxy's
    own frame counters (``STATISTICS`` on the control socket) against the frames read here.

    The broker logic reads the capture (traffic ``[topic, payload]`` and single-frame
    subscription notices) in Python, off the forwarding path, and sends cache replays and its
    stats through an inproc PUB connected to the XSUB, so they reach subscribers like any message.

    The XSUB subscribes to everything at once, so every publisher sends everything to the
    broker: latched topics are cached before anyone asks, every topic is counted, and no
    subscription ever has to travel upstream (no slow-joiner race at the publishers).
    """

    def __init__(self, *, pub_bind: str, sub_bind: str, hwm: int = DEFAULT_HWM,
                 capture_hwm: int = CAPTURE_HWM) -> None:
        if capture_hwm < 2:
            raise ValueError(f"capture_hwm must be at least 2, got {capture_hwm}")
        self._owned: list[zmq.Socket] = []
        self.captured_frames = 0      # frames read from the capture (all directions, all kinds)
        self._thread: threading.Thread | None = None
        xsub, xpub = self._make(zmq.XSUB, hwm), self._make(zmq.XPUB, hwm)
        xpub.setsockopt(zmq.XPUB_VERBOSE, 1)   # every subscription notice, not only the first
        try:
            xsub.bind(pub_bind)
            xpub.bind(sub_bind)
        except zmq.ZMQError as exc:
            self.close()
            raise ValueError(f"cannot bind {pub_bind} / {sub_bind}: {exc}") from None
        self.pub_addr = xsub.getsockopt_string(zmq.LAST_ENDPOINT)
        self.sub_addr = xpub.getsockopt_string(zmq.LAST_ENDPOINT)
        name = f"inproc://footfall-broker-{os.getpid()}-{id(self):x}"
        xsub.bind(name + "-inject")
        xsub.send(b"\x01")
        # inproc queues hold up to SNDHWM + RCVHWM messages: half the bound on each side.
        capture_out = self._make(zmq.PUB, capture_hwm // 2)
        capture_out.bind(name + "-capture")
        self._capture = self._make(zmq.SUB, capture_hwm - capture_hwm // 2)
        self._capture.setsockopt(zmq.SUBSCRIBE, b"")
        self._capture.connect(name + "-capture")
        self._control = self._make(zmq.PAIR, hwm)
        self._control.bind(name + "-control")
        control_in = self._make(zmq.PAIR, hwm)
        control_in.connect(name + "-control")
        self._inject = self._make(zmq.PUB, hwm)
        self._inject.connect(name + "-inject")
        self._proxy_sockets = (xsub, xpub, capture_out, control_in)
        self._thread = threading.Thread(target=self._run_proxy, name="footfall-broker-proxy",
                                        daemon=True)
        self._thread.start()

    def _make(self, kind: int, hwm: int) -> zmq.Socket:
        sock = _socket(kind, hwm=hwm)
        self._owned.append(sock)
        return sock

    def _run_proxy(self) -> None:
        xsub, xpub, capture, control = self._proxy_sockets
        try:
            zmq.proxy_steerable(xsub, xpub, capture, control)
        except zmq.ZMQError as exc:   # pragma: no cover - context terminated under us
            log.debug("broker proxy ended: %s", exc)
        finally:
            for sock in self._proxy_sockets:    # owned by this thread from the start
                sock.close(linger=0)

    def poll(self, timeout_s: float) -> bool:
        """True when captured traffic or notices are waiting within ``timeout_s``."""
        return bool(self._capture.poll(max(0, int(timeout_s * 1000.0 + 0.999)), zmq.POLLIN))

    def recv_captured(self) -> list[bytes] | None:
        """One captured message (all its frames) without waiting, or None."""
        parts = _recv_parts(self._capture)
        if parts is not None:
            self.captured_frames += len(parts)
        return parts

    def drain_captured(self, max_n: int) -> list[list[bytes]]:
        """Up to ``max_n`` captured messages without waiting (one call for a whole burst)."""
        out: list[list[bytes]] = []
        recv, more, frames = self._capture.recv, self._capture.getsockopt, 0
        try:
            for _ in range(max_n):
                parts = [recv(_NOBLOCK)]
                while more(_RCVMORE):
                    parts.append(recv(0))
                frames += len(parts)
                out.append(parts)
        except zmq.Again:
            pass
        self.captured_frames += frames
        return out

    def proxy_frames(self, timeout_s: float = 0.5) -> int | None:
        """Frames the proxy has forwarded in both directions so far (its ``STATISTICS``), or
        None when it does not answer in time.  Everything forwarded before the answer has been
        offered to the capture; frames not read from it by now were dropped or are still queued."""
        self._control.send(b"STATISTICS")
        if not self._control.poll(max(1, int(timeout_s * 1000)), zmq.POLLIN):
            return None
        parts = _recv_parts(self._control) or []
        if len(parts) != 8 or any(len(p) != 8 for p in parts):
            return None
        counts = [int.from_bytes(p, sys.byteorder) for p in parts]
        return counts[0] + counts[4]      # frontend and backend frames received

    def inject(self, frame: bytes, payload: bytes) -> None:
        """Publish through the broker itself (replays, stats)."""
        self._inject.send(frame, _SNDMORE)
        self._inject.send(payload, 0, copy=len(payload) < _COPY_LIMIT)

    def close(self) -> None:
        if self._thread is not None and self._thread.is_alive():
            self._control.send(b"TERMINATE")
            self._thread.join(10.0)
        proxy_owned = set(map(id, getattr(self, "_proxy_sockets", ())))
        for sock in self._owned:
            if id(sock) not in proxy_owned and not sock.closed:
                sock.close(linger=0)
        if self._thread is None:                 # the proxy never started: close its sockets too
            for sock in self._owned:
                if not sock.closed:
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
