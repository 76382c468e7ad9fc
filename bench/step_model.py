"""Benchmark: the step model's cost per step triple, kernels before and after, side by side.

Run by ``make bench``; ``--quick`` for a smoke run.  Writes its section of docs/benchmarks.md.

The batches are the triples (lift-off, stance, landing) one cold exact planning call evaluates
(K = 13, n = 4) from a stance in the middle of each Table 2 terrain's exact walk: what the
exact search feeds the model.  Each batch is timed through ``StepModel.evaluate_many`` with

- ``numpy``: the reference path (``StepModel(compiled=False)``);
- ``before``: the compiled kernels (step_jit.py, swing_jit.py) of commit ``BEFORE``, loaded
  from git into a scratch package and swapped in for ``step_jit.kinematics_rows`` (the rest of
  ``evaluate_many``, the compiled ``support`` included, is this tree's in both columns);
- ``after``: the kernels of this tree;

in alternation, best of several rounds, CPU time (``time.process_time``).  It also checks that
``after`` returns the same reasons as ``numpy`` on every batch and energies within 1e-9 J/kg.
"""

from __future__ import annotations

import argparse
import importlib
import os
import pathlib
import subprocess
import sys
import tempfile
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

import footfall.core.step_jit as step_jit  # noqa: E402
from footfall.core.legality import StepModel  # noqa: E402
from footfall.core.plan import PlannerConfig  # noqa: E402
from footfall.core.search import StepTable, plan_horizon, to_um  # noqa: E402
from footfall.core.walk import plan_walk_with  # noqa: E402
from footfall.io.body import load_body  # noqa: E402
from footfall.terrain.spec import load_terrain  # noqa: E402

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from _report import write_section  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[1]
BEFORE = "67ad604"          # the kernels before the per-triple work (2026-12-13)
TERRAINS = ("flat", "upstairs", "uphill", "downstairs", "downhill", "fig10a", "fig10b")


class Recorder:
    """The step model, recording every batch it is asked to evaluate."""

    def __init__(self, model: StepModel) -> None:
        self.model = model
        self.body, self.step, self.energy = model.body, model.step, model.energy
        self.batches: list[np.ndarray] = []

    def evaluate_many(self, a, b, c):
        self.batches.append(np.stack([np.asarray(a, float), np.asarray(b, float), np.asarray(c, float)]))
        return self.model.evaluate_many(a, b, c)

    def candidate_positions(self, *args):
        return self.model.candidate_positions(*args)

    def support(self, *args):
        return self.model.support(*args)


def cold_batch(spec, body) -> np.ndarray:
    """(3, n) metres: the triples of one cold exact call from the middle of the exact walk."""
    cfg = PlannerConfig(kind="exact", horizon=4, levels=13)
    span = (spec.start_s_m - cfg.max_step_m, spec.goal_s_m + cfg.max_step_m)
    model = StepModel(spec.profile, body)
    plan = plan_walk_with(model, cfg, start_s_m=spec.start_s_m, goal_s_m=spec.goal_s_m,
                          table=StepTable(model, cfg, goal_s_m=spec.goal_s_m, span_s_m=span))
    pos = {"left": plan.initial_left_s_m, "right": plan.initial_right_s_m}
    states = []
    for st in plan.steps:
        other = "right" if st.foot == "left" else "left"
        states.append((int(to_um(pos[st.foot])), int(to_um(pos[other]))))
        pos[st.foot] = st.s_m
    lift, stance = states[len(states) // 2]
    rec = Recorder(StepModel(spec.profile, body))
    plan_horizon(StepTable(rec, cfg, goal_s_m=spec.goal_s_m, span_s_m=span), lift_off_um=lift,
                 stance_um=stance, horizon=4, kind="exact")
    return np.concatenate(rec.batches, axis=1)


def load_before():
    """``kinematics_rows`` of commit BEFORE from git, or None (with the reason) if unavailable."""
    try:
        files = {name: subprocess.run(["git", "-C", str(ROOT), "show", f"{BEFORE}:footfall/core/{name}"],
                                      check=True, capture_output=True, text=True).stdout
                 for name in ("step_jit.py", "swing_jit.py")}
    except (OSError, subprocess.CalledProcessError) as exc:
        return None, f"git show {BEFORE} failed: {exc}"
    pkg = pathlib.Path(tempfile.gettempdir()) / f"footfall_kernels_{BEFORE}" / "kernels_before"
    pkg.mkdir(parents=True, exist_ok=True)
    (pkg / "__init__.py").write_text("")
    for name, text in files.items():
        text = text.replace("from footfall.core.swing_jit import", "from kernels_before.swing_jit import")
        path = pkg / name
        if not path.exists() or path.read_text() != text:
            path.write_text(text)
    sys.path.insert(0, str(pkg.parent))
    return importlib.import_module("kernels_before.step_jit").kinematics_rows, ""


def time_batch(model: StepModel, batch: np.ndarray, rounds: int) -> float:
    """Best CPU microseconds per triple of ``evaluate_many`` over ``rounds`` runs."""
    a, b, c = batch
    best = np.inf
    for _ in range(rounds):
        t0 = time.process_time()
        model.evaluate_many(a, b, c)
        best = min(best, time.process_time() - t0)
    return best * 1e6 / batch.shape[1]


def run(quick: bool) -> str:
    body = load_body(None)
    terrains = ("flat", "upstairs", "fig10a") if quick else TERRAINS
    rounds = 2 if quick else 7
    after_kernel = step_jit.kinematics_rows
    before_kernel, why = load_before()
    rows, ratios = [], []
    for name in terrains:
        spec = load_terrain(ROOT / "config" / "terrains" / f"{name}.yaml")
        batch = cold_batch(spec, body)
        fast, ref = StepModel(spec.profile, body), StepModel(spec.profile, body, compiled=False)
        a, b, c = batch
        got, want = fast.evaluate_many(a, b, c), ref.evaluate_many(a, b, c)
        same = bool(np.array_equal(got.reason, want.reason))
        ok = want.legal
        err = float(np.max(np.abs(got.energy_j_per_kg[ok] - want.energy_j_per_kg[ok]))) if ok.any() else 0.0
        t_ref = time_batch(ref, batch, max(1, rounds // 3))
        t_before = np.nan
        t_after = np.inf
        for _ in range(2):      # alternate, so that a change of load hits both
            if before_kernel is not None:
                step_jit.kinematics_rows = before_kernel
                try:
                    fast.evaluate_many(a[:4], b[:4], c[:4])       # compile or load before timing
                    t_before = np.nanmin([t_before, time_batch(fast, batch, rounds)])
                finally:
                    step_jit.kinematics_rows = after_kernel
            t_after = min(t_after, time_batch(fast, batch, rounds))
        ratios.append(t_before / t_after)
        rows.append(f"| {name} | {batch.shape[1]} | {100 * got.legal.mean():.0f} % | "
                    f"{got.swing_iterations.mean():.2f} | {t_ref:.2f} | {t_before:.2f} | {t_after:.2f} | "
                    f"{t_before / t_after:.2f} | {'yes' if same else 'NO'} / {err:.1e} |")
    load = "%.1f / %.1f / %.1f" % os.getloadavg()
    note = f" (before unavailable: {why})" if before_kernel is None else ""
    return "\n".join([
        "The triples one cold exact call (K = 13, n = 4) evaluates from the middle of each terrain's "
        "exact walk, timed through `StepModel.evaluate_many`: the numpy reference, the compiled "
        f"kernels of commit `{BEFORE}` (before: its `kinematics_rows` swapped in, the rest of "
        "`evaluate_many` this tree's) and of this tree (after), alternating, best of "
        f"{rounds} rounds, CPU µs per triple{note}. Load average at the end: {load} on "
        f"{os.cpu_count()} cores." + (" **--quick**" if quick else ""),
        "",
        "| terrain | triples | legal | swing adjustments per triple | numpy µs | before µs | after µs "
        "| before / after | same reasons / max energy diff (J/kg) |",
        "|---|---|---|---|---|---|---|---|---|",
        *rows,
        "",
        f"Median speed-up before / after: {np.nanmedian(ratios):.2f}x.",
    ])


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="three terrains, fewer rounds")
    args = parser.parse_args()
    StepModel(load_terrain(ROOT / "config" / "terrains" / "flat.yaml").profile,
              load_body(None)).evaluate_many([-0.6], [0.0], [0.6])        # load the kernels first
    body = run(args.quick)
    print(body)
    write_section("step_model", "Step model: cost per step triple", body)
    return 0


if __name__ == "__main__":
    sys.exit(main())
