"""The one shared node loop: poll with timeout, dispatch, timers, heartbeat, diagnostics,
readiness, clean stop.  ``run_node`` runs a ``Node`` subclass on a real broker connection;
``Runner`` is the loop itself, also driven by footfall.bus.fake for tests without sockets.

Readiness: after subscribing, the runner proves its subscriptions reached the broker
(``Bus.wait_ready``: a private probe comes back through it), then writes ``ready\\n`` to the
file descriptor it was given (``FOOTFALL_READY_FD``, read by the CLI) and publishes a
``Heartbeat`` with ``state = ready``.  Nobody sleeps.
"""

from __future__ import annotations

import logging
import os
import signal
import threading
import time
from typing import Any, Callable, Mapping

from footfall.bus.client import Bus
from footfall.bus.node import Node, Timer
from footfall.bus.params import split_params
from footfall.bus.transport import DEFAULT_PUB_ADDR, DEFAULT_SUB_ADDR, RawMessage
from footfall.errors import ConfigError
from footfall.msg import (
    ClockMsg, DiagnosticMsg, Header, HeartbeatMsg, InvalidMessage, SYSTEM_TOPICS, check_topic,
    topic_info,
)

log = logging.getLogger(__name__)

MAX_POLL_S = 0.05      # upper bound on one wait, so a stop request is seen within 50 ms
DRAIN = 1000           # messages dispatched before timers are looked at again


def resolve_topic(topic: str, *, namespace: str = "", remaps: Mapping[str, str] | None = None) -> str:
    """Wire name of a declared topic: remap first (``from:=to``), then the namespace.

    A name starting with ``/`` is absolute (no namespace); the system topics (diagnostics,
    heartbeat, clock, broker/stats) are always global.
    """
    name = (remaps or {}).get(topic, topic)
    if name.startswith("/"):
        return check_topic(name[1:])
    if not namespace or name in SYSTEM_TOPICS:
        return check_topic(name)
    return check_topic(f"{namespace.strip('/')}/{name}")


class Runner:
    """Runs one node over a bus (``Bus`` or ``FakeBus``) with injectable clocks."""

    def __init__(self, node_cls: type[Node], *, bus: Any, name: str, params: Mapping[str, Any] | None = None,
                 namespace: str = "", remaps: Mapping[str, str] | None = None, strict: bool = False,
                 monotonic_ns: Callable[[], int] = time.monotonic_ns,
                 wall_ns: Callable[[], int] = time.time_ns,
                 stop_event: threading.Event | None = None) -> None:
        if not (isinstance(node_cls, type) and issubclass(node_cls, Node)):
            raise ConfigError(f"{node_cls!r} is not a footfall Node subclass")
        self.node_cls, self.bus, self.name, self.strict = node_cls, bus, name, strict
        self.namespace, self.remaps = namespace, dict(remaps or {})
        self.params, self.runtime = split_params(node_cls.Params, params or {}, node=name)
        self._mono, self._wall = monotonic_ns, wall_ns
        self._started_ns = monotonic_ns()
        self._stop = stop_event if stop_event is not None else threading.Event()
        self._sim_ns: int | None = None
        self._seq: dict[str, int] = {}
        self._causes: dict[tuple[str, str, str], int] = {}
        self.counters = {"received": 0, "published": 0, "dropped": 0, "handler_errors": 0}
        self.time_resets = 0
        self.timers: list[Timer] = []       # sim time: schedules start at the first clock
        self._in: dict[str, tuple[str, type, Callable]] = {}
        self._out: dict[str, tuple[str, type, bool]] = {}
        self.node = node_cls(name=name, params=self.params, runner=self)
        for declared, cls in node_cls.subscribes.items():
            self._in[self.resolve(declared)] = (declared, cls, getattr(self.node, node_cls._handlers[declared]))
        if self.runtime.use_sim_time and self.resolve("clock") not in self._in:
            self._in[self.resolve("clock")] = ("clock", ClockMsg, self._on_clock)
        for declared, cls in {**node_cls.publishes, "diagnostics": DiagnosticMsg,
                              "heartbeat": HeartbeatMsg}.items():
            info = topic_info(declared)
            self._out[declared] = (self.resolve(declared), cls, bool(info and info.latched))
        for attr, period, tname in node_cls._timer_specs:
            self.add_timer(self._timer_period(period, tname), getattr(self.node, attr), name=tname)
        self._heartbeat = Timer("heartbeat", int(self.runtime.heartbeat_period_s * 1e9), self._beat)

    # ------------------------------------------------------------------ naming, time

    def resolve(self, topic: str) -> str:
        return resolve_topic(topic, namespace=self.namespace, remaps=self.remaps)

    def now_ns(self) -> int:
        if self.runtime.use_sim_time:
            return self._sim_ns or 0
        return self._wall()

    def _timer_now(self) -> int | None:
        return self._sim_ns if self.runtime.use_sim_time else self._mono()

    def _timer_period(self, period: float | str, name: str) -> float:
        if isinstance(period, str):
            value = getattr(self.params, period, None)
            if not isinstance(value, (int, float)):
                raise ConfigError(f"{self.name}: timer {name} refers to unknown parameter {period!r}")
            return 1.0 / value if period.endswith("_hz") and value > 0 else float(value)
        return float(period)

    def add_timer(self, period_s: float, callback: Callable[[], Any], *, name: str) -> Timer:
        t = Timer(name, int(period_s * 1e9) if period_s > 0 else 0, callback)
        now = self._timer_now()
        t.next_ns = (now if now is not None else 0) + t.period_ns   # re-anchored at the first clock
        self.timers.append(t)
        self.node.timers[name] = t
        return t

    # ------------------------------------------------------------------ outputs

    def publish(self, topic: str, msg: Any, *, agent: str | None = None, stamp_ns: int | None = None,
                frame_id: str | None = None) -> None:
        out = self._out.get(topic)
        if out is None:
            raise ValueError(f"{self.name}: topic {topic!r} is not in {self.node_cls.__name__}.publishes")
        wire, cls, latched = out
        if type(msg) is not cls:
            raise TypeError(f"{self.name}: {topic} carries {cls.__name__}, not {type(msg).__name__}")
        h = msg.header
        seq = self._seq.get(wire, 0)
        self._seq[wire] = seq + 1
        header = Header(
            seq=seq, stamp_ns=stamp_ns if stamp_ns is not None else (h.stamp_ns or self.now_ns()),
            wall_ns=self._wall(), agent=h.agent if agent is None else agent,
            frame_id=h.frame_id if frame_id is None else frame_id, latched=latched,
        )
        self.bus.publish(wire, msg, header=header)
        self.counters["published"] += 1

    def report(self, reason: str, *, level: str = "warning", topic: str = "", field: str = "",
               cause: str | None = None) -> bool:
        """Diagnostic once per (topic, field, cause); returns True when this one was new."""
        key = (topic, field, cause or reason)
        count = self._causes.get(key, 0) + 1
        self._causes[key] = count
        if count > 1:
            return False
        log.warning("%s: %s%s%s", self.name, f"{topic}: " if topic else "",
                    f"field {field}: " if field else "", reason)
        self.publish("diagnostics", DiagnosticMsg(level=level, node=self.name, topic=topic,
                                                  field=field, reason=reason[:1024], count=count))
        return True

    @property
    def causes(self) -> dict[tuple[str, str, str], int]:
        """Occurrences per reported cause (topic, field, cause)."""
        return dict(self._causes)

    def _beat(self, state: str = "ready") -> None:
        t_late = sum(t.late_ticks for t in self.timers)
        self.publish("heartbeat", HeartbeatMsg(
            node=self.name, state=state, pid=os.getpid(),
            uptime_s=max(0.0, (self._mono() - self._started_ns) / 1e9),
            timer_late=t_late, publishes=tuple(w for w, _, _ in self._out.values()),
            subscribes=tuple(self._in), **self.counters,
        ))

    # ------------------------------------------------------------------ inputs

    def _on_clock(self, msg: ClockMsg, topic: str) -> None:
        """The runner's own ``clock`` handler (the node does not subscribe to ``clock``)."""

    def _set_sim_time(self, stamp_ns: int, *, reset: bool = False) -> None:
        """Follow the ``clock`` topic.

        The first clock starts every timer's schedule (``next = now + period``).  A reset, i.e.
        time going backwards (a replay's loop or restart) or a clock ``footfall replay`` marks
        ``frame_id == "reset"`` (a loop back to the very same stamp), re-anchors every schedule
        the same way (rcl's timer jump callback does so for a jump back past the last tick)
        instead of leaving the deadlines where the last pass ended (silent for a whole pass);
        then the node hears of it through ``on_time_reset``.  Due timers fire here, at this
        clock's time, so a burst of clocks drained in one go still ticks at each one's time
        instead of merging the ticks."""
        old = self._sim_ns
        self._sim_ns = stamp_ns
        is_reset = old is not None and (stamp_ns < old or reset)
        if old is None or is_reset:
            for t in self.timers:
                t.next_ns = stamp_ns + t.period_ns
        if is_reset:
            self.time_resets += 1
            log.info("%s: sim time reset from %d to %d ns%s: timers re-anchored", self.name, old,
                     stamp_ns, " (flagged)" if reset else "")
            self._guarded(lambda: self.node.on_time_reset(old, stamp_ns), "on_time_reset")
        self._fire_due(stamp_ns)

    def dispatch(self, raw: RawMessage) -> None:
        """Decode, validate and hand one message to its handler; a bad one is counted, reported
        once per cause and dropped (strict mode: raised)."""
        entry = self._in.get(raw.topic)
        if entry is None:
            return
        declared, cls, handler = entry
        try:
            msg = self.bus.decode(raw, cls)
        except InvalidMessage as exc:
            self.counters["dropped"] += 1
            self.report(f"dropped: {exc.reason}", topic=raw.topic, field=exc.field,
                        cause=exc.code, level="warning")
            if self.strict:
                raise
            return
        if declared == "clock" and self.runtime.use_sim_time:
            self._set_sim_time(msg.stamp_ns, reset=msg.header.frame_id == "reset")
        try:
            handler(msg, declared)
        except Exception as exc:   # a handler bug must not kill the node (strict: raise)
            self.counters["handler_errors"] += 1
            if self.report(f"handler {getattr(handler, '__name__', '?')} raised "
                           f"{type(exc).__name__}: {exc}", topic=raw.topic, level="error",
                           cause=f"handler:{type(exc).__name__}"):
                log.exception("%s: handler for %s failed", self.name, raw.topic)
            if self.strict:
                raise
            return
        self.counters["received"] += 1

    def fire_timers(self) -> None:
        now = self._timer_now()
        if now is not None:
            self._fire_due(now)
        mono = self._mono()
        if self._heartbeat.due(mono):
            self._heartbeat.advance(mono)
            self._beat()

    def _fire_due(self, now: int) -> None:
        for t in self.timers:
            if t.due(now):
                skipped = t.skipped
                t.advance(now)
                if t.skipped > skipped:   # fell behind by whole periods: say so once per timer
                    self.report(f"timer {t.name} fell behind and skipped {t.skipped - skipped} "
                                f"tick(s) (period {t.period_ns / 1e9:g} s)", level="warning",
                                cause=f"timer:{t.name}")
                self._guarded(t.callback, f"timer {t.name}")

    def _guarded(self, callback, what: str) -> None:
        """Run a timer or reset callback of the node: a bug in it, like one in a message handler,
        is counted and reported once per cause and does not kill the node (strict: raised)."""
        try:
            callback()
        except Exception as exc:
            self.counters["handler_errors"] += 1
            if self.report(f"{what} raised {type(exc).__name__}: {exc}", level="error",
                           cause=f"{what}:{type(exc).__name__}"):
                log.exception("%s: %s failed", self.name, what)
            if self.strict:
                raise

    def _next_wait_s(self) -> float:
        wait = MAX_POLL_S
        mono = self._mono()
        wait = min(wait, (self._heartbeat.next_ns - mono) / 1e9)
        if not self.runtime.use_sim_time:
            for t in self.timers:
                if t.period_ns > 0:
                    wait = min(wait, (t.next_ns - mono) / 1e9)
        return max(0.0, wait)

    # ------------------------------------------------------------------ lifetime

    def request_stop(self) -> None:
        self._stop.set()

    @property
    def stopping(self) -> bool:
        return self._stop.is_set()

    def start(self, *, ready: Callable[[], None] | None = None) -> float:
        """setup, subscribe, wait for the broker, announce readiness, on_start.  Returns the
        seconds readiness took."""
        self.node.setup()
        for wire, (_, cls, _) in self._in.items():
            self.bus.subscribe(wire, cls)
        took = self.bus.wait_ready(self.runtime.ready_timeout_s, cancel=self._stop.is_set)
        if self._stop.is_set():      # stopped (SIGTERM) before the broker answered
            return took
        self._heartbeat.next_ns = self._mono() + self._heartbeat.period_ns
        if not self.runtime.use_sim_time:   # schedules begin at readiness, not at construction:
            start_ns = self._mono()         # setup and the broker wait are not lateness
            for t in self.timers:
                t.next_ns = start_ns + t.period_ns
        if ready is not None:
            ready()
        self._beat("ready")
        log.info("%s ready in %.1f ms (%d subscriptions)", self.name, took * 1e3, len(self._in))
        self.node.on_start()
        return took

    def spin_once(self, timeout_s: float | None = None) -> int:
        """Wait up to ``timeout_s`` (default: until the next timer), dispatch what arrived, fire
        due timers.  Returns the number of messages dispatched."""
        wait = self._next_wait_s() if timeout_s is None else timeout_s
        n = 0
        if self.bus.wait(wait):
            while n < DRAIN and not self._stop.is_set():
                raw = self.bus.recv_nowait()
                if raw is None:
                    break
                self.dispatch(raw)
                n += 1
        self.fire_timers()
        return n

    def spin(self) -> None:
        while not self._stop.is_set():
            self.spin_once()

    def shutdown(self) -> None:
        try:
            self.node.on_stop()
            self._beat("stopping")
        finally:
            self.bus.close()


def run_node(node_cls: type[Node], *, name: str, params: Mapping[str, Any] | None = None,
             broker_pub: str = DEFAULT_PUB_ADDR, broker_sub: str = DEFAULT_SUB_ADDR,
             remaps: Mapping[str, str] | None = None, namespace: str = "", strict: bool = False,
             ready_fd: int | None = None, handle_signals: bool = True,
             stop_event: threading.Event | None = None) -> int:
    """Run ``node_cls`` until SIGINT/SIGTERM (or ``stop_event``); returns the exit code (0).

    ``ready_fd``: a writable file descriptor that gets ``ready\\n`` once the node is ready, then
    is closed.  Signals are handled only when called from the main thread.
    """
    stop = stop_event or threading.Event()
    previous = {}
    if handle_signals and threading.current_thread() is threading.main_thread():
        for sig in (signal.SIGINT, signal.SIGTERM):
            previous[sig] = signal.signal(sig, lambda *_: stop.set())
    try:
        bus = Bus(pub_addr=broker_pub, sub_addr=broker_sub)
        try:
            runner = Runner(node_cls, bus=bus, name=name, params=params, namespace=namespace,
                            remaps=remaps, strict=strict, stop_event=stop)
        except BaseException:
            bus.close()
            raise
        log.info("%s: waiting for the broker at %s / %s", name, broker_pub, broker_sub)
        _run(runner, ready_fd)
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    log.info("%s stopped", name)
    return 0


def _run(runner: Runner, ready_fd: int | None) -> None:
    try:
        runner.start(ready=(lambda: _write_ready(ready_fd)) if ready_fd is not None else None)
        runner.spin()
    finally:
        runner.shutdown()


def _write_ready(fd: int) -> None:
    try:
        os.write(fd, b"ready\n")
    finally:
        try:
            os.close(fd)
        except OSError:
            pass
