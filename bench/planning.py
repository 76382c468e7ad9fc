"""Benchmark: footstep planning time beside the paper's Table 2, optimality of bfp, whole-walk energy.

Run by ``make bench``; ``--quick`` for a smoke run.  Writes its section of docs/benchmarks.md.

- cold call: a fresh step model and an empty cache, then one planning call (n = 4) from a stance
  taken along the walk (median over several stances);
- per step over a walk: the walk's planning time (all calls, cache warm after the first) / steps;
- bfp vs the optimum: at every call of the bfp walk, exact on the same state;
- energy of the whole walk under bfp, exact-n and exact-all (one optimisation, start to goal);
- terrain-aware candidates: how many committed steps land on one; what fails without them;
- where the time goes: the step model's share, triples evaluated, model calls.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")        # one core, as the bars are stated

from footfall.core.legality import StepModel  # noqa: E402
from footfall.core.plan import PlannerConfig  # noqa: E402
from footfall.core.search import StepTable, plan_horizon, to_um  # noqa: E402
from footfall.core import walk as walk_module  # noqa: E402
from footfall.core.walk import plan_walk_with  # noqa: E402
from footfall.io.body import load_body  # noqa: E402
from footfall.terrain.spec import load_terrain  # noqa: E402

sys.path.insert(0, str(__import__("pathlib").Path(__file__).resolve().parent))
from _report import write_section  # noqa: E402

PAPER_MS = {"flat": 15, "upstairs": 67, "uphill": 19, "downstairs": 103, "downhill": 13, "fig10a": 44, "fig10b": 69}
BARS = {"bfp": (1.0, 10.0), "exact": (3.0, 15.0)}     # (per step over a walk, cold call) ms


class TimedModel:
    """The step model with a stopwatch on every call (where the time goes)."""

    def __init__(self, model: StepModel) -> None:
        self.model = model
        self.body, self.step, self.energy = model.body, model.step, model.energy   # for the lazy bound
        self.seconds = 0.0
        self.calls = 0

    def _timed(self, fn, *args):
        t0 = time.perf_counter()
        try:
            return fn(*args)
        finally:
            self.seconds += time.perf_counter() - t0
            self.calls += 1

    def evaluate_many(self, *args):
        return self._timed(self.model.evaluate_many, *args)

    def candidate_positions(self, *args):
        return self._timed(self.model.candidate_positions, *args)

    def support(self, *args):
        return self._timed(self.model.support, *args)


class CpuClock:
    """CPU seconds (``time.process_time``) spent in the planning calls of a walk: the machine is
    shared, and CPU time is what load distorts least (wall time is reported beside it)."""

    seconds = 0.0

    @classmethod
    def timed_plan_horizon(cls, *args, **kwargs):
        t0 = time.process_time()
        try:
            return plan_horizon(*args, **kwargs)
        finally:
            cls.seconds += time.process_time() - t0


walk_module.plan_horizon = CpuClock.timed_plan_horizon

# the default bfp (with its second start, beyond the paper), the paper's single-start bfp, and
# the default bfp's Python reference search (search_bfp.py: the same plans, side by side)
PLANNERS = {"bfp": ("bfp", None), "bfp-paper": ("bfp", ()), "bfp-python": ("bfp", None), "exact": ("exact", None)}
K13_ONLY = ("bfp-paper", "bfp-python")


def _table(model, config, spec, *, lazy: bool = True, starts=None, compiled: bool = True) -> StepTable:
    extra = {} if starts is None else {"bfp_extra_starts_m": starts}
    return StepTable(model, config, goal_s_m=spec.goal_s_m, lazy_exact=lazy, compiled_bfp=compiled,
                     span_s_m=(spec.start_s_m - config.max_step_m, spec.goal_s_m + config.max_step_m), **extra)


def _states(plan):
    """(lift-off um, stance um) before every step of a walk."""
    pos = {"left": plan.initial_left_s_m, "right": plan.initial_right_s_m}
    out = []
    for st in plan.steps:
        other = "right" if st.foot == "left" else "left"
        out.append((int(to_um(pos[st.foot])), int(to_um(pos[other]))))
        pos[st.foot] = st.s_m
    return out


def walk(spec, body, config, *, candidates: bool = True, lazy: bool = True, starts=None, compiled: bool = True):
    """(plan, table, timed model, planning wall ms, total wall ms, planning CPU ms)."""
    cfg = PlannerConfig(kind=config.kind, horizon=config.horizon, levels=config.levels,
                        terrain_candidates=candidates)
    model = TimedModel(StepModel(spec.profile, body))
    t0, c0 = time.perf_counter(), time.process_time()
    table = _table(model, cfg, spec, lazy=lazy, starts=starts, compiled=compiled)
    build_ms = (time.perf_counter() - t0) * 1e3
    build_cpu_ms = (time.process_time() - c0) * 1e3
    CpuClock.seconds = 0.0
    plan = plan_walk_with(model, cfg, start_s_m=spec.start_s_m, goal_s_m=spec.goal_s_m, table=table)
    total_ms = (time.perf_counter() - t0) * 1e3
    planning = build_ms + sum(plan.planning_ms)
    return plan, table, model, planning, total_ms, build_cpu_ms + CpuClock.seconds * 1e3


def walk_repeated(spec, body, config, repeats: int, **kw):
    """``walk`` ``repeats`` times from scratch (same plan each time): the first run's plan,
    table and model with the median planning wall and CPU ms (a single walk of 10-20 ms is at
    the mercy of one GC pause or one scheduling hiccup on a shared machine)."""
    runs = [walk(spec, body, config, **kw) for _ in range(max(1, repeats))]
    plan, table, model, _, total_ms, _ = runs[0]
    assert all([st.s_m for st in r[0].steps] == [st.s_m for st in plan.steps] for r in runs), "plans differ"
    return (plan, table, model, statistics.median(r[3] for r in runs), total_ms,
            statistics.median(r[5] for r in runs))


def cold_calls(spec, body, config, states, samples: int, *, lazy: bool = True,
               starts=None, compiled: bool = True) -> tuple[list[float], list[float]]:
    """Wall and CPU ms of cold single calls (fresh model and cache) at stances along the walk."""
    picks = states[:: max(1, len(states) // samples)][:samples] if states else []
    wall, cpu = [], []
    for lift, stance in picks:
        t0, c0 = time.perf_counter(), time.process_time()
        table = _table(StepModel(spec.profile, body), config, spec, lazy=lazy, starts=starts, compiled=compiled)
        plan_horizon(table, lift_off_um=lift, stance_um=stance, horizon=config.horizon, kind=config.kind)
        wall.append((time.perf_counter() - t0) * 1e3)
        cpu.append((time.process_time() - c0) * 1e3)
    return wall, cpu


def bfp_gap(spec, body, plan, levels: int, *, starts=None) -> tuple[int, int, float, float]:
    """(calls, calls where bfp < optimum, mean and max relative shortfall %) along a bfp walk."""
    model = StepModel(spec.profile, body)
    table = _table(model, PlannerConfig(levels=levels), spec, starts=starts)
    misses, gaps = 0, []
    states = _states(plan)
    for lift, stance in states:
        b = plan_horizon(table, lift_off_um=lift, stance_um=stance, horizon=4, kind="bfp")
        e = plan_horizon(table, lift_off_um=lift, stance_um=stance, horizon=4, kind="exact")
        gap = 0.0 if not e.feasible else 100.0 * (1.0 - b.efficiency_m_kg_per_j / e.efficiency_m_kg_per_j)
        if gap > 1e-7:
            misses += 1
            gaps.append(gap)
    return len(states), misses, (statistics.mean(gaps) if gaps else 0.0), (max(gaps) if gaps else 0.0)


def run(quick: bool) -> str:
    body = load_body(None)
    terrains = ["flat", "upstairs", "downstairs"] if quick else list(PAPER_MS)
    levels_list = [13] if quick else [13, 11, 7]
    samples = 2 if quick else 5
    timing_rows, bars_rows, energy_rows, gap_rows, cand_rows, time_rows = [], [], [], [], [], []
    lazy_rows, ref_rows = [], []
    bar_hits = {label: [0, 0, 0, 0] for label in PLANNERS}     # wall step, wall cold, cpu step, cpu cold
    for name in terrains:
        spec = load_terrain(name)
        energies = {}
        for levels in levels_list:
            cells = {}
            for label, (kind, starts) in PLANNERS.items():
                if label in K13_ONLY and levels != 13:
                    continue
                compiled = label != "bfp-python"
                config = PlannerConfig(kind=kind, horizon=4, levels=levels)
                plan, table, model, planning, total_ms, cpu_ms = walk_repeated(spec, body, config, samples,
                                                                               starts=starts, compiled=compiled)
                steps = max(1, len(plan.steps))
                per_step, per_step_cpu = planning / steps, cpu_ms / steps
                cold, cold_cpu = cold_calls(spec, body, config, _states(plan), samples, starts=starts,
                                            compiled=compiled)
                cold_med = statistics.median(cold) if cold else float("nan")
                cold_cpu_med = statistics.median(cold_cpu) if cold_cpu else float("nan")
                cells[label] = (per_step, cold_med, plan, table.triples_evaluated, table.model_calls,
                                per_step_cpu, cold_cpu_med)
                if levels == 13:
                    energies[label] = sum(st.energy_j_per_kg for st in plan.steps)
                    walk_bar, cold_bar = BARS[kind]
                    oks = (per_step <= walk_bar, cold_med <= cold_bar, per_step_cpu <= walk_bar, cold_cpu_med <= cold_bar)
                    for i, ok in enumerate(oks):
                        bar_hits[label][i] += ok
                    bars_rows.append(f"| {name} | {label} | {per_step_cpu:.2f} / {per_step:.2f} "
                                     f"({'ok' if oks[2] else 'over'} {walk_bar:g}) | {cold_cpu_med:.1f} / {cold_med:.1f} "
                                     f"({'ok' if oks[3] else 'over'} {cold_bar:g}) | {table.model_calls / steps:.1f} | "
                                     f"{table.triples_evaluated / steps:.0f} | {plan.status} |")
                    if label in K13_ONLY:
                        if label == "bfp-python":
                            same = [st.s_m for st in plan.steps] == [st.s_m for st in cells["bfp"][2].steps]
                            ref_rows.append(f"| {name} | {cells['bfp'][5]:.2f} / {per_step_cpu:.2f} | "
                                            f"{cells['bfp'][6]:.1f} / {cold_cpu_med:.1f} | "
                                            f"{cells['bfp'][4] / max(1, len(cells['bfp'][2].steps)):.1f} / "
                                            f"{table.model_calls / steps:.1f} | "
                                            f"{per_step_cpu / max(cells['bfp'][5], 1e-9):.1f}x | "
                                            f"{'same' if same else 'DIFFERENT'} |")
                        continue
                    lattice = set(table.levels_um.tolist())
                    used = sum(int(to_um(st.length_m)) not in lattice for st in plan.steps)
                    plain, *_ = walk(spec, body, config, candidates=False)
                    cand_rows.append(f"| {name} | {kind} | {used} / {len(plan.steps)} | {plain.status}"
                                     f"{' at s = %.2f m' % plain.reached_s_m if plain.status != 'complete' else ''} |")
                    share = 100.0 * model.seconds * 1e3 / total_ms if total_ms > 0 else 0.0
                    time_rows.append(f"| {name} | {kind} | {share:.0f} % | {table.triples_evaluated} | "
                                     f"{table.model_calls} | {table.triples_evaluated / max(1, len(plan.steps)):.0f} |")
            if levels == 13:
                config = PlannerConfig(kind="exact", horizon=4, levels=13)
                plan_e, table_e, _, _, _, cpu_e = walk_repeated(spec, body, config, samples, lazy=False)
                _, cold_e_cpu = cold_calls(spec, body, config, _states(plan_e), samples, lazy=False)
                _, _, _, lazy_triples, lazy_calls, lazy_step_cpu, lazy_cold_cpu = cells["exact"]
                lazy_rows.append(f"| {name} | {cpu_e / max(1, len(plan_e.steps)):.2f} / {lazy_step_cpu:.2f} | "
                                 f"{statistics.median(cold_e_cpu):.1f} / {lazy_cold_cpu:.1f} | "
                                 f"{table_e.triples_evaluated} / {lazy_triples} | {table_e.model_calls} / {lazy_calls} | "
                                 f"{'same' if [st.s_m for st in plan_e.steps] == [st.s_m for st in cells['exact'][2].steps] else 'DIFFERENT'} |")
            timing_rows.append(f"| {name} | {levels} | {cells['bfp'][5]:.2f} / {cells['bfp'][0]:.2f} | "
                               f"{cells['bfp'][6]:.1f} / {cells['bfp'][1]:.1f} | "
                               f"{cells['exact'][5]:.2f} / {cells['exact'][0]:.2f} | "
                               f"{cells['exact'][6]:.1f} / {cells['exact'][1]:.1f} | {PAPER_MS[name]} |")
            if levels == 13:
                for label in ("bfp", "bfp-paper"):
                    calls, misses, mean_gap, max_gap = bfp_gap(spec, body, cells[label][2], levels,
                                                               starts=PLANNERS[label][1])
                    gap_rows.append(f"| {name} | {label} | {calls} | {misses} | {mean_gap:.2f} % | {max_gap:.2f} % |")
        t0 = time.perf_counter()
        whole, *_ = walk(spec, body, PlannerConfig(kind="exact", horizon=0, levels=13))
        whole_ms = (time.perf_counter() - t0) * 1e3
        e_all = sum(st.energy_j_per_kg for st in whole.steps)
        energy_rows.append(f"| {name} | {energies['bfp-paper']:.2f} | {energies['bfp']:.2f} | {energies['exact']:.2f} | "
                           f"{e_all:.2f} | {100 * (energies['bfp'] / e_all - 1):.1f} % | {whole_ms:.0f} |")
    n = len(terrains)
    try:
        load = open("/proc/loadavg").read().split()[:3]
        load_note = f" Load average at the end of the run: {' / '.join(load)} (1 / 5 / 15 min) on {os.cpu_count()} cores."
    except OSError:
        load_note = ""
    compile_s, load_s = jit_cost()
    return "\n".join([
        f"Step model compiled with numba (footfall/core/step_jit.py, swing_jit.py): the one-time JIT "
        f"compile costs {compile_s:.1f} s of CPU in a fresh process with an empty cache (paid once per "
        f"machine: `cache=True` keeps it in `footfall/core/__pycache__/numba-HASH`, `footfall warm` fills it); with the cache, importing "
        f"numba and loading the kernels costs {load_s:.2f} s per process. Neither is in the times below "
        "(the benchmark loads the kernels first).",
        "",
        f"Horizon n = 4, step lengths 0.30-0.90 m on K levels, terrain-aware candidates on; one process, "
        f"OMP_NUM_THREADS=1. Cold call = fresh step model + empty cache + one call (median of {samples} stances "
        f"along the walk); per step = all planning of a walk (cache warm after the first call) / steps, median of {samples} walks from scratch. "
        "The paper's column is its Table 2 (ms per step, Java on a 1.3 GHz CPU, 13 levels)." + load_note
        + (" **--quick**" if quick else ""),
        "",
        "Times are **CPU / wall** ms (`time.process_time` / `time.perf_counter`). `bfp` is the default "
        "bfp (the paper's search plus a second start from 0.75 m steps, docs/planning.md); `bfp-paper` "
        "is the paper's single-start search.",
        "",
        "| terrain | K | bfp ms/step | bfp cold ms | exact ms/step | exact cold ms | paper ms/step |",
        "|---|---|---|---|---|---|---|",
        *timing_rows,
        "",
        "Bars at K = 13, terrains within the bar by CPU time (by wall time in brackets): " + "; ".join(
            f"{label} per step met on {h[2]}/{n} ({h[0]}/{n}), cold on {h[3]}/{n} ({h[1]}/{n})"
            for label, h in bar_hits.items()) + ".",
        "",
        "| terrain | planner | ms per step CPU / wall (bar) | cold call ms CPU / wall (bar) | model calls per step | triples per step | walk |",
        "|---|---|---|---|---|---|---|",
        *bars_rows,
        "",
        "The compiled bfp (default; search_fast.py) against its Python reference search (search_bfp.py, "
        "`StepTable(compiled_bfp=False)`), K = 13, CPU ms; the committed steps must be the same:",
        "",
        "| terrain | ms per step compiled / Python | cold ms compiled / Python | model calls per step compiled / Python | speed-up per step | steps |",
        "|---|---|---|---|---|---|",
        *ref_rows,
        "",
        "Whole-walk energy (J/kg, K = 13): the receding-horizon walks against the one-shot minimum "
        "(`--planner exact --horizon all`).",
        "",
        "| terrain | bfp-paper | bfp | exact n=4 | exact all | bfp above optimum | exact-all ms |",
        "|---|---|---|---|---|---|---|",
        *energy_rows,
        "",
        "bfp against the exact optimum at every call of the bfp walk (same state, same options):",
        "",
        "| terrain | planner | calls | below optimum | mean shortfall | max shortfall |",
        "|---|---|---|---|---|---|",
        *gap_rows,
        "",
        "Terrain-aware candidates (K = 13): committed steps whose length is not a lattice level (a "
        "terrain candidate, or the goal), and the walk with candidates off.",
        "",
        "| terrain | planner | steps on candidates | without candidates |",
        "|---|---|---|---|",
        *cand_rows,
        "",
        "Lazy exact (the default, `StepTable(lazy_exact=True)`: key-frame energy bound, only steps that could "
        "be in the optimum are evaluated) against the eager exact optimiser (`lazy_exact=False`), K = 13, CPU ms:",
        "",
        "| terrain | ms per step eager / lazy | cold ms eager / lazy | triples eager / lazy | model calls eager / lazy | walk |",
        "|---|---|---|---|---|---|",
        *lazy_rows,
        "",
        "Where the time goes (K = 13, whole walk): the step model's share of the walk's time (planning and "
        "the one full evaluation of each committed step), step triples it evaluated for the search, its "
        "calls, and triples per committed step.",
        "",
        "| terrain | planner | model share | triples | model calls | triples per step |",
        "|---|---|---|---|---|---|",
        *time_rows,
    ])


def jit_cost() -> tuple[float, float]:
    """CPU seconds of a fresh process's first step-model call: with an empty numba cache (the
    compile), then with the cache that run wrote (numba import + cache load)."""
    import subprocess
    import tempfile

    code = ("import time; t = time.process_time(); import numpy as np; "
            "from footfall.core.legality import StepModel; from footfall.core.body import Body; "
            "from footfall.core.profile import GroundProfile; "
            "StepModel(GroundProfile([[-3.0, 0.0], [3.0, 0.0]]), Body()).evaluate_many([-0.6], [0.0], [0.6]); "
            "print(time.process_time() - t)")
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        runs = [float(subprocess.run([sys.executable, "-c", code], env=env, check=True, capture_output=True,
                                     text=True).stdout.split()[-1]) for _ in range(2)]
    return runs[0], runs[1]


def _warm() -> None:
    """Compile or load the numba kernels (step model, compiled bfp, exact lazy and eager) before
    anything is timed."""
    from footfall.core.profile import GroundProfile
    model = StepModel(GroundProfile([[-3.0, 0.0], [3.0, 0.0]]), load_body(None))
    model.evaluate_many([-0.6], [0.0], [0.6])
    model = StepModel(GroundProfile([[-3.0, 0.0], [14.0, 0.0]]), load_body(None))
    plan_walk_with(model, PlannerConfig(), start_s_m=0.0, goal_s_m=12.0)      # the stores grow too
    for lazy in (True, False):
        model = StepModel(GroundProfile([[-3.0, 0.0], [1.0, 0.0], [1.0, 0.15], [6.0, 0.15]]), load_body(None))
        config = PlannerConfig(kind="exact")
        table = StepTable(model, config, goal_s_m=5.0, span_s_m=(-1.0, 6.0), lazy_exact=lazy)
        plan_walk_with(model, config, start_s_m=0.0, goal_s_m=5.0, table=table)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="three terrains, K = 13 only")
    args = parser.parse_args()
    _warm()
    body = run(args.quick)
    print(body)
    write_section("planning", "Footstep planning (bfp, exact, whole walk)", body)
    return 0


if __name__ == "__main__":
    sys.exit(main())
