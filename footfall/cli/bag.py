"""``footfall bag info|cat``: look inside a recording (docs/recording.md)."""

from __future__ import annotations

import argparse
import datetime as dt
import json
import sys

from footfall.errors import FootfallError
from footfall.recording.decode import decode_payload
from footfall.recording.info import BagInfo, read_info
from footfall.recording.reader import BagScanner


def configure(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="bag_command", metavar="{info,cat}", required=True)
    info = sub.add_parser("info", help="topics, types, counts, duration, rates, closed cleanly")
    info.add_argument("file", help="an MCAP recording")
    info.add_argument("--json", action="store_true", help="print the summary as JSON")
    cat = sub.add_parser("cat", help="print the messages of a topic, decoded")
    cat.add_argument("file", help="an MCAP recording")
    cat.add_argument("--topic", action="append", dest="topics", metavar="T",
                     help="a topic to print (repeatable; default every topic)")
    cat.add_argument("--json", action="store_true",
                     help="one JSON object a line: topic, log_time_ns, publish_time_ns, message")
    cat.add_argument("--limit", type=int, default=None, metavar="N", help="stop after N messages")


def _stamp(ns: int) -> str:
    return dt.datetime.fromtimestamp(ns / 1e9, tz=dt.timezone.utc).isoformat(timespec="milliseconds")


def format_info(info: BagInfo) -> str:
    lines = [
        f"path:      {info.path}",
        f"size:      {info.size_bytes} bytes, {info.chunk_count} chunks",
        f"closed:    {'cleanly' if info.closed_cleanly else 'NOT closed cleanly (recorder stopped abruptly; read up to the last flushed chunk)'}",
    ]
    if info.unreadable_tail_bytes:
        lines.append(f"tail:      {info.unreadable_tail_bytes} bytes after the last complete record were not readable")
    lines.append(f"library:   {info.library or '?'}")
    lines.append(f"messages:  {info.message_count}")
    if info.message_count:
        lines.append(f"start:     {_stamp(info.start_ns)}")
        lines.append(f"end:       {_stamp(info.end_ns)}")
    lines.append(f"duration:  {info.duration_s:.3f} s")
    if info.topics:
        width = max(len(t.topic) for t in info.topics)
        twidth = max(len(t.type_name or "-") for t in info.topics)
        lines.append("topics:")
        for t in info.topics:
            lines.append(f"  {t.topic:<{width}}  {t.type_name or '-':<{twidth}}  {t.message_count:>9} msgs"
                         f"  {t.rate_hz:>10.2f} Hz  {t.payload_bytes:>11} bytes")
    return "\n".join(lines)


def info_json(info: BagInfo) -> dict:
    return {
        "path": info.path, "size_bytes": info.size_bytes, "closed_cleanly": info.closed_cleanly,
        "unreadable_tail_bytes": info.unreadable_tail_bytes, "library": info.library,
        "chunk_count": info.chunk_count, "message_count": info.message_count,
        "start_ns": info.start_ns, "end_ns": info.end_ns, "duration_s": info.duration_s,
        "topics": [{"topic": t.topic, "type": t.type_name, "message_count": t.message_count,
                    "payload_bytes": t.payload_bytes, "rate_hz": t.rate_hz} for t in info.topics],
    }


def _cat(args: argparse.Namespace) -> int:
    topics = set(args.topics) if args.topics else None
    scanner = BagScanner(args.file)
    shown = 0
    seen_topics: set[str] = set()
    for message in scanner.messages():
        seen_topics.add(message.topic)
        if topics is not None and message.topic not in topics:
            continue
        if args.limit is not None and shown >= args.limit:
            break
        try:
            body = decode_payload(message.topic, message.payload)
        except FootfallError as exc:
            body = {"$undecodable": str(exc)}
        if args.json:
            print(json.dumps({"topic": message.topic, "log_time_ns": message.log_time_ns,
                              "publish_time_ns": message.publish_time_ns, "message": body}))
        else:
            print(f"--- {message.topic} @ {message.log_time_ns} (stamp {message.publish_time_ns})")
            print(json.dumps(body, indent=2))
        shown += 1
    if topics is not None:
        missing = sorted(topics - {c.topic for c in scanner.state.channels.values()})
        if missing:
            known = ", ".join(sorted(c.topic for c in scanner.state.channels.values())) or "none"
            raise FootfallError(f"{args.file}: no topic {', '.join(missing)} (topics: {known})")
    return 0


def run(args: argparse.Namespace) -> int:
    try:
        if args.bag_command == "info":
            info = read_info(args.file)
            print(json.dumps(info_json(info), indent=2) if args.json else format_info(info))
            return 0
        return _cat(args)
    except BrokenPipeError:
        # `footfall bag cat x.mcap | head` is normal use, not an error.
        sys.stderr.close()
        return 0
