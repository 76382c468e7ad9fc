"""The paper's footstep search (§4.2, Fig. 3 and Fig. 4): FIND_INIT, then best-first (BFP).

A configuration q = (s_1, ..., s_n) is the sequence of the next n step lengths; we hold it as
the landing positions it produces (integer micrometres), cut at the first landing that reaches
the goal.  Step i's length is one of the options from its stance (search_space.StepTable: the K
lattice lengths plus terrain-aware candidates); a neighbour moves one step to the adjacent
option (the paper's +-1 level on one coordinate) and keeps the later step lengths, each snapped
to the nearest option from its new stance (so every configuration lies in the exact
optimiser's space and exact >= bfp holds by construction).

Typos of Fig. 4 fixed as in reconstruction.md §3: the visited test is on q', and the search
returns q when no legal neighbour is more efficient (ties count as no improvement: flat ground
has plateaus of equal efficiency).

FIND_INIT's breadth-first search is capped (``init_budget`` configurations).  Past the cap, a
depth-first search (options nearest s_init first, a few model calls) looks for a legal
configuration; if its budget runs out too, the question "is any configuration legal?" is
answered exactly by the DP of search_exact, which also supplies the legal configuration nearest
to q_init.  This bounds the work on stairs and on infeasible ground (a wall: every one of the
K^n configurations would otherwise be tried).
"""

from __future__ import annotations

import bisect
import heapq

import numpy as np
from dataclasses import dataclass

from footfall.core.search_exact import Graph, build_graph, nearest_feasible
from footfall.core.search_space import StepTable

Config = tuple[int, ...]


@dataclass(frozen=True, slots=True, kw_only=True)
class BfpResult:
    """``landings_um`` of the chosen configuration (None when none is legal), its efficiency,
    the configurations FIND_INIT and BFP visited, and the DP graph when the fallback ran."""

    landings_um: Config | None
    efficiency_m_kg_per_j: float
    init_visited: int
    bfp_expanded: int
    fallback: bool
    graph: Graph | None


class _Space:
    """Neighbour moves and evaluation of configurations from one (lift-off, stance)."""

    def __init__(self, table: StepTable, lift_um: int, stance_um: int, horizon: int,
                 initial_um: int | None = None) -> None:
        self.table, self.lift, self.stance, self.n = table, lift_um, stance_um, horizon
        self.initial_um = table.initial_um if initial_um is None else initial_um

    def snap(self, b_um: int, length_um: int) -> int | None:
        opts = self.table.option_list(b_um)
        if not opts:
            return None
        target = b_um + length_um
        j = bisect.bisect_left(opts, target)
        if j < len(opts) and opts[j] == target:
            return target
        below = opts[j - 1] if j > 0 else None
        above = opts[j] if j < len(opts) else None
        if below is None or (above is not None and above - target < target - below):
            return above
        return below

    def extend(self, landings: list[int], lengths: list[int]) -> Config | None:
        """Append steps of the given lengths (snapped) until n steps or the goal."""
        for length in lengths:
            if len(landings) == self.n or (landings and self.table.is_terminal(landings[-1])):
                break
            b = landings[-1] if landings else self.stance
            c = self.snap(b, length)
            if c is None:
                return None
            landings.append(c)
        return tuple(landings)

    def initial(self) -> Config | None:
        return self.extend([], [self.initial_um] * self.n)

    def neighbours(self, q: Config) -> list[Config]:
        out = []
        pos = (self.stance, *q)
        for i in range(len(q)):
            opts = self.table.option_list(pos[i])
            j = bisect.bisect_left(opts, q[i])
            old_lengths = [q[k] - pos[k] for k in range(i + 1, len(q))]
            for j2 in (j - 1, j + 1):
                if 0 <= j2 < len(opts):
                    tail = old_lengths + [self.initial_um] * self.n
                    nq = self.extend([*q[:i], opts[j2]], tail)
                    if nq is not None:
                        out.append(nq)
        return out

    def triples(self, q: Config) -> list[tuple[int, int, int]]:
        p = (self.lift, self.stance, *q)
        return [(p[k], p[k + 1], p[k + 2]) for k in range(len(q))]

    def score(self, configs: list[Config], *, ahead: list[Config] = ()) -> list[float | None]:
        """Efficiency sum(s)/sum(E) of each configuration, None when a step is illegal.

        ``ahead``: configurations the search will probably score next; if ``configs`` need a
        model call, their missing steps go into the same call (one call's fixed cost, and
        the swing adjustment's iterations run side by side instead of one call after another).
        """
        table = self.table
        per_config = [self.triples(q) for q in configs]
        need = [t for ts in per_config for t in _unknown_tail(table, ts)]
        if need:
            extra = [t for q in ahead for t in _unknown_tail(table, self.triples(q))] if ahead else ()
            table.lookup(need, prefetch=extra)
        out: list[float | None] = []
        for q, ts in zip(configs, per_config):
            energy = 0.0
            for t in ts:
                legal, e, _ = table.peek(t)
                if not legal:
                    energy = None
                    break
                energy += e
            out.append(None if energy is None else (q[-1] - self.stance) / 1e6 / energy)
        return out


def _unknown_tail(table: StepTable, triples: list[tuple[int, int, int]]) -> list[tuple[int, int, int]]:
    """The steps of a configuration that must be evaluated to score it: from its first unknown
    step on, unless a known illegal step comes first (then none: it is illegal anyway)."""
    for k, t in enumerate(triples):
        hit = table.peek(t)
        if hit is None:
            return triples[k:]
        if not hit[0]:
            return []
    return []


def find_init(space: _Space, *, budget: int, dfs_budget: int = 24,
              fallback: bool = True) -> tuple[Config | None, float, int, Graph | None]:
    """Fig. 3: breadth-first from q_init to the first legal configuration.

    ``fallback = False``: give up after the rings (an extra start of the multi-start search).

    The queue is taken one ring (grid distance from q_init) at a time, each ring's legality in
    one model call; the first legal configuration in queue order is the one Fig. 3 returns.
    Returns (configuration or None, its efficiency, configurations visited, fallback graph).
    """
    q0 = space.initial()
    if q0 is None:
        return None, 0.0, 0, None
    ring: list[Config] = [q0]
    visited = {q0}
    popped = 0
    while ring and popped < budget:
        ring = ring[:budget - popped]
        popped += len(ring)
        for q, eff in zip(ring, space.score(ring)):
            if eff is not None:
                return q, eff, popped, None
        nxt: list[Config] = []
        for q in ring:
            for nq in space.neighbours(q):
                if nq not in visited:
                    visited.add(nq)
                    nxt.append(nq)
        ring = nxt
    if not fallback:
        return None, 0.0, popped, None
    q = _depth_first(space, budget=dfs_budget)
    if q is not None:
        return q, space.score([q])[0], popped, None
    graph = build_graph(space.table, space.lift, space.stance, space.n)
    if not graph.has_final:
        return None, 0.0, popped, graph
    q = tuple(nearest_feasible(graph, space.table.initial_um / 1e6))
    return q, space.score([q])[0], popped, graph


def _depth_first(space: _Space, *, budget: int) -> Config | None:
    """A legal configuration by depth-first search, options nearest s_init first.

    Each expanded state has all its options evaluated in one model call, so a stair that the
    breadth-first rings cannot reach costs about n model calls instead of the whole DP graph.
    Returns None when ``budget`` expansions did not find one (the caller then asks the DP).
    """
    table, s_init = space.table, space.table.initial_um
    expansions = 0

    def extend(landings: tuple[int, ...]) -> Config | None:
        nonlocal expansions
        if len(landings) == space.n or (landings and table.is_terminal(landings[-1])):
            return landings
        if expansions >= budget:
            return None
        expansions += 1
        p = (space.lift, space.stance, *landings)
        entry = table.complete_entries(np.array([p[-2]]), np.array([p[-1]]))[0]
        legal = entry.landing_um[entry.legal].tolist()
        for c in sorted(legal, key=lambda c: (abs(c - p[-1] - s_init), c)):
            found = extend((*landings, c))
            if found is not None:
                return found
        return None

    return extend(())


def _prefetch(spaces: list[_Space], rings: int) -> None:
    """Evaluate every configuration within ``rings`` moves of each start's q_init in one model call.

    The best-first search usually ends within a few moves of q_init, and in a walk most of these
    steps are cached from the previous call, so one batched call replaces several small ones
    (each model call has a fixed cost of about half a millisecond).  The previous call's plan,
    one step on, and its neighbours go into the same call: the local search
    from q_init usually ends near it.
    """
    space = spaces[0]
    seen: set[Config] = set()
    for sp in spaces:
        q0 = sp.initial()
        if q0 is None or q0 in seen:
            continue
        seen.add(q0)
        ring = [q0]
        for _ in range(rings):
            ring = [nq for q in ring for nq in sp.neighbours(q) if nq not in seen and not seen.add(nq)]
    for k, sp in enumerate(spaces):
        shifted = _shifted_hint(sp, k)
        if shifted is not None and shifted not in seen:
            seen.add(shifted)
            ring = [shifted]
            for _ in range(rings):
                ring = [nq for q in ring for nq in sp.neighbours(q) if nq not in seen and not seen.add(nq)]
    if seen:
        space.score(list(seen))


def _shifted_hint(space: _Space, start: int = 0) -> Config | None:
    """A start's previous configuration (0: the returned one) without its committed first step,
    extended by repeating its last step length (a steady walk's guess); None when the walk did
    not commit its first step."""
    hint = space.table.bfp_hints.get(start)
    if hint is None:
        return None
    stance, landings = hint
    if len(landings) < 2 or landings[0] != space.stance or stance != space.lift:
        return None
    last = landings[-1] - landings[-2] if len(landings) >= 2 else space.table.initial_um
    return space.extend(list(landings[1:]), [last] * space.n)


def _ring(space: _Space, configs: list[Config], seen: set[Config]) -> list[Config]:
    """The neighbours of ``configs`` not in ``seen`` (which is not changed)."""
    out: list[Config] = []
    fresh: set[Config] = set()
    for q in configs:
        for nq in space.neighbours(q):
            if nq not in seen and nq not in fresh:
                fresh.add(nq)
                out.append(nq)
    return out


def bfp(table: StepTable, lift_um: int, stance_um: int, horizon: int, *,
        init_budget: int = 64, max_expansions: int = 20_000, prefetch_rings: int = 1,
        look_ahead: bool = True, extra_starts_um: tuple[int, ...] | None = None,
        compiled: bool | None = None) -> BfpResult:
    """FIND_INIT then Fig. 4's best-first search to a local optimum of efficiency.

    ``extra_starts_um`` (default ``table.bfp_extra_starts_um``): more initial step lengths; the
    same local search runs from each q_init = (s, ..., s) (FIND_INIT's rings only: the paper's
    start keeps the fallbacks), and the best local optimum of all the starts is returned.  An
    empty tuple is the paper's single-start search.  ``compiled`` (default
    ``table.compiled_bfp``): run the compiled search of search_fast.py, which returns the same
    result; ``prefetch_rings`` and ``look_ahead`` only steer this reference's model calls.
    """
    extra = table.bfp_extra_starts_um if extra_starts_um is None else tuple(extra_starts_um)
    if table.compiled_bfp if compiled is None else compiled:
        # the same search compiled (search_fast.py); None on its rare reference-only paths
        from footfall.core.search_fast import bfp_compiled      # noqa: PLC0415 (imports this module)
        result = bfp_compiled(table, lift_um, stance_um, horizon, init_budget=init_budget,
                              max_expansions=max_expansions, extra_starts_um=extra)
        if result is not None:
            return result
    spaces = [_Space(table, lift_um, stance_um, horizon)]
    spaces += [_Space(table, lift_um, stance_um, horizon, int(s)) for s in extra if int(s) != table.initial_um]
    if prefetch_rings:
        _prefetch(spaces, prefetch_rings)
    best_q, best_eff, visited_init, expanded, graph = _local_search(
        spaces[0], init_budget=init_budget, max_expansions=max_expansions, look_ahead=look_ahead)
    for k, space in enumerate(spaces[1:] if best_q is not None else (), start=1):
        # an extra start follows its own basin through the walk: from its previous local
        # optimum, one step on, when that still applies (else from its q_init)
        shifted = _shifted_hint(space, k)
        eff = space.score([shifted])[0] if shifted is not None else None
        q, eff, visited, more, _ = _local_search(space, init_budget=init_budget, max_expansions=max_expansions,
                                                 look_ahead=look_ahead, fallback=False,
                                                 start=None if eff is None else (shifted, eff))
        visited_init, expanded = visited_init + visited, expanded + more
        if q is not None:
            table.bfp_hints[k] = (stance_um, q)
            if eff > best_eff:
                best_q, best_eff = q, eff
    if best_q is None:
        return BfpResult(landings_um=None, efficiency_m_kg_per_j=0.0, init_visited=visited_init,
                         bfp_expanded=0, fallback=graph is not None, graph=graph)
    table.bfp_hints[0] = (stance_um, best_q)
    return BfpResult(landings_um=best_q, efficiency_m_kg_per_j=best_eff, init_visited=visited_init,
                     bfp_expanded=expanded, fallback=graph is not None, graph=graph)


def _local_search(space: _Space, *, init_budget: int, max_expansions: int, look_ahead: bool,
                  fallback: bool = True, start: tuple[Config, float] | None = None):
    """FIND_INIT + best-first from ``space``'s q_init, or from ``start`` (a legal configuration
    and its efficiency): (q or None, efficiency, visited, expanded, graph)."""
    if start is None:
        q0, eff0, visited_init, graph = find_init(space, budget=init_budget, fallback=fallback)
    else:
        (q0, eff0), visited_init, graph = start, 1, None
    if q0 is None:
        return None, 0.0, visited_init, 0, graph
    counter = 0
    open_heap = [(-eff0, counter, q0)]
    visited = {q0}
    best_q, best_eff = q0, eff0
    expanded = 0
    while open_heap and expanded < max_expansions:
        neg_eff, _, q = heapq.heappop(open_heap)
        eff = -neg_eff
        expanded += 1
        nbrs = space.neighbours(q)
        # the next expansion is one of these neighbours: their neighbours ride along in the
        # same model call, if there is one (the scores, and so the search, do not change)
        ahead = [] if not look_ahead else _ring(space, nbrs, {q, *nbrs})
        improved = False
        for nq, neff in zip(nbrs, space.score(nbrs, ahead=ahead)):
            if neff is None or neff <= eff:
                continue
            improved = True
            if nq not in visited:
                visited.add(nq)
                counter += 1
                heapq.heappush(open_heap, (-neff, counter, nq))
                if neff > best_eff:
                    best_q, best_eff = nq, neff
        if not improved:
            # Fig. 4 returns q here; keep a better configuration seen earlier if there is one.
            if eff >= best_eff:
                best_q, best_eff = q, eff
            break
    return best_q, best_eff, visited_init, expanded, graph
