"""The driver of the compiled bfp: runs search_jit_bfp's kernel until it needs no model call.

A planning call (search_bfp.bfp with ``compiled``) is a few *rounds*.  A round runs the whole
search (both starts, FIND_INIT, Fig. 4's loop) in the kernel over the step store; the kernel
returns the steps it did not find there, having guessed them to see further (search_jit.py).
The driver evaluates them all in one step-model call and runs another round; a round that
requested nothing is the result, the same as search_bfp's reference search on the same
state.  On a walk the store is warm and the surrogate exact on uniform ground, so most calls
are one model call and one clean round (docs/planning.md, "Where the time goes").

The rare paths stay in Python: FIND_INIT's depth-first and DP fallbacks (the kernel reports
that its rings found nothing; the driver runs search_bfp's fallback and gives the kernel the
configuration to continue from), and a previous plan longer than the current horizon (after
the walk shortened its horizon before a wall: then the whole call is the reference search).
"""

from __future__ import annotations

import numpy as np

from footfall.core.search_bfp import BfpResult, _Space
from footfall.core.search_exact import build_graph, nearest_feasible
from footfall.core.search_jit import DONE, FULL, NEED_FALLBACK, NO_START
from footfall.core.search_jit_bfp import bfp_run
from footfall.core.search_space import StepTable
from footfall.core.search_store import S_FULL

# rounds before the driver gives up on the kernel for this call (never reached in practice:
# every round with requests makes the store strictly larger)
_MAX_ROUNDS = 200


def bfp_compiled(table: StepTable, lift_um: int, stance_um: int, horizon: int, *, init_budget: int,
                 max_expansions: int, extra_starts_um: tuple[int, ...], dfs_budget: int = 24,
                 request_cap: int = 512, pool_cap: int = 1024, max_rounds: int = _MAX_ROUNDS) -> BfpResult | None:
    """search_bfp.bfp by the kernel; None when the call must take the reference path.

    ``request_cap``: most steps asked for in one round; ``pool_cap``: configurations a run
    holds at first (doubled when a run fills it); ``max_rounds``: rounds before giving up
    to the reference path.  None of them changes the result.
    """
    n = int(horizon)
    starts = [table.initial_um] + [int(s) for s in extra_starts_um if int(s) != table.initial_um]
    hints = [table.bfp_hints.get(k) for k in range(len(starts))]
    width = max([n] + [len(h[1]) for h in hints if h is not None])
    hint_len = np.full(len(starts), -1, dtype=np.int64)
    hint_stance = np.zeros(len(starts), dtype=np.int64)
    hint_land = np.zeros((len(starts), width), dtype=np.int64)
    for k, hint in enumerate(hints):
        if hint is None or k == 0:       # the paper start's hint only steers the reference's prefetch
            continue
        h_stance, land = hint
        if len(land) - 1 > n and land[0] == stance_um and h_stance == lift_um:
            return None
        hint_len[k], hint_stance[k] = len(land), h_stance
        hint_land[k, :len(land)] = land
    starts_arr = np.array(starts, dtype=np.int64)
    store = table.store
    start0 = np.zeros((1, n), dtype=np.int64)
    start0_len, start0_eff, start0_visited = 0, 0.0, 0
    graph = None
    cache = (np.zeros(len(starts), dtype=np.int64), np.zeros((len(starts), 5), dtype=np.int64),
             np.zeros((len(starts), 2, n), dtype=np.int64), np.zeros((len(starts), 2)))
    for _ in range(max_rounds):
        stores = (store.otab, store.opool, store.ostate, store.keys, store.val, store.skeys, store.sval)
        (status, best_row, best_len, best_eff, visited_init, expanded, new_land, new_len, requests,
         popped0) = bfp_run(lift_um, stance_um, n, starts_arr, hint_len, hint_stance, hint_land, start0, start0_len,
                            start0_eff, start0_visited, init_budget, max_expansions, dfs_budget, pool_cap, request_cap, stores,
                            *cache)
        if len(requests):
            table.evaluate_steps(requests)
            continue
        if status == FULL:
            if store.ostate[S_FULL]:
                store.grow_options()
            else:
                pool_cap *= 2
            continue
        if status == NO_START:
            return BfpResult(landings_um=None, efficiency_m_kg_per_j=0.0, init_visited=0, bfp_expanded=0,
                             fallback=False, graph=None)
        if status == NEED_FALLBACK:
            # FIND_INIT's rings and its depth-first search found nothing: the DP decides
            graph = build_graph(table, lift_um, stance_um, n)
            if not graph.has_final:
                return BfpResult(landings_um=None, efficiency_m_kg_per_j=0.0, init_visited=int(popped0),
                                 bfp_expanded=0, fallback=True, graph=graph)
            q = tuple(nearest_feasible(graph, table.initial_um / 1e6))
            start0 = np.zeros((1, n), dtype=np.int64)
            start0[0, :len(q)] = q
            start0_len, start0_eff = len(q), _Space(table, lift_um, stance_um, n).score([q])[0]
            start0_visited = int(popped0)
            cache[0][:] = 0               # the paper start now begins from the DP's configuration
            continue
        assert status == DONE
        for k in range(1, len(starts)):
            if new_len[k] >= 0:
                table.bfp_hints[k] = (stance_um, tuple(new_land[k, :new_len[k]].tolist()))
        best = tuple(best_row[:best_len].tolist())
        table.bfp_hints[0] = (stance_um, best)
        return BfpResult(landings_um=best, efficiency_m_kg_per_j=float(best_eff), init_visited=int(visited_init),
                         bfp_expanded=int(expanded), fallback=graph is not None, graph=graph)
    return None
