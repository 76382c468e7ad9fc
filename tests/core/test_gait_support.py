"""Real walks for the gait tests: scenarios planned by the real planner, and hand-built plans.

Not a test module of its own (no tests here); the gait test files import it.
"""

from __future__ import annotations

import functools

import numpy as np

from footfall.core.body import Body
from footfall.core.gait import generate_frames
from footfall.core.plan import Footstep, PlannerConfig, WalkPlan

BODY = Body()
# Invariants that hold on every scenario; joint speeds are held to the Body limit on level
# ground and on the U-turn (see docs/gait.md, "What is not there yet").
GEOMETRIC = {"penetration", "segment_length", "planted_moved", "no_support", "fk_mismatch", "not_finite"}


@functools.lru_cache(maxsize=None)
def scenario(name: str):
    """(spec, plan, frames) of a scenario in config/terrains, planned and animated now."""
    from footfall.core.walk import place_on_path, plan_walk
    from footfall.terrain.spec import load_terrain

    spec = load_terrain(name)
    plan = plan_walk(spec.profile, BODY, PlannerConfig(), start_s_m=spec.start_s_m, goal_s_m=spec.goal_s_m)
    plan = place_on_path(plan, spec.path, hip_width_m=BODY.hip_width_m)
    return spec, plan, generate_frames(plan, spec.profile, spec.path, BODY)


def scenario_names() -> list[str]:
    from footfall.terrain.spec import scenario_names as names

    return names()


def flat_plan(n: int = 8, *, step_m: float = 0.6, first_m: float = 0.6, body: Body = BODY) -> WalkPlan:
    """A level walk of ``n`` alternating steps, swing control points above the midpoint."""
    steps, pos, foot = [], {"left": 0.0, "right": 0.0}, "right"
    h = body.ankle_height_m
    for i in range(n):
        other = "left" if foot == "right" else "right"
        lift, land = pos[foot], pos[other] + (first_m if i == 0 else step_m)
        p0, p3 = np.array([lift, h]), np.array([land, h])
        mid, span = 0.5 * (p0 + p3), land - lift
        ctrl = np.array([p0, mid + [-0.1 * span, 0.06], mid + [0.1 * span, 0.06], p3])
        steps.append(Footstep(index=i, foot=foot, s_m=land, z_m=0.0, pitch_rad=0.0, length_m=land - pos[other],
                              rise_m=0.0, energy_j_per_kg=2.0, lift_off_s_m=lift, swing_control_points_sz=ctrl))
        pos[foot], foot = land, other
    return WalkPlan(status="complete", reason="", goal_s_m=pos[foot], reached_s_m=pos[foot], initial_left_s_m=0.0,
                    initial_right_s_m=0.0, initial_z_m=0.0, steps=tuple(steps), planner=PlannerConfig())


def kinds(violations) -> set[str]:
    return {v.kind for v in violations}
