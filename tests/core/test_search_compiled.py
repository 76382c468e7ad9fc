"""The compiled bfp (search_fast / search_jit*) against the Python reference (search_bfp).

Same configuration, efficiency (bit for bit), depth, reasons and work counters at every call
of a walk, on every scenario and on seeded random terrains and oracles; the array caches
(search_store) against the Python ones they mirror.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import footfall.core.walk as walk_module
from footfall.core.legality import StepModel
from footfall.core.plan import PlannerConfig
from footfall.core.profile import GroundProfile
from footfall.core.search import StepTable, plan_horizon, to_um
from footfall.core.search_bfp import bfp
from footfall.core import search_fast
from footfall.core.search_fast import bfp_compiled
from footfall.core.search_jit import extend_rows
from footfall.core.search_store import StepStore, options_into
from footfall.io.body import load_body
from footfall.terrain.spec import load_terrain, scenario_names
from test_search import RandomOracle

BODY = load_body(None)


class TieOracle(RandomOracle):
    """Energies that depend on the step length only (rounded): like flat ground, many
    configurations tie, so the heap's order among equal efficiencies matters."""

    def evaluate_many(self, a, b, c):
        batch = super().evaluate_many(a, b, c)
        s = np.asarray(c, dtype=np.float64) - np.asarray(b, dtype=np.float64)
        batch.energy_j_per_kg = np.where(batch.legal, np.round(1.0 + 2.5 * s * s, 1), np.inf)
        return batch


def _walk_calls(model, config: PlannerConfig, *, start: float, goal: float, compiled: bool, starts,
                monkeypatch) -> tuple[list[tuple], object]:
    """Every planning call of a walk (its state and its whole result) and the plan."""
    kw = {} if starts is None else {"bfp_extra_starts_m": starts}
    table = StepTable(model, config, goal_s_m=goal, span_s_m=(start - config.max_step_m, goal + config.max_step_m),
                      compiled_bfp=compiled, **kw)
    calls = []

    def spy(*args, **kwargs):
        hp = plan_horizon(*args, **kwargs)
        calls.append((kwargs["lift_off_um"], kwargs["stance_um"], kwargs["horizon"], hp.landings_um,
                      hp.efficiency_m_kg_per_j, hp.depth, hp.reasons, tuple(sorted(hp.work.items()))))
        return hp

    monkeypatch.setattr(walk_module, "plan_horizon", spy)
    plan = walk_module.plan_walk_with(model, config, start_s_m=start, goal_s_m=goal, table=table)
    monkeypatch.undo()
    return calls, plan


def _same_walks(make_model, config, *, start, goal, starts, monkeypatch) -> int:
    ref, ref_plan = _walk_calls(make_model(), config, start=start, goal=goal, compiled=False, starts=starts,
                                monkeypatch=monkeypatch)
    jit, jit_plan = _walk_calls(make_model(), config, start=start, goal=goal, compiled=True, starts=starts,
                                monkeypatch=monkeypatch)
    assert jit == ref
    assert [st.s_m for st in jit_plan.steps] == [st.s_m for st in ref_plan.steps]
    assert (jit_plan.status, jit_plan.reason) == (ref_plan.status, ref_plan.reason)
    return len(ref)


@pytest.mark.parametrize("starts", [None, ()], ids=["bfp", "bfp-paper"])
@pytest.mark.parametrize("name", scenario_names())
def test_compiled_bfp_plans_every_scenario_call_for_call_like_the_reference(name, starts, monkeypatch):
    spec = load_terrain(name)
    config = PlannerConfig(kind="bfp", horizon=4, levels=13)
    calls = _same_walks(lambda: StepModel(spec.profile, BODY), config, start=spec.start_s_m, goal=spec.goal_s_m,
                        starts=starts, monkeypatch=monkeypatch)
    assert calls > 0


def _random_profile(rng: np.random.Generator) -> GroundProfile:
    """Flats, risers (up to 25 cm), short treads and slopes (tests/core/test_walk.py's mix)."""
    s, z = 0.0, 0.0
    pts = [[-2.0, 0.0], [0.0, 0.0]]
    while s < 6.0:
        kind = rng.choice(["flat", "riser", "slope"], p=[0.45, 0.35, 0.2])
        if kind == "flat":
            s += float(rng.uniform(0.25, 1.5))
        elif kind == "riser":
            z += float(rng.choice([-1, 1]) * rng.uniform(0.02, 0.25))
            pts.append([s, z])
            s += float(rng.uniform(0.27, 1.0))
        else:
            run = float(rng.uniform(0.5, 2.0))
            s += run
            z += run * math.tan(math.radians(float(rng.uniform(-12, 12))))
        pts.append([s, z])
    pts.append([s + 2.0, z])
    return GroundProfile(np.array(pts))


@pytest.mark.parametrize("seed", range(6))
def test_compiled_bfp_equals_the_reference_on_random_terrains(seed, monkeypatch):
    rng = np.random.default_rng(4200 + seed)
    profile = _random_profile(rng)
    config = PlannerConfig(kind="bfp", horizon=int(rng.integers(2, 5)), levels=int(rng.choice([7, 11, 13])))
    starts = None if seed % 2 == 0 else ()
    _same_walks(lambda: StepModel(profile, BODY), config, start=0.3, goal=6.0, starts=starts,
                monkeypatch=monkeypatch)


def test_compiled_bfp_equals_the_reference_on_random_oracles(monkeypatch):
    """Single calls, then a second call one step on (the extra start's hint) and one with a
    shorter horizon (a hint longer than the horizon takes the reference path)."""
    rng = np.random.default_rng(20261214)
    compared = 0
    paths = {"compiled": 0, "reference": 0}

    def counting(*args, **kwargs):
        res = bfp_compiled(*args, **kwargs)
        paths["reference" if res is None else "compiled"] += 1
        return res

    monkeypatch.setattr(search_fast, "bfp_compiled", counting)
    for _ in range(200):
        levels, n = int(rng.integers(3, 14)), int(rng.integers(1, 6))
        goal = float(rng.uniform(0.4, 5.0))
        seed, p_illegal = int(rng.integers(0, 2**32)), float(rng.uniform(0.0, 0.7))
        holes = [(x, x + rng.uniform(0.05, 0.4)) for x in rng.uniform(0.3, 4.0, int(rng.integers(0, 4)))]
        cands = rng.uniform(0.0, 4.5, int(rng.integers(0, 12)))
        budget = int(rng.choice([1, 4, 64]))
        oracle = TieOracle if rng.random() < 0.4 else RandomOracle
        tables = [StepTable(oracle(seed, p_illegal=p_illegal, candidates=cands, holes=holes),
                            PlannerConfig(horizon=n, levels=levels), goal_s_m=goal, span_s_m=(-1.0, 6.0),
                            compiled_bfp=compiled) for compiled in (False, True)]
        lift = int(to_um(rng.uniform(-0.9, 0.0)))
        states = [(lift, 0, n)]
        results = []
        for table in tables:
            out = []
            a, b, h = states[0]
            for step in range(3):
                res = bfp(table, a, b, h, init_budget=budget)
                out.append((res.landings_um, res.efficiency_m_kg_per_j, res.init_visited, res.bfp_expanded,
                            res.fallback))
                if res.landings_um is None:
                    break
                a, b, h = b, res.landings_um[0], max(1, h - step)
                if b >= table.goal_um:
                    break
            results.append(out)
        assert results[1] == results[0]
        compared += len(results[0])
    assert compared > 200
    assert paths["compiled"] > 200


def test_a_resumed_plan_longer_than_the_horizon_takes_the_reference_path(monkeypatch):
    """After a 4-step call, a 2-step call whose second start resumes from a 4-step plan (the
    walk shortened its horizon before a wall): the reference's behaviour, by the reference."""
    paths = []

    def counting(*args, **kwargs):
        res = bfp_compiled(*args, **kwargs)
        paths.append(res is None)
        return res

    monkeypatch.setattr(search_fast, "bfp_compiled", counting)
    rng = np.random.default_rng(12)
    for _ in range(10):
        seed = int(rng.integers(0, 2**32))
        tables = [StepTable(RandomOracle(seed, p_illegal=0.2), PlannerConfig(horizon=4, levels=13), goal_s_m=9.0,
                            span_s_m=(-1.0, 10.0), compiled_bfp=compiled) for compiled in (False, True)]
        out = []
        for table in tables:
            first = bfp(table, -600_000, 0, 4)
            table.bfp_hints[1] = (0, first.landings_um)
            second = bfp(table, 0, first.landings_um[0], 2)
            out.append((first.landings_um, first.efficiency_m_kg_per_j, second.landings_um,
                        second.efficiency_m_kg_per_j, second.init_visited, second.bfp_expanded))
        assert out[1] == out[0]
    assert paths.count(True) == 10 and paths.count(False) == 10


def test_options_in_numba_equal_the_tables():
    rng = np.random.default_rng(77)
    for _ in range(40):
        oracle = RandomOracle(int(rng.integers(0, 2**32)), candidates=rng.uniform(0.0, 4.5, int(rng.integers(0, 30))),
                              holes=[(x, x + rng.uniform(0.02, 0.4)) for x in rng.uniform(0.0, 4.0, 4)])
        config = PlannerConfig(levels=int(rng.integers(2, 14)), max_step_m=float(rng.uniform(0.6, 1.2)))
        table = StepTable(oracle, config, goal_s_m=float(rng.uniform(1.0, 4.0)), span_s_m=(-1.0, 5.0))
        store = table.store
        out = np.zeros(store.options_width, dtype=np.int64)
        for b in to_um(rng.uniform(-1.0, 4.5, 30)).tolist() + [table.goal_um - 1, table.goal_um]:
            count = options_into(out, 0, b, store.ostate)
            assert out[:count].tolist() == table.options(b).tolist()


def test_snapping_in_numba_equals_the_reference():
    rng = np.random.default_rng(5)
    oracle = RandomOracle(3, candidates=rng.uniform(0.0, 4.5, 20), holes=[(1.0, 1.3), (2.0, 2.05)])
    table = StepTable(oracle, PlannerConfig(levels=9), goal_s_m=3.5, span_s_m=(-1.0, 5.0))
    from footfall.core.search_bfp import _Space
    space = _Space(table, -600_000, 0, 3)
    store = table.store
    rows = np.zeros((1, 3), dtype=np.int64)
    for _ in range(300):
        b = int(to_um(rng.uniform(-0.5, 3.6)))
        opts = table.options(b)
        if len(opts) > 1 and rng.random() < 0.5:        # a tie: exactly between two options
            j = int(rng.integers(1, len(opts)))
            length = int(opts[j - 1] + opts[j]) // 2 - b if (opts[j - 1] + opts[j]) % 2 == 0 else int(opts[j]) - b
        else:
            length = int(rng.integers(-200_000, 1_400_000))
        filled = extend_rows(rows, 0, 0, rows, 0, 0, 0, length, b, 1, store.otab, store.opool, store.ostate)
        expected = space.snap(b, length)
        if store.ostate[2]:                      # options tables full: grow and ask again
            store.grow_options()
            filled = extend_rows(rows, 0, 0, rows, 0, 0, 0, length, b, 1, store.otab, store.opool, store.ostate)
        assert (filled, rows[0, 0] if filled > 0 else None) == ((-1, None) if expected is None else (1, expected))


def test_step_store_keeps_every_step_through_growth():
    rng = np.random.default_rng(9)
    store = StepStore(levels_um=np.arange(13) * 50_000 + 300_000, candidates_um=np.zeros(0, np.int64),
                      candidate_run=np.zeros(0, np.int64), runs_um=np.zeros((0, 2), np.int64), goal_um=9_000_000,
                      window_um=50_000, candidate_min_um=150_000, max_um=900_000)
    seen = {}
    for _ in range(12):
        k = int(rng.integers(1, 900))
        abc = rng.integers(-3_000_000, 9_000_000, (k, 3))
        legal = rng.random(k) < 0.5
        energy = rng.uniform(0.5, 4.0, k)
        reason = rng.integers(0, 9, k)
        store.insert(abc[:, 0], abc[:, 1], abc[:, 2], legal, energy, reason)
        for t, lg, en, rs in zip(map(tuple, abc.tolist()), legal.tolist(), energy.tolist(), reason.tolist()):
            seen[t] = (lg, en, rs)
    keys = np.array(list(seen), dtype=np.int64)
    found, legal, energy, reason = store.query(keys[:, 0], keys[:, 1], keys[:, 2])
    assert found.all() and store.steps == len(seen)
    assert list(zip(legal.tolist(), energy.tolist(), reason.tolist())) == list(seen.values())
    missing = store.query(keys[:, 0] + 1, keys[:, 1], keys[:, 2])[0]
    assert not missing.any()


def test_compiled_steps_are_visible_to_the_python_lookups():
    """Steps the compiled bfp evaluated (store only) answer peek / lookup without a model call."""
    oracle = RandomOracle(8, p_illegal=0.2)
    table = StepTable(oracle, PlannerConfig(horizon=4, levels=13), goal_s_m=20.0, span_s_m=(0.0, 21.0))
    res = bfp(table, 0, 0, 4)
    calls = oracle.calls
    p = [0, 0, *res.landings_um]
    got = table.lookup([(p[k], p[k + 1], p[k + 2]) for k in range(4)])
    assert oracle.calls == calls and all(g[0] for g in got)
    assert (res.landings_um[-1] / 1e6) / sum(g[1] for g in got) == res.efficiency_m_kg_per_j


def test_tiny_request_lists_and_pools_give_the_same_result():
    """A round that fills its request list or its configuration pool (FULL) is evaluated or
    grown and run again: many more rounds, the same answer."""
    rng = np.random.default_rng(31)
    rounds_seen = 0
    for _ in range(25):
        levels, n = int(rng.integers(3, 14)), int(rng.integers(1, 5))
        seed, p_illegal = int(rng.integers(0, 2**32)), float(rng.uniform(0.0, 0.6))
        tables = [StepTable(RandomOracle(seed, p_illegal=p_illegal),
                            PlannerConfig(horizon=n, levels=levels), goal_s_m=3.0, span_s_m=(-1.0, 4.0),
                            compiled_bfp=compiled) for compiled in (False, True)]
        ref = bfp(tables[0], -500_000, 0, n)
        small = bfp_compiled(tables[1], -500_000, 0, n, init_budget=64, max_expansions=20_000,
                             extra_starts_um=tables[1].bfp_extra_starts_um, request_cap=2, pool_cap=2,
                             max_rounds=100_000)
        assert small is not None
        assert (small.landings_um, small.efficiency_m_kg_per_j, small.init_visited, small.bfp_expanded,
                small.fallback) == (ref.landings_um, ref.efficiency_m_kg_per_j, ref.init_visited, ref.bfp_expanded,
                                    ref.fallback)
        rounds_seen += tables[1].model_calls
    assert rounds_seen > 25 * 3                  # the caps really forced extra rounds


def test_misleading_guesses_change_the_rounds_never_the_result():
    """The surrogate only steers the guesses (search_jit.py): scrambled, with wrong energies and
    legality on every stored pair of lengths, the same- and nearest-lengths guesses mislead
    the rounds, and each call still returns the reference's configuration bit for bit."""
    rng = np.random.default_rng(1412)
    work = {"scrambled": 0, "plain": 0}
    for _ in range(20):
        levels, n = int(rng.integers(5, 14)), int(rng.integers(2, 5))
        seed, p_illegal = int(rng.integers(0, 2**32)), float(rng.uniform(0.0, 0.5))
        tables = [StepTable(RandomOracle(seed, p_illegal=p_illegal), PlannerConfig(horizon=n, levels=levels),
                            goal_s_m=4.0, span_s_m=(-1.0, 5.0), compiled_bfp=compiled)
                  for compiled in (False, True, True)]
        a, b = -500_000, 0
        for _step in range(4):
            store = tables[1].store
            used = store.skeys[:, 0] != np.iinfo(np.int64).min
            store.sval[used, 0] = rng.random(int(used.sum())) < 0.5
            store.sval[used, 1] = rng.uniform(0.01, 50.0, int(used.sum()))
            ref, got, plain = (bfp(t, a, b, n) for t in tables)
            for res in (got, plain):
                assert (res.landings_um, res.efficiency_m_kg_per_j, res.init_visited, res.bfp_expanded,
                        res.fallback) == (ref.landings_um, ref.efficiency_m_kg_per_j, ref.init_visited,
                                          ref.bfp_expanded, ref.fallback)
            if got.landings_um is None or got.landings_um[0] >= tables[1].goal_um:
                break
            a, b = b, got.landings_um[0]
        work["scrambled"] += tables[1].model_calls + tables[1].triples_evaluated
        work["plain"] += tables[2].model_calls + tables[2].triples_evaluated
    assert work["scrambled"] > work["plain"]     # the scrambled guesses really cost more work
