"""Warm-up walks the planner and gait nodes run in ``on_start``, right after readiness.

The first planning or gait call in a fresh process loads the compiled kernels (numba, from its
cache or compiling them) and takes numpy's cold paths: 0.3-0.5 s here, which would otherwise land
on the first request's latency (and on bench/pipeline.py's planner capacity, which waits for the
"warmed up" log line).  A short walk on flat ground runs the same calls once per process (a
second node in the same process, as in the tests' harnesses, finds them warm).  Not in ``setup``:
with a cold numba cache (a fresh clone) the compile can outlast the launcher's readiness wait.
"""

from __future__ import annotations

import numpy as np

from footfall.core.body import Body
from footfall.core.path import Path2D
from footfall.core.plan import Footstep, PlannerConfig, WalkPlan, other_foot
from footfall.core.profile import GroundProfile

_FLAT = np.array([[0.0, 0.0], [6.0, 0.0]])
_DONE: set[str] = set()         # what this process has warmed already


def warm_planner(body: Body, config: PlannerConfig) -> bool:
    """Plan a 1.5 m walk on flat ground with ``config`` (a fresh step model: nothing is kept),
    once per process and planner kind.  True if it ran."""
    if f"planner:{config.kind}" in _DONE:
        return False
    _DONE.add(f"planner:{config.kind}")
    _plan(body, config)
    return True


def _plan(body: Body, config: PlannerConfig) -> WalkPlan:
    from footfall.core.energy import EnergyParams
    from footfall.core.legality import StepModel, StepParams
    from footfall.core.walk import plan_walk_with

    model = StepModel(GroundProfile(_FLAT), body, energy=EnergyParams(), step=StepParams())
    return plan_walk_with(model, config, start_s_m=1.0, goal_s_m=2.5)


def flat_steps(body: Body, *, start_s_m: float, lengths_m: tuple[float, ...]) -> list[Footstep]:
    """Steps on level ground at z = 0 (left first), each ``lengths_m[i]`` past the other foot,
    with a plain swing curve 5 cm above the ankle's path: made by hand, so that the gait node
    need not load the planner's compiled kernels (their memory) to warm its own."""
    pos = {"left": start_s_m, "right": start_s_m}
    out, foot = [], "left"
    h = body.ankle_height_m
    for i, length in enumerate(lengths_m):
        lift, land = pos[foot], pos[other_foot(foot)] + length
        ctrl = np.array([[lift, h], [lift + 0.3 * (land - lift), h + 0.05], [lift + 0.7 * (land - lift), h + 0.05],
                         [land, h]])
        out.append(Footstep(index=i, foot=foot, s_m=land, z_m=0.0, pitch_rad=0.0, length_m=length, rise_m=0.0,
                            energy_j_per_kg=1.0, lift_off_s_m=lift, swing_control_points_sz=ctrl))
        pos[foot], foot = land, other_foot(foot)
    return out


def warm_gait(body: Body, params) -> bool:
    """Stream a short walk as the gait node does: frame 0 alone, then the rest, checked; once
    per process.  True if it ran."""
    if "gait" in _DONE:
        return False
    _DONE.add("gait")
    from footfall.core.gait import GaitStream
    from footfall.core.motion_check import check_motion

    profile, path = GroundProfile(_FLAT), Path2D(_FLAT)
    steps = flat_steps(body, start_s_m=1.0, lengths_m=(0.6, 0.6, 0.6))
    stream = GaitStream(profile, path, body, params=params, initial_left_s_m=1.0, initial_right_s_m=1.0,
                        initial_z_m=0.0)
    stream.add_steps(steps[:1])
    stream.next_frames(1)
    stream.add_steps(steps[1:], complete=True)
    frames = stream.next_frames(100_000)
    check_motion(frames, profile, path, body)
    return True
