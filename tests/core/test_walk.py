"""Walks on the real step model: every scenario, infeasible ends, Fig. 11, random terrains.

Each test checks a planned walk against a fresh ``StepModel`` (not the planner's cache): every
committed step is re-evaluated and must be legal with the same energy.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from footfall.core.body import Body
from footfall.core.legality import StepModel
from footfall.core.plan import PlannerConfig, WalkPlan
from footfall.core.profile import GroundProfile
from footfall.core.search import StepTable, enumerate_horizon, plan_horizon, to_um
from footfall.core.walk import place_on_path, plan_walk, plan_walk_with
from footfall.core.path import Path2D
from footfall.io.body import load_body
from footfall.terrain.spec import load_terrain, scenario_names

INFEASIBLE = ("wall_60cm", "gap_wide")
FEASIBLE = [n for n in scenario_names() if n not in INFEASIBLE]
BODY = load_body(None)


def _spec(name: str):
    return load_terrain(name)


def _check_walk(plan: WalkPlan, profile: GroundProfile, body: Body) -> None:
    """Every step legal by a fresh model, feet alternating, lengths and lift-offs consistent."""
    model = StepModel(profile, body)
    pos = {"left": plan.initial_left_s_m, "right": plan.initial_right_s_m}
    for i, st in enumerate(plan.steps):
        other = "right" if st.foot == "left" else "left"
        if i > 0:
            assert st.foot != plan.steps[i - 1].foot
        assert st.index == i
        assert st.lift_off_s_m == pytest.approx(pos[st.foot], abs=1e-9)
        assert st.length_m == pytest.approx(st.s_m - pos[other], abs=1e-9)
        res = model.evaluate(pos[st.foot], pos[other], st.s_m)
        assert res.legal, f"step {i} ({pos[st.foot]:.3f}, {pos[other]:.3f}, {st.s_m:.3f}): {res.reason_text}"
        assert st.energy_j_per_kg == pytest.approx(res.energy_j_per_kg, rel=1e-9)
        assert st.z_m == pytest.approx(res.landing_z_m, abs=1e-9)
        cps = np.asarray(st.swing_control_points_sz)
        assert cps.shape == (4, 2) and np.isfinite(cps).all()
        assert cps[0, 0] == pytest.approx(pos[st.foot]) and cps[3, 0] == pytest.approx(st.s_m)
        pos[st.foot] = st.s_m
    assert len(plan.planning_ms) >= 1 and all(ms >= 0 for ms in plan.planning_ms)
    assert plan.reached_s_m == pytest.approx(max(pos.values()), abs=1e-9)


@pytest.mark.parametrize("kind", ["bfp", "exact"])
@pytest.mark.parametrize("name", FEASIBLE)
def test_every_step_of_every_feasible_scenario_is_legal(name, kind):
    spec = _spec(name)
    seen = []
    plan = plan_walk(spec.profile, BODY, PlannerConfig(kind=kind), start_s_m=spec.start_s_m,
                     goal_s_m=spec.goal_s_m, on_step=seen.append)
    assert plan.status == "complete", plan.reason
    assert plan.reached_s_m >= spec.goal_s_m - 1e-9
    assert list(plan.steps) == seen
    assert len(plan.planning_ms) == len(plan.steps)
    _check_walk(plan, spec.profile, BODY)
    assert 0.1 < plan.efficiency_m_kg_per_j < 0.4


@pytest.mark.parametrize("name", ["flat", "upstairs", "downstairs", "fig10a", "fig10b", "fig11_obstacle"])
def test_exact_equals_enumeration_and_beats_bfp_on_every_call(name):
    spec = _spec(name)
    model = StepModel(spec.profile, BODY)
    config = PlannerConfig(kind="exact", horizon=3)
    table = StepTable(model, config, goal_s_m=spec.goal_s_m,
                      span_s_m=(spec.start_s_m - 1.0, spec.goal_s_m + 1.0))
    plan = plan_walk_with(model, config, start_s_m=spec.start_s_m, goal_s_m=spec.goal_s_m, table=table)
    assert plan.status == "complete", plan.reason
    pos = {"left": plan.initial_left_s_m, "right": plan.initial_right_s_m}
    for st in plan.steps:
        other = "right" if st.foot == "left" else "left"
        lift, stance = int(to_um(pos[st.foot])), int(to_um(pos[other]))
        ex = plan_horizon(table, lift_off_um=lift, stance_um=stance, horizon=3, kind="exact")
        bf = plan_horizon(table, lift_off_um=lift, stance_um=stance, horizon=3, kind="bfp")
        en = enumerate_horizon(table, lift_off_um=lift, stance_um=stance, horizon=3)
        assert en is not None and ex.feasible and bf.feasible
        assert ex.efficiency_m_kg_per_j == pytest.approx(en[0], abs=1e-9)
        assert ex.efficiency_m_kg_per_j >= bf.efficiency_m_kg_per_j - 1e-12
        assert int(to_um(st.s_m)) == ex.landings_um[0] or math.isclose(
            ex.efficiency_m_kg_per_j, en[0], abs_tol=1e-9)
        pos[st.foot] = st.s_m


@pytest.mark.parametrize("horizon,kind", [(4, "bfp"), (4, "exact"), (0, "exact")])
@pytest.mark.parametrize("name", INFEASIBLE)
def test_infeasible_scenarios_end_with_a_reason_at_the_obstacle(name, horizon, kind):
    spec = _spec(name)
    obstacle_s = float(spec.profile.risers()[0, 0])
    plan = plan_walk(spec.profile, BODY, PlannerConfig(kind=kind, horizon=horizon),
                     start_s_m=spec.start_s_m, goal_s_m=spec.goal_s_m)
    assert plan.status == "infeasible"
    assert plan.reason.startswith("no legal step")
    expected = "rise too high" if name == "wall_60cm" else ("drop too deep", "not supported")
    assert any(word in plan.reason for word in ((expected,) if isinstance(expected, str) else expected))
    # it walks up to the obstacle (the toe at most at the riser) and no further
    assert obstacle_s - 1.0 < plan.reached_s_m <= obstacle_s - BODY.toe_m + 1e-6
    assert len(plan.planning_ms) <= len(plan.steps) + 1
    _check_walk(plan, spec.profile, BODY)


def _box(spec) -> tuple[float, float]:
    up, down = spec.profile.risers()[:2]
    assert up[2] > up[1] and down[2] < down[1]
    return float(up[0]), float(down[0])


# The default planner (bfp with its second start, q_init = 0.75 m steps), exact, and the whole walk.
@pytest.mark.parametrize("kind, horizon", [("bfp", 4), ("exact", 4), ("exact", 0)])
def test_fig11_strides_over_the_box_and_beats_a_fixed_stride(kind, horizon):
    spec = _spec("fig11_obstacle")
    box_lo, box_hi = _box(spec)
    assert PlannerConfig().kind == "bfp"
    plan = plan_walk(spec.profile, BODY, PlannerConfig(kind=kind, horizon=horizon),
                     start_s_m=spec.start_s_m, goal_s_m=spec.goal_s_m)
    assert plan.status == "complete", plan.reason
    for st in plan.steps:
        heel, toe = st.s_m - BODY.heel_m, st.s_m + BODY.toe_m
        assert toe <= box_lo + 1e-6 or heel >= box_hi - 1e-6, f"sole {heel:.3f}..{toe:.3f} on the box"
    # the fixed 0.6 m stride steps onto the box, and is legal, but costs more per metre
    model = StepModel(spec.profile, BODY)
    landings = list(np.arange(spec.start_s_m + 0.6, spec.goal_s_m, 0.6)) + [spec.goal_s_m]
    pos = [spec.start_s_m, spec.start_s_m, *landings]
    batch = model.evaluate_many(pos[:-2], pos[1:-1], pos[2:])
    assert batch.legal.all()
    on_box = [(x - BODY.heel_m >= box_lo - 1e-9 and x + BODY.toe_m <= box_hi + 1e-9) for x in landings]
    assert any(on_box)
    fixed_eff = (spec.goal_s_m - spec.start_s_m) / float(batch.energy_j_per_kg.sum())
    assert plan.efficiency_m_kg_per_j > fixed_eff


def test_fig11_the_papers_single_start_steps_onto_the_box():
    # why bfp has a second start: from q_init = (0.6, ...) the box landing sits in a 13.5 cm
    # window of legal on-box positions walled by illegal straddling ones, so every +-1-level
    # neighbour stays on the box and Fig. 4's local search stops there (docs/planning.md)
    spec = _spec("fig11_obstacle")
    box_lo, box_hi = _box(spec)
    config = PlannerConfig(kind="bfp")
    model = StepModel(spec.profile, BODY)
    walks = {}
    for starts in ((), (0.75,)):
        table = StepTable(model, config, goal_s_m=spec.goal_s_m, bfp_extra_starts_m=starts,
                          span_s_m=(spec.start_s_m - 1.0, spec.goal_s_m + 1.0))
        plan = plan_walk_with(model, config, start_s_m=spec.start_s_m, goal_s_m=spec.goal_s_m, table=table)
        assert plan.status == "complete", plan.reason
        _check_walk(plan, spec.profile, BODY)
        walks[starts] = plan
    on_box = [st.s_m for st in walks[()].steps if st.s_m - BODY.heel_m >= box_lo - 1e-9
              and st.s_m + BODY.toe_m <= box_hi + 1e-9]
    assert on_box
    assert walks[(0.75,)].efficiency_m_kg_per_j > walks[()].efficiency_m_kg_per_j


@pytest.mark.parametrize("name", ["fig11_obstacle", "downhill", "upstairs"])
def test_whole_walk_uses_the_least_energy(name):
    spec = _spec(name)
    energy = {}
    for kind, horizon in (("bfp", 4), ("exact", 4), ("exact", 0)):
        plan = plan_walk(spec.profile, BODY, PlannerConfig(kind=kind, horizon=horizon),
                         start_s_m=spec.start_s_m, goal_s_m=spec.goal_s_m)
        assert plan.status == "complete", plan.reason
        if horizon == 0:
            _check_walk(plan, spec.profile, BODY)
            assert len(plan.planning_ms) == 1
        energy[kind, horizon] = sum(st.energy_j_per_kg for st in plan.steps)
    assert energy["exact", 0] <= min(energy.values()) + 1e-9


def test_terrain_candidates_are_what_climbs_28cm_treads():
    spec = _spec("fig10a")
    for candidates in (True, False):
        plan = plan_walk(spec.profile, BODY, PlannerConfig(kind="exact", terrain_candidates=candidates),
                         start_s_m=spec.start_s_m, goal_s_m=spec.goal_s_m)
        assert plan.status == ("complete" if candidates else "infeasible")


def _random_profile(rng: np.random.Generator) -> GroundProfile:
    s, z = 1.0, 0.0
    pts = [(0.0, z), (s, z)]
    while s < 7.0:
        kind = rng.choice(["flat", "riser", "slope"], p=[0.45, 0.35, 0.2])
        if kind == "flat":
            s += float(rng.uniform(0.25, 1.5))
        elif kind == "riser":
            z += float(rng.choice([-1, 1]) * rng.uniform(0.02, 0.25))
            pts.append((s, z))
            s += float(rng.uniform(0.27, 1.0))
        else:
            run = float(rng.uniform(0.5, 2.0))
            s += run
            z += run * math.tan(math.radians(float(rng.uniform(-12, 12))))
        pts.append((s, z))
    pts.append((s + 1.0, z))
    return GroundProfile(np.array(pts))


@pytest.mark.parametrize("seed", range(5))
def test_random_terrains_give_legal_walks_or_a_clean_infeasible(seed):
    rng = np.random.default_rng(1000 + seed)
    profile = _random_profile(rng)
    start, goal = 0.3, profile.s_max_m - 1.2
    for kind in ("bfp", "exact"):
        config = PlannerConfig(kind=kind, horizon=3, levels=int(rng.choice([7, 13])))
        plan = plan_walk(profile, BODY, config, start_s_m=start, goal_s_m=goal)
        assert plan.status in ("complete", "infeasible")
        assert len(plan.steps) <= 16 + 4 * math.ceil((goal - start) / config.min_step_m)
        if plan.status == "infeasible":
            assert plan.reason and plan.reached_s_m < goal
        else:
            assert plan.reached_s_m >= goal
        _check_walk(plan, profile, BODY)


def test_replanning_from_a_stance_and_bounds():
    spec = _spec("flat")
    plan = plan_walk(spec.profile, BODY, PlannerConfig(), start_s_m=0.3, goal_s_m=4.0,
                     left_s_m=1.5, right_s_m=1.0, first_foot="right")
    assert plan.status == "complete"
    assert plan.steps[0].foot == "right" and plan.steps[0].lift_off_s_m == pytest.approx(1.0)
    assert plan.steps[0].length_m == pytest.approx(plan.steps[0].s_m - 1.5)
    _check_walk(plan, spec.profile, BODY)
    short = plan_walk(spec.profile, BODY, PlannerConfig(), start_s_m=0.3, goal_s_m=6.0, max_steps=2)
    assert short.status == "infeasible" and "step budget" in short.reason and len(short.steps) == 2
    done = plan_walk(spec.profile, BODY, PlannerConfig(), start_s_m=3.0, goal_s_m=2.0)
    assert done.status == "complete" and done.steps == () and done.planning_ms == ()
    with pytest.raises(ValueError, match="start_s_m"):
        plan_walk(spec.profile, BODY, PlannerConfig(), start_s_m=float("nan"), goal_s_m=2.0)


def test_place_on_path_puts_feet_beside_a_curved_path():
    spec = _spec("curved_180")
    plan = plan_walk(spec.profile, BODY, PlannerConfig(), start_s_m=spec.start_s_m, goal_s_m=spec.goal_s_m)
    placed = place_on_path(plan, spec.path, hip_width_m=BODY.hip_width_m)
    for st in placed.steps:
        centre = spec.path.point_at(st.s_m)
        assert math.hypot(st.x_m - centre[0], st.y_m - centre[1]) == pytest.approx(BODY.hip_width_m / 2)
        assert st.yaw_rad == pytest.approx(float(spec.path.heading_at(st.s_m)))
        # left foot on the left of the heading
        left = np.array([-math.sin(st.yaw_rad), math.cos(st.yaw_rad)])
        side = float(np.dot([st.x_m - centre[0], st.y_m - centre[1]], left))
        assert (side > 0) == (st.foot == "left")
    straight = place_on_path(plan, Path2D.straight(20.0), hip_width_m=0.2)
    assert all(st.x_m == pytest.approx(st.s_m) for st in straight.steps)


@pytest.mark.parametrize("name", ["flat", "upstairs", "fig10a"])
def test_lazy_exact_equals_eager_and_enumeration_with_fewer_evaluations(name):
    spec = _spec(name)
    model = StepModel(spec.profile, BODY)
    config = PlannerConfig(kind="exact", horizon=3)
    span = (spec.start_s_m - 1.0, spec.goal_s_m + 1.0)
    eager = StepTable(model, config, goal_s_m=spec.goal_s_m, span_s_m=span, lazy_exact=False)
    lazy = StepTable(model, config, goal_s_m=spec.goal_s_m, span_s_m=span, lazy_exact=True)
    plan = plan_walk_with(model, config, start_s_m=spec.start_s_m, goal_s_m=spec.goal_s_m, table=lazy)
    assert plan.status == "complete", plan.reason
    _check_walk(plan, spec.profile, BODY)
    fresh = StepTable(model, config, goal_s_m=spec.goal_s_m, span_s_m=span, lazy_exact=True)
    pos = {"left": plan.initial_left_s_m, "right": plan.initial_right_s_m}
    for st in plan.steps[:6]:
        other = "right" if st.foot == "left" else "left"
        lift, stance = int(to_um(pos[st.foot])), int(to_um(pos[other]))
        a = plan_horizon(fresh, lift_off_um=lift, stance_um=stance, horizon=3, kind="exact")
        b = plan_horizon(eager, lift_off_um=lift, stance_um=stance, horizon=3, kind="exact")
        assert "lazy_rounds" in a.work
        assert a.efficiency_m_kg_per_j == pytest.approx(b.efficiency_m_kg_per_j, abs=1e-9)
        assert a.efficiency_m_kg_per_j == pytest.approx(
            enumerate_horizon(eager, lift_off_um=lift, stance_um=stance, horizon=3)[0], abs=1e-9)
        pos[st.foot] = st.s_m
    assert fresh.triples_evaluated < eager.triples_evaluated


class _CheapModel:
    """The real model with every energy halved: below the key-frame bound, which must be caught."""

    def __init__(self, model: StepModel) -> None:
        self.model, self.body, self.step, self.energy = model, model.body, model.step, model.energy

    def support(self, s_m):
        return self.model.support(s_m)

    def candidate_positions(self, lo, hi):
        return self.model.candidate_positions(lo, hi)

    def evaluate_many(self, a, b, c):
        import dataclasses
        batch = self.model.evaluate_many(a, b, c)
        return dataclasses.replace(batch, energy_j_per_kg=batch.energy_j_per_kg * 0.5)


def test_lazy_exact_falls_back_when_its_bound_fails(caplog):
    spec = _spec("flat")
    model = _CheapModel(StepModel(spec.profile, BODY))
    config = PlannerConfig(kind="exact", horizon=3)
    table = StepTable(model, config, goal_s_m=spec.goal_s_m, span_s_m=(0.0, 9.0), lazy_exact=True)
    start = int(to_um(spec.start_s_m))
    with caplog.at_level("WARNING"):
        hp = plan_horizon(table, lift_off_um=start, stance_um=start, horizon=3, kind="exact")
    assert not table.lazy_exact and "lazy exact search disabled" in caplog.text
    assert hp.efficiency_m_kg_per_j == pytest.approx(
        enumerate_horizon(table, lift_off_um=start, stance_um=start, horizon=3)[0], abs=1e-9)
