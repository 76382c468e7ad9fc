"""``footfall plan TERRAIN.yaml --out plan.json``: plan footsteps offline, no processes.

Exit codes: 0 the walk reaches the goal; 3 infeasible (plan.json is still written, with the
reason and the furthest reached point); 2 bad input (one line naming the file/line or option).

Outputs are a list of writers run after planning (``OUTPUTS``): each takes the parsed arguments
and the ``PlanRun`` and returns the files it wrote, so that adding an output (frames, BVH, glTF,
X3D) is an option in ``configure`` plus one function appended to ``OUTPUTS``.
"""

from __future__ import annotations

import argparse
import pathlib
import statistics
from collections.abc import Callable
from dataclasses import dataclass

from footfall.cli import plan_outputs
from footfall.core.body import Body
from footfall.core.plan import PlannerConfig, WalkPlan
from footfall.errors import ConfigError

EXIT_OK, EXIT_INFEASIBLE = 0, 3


@dataclass(frozen=True, slots=True, kw_only=True)
class PlanRun:
    """What the writers get: the terrain spec (``footfall.terrain.spec.TerrainSpec``), body, plan."""

    spec: object
    body: Body
    plan: WalkPlan


def _horizon(text: str) -> int:
    if text == "all":
        return 0
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number of steps or 'all', got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1 (or 'all'), got {value}")
    return value


def _levels(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if value < 2:
        raise argparse.ArgumentTypeError(f"must be >= 2, got {value}")
    return value


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("terrain", help="terrain spec (config/terrains/*.yaml) or a scenario name")
    parser.add_argument("--out", required=True, type=pathlib.Path, help="plan.json to write")
    parser.add_argument("--planner", choices=["bfp", "exact"], default="bfp",
                        help="bfp = the paper's FIND_INIT + best-first; exact = true optimum (default bfp)")
    parser.add_argument("--horizon", type=_horizon, default=4, metavar="N|all",
                        help="steps planned ahead per call (default 4); 'all' = whole walk, exact only")
    parser.add_argument("--levels", type=_levels, default=13, metavar="K",
                        help="step-length levels between 0.30 and 0.90 m (default 13: 5 cm apart)")
    parser.add_argument("--body", default=None, help="humanoid body file (default config/humanoid/default.yaml)")
    parser.add_argument("--quiet", action="store_true", help="print nothing on success")
    plan_outputs.add_options(parser)


def write_plan(args: argparse.Namespace, run: PlanRun) -> list[pathlib.Path]:
    from footfall.io.plan_json import write_plan_json

    return [write_plan_json(args.out, run.plan, terrain=run.spec.name, body=run.body,
                            description=run.spec.description)]


OUTPUTS: list[Callable[[argparse.Namespace, PlanRun], list[pathlib.Path]]] = [write_plan, plan_outputs.write_animation]


def summary(run: PlanRun, written: list[pathlib.Path]) -> str:
    plan = run.plan
    ms = plan.planning_ms
    per_step = sum(ms) / len(plan.steps) if plan.steps else 0.0
    horizon = "all" if plan.planner.horizon == 0 else plan.planner.horizon
    lines = [
        f"{run.spec.name}: {plan.status}, {len(plan.steps)} steps, reached s = {plan.reached_s_m:.2f} m "
        f"of {plan.goal_s_m:.2f} m",
        f"  planner {plan.planner.kind}, horizon {horizon}, {plan.planner.levels} levels; "
        f"efficiency {plan.efficiency_m_kg_per_j:.4f} m.kg/J",
        f"  planning {sum(ms):.1f} ms in {len(ms)} calls ({per_step:.2f} ms per step, "
        f"median call {statistics.median(ms) if ms else 0.0:.2f} ms)",
    ]
    if len(ms) > 1 and ms[0] > 5.0 * statistics.median(ms[1:]):
        # The first call of a process loads the compiled kernels from numba's cache: a one-off
        # that a long-running planner node pays once, not per walk.
        rest = sum(ms[1:]) / max(len(plan.steps) - 1, 1)
        lines.append(f"  (the first call, {ms[0]:.1f} ms, includes loading the compiled kernels; "
                     f"without it {rest:.2f} ms per step)")
    if plan.status != "complete":
        lines.append(f"  infeasible: {plan.reason}")
    lines += [f"  wrote {p}" for p in written]
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    from footfall.core.walk import place_on_path, plan_walk
    from footfall.io.body import load_body
    from footfall.terrain.spec import load_terrain

    spec = load_terrain(args.terrain)
    body = load_body(args.body)
    if args.horizon == 0 and args.planner != "exact":
        raise ConfigError("--horizon all needs --planner exact (the whole walk is one exact optimisation)")
    try:
        config = PlannerConfig(kind=args.planner, horizon=args.horizon, levels=args.levels)
    except ValueError as exc:
        raise ConfigError(f"planner options: {exc}") from None
    plan = plan_walk(spec.profile, body, config, start_s_m=spec.start_s_m, goal_s_m=spec.goal_s_m)
    plan = place_on_path(plan, spec.path, hip_width_m=body.hip_width_m)
    result = PlanRun(spec=spec, body=body, plan=plan)
    written: list[pathlib.Path] = []
    for output in OUTPUTS:
        written += output(args, result)
    if not args.quiet:
        print(summary(result, written))
    return EXIT_OK if plan.status == "complete" else EXIT_INFEASIBLE
