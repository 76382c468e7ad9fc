"""Whole-walk mode (``--planner exact --horizon all``): the minimum-energy walk, start to goal.

Beyond the paper.  With the whole path fixed, sum(s) is the distance to the goal for every
complete walk, so the best efficiency is the least total energy: a shortest path over the
states (a, b) = (last two placements).  Every step moves forward (landing > stance), so the
states form a DAG ordered by b; sweeping b in increasing order settles each state before it is
expanded (all its predecessors have a smaller stance).  One model call per stance position.

If no walk reaches the goal, the answer is the least-energy walk to the furthest reachable
landing, so a caller can report how far the body gets.
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass

import numpy as np

from footfall.core.search_space import StepTable, legal_options, pair_keys


@dataclass(frozen=True, slots=True, kw_only=True)
class WholeResult:
    """``landings_um``: the walk's landings (to the goal, or to the furthest reachable point);
    ``complete``: the goal is reached; ``energy_j_per_kg``: total; ``reasons``: the model's reason
    codes of the illegal options from the furthest stance (when incomplete)."""

    landings_um: tuple[int, ...]
    complete: bool
    energy_j_per_kg: float
    states: int
    reasons: tuple[int, ...]


def plan_whole(table: StepTable, lift_um: int, stance_um: int, *, max_states: int = 200_000) -> WholeResult:
    """Least-energy sequence of legal steps from (lift-off, stance) to a landing at the goal.

    States are settled in waves: every non-terminal option lands at least ``advance`` ahead of
    its stance (the shorter of the lattice's and the candidates' minimum), so all states whose
    stance lies within ``advance`` of the smallest unsettled one are final together and are
    expanded in one model call.
    """
    advance = max(1, min(table.min_um, table.candidate_min_um))
    best: dict[tuple[int, int], tuple[float, int | None]] = {(lift_um, stance_um): (0.0, None)}
    by_b: dict[int, list[int]] = {stance_um: [lift_um]}
    heap = [stance_um]
    final: tuple[float, tuple[int, int], int] | None = None
    furthest: tuple[int, float, tuple[int, int]] = (stance_um, 0.0, (lift_um, stance_um))
    furthest_reasons: tuple[int, ...] = ()
    settled = 0
    while heap and settled < max_states:
        b0 = heap[0]
        a_list: list[int] = []
        b_list: list[int] = []
        while heap and heap[0] < b0 + advance:
            b = heapq.heappop(heap)
            for a in by_b.pop(b):
                a_list.append(a)
                b_list.append(b)
        settled += len(a_list)
        a_arr = np.array(a_list, dtype=np.int64)
        b_arr = np.array(b_list, dtype=np.int64)
        entries = table.complete_entries(a_arr, b_arr)
        cost = np.array([best[(a, b)][0] for a, b in zip(a_list, b_list)])
        if sum(len(e.landing_um) for e in entries) == 0:
            continue
        for e in entries:
            if e.b_um == furthest[0] and not e.legal.any():
                furthest_reasons = tuple(int(r) for r in e.reason)
        src, land, energy = legal_options(entries)
        total = cost[src] + energy
        if len(src) == 0:
            continue
        terminal = land >= table.goal_um
        if terminal.any():
            j = int(np.flatnonzero(terminal)[np.argmin(total[terminal])])
            if final is None or total[j] < final[0]:
                final = (float(total[j]), (a_list[int(src[j])], b_list[int(src[j])]), int(land[j]))
        live = np.flatnonzero(~terminal)
        if len(live) == 0:
            continue
        stance = b_arr[src[live]]
        keys = pair_keys(stance, land[live])
        order = live[np.lexsort((total[live], keys))]          # by (stance, landing), then cost
        sorted_keys = pair_keys(b_arr[src[order]], land[order])
        first = order[np.concatenate([[True], sorted_keys[1:] != sorted_keys[:-1]])]
        for j in first.tolist():
            c, t = int(land[j]), float(total[j])
            a, b = a_list[int(src[j])], b_list[int(src[j])]
            best[(b, c)] = (t, a)
            if c not in by_b:
                by_b[c] = []
                heapq.heappush(heap, c)
            by_b[c].append(b)
            if c > furthest[0] or (c == furthest[0] and t < furthest[1]):
                furthest = (c, t, (b, c))
    if final is not None:
        energy_total, state, last = final
        landings = [last]
        complete = True
        reasons: tuple[int, ...] = ()
    else:
        _, energy_total, state = furthest
        landings = []
        complete = False
        reasons = furthest_reasons
    while state != (lift_um, stance_um):
        a, b = state
        landings.append(b)
        state = (best[state][1], a)
    return WholeResult(landings_um=tuple(reversed(landings)), complete=complete,
                       energy_j_per_kg=energy_total, states=settled, reasons=reasons)
