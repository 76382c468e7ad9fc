"""The motion checker reports each invariant broken on purpose (and nothing on a good walk)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from footfall.core.body import Body
from footfall.core.gait import Frames, generate_frames
from footfall.core.motion_check import check_motion, path_s_m
from footfall.core.path import Path2D
from footfall.core.profile import GroundProfile
from footfall.core.skeleton import forward_kinematics
from test_gait_support import BODY, flat_plan, kinds

PROFILE = GroundProfile([[-2.0, 0.0], [20.0, 0.0]])
PATH = Path2D.straight(20.0)


@pytest.fixture(scope="module")
def good() -> Frames:
    return generate_frames(flat_plan(8), PROFILE, PATH, BODY)


def _with(frames: Frames, **arrays) -> Frames:
    return dataclasses.replace(frames, **arrays)


def test_a_good_walk_has_no_violation(good):
    assert check_motion(good, PROFILE, PATH, BODY) == []


def test_fk_of_the_published_angles_reproduces_the_positions(good):
    fk = forward_kinematics(good.pelvis_pose, good.angles_rad, good.hip_rotation_rad, good.hip_adduction_rad,
                            body=BODY, toe_angles_rad=good.toe_angles_rad)
    assert np.abs(fk - good.positions_m).max() < 1e-9


def test_a_foot_pushed_into_the_ground_is_reported(good):
    pos = good.positions_m.copy()
    pos[100:103, 5, 2] -= 0.01                 # left toe 1 cm down for three frames
    found = check_motion(_with(good, positions_m=pos), PROFILE, PATH, BODY)
    hit = [v for v in found if v.kind == "penetration"]
    assert hit and hit[0].frame == 100 and hit[0].count == 3 and hit[0].worst == pytest.approx(0.01, abs=2e-3)


def test_a_shank_point_in_the_ground_is_reported(good):
    pos = good.positions_m.copy()
    pos[60, 7, 2] = -0.05                      # right knee under the floor: the shank dips in
    assert "penetration" in kinds(check_motion(_with(good, positions_m=pos), PROFILE, PATH, BODY))


def test_a_stretched_shank_is_reported(good):
    pos = good.positions_m.copy()
    pos[50:, 3] += (pos[50:, 3] - pos[50:, 2]) * 0.01       # left shank 1 % longer (4 mm)
    pos[50:, 4:6] += (pos[50:, 3] - good.positions_m[50:, 3])[:, None]
    found = kinds(check_motion(_with(good, positions_m=pos), PROFILE, PATH, BODY))
    assert {"segment_length", "fk_mismatch"} <= found


def test_a_sliding_stance_foot_is_reported(good):
    planted = np.nonzero(good.support == 2)[0]            # right foot alone on the ground
    run = planted[(planted > 80)][:12]
    pos = good.positions_m.copy()
    slide = np.zeros((len(good), 3))
    slide[run[0]:, 0] = 0.002 * np.clip(np.arange(len(good))[run[0]:] - run[0], 0, len(run))
    pos[:, 8:11] += slide[:, None, :]
    found = [v for v in check_motion(_with(good, positions_m=pos), PROFILE, PATH, BODY) if v.kind == "planted_moved"]
    assert found and found[0].frame == run[0] + 1


def test_no_planted_foot_is_reported(good):
    support = good.support.copy()
    support[30] = 3
    assert "no_support" in kinds(check_motion(_with(good, support=support), PROFILE, PATH, BODY))


def test_joint_limits_and_speeds_are_reported(good):
    ang = good.angles_rad.copy()
    ang[40, 2] = BODY.knee_max_rad + 0.1       # left knee past its limit, and a jump of it
    found = kinds(check_motion(_with(good, angles_rad=ang), PROFILE, PATH, BODY))
    assert {"joint_limit", "joint_speed", "fk_mismatch"} <= found
    slow = Body(joint_speed_max_rad_s=1.0)
    assert "joint_speed" in kinds(check_motion(good, PROFILE, PATH, slow))


def test_non_finite_frames_are_reported(good):
    pos = good.positions_m.copy()
    pos[10, 0, 0] = np.nan
    found = check_motion(_with(good, positions_m=pos), PROFILE, PATH, BODY)
    assert [v.kind for v in found] == ["not_finite"] and found[0].frame == 10


def test_points_on_a_curved_path_map_to_arc_length():
    path = Path2D([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0]])
    s = path_s_m(path, np.array([[1.0, 0.3], [2.1, 1.0], [-0.5, 0.0], [2.0, 3.0]]))
    assert np.allclose(s, [1.0, 3.0, -0.5, 5.0])
