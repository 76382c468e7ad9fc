"""The live viewer without a browser: rate limiting, bounded buffers, requests, message adapters,
recordings. Real viser servers on free loopback ports, real MCAP files."""

import subprocess
import sys

import numpy as np
import pytest

from browser_helpers import real_walk, record_walk
from footfall.msg import POINT_NAMES, FootstepMsg, FootstepPlanMsg, Header, JointFrameMsg
from footfall.viz.adapt import PlanAccumulator, pose_from_frame
from footfall.viz.files import walk_from_recording
from footfall.viz.geometry import POINTS
from footfall.viz.timeline import Pose
from footfall.viz.viewer import Viewer


@pytest.fixture()
def viewer():
    v = Viewer(port=0, gui=False, track_capacity=200)
    try:
        yield v
    finally:
        v.close()


def _pose(k, rng):
    return Pose(stamp_ns=k * 16_666_667, positions_m=rng.normal(size=(11, 3)),
                angles_rad=rng.normal(size=7), step_index=k // 30)


def test_at_most_one_skeleton_update_per_agent_per_tick(viewer):
    rng = np.random.default_rng(10)
    for k in range(500):
        for agent in ("a", "b", "c"):
            viewer.add_pose(agent, _pose(k, rng))
    assert viewer.frames_received() == 1500
    assert all(len(s.track) == 200 for s in viewer.agents.values())   # bounded
    viewer.tick(1 / 30)
    assert viewer.updates_sent == 3
    viewer.tick(1 / 30)
    assert viewer.updates_sent == 3           # nothing new: nothing sent
    viewer.add_pose("b", _pose(500, rng))
    viewer.tick(1 / 30)
    assert viewer.updates_sent == 4
    assert viewer.wait_for_frames(1501, timeout_s=0.1)
    assert not viewer.wait_for_frames(1502, timeout_s=0.05)


def test_a_crowd_tick_is_one_skeleton_node_and_plan_bursts_are_coalesced_and_capped(viewer):
    from footfall.viz import viewer as vmod
    rng = np.random.default_rng(13)
    _, plan, _, walk = real_walk("flat")
    agents = [f"c{k}" for k in range(2 * vmod.MAX_REBUILDS_PER_TICK + 1)]
    for agent in agents:
        for _ in range(4):                     # a planner's pieces arriving one after another
            viewer.set_steps(agent, walk.steps)
        viewer.add_pose(agent, _pose(0, rng))
    viewer.tick(1 / 30)
    # every skeleton in one bones node: 11 segments per agent
    assert viewer.layer._skel_order == tuple(agents)
    assert len(viewer.layer._legs.points) == 11 * len(agents)
    drawn = [a for a in agents if a in viewer.layer._steps]
    assert len(drawn) == vmod.MAX_REBUILDS_PER_TICK and viewer.deferred > 0
    ticks = 1
    while len(viewer.layer._steps) < len(agents):
        viewer.tick(1 / 30)
        ticks += 1
        assert ticks <= len(agents)
    # a plan update right after a rebuild waits STEPS_MIN_INTERVAL_S (coalesced, not dropped)
    first = agents[0]
    handle = viewer.layer._steps[first]
    viewer.set_steps(first, walk.steps)
    viewer.tick(1 / 30)
    assert viewer.layer._steps[first] is handle and viewer.agents[first].steps_dirty
    viewer.agents[first].steps_drawn_s -= vmod.STEPS_MIN_INTERVAL_S   # as if that time passed
    viewer.tick(1 / 30)
    assert viewer.layer._steps[first] is not handle and not viewer.agents[first].steps_dirty


def test_ticks_are_spaced_out_past_the_cpu_budget(viewer):
    assert viewer.period_s() == pytest.approx(1 / viewer.display_hz)
    viewer.tick_cpu_s = 4 * viewer.cpu_budget / viewer.display_hz     # ticks cost 4x the budget
    assert viewer.period_s() == pytest.approx(4 / viewer.display_hz)
    with pytest.raises(ValueError, match="cpu_budget"):
        Viewer(port=0, gui=False, cpu_budget=0.0)


def test_scrubbing_shows_the_buffered_past(viewer):
    rng = np.random.default_rng(11)
    for k in range(100):
        viewer.add_pose("a", _pose(k, rng))
    viewer.tick(0.0)
    newest = viewer.agents["a"].shown_stamp_ns
    viewer.playback.scrub(viewer.agents["a"].track.stamp(10))
    viewer.tick(0.5)
    assert viewer.agents["a"].shown_stamp_ns == viewer.agents["a"].track.stamp(10) < newest
    viewer.playback.play()
    viewer.tick(0.101)                        # 0.101 s at 1x: 6 frames (16.7 ms) later
    assert viewer.agents["a"].shown_stamp_ns == viewer.agents["a"].track.stamp(16)


def test_goal_request_goes_from_the_pelvis_to_the_goal():
    got = []
    v = Viewer(port=0, gui=False, on_path_request=lambda agent, wp: got.append((agent, wp)))
    try:
        assert v.request_goal(np.array([3.0, 1.0])) is False      # no agent yet
        rng = np.random.default_rng(12)
        pose = _pose(0, rng)
        v.add_pose("a7", pose)
        assert v.request_goal(np.array([3.0, 1.0])) is True
    finally:
        v.close()
    assert got[0][0] == "a7"
    assert np.allclose(got[0][1], [pose.positions_m[0, :2], [3.0, 1.0]])


def test_wire_points_are_reordered_by_name():
    rng = np.random.default_rng(13)
    wire = rng.normal(size=(11, 3))
    msg = JointFrameMsg(header=Header(stamp_ns=5), t_s=0.0, step_index=0, phase="T2",
                        support="left", pelvis_position_m=wire[POINT_NAMES.index("pelvis")],
                        pelvis_rpy_rad=np.zeros(3), joint_angles_rad=np.zeros(7), points_m=wire)
    pose = pose_from_frame(msg)
    for name in POINTS:
        assert np.array_equal(pose.positions_m[POINTS.index(name)], wire[POINT_NAMES.index(name)])
    assert pose.phase == "T2" and pose.support == "left" and pose.stamp_ns == 5


def _step(i, energy):
    return FootstepMsg(index=i, foot="left" if i % 2 == 0 else "right", s_m=0.6 * i, z_m=0.0,
                       pitch_rad=0.0, length_m=0.6, rise_m=0.0, energy_j_per_kg=energy,
                       lift_off_s_m=0.6 * i - 1.2, swing_control_points_sz=np.zeros((4, 2)),
                       x_m=0.6 * i)


def _plan(steps, first, status="planning", plan_id=1):
    return FootstepPlanMsg(status=status, goal_s_m=5.0, reached_s_m=1.0, initial_left_s_m=0.0,
                           initial_right_s_m=0.0, steps=tuple(steps), first_index=first,
                           planning_ms=np.ones(len(steps)), plan_id=plan_id)


def test_progressive_plans_replace_from_their_first_index():
    acc = PlanAccumulator()
    view = acc.add(_plan([_step(i, 1.0) for i in range(3)], 0))
    assert len(view) == 3
    view = acc.add(_plan([_step(2, 9.0), _step(3, 9.0)], 2, status="complete"))
    assert view.index.tolist() == [0, 1, 2, 3] and view.energy_j_per_kg.tolist() == [1, 1, 9, 9]
    assert view.status == "complete"
    view = acc.add(_plan([_step(0, 4.0)], 0, plan_id=2))      # a new request starts afresh
    assert view.index.tolist() == [0] and view.energy_j_per_kg.tolist() == [4.0]


def test_a_recording_becomes_a_walk_and_a_static_page(tmp_path):
    _, _, _, walk = real_walk("upstairs")
    rec = tmp_path / "run.mcap"
    record_walk(rec, walk)
    back = walk_from_recording(rec)
    assert back.agent == "a0" and len(back.poses) == len(walk.poses)
    assert np.allclose(back.poses[-1].positions_m, walk.poses[-1].positions_m)
    assert back.terrain_faces.shape == walk.terrain_faces.shape
    out = tmp_path / "rec.html"
    proc = subprocess.run([sys.executable, "-m", "footfall.cli.main", "view", "--static", str(out),
                           str(rec)], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("wrote ") and "viser" not in proc.stdout
    assert "__VISER_EMBED_DATA__" in out.read_text()
    proc = subprocess.run([sys.executable, "-m", "footfall.cli.main", "view", "--static", str(out),
                           "--agent", "nobody", str(rec)], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and "no agent 'nobody'" in proc.stderr


def test_a_scenario_planned_in_process_becomes_a_page(tmp_path):
    out = tmp_path / "curve.html"
    proc = subprocess.run([sys.executable, "-m", "footfall.cli.main", "view", "--static", str(out),
                           "--scenario", "curved_180", "--fps", "20"], capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    frames = int(proc.stdout.split(" frames")[0].rsplit(" ", 1)[1])
    assert frames > 100 and out.stat().st_size > 100_000
    for argv, expected in ((["--scenario", "nosuch"], "no such terrain file or scenario"),
                           (["--scenario", "flat", "x.mcap"], "not both")):
        proc = subprocess.run([sys.executable, "-m", "footfall.cli.main", "view", "--static",
                               str(out), *argv], capture_output=True, text=True, timeout=60)
        assert proc.returncode == 2 and expected in proc.stderr and "Traceback" not in proc.stderr


def test_a_busy_port_is_reported_with_the_port_the_viewer_moved_to(caplog):
    import logging
    import socket

    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        busy = taken.getsockname()[1]
        with caplog.at_level(logging.WARNING, logger="footfall.viz.server"):
            v = Viewer(host="127.0.0.1", port=busy, gui=False)
        try:
            assert v.port != busy
            warned = [r.getMessage() for r in caplog.records if r.name == "footfall.viz.server"]
            assert warned == [f"port {busy} is busy: the viewer is at http://127.0.0.1:{v.port}/ instead"]
        finally:
            v.close()
