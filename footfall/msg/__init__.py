"""footfall's message types and topic table (the Python side of the contract in ``messages/``).

    from footfall.msg import JointFrameMsg, Header, TOPICS
"""

from footfall.msg.fields import frozen_array
from footfall.msg.spec import InvalidMessage
from footfall.msg.system import (
    DIAGNOSTIC_LEVELS, NODE_STATES, BrokerStatsMsg, ClockMsg, DiagnosticMsg, HeartbeatMsg,
)
from footfall.msg.topics import (
    LATCHED_TOPICS, SYSTEM_TOPICS, TOPICS, TopicInfo, check_topic, topic_info,
)
from footfall.msg.types import (
    DEFAULT_HEADER, FEET, JOINT_COUNT, PHASES, PLAN_STATUSES, PLANNER_KINDS, POINT_COUNT,
    POINT_NAMES, SUPPORTS, WIRE_VERSION, FootstepMsg, FootstepPlanMsg, GroundProfileMsg, Header,
    HumanoidModelMsg, JointFrameMsg, JointFramesMsg, PathRequestMsg, SkeletonMsg, TerrainMeshMsg,
)

MESSAGE_TYPES: tuple[type, ...] = (
    HumanoidModelMsg, PathRequestMsg, TerrainMeshMsg, GroundProfileMsg, FootstepPlanMsg,
    SkeletonMsg, JointFrameMsg, JointFramesMsg, DiagnosticMsg, HeartbeatMsg, ClockMsg,
    BrokerStatsMsg,
)
"""Every type that travels as a payload (Header and Footstep are structs inside them)."""

STRUCT_TYPES: tuple[type, ...] = (Header, FootstepMsg)

TYPES_BY_NAME: dict[str, type] = {cls.WIRE_NAME: cls for cls in (*MESSAGE_TYPES, *STRUCT_TYPES)}

__all__ = [
    "BrokerStatsMsg", "ClockMsg", "DEFAULT_HEADER", "DIAGNOSTIC_LEVELS", "DiagnosticMsg", "FEET",
    "FootstepMsg", "FootstepPlanMsg", "GroundProfileMsg", "Header", "HeartbeatMsg",
    "HumanoidModelMsg", "InvalidMessage", "JOINT_COUNT", "JointFrameMsg", "JointFramesMsg",
    "LATCHED_TOPICS", "MESSAGE_TYPES", "NODE_STATES", "PHASES", "PLAN_STATUSES", "PLANNER_KINDS",
    "POINT_COUNT", "POINT_NAMES", "PathRequestMsg", "STRUCT_TYPES", "SUPPORTS", "SYSTEM_TOPICS",
    "SkeletonMsg", "TOPICS", "TYPES_BY_NAME", "TerrainMeshMsg", "TopicInfo", "WIRE_VERSION",
    "check_topic", "frozen_array", "topic_info",
]
