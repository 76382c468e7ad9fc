"""What a recording holds: topics, types, counts, duration, rates, and whether it was closed.

Computed by streaming the whole file (``reader.BagScanner``), so it is the same for a file that
was closed cleanly and one whose recorder was killed.
"""

from __future__ import annotations

import dataclasses
import os

from footfall.recording.reader import BagChannel, BagScanner


@dataclasses.dataclass(frozen=True, slots=True, kw_only=True)
class TopicStats:
    """One topic of a recording.  Times are receive (log) times, ns."""

    topic: str
    type_name: str
    message_count: int
    payload_bytes: int
    first_ns: int
    last_ns: int

    @property
    def rate_hz(self) -> float:
        """Mean rate between the first and last message (0 for fewer than two)."""
        span_ns = self.last_ns - self.first_ns
        return (self.message_count - 1) * 1e9 / span_ns if self.message_count > 1 and span_ns > 0 else 0.0


@dataclasses.dataclass(frozen=True, slots=True, kw_only=True)
class BagInfo:
    """Summary of one recording (``footfall bag info``)."""

    path: str
    size_bytes: int
    closed_cleanly: bool
    unreadable_tail_bytes: int
    library: str
    profile: str
    chunk_count: int
    topics: tuple[TopicStats, ...]
    metadata: dict[str, dict[str, str]]

    @property
    def message_count(self) -> int:
        return sum(t.message_count for t in self.topics)

    @property
    def start_ns(self) -> int:
        return min((t.first_ns for t in self.topics if t.message_count), default=0)

    @property
    def end_ns(self) -> int:
        return max((t.last_ns for t in self.topics if t.message_count), default=0)

    @property
    def duration_s(self) -> float:
        return (self.end_ns - self.start_ns) / 1e9


def _type_of(channel: BagChannel) -> str:
    return channel.schema_name or channel.metadata.get("type", "")


def read_info(path: str | os.PathLike) -> BagInfo:
    """Stream ``path`` and summarise it.  Raises ``ConfigError`` on a corrupted file."""
    scanner = BagScanner(path)
    counts: dict[str, list[int]] = {}
    types: dict[str, str] = {}
    for message in scanner.messages():
        entry = counts.get(message.topic)
        if entry is None:
            counts[message.topic] = [1, len(message.payload), message.log_time_ns, message.log_time_ns]
            types[message.topic] = _type_of(message.channel)
            continue
        entry[0] += 1
        entry[1] += len(message.payload)
        entry[2] = min(entry[2], message.log_time_ns)
        entry[3] = max(entry[3], message.log_time_ns)
    state = scanner.state
    # Channels registered but never used still belong in the listing.
    for channel in state.channels.values():
        if channel.topic not in counts:
            counts[channel.topic] = [0, 0, 0, 0]
            types[channel.topic] = _type_of(channel)
    topics = tuple(
        TopicStats(topic=topic, type_name=types[topic], message_count=c[0], payload_bytes=c[1],
                   first_ns=c[2], last_ns=c[3])
        for topic, c in sorted(counts.items())
    )
    return BagInfo(
        path=scanner.path, size_bytes=state.size_bytes, closed_cleanly=state.closed_cleanly,
        unreadable_tail_bytes=state.size_bytes - state.readable_bytes, library=state.library,
        profile=state.profile, chunk_count=state.chunk_count, topics=topics,
        metadata=state.metadata,
    )
