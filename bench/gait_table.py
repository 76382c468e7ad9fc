"""Benchmark: the gait phase table (footfall.core.gait_keys.build_table) per step, array-built vs
one step at a time, side by side in one run.

Run by ``make bench``; ``--quick`` for a smoke run.  Writes its section of docs/benchmarks.md.

A long level walk (``--steps`` steps of 0.6 m) and the curved U-turn scenario (planned once);
CPU time (``process_time``, median of runs) of ``build_table`` with its default array path and
with ``vectorised=False`` (the per-step reference), alternated so that both see the same load;
and a stream's table grown a step at a time (``resume``), per step.
"""

from __future__ import annotations

import argparse
import os
import pathlib
import statistics
import sys
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

from footfall.core import gait_keys  # noqa: E402
from footfall.core.body import Body  # noqa: E402
from footfall.core.gait import GaitParams  # noqa: E402
from footfall.core.path import Path2D  # noqa: E402
from footfall.core.plan import PlannerConfig  # noqa: E402
from footfall.core.profile import GroundProfile  # noqa: E402

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from _report import write_section  # noqa: E402
from gait import level_walk  # noqa: E402  (bench/gait.py: the same hand-made level walk)


def cpu(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        c0 = time.process_time()
        fn()
        times.append(time.process_time() - c0)
    return statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="a short walk, few repeats")
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--no-write", action="store_true", help="print only, leave docs/benchmarks.md alone")
    args = ap.parse_args()
    steps, repeat = (40, 3) if args.quick else (args.steps, 9)
    body, params = Body(), GaitParams()
    length = steps * 0.6 + 5.0
    walks = [("level walk", level_walk(steps, step_m=0.6, body=body), GroundProfile([[-2.0, 0.0], [length, 0.0]]),
              Path2D.straight(length))]
    from footfall.core.walk import place_on_path, plan_walk
    from footfall.terrain.spec import load_terrain

    spec = load_terrain("curved_180")
    plan = place_on_path(plan_walk(spec.profile, body, PlannerConfig(), start_s_m=spec.start_s_m,
                                   goal_s_m=spec.goal_s_m), spec.path, hip_width_m=body.hip_width_m)
    walks.append(("curved_180 (planned)", plan, spec.profile, spec.path))
    lines = ["| walk | steps | array-built ms/step | one step at a time ms/step | ratio | stream, a step at a time: ms/step |",
             "|---|---|---|---|---|---|"]
    for label, plan, profile, path in walks:
        kw = dict(profile=profile, path=path, body=body, params=params, initial_left_s_m=plan.initial_left_s_m,
                  initial_right_s_m=plan.initial_right_s_m, initial_z_m=plan.initial_z_m, complete=True)
        gait_keys.build_table(plan.steps, **kw)
        fast, ref = [], []
        for _ in range(3):                           # alternated: both see the same load
            fast.append(cpu(lambda: gait_keys.build_table(plan.steps, **kw), repeat))
            ref.append(cpu(lambda: gait_keys.build_table(plan.steps, vectorised=False, **kw), repeat))
        n = len(plan.steps)

        def grow() -> None:
            table = None
            for k in range(1, n + 1):
                resume = (table, k - 1) if table is not None and k > 1 else None
                table = gait_keys.build_table(plan.steps[:k], resume=resume, **{**kw, "complete": k == n})

        stream = cpu(grow, 1)
        f, r = min(fast) / n * 1e3, min(ref) / n * 1e3
        lines.append(f"| {label} | {n} | {f:.4f} | {r:.4f} | {r / f:.1f}x | {stream / n * 1e3:.3f} |")
    load = os.getloadavg()[0]
    md = ("CPU time (process_time), best of 3 alternated medians of "
          f"{repeat} builds; load average {load:.1f} on this shared 2-core machine.\n\n" + "\n".join(lines) + "\n")
    print(md)
    if not args.no_write:
        write_section("gait_table", "Gait phase table", md)


if __name__ == "__main__":
    main()
