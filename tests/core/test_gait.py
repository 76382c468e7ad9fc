"""The gait on every scenario: motion invariants, continuity, Table 1 timing, turning, realism."""

from __future__ import annotations

import math

import numpy as np
import pytest

from footfall.core.gait import GaitParams, generate_frames
from footfall.core.motion_check import check_motion
from footfall.core.skeleton import foot_pitch_rad
from footfall.core.timing import TimingTable
from footfall.core.turning import placement_yaws_rad, yaw_steps_rad, wrap_rad
from footfall.core.path import Path2D
from test_gait_support import BODY, GEOMETRIC, flat_plan, kinds, scenario, scenario_names


@pytest.mark.parametrize("name", scenario_names())
def test_every_scenario_keeps_every_invariant(name):
    spec, plan, frames = scenario(name)
    assert len(frames) > 60
    assert [str(v) for v in check_motion(frames, spec.profile, spec.path, BODY)] == []


@pytest.mark.parametrize("name", scenario_names())
def test_frames_are_continuous_across_step_boundaries(name):
    spec, plan, frames = scenario(name)
    step = np.linalg.norm(np.diff(frames.positions_m, axis=0), axis=2)       # (n-1, 11) metres per frame
    assert step.max() < 0.2                                                   # < 12 m/s for any point
    # No isolated jump: a point never moves much further in one frame than in the frames
    # around it (a discontinuity shows up exactly so), step and phase changes included.
    around = np.maximum(step[:-2], step[2:])
    assert np.all(step[1:-1] <= 2.5 * around + 0.015), np.argwhere(step[1:-1] > 2.5 * around + 0.015)[:3]
    boundary = np.nonzero(np.diff(frames.step_index) != 0)[0]
    assert len(boundary) >= len(plan.steps) - 1
    assert np.all(np.diff(frames.step_index) >= 0)


@pytest.mark.parametrize("name", ["flat", "upstairs", "downhill", "fig10a"])
def test_phase_durations_follow_table_1(name):
    spec, plan, frames = scenario(name)
    table = TimingTable()
    want = table.phase_durations_s([s.rise_m for s in plan.steps])
    dt = 1.0 / 60.0
    for i in range(1, len(plan.steps) - 1):
        idx = np.nonzero(frames.step_index == i)[0]
        for phase, column in ((3, 2), (1, 0), (2, 1)):
            n = int(np.count_nonzero(frames.phase[idx] == phase))
            assert abs(n * dt - want[i, column]) <= dt + 1e-9, (i, phase, n * dt, want[i, column])


def test_table_1_rows_and_blend():
    table = TimingTable()
    assert np.allclose(table.phase_durations_s([0.0])[0] / 0.5, [0.54, 0.20, 0.26])
    up = table.phase_durations_s([0.17])[0]
    assert np.allclose(up / up.sum(), [0.45, 0.32, 0.23]) and math.isclose(up.sum(), 0.5 * 1.15)
    half = table.phase_durations_s([-0.085])[0]
    assert np.allclose(half / half.sum(), [0.515, 0.235, 0.25])


def test_turning_never_exceeds_the_threshold_and_a_u_turn_takes_four_rotations_per_foot():
    spec, plan, frames = scenario("curved_180")
    s = [plan.initial_left_s_m, plan.initial_right_s_m] + [st.s_m for st in plan.steps]
    side = [1, -1] + [1 if st.foot == "left" else -1 for st in plan.steps]
    yaws = placement_yaws_rad(spec.path, s, side)
    turns = yaw_steps_rad(yaws, np.array(side))
    assert np.abs(turns).max() <= math.radians(45.0) + 1e-9
    total = yaws[-1] - yaws[0]
    assert abs(abs(total) - math.pi) < math.radians(5.0)
    for foot in (1, -1):
        rotations = np.abs(turns[np.array(side) == foot]) > math.radians(1.0)
        assert rotations.sum() >= 4
    # The feet in the frames: heel -> toe direction of each placed foot never turns while planted.
    for base, code in ((1, 1), (6, 2)):
        planted = (frames.support == 0) | (frames.support == code)
        d = frames.positions_m[:, base + 4, :2] - frames.positions_m[:, base + 3, :2]
        heading = np.arctan2(d[:, 1], d[:, 0])
        both = planted[1:] & planted[:-1]
        assert np.abs(wrap_rad(np.diff(heading)))[both].max() < 1e-3


def test_a_sharp_corner_is_split_over_several_steps():
    path = Path2D([[0.0, 0.0], [3.0, 0.0], [3.0, 3.0]])      # 90 degrees at s = 3
    s = [0.0, 0.0] + [0.6 * (i + 1) for i in range(10)]
    side = [1, -1] + [(-1) ** i for i in range(10)]
    yaws = placement_yaws_rad(path, s, side, threshold_rad=math.radians(30.0))
    turns = yaw_steps_rad(yaws, np.array(side))
    assert np.abs(turns).max() <= math.radians(30.0) + 1e-9
    assert math.isclose(yaws[-1], math.pi / 2, abs_tol=1e-9) and math.isclose(yaws[-2], math.pi / 2, abs_tol=1e-9)


@pytest.mark.parametrize("name", ["flat", "upstairs", "curved_180"])
def test_the_walk_starts_and_ends_standing(name):
    spec, plan, frames = scenario(name)
    for k in (0, -1):
        assert frames.support[k] == 0
    speed = np.linalg.norm(np.diff(frames.positions_m, axis=0), axis=2).max(axis=1) * 60.0
    assert speed[0] < 0.05 and speed[-1] < 0.05 and speed.max() > 1.0    # at rest (m/s) at both ends
    last = plan.steps[-1]
    ankles = frames.positions_m[-1, [3, 8]]
    assert np.linalg.norm(ankles[:, :2] - [last.x_m, last.y_m], axis=1).min() < 1e-3


def _cycle(frames, plan):
    """Per-step gait events on a level walk (skipping the first and last two steps)."""
    deg = np.degrees(frames.angles_rad)
    events = []
    for i in range(2, len(plan.steps) - 2):
        front = 0 if plan.steps[i].foot == "left" else 1
        back = 1 - front
        idx = np.nonzero(frames.step_index == i)[0]
        ph = frames.phase[idx]
        k2, k3 = idx[ph == 2][0], idx[ph == 2][-1] + 1
        nxt = np.nonzero(frames.step_index == i + 1)[0]
        joint = lambda leg, j: deg[:, 1 + 3 * leg + j]     # j: 0 hip, 1 knee, 2 ankle
        # The back leg's stance: from its own heel strike (the previous step's K2) to its toe-off.
        prev = np.nonzero(frames.step_index == i - 1)[0]
        stance = np.arange(prev[frames.phase[prev] == 2][0], k3 + 1)
        peak = stance[np.argmin(joint(back, 0)[stance])]
        # The back leg's swing after its toe-off (this step's K3 starts the next step's T3/T1).
        swing = nxt[(frames.phase[nxt] == 3) | (frames.phase[nxt] == 1)]
        knee_peak = swing[np.argmax(joint(back, 1)[swing])]
        toe = lambda leg: np.degrees(frames.toe_angles_rad[:, leg])
        foot_pitch = lambda leg: np.degrees(foot_pitch_rad(frames.angles_rad, leg))  # ankle + shank
        events.append({
            "knee_heel_strike": joint(front, 1)[k2],
            "knee_toe_off": joint(back, 1)[k3],
            "knee_loading": joint(front, 1)[np.concatenate([idx[ph == 2], nxt[frames.phase[nxt] == 3]])].max(),
            "knee_swing_peak": joint(front, 1)[idx[(ph == 3) | (ph == 1)]].max(),
            "hip_heel_strike": joint(front, 0)[k2],
            "hip_extension": joint(back, 0)[peak],
            "hip_extension_s": (peak - k2) / 60.0,            # when, from the other foot's heel strike
            "hip_pre_swing_flexion": joint(back, 0)[k3] - joint(back, 0)[peak],
            "ankle_late_stance": joint(back, 2)[idx[(ph == 1) | (ph == 2)]].max(),     # its peak, until toe-off
            "ankle_toe_off": joint(back, 2)[k3],
            # the knee's peak comes in the swing, not at toe-off (a foot rolled about its toe tip
            # had it there, 70 degrees)
            "knee_peak_after_toe_off_s": (knee_peak - k3) / 60.0,
            "knee_peak_over_toe_off": joint(back, 1)[knee_peak] - joint(back, 1)[k3],
            # the toes: straight at heel strike, bent up as the heel rises, most at toe-off
            "toe_heel_strike": toe(front)[k2],
            "toe_other_heel_strike": toe(back)[k2],
            "toe_toe_off": toe(back)[k3],
            "toe_mid_swing": toe(back)[swing].min(),
            # heel first: the ankle near neutral at heel strike, plantarflexing as the forefoot
            # comes down about the heel (loading), flat by the other foot's toe-off
            "ankle_heel_strike": joint(front, 2)[k2],
            "ankle_loading": joint(front, 2)[idx[ph == 2]].min(),
            "front_pitch_heel_strike": foot_pitch(front)[k2],
            "front_pitch_toe_off": abs(foot_pitch(front)[k3]),
        })
    return events


def test_level_gait_cycle_falls_in_normal_adult_ranges():
    spec, plan, frames = scenario("flat")
    ranges = {"knee_heel_strike": (0.0, 5.0), "knee_loading": (15.0, 20.0), "knee_swing_peak": (60.0, 70.0),
              "knee_peak_after_toe_off_s": (0.05, 0.2), "knee_peak_over_toe_off": (5.0, 30.0),
              # about 40 degrees at toe-off in adult gait (54 with the Table-1 K3 at 0.65 of the way)
              "knee_toe_off": (30.0, 45.0),
              "hip_heel_strike": (20.0, 30.0), "ankle_late_stance": (5.0, 15.0), "ankle_toe_off": (-25.0, -15.0),
              "toe_heel_strike": (-1e-9, 1e-9), "toe_other_heel_strike": (5.0, 30.0), "toe_toe_off": (40.0, 68.0),
              "toe_mid_swing": (-1e-9, 1e-9), "ankle_heel_strike": (-8.0, 0.0), "ankle_loading": (-10.0, -3.0),
              "front_pitch_heel_strike": (5.0, 25.0), "front_pitch_toe_off": (0.0, 1e-6),
              # peak hip extension in terminal stance, around the other heel strike (within 0.1 s,
              # a tenth of the cycle), then the hip flexes through pre-swing
              "hip_extension": (-20.0, -10.0), "hip_extension_s": (-0.1, 0.1), "hip_pre_swing_flexion": (10.0, 60.0)}
    events = _cycle(frames, plan)
    assert len(events) >= 5
    for event in events:
        for key, (lo, hi) in ranges.items():
            assert lo <= event[key] <= hi, (key, event[key])


def test_level_walking_keeps_the_pelvis_at_an_even_pace():
    """An adult's body moves forward at a fairly even pace (about +-15 % over a stride): the pelvis
    does not stall in double support. With K3 at the Table-1 0.65 of the way it went at 0.33 of
    its mean speed there and 1.35 of it in single support."""
    spec, plan, frames = scenario("flat")
    mid = np.isin(frames.step_index, range(2, len(plan.steps) - 2))
    speed = np.linalg.norm(np.diff(frames.positions_m[:, 0, :2], axis=0), axis=1) / np.diff(frames.t_s)
    speed = speed[mid[1:] & mid[:-1]]
    ratio = speed / speed.mean()
    assert 0.6 <= ratio.min() and ratio.max() <= 1.25, (ratio.min(), ratio.max())


def test_a_heel_barely_up_at_heel_strike_keeps_the_table_1_toe_off():
    """K3 moves ahead (and the double-support roll evens) only where the back heel is well up at
    K2: on gap_wide's long strides it is up 4 degrees, so those knobs change nothing there (an
    even roll from a flat foot snapped the back knee past the joint speed limit); on flat they do."""
    from footfall.core.gait_keys_pushoff import LevelPushOff

    for name, same in (("gap_wide", True), ("flat", False)):
        spec, plan, frames = scenario(name)
        other = GaitParams(level_push_off=LevelPushOff(k3_fraction=0.9, k3_t2_exponent=1.3))
        moved = generate_frames(plan, spec.profile, spec.path, BODY, params=other)
        assert np.array_equal(moved.positions_m, frames.positions_m) == same, name


def test_the_front_foot_comes_down_about_its_fixed_heel_after_heel_strike():
    """The heel rocker: from heel strike (toe up) to flat, the heel does not move and the toe
    tip only comes down; both feet count as planted (double support)."""
    spec, plan, frames = scenario("flat")
    rocked = 0
    for i in range(2, len(plan.steps) - 1):
        leg = 0 if plan.steps[i].foot == "left" else 1
        t2 = np.nonzero((frames.step_index == i) & (frames.phase == 2))[0]
        heel, toe = frames.positions_m[t2, 1 + 5 * leg + 3], frames.positions_m[t2, 1 + 5 * leg + 4]
        assert np.abs(heel - heel[0]).max() < 1e-6
        assert np.all(np.diff(toe[:, 2]) < 0.0) and toe[0, 2] - toe[-1, 2] > 0.02
        assert np.all(frames.support[t2] == 0)
        rocked += 1
    assert rocked >= 5


def test_stairs_up_bend_the_knee_about_ninety_degrees_in_swing():
    spec, plan, frames = scenario("upstairs")
    flat_peak = np.degrees(scenario("flat")[2].angles_rad[:, [2, 5]]).max()
    on_stairs = [i for i, st in enumerate(plan.steps) if st.rise_m > 0.1]
    idx = np.isin(frames.step_index, on_stairs) & np.isin(frames.phase, (1, 3))
    peak = np.degrees(frames.angles_rad[idx][:, [2, 5]]).max()
    assert peak >= 85.0 and peak > flat_peak + 10.0
    assert np.degrees(frames.angles_rad[idx][:, [1, 4]]).max() >= 45.0     # and more hip


@pytest.mark.parametrize("step_m", [0.45, 0.6, 0.7])
def test_hand_built_level_plans(step_m):
    from footfall.core.profile import GroundProfile

    plan = flat_plan(8, step_m=step_m)
    profile, path = GroundProfile([[-2.0, 0.0], [20.0, 0.0]]), Path2D.straight(20.0)
    frames = generate_frames(plan, profile, path, BODY)
    found = check_motion(frames, profile, path, BODY)
    assert kinds(found) & GEOMETRIC == set(), [str(v) for v in found]
    assert frames.positions_m[:, [3, 8], 0].max() == pytest.approx(plan.steps[-1].s_m, abs=1e-9)


def test_seeded_random_terrains_keep_the_invariants():
    """Geometric invariants exactly; joint limits and speeds within a named margin (docs/gait.md,
    "What is not there yet": a few frames of long or steep strides)."""
    from footfall.core.plan import PlannerConfig
    from footfall.core.profile import GroundProfile
    from footfall.core.walk import plan_walk
    from footfall.terrain.pieces import random_terrain

    rng = np.random.default_rng(20261213)
    checked, clean = 0, 0
    for _ in range(6):
        profile = GroundProfile(random_terrain(rng, length_m=6.0))
        path = Path2D.straight(profile.s_max_m + 1.0)
        plan = plan_walk(profile, BODY, PlannerConfig(), start_s_m=0.3, goal_s_m=profile.s_max_m - 0.5)
        frames = generate_frames(plan, profile, path, BODY)
        found = check_motion(frames, profile, path, BODY)
        assert kinds(found) & GEOMETRIC == set(), [str(v) for v in found]
        bound = {"joint_speed": 1.35 * BODY.joint_speed_max_rad_s, "joint_limit": math.radians(3.0)}
        assert [str(v) for v in found if v.worst > bound.get(v.kind, 0.0) or v.count > 12] == []
        checked += len(plan.steps) > 2
        clean += found == []
    assert checked >= 3 and clean >= 2


@pytest.mark.parametrize("seed, walk", [(35, 1), (42, 1)])
def test_steps_at_a_slope_or_a_nosing_next_to_a_riser(seed, walk):
    """Two seeded random terrains (seed, walk of test_seeded_random_terrains_keep_the_invariants'
    generator), the same bounds as that test.
    35/1, a slope up to a flight of stairs: the planner put a foot with its flat footprint flush
    with the first riser; standing pitched along the slope, its toe went 6.5 mm into the step for
    42 frames and the last swing frame jumped 19 cm (71 rad/s).
    42/1, stairs down: a foot planned with its toe tip on a nosing ended a float hair past it; the
    ground under the toe was read on the step below, so it did not push off there: its flat ankle
    reached 54 degrees of dorsiflexion (29 past the limit) and then turned at 27.6 rad/s."""
    from footfall.core.plan import PlannerConfig
    from footfall.core.profile import GroundProfile
    from footfall.core.walk import plan_walk
    from footfall.terrain.pieces import random_terrain

    rng = np.random.default_rng(seed)
    for _ in range(walk + 1):
        profile = GroundProfile(random_terrain(rng, length_m=6.0))
    path = Path2D.straight(profile.s_max_m + 1.0)
    plan = plan_walk(profile, BODY, PlannerConfig(), start_s_m=0.3, goal_s_m=profile.s_max_m - 0.5)
    assert plan.status == "complete" and len(plan.steps) > 8
    frames = generate_frames(plan, profile, path, BODY)
    found = check_motion(frames, profile, path, BODY)
    assert kinds(found) & GEOMETRIC == set(), [str(v) for v in found]
    bound = {"joint_speed": 1.35 * BODY.joint_speed_max_rad_s, "joint_limit": math.radians(3.0)}
    assert [str(v) for v in found if v.worst > bound.get(v.kind, 0.0) or v.count > 12] == []


def test_params_are_validated():
    with pytest.raises(ValueError, match="gait.fps"):
        GaitParams(fps=0.0)
    from footfall.core.gait_keys_pushoff import LevelPushOff
    with pytest.raises(ValueError, match="k3_roll_from must be >= 0 and below k3_roll_full"):
        LevelPushOff(k3_roll_from_rad=0.3, k3_roll_full_rad=0.2)
    with pytest.raises(ValueError, match="level_push_off.k3_fraction must be in"):
        LevelPushOff(k3_fraction=1.2)
    with pytest.raises(ValueError, match="toe_off_fraction"):
        GaitParams(toe_off_fraction=1.5)
    with pytest.raises(ValueError, match="sum to 1"):
        from footfall.core.timing import TimingRow
        TimingRow(t1=0.5, t2=0.5, t3=0.5)


def test_a_foot_landing_flush_against_a_riser_does_not_jump():
    """A seeded terrain where a step lands with its toe tip at the riser of the step up ahead:
    (0.1 mm off it): in its last swing frame the toe passed the riser by ~0.2 mm and the per-frame lift raised
    the foot 12 cm over the step's top for one frame (gait_jit_ground.SOLE_END_M)."""
    from footfall.core.plan import PlannerConfig
    from footfall.core.profile import GroundProfile
    from footfall.core.walk import plan_walk
    from footfall.terrain.pieces import random_terrain

    rng = np.random.default_rng(3)
    for _ in range(4):
        profile = GroundProfile(random_terrain(rng, length_m=6.0))
    path = Path2D.straight(profile.s_max_m + 1.0)
    plan = plan_walk(profile, BODY, PlannerConfig(), start_s_m=0.3, goal_s_m=profile.s_max_m - 0.5)
    toes = np.array([st.s_m + BODY.toe_m for st in plan.steps])
    risers = profile.vertices_sz[1:, 0][np.diff(profile.vertices_sz[:, 0]) == 0.0]
    assert np.abs(toes[:, None] - risers[None, :]).min() < 2e-4       # a landing 0.1 mm off a riser
    frames = generate_frames(plan, profile, path, BODY)
    # A spike: an ankle going up more than 3 cm in one frame and down more than 3 cm in the next.
    dz = np.diff(frames.positions_m[:, [3, 8], 2], axis=0)
    spike = (np.abs(dz[:-1]) > 0.03) & (np.abs(dz[1:]) > 0.03) & (np.sign(dz[:-1]) != np.sign(dz[1:]))
    assert not spike.any(), np.argwhere(spike)[:3]
    assert kinds(check_motion(frames, profile, path, BODY)) & GEOMETRIC == set()


def test_the_pelvic_tilt_moves_the_hip_angles_reference_not_the_body():
    """The sacroiliac carries a constant forward pelvic tilt and the hip angles are measured from
    the tilted pelvis (clinical convention): the points, knees, ankles and toes are those of an
    upright pelvis, the hips read the tilt more, and forward kinematics of the angles still
    reproduces the points, on a curved path whose legs are turned and rolled."""
    from footfall.core.skeleton import forward_kinematics, thigh_pitch_rad

    spec, plan, tilted = scenario("curved_180")
    upright = generate_frames(plan, spec.profile, spec.path, BODY, params=GaitParams(pelvic_tilt_rad=0.0))
    tilt = GaitParams().pelvic_tilt_rad
    assert tilt == pytest.approx(math.radians(7.0))
    assert np.abs(tilted.hip_rotation_rad).max() > 0.1
    assert np.array_equal(tilted.positions_m, upright.positions_m)
    assert np.all(tilted.angles_rad[:, 0] == tilt) and np.all(upright.angles_rad[:, 0] == 0.0)
    for leg in (0, 1):
        assert np.allclose(tilted.angles_rad[:, 1 + 3 * leg] - upright.angles_rad[:, 1 + 3 * leg], tilt, atol=1e-12)
        assert np.allclose(thigh_pitch_rad(tilted.angles_rad, leg), upright.angles_rad[:, 1 + 3 * leg], atol=1e-12)
    assert np.array_equal(tilted.angles_rad[:, [2, 3, 5, 6]], upright.angles_rad[:, [2, 3, 5, 6]])
    for frames in (tilted, upright):
        fk = forward_kinematics(frames.pelvis_pose, frames.angles_rad, frames.hip_rotation_rad,
                                frames.hip_adduction_rad, body=BODY, toe_angles_rad=frames.toe_angles_rad)
        assert np.abs(fk - frames.positions_m).max() < 1e-9
    with pytest.raises(ValueError, match="pelvic_tilt_rad"):
        GaitParams(pelvic_tilt_rad=math.radians(40.0))
