"""Benchmark: gait frame generation, one agent and a batch of agents; the motion checker on top.

Run by ``make bench``; ``--quick`` for a smoke run.  Writes its section of docs/benchmarks.md.

- one agent: a long level walk (``--steps`` steps of 0.6 m) at 60 fps, frames per second of
  ``generate_frames`` (median of runs), split into the phase table build, the lowering pass and
  the frame evaluation; the real-time factor is frames/s over 60;
- a batch: ``generate_frames_batch`` over ``--agents`` agents each on its own walk;
- streaming: the same walk through ``GaitStream`` in blocks of 6 frames (how the node runs it);
- the checker: ``check_motion`` on the long walk (frames checked per second) and its verdict.
Bars (SPEC §6): >= 100,000 frames/s for one agent and >= 1,000,000 frames/s batched, one core.
"""

from __future__ import annotations

import argparse
import os
import pathlib
import statistics
import sys
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")        # one core, as the bars are stated

import numpy as np  # noqa: E402

from footfall.core import gait_eval, gait_keys  # noqa: E402
from footfall.core.body import Body  # noqa: E402
from footfall.core.gait import GaitParams, GaitStream, generate_frames, generate_frames_batch  # noqa: E402
from footfall.core.motion_check import check_motion  # noqa: E402
from footfall.core.path import Path2D  # noqa: E402
from footfall.core.plan import Footstep, PlannerConfig, WalkPlan  # noqa: E402
from footfall.core.profile import GroundProfile  # noqa: E402

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from _report import write_section  # noqa: E402

BAR_ONE, BAR_BATCH = 100_000, 1_000_000


def level_walk(n: int, *, step_m: float, body: Body, offset_m: float = 0.0) -> WalkPlan:
    steps, pos, foot = [], {"left": offset_m, "right": offset_m}, "right"
    for i in range(n):
        other = "left" if foot == "right" else "right"
        lift, land = pos[foot], pos[other] + step_m
        p0, p3 = np.array([lift, body.ankle_height_m]), np.array([land, body.ankle_height_m])
        mid, span = 0.5 * (p0 + p3), land - lift
        ctrl = np.array([p0, mid + [-0.1 * span, 0.06], mid + [0.1 * span, 0.06], p3])
        steps.append(Footstep(index=i, foot=foot, s_m=land, z_m=0.0, pitch_rad=0.0, length_m=step_m, rise_m=0.0,
                              energy_j_per_kg=2.0, lift_off_s_m=lift, swing_control_points_sz=ctrl))
        pos[foot], foot = land, other
    return WalkPlan(status="complete", reason="", goal_s_m=pos[foot], reached_s_m=pos[foot], initial_left_s_m=offset_m,
                    initial_right_s_m=offset_m, initial_z_m=0.0, steps=tuple(steps), planner=PlannerConfig())


CPU: dict[str, float] = {}      # label -> median CPU seconds (process_time), beside the wall times


def timed(fn, repeat: int, label: str = "") -> tuple[float, object]:
    """Median wall seconds of ``fn()`` and its result; the median CPU seconds go to ``CPU[label]``
    (the machine is shared: wall time includes other people's load, CPU time does not)."""
    times, cpus, out = [], [], None
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        times.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    CPU[label] = statistics.median(cpus)
    return statistics.median(times), out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small walk, few agents, one repeat")
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--agents", type=int, default=100)
    ap.add_argument("--no-write", action="store_true", help="print only, leave docs/benchmarks.md alone")
    args = ap.parse_args()
    steps, agents, repeat = (30, 8, 1) if args.quick else (args.steps, args.agents, 5)
    body, params = Body(), GaitParams()
    length = steps * 0.6 + 5.0
    profile, path = GroundProfile([[-2.0, 0.0], [length, 0.0]]), Path2D.straight(length)
    plan = level_walk(steps, step_m=0.6, body=body)

    generate_frames(plan, profile, path, body, params=params)                 # warm-up
    t_one, frames = timed(lambda: generate_frames(plan, profile, path, body, params=params), repeat, "one")
    n = len(frames)
    kw = dict(profile=profile, path=path, body=body, params=params, initial_left_s_m=0.0, initial_right_s_m=0.0,
              initial_z_m=0.0, complete=True)
    t_build, table = timed(lambda: gait_keys.build_table(plan.steps, **kw), repeat)
    preps = []
    for _ in range(repeat):
        fresh = gait_keys.build_table(plan.steps, **kw)
        t0 = time.perf_counter()
        gait_eval.prepare(fresh, profile=profile, path=path, body=body, params=params)
        preps.append(time.perf_counter() - t0)
    t_prep = statistics.median(preps)
    gait_eval.prepare(table, profile=profile, path=path, body=body, params=params)
    t_eval = timed(lambda: gait_eval.evaluate(table, np.arange(n), profile=profile, path=path, body=body,
                                              params=params), repeat)[0]

    plans = [level_walk(steps, step_m=0.55 + 0.1 * (k % 3) / 2, body=body, offset_m=0.01 * k) for k in range(agents)]
    t_batch, batch = timed(lambda: generate_frames_batch(plans, [profile] * agents, [path] * agents, body,
                                                         params=params), 1 if args.quick else 2, "batch")
    n_batch = sum(len(f) for f in batch)

    def stream_all() -> int:
        stream = GaitStream(profile, path, body, params=params, initial_left_s_m=0.0, initial_right_s_m=0.0,
                            initial_z_m=0.0)
        count = 0
        for i, step in enumerate(plan.steps):
            stream.add_steps([step], complete=i == len(plan.steps) - 1)
            while len(block := stream.next_frames(6)):
                count += len(block)
        return count

    t_stream, n_stream = timed(stream_all, 1, "stream")
    t_check, violations = timed(lambda: check_motion(frames, profile, path, body), 1 if args.quick else 3)

    one, many = n / CPU["one"], n_batch / CPU["batch"]
    rows = [
        ("one agent, generate_frames", f"{n:,}", f"{t_one * 1e3:.1f}", f"{CPU['one'] * 1e3:.1f}", f"{one:,.0f}",
         f"{one / params.fps:,.0f}", f"{'ok' if one >= BAR_ONE else 'below'} {BAR_ONE:,}"),
        (f"batch of {agents} agents", f"{n_batch:,}", f"{t_batch * 1e3:.0f}", f"{CPU['batch'] * 1e3:.0f}", f"{many:,.0f}",
         f"{many / params.fps:,.0f}", f"{'ok' if many >= BAR_BATCH else 'below'} {BAR_BATCH:,}"),
        ("one agent, GaitStream (6-frame blocks, a step at a time)", f"{n_stream:,}", f"{t_stream * 1e3:.0f}",
         f"{CPU['stream'] * 1e3:.0f}", f"{n_stream / CPU['stream']:,.0f}", f"{n_stream / CPU['stream'] / params.fps:,.0f}", ""),
    ]
    table_md = "\n".join(["| run | frames | wall ms | CPU ms | frames/s (CPU) | real-time factor | bar |",
                          "|---|---|---|---|---|---|---|"]
                         + [f"| {' | '.join(r)} |" for r in rows])
    body_md = f"""{steps} level steps of 0.6 m per walk at {params.fps:.0f} fps ({n:,} frames, {n / params.fps:.0f} s of walking); median of {repeat} runs; one process, OMP_NUM_THREADS=1.

{table_md}

Where one walk's time goes (wall): phase table {t_build * 1e3:.1f} ms ({t_build / steps * 1e3:.2f} ms per step: the push-offs are vectorised over steps, the rest is a short Python pass per step), lowering pass {t_prep * 1e3:.1f} ms (24 samples per phase, the swing reach bisection), frame evaluation {t_eval * 1e3:.1f} ms ({n / t_eval:,.0f} frames/s on its own).
The batch is one `generate_frames` per agent: the table and the lowering pass are built per agent, so it scales like the single agent (no cross-agent vectorisation). The stream pays the fixed cost of one table extension and one small evaluation (about 40 numpy calls per bisection pass, 16 passes) per step.

Motion checker on the same walk: {n / t_check:,.0f} frames/s checked; violations: {len(violations)} ({', '.join(sorted({v.kind for v in violations})) or 'none'}).
"""
    print(body_md)
    if not args.no_write:
        write_section("gait", "Gait frame generation", body_md)


if __name__ == "__main__":
    main()
