"""``Node``: the small base class every footfall node subclasses (the node's side of the runtime).

A node declares its IO as class attributes, so a launcher can check the wiring before anything
starts, and has one handler per input topic and optional timers::

    class Doubler(Node):
        subscribes = {"test/in": ClockMsg}
        publishes = {"test/out": ClockMsg}

        @dataclass(frozen=True, slots=True, kw_only=True)
        class Params:
            factor: int = 2

        @on("test/in")                      # or name it on_in: on_<last topic segment>
        def double(self, msg, topic):
            self.publish("test/out", ClockMsg(stamp_ns=msg.stamp_ns * self.params.factor),
                         agent=msg.header.agent)

        @timer(0.5)                         # period in s, or the name of a Params field
        def tick(self):
            self.log.info("late by %.3f s", self.timers["tick"].late_s)

The runner (footfall.bus.runtime) owns the loop, signals, heartbeats, diagnostics and shutdown;
a node never opens sockets.  Topic names in ``subscribes``/``publishes``/handlers are the
*declared* names; remaps and namespaces are applied by the runner.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Any, Callable, ClassVar

from footfall.bus.params import NoParams


def on(*topics: str) -> Callable[[Callable], Callable]:
    """Mark a method as the handler of one or more declared input topics: ``f(self, msg, topic)``."""
    def mark(fn: Callable) -> Callable:
        fn.__footfall_topics__ = tuple(topics)   # type: ignore[attr-defined]
        return fn
    return mark


def timer(period: float | str, *, name: str | None = None) -> Callable[[Callable], Callable]:
    """Mark a method ``f(self)`` to run every ``period`` seconds on a deadline schedule.

    ``period`` is seconds, or the name of a field of the node's ``Params`` holding seconds (or
    hertz when the name ends in ``_hz``).  A period <= 0 disables the timer.
    """
    def mark(fn: Callable) -> Callable:
        fn.__footfall_timer__ = (period, name or fn.__name__)   # type: ignore[attr-defined]
        return fn
    return mark


def handler_name(topic: str) -> str:
    """The conventional handler of a topic: ``on_`` + its last segment (``on_profile``)."""
    last = topic.rstrip("/").rsplit("/", 1)[-1]
    return "on_" + "".join(c if c.isalnum() else "_" for c in last)


@dataclass(slots=True)
class Timer:
    """A periodic callback on a deadline schedule (``next += period``, never re-based on now).

    ``late_s``: how late the current tick fired; ``late_ticks``: ticks later than half a period;
    ``skipped``: ticks dropped after a stall (the schedule jumps ahead instead of bursting).
    """

    name: str
    period_ns: int
    callback: Callable[[], Any]
    next_ns: int = 0
    ticks: int = 0
    late_ticks: int = 0
    skipped: int = 0
    late_s: float = 0.0

    def due(self, now_ns: int) -> bool:
        return self.period_ns > 0 and now_ns >= self.next_ns

    def advance(self, now_ns: int) -> None:
        """Book-keeping for one firing at ``now_ns`` (before the callback runs)."""
        late = now_ns - self.next_ns
        self.late_s = late / 1e9
        self.ticks += 1
        if late * 2 > self.period_ns:
            self.late_ticks += 1
        self.next_ns += self.period_ns
        if self.next_ns <= now_ns:
            missed = (now_ns - self.next_ns) // self.period_ns + 1
            self.skipped += missed
            self.next_ns += missed * self.period_ns


class Node:
    """Base class of nodes.  Subclasses set ``subscribes``, ``publishes`` and ``Params``."""

    subscribes: ClassVar[dict[str, type]] = {}
    publishes: ClassVar[dict[str, type]] = {}
    Params: ClassVar[type] = NoParams

    _handlers: ClassVar[dict[str, str]] = {}
    _timer_specs: ClassVar[tuple[tuple[str, float | str, str], ...]] = ()

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        handlers: dict[str, str] = {}
        timers: list[tuple[str, float | str, str]] = []
        for klass in reversed(cls.__mro__):
            for attr, value in vars(klass).items():
                for topic in getattr(value, "__footfall_topics__", ()):
                    handlers[topic] = attr
                spec = getattr(value, "__footfall_timer__", None)
                if spec is not None:
                    timers = [t for t in timers if t[2] != spec[1]] + [(attr, spec[0], spec[1])]
        for topic in cls.subscribes:
            if topic not in handlers:
                conventional = handler_name(topic)
                if callable(getattr(cls, conventional, None)):
                    handlers[topic] = conventional
        unknown = sorted(set(handlers) - set(cls.subscribes))
        if unknown:
            raise TypeError(f"{cls.__name__}: handlers for undeclared topics {unknown} "
                            f"(add them to `subscribes`)")
        missing = sorted(set(cls.subscribes) - set(handlers))
        if missing:
            raise TypeError(f"{cls.__name__}: no handler for {missing} (use @on(topic) or "
                            f"{', '.join(handler_name(t) for t in missing)})")
        cls._handlers = handlers
        cls._timer_specs = tuple(timers)

    def __init__(self, *, name: str, params: Any, runner: Any) -> None:
        self.name = name
        self.params = params
        self.log = logging.getLogger(f"footfall.node.{name}")
        self.timers: dict[str, Timer] = {}
        self._runner = runner

    # ------------------------------------------------------------------ hooks (override)

    def setup(self) -> None:
        """Called once before the node is ready (subscriptions not live yet): build state."""

    def on_start(self) -> None:
        """Called once right after readiness: publish latched state here."""

    def on_stop(self) -> None:
        """Called once on shutdown, before the sockets close."""

    def on_time_reset(self, old_ns: int, new_ns: int) -> None:
        """Called when sim time goes backwards (a replay looped or restarted): drop state that
        is stamped in the old timeline.  Timers are re-anchored by the runner before this."""

    # ------------------------------------------------------------------ API for subclasses

    def publish(self, topic: str, msg: Any, *, agent: str | None = None,
                stamp_ns: int | None = None, frame_id: str | None = None) -> None:
        """Publish on a declared topic.  The header is filled here: ``agent``/``frame_id``
        default to ``msg.header``'s, ``stamp_ns`` to the message's own if set, else ``now_ns()``;
        ``seq``, ``wall_ns`` and ``latched`` always come from the runner."""
        self._runner.publish(topic, msg, agent=agent, stamp_ns=stamp_ns, frame_id=frame_id)

    def now_ns(self) -> int:
        """Sim time from ``clock`` when ``use_sim_time``, else wall time (ns since the epoch)."""
        return self._runner.now_ns()

    def add_timer(self, period_s: float, callback: Callable[[], Any], *, name: str) -> Timer:
        """A timer created at run time (e.g. in ``setup``)."""
        return self._runner.add_timer(period_s, callback, name=name)

    def report(self, reason: str, *, level: str = "warning", topic: str = "", field: str = "",
               cause: str | None = None) -> None:
        """Publish a Diagnostic once per cause (``cause`` defaults to the reason)."""
        self._runner.report(reason, level=level, topic=topic, field=field, cause=cause)

    def request_stop(self) -> None:
        """Ask the runner to stop after the current callback (exit code 0)."""
        self._runner.request_stop()

    def resolve(self, topic: str) -> str:
        """The wire name of a declared topic after remaps and the namespace."""
        return self._runner.resolve(topic)
