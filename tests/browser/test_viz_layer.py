"""The viewer's pure layers (no browser): geometry, bounded tracks, playback clock, parsing."""

import math
import sys
from pathlib import Path

import numpy as np
import pytest

from footfall.core.body import Body
from footfall.core.skeleton import foot_pitch_rad, foot_sole_points, quaternion_yaw_rad
from footfall.errors import ConfigError
from footfall.viz import geometry as geo
from footfall.viz.panel import parse_goal
from footfall.viz.timeline import Playback, Pose, Track
from footfall.viz.walk import poses_from_frames, steps_from_rows

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "core"))
from toe_frames import push_off, random_pose  # noqa: E402


def _pose(stamp_ns, rng, step=0):
    return Pose(stamp_ns=stamp_ns, positions_m=rng.normal(size=(11, 3)),
                angles_rad=rng.normal(size=7), step_index=step, phase="T2", support="left")


def test_bone_segments_connect_the_published_points():
    rng = np.random.default_rng(1)
    p = rng.normal(size=(11, 3))
    segs = geo.bone_segments(p)
    assert segs.shape == (11, 2, 3) and geo.bone_colors().shape == segs.shape
    # every leg point but the pelvis and the toe tips is the end of exactly one bone, and so is
    # each ball of the foot (the rear foot is ankle-heel-ball)
    ball = geo.ball_points(p)
    ends = {tuple(np.round(e, 5)) for e in segs[:-1, 1]}
    for name in ("l_knee", "l_ankle", "l_heel", "r_knee", "r_ankle", "r_heel"):
        assert tuple(np.round(p[geo.POINTS.index(name)].astype(np.float32), 5)) in ends
    for b in ball:
        assert tuple(np.round(b.astype(np.float32), 5)) in ends
    soles = geo.sole_segments(p)                       # heel - ball - toe tip, left then right
    assert soles.shape == (4, 2, 3)
    assert np.allclose(soles[0], [p[4], ball[0]]) and np.allclose(soles[1], [ball[0], p[5]])
    assert np.allclose(soles[2], [p[9], ball[1]]) and np.allclose(soles[3], [ball[1], p[10]])
    with pytest.raises(ValueError, match="11, 3"):
        geo.bone_segments(np.zeros((10, 3)))
    bad = p.copy()
    bad[3, 1] = np.nan
    with pytest.raises(ValueError, match="finite"):
        geo.sole_segments(bad)


def test_the_ball_of_the_foot_is_placed_where_forward_kinematics_has_it():
    # Random poses with bent toes, turned legs and any heading, for the default body and a
    # scaled one (drawn with the default's proportions): the ball drawn from the points is the
    # toe joint of forward kinematics, for rear feet pitched less than 80 deg either way.
    for body in (Body(), Body.scaled(1.5)):
        frames = random_pose(200, seed=21, body=body)
        a = frames.angles_rad
        yaw = quaternion_yaw_rad(frames.pelvis_pose[:, 3:7])
        got = geo.ball_points(frames.positions_m)
        for leg, base in ((0, 1), (1, 6)):
            pitch = foot_pitch_rad(a, leg)
            want = foot_sole_points(frames.positions_m[:, base + 2], yaw + frames.hip_rotation_rad[:, leg],
                                    pitch, body=body, toe_rad=frames.toe_angles_rad[:, leg])[1]
            ok = np.abs(pitch) < np.radians(80.0)
            assert ok.sum() > 100 and np.abs(got[ok, leg] - want[ok]).max() < 1e-9
    # Bent toes show: in push-off the left sole has a corner at the ball, toes flat on the floor.
    frames = push_off()
    soles = geo.sole_segments(frames.positions_m[-1])
    heel_ball, ball_toe = soles[1, 0] - soles[0, 0], soles[1, 1] - soles[1, 0]
    assert heel_ball[2] < -0.05 and abs(ball_toe[2]) < 1e-6


def test_energy_colours_are_ordered_and_bounded():
    rng = np.random.default_rng(2)
    e = np.sort(rng.uniform(0.5, 3.0, size=50))
    c = geo.energy_colors(e, lo=float(e[0]), hi=float(e[-1]))
    assert c.shape == (50, 3) and c.dtype == np.uint8
    # viridis gets brighter (green rises) with energy
    assert (np.diff(c[:, 1].astype(int)) >= 0).all()
    assert tuple(c[0]) == (68, 1, 84) and tuple(c[-1]) == (170, 220, 50)
    assert geo.energy_colors(np.full(3, 1.0)).tolist() == [[68, 1, 84]] * 3
    # default scale: cheapest step .. at least ENERGY_SPAN dearer (near-equal steps look equal)
    near = geo.energy_colors(np.array([2.0, 2.05, 2.1]))
    assert np.abs(near.astype(int) - near[0]).max() < 30
    wide = geo.energy_colors(np.array([2.0, 2.0 + geo.ENERGY_SPAN_J_PER_KG]))
    assert tuple(wide[-1]) == (170, 220, 50)


def test_swing_curve_ends_at_the_landing_ankle():
    rng = np.random.default_rng(3)
    cp = np.array([[0.0, 0.07], [0.2, 0.2], [0.4, 0.2], [0.6, 0.07]])
    yaw = rng.uniform(-math.pi, math.pi)
    landing = rng.normal(size=2)
    c = geo.swing_curve_world(cp, landing_xy=landing, yaw_rad=yaw, samples=20)
    assert np.allclose(c[-1], [*landing, 0.07])
    start = landing - 0.6 * np.array([math.cos(yaw), math.sin(yaw)])
    assert np.allclose(c[0], [*start, 0.07])
    assert c[:, 2].max() > 0.15
    assert geo.polyline_segments(c).shape == (19, 2, 3)


def test_quaternion_turns_the_foot_forward_axis_by_yaw_and_pitch():
    rng = np.random.default_rng(4)
    yaw, pitch = rng.uniform(-3, 3, 10), rng.uniform(-0.3, 0.3, 10)
    q = geo.quat_wxyz_from_yaw_pitch(yaw, pitch)
    assert np.allclose(np.linalg.norm(q, axis=1), 1.0)
    for (w, x, y, z), a, b in zip(q, yaw, pitch):
        # rotate +x by q
        v = np.array([1 - 2 * (y * y + z * z), 2 * (x * y + w * z), 2 * (x * z - w * y)])
        assert np.allclose(v, [math.cos(a) * math.cos(b), math.sin(a) * math.cos(b), math.sin(b)])


def test_ray_hits_nearest_triangle_and_misses_outside():
    xy = np.column_stack([np.linspace(0, 5, 11), np.zeros(11)])
    v, f = geo.ribbon_mesh(xy, np.linspace(0, 1, 11), width_m=1.0)
    hit = geo.ray_mesh_hit(np.array([2.5, 0.1, 10.0]), np.array([0, 0, -1.0]), v, f)
    assert hit is not None and np.allclose(hit, [2.5, 0.1, 0.5], atol=1e-6)
    assert geo.ray_mesh_hit(np.array([2.5, 3.0, 10.0]), np.array([0, 0, -1.0]), v, f) is None
    assert geo.ray_mesh_hit(np.array([2.5, 0.0, -1.0]), np.array([0, 0, -1.0]), v, f) is None


def test_track_is_bounded_ordered_and_bisectable():
    rng = np.random.default_rng(5)
    track = Track(capacity=50)
    stamps = np.cumsum(rng.integers(1, 10, size=500)) * 1_000_000
    for k, s in enumerate(stamps):
        track.append(_pose(int(s), rng, step=k))
        assert len(track) <= 50
    assert len(track) == 50
    assert track.oldest_ns == stamps[-50] and track.newest_ns == stamps[-1]
    kept = [track.stamp(i) for i in range(len(track))]
    assert kept == sorted(kept) == list(stamps[-50:])
    for _ in range(20):
        q = int(rng.integers(stamps[-50], stamps[-1]))
        i = track.index_at(q)
        assert track.stamp(i) <= q and (i == 49 or track.stamp(i + 1) > q)
    assert track.pose(49).step_index == 499 and track.pose(0).support == "left"
    # a stamp from the past starts a new timeline rather than interleaving
    track.append(_pose(1, rng))
    assert len(track) == 1 and track.newest_ns == 1


def test_playback_live_pause_scrub_step_and_catch_up():
    rng = np.random.default_rng(6)
    track = Track(capacity=100)
    for k in range(100):
        track.append(_pose(k * 10_000_000, rng))
    pb = Playback()
    window = {"oldest_ns": track.oldest_ns, "newest_ns": track.newest_ns}
    assert pb.advance(0.1, **window) == track.newest_ns
    pb.scrub(200_000_000)
    assert pb.advance(5.0, **window) == 200_000_000 and pb.mode == "paused"
    pb.step(track, 3)
    assert pb.view_ns == 230_000_000
    pb.step(track, -1000)
    assert pb.view_ns == 0
    pb.set_speed(2.0)
    pb.play()
    assert pb.advance(0.1, **window) == 200_000_000
    assert pb.advance(10.0, **window) == track.newest_ns and pb.mode == "live"
    with pytest.raises(ValueError):
        pb.set_speed(0.0)
    pb.loop = True
    pb.scrub(900_000_000)
    pb.play()
    assert pb.advance(0.2, **window) == track.oldest_ns and pb.mode == "playing"


def test_plan_and_frame_documents_fail_with_the_field_named():
    row = {"index": 0, "foot": "left", "x_m": 0.6, "y_m": 0.1, "z_m": 0.0, "yaw_rad": 0.0,
           "energy_j_per_kg": 1.2, "swing_control_points_sz": [[0, 0.07], [0.2, 0.1], [0.4, 0.1], [0.6, 0.07]]}
    steps = steps_from_rows([row, {**row, "index": 1, "foot": "right"}], planning_ms=[3.0, 4.0])
    assert len(steps) == 2 and steps.left.tolist() == [True, False]
    assert steps.planning_ms.tolist() == [3.0, 4.0]
    with pytest.raises(ConfigError, match="energy_j_per_kg"):
        steps_from_rows([{k: v for k, v in row.items() if k != "energy_j_per_kg"}])
    with pytest.raises(ConfigError, match="finite"):
        steps_from_rows([{**row, "z_m": float("nan")}])
    doc = {"format": "footfall.frames/1", "fps": 60, "t_s": [0.0, 0.1],
           "positions_m": np.zeros((2, 11, 3)).tolist(), "angles_rad": np.zeros((2, 7)).tolist(),
           "support": ["double", "left"], "step_index": [0, 0], "phase": ["T1", "T2"]}
    poses = poses_from_frames(doc)
    assert [p.stamp_ns for p in poses] == [0, 100_000_000] and poses[1].support == "left"
    with pytest.raises(ConfigError, match="positions_m"):
        poses_from_frames({**doc, "positions_m": np.zeros((2, 10, 3)).tolist()})
    with pytest.raises(ConfigError, match="format"):
        poses_from_frames({**doc, "format": "x"})


def test_goal_text_parsing():
    assert parse_goal("3, -1.5").tolist() == [3.0, -1.5]
    assert parse_goal("2 4").tolist() == [2.0, 4.0]
    for bad in ("", "1", "a, b", "1, 2, 3", "nan 1"):
        assert parse_goal(bad) is None


def test_only_the_viewer_imports_viser():
    """viser is the optional [viz] extra: nothing else in footfall may import it."""
    import ast
    import pathlib
    root = pathlib.Path(__file__).resolve().parents[2]
    allowed = {root / "nodes" / "visualiser.py", root / "footfall" / "cli" / "view.py"}
    offenders = []
    for path in [*(root / "footfall").rglob("*.py"), *(root / "nodes").rglob("*.py")]:
        if (root / "footfall" / "viz") in path.parents or path in allowed:
            continue
        for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module]
            offenders += [f"{path.relative_to(root)}:{node.lineno}" for n in names
                          if n.split(".")[0] == "viser" or n.startswith("footfall.viz")]
    assert offenders == []


def test_srgb_to_linear_keeps_the_ends_and_darkens_the_middle():
    c = np.array([[0, 128, 255], [10, 60, 200]], dtype=np.uint8)
    lin = geo.srgb_to_linear_u8(c)
    assert lin[0, 0] == 0 and lin[0, 2] == 255 and 50 < lin[0, 1] < 60     # 128 -> ~55
    assert (lin <= c).all() and lin.dtype == np.uint8
