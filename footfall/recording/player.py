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
    clock_period_ns = int(1e9 / options.clock_hz) if options.clock_hz else 0
    started = now()
    while not controls.stop.is_set():
        anchor_mono = now()
        anchor_log: int | None = None
        next_clock_ns: int | None = None
        reset = stats.passes > 0
        sent_this_pass = 0
        for message in _window(path, options):
            if anchor_log is None:
                anchor_log = message.log_time_ns
                next_clock_ns = anchor_log
            # Wait for this message's due time, handling pause/step requests meanwhile.
            while True:
                if controls.stop.is_set():
                    break
                if controls.paused:
                    stepped = controls.take_step()
                    if not stepped:
                        controls.poll(0.1)
                    if stepped or not controls.paused:
                        # A step or a resume: the schedule continues from this message, now.
                        anchor_mono, anchor_log = now(), message.log_time_ns
                    if stepped:
                        break
                    continue
                if options.fast:
                    break
                due = anchor_mono + (message.log_time_ns - anchor_log) / 1e9 / options.rate
                # Clock ticks due before this message go first, each at its own due time.
                if clock_period_ns and next_clock_ns is not None and next_clock_ns <= message.log_time_ns:
                    tick_due = anchor_mono + (next_clock_ns - anchor_log) / 1e9 / options.rate
                    wait_s = tick_due - now()
                    if wait_s > 0:
                        controls.poll(min(wait_s, 0.1))
                        continue
                    publish_clock(next_clock_ns, reset)
                    reset = False
                    stats.clocks += 1
                    next_clock_ns += clock_period_ns
                    continue
                wait_s = due - now()
                if wait_s <= 0:
                    late_s = -wait_s
                    stats.late_max_s = max(stats.late_max_s, late_s)
                    stats.late_over_5ms += late_s > 0.005
                    break
                controls.poll(min(wait_s, 0.1))
            if controls.stop.is_set():
                break
            if clock_period_ns and options.fast and (
                    next_clock_ns is not None and message.log_time_ns >= next_clock_ns):
                publish_clock(message.log_time_ns, reset)
                reset = False
                stats.clocks += 1
                next_clock_ns = message.log_time_ns + clock_period_ns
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
