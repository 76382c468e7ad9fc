"""Frames depend only on the plan, never on how its steps were chunked into messages or when
they arrived (the planner batches its progressive updates by wall time), and the planner's
shared step models give every agent the plan a fresh ``plan_walk`` gives."""

import dataclasses

import numpy as np
import pytest

from footfall.bus.fake import NodeHarness
from footfall.core.energy import EnergyParams
from footfall.core.legality import StepBatch, StepModel, StepParams
from footfall.core.plan import PlannerConfig
from footfall.core.walk import place_on_path, plan_walk
from footfall.io.body import load_body
from footfall.msg import GroundProfileMsg
from footfall.nodes.footstep_planner import FootstepPlannerNode
from footfall.nodes.gait_generator import GaitGeneratorNode
from footfall.nodes.step_cache import SharedStepModel
from footfall.terrain.spec import load_terrain


def profile_msg(spec, request_id=0):
    return GroundProfileMsg(vertices_sz=np.ascontiguousarray(spec.profile.vertices_sz),
                            waypoints_xy=np.ascontiguousarray(spec.path.waypoints_xy),
                            start_s_m=spec.start_s_m, goal_s_m=spec.goal_s_m, terrain=spec.name,
                            request_id=request_id)


def step_messages(spec):
    """The planner's messages with one step each (update_period_s = 0), then the whole plan."""
    planner = NodeHarness(FootstepPlannerNode, params={"update_period_s": 0.0}).start()
    planner.feed("terrain/profile", profile_msg(spec), agent="a0")
    msgs = planner.published("planner/footsteps")
    assert [len(m.steps) for m in msgs[:-1]] == [1] * (len(msgs) - 1) and msgs[-1].status == "complete"
    return msgs[:-1], msgs[-1]


def chunked(progressive, cuts):
    """The progressive messages merged into chunks that start at the step indices ``cuts``."""
    bounds = [0, *cuts, len(progressive)]
    out = []
    for a, b in zip(bounds, bounds[1:]):
        part = progressive[a:b]
        out.append(dataclasses.replace(part[0], steps=tuple(s for m in part for s in m.steps),
                                       planning_ms=np.concatenate([m.planning_ms for m in part])))
    return out


def stream(spec, messages, *, rate, gaps_s):
    """Every frame a gait node at ``rate`` publishes when fed ``messages``, ``gaps_s[i]`` of its
    clock after message i: (angles, points, step indices, t) arrays."""
    h = NodeHarness(GaitGeneratorNode, params={"rate": rate, "check_motion": False}).start()
    h.feed("terrain/profile", profile_msg(spec), agent="a0")
    for msg, gap in zip(messages, gaps_s):
        h.feed("planner/footsteps", msg, agent="a0")
        if rate and gap:
            h.advance(gap, step_s=1 / 240)
    if rate:
        h.advance(60.0 / rate, step_s=1 / 30)
    frames = [f for f in h.published("gait/frames") if f.header.agent == "a0"]
    assert any(d.field == "done" for d in h.diagnostics())
    return (np.array([f.joint_angles_rad for f in frames]), np.array([f.points_m for f in frames]),
            np.array([f.step_index for f in frames]), np.array([f.t_s for f in frames]))


@pytest.mark.parametrize("name", ["upstairs", "demo_course"])
def test_the_same_plan_chunked_two_ways_streams_identical_frames(name):
    spec = load_terrain(name)
    progressive, final = step_messages(spec)
    n = len(progressive)
    rng = np.random.default_rng(17)
    want = stream(spec, [final], rate=0.0, gaps_s=[0.0])
    assert len(want[0]) > 100
    # one step a message; the first two together then the rest (what a wall-clock batch makes);
    # the first alone, then random chunks
    cuts = sorted(set(rng.integers(2, n, size=3).tolist()))
    for messages in (progressive + [final], chunked(progressive, [2]) + [final],
                     chunked(progressive, [1, *cuts]) + [final]):
        for rate in (0.0, 1.0):
            gaps = rng.uniform(0.0, 0.4, size=len(messages))     # the gait streams in between
            got = stream(spec, messages, rate=rate, gaps_s=gaps)
            for a, b in zip(got, want):
                assert a.shape == b.shape and np.array_equal(a, b)


def test_agents_sharing_a_profile_get_the_plan_a_fresh_plan_walk_gives():
    body = load_body(None)
    h = NodeHarness(FootstepPlannerNode).start()
    for name in ("upstairs", "flat"):
        spec = load_terrain(name)
        want = place_on_path(plan_walk(spec.profile, body, PlannerConfig(), start_s_m=spec.start_s_m,
                                       goal_s_m=spec.goal_s_m), spec.path, hip_width_m=body.hip_width_m)
        for i in range(4):          # the later agents plan with the step model the first one filled
            h.feed("terrain/profile", profile_msg(spec, request_id=i), agent=f"{name}{i}")
            final = [m for m in h.published("planner/footsteps") if m.header.agent == f"{name}{i}"][-1]
            assert final.status == "complete" and len(final.steps) == len(want.steps)
            for got, step in zip(final.steps, want.steps):
                assert (got.s_m, got.z_m, got.energy_j_per_kg, got.x_m, got.y_m) == \
                    (step.s_m, step.z_m, step.energy_j_per_kg, step.x_m, step.y_m)
                assert np.array_equal(got.swing_control_points_sz, step.swing_control_points_sz)
    assert h.node.models.built == 2       # one step model per profile


def test_shared_step_model_answers_what_the_model_answers():
    spec = load_terrain("demo_course")
    model = StepModel(spec.profile, load_body(None), energy=EnergyParams(), step=StepParams())
    shared = SharedStepModel(model)
    rng = np.random.default_rng(3)
    pool = np.round(rng.uniform(0.0, spec.path.length_m, size=(200, 2)), 4)
    pool = np.column_stack([pool.min(axis=1), pool.min(axis=1), pool.min(axis=1) + rng.uniform(0.1, 0.9, 200)])
    pool[::3, 0] -= 0.5                          # a third lift off behind the stance foot
    for _ in range(60):
        pick = pool[rng.integers(0, len(pool), size=rng.integers(2, 30))]
        got, want = shared.evaluate_many(*pick.T), model.evaluate_many(*pick.T)
        for f in dataclasses.fields(StepBatch):
            x, y = np.asarray(getattr(got, f.name)), np.asarray(getattr(want, f.name))
            assert x.dtype == y.dtype and np.array_equal(x, y, equal_nan=x.dtype.kind == "f"), f.name
    assert shared.hits > 0 and len(shared) <= len(pool)
    ok, z, pitch = shared.support(pool[:, 2])
    ok2, z2, pitch2 = model.support(pool[:, 2])
    assert np.array_equal(ok, ok2) and np.array_equal(z, z2, equal_nan=True)
    assert np.array_equal(shared.candidate_positions(0.0, 3.0), model.candidate_positions(0.0, 3.0))


def test_model_cache_keeps_one_model_per_profile_within_its_bounds():
    from footfall.core.profile import GroundProfile
    from footfall.nodes.step_cache import ModelCache

    body = load_body(None)
    flats = [GroundProfile(np.array([[0.0, 0.0], [3.0 + 0.1 * i, 0.0]])) for i in range(3)]
    cache = ModelCache(max_models=2)
    a = cache.get(flats[0], body, energy=EnergyParams(), step=StepParams())
    assert cache.get(GroundProfile(flats[0].vertices_sz.copy()), body, energy=EnergyParams(), step=StepParams()) is a
    cache.get(flats[1], body, energy=EnergyParams(), step=StepParams())
    cache.get(flats[2], body, energy=EnergyParams(), step=StepParams())          # drops flats[0]'s, the oldest
    assert cache.get(flats[0], body, energy=EnergyParams(), step=StepParams()) is not a and cache.built == 4
    # a bound on remembered steps drops the least recently used models, never the one asked for
    small = ModelCache(max_steps=10)
    m = small.get(flats[0], body, energy=EnergyParams(), step=StepParams())
    s = np.linspace(0.5, 2.0, 12)
    m.evaluate_many(s, s, s + 0.5)
    assert len(m) == 12 and small.get(flats[0], body, energy=EnergyParams(), step=StepParams()) is m
    small.get(flats[1], body, energy=EnergyParams(), step=StepParams())
    assert small.get(flats[0], body, energy=EnergyParams(), step=StepParams()) is not m
