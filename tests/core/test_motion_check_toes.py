"""The motion checker on feet with a toe joint: a push-off rolling about the ball of the foot on
flat toes passes; a ball in the ground, a ball sliding on bent toes, a toe past its limit fail."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from footfall.core.motion_check import check_motion
from footfall.core.path import Path2D
from footfall.core.profile import GroundProfile
from footfall.core.skeleton import foot_pitch_rad, foot_sole_points
from toe_frames import BALL_X_M, BODY, HALF_M, PELVIS_Z_M, RIGHT_X_M, ankle_from_ball, build_frames, push_off

PROFILE = GroundProfile([[-2.0, 0.0], [20.0, 0.0]])
PATH = Path2D.straight(20.0)


def kinds(violations) -> set[str]:
    return {v.kind for v in violations}


def _left_sole(frames):
    """Heel, ball, toe tip (n, 3) of the left foot, from the published angles."""
    return foot_sole_points(frames.positions_m[:, 3], np.zeros(len(frames)), foot_pitch_rad(frames.angles_rad, 0),
                            body=BODY, toe_rad=frames.toe_angles_rad[:, 0])


def test_a_push_off_rolling_about_the_ball_on_flat_toes_passes():
    frames = push_off()
    heel, ball, toe = _left_sole(frames)
    assert frames.toe_angles_rad[-1, 0] > np.radians(30) and heel[-1, 2] > 0.08     # toes bent, heel up
    assert np.abs(ball - ball[0]).max() < 1e-9 and np.abs(toe[:, 2]).max() < 1e-9  # ball put, toes flat
    assert check_motion(frames, PROFILE, PATH, BODY) == []


def test_a_heel_rising_from_slightly_inside_the_ground_is_not_a_flat_foot_moving():
    # The left foot rests 0.3 mm inside the floor; its first frame of roll lifts the heel by
    # 1.05 mm, ending 0.75 mm above: within tol_m of the ground both times, yet rising, as the
    # bent toes tell (the old rule, heel height alone, called the foot flat and the heel moved).
    n = 12
    theta = np.concatenate([[0.0], np.arcsin(0.00105 / (BODY.heel_m + BODY.ball_m)) + np.linspace(0, 0.2, n - 1)])
    ball = np.tile([BALL_X_M, HALF_M, -0.0003], (n, 1))
    right = np.tile([RIGHT_X_M, -HALF_M, BODY.ankle_height_m], (n, 1))
    pelvis = np.column_stack([np.linspace(0.15, 0.18, n), np.zeros(n), np.full(n, PELVIS_Z_M)])
    frames = build_frames(pelvis, {"left": (ankle_from_ball(ball, -theta), -theta, theta),
                                   "right": (right, np.zeros(n), np.zeros(n))})
    heel = frames.positions_m[:, 4]
    assert np.linalg.norm(heel[1] - heel[0]) > 1e-3 and abs(heel[1, 2]) < 1e-3 and abs(heel[0, 2]) < 1e-3
    assert check_motion(frames, PROFILE, PATH, BODY) == []


def test_the_toe_tip_is_where_the_bent_toes_end():
    frames = push_off()
    heel, ball, toe = _left_sole(frames)
    assert np.allclose(frames.positions_m[:, 5], toe, atol=1e-12)
    assert np.allclose(np.linalg.norm(toe - ball, axis=1), BODY.toe_m - BODY.ball_m)


def test_a_ball_inside_the_ground_is_reported():
    # The left foot's ball 5 mm under the floor, its heel up and its toes tilted up enough for
    # the toe tip to clear the floor: only the ball is inside.
    n = 20
    theta = np.radians(np.linspace(15.0, 30.0, n))
    ball = np.tile([BALL_X_M, HALF_M, -0.005], (n, 1))
    right = np.tile([RIGHT_X_M, -HALF_M, BODY.ankle_height_m], (n, 1))
    pelvis = np.column_stack([np.linspace(0.15, 0.2, n), np.zeros(n), np.full(n, PELVIS_Z_M)])
    frames = build_frames(pelvis, {"left": (ankle_from_ball(ball, -theta), -theta, theta + 0.12),
                                   "right": (right, np.zeros(n), np.zeros(n))})
    assert (frames.positions_m[:, [3, 4, 5], 2] > 0.0).all()      # ankle, heel and toe tip above
    hit = [v for v in check_motion(frames, PROFILE, PATH, BODY) if v.kind == "penetration"]
    assert hit and hit[0].frame == 0 and hit[0].count == n and hit[0].worst == pytest.approx(0.005, abs=1e-6)


def test_a_ball_sliding_while_the_toes_are_bent_is_reported():
    # The toe tip stays put but the toes tip over it: the ball rises 1.2 mm a frame, so the foot
    # is no longer rolling about its ball (the old rule, toe tip only, would let it pass).
    n = 20
    theta = np.radians(np.linspace(25.0, 35.0, n))       # heel rise (rear foot pitch -theta)
    phi = np.radians(np.linspace(0.0, 20.0, n))          # toes pitched down by phi about their tip
    tip = np.array([BALL_X_M + BODY.toe_m - BODY.ball_m, HALF_M, 0.0])
    seg = BODY.toe_m - BODY.ball_m
    ball = tip - seg * np.column_stack([np.cos(phi), np.zeros(n), -np.sin(phi)])
    right = np.tile([RIGHT_X_M, -HALF_M, BODY.ankle_height_m], (n, 1))
    pelvis = np.column_stack([np.linspace(0.15, 0.2, n), np.zeros(n), np.full(n, PELVIS_Z_M)])
    frames = build_frames(pelvis, {"left": (ankle_from_ball(ball, -theta), -theta, theta - phi),
                                   "right": (right, np.zeros(n), np.zeros(n))})
    toe = frames.positions_m[:, 5]
    assert np.abs(toe - tip).max() < 1e-9 and (frames.toe_angles_rad[:, 0] > 0.2).all()
    found = [v for v in check_motion(frames, PROFILE, PATH, BODY) if v.kind == "planted_moved"]
    assert len(found) == 1 and found[0].frame == 1 and "left" in found[0].detail
    assert found[0].worst == pytest.approx(seg * np.radians(20.0 / (n - 1)), rel=0.05)
    # The same motion is fine when the foot is not called planted (left swinging, right alone).
    lifted = dataclasses.replace(frames, support=np.full(n, 2, np.int8))
    assert "planted_moved" not in kinds(check_motion(lifted, PROFILE, PATH, BODY))


def test_a_toe_angle_past_its_limit_is_reported():
    frames = push_off()
    toes = frames.toe_angles_rad.copy()
    toes[12, 1] = BODY.toe_max_rad + 0.05                     # right toes bent past the limit, at once
    found = check_motion(dataclasses.replace(frames, toe_angles_rad=toes), PROFILE, PATH, BODY)
    limit = [v for v in found if v.kind == "joint_limit"]
    assert limit and limit[0].frame == 12 and limit[0].worst == pytest.approx(0.05, abs=1e-9)
    assert {"joint_speed", "fk_mismatch"} <= kinds(found)
    toes[12, 1] = BODY.toe_min_rad - 0.02
    limit = [v for v in check_motion(dataclasses.replace(frames, toe_angles_rad=toes), PROFILE, PATH, BODY)
             if v.kind == "joint_limit"]
    assert limit and limit[0].worst == pytest.approx(0.02, abs=1e-9)


def test_toes_bending_too_fast_are_reported():
    # The right foot rests flat (not planted: the left carries the body) and flaps its toes
    # between 0 and 0.2 rad every frame: 12 rad/s, more than any other joint turns here.
    base = push_off()
    n = len(base)
    a = base.angles_rad
    left = (base.positions_m[:, 3], a[:, 3] + a[:, 1] - a[:, 2], base.toe_angles_rad[:, 0])
    right = (np.tile([RIGHT_X_M, -HALF_M, BODY.ankle_height_m], (n, 1)), np.zeros(n), 0.2 * (np.arange(n) % 2))
    frames = build_frames(base.pelvis_pose[:, :3], {"left": left, "right": right}, support=np.ones(n, np.int8))
    assert check_motion(frames, PROFILE, PATH, BODY) == []
    slow = dataclasses.replace(BODY, joint_speed_max_rad_s=10.0)
    speed = [v for v in check_motion(frames, PROFILE, PATH, slow) if v.kind == "joint_speed"]
    assert speed and speed[0].frame == 1 and speed[0].count == n - 1 and speed[0].worst == pytest.approx(12.0)


def test_a_toe_tip_off_its_toes_is_a_segment_length_error():
    frames = push_off()
    pos = frames.positions_m.copy()
    pos[5:, 5, 0] += 0.004                                    # left toe tip 4 mm further out
    found = [v for v in check_motion(dataclasses.replace(frames, positions_m=pos), PROFILE, PATH, BODY)
             if v.kind == "segment_length"]
    assert found and "toes length" in found[0].detail and found[0].frame == 5


def test_non_finite_toe_angles_are_reported():
    frames = push_off()
    toes = frames.toe_angles_rad.copy()
    toes[7, 0] = np.nan
    found = check_motion(dataclasses.replace(frames, toe_angles_rad=toes), PROFILE, PATH, BODY)
    assert [v.kind for v in found] == ["not_finite"] and found[0].frame == 7


def _heel_strike(n: int, *, heel_slide_m: float = 0.0):
    """The left foot struck heel first (toe up 12 degrees) and comes down about its heel, the
    heel at x = 0.45 (sliding forward ``heel_slide_m`` in all); the right foot flat behind."""
    p = np.radians(np.linspace(12.0, 0.0, n))
    heel = np.column_stack([0.45 + np.linspace(0.0, heel_slide_m, n), np.full(n, HALF_M), np.zeros(n)])
    # ankle = heel + rotate((heel_m, ankle_height), pitch) in the x-z plane
    ankle = heel + np.column_stack([BODY.heel_m * np.cos(p) - BODY.ankle_height_m * np.sin(p), np.zeros(n),
                                    BODY.heel_m * np.sin(p) + BODY.ankle_height_m * np.cos(p)])
    right = np.tile([0.12, -HALF_M, BODY.ankle_height_m], (n, 1))
    pelvis = np.column_stack([np.linspace(0.27, 0.3, n), np.zeros(n), np.full(n, 0.89)])
    return build_frames(pelvis, {"left": (ankle, p, np.zeros(n)), "right": (right, np.zeros(n), np.zeros(n))})


def test_a_foot_coming_down_about_its_fixed_heel_passes():
    frames = _heel_strike(8)
    heel, toe = frames.positions_m[:, 4], frames.positions_m[:, 5]
    assert np.abs(heel - heel[0]).max() < 1e-9 and toe[0, 2] - toe[-1, 2] > 0.04     # heel put, toe comes down
    assert check_motion(frames, PROFILE, PATH, BODY) == []


def test_a_heel_sliding_as_the_foot_comes_down_is_reported():
    n = 8
    frames = _heel_strike(n, heel_slide_m=0.014)            # 2 mm a frame: neither heel nor toe tip stays put
    found = [v for v in check_motion(frames, PROFILE, PATH, BODY) if v.kind == "planted_moved"]
    assert len(found) == 1 and found[0].frame == 1 and "left" in found[0].detail
    assert found[0].worst == pytest.approx(0.014 / (n - 1), rel=0.05)


def test_a_ground_corner_inside_a_sole_is_reported():
    """A ridge under the flat right foot, between its heel and ball: no probed point (heel, ball,
    toe, ankle, shank) is in the ground, but the ground stands inside the sole."""
    frames = push_off()
    mid = RIGHT_X_M + 0.5 * (BODY.ball_m - BODY.heel_m)
    for height_m, reported in ((0.005, True), (0.0005, False)):
        ridge = GroundProfile([[-2.0, 0.0], [mid - 0.01, 0.0], [mid, height_m], [mid + 0.01, 0.0], [20.0, 0.0]])
        found = check_motion(frames, ridge, PATH, BODY)
        corner = [v for v in found if v.kind == "penetration" and "ground corner" in v.detail]
        assert [v for v in found if v not in corner] == []
        assert bool(corner) == reported
        if reported:
            assert corner[0].count == len(frames) and corner[0].worst == pytest.approx(height_m, abs=1e-9)
