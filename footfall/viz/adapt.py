"""From bus messages and terrain specs to the plain arrays the viewer draws.

The wire orders a frame's points as ``footfall.msg.POINT_NAMES``; the viewer (like frames.json)
uses ``geometry.POINTS``: the permutation is applied here, by name, once.
"""

from __future__ import annotations

import numpy as np

from footfall.core.path import Path2D
from footfall.core.profile import GroundProfile
from footfall.msg import POINT_NAMES, FootstepPlanMsg, GroundProfileMsg, JointFrameMsg, JointFramesMsg
from footfall.viz.geometry import POINTS
from footfall.viz.timeline import Pose
from footfall.viz.walk import StepsView, steps_from_rows

# WIRE_TO_VIEW[i] = index in the wire's points_m of the viewer's point i.
WIRE_TO_VIEW = np.array([POINT_NAMES.index(name) for name in POINTS])
PATH_SAMPLE_M = 0.05


def pose_from_frame(msg: JointFrameMsg) -> Pose:
    return Pose(stamp_ns=int(msg.header.stamp_ns),
                positions_m=np.asarray(msg.points_m, dtype=np.float64)[WIRE_TO_VIEW],
                angles_rad=np.asarray(msg.joint_angles_rad, dtype=np.float64),
                step_index=int(msg.step_index), phase=msg.phase, support=msg.support,
                toe_angles_rad=np.asarray(msg.toe_angles_rad, dtype=np.float64))


def poses_from_block(msg: JointFramesMsg) -> list[Pose]:
    """A block's frames; stamps from the header's stamp plus each frame's offset in ``t_s``."""
    from footfall.msg import PHASES, SUPPORTS
    if len(msg) == 0:
        return []
    base_ns = int(msg.header.stamp_ns) - int(round(float(msg.t_s[0]) * 1e9))
    pts = np.asarray(msg.points_m, dtype=np.float64)[:, WIRE_TO_VIEW]
    toes = np.asarray(msg.toe_angles(), dtype=np.float64)     # zeros for a revision 1 block
    return [Pose(stamp_ns=base_ns + int(round(float(msg.t_s[i]) * 1e9)), positions_m=pts[i],
                 angles_rad=np.asarray(msg.joint_angles_rad[i], dtype=np.float64),
                 step_index=int(msg.step_index[i]), phase=PHASES[int(msg.phase[i])],
                 support=SUPPORTS[int(msg.support[i])], toe_angles_rad=toes[i])
            for i in range(len(msg))]


class PlanAccumulator:
    """One agent's footsteps as the planner publishes them progressively: each message replaces
    the steps from its ``first_index`` on (a replan rewrites the tail)."""

    def __init__(self) -> None:
        self.rows: list[dict] = []
        self.planning_ms: list[float] = []
        self.status = "planning"
        self.plan_id: int | None = None

    def add(self, msg: FootstepPlanMsg) -> StepsView:
        if self.plan_id is not None and msg.plan_id != self.plan_id and msg.first_index == 0:
            self.rows, self.planning_ms = [], []
        self.plan_id = msg.plan_id
        k = min(int(msg.first_index), len(self.rows))
        rows = [{"index": s.index, "foot": s.foot, "x_m": s.x_m, "y_m": s.y_m, "z_m": s.z_m,
                 "yaw_rad": s.yaw_rad, "pitch_rad": s.pitch_rad,
                 "energy_j_per_kg": s.energy_j_per_kg,
                 "swing_control_points_sz": np.asarray(s.swing_control_points_sz)} for s in msg.steps]
        ms = list(np.asarray(msg.planning_ms, dtype=np.float64))
        ms = ms if len(ms) == len(rows) else [float("nan")] * len(rows)
        self.rows = self.rows[:k] + rows
        self.planning_ms = (self.planning_ms + [float("nan")] * k)[:k] + ms
        self.status = msg.status
        return steps_from_rows(self.rows, planning_ms=self.planning_ms, status=self.status,
                               source="planner/footsteps")


def path_xyz(profile_sz: np.ndarray, waypoints_xy: np.ndarray, *, start_s_m: float = 0.0,
             goal_s_m: float | None = None) -> np.ndarray:
    """The walking path in 3-D: the xy polyline sampled every 5 cm with the profile's height
    (the higher side at a riser): (p, 3) metres."""
    path = Path2D(waypoints_xy)
    prof = GroundProfile(profile_sz)
    end = path.length_m if goal_s_m is None or goal_s_m <= start_s_m else min(goal_s_m, path.length_m)
    s = np.arange(max(start_s_m, 0.0), end, PATH_SAMPLE_M)
    s = np.append(s, end) if len(s) == 0 or s[-1] < end else s
    # Keep the corners exact so a sharp turn is drawn sharp.
    s = np.unique(np.concatenate([s, path.corner_s_m()[(path.corner_s_m() > s[0]) & (path.corner_s_m() < s[-1])]]))
    xy = path.point_at(s)
    s_clipped = np.clip(s, prof.s_min_m, prof.s_max_m)
    return np.column_stack([xy, prof.height_max_at(s_clipped)])


def path_from_profile_msg(msg: GroundProfileMsg) -> np.ndarray:
    return path_xyz(msg.vertices_sz, msg.waypoints_xy, start_s_m=msg.start_s_m,
                    goal_s_m=msg.goal_s_m)


class ViewerFeed:
    """Routes decoded bus messages to a viewer (anything with the ``Viewer`` feeding methods).

    Shared by the visualiser node and ``footfall view recording.mcap``; keeps one
    ``PlanAccumulator`` per agent, nothing else (the viewer's buffers are the bounded state).
    """

    def __init__(self, viewer) -> None:
        self.viewer = viewer
        self.plans: dict[str, PlanAccumulator] = {}

    def handle(self, msg: object, *, recv_wall_ns: int | None = None) -> None:
        from footfall.msg import TerrainMeshMsg
        agent = msg.header.agent
        if isinstance(msg, JointFrameMsg):
            lag = (recv_wall_ns - msg.header.wall_ns) / 1e6 if recv_wall_ns and msg.header.wall_ns else float("nan")
            self.viewer.add_pose(agent, pose_from_frame(msg), wall_lag_ms=lag)
        elif isinstance(msg, JointFramesMsg):
            lag = (recv_wall_ns - msg.header.wall_ns) / 1e6 if recv_wall_ns and msg.header.wall_ns else float("nan")
            for pose in poses_from_block(msg):
                self.viewer.add_pose(agent, pose, wall_lag_ms=lag)
        elif isinstance(msg, FootstepPlanMsg):
            steps = self.plans.setdefault(agent, PlanAccumulator()).add(msg)
            self.viewer.set_steps(agent, steps)
        elif isinstance(msg, GroundProfileMsg):
            self.viewer.set_path(agent, path_from_profile_msg(msg))
        elif isinstance(msg, TerrainMeshMsg):
            self.viewer.set_terrain(np.asarray(msg.vertices), np.asarray(msg.faces))
