"""``footfall topic list | echo TOPIC | hz TOPIC | pub TOPIC TYPE JSON``: the bus from a shell.

All go through the broker (``--broker-pub/--broker-sub``, else FOOTFALL_BROKER, else loopback).
``list`` reads the broker's counters (broker/stats, answered at once) and the nodes' heartbeats
for publishers; ``echo`` decodes and prints; ``hz`` times raw arrivals (the transport's receive
stamps) without decoding, so it keeps up at 1 kHz and never slows a publisher (PUB sockets do
not block); ``pub`` validates the JSON as a receiver would, publishes, and waits until its own
message has come back through the broker before exiting, so nothing is lost to a fast exit.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time

from footfall.errors import ConfigError


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--broker-pub", metavar="ADDR", help="broker publisher address")
    parser.add_argument("--broker-sub", metavar="ADDR", help="broker subscriber address")
    # The same options after the action (`footfall topic echo X --broker-sub ...`); SUPPRESS so
    # an action's parser does not overwrite a value given before the action.
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--broker-pub", metavar="ADDR", default=argparse.SUPPRESS, help=argparse.SUPPRESS)
    common.add_argument("--broker-sub", metavar="ADDR", default=argparse.SUPPRESS, help=argparse.SUPPRESS)
    sub = parser.add_subparsers(dest="action", required=True, metavar="ACTION")
    p = sub.add_parser("list", parents=[common], help="topics, types, rates, publishers")
    p.add_argument("--wait", type=float, default=1.2, metavar="S",
                   help="seconds to collect heartbeats for the publisher column (default 1.2)")
    p = sub.add_parser("echo", parents=[common], help="print messages of a topic")
    p.add_argument("topic")
    p.add_argument("--json", action="store_true", help="one JSON object per line")
    p.add_argument("--count", type=int, default=0, metavar="N", help="stop after N messages")
    p.add_argument("--agent", help="only this agent's messages")
    p.add_argument("--timeout", type=float, default=0.0, metavar="S",
                   help="give up after S seconds without a message (exit 1); 0 = wait forever")
    p = sub.add_parser("hz", parents=[common], help="measure the rate of a topic")
    p.add_argument("topic")
    p.add_argument("--window", type=int, default=1000, metavar="N",
                   help="receive intervals averaged (default 1000)")
    p.add_argument("--count", type=int, default=0, metavar="N", help="stop after N reports")
    p.add_argument("--period", type=float, default=1.0, metavar="S", help="seconds between reports")
    p = sub.add_parser("pub", parents=[common], help="publish one message given as JSON")
    p.add_argument("topic")
    p.add_argument("type", help="message type, e.g. PathRequest")
    p.add_argument("json", help="the message body as a JSON object")
    p.add_argument("--agent", default="", help="header agent")
    p.add_argument("--frame-id", default="", help="header frame_id")
    p.add_argument("--rate", type=float, default=0.0, metavar="HZ", help="repeat at this rate")
    p.add_argument("--count", type=int, default=1, metavar="N", help="messages to send (with --rate)")


def _connect(args: argparse.Namespace):
    from footfall.bus.client import Bus
    from footfall.cli.broker import broker_addresses
    pub, sub = broker_addresses(args.broker_pub, args.broker_sub)
    return Bus(pub_addr=pub, sub_addr=sub)


def run(args: argparse.Namespace) -> int:
    bus = _connect(args)
    try:
        return {"list": _list, "echo": _echo, "hz": _hz, "pub": _pub}[args.action](args, bus)
    except KeyboardInterrupt:
        return 0
    finally:
        bus.close()


# ---------------------------------------------------------------------------------- list

def _list(args: argparse.Namespace, bus) -> int:
    from footfall.msg import BrokerStatsMsg, HeartbeatMsg
    bus.subscribe("broker/stats", BrokerStatsMsg)
    bus.subscribe("heartbeat", HeartbeatMsg)
    bus.wait_ready(5.0)
    stats, publishers = None, {}
    deadline = time.monotonic() + max(args.wait, 0.0)
    stats_deadline = time.monotonic() + 5.0
    while True:
        now = time.monotonic()
        if stats is not None and now >= deadline:
            break
        if stats is None and now >= stats_deadline:
            raise ConfigError("no broker/stats from the broker within 5 s (is it a footfall broker?)")
        got = bus.recv(max(0.0, (deadline if stats is not None else stats_deadline) - now))
        if got is None:
            continue
        if got.topic == "broker/stats":
            stats = got.msg
        elif got.topic == "heartbeat":
            for t in got.msg.publishes:
                publishers.setdefault(t, set()).add(got.msg.node)
    rows = [("TOPIC", "TYPE", "KIND", "MSGS", "RATE_HZ", "BYTES", "CACHED", "PUBLISHERS")]
    for i, topic in enumerate(stats.topics):
        rows.append((topic, stats.types[i] or "?", "latched" if stats.latched[i] else "stream",
                     str(int(stats.messages[i])), f"{stats.rate_hz[i]:.1f}", str(int(stats.bytes[i])),
                     str(int(stats.cached[i])), ",".join(sorted(publishers.get(topic, ()))) or "-"))
    widths = [max(len(r[c]) for r in rows) for c in range(len(rows[0]))]
    for r in rows:
        print("  ".join(v.ljust(w) for v, w in zip(r, widths)).rstrip())
    if stats.malformed:
        print(f"({int(stats.malformed)} malformed frames dropped by the broker)")
    if stats.capture_dropped:
        print(f"({int(stats.capture_dropped)} messages forwarded but missed by the broker's counters"
              " and cache: its capture queue overflowed)")
    return 0


# ---------------------------------------------------------------------------------- echo

def _echo(args: argparse.Namespace, bus) -> int:
    from footfall.msg import InvalidMessage, check_topic
    from footfall.msg.jsonform import to_jsonable
    try:
        check_topic(args.topic)
    except ValueError as exc:
        raise ConfigError(str(exc)) from None
    bus.subscribe(args.topic)
    bus.wait_ready(5.0)
    shown = 0
    while args.count <= 0 or shown < args.count:
        got = None
        try:
            got = bus.recv(args.timeout if args.timeout > 0 else 3600.0)
        except InvalidMessage as exc:
            print(f"# dropped: {exc}", file=sys.stderr)
            continue
        if got is None:
            if args.timeout > 0:
                print(f"footfall topic echo: no message on {args.topic} within {args.timeout:g} s",
                      file=sys.stderr)
                return 1
            continue
        if args.agent is not None and got.msg.header.agent != args.agent:
            continue
        if args.json:
            print(json.dumps(to_jsonable(got.msg), allow_nan=False), flush=True)
        else:
            print(format_message(got.topic, got.msg, replay=got.raw.replay), flush=True)
        shown += 1
    return 0


def format_message(topic: str, msg, *, replay: bool = False) -> str:
    """Human-readable, arrays shortened: the header on one line, one field per line."""
    import numpy as np
    from footfall.msg.spec import field_table
    h = msg.header
    lines = [f"--- {topic} {h.type} seq={h.seq} stamp_ns={h.stamp_ns} agent={h.agent!r}"
             f"{' (cached)' if replay else ''}"]
    for row in field_table(type(msg)):
        value = getattr(msg, row.name)
        if isinstance(value, np.ndarray):
            text = (np.array2string(value, precision=4, threshold=12, max_line_width=100)
                    .replace("\n", " "))
            text = f"{value.dtype}{list(value.shape)} {text}"
        elif isinstance(value, tuple) and value and hasattr(value[0], "__dataclass_fields__"):
            text = f"[{len(value)} x {type(value[0]).__name__}]"
        else:
            text = repr(value)
        unit = f" {row.spec.unit}" if row.spec.unit and not isinstance(value, (str, tuple)) else ""
        lines.append(f"  {row.name}: {text}{unit}")
    return "\n".join(lines)


# ---------------------------------------------------------------------------------- hz

def _hz(args: argparse.Namespace, bus) -> int:
    import collections
    from footfall.msg import check_topic
    try:
        check_topic(args.topic)
    except ValueError as exc:
        raise ConfigError(str(exc)) from None
    if args.window < 2 or args.period <= 0:
        raise ConfigError("--window must be >= 2 and --period > 0")
    bus.subscribe(args.topic)
    bus.wait_ready(5.0)
    stamps: collections.deque[int] = collections.deque(maxlen=args.window + 1)
    reports = 0
    next_report = time.monotonic() + args.period
    while args.count <= 0 or reports < args.count:
        raw = bus.recv_raw(max(0.0, next_report - time.monotonic()))
        if raw is not None:
            # The transport's receive stamp, not the time this loop got to it: messages that
            # came in while wait_ready was still probing are queued and read back to back, and
            # timing them on reading made a false burst (the first report 4% high at 1 kHz).
            if not raw.replay:
                stamps.append(raw.receive_wall_ns)
            continue
        next_report += args.period
        reports += 1
        print(hz_report(list(stamps)), flush=True)
    return 0


LATE_FRONT_SPREAD = 4.0
"""The window's front counts as late when it lags the line through the back half by more than
this many times the back half's own spread about that line (see hz_report)."""


def _on_time_start(t_s: list[float]) -> int:
    """Index of the first on-time receipt in the window's front half; 0 unless the front is late.

    Receive times can only be late, never early, so a stall (a publisher on a deadline schedule
    catching up, or this receiver or the broker draining a backlog) shows as front receipts above
    the line fitted (least squares, index -> time) through the back half.  The least-late front
    receipt is where the stream is on time again.  Trimmed only when the lag is far beyond the
    back half's own spread, so a steady or an irregular stream keeps its whole window."""
    n = len(t_s) - 1
    half = n // 2
    if half < 2:
        return 0
    back = range(half, n + 1)
    x_mean = (half + n) / 2
    t_mean = sum(t_s[half:]) / len(back)
    slope = (sum((x - x_mean) * (t_s[x] - t_mean) for x in back)
             / sum((x - x_mean) ** 2 for x in back))
    offset = t_mean - slope * x_mean
    residuals = [t_s[x] - offset - slope * x for x in back]
    spread = max(residuals) - min(residuals)
    lag = [t_s[i] - offset - slope * i for i in range(half + 1)]
    first = min(range(half + 1), key=lag.__getitem__)
    return first if lag[0] - lag[first] > LATE_FRONT_SPREAD * spread else 0


def hz_report(stamps_ns: list[int]) -> str:
    """Average rate and interval statistics over the given receive times (ns, oldest first).

    The rate is 1 / the mean interval (as ``rostopic hz``), made tolerant of a late front: a
    window that opens inside a stall's aftermath (the catch-up burst of a publisher on a deadline
    schedule, or a backlog drained by this receiver or the broker) counts from the first on-time
    receipt instead (``_on_time_start``); otherwise it would report the catch-up (1064 Hz for a
    1 kHz stream after a 70 ms stall) instead of the stream's rate.  Bursts inside the window cost
    nothing (the rate depends only on its two ends).  min, max, std dev and window are over the
    whole window."""
    if len(stamps_ns) < 2:
        return "no new messages"
    t_s = [(x - stamps_ns[0]) / 1e9 for x in stamps_ns]
    dts = [b - a for a, b in zip(t_s, t_s[1:])]
    mean = t_s[-1] / len(dts)
    first = _on_time_start(t_s)
    span = t_s[-1] - t_s[first]
    rate = (len(dts) - first) / span if span > 0 else float("inf")
    std = math.sqrt(sum((d - mean) ** 2 for d in dts) / len(dts))
    return (f"average rate: {rate:.3f} Hz  min: {min(dts) * 1e3:.3f} ms  max: {max(dts) * 1e3:.3f} ms"
            f"  std dev: {std * 1e3:.3f} ms  window: {len(dts)}")


# ---------------------------------------------------------------------------------- pub

def _pub(args: argparse.Namespace, bus) -> int:
    from footfall.msg import TYPES_BY_NAME, Header, check_topic, topic_info
    from footfall.msg.jsonform import from_jsonable
    try:
        check_topic(args.topic)
    except ValueError as exc:
        raise ConfigError(str(exc)) from None
    name = args.type[:-3] if args.type.endswith("Msg") else args.type
    cls = TYPES_BY_NAME.get(name)
    if cls is None or not hasattr(cls, "header"):
        known = ", ".join(sorted(n for n, c in TYPES_BY_NAME.items() if hasattr(c, "header")))
        raise ConfigError(f"unknown message type {args.type!r} (known: {known})")
    try:
        body = json.loads(args.json)
    except json.JSONDecodeError as exc:
        raise ConfigError(f"JSON argument: {exc.msg} at line {exc.lineno} column {exc.colno}") from None
    msg = from_jsonable(cls, body)      # InvalidMessage (a FootfallError) names the field
    info = topic_info(args.topic)
    if info is not None and info.type is not cls:
        raise ConfigError(f"topic {args.topic} carries {info.type.WIRE_NAME}, not {cls.WIRE_NAME}")
    latched = bool(info and info.latched)
    bus.subscribe(args.topic)
    bus.wait_ready(5.0)
    period = 1.0 / args.rate if args.rate > 0 else 0.0
    count = max(1, args.count) if args.rate > 0 else 1
    next_t = time.monotonic()
    last = b""
    for seq in range(count):
        while period:      # paced without sleep(): bounded polls, the last millisecond spun
            left = next_t - time.monotonic()
            if left <= 0:
                break
            if left > 0.002 and bus.wait(left - 0.0015):
                bus.recv_nowait()
        next_t += period
        now = time.time_ns()
        header = Header(seq=seq, stamp_ns=now, wall_ns=now, agent=args.agent,
                        frame_id=args.frame_id, latched=latched)
        last = bus.publish(args.topic, msg, header=header)
    # Wait for our own last message to come back: then the broker has it (and cached it).
    deadline = time.monotonic() + 5.0
    while time.monotonic() < deadline:
        raw = bus.recv_raw(max(0.0, deadline - time.monotonic()))
        if raw is not None and raw.payload == last:
            return 0
    raise ConfigError(f"the broker did not echo the message on {args.topic} within 5 s")
