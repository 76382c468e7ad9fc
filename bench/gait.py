"""Benchmark: gait frame generation, one agent, a batch of agents and the stream; the checker on top.

Run by ``make bench``; ``--quick`` for a smoke run.  Writes its section of docs/benchmarks.md.

- one agent: a long level walk (``--steps`` steps of 0.6 m) at 60 fps, frames per second of
  ``generate_frames`` (median CPU time of runs), split into the phase table build, the lowering
  pass and the frame evaluation; beside it the numpy reference of the last two (gait_ref.py),
  measured in the same run; the real-time factor is frames/s over 60;
- a batch: ``generate_frames_batch`` over ``--agents`` agents each on its own walk, and the
  same split for the batch (tables, all built at once by ``build_tables``, then one lowering and
  evaluation call for all agents); beside it the same tables built one ``build_table`` at a time;
- streaming: the same walk through ``GaitStream`` a step at a time in blocks of 6 frames (how
  the node runs it);
- the checker: ``check_motion`` on the long walk (frames checked per second) and its verdict.
Bars (SPEC §6): >= 100,000 frames/s for one agent and >= 1,000,000 frames/s batched, one core.
All times are CPU seconds of this process (``time.process_time``): the machine is shared.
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

from footfall.core import gait_eval, gait_keys, gait_ref  # noqa: E402
from footfall.core.body import Body  # noqa: E402
from footfall.core.gait import GaitParams, GaitStream, generate_frames, generate_frames_batch  # noqa: E402
from footfall.core.gait_tables_many import build_tables  # noqa: E402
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


def _thp() -> str:
    """The machine's transparent huge page settings (numpy madvises arrays >= 4 MiB)."""
    parts = []
    for name in ("enabled", "defrag"):
        try:
            text = pathlib.Path(f"/sys/kernel/mm/transparent_hugepage/{name}").read_text()
        except OSError:
            return "transparent huge pages: unknown"
        chosen = text[text.find("[") + 1:text.find("]")] if "[" in text else text.strip()
        parts.append(f"{name} {chosen}")
    return "transparent huge pages " + ", ".join(parts)


def cpu(fn, repeat: int) -> tuple[float, object]:
    """Median CPU seconds of ``fn()`` (process_time: other people's load is not counted) and its result."""
    times, out = [], None
    for _ in range(repeat):
        out = None                       # the last result freed first: one output alive at a time
        c0 = time.process_time()
        out = fn()
        times.append(time.process_time() - c0)
    return statistics.median(times), out


def split(make_tables, profiles, paths, body, params, counts, repeat: int, *, reference: bool = False,
          out=None):
    """CPU seconds of (tables, lowering pass, evaluation) for the tables ``make_tables()`` gives
    (the evaluation into ``out``, gait_eval.frame_buffers, when given)."""
    t_tab, t_low, t_eval = [], [], []
    for _ in range(repeat):
        c0 = time.process_time()
        tables = make_tables()
        c1 = time.process_time()
        if reference:
            for t, g, q in zip(tables, profiles, paths):
                gait_ref.prepare(t, profile=g, path=q, body=body, params=params)
        else:
            gait_eval.prepare_many(tables, profiles, paths, body, params)
        c2 = time.process_time()
        if reference:
            for t, g, q, n in zip(tables, profiles, paths, counts):
                gait_ref.evaluate(t, np.arange(n), profile=g, path=q, body=body, params=params)
        else:
            gait_eval.evaluate_many(tables, [np.arange(n) for n in counts], profiles=profiles, paths=paths, body=body,
                                    params=params, out=out)
        c3 = time.process_time()
        t_tab.append(c1 - c0)
        t_low.append(c2 - c1)
        t_eval.append(c3 - c2)
    return statistics.median(t_tab), statistics.median(t_low), statistics.median(t_eval)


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
    kw = dict(profile=profile, path=path, body=body, params=params, initial_left_s_m=0.0, initial_right_s_m=0.0,
              initial_z_m=0.0, complete=True)

    c0 = time.process_time()
    generate_frames(plan, profile, path, body, params=params)        # loads (or compiles) the numba kernels
    t_first = time.process_time() - c0
    t_one, frames = cpu(lambda: generate_frames(plan, profile, path, body, params=params), repeat)
    n = len(frames)
    one_tab, one_low, one_eval = split(lambda: [gait_keys.build_table(plan.steps, **kw)], [profile], [path], body,
                                       params, [n], repeat)
    _, ref_low, ref_eval = split(lambda: [gait_keys.build_table(plan.steps, **kw)], [profile], [path], body,
                                 params, [n], max(1, repeat // 2), reference=True)

    plans = [level_walk(steps, step_m=0.55 + 0.1 * (k % 3) / 2, body=body, offset_m=0.01 * k) for k in range(agents)]
    profiles, paths = [profile] * agents, [path] * agents
    batch_repeat = 1 if args.quick else 5
    batch = generate_frames_batch(plans, profiles, paths, body, params=params)
    counts = [len(f) for f in batch]
    n_batch = sum(counts)
    del batch
    # Output arrays written call after call (gait_eval.frame_buffers, generate_frames_batch(out=)),
    # touched once here; and, alternated with it in the same run, new arrays every call (their page
    # faults, and huge-page compaction when the kernel must make room, are counted then).
    buffers = gait_eval.frame_buffers(n_batch)
    for x in buffers:
        x.fill(0)
    reused, fresh = [], []
    for _ in range(batch_repeat):
        reused.append(cpu(lambda: generate_frames_batch(plans, profiles, paths, body, params=params, out=buffers),
                          1)[0])
        fresh.append(cpu(lambda: generate_frames_batch(plans, profiles, paths, body, params=params), 1)[0])
    t_batch, t_fresh = statistics.median(reused), statistics.median(fresh)

    def batch_tables():                  # what generate_frames_batch builds: all tables at once
        return build_tables([p.steps for p in plans], profiles=profiles, paths=paths,
                            initial_left_s_m=[p.initial_left_s_m for p in plans],
                            initial_right_s_m=[p.initial_right_s_m for p in plans],
                            initial_z_m=[p.initial_z_m for p in plans], body=body, params=params)

    def loop_tables():                   # the same tables one build_table at a time
        return [gait_keys.build_table(p.steps, **{**kw, "initial_left_s_m": p.initial_left_s_m,
                                                   "initial_right_s_m": p.initial_right_s_m}) for p in plans]

    b_tab, b_low, b_eval = split(batch_tables, profiles, paths, body, params, counts, batch_repeat, out=buffers)
    tab_many, tab_loop = [], []
    for _ in range(batch_repeat):        # alternated, so that both see the same load
        tab_many.append(cpu(batch_tables, 1)[0])
        tab_loop.append(cpu(loop_tables, 1)[0])
    tab_many, tab_loop = statistics.median(tab_many + [b_tab]), statistics.median(tab_loop)

    def stream_all() -> int:
        stream = GaitStream(profile, path, body, params=params, initial_left_s_m=0.0, initial_right_s_m=0.0,
                            initial_z_m=0.0)
        count = 0
        for i, step in enumerate(plan.steps):
            stream.add_steps([step], complete=i == len(plan.steps) - 1)
            while len(block := stream.next_frames(6)):
                count += len(block)
        return count

    t_stream, n_stream = cpu(stream_all, 1 if args.quick else 2)
    t_check, violations = cpu(lambda: check_motion(frames, profile, path, body), 1 if args.quick else 3)

    def row(label: str, count: int, seconds: float, bar: int | None) -> str:
        rate = count / seconds
        verdict = "" if bar is None else f"{'ok' if rate >= bar else 'below'} {bar:,}"
        return f"| {label} | {count:,} | {seconds * 1e3:.1f} | {rate:,.0f} | {rate / params.fps:,.0f} | {verdict} |"

    def ms(x: float) -> str:
        return f"{x * 1e3:.1f}"

    rows = "\n".join([
        "| run | frames | CPU ms | frames/s | real-time factor | bar |", "|---|---|---|---|---|---|",
        row("one agent, generate_frames", n, t_one, BAR_ONE),
        row(f"batch of {agents} agents, generate_frames_batch into reused output arrays (out=)", n_batch, t_batch,
            BAR_BATCH),
        row(f"batch of {agents} agents, generate_frames_batch, new output arrays each call", n_batch, t_fresh, None),
        row("one agent, GaitStream (a step at a time, 6-frame blocks)", n_stream, t_stream, None),
        row(f"batch of {agents}, lowering + evaluation only (the compiled part)", n_batch, b_low + b_eval, None),
    ])
    body_md = f"""{steps} level steps of 0.6 m per walk at {params.fps:.0f} fps ({n:,} frames, {n / params.fps:.0f} s of walking); CPU time (`process_time`) of this process, median of {repeat} runs (batch {batch_repeat}); OMP_NUM_THREADS=1. Kernels loaded before timing (first call {t_first * 1e3:.0f} ms: numba cache load, or compile when the cache is cold).

{rows}

The bar is judged on the batch into reused output arrays, as a game or a crowd simulation runs it frame after frame; new arrays each call add their first-touch page faults ({(t_fresh - t_batch) / n_batch * 1e9:.0f} ns a frame in this run, {_thp()}; the two alternated in one run).

Where the time goes (CPU ms), measured side by side (the batch's evaluation into the reused arrays):

| stage | one agent | one agent, numpy reference | batch of {agents} |
|---|---|---|---|
| phase tables (batch: gait_tables_many.build_tables, all agents at once) | {ms(one_tab)} | (same) | {ms(b_tab)} |
| phase tables one at a time (gait_keys.build_table per agent), same run | (same) | (same) | {ms(tab_loop)} |
| lowering pass ({params.lowering_samples} samples per phase: reach limit, swing lifts) | {ms(one_low)} | {ms(ref_low)} | {ms(b_low)} |
| frame evaluation | {ms(one_eval)} | {ms(ref_eval)} | {ms(b_eval)} |

Lowering and evaluation are compiled with numba (footfall/core/gait_jit.py), a sample or frame at a time, all agents' tables in one call; they are {(ref_low + ref_eval) / (one_low + one_eval):.1f}x faster than the numpy reference here. The phase table is {one_tab / (one_tab + one_low + one_eval):.0%} of one walk's time and {b_tab / (b_tab + b_low + b_eval):.0%} of the batch's. Phase tables of the batch: {tab_many / agents * 1e3:.2f} ms per agent built together, {tab_loop / agents * 1e3:.2f} ms one at a time ({tab_loop / tab_many:.1f}x; medians of {batch_repeat} alternated runs; load average {os.getloadavg()[0]:.1f}).

Motion checker on the same walk: {n / t_check:,.0f} frames/s checked; violations: {len(violations)} ({', '.join(sorted({v.kind for v in violations})) or 'none'}).
"""
    print(body_md)
    if not args.no_write:
        write_section("gait", "Gait frame generation", body_md)


if __name__ == "__main__":
    main()
