"""The footstep search over a generic step oracle: exact == brute force, exact >= bfp, BFP's rules.

The search only asks a step model two things (``evaluate_many`` and ``candidate_positions``;
``support`` to find the stretches the lattice misses), so a seeded random oracle that answers
them deterministically per (lift-off, stance, landing) triple is a real test of the search
itself: on every such oracle the DP + Dinkelbach optimum must equal exhaustive enumeration.
"""

from __future__ import annotations

import heapq
import itertools
from types import SimpleNamespace

import numpy as np
import pytest

from footfall.core.plan import PlannerConfig
from footfall.core.search import StepTable, enumerate_horizon, plan_horizon, plan_whole, to_um
from footfall.core.search_bfp import _Space, bfp
from footfall.core.search_exact import build_graph, dinkelbach
from footfall.core.walk import plan_walk_with


def _mix(x: np.ndarray) -> np.ndarray:
    x = (x ^ (x >> np.uint64(33))) * np.uint64(0xFF51AFD7ED558CCD)
    x = (x ^ (x >> np.uint64(33))) * np.uint64(0xC4CEB9FE1A85EC53)
    return x ^ (x >> np.uint64(33))


class RandomOracle:
    """Legality and energy as a fixed pseudo-random function of the (quantised) triple.

    ``p_illegal``: chance a step is illegal; energy = 1 + 2.5 s^2 + noise (J/kg, > 0);
    ``holes``: (k, 2) stretches where a foot cannot stand (support false, steps there illegal).
    """

    def __init__(self, seed: int, *, p_illegal: float = 0.3, candidates=(), holes=()) -> None:
        self.seed = np.uint64(seed)
        self.p_illegal = p_illegal
        self.candidates = np.sort(np.asarray(candidates, dtype=np.float64))
        self.holes = np.asarray(holes, dtype=np.float64).reshape(-1, 2)
        self.calls = 0
        self.triples = 0

    def _u(self, a, b, c, salt: int) -> np.ndarray:
        def q(v):
            return np.round(np.asarray(v) * 1e6).astype(np.int64).astype(np.uint64)
        with np.errstate(over="ignore"):
            h = _mix(q(a) * np.uint64(0x9E3779B97F4A7C15) + self.seed + np.uint64(salt))
            h = _mix(h ^ q(b))
            h = _mix(h ^ (q(c) * np.uint64(31)))
        return (h >> np.uint64(11)).astype(np.float64) / 2.0**53

    def support(self, s_m):
        s = np.asarray(s_m, dtype=np.float64)
        ok = np.ones(s.shape, dtype=bool)
        for lo, hi in self.holes:
            ok &= ~((s >= lo) & (s <= hi))
        return ok, np.where(ok, 0.0, np.nan), np.where(ok, 0.0, np.nan)

    def evaluate_many(self, a, b, c):
        self.calls += 1
        a, b, c = (np.asarray(x, dtype=np.float64) for x in (a, b, c))
        self.triples += len(c)
        s = c - b
        legal = (self._u(a, b, c, 1) >= self.p_illegal) & self.support(c)[0] & (s > 0)
        energy = np.where(legal, 1.0 + 2.5 * s * s + 0.5 * self._u(a, b, c, 2), np.inf)
        n = len(c)
        return SimpleNamespace(legal=legal, reason=np.where(legal, 0, 4), energy_j_per_kg=energy,
                               rise_m=np.zeros(n), landing_z_m=np.zeros(n), landing_pitch_rad=np.zeros(n),
                               control_points_sz=np.zeros((n, 4, 2)))

    def candidate_positions(self, lo, hi):
        return self.candidates[(self.candidates >= lo) & (self.candidates <= hi)]


def _random_case(rng: np.random.Generator, *, kind: str = "exact"):
    levels = int(rng.integers(3, 9))
    horizon = int(rng.integers(1, 5))
    goal = float(rng.uniform(0.4, 4.0))
    holes = [(x, x + rng.uniform(0.05, 0.4)) for x in rng.uniform(0.3, 4.0, int(rng.integers(0, 4)))]
    oracle = RandomOracle(int(rng.integers(0, 2**32)), p_illegal=float(rng.uniform(0.0, 0.6)),
                          candidates=rng.uniform(0.0, 4.5, int(rng.integers(0, 12))), holes=holes)
    config = PlannerConfig(kind=kind, horizon=horizon, levels=levels)
    table = StepTable(oracle, config, goal_s_m=goal, span_s_m=(-1.0, 5.0))
    return oracle, config, table, horizon


def _efficiency(table: StepTable, lift: int, stance: int, landings) -> float:
    p = [lift, stance, *landings]
    res = table.lookup([(p[k], p[k + 1], p[k + 2]) for k in range(len(landings))])
    assert all(r[0] for r in res)
    return (landings[-1] - stance) / 1e6 / sum(r[1] for r in res)


def test_exact_equals_enumeration_and_beats_bfp_on_random_oracles():
    rng = np.random.default_rng(20261213)
    compared = 0
    for _ in range(120):
        _, _, table, n = _random_case(rng)
        lift = int(to_um(rng.uniform(-0.9, 0.0)))
        stance = 0
        ex = plan_horizon(table, lift_off_um=lift, stance_um=stance, horizon=n, kind="exact")
        bf = plan_horizon(table, lift_off_um=lift, stance_um=stance, horizon=n, kind="bfp")
        en = enumerate_horizon(table, lift_off_um=lift, stance_um=stance, horizon=n)
        if en is None:
            assert not ex.feasible and not bf.feasible
            continue
        compared += 1
        assert ex.efficiency_m_kg_per_j == pytest.approx(en[0], abs=1e-9)
        assert _efficiency(table, lift, stance, ex.landings_um) == pytest.approx(en[0], abs=1e-9)
        assert bf.feasible
        assert ex.efficiency_m_kg_per_j >= bf.efficiency_m_kg_per_j - 1e-12
        assert _efficiency(table, lift, stance, bf.landings_um) == pytest.approx(bf.efficiency_m_kg_per_j)
    assert compared > 60


def test_final_configurations_have_n_steps_or_end_at_the_goal():
    rng = np.random.default_rng(7)
    for _ in range(60):
        _, _, table, n = _random_case(rng)
        for kind in ("exact", "bfp"):
            hp = plan_horizon(table, lift_off_um=0, stance_um=0, horizon=n, kind=kind)
            if not hp.feasible:
                continue
            landings = hp.landings_um
            assert len(landings) == n or landings[-1] >= table.goal_um
            assert all(x < table.goal_um for x in landings[:-1])
            assert all(b < c for b, c in zip((0, *landings), landings))
            assert landings[-1] <= table.goal_um + table.window_um


def test_dinkelbach_ends_in_few_iterations_at_a_fixed_point():
    rng = np.random.default_rng(11)
    for _ in range(30):
        _, _, table, n = _random_case(rng)
        graph = build_graph(table, 0, 0, n)
        if not graph.has_final:
            continue
        eff, _, iterations = dinkelbach(graph)
        assert iterations <= 10
        # no configuration has sum(s) - eff * sum(E) > 0 (that is what optimal means)
        best = enumerate_horizon(table, lift_off_um=0, stance_um=0, horizon=n)
        assert best[0] <= eff + 1e-12


def test_bfp_returns_a_local_optimum_of_the_grid():
    rng = np.random.default_rng(3)
    checked = 0
    for _ in range(60):
        _, _, table, n = _random_case(rng, kind="bfp")
        res = bfp(table, 0, 0, n)
        if res.landings_um is None:
            continue
        space = _Space(table, 0, 0, n)
        scores = [s for s in space.score(space.neighbours(res.landings_um)) if s is not None]
        assert all(s <= res.efficiency_m_kg_per_j + 1e-12 for s in scores)
        checked += 1
    assert checked > 30


def test_the_second_start_never_loses_to_the_papers_search():
    rng = np.random.default_rng(11)
    better = 0
    for _ in range(40):
        _, _, table, n = _random_case(rng, kind="bfp")
        single = bfp(table, 0, 0, n, extra_starts_um=())
        multi = bfp(table, 0, 0, n)
        assert (single.landings_um is None) == (multi.landings_um is None)
        if single.landings_um is None:
            continue
        assert multi.efficiency_m_kg_per_j >= single.efficiency_m_kg_per_j
        better += multi.efficiency_m_kg_per_j > single.efficiency_m_kg_per_j
        best = enumerate_horizon(table, lift_off_um=0, stance_um=0, horizon=n)
        assert multi.efficiency_m_kg_per_j <= best[0] + 1e-12
    assert better > 0


def test_find_init_returns_q_init_when_it_is_legal():
    oracle = RandomOracle(1, p_illegal=0.0)
    config = PlannerConfig(horizon=4, levels=13)
    table = StepTable(oracle, config, goal_s_m=50.0, span_s_m=(0.0, 60.0))
    res = bfp(table, 0, 0, 4, extra_starts_um=())       # the paper's single start
    assert res.init_visited == 1 and not res.fallback
    # breadth-first then best-first: far fewer steps evaluated than the K^n grid
    assert oracle.triples < 13 ** 2


def test_search_ends_quickly_when_nothing_is_legal():
    oracle = RandomOracle(5, p_illegal=1.0)
    config = PlannerConfig(horizon=4, levels=13)
    table = StepTable(oracle, config, goal_s_m=10.0, span_s_m=(0.0, 11.0))
    for kind in ("bfp", "exact"):
        hp = plan_horizon(table, lift_off_um=0, stance_um=0, horizon=4, kind=kind)
        assert not hp.feasible and hp.depth == 0
        assert len(hp.reasons) == 13
    assert oracle.calls <= 8


def test_options_lattice_goal_and_missed_candidates():
    # a hole covers every lattice landing from 0 between 0.42 and 0.58; a candidate at 0.6 is
    # beside the lattice landing 0.6 (same supported stretch: not added), one at 0.415 is in a
    # stretch of its own that the lattice misses (added).
    oracle = RandomOracle(2, candidates=[0.415, 0.6, 0.61], holes=[(0.42, 0.58)])
    config = PlannerConfig(levels=13)
    table = StepTable(oracle, config, goal_s_m=2.0, span_s_m=(-1.0, 3.0))
    opts = table.options(0).tolist()
    assert opts == sorted(set(opts))
    lattice = to_um(config.step_levels_m()).tolist()
    assert set(lattice) <= set(opts)
    assert 415000 not in opts        # 0.40 lattice landing shares its stretch (0 .. 0.42)
    assert 600000 not in opts or 600000 in lattice
    assert 610000 not in opts
    table2 = StepTable(RandomOracle(2, candidates=[0.415], holes=[(0.36, 0.41), (0.42, 0.58)]), config,
                       goal_s_m=2.0, span_s_m=(-1.0, 3.0))
    assert 415000 in table2.options(0).tolist()
    # the goal is an option from every stance within one maximal step, nothing lies past the window
    near = table.options(1_500_000).tolist()
    assert 2_000_000 in near and max(near) <= 2_000_000 + table.window_um
    assert 2_000_000 not in table.options(1_000_000).tolist()


def _brute_force_whole(table: StepTable, lift: int, stance: int, max_steps: int):
    """Least energy of any complete walk, by uniform-cost search over explicit sequences."""
    heap = [(0.0, lift, stance, 0)]
    while heap:
        cost, a, b, k = heapq.heappop(heap)
        if b >= table.goal_um:
            return cost
        if k == max_steps:
            continue
        for c in table.options(b).tolist():
            legal, energy, _ = table.lookup([(a, b, c)])[0]
            if legal:
                heapq.heappush(heap, (cost + energy, b, c, k + 1))
    return None


def test_whole_walk_is_the_least_energy_complete_walk():
    rng = np.random.default_rng(99)
    for _ in range(25):
        goal = float(rng.uniform(0.5, 2.2))
        oracle = RandomOracle(int(rng.integers(0, 2**32)), p_illegal=float(rng.uniform(0, 0.5)))
        config = PlannerConfig(kind="exact", horizon=0, levels=int(rng.integers(3, 6)))
        table = StepTable(oracle, config, goal_s_m=goal, span_s_m=(-1, 3))
        whole = plan_whole(table, 0, 0)
        expected = _brute_force_whole(table, 0, 0, max_steps=12)
        if expected is None:
            assert not whole.complete
            continue
        assert whole.complete
        assert whole.energy_j_per_kg == pytest.approx(expected, abs=1e-9)
        p = [0, 0, *whole.landings_um]
        res = table.lookup([(p[k], p[k + 1], p[k + 2]) for k in range(len(whole.landings_um))])
        assert all(r[0] for r in res)
        assert sum(r[1] for r in res) == pytest.approx(whole.energy_j_per_kg)


def test_walk_over_an_oracle_alternates_feet_and_reaches_the_goal():
    oracle = RandomOracle(42, p_illegal=0.2)
    for kind, horizon in (("bfp", 3), ("exact", 3), ("exact", 0)):
        config = PlannerConfig(kind=kind, horizon=horizon, levels=7)
        seen = []
        plan = plan_walk_with(oracle, config, start_s_m=0.0, goal_s_m=5.0, on_step=seen.append)
        assert plan.status == "complete", plan.reason
        assert [st.foot for st in plan.steps] == [("left", "right")[i % 2] for i in range(len(plan.steps))]
        assert list(plan.steps) == seen
        assert plan.steps[-1].s_m >= 5.0 and all(st.s_m < 5.0 for st in plan.steps[:-1])
        assert len(plan.planning_ms) == (1 if horizon == 0 else len(plan.steps))
        for prev, st in itertools.pairwise(plan.steps):
            assert st.lift_off_s_m == pytest.approx(plan.steps[st.index - 2].s_m if st.index >= 2 else 0.0)
            assert st.length_m == pytest.approx(st.s_m - prev.s_m)


def test_walk_energy_whole_le_receding():
    rng = np.random.default_rng(5)
    for _ in range(6):
        oracle = RandomOracle(int(rng.integers(0, 2**32)), p_illegal=0.25)
        goal = float(rng.uniform(2.0, 4.0))
        energies = {}
        for kind, horizon in (("bfp", 4), ("exact", 4), ("exact", 0)):
            plan = plan_walk_with(oracle, PlannerConfig(kind=kind, horizon=horizon, levels=7),
                                  start_s_m=0.0, goal_s_m=goal)
            if plan.status == "complete":
                energies[horizon, kind] = sum(st.energy_j_per_kg for st in plan.steps)
        if (0, "exact") in energies:
            assert all(energies[0, "exact"] <= e + 1e-9 for e in energies.values())
