"""A walk from start to goal: the receding-horizon footstep planner (paper §4.2) or one whole-walk optimisation.

Receding horizon (reconstruction.md §3, "plan before every step and execute only the first"):
plan the next n steps from the current stance, commit the first, repeat.  Step evaluations are
cached across the calls of one walk (search_space.StepTable), so each call only evaluates the
steps new to its horizon.

Ending the walk: the goal is a landing option from every stance within one maximal step of it,
so the last step lands on the goal (it may be shorter than the lattice's shortest step, never
shorter than the step model's ``min_step_m``); a landing at or past the goal (by at most one
lattice spacing) completes the walk.  The trailing foot stays where it is (no closing step):
the gait ends in double support with the feet one step apart.

When the full horizon has no legal configuration but a shorter one does, the walk goes on with
the shorter horizon (up to a wall, to the edge of a gap), so an infeasible walk reports the
furthest point it can reach and why it cannot go further.  Every committed step advances at
least the model's minimum step, so the loop ends; ``max_steps`` bounds it too.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time
from collections.abc import Callable

import numpy as np

from footfall.core.body import Body
from footfall.core.energy import EnergyParams
from footfall.core.legality import REASONS, StepModel, StepParams
from footfall.core.path import Path2D
from footfall.core.plan import Foot, Footstep, PlannerConfig, WalkPlan, other_foot
from footfall.core.profile import GroundProfile
from footfall.core.search import StepTable, plan_horizon, plan_whole, to_m, to_um
from footfall.core.search_exact import reason_counts

log = logging.getLogger(__name__)


def describe_reasons(reasons: tuple[int, ...]) -> str:
    """'rise too high x9, landing foot not supported x4' from the model's reason codes."""
    parts = [f"{REASONS[c] if 0 <= c < len(REASONS) else f'reason {c}'} x{k}" for c, k in reason_counts(reasons)]
    return ", ".join(parts) if parts else "no landing option in range"


def plan_walk(profile: GroundProfile, body: Body, config: PlannerConfig, *, start_s_m: float, goal_s_m: float,
              energy: EnergyParams | None = None, step: StepParams | None = None,
              left_s_m: float | None = None, right_s_m: float | None = None, first_foot: Foot = "left",
              on_step: Callable[[Footstep], None] | None = None, max_steps: int | None = None) -> WalkPlan:
    """Plan footsteps from ``start_s_m`` (both ankles side by side, unless ``left_s_m`` /
    ``right_s_m`` give the current stance) to ``goal_s_m`` along ``profile``.

    ``config.horizon = 0`` (exact only) optimises the whole walk at once.  ``on_step`` is called
    with each step as it is committed.  Returns a ``WalkPlan`` with status "complete" or
    "infeasible" (reason, furthest reached point); never raises for an unwalkable terrain.
    """
    model = StepModel(profile, body, energy=energy or EnergyParams(), step=step or StepParams())
    return plan_walk_with(model, config, start_s_m=start_s_m, goal_s_m=goal_s_m, left_s_m=left_s_m,
                          right_s_m=right_s_m, first_foot=first_foot, on_step=on_step, max_steps=max_steps)


def plan_walk_with(model: object, config: PlannerConfig, *, start_s_m: float, goal_s_m: float,
                   left_s_m: float | None = None, right_s_m: float | None = None, first_foot: Foot = "left",
                   on_step: Callable[[Footstep], None] | None = None, max_steps: int | None = None,
                   table: StepTable | None = None) -> WalkPlan:
    """``plan_walk`` over any step model (``evaluate_many``, ``candidate_positions``, ``support``).

    ``table``: a step cache to reuse (its counters show the work done); a fresh one by default.
    """
    for name, value in (("start_s_m", start_s_m), ("goal_s_m", goal_s_m), ("left_s_m", left_s_m),
                        ("right_s_m", right_s_m)):
        if value is not None and not (isinstance(value, (int, float)) and math.isfinite(value)):
            raise ValueError(f"{name} must be a finite number, got {value!r}")
    if first_foot not in ("left", "right"):
        raise ValueError(f"first_foot must be 'left' or 'right', got {first_foot!r}")
    pos_um = {"left": int(to_um(start_s_m if left_s_m is None else left_s_m)),
              "right": int(to_um(start_s_m if right_s_m is None else right_s_m))}
    initial = dict(pos_um)
    back_m = to_m(min(pos_um.values()))
    if table is None:
        span = (float(back_m) - config.max_step_m, max(goal_s_m, float(back_m)) + config.max_step_m)
        table = StepTable(model, config, goal_s_m=goal_s_m, span_s_m=span)
    if max_steps is None:
        max_steps = 16 + 4 * math.ceil(max(0.0, goal_s_m - float(back_m)) / config.min_step_m)
    ok, z0, _ = model.support(np.array([to_m(initial[first_foot]), to_m(initial[other_foot(first_foot)])]))
    initial_z = float(z0[1]) if bool(ok[1]) else float("nan")

    steps: list[Footstep] = []
    planning_ms: list[float] = []
    moving: Foot = first_foot
    status, reason = "complete", ""

    def commit(landing_um: int) -> None:
        nonlocal moving
        lift, stance = pos_um[moving], pos_um[other_foot(moving)]
        steps.append(_footstep(model, len(steps), moving, lift, stance, landing_um))
        pos_um[moving] = landing_um
        moving = other_foot(moving)
        if on_step is not None:
            on_step(steps[-1])

    if config.horizon == 0:
        t0 = time.perf_counter()
        whole = plan_whole(table, pos_um[moving], pos_um[other_foot(moving)])
        planning_ms.append((time.perf_counter() - t0) * 1e3)
        for landing in whole.landings_um[:max_steps]:
            commit(landing)
        if not whole.complete:
            status, reason = "infeasible", _stuck_reason(pos_um, moving, whole.reasons)
        elif len(whole.landings_um) > max_steps:
            status, reason = "infeasible", f"step budget of {max_steps} steps exhausted"
    else:
        while max(pos_um.values()) < table.goal_um:
            if len(steps) >= max_steps:
                status, reason = "infeasible", f"step budget of {max_steps} steps exhausted"
                break
            lift, stance = pos_um[moving], pos_um[other_foot(moving)]
            t0 = time.perf_counter()
            hp = plan_horizon(table, lift_off_um=lift, stance_um=stance, horizon=config.horizon, kind=config.kind)
            if not hp.feasible and hp.depth > 0:
                log.debug("no legal %d-step configuration from s=%.3f; horizon %d", config.horizon,
                          to_m(stance), hp.depth)
                hp = plan_horizon(table, lift_off_um=lift, stance_um=stance, horizon=hp.depth, kind=config.kind)
            planning_ms.append((time.perf_counter() - t0) * 1e3)
            if not hp.feasible:
                status, reason = "infeasible", _stuck_reason(pos_um, moving, hp.reasons)
                break
            commit(hp.landings_um[0])
    reached = float(to_m(max(pos_um.values())))
    if status == "infeasible":
        log.info("walk infeasible at s=%.3f m: %s", reached, reason)
    return WalkPlan(status=status, reason=reason, goal_s_m=float(goal_s_m), reached_s_m=reached,
                    initial_left_s_m=float(to_m(initial["left"])), initial_right_s_m=float(to_m(initial["right"])),
                    initial_z_m=initial_z, steps=tuple(steps), planner=config, planning_ms=tuple(planning_ms))


def _stuck_reason(pos_um: dict[str, int], moving: Foot, reasons: tuple[int, ...]) -> str:
    stance = float(to_m(pos_um[other_foot(moving)]))
    return f"no legal step for the {moving} foot past s = {stance:.3f} m ({describe_reasons(reasons)})"


def _footstep(model: object, index: int, foot: Foot, lift_um: int, stance_um: int, landing_um: int) -> Footstep:
    """The committed step, with the model's full evaluation (heights, swing control points)."""
    a, b, c = (float(to_m(x)) for x in (lift_um, stance_um, landing_um))
    batch = model.evaluate_many(np.array([a]), np.array([b]), np.array([c]))
    return Footstep(index=index, foot=foot, s_m=c, z_m=float(batch.landing_z_m[0]),
                    pitch_rad=float(batch.landing_pitch_rad[0]), length_m=(landing_um - stance_um) / 1e6, rise_m=float(batch.rise_m[0]),
                    energy_j_per_kg=float(batch.energy_j_per_kg[0]), lift_off_s_m=a,
                    swing_control_points_sz=np.asarray(batch.control_points_sz[0], dtype=np.float64).copy())


def place_on_path(plan: WalkPlan, path: Path2D, *, hip_width_m: float) -> WalkPlan:
    """The plan with each step's world ``x_m, y_m, yaw_rad``: on the path at ``s_m``, the left
    ankle ``hip_width_m / 2`` to the left of it (the right one to the right), heading along the
    tangent (paper §5.4; the gait's turning splits large heading changes over several steps)."""
    placed = []
    for st in plan.steps:
        xy = path.point_at(st.s_m)
        yaw = float(path.heading_at(st.s_m))
        side = 0.5 * hip_width_m * (1.0 if st.foot == "left" else -1.0)
        placed.append(dataclasses.replace(st, x_m=float(xy[0] - side * math.sin(yaw)),
                                          y_m=float(xy[1] + side * math.cos(yaw)), yaw_rad=yaw))
    return dataclasses.replace(plan, steps=tuple(placed))
