"""The visualiser node's handlers and timer through the real runner on a fake bus (no sockets),
with a real viser server on a free port."""

import numpy as np

from browser_helpers import real_walk
from footfall.bus.codec import encode
from footfall.bus.fake import NodeHarness
from footfall.msg import (
    POINT_NAMES, FootstepPlanMsg, GroundProfileMsg, Header, JointFrameMsg,
    TerrainMeshMsg,
)
from footfall.viz.geometry import POINTS
from footfall.nodes.visualiser import VisualiserNode


def _frame(pose, view_to_wire):
    return JointFrameMsg(t_s=pose.stamp_ns / 1e9, step_index=pose.step_index, phase=pose.phase,
                         support=pose.support, pelvis_position_m=pose.positions_m[0],
                         pelvis_rpy_rad=np.zeros(3), joint_angles_rad=pose.angles_rad,
                         points_m=np.ascontiguousarray(pose.positions_m[view_to_wire]),
                         toe_angles_rad=pose.toe_angles_rad)


def test_node_feeds_the_viewer_and_publishes_requests(tmp_path):
    spec, plan, _, walk = real_walk("upstairs")
    # sched_idle off: in-process, SCHED_IDLE would lower every thread of pytest itself (the
    # node process's policy is checked in test_live_pipeline.py)
    h = NodeHarness(VisualiserNode, params={"port": 0, "stats_out": str(tmp_path / "s.json"),
                                            "sched_idle": False},
                    strict=False).start()
    node = h.node
    try:
        h.feed("terrain/mesh", TerrainMeshMsg(name="upstairs",
                                             vertices=np.asarray(walk.terrain_vertices_m, "<f8"),
                                             faces=np.asarray(walk.terrain_faces, "<u4")), latched=True)
        h.feed("terrain/profile", GroundProfileMsg(
            vertices_sz=np.asarray(spec.profile.vertices_sz, "<f8"),
            waypoints_xy=np.asarray(spec.path.waypoints_xy, "<f8"),
            start_s_m=spec.start_s_m, goal_s_m=spec.goal_s_m), agent="a0", latched=True)
        h.feed("planner/footsteps", FootstepPlanMsg.from_core(plan), agent="a0", latched=True)
        view_to_wire = np.array([POINTS.index(n) for n in POINT_NAMES])
        for k, pose in enumerate(walk.poses[:120]):
            h.feed("gait/frames", _frame(pose, view_to_wire), agent="a0", seq=k,
                   stamp_ns=10**9 + pose.stamp_ns)
        state = node.viewer.agents["a0"]
        assert len(state.track) == 120 and len(state.steps) == len(plan.steps)
        assert state.path_xyz_m[0, :2].tolist() == [spec.start_s_m, 0.0]
        assert np.allclose(state.track.pose(119).positions_m, walk.poses[119].positions_m)

        # a bad frame (NaN point) is dropped and reported; the node keeps running
        bad = _frame(walk.poses[120], view_to_wire)
        payload = encode(bad, header=Header(agent="a0", stamp_ns=2 * 10**9, wall_ns=1))
        h.feed_raw("gait/frames", payload.replace(np.float64(walk.poses[120].positions_m[0, 0]).tobytes(),
                                                  np.float64("nan").tobytes()))
        assert len(state.track) == 120
        assert any("gait/frames" in d.topic for d in h.diagnostics())

        # a goal from the page and a scenario pick become nav/path on the next timer tick
        assert node.viewer.request_goal(np.array([2.0, 0.1]))
        node.viewer.on_scenario("flat")
        assert h.published("nav/path") == []          # not from the viser thread: queued
        h.advance(0.06)
        sent = h.published("nav/path")
        assert [m.header.agent for m in sent] == ["a0", "a0"]
        assert np.allclose(sent[0].waypoints_xy[-1], [2.0, 0.1])
        assert np.allclose(sent[0].waypoints_xy[0], walk.poses[119].positions_m[0, :2])
        assert sent[1].terrain == "flat" and sent[1].goal_s_m > sent[1].start_s_m
        assert sent[0].request_id < sent[1].request_id
    finally:
        h.stop()
    stats = (tmp_path / "s.json").read_text()
    assert '"frames": 120' in stats
