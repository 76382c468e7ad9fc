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


def _table(model, config, spec, *, lazy: bool = False) -> StepTable:
    return StepTable(model, config, goal_s_m=spec.goal_s_m, lazy_exact=lazy,
                     span_s_m=(spec.start_s_m - config.max_step_m, spec.goal_s_m + config.max_step_m))


def _states(plan):
    """(lift-off um, stance um) before every step of a walk."""
    pos = {"left": plan.initial_left_s_m, "right": plan.initial_right_s_m}
    out = []
    for st in plan.steps:
        other = "right" if st.foot == "left" else "left"
        out.append((int(to_um(pos[st.foot])), int(to_um(pos[other]))))
        pos[st.foot] = st.s_m
    return out


def walk(spec, body, config, *, candidates: bool = True, lazy: bool = False):
    cfg = PlannerConfig(kind=config.kind, horizon=config.horizon, levels=config.levels,
                        terrain_candidates=candidates)
    model = TimedModel(StepModel(spec.profile, body))
    t0 = time.perf_counter()
    table = _table(model, cfg, spec, lazy=lazy)
    build_ms = (time.perf_counter() - t0) * 1e3
    plan = plan_walk_with(model, cfg, start_s_m=spec.start_s_m, goal_s_m=spec.goal_s_m, table=table)
    total_ms = (time.perf_counter() - t0) * 1e3
    planning = build_ms + sum(plan.planning_ms)
    return plan, table, model, planning, total_ms


def cold_calls(spec, body, config, states, samples: int, *, lazy: bool = False) -> list[float]:
    picks = states[:: max(1, len(states) // samples)][:samples] if states else []
    out = []
    for lift, stance in picks:
        t0 = time.perf_counter()
        table = _table(StepModel(spec.profile, body), config, spec, lazy=lazy)
        plan_horizon(table, lift_off_um=lift, stance_um=stance, horizon=config.horizon, kind=config.kind)
        out.append((time.perf_counter() - t0) * 1e3)
    return out


def bfp_gap(spec, body, plan, levels: int) -> tuple[int, int, float, float]:
    """(calls, calls where bfp < optimum, mean and max relative shortfall %) along a bfp walk."""
    model = StepModel(spec.profile, body)
    table = _table(model, PlannerConfig(levels=levels), spec)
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
    lazy_rows = []
    bar_hits = {"bfp": [0, 0], "exact": [0, 0]}
    for name in terrains:
        spec = load_terrain(name)
        energies = {}
        for levels in levels_list:
            cells = {}
            for kind in ("bfp", "exact"):
                config = PlannerConfig(kind=kind, horizon=4, levels=levels)
                plan, table, model, planning, total_ms = walk(spec, body, config)
                per_step = planning / max(1, len(plan.steps))
                cold = cold_calls(spec, body, config, _states(plan), samples)
                cold_med = statistics.median(cold) if cold else float("nan")
                cells[kind] = (per_step, cold_med, plan, table.triples_evaluated, table.model_calls)
                if levels == 13:
                    energies[kind] = sum(st.energy_j_per_kg for st in plan.steps)
                    walk_bar, cold_bar = BARS[kind]
                    ok_walk, ok_cold = per_step <= walk_bar, cold_med <= cold_bar
                    bar_hits[kind][0] += ok_walk
                    bar_hits[kind][1] += ok_cold
                    bars_rows.append(f"| {name} | {kind} | {per_step:.2f} ({'ok' if ok_walk else 'over'} {walk_bar:g}) "
                                     f"| {cold_med:.1f} ({'ok' if ok_cold else 'over'} {cold_bar:g}) | {plan.status} |")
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
                plan_l, table_l, model_l, planning_l, _ = walk(spec, body, config, lazy=True)
                cold_l = cold_calls(spec, body, config, _states(plan_l), samples, lazy=True)
                _, _, _, eager_triples, eager_calls = cells["exact"]
                lazy_rows.append(f"| {name} | {cells['exact'][0]:.2f} / {planning_l / max(1, len(plan_l.steps)):.2f} | "
                                 f"{cells['exact'][1]:.1f} / {statistics.median(cold_l):.1f} | "
                                 f"{eager_triples} / {table_l.triples_evaluated} | {eager_calls} / {table_l.model_calls} |")
            timing_rows.append(f"| {name} | {levels} | {cells['bfp'][0]:.2f} | {cells['bfp'][1]:.1f} | "
                               f"{cells['exact'][0]:.2f} | {cells['exact'][1]:.1f} | {PAPER_MS[name]} |")
            if levels == 13:
                calls, misses, mean_gap, max_gap = bfp_gap(spec, body, cells["bfp"][2], levels)
                gap_rows.append(f"| {name} | {calls} | {misses} | {mean_gap:.2f} % | {max_gap:.2f} % |")
        t0 = time.perf_counter()
        whole, *_ = walk(spec, body, PlannerConfig(kind="exact", horizon=0, levels=13))
        whole_ms = (time.perf_counter() - t0) * 1e3
        e_all = sum(st.energy_j_per_kg for st in whole.steps)
        energy_rows.append(f"| {name} | {energies['bfp']:.2f} | {energies['exact']:.2f} | {e_all:.2f} | "
                           f"{100 * (energies['bfp'] / e_all - 1):.1f} % | {whole_ms:.0f} |")
    n = len(terrains)
    try:
        load = open("/proc/loadavg").read().split()[:3]
        load_note = f" Load average at the end of the run: {' / '.join(load)} (1 / 5 / 15 min) on {os.cpu_count()} cores."
    except OSError:
        load_note = ""
    return "\n".join([
        f"Horizon n = 4, step lengths 0.30-0.90 m on K levels, terrain-aware candidates on; one process, "
        f"OMP_NUM_THREADS=1. Cold call = fresh step model + empty cache + one call (median of {samples} stances "
        "along the walk); per step = all planning of a walk (cache warm after the first call) / steps. "
        "The paper's column is its Table 2 (ms per step, Java on a 1.3 GHz CPU, 13 levels)." + load_note
        + (" **--quick**" if quick else ""),
        "",
        "| terrain | K | bfp ms/step | bfp cold ms | exact ms/step | exact cold ms | paper ms/step |",
        "|---|---|---|---|---|---|---|",
        *timing_rows,
        "",
        f"Bars at K = 13 (ms, median): bfp per step met on {bar_hits['bfp'][0]}/{n} terrains, cold on "
        f"{bar_hits['bfp'][1]}/{n}; exact per step on {bar_hits['exact'][0]}/{n}, cold on {bar_hits['exact'][1]}/{n}.",
        "",
        "| terrain | planner | ms per step (bar) | cold call ms (bar) | walk |",
        "|---|---|---|---|---|",
        *bars_rows,
        "",
        "Whole-walk energy (J/kg, K = 13): the receding-horizon walks against the one-shot minimum "
        "(`--planner exact --horizon all`).",
        "",
        "| terrain | bfp | exact n=4 | exact all | bfp above optimum | exact-all ms |",
        "|---|---|---|---|---|---|",
        *energy_rows,
        "",
        "bfp against the exact optimum at every call of the bfp walk (same state, same options):",
        "",
        "| terrain | calls | bfp below optimum | mean shortfall | max shortfall |",
        "|---|---|---|---|---|",
        *gap_rows,
        "",
        "Terrain-aware candidates (K = 13): committed steps whose length is not a lattice level (a "
        "terrain candidate, or the goal), and the walk with candidates off.",
        "",
        "| terrain | planner | steps on candidates | without candidates |",
        "|---|---|---|---|",
        *cand_rows,
        "",
        "Lazy exact (opt-in, `StepTable(lazy_exact=True)`: key-frame energy bound, only steps that could "
        "be in the optimum are evaluated) against the eager exact optimiser, K = 13, same optimum:",
        "",
        "| terrain | ms per step eager / lazy | cold ms eager / lazy | triples eager / lazy | model calls eager / lazy |",
        "|---|---|---|---|---|",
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


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="three terrains, K = 13 only")
    args = parser.parse_args()
    body = run(args.quick)
    print(body)
    write_section("planning", "Footstep planning (bfp, exact, whole walk)", body)
    return 0


if __name__ == "__main__":
    sys.exit(main())
