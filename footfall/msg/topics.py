"""The topic table: every well-known topic, its message type, latched or stream, who talks on it.

``messages/README.md`` and ``messages/topics.json`` are written from this table
(``python -m footfall.msg.schema --write``) and a test checks they agree.

Latched topics carry state (the terrain, a plan, the body): the broker keeps the last message per
(topic, agent) and hands it to every subscriber that joins later.  Stream topics carry events and
samples and are never cached.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from footfall.msg.system import BrokerStatsMsg, ClockMsg, DiagnosticMsg, HeartbeatMsg
from footfall.msg.types import (
    FootstepPlanMsg, GroundProfileMsg, HumanoidModelMsg, JointFrameMsg, JointFramesMsg,
    PathRequestMsg, SkeletonMsg, TerrainMeshMsg,
)

TOPIC_MAX_LEN = 200
_TOPIC_RE = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_./-]*\Z")


@dataclass(frozen=True, slots=True, kw_only=True)
class TopicInfo:
    name: str
    type: type
    latched: bool
    publishers: tuple[str, ...]
    subscribers: tuple[str, ...]
    doc: str = ""


def _t(name: str, type_: type, latched: bool, pubs: str, subs: str, doc: str) -> TopicInfo:
    return TopicInfo(name=name, type=type_, latched=latched, publishers=tuple(pubs.split()),
                     subscribers=tuple(subs.split()), doc=doc)


TOPICS: dict[str, TopicInfo] = {t.name: t for t in (
    _t("nav/path", PathRequestMsg, False, "visualiser agents", "terrain",
       "walk requests, one per agent"),
    _t("terrain/mesh", TerrainMeshMsg, True, "terrain", "visualiser",
       "the terrain surface"),
    _t("terrain/profile", GroundProfileMsg, True, "terrain", "footstep_planner gait_generator visualiser",
       "ground profile along each agent's path"),
    _t("planner/footsteps", FootstepPlanMsg, True, "footstep_planner", "gait_generator visualiser",
       "footstep plan of each agent, published progressively"),
    _t("humanoid/model", HumanoidModelMsg, True, "gait_generator", "footstep_planner visualiser",
       "the body of each agent"),
    _t("gait/skeleton", SkeletonMsg, True, "gait_generator", "visualiser",
       "joint hierarchy of each agent"),
    _t("gait/frames", JointFrameMsg, False, "gait_generator", "visualiser recorder",
       "joint frames paced at real time"),
    _t("gait/progress", JointFrameMsg, False, "gait_generator", "footstep_planner",
       "the latest frame of each agent, for replanning from the current stance"),
    _t("gait/frames_batch", JointFramesMsg, False, "gait_generator", "visualiser recorder",
       "blocks of joint frames (as-fast-as-possible mode)"),
    _t("diagnostics", DiagnosticMsg, False, "every_node", "launcher visualiser",
       "problems, once per cause"),
    _t("heartbeat", HeartbeatMsg, False, "every_node", "launcher",
       "liveness and counters, every heartbeat_period_s and on ready/stop"),
    _t("clock", ClockMsg, False, "replay", "nodes_with_use_sim_time",
       "sim time"),
    _t("broker/stats", BrokerStatsMsg, False, "broker", "footfall_topic_list",
       "per-topic counters, every second and at once on subscribe"),
)}

LATCHED_TOPICS: frozenset[str] = frozenset(n for n, t in TOPICS.items() if t.latched)

# The runtime's own topics are global: namespaces do not apply to them.
SYSTEM_TOPICS: frozenset[str] = frozenset({"diagnostics", "heartbeat", "clock", "broker/stats"})


def check_topic(name: object) -> str:
    """A valid wire topic name (ASCII letters, digits, ``_ . / -``; no NUL) or ``ValueError``."""
    if not isinstance(name, str) or not name or len(name) > TOPIC_MAX_LEN or not _TOPIC_RE.match(name):
        raise ValueError(f"invalid topic name {name!r} (letters, digits, '_./-', at most "
                         f"{TOPIC_MAX_LEN} characters, not starting with '/', '.' or '-')")
    return name


def topic_info(name: str) -> TopicInfo | None:
    """The table entry of ``name``, also for a namespaced name (``ns/terrain/profile``)."""
    info = TOPICS.get(name)
    if info is not None:
        return info
    parts = name.split("/")
    for i in range(1, len(parts)):
        info = TOPICS.get("/".join(parts[i:]))
        if info is not None:
            return info
    return None
