"""``footfall record -o run.mcap [TOPIC ...] [--all] [--duration S]`` (docs/recording.md)."""

from __future__ import annotations

import argparse
import logging
import os
import signal
import sys
import threading

from footfall.errors import ConfigError
from footfall.recording import busio
from footfall.recording.recorder import Recorder
from footfall.recording.schemas import schema_for
from footfall.recording.writer import BagWriter

_log = logging.getLogger("footfall.record")


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("topics", nargs="*", metavar="TOPIC", help="topics to record (exact names)")
    parser.add_argument("-o", "--output", required=True, metavar="FILE", help="the MCAP file to write")
    parser.add_argument("--all", action="store_true", help="record every topic")
    parser.add_argument("--duration", type=float, default=None, metavar="S",
                        help="stop after S seconds (default: until Ctrl-C / SIGTERM)")
    busio.add_broker_arguments(parser)


def run(args: argparse.Namespace) -> int:
    if args.all == bool(args.topics):
        raise ConfigError("give the topics to record, or --all (not both)")
    if args.duration is not None and not args.duration > 0:
        raise ConfigError(f"--duration must be > 0 s, got {args.duration}")
    parent = os.path.dirname(os.path.abspath(args.output))
    if not os.path.isdir(parent) or not os.access(parent, os.W_OK):
        raise ConfigError(f"{args.output}: cannot write the recording: {parent} is not a writable directory")
    pub_addr, sub_addr = busio.broker_addresses(args)
    stop = threading.Event()
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_a: stop.set())
    subscriber = busio.RawSubscriber(None if args.all else list(args.topics),
                                   pub_addr=pub_addr, sub_addr=sub_addr)
    try:
        # The broker first: no file is left behind when there is none.
        subscriber.wait_connected(timeout_s=10.0)
        writer = BagWriter(args.output, schema_for=schema_for,
                           metadata={"recorded_topics": "*" if args.all else " ".join(args.topics)})
        try:
            busio.signal_ready()
            recorder = Recorder(writer, subscriber.recv_batch, peek=busio.peek_header,
                                settle=subscriber.settle, stop=stop)
            stats = recorder.run(duration_s=args.duration)
        finally:
            writer.close()
    finally:
        subscriber.close()
    print(f"footfall record: {args.output}: {stats.summary()}", file=sys.stderr)
    if stats.missed:
        _log.warning("%s messages were missed (sequence gaps); %s publisher restarts seen",
                     stats.missed, stats.restarts)
    return 0
