"""build_tables: many walks' phase tables at once, each equal bit for bit to its own build_table;
the roll-grid filters and the compiled heading loop they rest on give the full computations' bits."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from footfall.core import gait_keys, turning
from footfall.core.gait import Frames, GaitParams, generate_frames, generate_frames_batch
from footfall.core.gait_keys_pushoff import K2_ANKLE_MARGIN_RAD, toe_off_cost
from footfall.core.gait_table import PhaseTable
from footfall.core.gait_table_grid import TOE_OFF_LIMIT_RAD, RollRows, first_fit, toe_off_choice
from footfall.core.gait_table_jit import placement_yaws
from footfall.core.gait_tables_many import build_tables
from footfall.core.ik import leg_ik
from footfall.core.path import Path2D
from footfall.core.plan import PlannerConfig
from footfall.core.profile import GroundProfile
from test_gait_support import BODY, flat_plan, scenario, scenario_names

PARAMS = GaitParams()


def _one(plan, profile, path, params=PARAMS, **kw):
    return gait_keys.build_table(plan.steps, profile=profile, path=path, body=BODY, params=params,
                                 initial_left_s_m=plan.initial_left_s_m, initial_right_s_m=plan.initial_right_s_m,
                                 initial_z_m=plan.initial_z_m, complete=True, **kw)


def _many(walks, params=PARAMS):
    return build_tables([p.steps for p, _, _ in walks], profiles=[g for _, g, _ in walks],
                        paths=[q for _, _, q in walks], initial_left_s_m=[p.initial_left_s_m for p, _, _ in walks],
                        initial_right_s_m=[p.initial_right_s_m for p, _, _ in walks],
                        initial_z_m=[p.initial_z_m for p, _, _ in walks], body=BODY, params=params)


def assert_same_table(ref: PhaseTable, got: PhaseTable, label) -> None:
    for column in PhaseTable.COLUMNS + ("t_end", "end_deficit"):
        a, b = getattr(ref, column), getattr(got, column)
        assert a.dtype == b.dtype and a.shape == b.shape, (label, column)
        assert np.array_equal(a, b), (label, column)
        assert np.array_equal(np.signbit(a), np.signbit(b)), (label, column)          # -0.0 too
    for name in ("end_s", "horizon_s", "_lift_off_s", "_k1_s", "_final_start_s", "prepared_rows"):
        assert getattr(ref, name) == getattr(got, name), (label, name)


def _random_walks(seed: int, count: int):
    """Seeded random terrains, every other one along a path with two random corners."""
    from footfall.core.walk import place_on_path, plan_walk
    from footfall.terrain.pieces import random_terrain

    rng = np.random.default_rng(seed)
    walks = []
    for k in range(count):
        profile = GroundProfile(random_terrain(rng, length_m=6.0))
        length = profile.s_max_m + 1.0
        path = Path2D.straight(length)
        if k % 2:
            heading = np.cumsum([0.0, *rng.uniform(-1.6, 1.6, 2)])
            legs = (length / 3 + 0.5) * np.stack([np.cos(heading), np.sin(heading)], axis=-1)
            path = Path2D(np.concatenate([np.zeros((1, 2)), np.cumsum(legs, axis=0)]))
        plan = plan_walk(profile, BODY, PlannerConfig(), start_s_m=0.3, goal_s_m=profile.s_max_m - 0.5)
        walks.append((place_on_path(plan, path, hip_width_m=BODY.hip_width_m), profile, path))
    return walks


def _flat(n: int, offset_m: float = 0.0):
    plan = flat_plan(n, step_m=0.6)
    if offset_m:
        shift = lambda st: dataclasses.replace(st, s_m=st.s_m + offset_m, lift_off_s_m=st.lift_off_s_m + offset_m,
                                               swing_control_points_sz=np.asarray(st.swing_control_points_sz)
                                               + [offset_m, 0.0])
        plan = dataclasses.replace(plan, steps=tuple(shift(st) for st in plan.steps),
                                   initial_left_s_m=offset_m, initial_right_s_m=offset_m)
    length = 0.6 * n + 3.0 + offset_m
    return plan, GroundProfile([[-2.0, 0.0], [length, 0.0]]), Path2D.straight(length)


def test_every_scenario_random_terrains_and_walks_of_any_length_in_one_batch_equal_their_own_builds():
    """One batch of mixed walks: every scenario (curved, stairs, gaps, obstacles), seeded random
    terrains, level walks of 0, 1, 2 and many steps; each table equals its own build."""
    walks = [(plan, spec.profile, spec.path) for spec, plan, _ in map(scenario, scenario_names())]
    walks += _random_walks(20261214, 4)
    walks += [_flat(n, offset_m=0.013 * n) for n in (0, 1, 2, 3, 40)]
    order = np.random.default_rng(5).permutation(len(walks))           # mixed lengths next to each other
    walks = [walks[k] for k in order]
    got = _many(walks)
    assert len(got) == len(walks)
    for (plan, profile, path), table in zip(walks, got, strict=True):
        assert_same_table(_one(plan, profile, path), table, len(plan.steps))
    assert {len(p.steps) for p, _, _ in walks} >= {0, 1, 2, 3, 40}


def test_a_batch_of_one_and_repeated_walks_equal_their_own_builds():
    spec, plan, _ = scenario("curved_180")
    for walks in ([(plan, spec.profile, spec.path)], [(plan, spec.profile, spec.path)] * 3):
        for table in _many(walks):
            assert_same_table(_one(plan, spec.profile, spec.path), table, "curved_180")


def test_the_per_step_pass_is_used_where_the_array_path_does_not_apply():
    """A later heel rise (heel_rise_t1 < 1) has no array path: each walk is built on its own, equal."""
    params = GaitParams(heel_rise_t1=0.6)
    spec, plan, _ = scenario("upstairs")
    walks = [_flat(6), (plan, spec.profile, spec.path)]
    for (plan, profile, path), table in zip(walks, _many(walks, params)):
        assert_same_table(_one(plan, profile, path, params=params), table, len(plan.steps))


def test_mismatched_lengths_are_named():
    plan, profile, path = _flat(3)
    with pytest.raises(ValueError, match=r"build_tables: 2 step sequences but 1 profiles, 2 paths"):
        build_tables([plan.steps, plan.steps], profiles=[profile], paths=[path, path], initial_left_s_m=[0.0, 0.0],
                     initial_right_s_m=[0.0, 0.0], initial_z_m=[0.0, 0.0], body=BODY, params=PARAMS)
    with pytest.raises(ValueError, match=r"1 initial_z_m"):
        build_tables([plan.steps, plan.steps], profiles=[profile] * 2, paths=[path, path], initial_left_s_m=[0.0, 0.0],
                     initial_right_s_m=[0.0, 0.0], initial_z_m=[0.0], body=BODY, params=PARAMS)
    assert build_tables([], profiles=[], paths=[], initial_left_s_m=[], initial_right_s_m=[], initial_z_m=[],
                        body=BODY, params=PARAMS) == []


def test_a_stream_resumed_from_a_batch_table_builds_the_same_table():
    """Batch tables keep no snapshots: resuming from one rebuilds the rows, to the same bits."""
    spec, plan, _ = scenario("downstairs")
    table = _many([(plan, spec.profile, spec.path)])[0]
    k = len(plan.steps) // 2
    again = gait_keys.build_table(plan.steps, profile=spec.profile, path=spec.path, body=BODY, params=PARAMS,
                                  initial_left_s_m=plan.initial_left_s_m, initial_right_s_m=plan.initial_right_s_m,
                                  initial_z_m=plan.initial_z_m, complete=True, resume=(table, k))
    assert_same_table(_one(plan, spec.profile, spec.path), again, "resumed")


def test_generate_frames_batch_of_mixed_walks_equals_each_walk():
    walks = [(plan, spec.profile, spec.path) for spec, plan, _ in (scenario("fig10a"), scenario("curved_180"))]
    walks += [_flat(1), _flat(2, offset_m=0.3)]
    batch = generate_frames_batch([w[0] for w in walks], [w[1] for w in walks], [w[2] for w in walks], BODY)
    for (plan, profile, path), got in zip(walks, batch, strict=True):
        one = generate_frames(plan, profile, path, BODY)
        for field in dataclasses.fields(Frames):
            assert np.array_equal(getattr(one, field.name), getattr(got, field.name)), field.name


def _full_grid(rolls, toe, pelvis, reach):
    """Every roll evaluated (the search as it was before the filters)."""
    r = rolls.row_of
    ankle = np.stack([toe[:, 0, None] - rolls.dx[r], toe[:, 1, None] - rolls.dz[r]], axis=-1)
    return rolls.pitch[r], ankle, toe_off_cost(rolls.pitch[r], ankle, pelvis, reach, BODY, PARAMS)


def test_the_roll_filters_give_the_full_grids_answers_on_random_feet():
    """Random back feet and pelvis positions (straight legs, out of reach, deep rolls, steep
    pitches): the filtered argmin and first fits equal those over every roll."""
    rng = np.random.default_rng(20261214)
    m = 600
    pitch = rng.choice([0.0, -0.0, 0.1, -0.2], m) + rng.normal(0.0, 0.05, m) * (rng.random(m) < 0.5)
    toe = np.stack([rng.uniform(-0.5, 0.5, m), rng.uniform(-0.05, 0.3, m)], axis=-1)
    pelvis = toe + np.stack([rng.uniform(-0.3, 0.8, m), rng.uniform(0.4, 1.0, m)], axis=-1)
    reach = BODY.leg_m - PARAMS.reach_margin_m
    rolls = RollRows(pitch, BODY)
    assert len(rolls.pitch) < m                                  # shared rows (equal pitches)
    p, ankle, (z, angle, cost) = _full_grid(rolls, toe, pelvis, reach)
    j, z_j, angle_j = toe_off_choice(rolls, toe, pelvis, reach, BODY, PARAMS)
    q = np.arange(m)
    want = np.argmin(cost, axis=1)
    best = cost[q, want]
    assert 0.2 < (best < TOE_OFF_LIMIT_RAD).mean() < 0.8         # steps decided by the filter, and not
    assert np.array_equal(j, want) and np.array_equal(z_j, z[q, want]) and np.array_equal(angle_j, angle[q, want])
    hip, knee, ok = leg_ik(np.broadcast_to(pelvis[:, None, :], ankle.shape), ankle, thigh_m=BODY.thigh_m,
                           shank_m=BODY.shank_m)
    a = p - (hip - knee) <= BODY.ankle_max_rad - K2_ANKLE_MARGIN_RAD
    nominal = p[q, want] * 0.4
    tests = {True: ok & (knee >= PARAMS.level_push_off.back_knee_rad) & a & (hip >= BODY.hip_min_rad + 0.05),
             False: ok & a & (p <= nominal[:, None] + 1e-12)}
    for level, good in tests.items():
        found, jf = first_fit(rolls, q, toe, pelvis, level=level, nominal=None if level else nominal, body=BODY,
                              params=PARAMS)
        assert np.array_equal(found, good.any(axis=1)), level
        assert np.array_equal(jf[found], np.argmax(good, axis=1)[found]), level
        assert 0 < found.sum() < m, level                          # both outcomes occur


def test_the_compiled_heading_loop_equals_placement_yaws_rad():
    rng = np.random.default_rng(11)
    checked = 0
    for _ in range(60):
        waypoints = np.cumsum(rng.normal(size=(int(rng.integers(2, 7)), 2)), axis=0)
        path = Path2D(waypoints)
        n = int(rng.integers(2, 40))
        s = np.sort(rng.uniform(-1.0, path.cumulative_s_m[-1] + 1.0, n)).tolist()
        side = [1, -1] + rng.choice([1, -1], n - 2).tolist()
        threshold = float(rng.uniform(0.1, 1.5))
        want = turning.placement_yaws_rad(path, s, side, threshold_rad=threshold)
        got = np.empty(n)
        placement_yaws(path.heading_at(np.array(s)), np.array(side, dtype=np.int64), np.array([0, n]), threshold, got)
        assert np.array_equal(want.view(np.int64), got.view(np.int64))
        checked += np.ptp(want) > math.radians(45.0)
    assert checked >= 10                                         # real turns among them


def test_all_walks_placed_at_once_equal_each_walks_own_placements():
    """PlacedFeet (every walk's placements in one pass) against place_feet walk by walk: every
    field of every Placement, settled feet (a toe over a break) and seated ones (yawed on a turn)
    among them."""
    from footfall.core.gait_keys_place import PlacedFeet, place_feet

    walks = [(plan, spec.profile, spec.path) for spec, plan, _ in map(scenario, scenario_names())]
    walks += _random_walks(7, 2) + [_flat(1), _flat(5, offset_m=0.21)]
    sides = [[1, -1] + [1 if st.foot == "left" else -1 for st in p.steps] for p, _, _ in walks]
    seg = np.concatenate([[0], np.cumsum([len(sd) for sd in sides])])
    initial = np.zeros(seg[-1], dtype=bool)
    initial[seg[:-1]] = initial[seg[:-1] + 1] = True
    fields = np.array([(st.s_m, st.z_m, st.pitch_rad) for p, _, _ in walks for st in p.steps], dtype=np.float64)
    feet = PlacedFeet(fields, initial, np.array([x for sd in sides for x in sd]), seg, [w[1] for w in walks],
                      [w[2] for w in walks], [p.initial_left_s_m for p, _, _ in walks],
                      [p.initial_right_s_m for p, _, _ in walks], [p.initial_z_m for p, _, _ in walks], BODY, PARAMS)
    settled = seated = 0
    for w, (plan, profile, path) in enumerate(walks):
        s_all = [plan.initial_left_s_m, plan.initial_right_s_m] + [float(st.s_m) for st in plan.steps]
        want = place_feet(plan.steps, s_all, sides[w], [], profile=profile, path=path, body=BODY, params=PARAMS,
                          initial_z_m=plan.initial_z_m)
        for k, p in enumerate(want):
            q = feet.at(int(seg[w]) + k)
            for name in ("side", "s", "ground_z", "pitch", "yaw", "seat_lift", "toe_ground_z"):
                assert getattr(p, name) == getattr(q, name), (w, k, name)
            for name in ("xy", "toe"):
                assert np.array_equal(getattr(p, name), getattr(q, name)), (w, k, name)
            assert (p.ankle is None) == (q.ankle is None) and np.array_equal(p.ankle_sz(BODY), q.ankle_sz(BODY))
            assert np.array_equal(feet.ankle[seg[w] + k], p.ankle_sz(BODY)), (w, k)
            settled += p.ankle is not None and p.seat_lift == 0.0
            seated += p.seat_lift > 0.0
    assert settled > 0 and seated > 0


def test_warm_kernels_reaches_every_roll_filter():
    """footfall warm's walks are too short for the filters (fewer than 24 steps use the whole
    grid): warm_kernels compiles or loads them, so a first long batch does not (a fresh process:
    this one may have run them already)."""
    import subprocess
    import sys

    code = ("from footfall.core import gait_table_jit as j\n"
            "from footfall.core.body import Body\n"
            "from footfall.core.gait import GaitParams\n"
            "from footfall.core.gait_table_grid import warm_kernels\n"
            "kernels = (j.toe_off_mask, j.first_fits, j.segment_argmin)\n"
            "before = [len(k.signatures) for k in kernels]\n"
            "warm_kernels(Body(), GaitParams())\n"
            "print(before, [len(k.signatures) for k in kernels])\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, check=True)
    assert out.stdout.split("\n")[0] == "[0, 0, 0] [1, 1, 1]", out.stdout + out.stderr


def test_a_batch_reuses_the_leg_block_only_once_no_table_holds_it():
    """gait_table_store._leg_store: a batch's leg columns may take the previous batch's block,
    but never while a table of that batch is alive (its columns would change under it)."""
    from footfall.core.profile import GroundProfile

    plans = [flat_plan(400, step_m=0.55 + 0.05 * (k % 3)) for k in range(6)]
    profile, path = GroundProfile([[-2.0, 0.0], [400.0, 0.0]]), Path2D.straight(400.0)
    walks = [(p, profile, path) for p in plans]
    first = _many(walks)
    kept = first[0].pitch0.copy()
    second = _many(walks)                                   # the first batch is alive: a new block
    assert not np.shares_memory(first[0].pitch0, second[0].pitch0)
    assert np.array_equal(first[0].pitch0, kept)
    block = second[0].pitch0.base                           # (its address only: a reference would hold it)
    lo, hi = block.ctypes.data, block.ctypes.data + block.nbytes
    del first, second, block
    third = _many(walks)                                    # nothing holds the last block: reused
    assert lo <= third[0].pitch0.ctypes.data < hi
    for got, plan in zip(third, plans):
        assert_same_table(_one(plan, profile, path), got, "reused")
