"""Replay a recording in order, on a deadline schedule, at any rate; the transport is injected.

Timing: message i is due at ``anchor_mono + (log_i - anchor_log) / rate``.  The anchors are
fixed when playback starts and move only on an explicit event (resume after a pause, a step, a
new loop), never re-based on "now" after a late send, so lateness does not accumulate
(STYLE.md, item 3); it is measured and reported instead.  ``fast`` drops the schedule and sends
as fast as the transport accepts (the transport provides the back-pressure).

Sim time: with ``clock_hz`` the player also publishes the recorded time (receive/log time, as
rosbag2 does) on ``clock`` at that rate of sim time.  When a loop starts again, time goes
backwards: the first clock of the new pass says ``reset`` so that nodes and viewers drop what
they hold instead of calling it stale (docs/recording.md, "Loops and time going backwards").
"""

from __future__ import annotations

import dataclasses
import logging
import os
import threading
import time
from collections.abc import Callable, Iterator

from footfall.errors import ConfigError
from footfall.recording.reader import BagMessage, iter_messages

_log = logging.getLogger(__name__)


@dataclasses.dataclass(frozen=True, slots=True, kw_only=True)
class ReplayOptions:
    """What ``footfall replay`` was asked to do."""

    rate: float = 1.0
    loop: bool = False
    start_s: float = 0.0
    duration_s: float | None = None
    topics: frozenset[str] | None = None
    remap: tuple[tuple[str, str], ...] = ()
    fast: bool = False
    clock_hz: float | None = None

    def __post_init__(self) -> None:
        if not self.rate > 0 or self.rate != self.rate or self.rate == float("inf"):
            raise ConfigError(f"--rate must be a positive number, got {self.rate}")
        if not self.start_s >= 0:
            raise ConfigError(f"--start must be >= 0 s, got {self.start_s}")
        if self.duration_s is not None and not self.duration_s > 0:
            raise ConfigError(f"--duration must be > 0 s, got {self.duration_s}")
        if self.clock_hz is not None and not self.clock_hz > 0:
            raise ConfigError(f"--clock rate must be > 0 Hz, got {self.clock_hz}")


@dataclasses.dataclass(slots=True)
class ReplayStats:
    """What a replay did; lateness is how far after its due time a message went out."""

    messages: int = 0
    payload_bytes: int = 0
    clocks: int = 0
    passes: int = 0
    late_max_s: float = 0.0
    late_over_5ms: int = 0
    elapsed_s: float = 0.0


class Controls:
    """Pause/step/quit requests from a keyboard (or a test); ``wait`` blocks until a deadline.

    The base class only waits on a stop event; ``keyboard.TerminalControls`` also reads keys.
    """

    def __init__(self, stop: threading.Event | None = None) -> None:
        self.stop = stop or threading.Event()
        self.paused = False
        self._steps = 0

    def request_step(self) -> None:
        self._steps += 1

    def take_step(self) -> bool:
        if self._steps:
            self._steps -= 1
            return True
        return False

    def poll(self, timeout_s: float) -> None:
        """Wait up to ``timeout_s`` for input (keys); the base class just waits on ``stop``."""
        self.stop.wait(timeout_s)


def parse_remap(items: list[str] | None) -> tuple[tuple[str, str], ...]:
    """``["a:=b", ...]`` -> ``(("a", "b"), ...)``; a malformed item is a one-line error."""
    pairs = []
    for item in items or ():
        old, sep, new = item.partition(":=")
        if not sep or not old or not new:
            raise ConfigError(f"--remap {item!r}: expected OLD:=NEW")
        pairs.append((old, new))
    return tuple(pairs)


def _window(path: str | os.PathLike, options: ReplayOptions) -> Iterator[BagMessage]:
    """The messages of one pass: topic filter, then the [start, start + duration) window."""
    first_ns = None
    start_ns = int(options.start_s * 1e9)
    stop_ns = None if options.duration_s is None else start_ns + int(options.duration_s * 1e9)
    for message in iter_messages(path, topics=set(options.topics) if options.topics else None):
        if first_ns is None:
            first_ns = message.log_time_ns
        offset = message.log_time_ns - first_ns
        if offset < start_ns:
            continue
        if stop_ns is not None and offset >= stop_ns:
            break
        yield message


class _Pass:
    """One pass over the recording: the schedule's anchors, the clock ticks, the lateness."""

    def __init__(self, options: ReplayOptions, stats: ReplayStats, controls: Controls,
                 publish_clock: Callable[[int, bool], None] | None, now: Callable[[], float]) -> None:
        self.options, self.stats, self.controls, self.now = options, stats, controls, now
        self.publish_clock = publish_clock
        self.clock_period_ns = int(1e9 / options.clock_hz) if options.clock_hz else 0
        self.anchor_mono = now()
        self.anchor_log: int | None = None
        self.next_clock_ns: int | None = None
        self.reset = stats.passes > 0      # the first clock of a later pass goes back in time

    def _due(self, log_ns: int) -> float:
        return self.anchor_mono + (log_ns - self.anchor_log) / 1e9 / self.options.rate

    def _tick(self, sim_ns: int) -> None:
        self.publish_clock(sim_ns, self.reset)
        self.reset = False
        self.stats.clocks += 1

    def wait_for(self, message: BagMessage) -> bool:
        """Block until ``message`` is due (ticking the clock meanwhile); False when stopped."""
        controls, options = self.controls, self.options
        if self.anchor_log is None:
            self.anchor_log = self.next_clock_ns = message.log_time_ns
        while not controls.stop.is_set():
            if controls.paused:
                stepped = controls.take_step()
                if not stepped:
                    controls.poll(0.1)
                if stepped or not controls.paused:
                    # A step or a resume: the schedule continues from this message, now.
                    self.anchor_mono, self.anchor_log = self.now(), message.log_time_ns
                if stepped:
                    return True
                continue
            if options.fast:
                if self.clock_period_ns and message.log_time_ns >= self.next_clock_ns:
                    self._tick(message.log_time_ns)
                    self.next_clock_ns = message.log_time_ns + self.clock_period_ns
                return True
            # Clock ticks due before this message go first, each at its own due time.
            if self.clock_period_ns and self.next_clock_ns <= message.log_time_ns:
                wait_s = self._due(self.next_clock_ns) - self.now()
                if wait_s > 0:
                    controls.poll(min(wait_s, 0.1))
                    continue
                self._tick(self.next_clock_ns)
                self.next_clock_ns += self.clock_period_ns
                continue
            wait_s = self._due(message.log_time_ns) - self.now()
            if wait_s <= 0:
                self.stats.late_max_s = max(self.stats.late_max_s, -wait_s)
                self.stats.late_over_5ms += -wait_s > 0.005
                return True
            controls.poll(min(wait_s, 0.1))
        return False


def play(
    path: str | os.PathLike,
    options: ReplayOptions,
    *,
    publish: Callable[[str, bytes], None],
    publish_clock: Callable[[int, bool], None] | None = None,
    controls: Controls | None = None,
    now: Callable[[], float] = time.monotonic,
) -> ReplayStats:
    """Replay ``path`` through ``publish(topic, payload)``; returns when done (or stopped).

    ``publish_clock(sim_ns, reset)`` publishes sim time when ``options.clock_hz`` is set.
    """
    controls = controls or Controls()
    remap = dict(options.remap)
    stats = ReplayStats()
    started = now()
    while not controls.stop.is_set():
        schedule = _Pass(options, stats, controls, publish_clock, now)
        sent_this_pass = 0
        for message in _window(path, options):
            if not schedule.wait_for(message):
                break
            publish(remap.get(message.topic, message.topic), message.payload)
            stats.messages += 1
            stats.payload_bytes += len(message.payload)
            sent_this_pass += 1
        stats.passes += 1
        if not options.loop or sent_this_pass == 0:
            break
        _log.info("replay: pass %s done (%s messages); looping, clock resets", stats.passes,
                  sent_this_pass)
    stats.elapsed_s = now() - started
    return stats
