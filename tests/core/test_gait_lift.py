"""The swing lift converges as samples are added (docs/gait.md, "Swing lift and sampling").

The per-swing sin(pi b) rise is decided from the lowering pass's samples; its rule measures the
terrain's steps at the vertices the sole passes and the swing parameter's jumps, not differences
between samples, so the frames at the default ``lowering_samples`` stay within a few mm of a
much finer grid (they moved by 44 mm on uphill and 43 mm on fig10b from 24 to 96 samples with
the former per-sample thresholds).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from footfall.core import gait_eval, gait_jit_lift, gait_keys, gait_ref
from footfall.core.gait import GaitParams, generate_frames
from footfall.core.gait_keys import SWING
from footfall.core.path import Path2D
from footfall.core.plan import PlannerConfig
from footfall.core.profile import GroundProfile
from test_gait_support import BODY, scenario

FINE = 96
CLOSE_M = 0.003


def _worst_m(plan, profile, path) -> float:
    coarse = generate_frames(plan, profile, path, BODY)
    fine = generate_frames(plan, profile, path, BODY, params=GaitParams(lowering_samples=FINE))
    assert len(coarse) == len(fine)
    return float(np.abs(coarse.positions_m - fine.positions_m).max())


def _prepared(name: str, params: GaitParams):
    spec, plan, _ = scenario(name)
    table = gait_keys.build_table(plan.steps, profile=spec.profile, path=spec.path, body=BODY, params=params,
                                  initial_left_s_m=plan.initial_left_s_m, initial_right_s_m=plan.initial_right_s_m,
                                  initial_z_m=plan.initial_z_m, complete=True)
    gait_eval.prepare(table, profile=spec.profile, path=spec.path, body=BODY, params=params)
    return table


@pytest.mark.parametrize("name", ["uphill", "fig10b", "fig11_obstacle", "upstairs", "flat"])
def test_frames_at_the_default_sampling_are_within_a_few_mm_of_a_fine_grid(name):
    spec, plan, _ = scenario(name)
    assert GaitParams().lowering_samples < FINE / 4
    assert _worst_m(plan, spec.profile, spec.path) <= CLOSE_M, name


def test_on_seeded_random_terrains_too():
    from footfall.core.walk import plan_walk
    from footfall.terrain.pieces import random_terrain

    rng = np.random.default_rng(20261213)
    walked = 0
    for k in range(3):
        profile = GroundProfile(random_terrain(rng, length_m=6.0))
        path = Path2D.straight(profile.s_max_m + 1.0)
        plan = plan_walk(profile, BODY, PlannerConfig(), start_s_m=0.3, goal_s_m=profile.s_max_m - 0.5)
        assert _worst_m(plan, profile, path) <= CLOSE_M, k
        walked += len(plan.steps) > 2
    assert walked >= 2


def test_the_swing_lifts_themselves_converge():
    """The table's lift column at 16, 32 and 64 samples per phase: differences shrink."""
    diffs = []
    for name in ("upstairs", "fig10a"):
        lifts = [_prepared(name, GaitParams(lowering_samples=k)).swing_lift for k in (16, 32, 64)]
        diffs.append((np.abs(lifts[0] - lifts[2]).max(), np.abs(lifts[1] - lifts[2]).max()))
    for far, near in diffs:
        assert far <= 0.0015 and near <= far + 1e-12


def test_a_riser_in_the_way_is_lifted_smoothly_a_level_graze_is_not():
    """Stairs up: every climbing swing gets a rise of several cm; on level ground the steady
    swings get none (their toe's brush is left to the per-frame lift)."""
    params = GaitParams()
    stairs = _prepared("upstairs", params)
    flat = _prepared("flat", params)
    climbing = [s.index for s in scenario("upstairs")[1].steps if s.rise_m > 0.05]
    lifted = {int(stairs.step[r]) for r in range(len(stairs))
              if (stairs.mode[r] == SWING).any() and stairs.swing_lift[r].max() > 0.02}
    assert len(climbing) >= 3 and set(climbing) <= lifted | {climbing[0]}
    steady = [r for r in range(len(flat)) if 2 <= flat.step[r] <= 8 and (flat.mode[r] == SWING).any()]
    assert steady and flat.swing_lift[steady].max() == 0.0


def test_the_kernels_take_the_references_rule_constants():
    names = [n for n in vars(gait_ref) if n.startswith("LIFT_")]
    assert len(names) >= 5
    assert {n: getattr(gait_jit_lift, n) for n in names} == {n: getattr(gait_ref, n) for n in names}


def test_lift_jump_scales_the_riser_test():
    """A huge riser threshold leaves the stairs' rise to what the terrain adds above the level of
    the swing's higher end (less than with the riser test), so the parameter is live."""
    base = _prepared("upstairs", GaitParams()).swing_lift.max()
    off = _prepared("upstairs", dataclasses.replace(GaitParams(), lift_jump_m=10.0)).swing_lift.max()
    assert off < base - 0.005


def test_a_bent_toed_sole_is_lifted_clear_at_its_ball():
    """In early swing the toes are still bent up, so the ball of the foot is the sole's lowest
    corner, below the heel-toe chord: the per-frame lift takes the sole as heel-ball and
    ball-toe.  A ridge under the ball, below the chord: the chord alone would not lift it."""
    from footfall.core.gait_ref_lift import _bent_sole_lift_inside_m, _sole_lift_inside_m

    profile = GroundProfile([[-1.0, 0.0], [0.09, 0.0], [0.10, 0.025], [0.11, 0.0], [1.0, 0.0]])
    heel, ball, toe = np.array([[0.0, 0.03]]), np.array([[0.10, 0.02]]), np.array([[0.18, 0.06]])
    bent, straight = np.array([0.5]), np.array([0.0])
    assert _sole_lift_inside_m(profile, heel, toe)[0] == 0.0               # the chord is clear of the ridge
    assert _bent_sole_lift_inside_m(profile, heel, ball, toe, straight)[0] == 0.0
    lift = _bent_sole_lift_inside_m(profile, heel, ball, toe, bent)[0]
    assert lift == pytest.approx(0.025 - 0.02, abs=1e-4)       # the ball raised onto the ridge (its inner 1 mm)
    # In the walk, reference and kernels: a seeded random terrain whose swing feet, hanging well
    # toe-down (35 deg), put the ball into the ground in three frames when only the chord was lifted.
    from footfall.core.motion_check import check_motion
    from footfall.core.walk import plan_walk
    from footfall.terrain.pieces import random_terrain

    rng = np.random.default_rng(1)
    ground = GroundProfile(random_terrain(rng, length_m=6.0))
    path = Path2D.straight(ground.s_max_m + 1.0)
    plan = plan_walk(ground, BODY, PlannerConfig(), start_s_m=0.3, goal_s_m=ground.s_max_m - 0.5)
    params = GaitParams(swing_toe_down_rad=np.radians(35.0))
    frames = generate_frames(plan, ground, path, BODY, params=params)
    assert [str(v) for v in check_motion(frames, ground, path, BODY) if v.kind == "penetration"] == []
    table = gait_keys.build_table(plan.steps, profile=ground, path=path, body=BODY, params=params,
                                  initial_left_s_m=plan.initial_left_s_m, initial_right_s_m=plan.initial_right_s_m,
                                  initial_z_m=plan.initial_z_m, complete=True)
    ref = gait_ref.evaluate(table, np.arange(len(frames)), profile=ground, path=path, body=BODY, params=params)
    assert np.abs(ref.positions_m - frames.positions_m).max() < 1e-9
