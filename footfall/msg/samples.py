"""One deterministic, valid sample of every message type: golden files, round-trip and fuzz tests.

The values are plausible (a 1.75 m body, a two-stair profile, a three-step plan) so that a sample
also reads as an example in ``messages/golden/``.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from footfall.msg.system import BrokerStatsMsg, ClockMsg, DiagnosticMsg, HeartbeatMsg
from footfall.msg.types import (
    JOINT_COUNT, POINT_COUNT, FootstepMsg, FootstepPlanMsg, GroundProfileMsg, Header,
    HumanoidModelMsg, JointFrameMsg, JointFramesMsg, PathRequestMsg, SkeletonMsg, TerrainMeshMsg,
)

SAMPLE_HEADER = Header(seq=7, stamp_ns=1_500_000_000, wall_ns=1_765_000_000_123_456_789,
                       agent="a1", frame_id="world")


def _footstep(i: int) -> FootstepMsg:
    s0, s1 = 0.6 * i, 0.6 * (i + 1)
    return FootstepMsg(
        index=i, foot="left" if i % 2 == 0 else "right", s_m=s1, z_m=0.0, pitch_rad=0.0,
        length_m=0.6, rise_m=0.0, energy_j_per_kg=1.25, lift_off_s_m=s0,
        swing_control_points_sz=np.array([[s0, 0.07], [s0 + 0.2, 0.12], [s1 - 0.2, 0.12], [s1, 0.07]]),
        x_m=s1, y_m=0.095 if i % 2 == 0 else -0.095, yaw_rad=0.0,
    )


def sample(cls: type) -> Any:
    """A valid instance of ``cls`` with ``SAMPLE_HEADER`` (latched where its topic is)."""
    from footfall.msg.topics import TOPICS
    if cls is Header:
        return SAMPLE_HEADER
    latched = any(t.latched for t in TOPICS.values() if t.type is cls)
    h = dataclasses.replace(SAMPLE_HEADER, latched=latched, type=getattr(cls, "WIRE_NAME", ""))
    return _sample(cls, h)


def _sample(cls: type, h: Header) -> Any:
    if cls is Header:
        return h
    if cls is FootstepMsg:
        return _footstep(0)
    if cls is HumanoidModelMsg:
        return HumanoidModelMsg(
            header=h, name="default", height_m=1.75, thigh_m=0.43, shank_m=0.43, ankle_height_m=0.07,
            heel_m=0.045, toe_m=0.22, hip_width_m=0.19, thigh_mass_fraction=0.1,
            shank_mass_fraction=0.0465, foot_mass_fraction=0.0145,
            hip_min_rad=math.radians(-30), hip_max_rad=math.radians(100), knee_min_rad=0.0,
            knee_max_rad=math.radians(120), ankle_min_rad=math.radians(-40),
            ankle_max_rad=math.radians(25), joint_speed_max_rad_s=15.0, ball_m=0.15,
            toe_min_rad=math.radians(-30), toe_max_rad=math.radians(70))
    if cls is PathRequestMsg:
        return PathRequestMsg(header=h, waypoints_xy=np.array([[0.0, 0.0], [3.0, 0.0], [3.0, 2.0]]),
                              terrain="stairs_up", start_s_m=0.0, goal_s_m=4.5, request_id=3)
    if cls is TerrainMeshMsg:
        v = np.array([[0, -1, 0], [4, -1, 0], [4, 1, 0], [0, 1, 0]], dtype=np.float32)
        return TerrainMeshMsg(header=h, name="flat", vertices=v,
                              faces=np.array([[0, 1, 2], [0, 2, 3]], dtype=np.uint32))
    if cls is GroundProfileMsg:
        return GroundProfileMsg(
            header=h, vertices_sz=np.array([[0, 0], [1, 0], [1, 0.17], [1.3, 0.17], [1.3, 0.34], [3, 0.34]]),
            waypoints_xy=np.array([[0.0, 0.0], [3.0, 0.0]]), start_s_m=0.0, goal_s_m=3.0,
            terrain="stairs_up", request_id=3)
    if cls is FootstepPlanMsg:
        steps = tuple(_footstep(i) for i in range(3))
        return FootstepPlanMsg(
            header=h, status="planning", reason="", goal_s_m=3.0, reached_s_m=1.8,
            initial_left_s_m=0.0, initial_right_s_m=0.0, initial_z_m=0.0, steps=steps,
            planning_ms=np.array([0.4, 0.3, 0.35]), efficiency_m_kg_per_j=0.48, planner_kind="bfp",
            planner_horizon=4, planner_levels=13, plan_id=3, revision=0, first_index=0)
    if cls is SkeletonMsg:
        names = ("sacroiliac", "l_hip", "l_knee", "l_ankle", "r_hip", "r_knee", "r_ankle",
                 "l_metatarsophalangeal", "r_metatarsophalangeal")
        offsets = np.array([[0, 0, 0], [0, 0.095, -0.05], [0, 0, -0.43], [0, 0, -0.43],
                            [0, -0.095, -0.05], [0, 0, -0.43], [0, 0, -0.43],
                            [0.15, 0, -0.07], [0.15, 0, -0.07]], dtype=np.float64)
        return SkeletonMsg(header=h, joint_names=names, parents=(-1, 0, 1, 2, 0, 4, 5, 3, 6), offsets_m=offsets)
    if cls is JointFrameMsg:
        pts = np.linspace(0.0, 1.0, POINT_COUNT * 3).reshape(POINT_COUNT, 3)
        return JointFrameMsg(
            header=h, t_s=0.25, step_index=1, phase="T2", support="double",
            pelvis_position_m=np.array([0.5, 0.0, 0.92]), pelvis_rpy_rad=np.array([0.0, 0.02, 0.0]),
            joint_angles_rad=np.linspace(-0.2, 0.4, JOINT_COUNT), points_m=pts,
            toe_angles_rad=np.array([0.35, 0.0]))
    if cls is JointFramesMsg:
        n = 4
        return JointFramesMsg(
            header=h, t_s=np.arange(n) / 60.0, step_index=np.array([0, 0, 1, 1], dtype=np.int32),
            phase=np.array([1, 2, 3, 1], dtype=np.uint8), support=np.array([1, 0, 2, 2], dtype=np.uint8),
            pelvis_position_m=np.tile([0.5, 0.0, 0.92], (n, 1)), pelvis_rpy_rad=np.zeros((n, 3)),
            joint_angles_rad=np.tile(np.linspace(-0.2, 0.4, JOINT_COUNT), (n, 1)),
            points_m=np.tile(np.linspace(0.0, 1.0, POINT_COUNT * 3).reshape(POINT_COUNT, 3), (n, 1, 1)),
            toe_angles_rad=np.array([[0.0, 0.1], [0.0, 0.3], [0.0, 0.0], [0.2, 0.0]]))
    if cls is DiagnosticMsg:
        return DiagnosticMsg(header=h, level="warning", node="footstep_planner", topic="terrain/profile",
                             field="vertices_sz", reason="dropped: element 3 is not finite", count=1)
    if cls is HeartbeatMsg:
        return HeartbeatMsg(header=h, node="terrain", state="ready", pid=4242, uptime_s=12.5,
                            received=10, published=3, dropped=1, handler_errors=0, timer_late=0,
                            publishes=("terrain/mesh", "terrain/profile"), subscribes=("nav/path",))
    if cls is ClockMsg:
        return ClockMsg(header=h, stamp_ns=1_500_000_000)
    if cls is BrokerStatsMsg:
        return BrokerStatsMsg(
            header=h, topics=("gait/frames", "terrain/mesh"), types=("JointFrame", "TerrainMesh"),
            messages=np.array([1200, 1], dtype=np.uint64), bytes=np.array([792000, 4096], dtype=np.uint64),
            rate_hz=np.array([60.0, 0.0]), latched=np.array([0, 1], dtype=np.uint8),
            cached=np.array([0, 1], dtype=np.uint32), malformed=0, uptime_s=20.0, capture_dropped=3)
    raise KeyError(f"no sample for {cls.__name__}")
