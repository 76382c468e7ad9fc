"""The compiled lowering pass and frame evaluation (gait_jit.py) against the numpy reference (gait_ref.py).

Every scenario in config/terrains and seeded random terrains (straight and cornered paths): the
same table prepared and evaluated both ways gives the same frames (floats to 1e-9, codes
exactly) and the same lowering and swing lifts; a table grown step by step (a stream's) too.
"""

from __future__ import annotations

import copy
import dataclasses
import math

import numpy as np
import pytest

from footfall.core import gait_eval, gait_keys, gait_ref
from footfall.core.gait import Frames, GaitParams
from footfall.core.path import Path2D
from footfall.core.plan import PlannerConfig
from footfall.core.profile import GroundProfile
from test_gait_support import BODY, scenario, scenario_names

PARAMS = GaitParams()
TOL = 1e-9


def _table(plan, profile, path, steps=None, *, complete=True, resume=None):
    return gait_keys.build_table(plan.steps if steps is None else steps, profile=profile, path=path, body=BODY,
                                 params=PARAMS, initial_left_s_m=plan.initial_left_s_m,
                                 initial_right_s_m=plan.initial_right_s_m, initial_z_m=plan.initial_z_m,
                                 complete=complete, resume=resume)


def _frame_count(table) -> int:
    return int(math.floor(table.end_s * PARAMS.fps + 1e-9)) + 1


def assert_frames_close(a: Frames, b: Frames, what: str = "") -> None:
    assert len(a) == len(b), what
    for field in dataclasses.fields(Frames):
        x, y = np.asarray(getattr(a, field.name)), np.asarray(getattr(b, field.name))
        assert x.shape == y.shape and x.dtype == y.dtype, (what, field.name)
        if x.dtype.kind == "f":
            assert np.isfinite(y).all(), (what, field.name)
            assert np.abs(x - y).max(initial=0.0) <= TOL, (what, field.name, np.abs(x - y).max())
        else:
            assert np.array_equal(x, y), (what, field.name)


def assert_same_walk(plan, profile, path, what: str) -> None:
    ref_table = _table(plan, profile, path)
    jit_table = copy.deepcopy(ref_table)
    frames = np.arange(_frame_count(ref_table))
    ref = gait_ref.evaluate(ref_table, frames, profile=profile, path=path, body=BODY, params=PARAMS)
    got = gait_eval.evaluate(jit_table, frames, profile=profile, path=path, body=BODY, params=PARAMS)
    assert_frames_close(ref, got, what)
    for name in ("lower", "swing_lift", "end_deficit"):
        assert np.abs(getattr(ref_table, name) - getattr(jit_table, name)).max() <= TOL, (what, name)
    assert jit_table.prepared_rows == ref_table.prepared_rows == len(ref_table)


@pytest.mark.filterwarnings("ignore::RuntimeWarning")
@pytest.mark.parametrize("name", scenario_names())
def test_compiled_evaluation_equals_the_reference_on_every_scenario(name):
    spec, plan, _ = scenario(name)
    assert_same_walk(plan, spec.profile, spec.path, name)


def _cornered_path(rng: np.random.Generator, length_m: float) -> Path2D:
    """A path with 2-3 corners of up to 70 degrees, at least ``length_m`` long."""
    points, heading, pos = [np.zeros(2)], 0.0, np.zeros(2)
    legs = int(rng.integers(3, 5))
    for i in range(legs):
        run = length_m / legs + (1.0 if i == legs - 1 else 0.0)
        pos = pos + run * np.array([math.cos(heading), math.sin(heading)])
        points.append(pos)
        heading += math.radians(float(rng.uniform(-70.0, 70.0)))
    return Path2D(np.array(points))


@pytest.mark.filterwarnings("ignore::RuntimeWarning")
def test_compiled_evaluation_equals_the_reference_on_seeded_random_terrains():
    from footfall.core.walk import place_on_path, plan_walk
    from footfall.terrain.pieces import random_terrain

    rng = np.random.default_rng(20261214)
    walked = 0
    for k in range(5):
        profile = GroundProfile(random_terrain(rng, length_m=6.0))
        plan = plan_walk(profile, BODY, PlannerConfig(), start_s_m=0.3, goal_s_m=profile.s_max_m - 0.5)
        if k % 2:
            path = _cornered_path(rng, profile.s_max_m + 1.0)
            plan = place_on_path(plan, path, hip_width_m=BODY.hip_width_m)
        else:
            path = Path2D.straight(profile.s_max_m + 1.0)
        assert_same_walk(plan, profile, path, f"random terrain {k}")
        walked += len(plan.steps) > 2
    assert walked >= 3


@pytest.mark.filterwarnings("ignore::RuntimeWarning")
@pytest.mark.parametrize("name", ["curved_180", "upstairs", "fig11_obstacle"])
def test_a_table_grown_a_step_at_a_time_is_prepared_like_the_reference(name):
    """The stream's path: resumed table builds, each prepared incrementally (rows kept), and
    frames evaluated block by block."""
    spec, plan, _ = scenario(name)
    ref_t = jit_t = None
    pulled = 0
    for i in range(1, len(plan.steps) + 1):
        done = i == len(plan.steps)
        ref_t = _table(plan, spec.profile, spec.path, plan.steps[:i], complete=done,
                       resume=None if ref_t is None else (ref_t, i - 2) if i > 2 else None)
        jit_t = _table(plan, spec.profile, spec.path, plan.steps[:i], complete=done,
                       resume=None if jit_t is None else (jit_t, i - 2) if i > 2 else None)
        last = _frame_count(ref_t) if done else int(math.ceil(ref_t.horizon_s * PARAMS.fps - 1e-9))
        frames = np.arange(pulled, last)
        ref = gait_ref.evaluate(ref_t, frames, profile=spec.profile, path=spec.path, body=BODY, params=PARAMS)
        got = gait_eval.evaluate(jit_t, frames, profile=spec.profile, path=spec.path, body=BODY, params=PARAMS)
        assert_frames_close(ref, got, f"{name} step {i}")
        for col in ("lower", "swing_lift", "end_deficit"):
            assert np.abs(getattr(ref_t, col) - getattr(jit_t, col)).max() <= TOL, (name, i, col)
        pulled = last


@pytest.mark.filterwarnings("ignore::RuntimeWarning")
def test_any_frame_indices_unsorted_repeated_or_past_the_end():
    spec, plan, _ = scenario("downstairs")
    table = _table(plan, spec.profile, spec.path)
    n = _frame_count(table)
    rng = np.random.default_rng(3)
    frames = np.concatenate([rng.integers(-5, n + 30, 200), [0, 0, n - 1, n + 100]])
    ref = gait_ref.evaluate(copy.deepcopy(table), frames, profile=spec.profile, path=spec.path, body=BODY,
                            params=PARAMS)
    got = gait_eval.evaluate(table, frames, profile=spec.profile, path=spec.path, body=BODY, params=PARAMS)
    assert_frames_close(ref, got)
    assert len(gait_eval.evaluate(table, np.arange(0), profile=spec.profile, path=spec.path, body=BODY,
                                  params=PARAMS)) == 0


@pytest.mark.filterwarnings("ignore::RuntimeWarning")
def test_many_agents_in_one_call_equal_each_alone_bit_for_bit():
    names = ["flat", "curved_180", "upstairs", "downhill", "fig10b"]
    walks = [scenario(n) for n in names]
    tables = [_table(p, s.profile, s.path) for s, p, _ in walks]
    alone = [gait_eval.evaluate(copy.deepcopy(t), np.arange(_frame_count(t)), profile=s.profile, path=s.path,
                                body=BODY, params=PARAMS) for t, (s, _, _) in zip(tables, walks)]
    rng = np.random.default_rng(11)
    picks = [np.arange(_frame_count(t)) for t in tables]
    picks[2] = np.arange(0)                       # an agent with nothing to evaluate
    picks[3] = rng.permutation(picks[3])          # in any order
    got = gait_eval.evaluate_many(tables, picks, profiles=[s.profile for s, _, _ in walks],
                                  paths=[s.path for s, _, _ in walks], body=BODY, params=PARAMS)
    for name, one, many, pick in zip(names, alone, got, picks, strict=True):
        assert len(many) == len(pick)
        for field in dataclasses.fields(Frames):
            assert np.array_equal(getattr(one, field.name)[pick], getattr(many, field.name)), (name, field.name)
    assert gait_eval.evaluate_many([], [], profiles=[], paths=[], body=BODY, params=PARAMS) == []
