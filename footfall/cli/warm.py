"""``footfall warm``: compile footfall's numba kernels now, not in the first walk.

The planner's step model and search, and the gait's lowering and frame evaluation, are numba
kernels cached on disk (footfall/numba_cache.py says where).  A fresh install compiles them on
first use: 20-60 s of CPU on a small machine, which would otherwise land inside a node's first
request, a benchmark or a test with a timeout.  ``make demo`` and ``make test`` run this first;
with a warm cache it takes about a second.
"""

from __future__ import annotations

import argparse
import os
import time

STAGES = ("bfp planner", "exact planner (lazy and eager)", "whole-walk planner", "gait frames",
          "gait batch and stream")


def configure(parser: argparse.ArgumentParser) -> None:
    parser.description = (
        "Compile (or load from the cache) every numba kernel once by planning and animating a "
        "short walk with stairs, so that later runs start warm. Prints each stage and its time. "
        "The cache lives in NUMBA_CACHE_DIR, chosen by footfall from the kernels' sources unless "
        "you set it.")
    parser.add_argument("--quiet", action="store_true", help="print only the one-line total")


def _walks():
    from footfall.core.body import Body
    from footfall.core.path import Path2D
    from footfall.core.profile import GroundProfile

    # flat, two stairs up, a slope down: every kind of support and the terrain candidates
    profile = GroundProfile([[0.0, 0.0], [1.5, 0.0], [1.5, 0.15], [1.8, 0.15], [1.8, 0.3], [2.1, 0.3],
                             [3.1, 0.15], [4.0, 0.15]])
    path = Path2D.straight(4.0)
    return Body(), profile, path


def run(args: argparse.Namespace) -> int:
    from footfall.core.gait import GaitStream, generate_frames, generate_frames_batch
    from footfall.core.plan import PlannerConfig
    from footfall.core.walk import place_on_path, plan_walk

    body, profile, path = _walks()
    t_all = time.perf_counter()
    plans = {}

    def stage(name: str, work) -> None:
        t0 = time.perf_counter()
        if not args.quiet:
            print(f"footfall warm: {name} ...", end="", flush=True)
        work()
        if not args.quiet:
            print(f" {time.perf_counter() - t0:.1f} s", flush=True)

    def bfp() -> None:
        plans["bfp"] = plan_walk(profile, body, PlannerConfig(kind="bfp"), start_s_m=0.3, goal_s_m=3.7)

    def exact() -> None:
        from footfall.core.energy import EnergyParams
        from footfall.core.legality import StepModel
        from footfall.core.search_space import StepTable
        from footfall.core.walk import plan_walk_with

        config = PlannerConfig(kind="exact")
        plans["exact"] = plan_walk(profile, body, config, start_s_m=0.3, goal_s_m=3.7)
        model = StepModel(profile, body, energy=EnergyParams())
        eager = StepTable(model, config, goal_s_m=3.7, span_s_m=(-1.0, 5.0), lazy_exact=False)
        plan_walk_with(model, config, start_s_m=0.3, goal_s_m=3.7, table=eager)

    def whole() -> None:
        plan_walk(profile, body, PlannerConfig(kind="exact", horizon=0), start_s_m=0.3, goal_s_m=3.7)

    def frames() -> None:
        placed = place_on_path(plans["bfp"], path, hip_width_m=body.hip_width_m)
        plans["placed"] = placed
        generate_frames(placed, profile, path, body)

    def stream() -> None:
        placed = plans["placed"]
        generate_frames_batch([placed, placed], [profile, profile], [path, path], body)
        gait = GaitStream(profile, path, body, initial_left_s_m=placed.initial_left_s_m,
                          initial_right_s_m=placed.initial_right_s_m, initial_z_m=0.0)
        gait.add_steps(placed.steps[:2])
        gait.next_frames(1)
        gait.add_steps(placed.steps[2:], complete=True)
        while not gait.finished:
            gait.next_frames(600)
        # The phase tables' roll filters serve walks of 24 steps or more only (shorter ones search
        # the whole roll grid), so the short walk above never reaches them.
        from footfall.core.gait import GaitParams
        from footfall.core.gait_table_grid import warm_kernels

        warm_kernels(body, GaitParams())

    for name, work in zip(STAGES, (bfp, exact, whole, frames, stream)):
        stage(name, work)
    where = os.environ.get("NUMBA_CACHE_DIR", "numba's default")
    print(f"footfall warm: kernels ready in {time.perf_counter() - t_all:.1f} s (cache: {where})")
    return 0
