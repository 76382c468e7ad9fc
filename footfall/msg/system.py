"""The system messages every node and the broker speak: diagnostics, heartbeats, sim clock, broker counters.

Same rules as footfall.msg.types (one frozen dataclass per type, validated on decode).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from footfall.msg.fields import array, f64, i64, items, text, u64
from footfall.msg.spec import cross_check, register_struct
from footfall.msg.types import DEFAULT_HEADER, Header

DIAGNOSTIC_LEVELS: tuple[str, ...] = ("debug", "info", "warning", "error")
NODE_STATES: tuple[str, ...] = ("starting", "ready", "stopping")


@register_struct
@dataclass(frozen=True, slots=True, kw_only=True)
class DiagnosticMsg:
    """A problem a node noticed, reported once per cause (diagnostics, stream)."""

    WIRE_NAME: ClassVar[str] = "Diagnostic"
    REVISION: ClassVar[int] = 1
    header: Header = DEFAULT_HEADER

    level: str = text(enum=DIAGNOSTIC_LEVELS)
    node: str = text("reporting node")
    topic: str = text("topic concerned, '' if none", default="")
    field: str = text("field concerned (dotted path), '' if none", default="")
    reason: str = text(max_len=1024)
    count: int = u64("occurrences of this cause so far", default=1)


@register_struct
@dataclass(frozen=True, slots=True, kw_only=True)
class HeartbeatMsg:
    """A node is alive (heartbeat, stream); ``state = ready`` once its subscriptions are live."""

    WIRE_NAME: ClassVar[str] = "Heartbeat"
    REVISION: ClassVar[int] = 1
    header: Header = DEFAULT_HEADER

    node: str = text()
    state: str = text(enum=NODE_STATES)
    pid: int = i64(ge=0, le=2**31, default=0)
    uptime_s: float = f64(unit="s", ge=0.0)
    received: int = u64("messages handled", default=0)
    published: int = u64(default=0)
    dropped: int = u64("messages that failed to decode or validate", default=0)
    handler_errors: int = u64("handler exceptions caught", default=0)
    timer_late: int = u64("timer ticks that fired late", default=0)
    publishes: tuple[str, ...] = items("str", "resolved topics it publishes", max_len=256)
    subscribes: tuple[str, ...] = items("str", "resolved topics it subscribes to", max_len=256)


@register_struct
@dataclass(frozen=True, slots=True, kw_only=True)
class ClockMsg:
    """Sim time (clock, stream): nodes with use_sim_time read their time from here."""

    WIRE_NAME: ClassVar[str] = "Clock"
    REVISION: ClassVar[int] = 1
    header: Header = DEFAULT_HEADER

    stamp_ns: int = u64("current sim time", unit="ns")


@register_struct
@dataclass(frozen=True, slots=True, kw_only=True)
class BrokerStatsMsg:
    """The broker's counters (broker/stats, sent every second and at once to a new subscriber)."""

    WIRE_NAME: ClassVar[str] = "BrokerStats"
    REVISION: ClassVar[int] = 2
    header: Header = DEFAULT_HEADER

    topics: tuple[str, ...] = items("str", "every topic seen")
    types: tuple[str, ...] = items("str", "header type of each topic's first message")
    messages: np.ndarray = array("messages forwarded per topic", dtypes=("<u8",), shape=(None,))
    bytes: np.ndarray = array("payload bytes per topic", dtypes=("<u8",), shape=(None,), unit="B")
    rate_hz: np.ndarray = array("messages per second over the last period", shape=(None,),
                                unit="Hz")
    latched: np.ndarray = array("1 = latched", dtypes=("|u1",), shape=(None,))
    cached: np.ndarray = array("agents in the last-value cache", dtypes=("<u4",), shape=(None,))
    malformed: int = u64("frames not of the form [topic, payload]", default=0)
    uptime_s: float = f64(unit="s", ge=0.0, default=0.0)
    capture_dropped: int = u64("frames forwarded but missed by the counters and cache (their copy "
                               "queue was full; a lower bound)", default=0)

    def check(self) -> None:
        n = len(self.topics)
        for name in ("types", "messages", "bytes", "rate_hz", "latched", "cached"):
            cross_check(len(getattr(self, name)) == n, name, "shape", f"needs {n} entries")
