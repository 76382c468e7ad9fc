"""gait_keys_ends: the start and end poses of many walks at once equal those of each walk alone,
bit for bit (a crowd's tables and one walk's build go through this code with different counts)."""

from __future__ import annotations

import numpy as np

from footfall.core import gait_keys
from footfall.core.gait import GaitParams
from footfall.core.gait_keys_ends import _end_pose, _end_poses, _start_row, _start_rows
from footfall.core.gait_keys_pushoff import _heel_strike_roll, _heel_strike_rolls
from footfall.core.gait_table import reach_m
from test_gait_support import BODY, scenario, scenario_names

PARAMS = GaitParams()
D_STAND = reach_m(PARAMS.knee_standing_rad, BODY)


def _places():
    """Every scenario's placements (Placement objects, as build_table made them), per walk."""
    out = []
    for name in scenario_names():
        spec, plan, _ = scenario(name)
        table = gait_keys.build_table(plan.steps, profile=spec.profile, path=spec.path, body=BODY, params=PARAMS,
                                      initial_left_s_m=plan.initial_left_s_m,
                                      initial_right_s_m=plan.initial_right_s_m, initial_z_m=plan.initial_z_m,
                                      complete=True)
        out.append((plan, table.places))
    return out


def _same(a, b) -> bool:
    a, b = np.asarray(a), np.asarray(b)
    return a.shape == b.shape and np.array_equal(a, b) and np.array_equal(np.signbit(a), np.signbit(b))


def test_end_poses_of_many_feet_are_each_pairs_own():
    pairs = [(places[k + 1], places[k]) for _, places in _places() for k in range(len(places) - 1)]
    poses, pitches = _end_poses([p[0] for p in pairs], [p[1] for p in pairs], BODY, PARAMS, D_STAND)
    assert poses.shape == (len(pairs), 2) and len(pitches) == len(pairs)
    for (land, stance), pose, pitch in zip(pairs, poses, pitches):
        one_pose, one_pitch = _end_pose(land, stance, BODY, PARAMS, D_STAND)
        assert _same(pose, one_pose) and _same(pitch, one_pitch)
    # (the split-stance heel rise is taken by some pairs, not all: both branches are compared)
    raised = [pitch != stance.pitch for (_, stance), pitch in zip(pairs, pitches)]
    assert any(raised) and not all(raised)


def test_heel_strike_rolls_of_many_feet_are_each_feet_own():
    rng = np.random.default_rng(7)
    backs = [p for _, places in _places() for p in places]
    # (every third pelvis out of the leg's reach: no roll fits, the nominal pitch is kept)
    height = np.where(np.arange(len(backs)) % 3 == 0, 2.0, rng.uniform(0.75, 0.92, len(backs)))
    pelvis = np.array([b.ankle_sz(BODY) for b in backs]) + np.stack([rng.uniform(0.1, 0.45, len(backs)), height],
                                                                    axis=-1)
    pitch3 = np.array([b.pitch for b in backs]) - rng.uniform(0.0, 0.6, len(backs))
    got = _heel_strike_rolls(pelvis, backs, BODY, PARAMS, pitch3)
    nominal = []
    for k, back in enumerate(backs):
        one = _heel_strike_roll(pelvis[k], back, BODY, PARAMS, float(pitch3[k]))
        assert _same(got[k], one), k
        nominal.append(one == back.pitch + PARAMS.heel_strike_roll_share * (pitch3[k] - back.pitch))
    assert any(nominal) and not all(nominal)          # a roll found, and none found, both compared


def test_start_rows_of_many_walks_are_each_walks_own():
    walks = [(plan, {1: places[0], -1: places[1]}, [1, -1] + [1 if st.foot == "left" else -1 for st in plan.steps])
             for plan, places in _places() if plan.steps]
    rows, states = _start_rows([w[1] for w in walks], [w[2][2] for w in walks],
                               np.array([float(w[0].steps[0].s_m) for w in walks]), BODY, PARAMS, D_STAND)
    assert len(rows) == len(states) == len(walks) > 1
    for (plan, current, sides), row, state in zip(walks, rows, states):
        one_rows: list = []
        one_state = _start_row(one_rows, current, sides, plan.steps, BODY, PARAMS, D_STAND)
        assert len(one_rows) == 1 and len(one_state) == len(state)
        for a, b in zip(one_state, state):
            assert _same(a, b)
        for key in ("t0", "dur", "ease", "phase", "step", "pivot", "r", "th", "yaw"):
            assert _same(one_rows[0][key], row[key]), key
        for leg, one_leg in zip(row["legs"], one_rows[0]["legs"]):
            assert leg.keys() == one_leg.keys()
            for key in leg:
                assert _same(leg[key], one_leg[key]), key
