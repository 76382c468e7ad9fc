"""The header that opens every payload (SPEC §2), and the wire format's version.

Its own module because every message module builds on it (footfall.msg.types, .gait, .system).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from footfall.msg.fields import boolean, i64, text, u64
from footfall.msg.spec import register_struct

WIRE_VERSION = 1
"""The wire format's major version, in every header; a receiver drops any other version."""

AGENT_MAX_LEN = 128


@register_struct
@dataclass(frozen=True, slots=True, kw_only=True)
class Header:
    """First element of every payload: who sent it, when, and what it is."""

    WIRE_NAME: ClassVar[str] = "Header"
    REVISION: ClassVar[int] = 1

    version: int = i64("wire format major version (1)", ge=0, le=255, default=WIRE_VERSION)
    type: str = text("wire name of the body's message type, e.g. JointFrame", max_len=64, default="")
    seq: int = u64("per-publisher, per-topic sequence number, from 0", default=0)
    stamp_ns: int = u64("sim time of the data (clock topic when use_sim_time, else wall)",
                        unit="ns", default=0)
    wall_ns: int = u64("wall-clock time when published (Unix epoch)", unit="ns", default=0)
    agent: str = text("agent id; '' = not agent-specific", max_len=AGENT_MAX_LEN, default="")
    frame_id: str = text("coordinate frame of positions ('world', 'path' = s,z)", max_len=64,
                         default="")
    latched: bool = boolean("the broker keeps the last one per (topic, agent) for late joiners",
                            default=False)


DEFAULT_HEADER = Header()

