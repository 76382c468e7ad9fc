"""The toe joints (l/r_metatarsophalangeal) reach the viewer's joint-angle plots: from bus
messages, frames.json and recordings into the tracks, and from the tracks into the live panel's
plot series (degrees, per leg). The static page's plot is checked in a real Chromium in
test_static_page.py."""

import json
import re

import numpy as np
import pytest

from browser_helpers import real_walk, record_walk
from footfall.errors import ConfigError
from footfall.msg import PHASES, POINT_NAMES, SUPPORTS, Header, JointFrameMsg, JointFramesMsg
from footfall.viz.adapt import ViewerFeed, pose_from_frame, poses_from_block
from footfall.viz.files import walk_from_recording
from footfall.viz.geometry import POINTS
from footfall.viz.panel import PLOT_WINDOW_S
from footfall.viz.static_panel import SERIES, leg_angles_deg
from footfall.viz.timeline import Pose, Track
from footfall.viz.viewer import Viewer
from footfall.viz.walk import poses_from_frames

VIEW_TO_WIRE = np.array([POINTS.index(n) for n in POINT_NAMES])


def _block(frames, *, stamp_ns=10**9, toes=True):
    """The gait's frames as one JointFrames block (wire point order)."""
    return JointFramesMsg(
        header=Header(stamp_ns=stamp_ns, agent="w"), t_s=frames.t_s,
        step_index=frames.step_index.astype("<i4"),
        phase=np.array([PHASES.index(p) for p in frames.phase_names], dtype="|u1"),
        support=np.array([SUPPORTS.index(s) for s in frames.support_names], dtype="|u1"),
        pelvis_position_m=frames.positions_m[:, 0], pelvis_rpy_rad=np.zeros((len(frames), 3)),
        joint_angles_rad=frames.angles_rad,
        points_m=np.ascontiguousarray(frames.positions_m[:, VIEW_TO_WIRE]),
        **({"toe_angles_rad": frames.toe_angles_rad} if toes else {}))


def test_the_live_panel_plots_both_legs_toe_angles_in_degrees():
    _, _, frames, _ = real_walk("upstairs")
    assert np.degrees(frames.toe_angles_rad).max() > 30.0      # the walk bends its toes
    v = Viewer(port=0, gui=True, track_capacity=len(frames) + 10)
    try:
        ViewerFeed(v).handle(_block(frames))
        labels = [s["label"] for s in v.panel.angles.series[1:]]
        assert labels == [f"{side} {j}" for side in "LR" for j in ("hip", "knee", "ankle", "toe")]
        v.tick(1 / 30)                        # live: the newest frame, the plot's last 6 s
        data = v.panel.angles.data
        assert len(data) == 1 + len(SERIES) == 9
        t = np.asarray(data[0])
        window = frames.t_s >= frames.t_s[-1] - PLOT_WINDOW_S - 1e-9
        assert len(t) == window.sum() and np.allclose(t, frames.t_s[window] - frames.t_s[0])
        deg = np.degrees(frames.toe_angles_rad[window])
        assert np.allclose(data[4], deg[:, 0]) and np.allclose(data[8], deg[:, 1])
        assert max(np.max(data[4]), np.max(data[8])) > 30.0
        # the other joints keep their places: l_knee is series 2, r_ankle series 7
        assert np.allclose(data[2], np.degrees(frames.angles_rad[window, 2]))
        assert np.allclose(data[7], np.degrees(frames.angles_rad[window, 6]))
    finally:
        v.close()


def test_leg_angles_put_each_toe_after_its_ankle():
    rng = np.random.default_rng(31)
    a, toes = rng.normal(size=(5, 7)), rng.normal(size=(5, 2))
    deg = leg_angles_deg(a, toes)
    assert SERIES == ("l_hip", "l_knee", "l_ankle", "l_metatarsophalangeal",
                      "r_hip", "r_knee", "r_ankle", "r_metatarsophalangeal")
    assert np.allclose(deg, np.degrees(np.column_stack([a[:, 1:4], toes[:, 0], a[:, 4:7],
                                                        toes[:, 1]])))


def test_messages_carry_toe_angles_into_poses_and_revision_1_means_straight_toes():
    rng = np.random.default_rng(32)
    toes = rng.uniform(-0.3, 1.0, size=2)
    msg = JointFrameMsg(header=Header(stamp_ns=5), t_s=0.0, step_index=0, phase="T2",
                        support="left", pelvis_position_m=np.zeros(3), pelvis_rpy_rad=np.zeros(3),
                        joint_angles_rad=np.zeros(7), points_m=rng.normal(size=(11, 3)),
                        toe_angles_rad=toes)
    assert np.array_equal(pose_from_frame(msg).toe_angles_rad, toes)
    _, _, frames, _ = real_walk("flat")
    poses = poses_from_block(_block(frames))
    assert np.array_equal(np.array([p.toe_angles_rad for p in poses]), frames.toe_angles_rad)
    old = poses_from_block(_block(frames, toes=False))
    assert all(np.array_equal(p.toe_angles_rad, np.zeros(2)) for p in old)


def test_tracks_keep_each_frames_toes_through_rollover():
    rng = np.random.default_rng(33)
    track = Track(capacity=7)
    toes = rng.normal(size=(40, 2))
    for k in range(40):
        track.append(Pose(stamp_ns=k * 1000, positions_m=np.zeros((11, 3)),
                          angles_rad=np.full(7, float(k)), toe_angles_rad=toes[k]))
    stamps, angles, got = track.joints_since(0)
    assert len(stamps) == 7 and np.array_equal(stamps // 1000, np.arange(33, 40))
    assert np.array_equal(got, toes[33:]) and np.array_equal(angles[:, 0], np.arange(33, 40))
    assert np.array_equal(track.pose(0).toe_angles_rad, toes[33])


def test_frames_json_toe_angles_are_read_checked_and_optional():
    n = 3
    doc = {"format": "footfall.frames/1", "t_s": [0.0, 0.1, 0.2],
           "positions_m": np.zeros((n, 11, 3)).tolist(), "angles_rad": np.zeros((n, 7)).tolist(),
           "toe_joints": ["l_metatarsophalangeal", "r_metatarsophalangeal"],
           "toe_angles_rad": [[0.0, 0.1], [0.5, 0.2], [0.9, 0.0]]}
    poses = poses_from_frames(doc, source="f.json")
    assert np.allclose([p.toe_angles_rad for p in poses], doc["toe_angles_rad"])
    old = {k: v for k, v in doc.items() if not k.startswith("toe_")}
    assert all(not p.toe_angles_rad.any() for p in poses_from_frames(old))
    for change, expected in (({"toe_angles_rad": [[0.0, 0.1]]}, "toe_angles_rad must be [n][2]"),
                             ({"toe_angles_rad": [[0.0, float("nan")]] * n}, "toe_angles_rad must be finite"),
                             ({"toe_angles_rad": [["a", "b"]] * n}, "toe_angles_rad: bad array"),
                             ({"toe_joints": ["l_toe", "r_toe"]}, "toe_joints must be")):
        with pytest.raises(ConfigError, match="f.json: " + re.escape(expected)):
            poses_from_frames(json.loads(json.dumps({**doc, **change})), source="f.json")


def test_a_recording_keeps_the_toe_angles(tmp_path):
    _, _, frames, walk = real_walk("flat")
    rec = tmp_path / "run.mcap"
    record_walk(rec, walk)
    back = walk_from_recording(rec)
    assert np.allclose(np.array([p.toe_angles_rad for p in back.poses]), frames.toe_angles_rad)
