"""The phase table: the level push-off (where it applies, its heel rise, its K2 whether or not the
walk goes on), and the rows built as arrays over steps against the one-step-at-a-time reference."""

from __future__ import annotations

import math

import numpy as np
import pytest

from footfall.core import gait_keys
from footfall.core.gait import GaitParams
from footfall.core.gait_keys_pushoff import LEVEL, level_heel_rise_start, level_weight
from footfall.core.gait_table import Placement
from test_gait_support import BODY, flat_plan, scenario, scenario_names

PARAMS = GaitParams()


def _table(plan, spec, steps=None, complete=True):
    return gait_keys.build_table(plan.steps if steps is None else steps, profile=spec.profile, path=spec.path,
                                 body=BODY, params=PARAMS, initial_left_s_m=plan.initial_left_s_m,
                                 initial_right_s_m=plan.initial_right_s_m, initial_z_m=plan.initial_z_m,
                                 complete=complete)


def test_a_later_heel_rise_start_keeps_its_bounds():
    """With ``heel_rise_t1`` < 1 the level heel rise starts as late as its bounds allow: the
    returned start is on the grid, no later than asked, and the roll from there keeps the ankle
    inside its margin and the knee under its speed share (checked independently here)."""
    from footfall.core.gait_keys_pushoff import level_knee_step_rad
    from footfall.core.gait_table import roll_offsets_sz
    from footfall.core.ik import leg_ik

    rng = np.random.default_rng(7)
    later = 0
    for _ in range(40):
        place = Placement(1, 0.0, 0.0, 0.0, np.zeros(2), 0.0)
        k1 = np.array([rng.uniform(-0.03, 0.03), rng.uniform(0.91, 0.92)])
        k2 = np.array([rng.uniform(0.10, 0.18), rng.uniform(0.89, 0.905)])
        pitch2, t1 = float(rng.uniform(-0.15, -0.03)), 0.4
        pivot = place.ankle_sz(BODY)
        u0, exp_ = level_heel_rise_start(pivot, k1, k2, place, BODY, PARAMS, pitch2, t1, 0.5, 2.0)
        assert 0.0 <= u0 <= 0.5 and abs(u0 / 0.025 - round(u0 / 0.025)) < 1e-9 and exp_ == 2.0
        if u0 == 0.0:
            continue
        later += 1
        u = np.linspace(0.0, 1.0, 41)
        r0 = gait_keys.knee_for_reach_rad(float(np.hypot(*(k1 - pivot))), BODY)
        r1 = gait_keys.knee_for_reach_rad(float(np.hypot(*(k2 - pivot))), BODY)
        th0, th1 = (math.atan2(k[0] - pivot[0], k[1] - pivot[1]) for k in (k1, k2))
        radius = np.array([gait_keys.reach_m(r0 + x * (r1 - r0), BODY) for x in u])
        th = th0 + u * (th1 - th0)
        hips = np.stack([pivot[0] + radius * np.sin(th), pivot[1] + radius * np.cos(th)], axis=-1)
        p = np.clip((u - u0) / (1.0 - u0), 0.0, 1.0) ** 2 * pitch2
        dx, dz = roll_offsets_sz(p, place.pitch, BODY)         # rolled about the ball, the toes still
        toe = place.toe_sz(BODY)
        hip, knee, ok = leg_ik(hips, np.stack([toe[0] - dx, toe[1] - dz], axis=-1), thigh_m=BODY.thigh_m,
                               shank_m=BODY.shank_m)
        assert ok.all() and (p - (hip - knee)).max() <= BODY.ankle_max_rad - LEVEL.margin_rad + 1e-12
        assert np.abs(np.diff(knee)).max() <= level_knee_step_rad(BODY, t1, 41) + 1e-12
    assert later >= 5                                     # the search really moves the start


def test_level_weight_is_one_on_level_ground_and_zero_on_slopes_stairs_and_turns():
    def place(s, z=0.0, pitch=0.0, yaw=0.0):
        return Placement(1, s, z, pitch, np.zeros(2), yaw)

    assert level_weight(place(0.0), place(0.6), BODY) == 1.0
    assert level_weight(place(0.0), place(0.6, z=0.17), BODY) == 0.0
    assert level_weight(place(0.0, pitch=math.radians(8.0)), place(0.6, pitch=math.radians(8.0)), BODY) == 0.0
    assert level_weight(place(0.0), place(0.6, yaw=math.radians(45.0)), BODY) == 0.0
    assert 0.0 < level_weight(place(0.0), place(0.6, z=0.01), BODY) < 1.0


def test_level_heel_strike_pose_does_not_depend_on_the_walk_going_on():
    """K2 (the T1 row's end and its pivot) is the same for the last known step and for the same
    step with more to come: the swing depends on it, and a stream must equal the batch."""
    spec, plan, _ = scenario("flat")
    for k in (3, 5):
        part = _table(plan, spec, steps=plan.steps[:k], complete=False)
        full = _table(plan, spec)
        rows_p = np.nonzero((part.step == k - 1) & (part.phase == 1))[0]
        rows_f = np.nonzero((full.step == k - 1) & (full.phase == 1))[0]
        for name in ("pivot", "r", "th", "t0", "dur"):
            assert np.array_equal(getattr(part, name)[rows_p], getattr(full, name)[rows_f]), name


def test_level_push_off_raises_the_heel_in_terminal_stance():
    spec, plan, _ = scenario("flat")
    table = _table(plan, spec)
    t1 = np.nonzero(table.phase == 1)[0][2:-2]
    stance = np.where(table.mode[t1, 0] == gait_keys.FIXED, 0, 1)
    u0 = table.roll_u0[t1, stance]
    pitch1 = table.pitch1[t1, stance]
    # the heel rises over T1 (slowly at first: pitch ~ progress**2), toward a moderate heel-strike pitch
    assert np.all(u0 == 0.0) and np.all(table.roll_exp[t1, stance] == LEVEL.roll_exponent)
    assert np.all((pitch1 < -math.radians(3.0)) & (pitch1 > -math.radians(25.0))), np.degrees(pitch1)


def test_hand_built_level_strides_reach_hip_extension():
    from footfall.core.gait import generate_frames
    from footfall.core.path import Path2D
    from footfall.core.profile import GroundProfile

    for step_m in (0.55, 0.65):
        plan = flat_plan(8, step_m=step_m)
        profile, path = GroundProfile([[-2.0, 0.0], [20.0, 0.0]]), Path2D.straight(20.0)
        frames = generate_frames(plan, profile, path, BODY)
        hips = np.degrees(frames.angles_rad[:, [1, 4]])
        mid = (frames.step_index >= 2) & (frames.step_index <= 5)
        assert -22.0 <= hips[mid].min() <= -8.0, (step_m, hips[mid].min())


@pytest.mark.parametrize("name", scenario_names())
def test_array_built_rows_equal_the_one_step_at_a_time_rows(name):
    """gait_table_steps builds all steps but the last at once; the per-step pass is its reference."""
    spec, plan, _ = scenario(name)
    for complete in (True, False):
        ref = gait_keys.build_table(plan.steps, profile=spec.profile, path=spec.path, body=BODY, params=PARAMS,
                                    initial_left_s_m=plan.initial_left_s_m, initial_right_s_m=plan.initial_right_s_m,
                                    initial_z_m=plan.initial_z_m, complete=complete, vectorised=False)
        got = _table(plan, spec, complete=complete)
        assert len(got) == len(ref) and got.end_s == pytest.approx(ref.end_s, abs=1e-12)
        for column in ref.COLUMNS:
            a, b = getattr(ref, column), getattr(got, column)
            assert a.shape == b.shape and a.dtype == b.dtype, column
            assert np.allclose(a, b, rtol=0.0, atol=1e-12), (column, np.abs(a - b).max())
        for times in ("_lift_off_s", "_k1_s", "_final_start_s"):
            assert np.allclose(getattr(ref, times), getattr(got, times), rtol=0.0, atol=1e-12), times
        assert len(ref.snapshots) == len(got.snapshots)
        for x, y in zip(ref.snapshots, got.snapshots):
            assert (x is None) == (y is None)
            if x is not None:
                assert (x[0].s, x[0].side, x[1].s, x[1].side) == (y[0].s, y[0].side, y[1].s, y[1].side)
                assert x[8:] == y[8:]
                assert np.allclose(np.hstack([np.ravel(v) for v in x[2:8]]), np.hstack([np.ravel(v) for v in y[2:8]]),
                                   rtol=0.0, atol=1e-12)


def test_a_resumed_array_build_equals_a_fresh_one():
    """A stream's table grows a step at a time: resumed builds give the same columns as one build."""
    spec, plan, _ = scenario("curved_180")
    table = None
    for k in range(1, len(plan.steps) + 1):
        resume = (table, k - 1) if table is not None and k > 1 else None
        table = gait_keys.build_table(plan.steps[:k], profile=spec.profile, path=spec.path, body=BODY, params=PARAMS,
                                      initial_left_s_m=plan.initial_left_s_m, initial_right_s_m=plan.initial_right_s_m,
                                      initial_z_m=plan.initial_z_m, complete=k == len(plan.steps), resume=resume)
    fresh = _table(plan, spec)
    for column in fresh.COLUMNS:
        assert np.array_equal(getattr(fresh, column), getattr(table, column)), column


def test_a_changed_level_push_off_reaches_both_row_builders_alike():
    """``GaitParams.level_push_off`` is read by the per-step pass and the array pass alike: a
    changed push-off changes the rows, and both passes still agree."""
    from footfall.core.gait_keys_pushoff import LevelPushOff
    from footfall.core.path import Path2D
    from footfall.core.profile import GroundProfile

    plan = flat_plan(8, step_m=0.6)
    profile, path = GroundProfile([[-2.0, 0.0], [20.0, 0.0]]), Path2D.straight(20.0)
    params = GaitParams(level_push_off=LevelPushOff(k2_fraction=0.54, roll_exponent=1.6, t2_exponent=1.1))
    tables = [gait_keys.build_table(plan.steps, profile=profile, path=path, body=BODY, params=p,
                                    initial_left_s_m=0.0, initial_right_s_m=0.0, initial_z_m=0.0, complete=True,
                                    vectorised=v)
              for p, v in ((PARAMS, True), (params, True), (params, False))]
    common = min(len(tables[0]), len(tables[1]))             # (the walk's end may take another row)
    assert not np.allclose(tables[0].roll_exp[:common], tables[1].roll_exp[:common])
    for column in tables[1].COLUMNS:
        a, b = getattr(tables[2], column), getattr(tables[1], column)
        assert a.shape == b.shape and np.allclose(a, b, rtol=0.0, atol=1e-12), column
