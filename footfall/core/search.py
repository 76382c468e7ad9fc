"""One planning call of the footstep search: the next ``horizon`` steps from the current stance.

The pieces live beside this module:

- ``search_space``: landing options (lattice + terrain candidates + goal) and the step cache;
- ``search_bfp``: the paper's FIND_INIT + best-first search (§4.2, Fig. 3-4);
- ``search_exact``: the exact optimum by Dinkelbach + DP over placements, and brute-force
  enumeration for the tests;
- ``search_lazy``: the same optimum, evaluating only steps that could be in it (the default;
  ``StepTable(lazy_exact=False)`` for the eager one; falls back to it if its bound ever fails);
- ``search_whole``: the minimum-energy walk from start to goal in one optimisation.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

from footfall.core.plan import PlannerKind
from footfall.core.search_bfp import bfp
from footfall.core.search_exact import build_graph, dinkelbach, enumerate_best
from footfall.core.search_lazy import BoundBroken, lazy_dinkelbach, supports_lazy
from footfall.core.search_space import StepTable, to_m, to_um
from footfall.core.search_whole import WholeResult, plan_whole

log = logging.getLogger(__name__)

__all__ = ["HorizonPlan", "StepTable", "plan_horizon", "enumerate_horizon", "plan_whole",
           "WholeResult", "to_m", "to_um"]


@dataclass(frozen=True, slots=True, kw_only=True)
class HorizonPlan:
    """The result of one planning call.

    ``landings_um``: landing positions of the chosen configuration (integer micrometres along
    the path; empty when no configuration is legal), ``efficiency_m_kg_per_j`` = sum(s)/sum(E)
    over it; ``depth``: how many legal steps ahead are possible when it is infeasible (0 = none);
    ``reasons``: the model's reason codes of the illegal first-step options; ``work``: counters
    (configurations visited, DP iterations) for the benchmark.
    """

    landings_um: tuple[int, ...]
    efficiency_m_kg_per_j: float
    depth: int
    reasons: tuple[int, ...]
    work: dict[str, int]

    @property
    def feasible(self) -> bool:
        return len(self.landings_um) > 0

    @property
    def landings_s_m(self) -> tuple[float, ...]:
        return tuple(float(x) for x in to_m(list(self.landings_um)))


def plan_horizon(table: StepTable, *, lift_off_um: int, stance_um: int, horizon: int,
                 kind: PlannerKind) -> HorizonPlan:
    """Plan the next ``horizon`` steps (``kind`` "bfp" or "exact") from (lift-off, stance)."""
    if kind == "exact":
        if table.lazy_exact and supports_lazy(table.model):
            try:
                lazy = lazy_dinkelbach(table, lift_off_um, stance_um, horizon)
            except BoundBroken as exc:
                log.warning("lazy exact search disabled for this walk: %s", exc)
                table.lazy_exact = False
            else:
                if lazy is not None:
                    eff, landings, rounds = lazy
                    return HorizonPlan(landings_um=tuple(landings), efficiency_m_kg_per_j=eff, depth=horizon,
                                       reasons=(), work={"lazy_rounds": rounds})
        graph = build_graph(table, lift_off_um, stance_um, horizon)
        found = dinkelbach(graph) if graph.has_final else None
        if found is None:
            return HorizonPlan(landings_um=(), efficiency_m_kg_per_j=0.0, depth=graph.depth,
                               reasons=graph.first_reasons, work={"dp_iterations": 0})
        eff, landings, iterations = found
        return HorizonPlan(landings_um=tuple(landings), efficiency_m_kg_per_j=eff, depth=horizon,
                           reasons=(), work={"dp_iterations": iterations})
    result = bfp(table, lift_off_um, stance_um, horizon)
    work = {"init_visited": result.init_visited, "bfp_expanded": result.bfp_expanded,
            "fallback": int(result.fallback)}
    if result.landings_um is None:
        graph = result.graph if result.graph is not None else build_graph(table, lift_off_um, stance_um, horizon)
        return HorizonPlan(landings_um=(), efficiency_m_kg_per_j=0.0, depth=graph.depth,
                           reasons=graph.first_reasons, work=work)
    return HorizonPlan(landings_um=tuple(result.landings_um),
                       efficiency_m_kg_per_j=result.efficiency_m_kg_per_j, depth=horizon,
                       reasons=(), work=work)


def enumerate_horizon(table: StepTable, *, lift_off_um: int, stance_um: int,
                      horizon: int) -> tuple[float, tuple[int, ...]] | None:
    """Brute force over all configurations (tests): (best efficiency, landings) or None."""
    found = enumerate_best(table, lift_off_um, stance_um, horizon)
    return None if found is None else (found[0], tuple(found[1]))
