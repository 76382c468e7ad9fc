"""``footfall replay run.mcap [--rate R] [--loop] [--start S] [--duration S] [--topics ...]
[--remap a:=b] [--fast] [--clock [HZ]]`` (docs/recording.md)."""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import logging
import os
import signal
import sys
import threading

from footfall.errors import ConfigError
from footfall.recording import busio
from footfall.recording.info import read_info
from footfall.recording.player import Controls, ReplayOptions, parse_remap, play

_log = logging.getLogger("footfall.replay")
DEFAULT_CLOCK_HZ = 100.0


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", help="an MCAP recording")
    parser.add_argument("--rate", type=float, default=1.0, help="speed factor (default 1)")
    parser.add_argument("--loop", action="store_true", help="start again at the end, until stopped")
    parser.add_argument("--start", type=float, default=0.0, metavar="S",
                        help="skip the first S seconds of the recording")
    parser.add_argument("--duration", type=float, default=None, metavar="S",
                        help="play S seconds (from --start)")
    parser.add_argument("--topics", nargs="+", default=None, metavar="T", help="only these topics")
    parser.add_argument("--remap", action="append", default=None, metavar="OLD:=NEW",
                        help="publish topic OLD as NEW (repeatable)")
    parser.add_argument("--fast", action="store_true",
                        help="as fast as the subscribers take it, nothing dropped (no schedule)")
    parser.add_argument("--paused", action="store_true",
                        help="start paused (space resumes, s steps; needs a terminal)")
    parser.add_argument("--clock", nargs="?", type=float, const=DEFAULT_CLOCK_HZ, default=None,
                        metavar="HZ", help=f"publish sim time on 'clock' (default {DEFAULT_CLOCK_HZ:g} Hz)")
    busio.add_broker_arguments(parser)


def _terminal_fd() -> int | None:
    try:
        fd = sys.stdin.fileno() if sys.stdin is not None else -1
    except (OSError, ValueError):
        return None
    return fd if fd >= 0 and os.isatty(fd) else None


def _controls(stop: threading.Event) -> contextlib.AbstractContextManager[Controls]:
    """Keyboard controls when stdin is a terminal, else plain (stop-only) controls."""
    fd = _terminal_fd()
    if fd is not None:
        from footfall.recording.keyboard import TerminalControls

        return TerminalControls(fd, stop=stop, echo=lambda text: print(text, file=sys.stderr, flush=True))
    return contextlib.nullcontext(Controls(stop))


def run(args: argparse.Namespace) -> int:
    options = ReplayOptions(
        rate=args.rate, loop=args.loop, start_s=args.start, duration_s=args.duration,
        topics=frozenset(args.topics) if args.topics else None, remap=parse_remap(args.remap),
        fast=args.fast, clock_hz=args.clock,
    )
    if args.paused and _terminal_fd() is None:
        raise ConfigError("--paused needs a terminal on stdin (space resumes, s steps)")
    info = read_info(args.file)  # a damaged file fails here, before anything connects
    if not info.closed_cleanly:
        _log.warning("%s was not closed cleanly; replaying what was flushed (%s messages)",
                     args.file, info.message_count)
    stop = threading.Event()
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_a: stop.set())
    recorded = {t.topic for t in info.topics}
    if options.clock_hz and "clock" in recorded and (options.topics is None or "clock" in options.topics):
        # Two sources of sim time would fight: --clock replaces the recorded one.
        _log.info("replay: the recorded 'clock' is left out; --clock publishes sim time")
        keep = (options.topics if options.topics is not None else frozenset(recorded)) - {"clock"}
        options = dataclasses.replace(options, topics=keep)
    if options.topics is not None and not options.topics & recorded:
        raise ConfigError(f"{args.file}: none of the topics {', '.join(sorted(options.topics))} "
                          f"is in the recording (it has: {', '.join(sorted(recorded)) or 'none'})")
    pub_addr, sub_addr = busio.broker_addresses(args)
    remap = dict(options.remap)
    topics = sorted({remap.get(t.topic, t.topic) for t in info.topics
                     if options.topics is None or t.topic in options.topics})
    if options.clock_hz:
        topics.append("clock")
    window = busio.FAST_WINDOW if options.fast else busio.SCHEDULED_WINDOW
    publisher = busio.RawPublisher(topics, pub_addr=pub_addr, sub_addr=sub_addr,
                                   window=window)
    try:
        publisher.wait_connected(timeout_s=10.0)
        clock = busio.ClockPublisher(publisher)
        with _controls(stop) as controls:
            # Ready once connected and the keyboard is live (keys typed earlier would be lost).
            controls.paused = args.paused
            busio.signal_ready()
            stats = play(args.file, options, publish=publisher.publish,
                         publish_clock=clock.publish if options.clock_hz else None,
                         controls=controls)
        if not publisher.drain(timeout_s=10.0) or publisher.unconfirmed:
            _log.warning("replay: %s of %s messages were not seen going through the broker",
                         publisher.unconfirmed, publisher.sent)
    finally:
        publisher.close()
    print(f"footfall replay: {stats.messages} messages ({stats.payload_bytes} bytes), "
          f"{stats.clocks} clock ticks, {stats.passes} pass(es) in {stats.elapsed_s:.2f} s; "
          f"worst lateness {stats.late_max_s * 1e3:.1f} ms ({stats.late_over_5ms} over 5 ms)",
          file=sys.stderr)
    # Done: a stop request from now on (a launcher's orderly stop racing this exit) has nothing
    # left to stop.  Python puts the default handlers back while it shuts down, so a SIGTERM
    # in that window would end the process by the signal instead of code 0; an ignored signal
    # stays ignored.
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, signal.SIG_IGN)
    return 0
