"""FIND_INIT, the best-first local search and bfp's starts, compiled (search_jit.py's pieces).

Each function mirrors its reference in search_bfp.py; see search_jit.py for how unknown steps
are requested and guessed, and search_fast.py for the driver.  ``W`` is the per-run work
space, ``T`` the stores (options and steps), ``R`` the requests; tuples are unpacked once per
function, outside the loops (search_jit.py: reference counting).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from footfall.core.search_jit import (DONE, FULL, NEED_FALLBACK, NO_START, _new_options, extend_rows, heap_pop,
                                      heap_push, insert_rows, neighbours, score_rows)
from footfall.core.search_store import EMPTY, S_FULL, S_GOAL, S_K, S_M, slot1


@njit(cache=True)
def _find_init(lift, stance, n, init, budget, W, T, R):
    """search_bfp.find_init's rings: (pool id of the first legal configuration or -1, its
    efficiency, configurations popped, q_init has no option)."""
    pool, plen, meta, vis, ring, nxt, scratch, slen, heap, hid, ok, eff, ids, sel, iota, one = W
    otab, opool, ost, tkeys, tval, skeys, sval = T
    rkeys, rlist, rmeta = R
    filled = extend_rows(scratch, 0, 0, scratch, 0, 0, 0, init, stance, n, otab, opool, ost)
    if filled < 0:
        return -1, 0.0, 0, ost[S_FULL] == 0
    slen[0] = filled
    sel[0] = True
    vis[:] = -1
    insert_rows(scratch, 1, slen, sel, vis, pool, plen, meta, ids)
    if ids[0] < 0:
        return -1, 0.0, 0, False
    ring[0] = ids[0]
    ring_len = 1
    popped = 0
    while ring_len > 0 and popped < budget:
        ring_len = min(ring_len, budget - popped)
        popped += ring_len
        score_rows(pool, ring, ring_len, plen, lift, stance, tkeys, tval, skeys, sval, rkeys, rlist, rmeta, ok, eff, ost)
        for r in range(ring_len):
            if ok[r]:
                return ring[r], eff[r], popped, False
        nxt_len = 0
        for r in range(ring_len):
            m = neighbours(pool, ring[r], plen[ring[r]], stance, n, init, otab, opool, ost, scratch, slen)
            sel[:m] = True
            insert_rows(scratch, m, slen, sel, vis, pool, plen, meta, ids)
            if meta[1]:
                return -1, 0.0, popped, False
            for j in range(m):
                if ids[j] >= 0:
                    nxt[nxt_len] = ids[j]
                    nxt_len += 1
        if ost[S_FULL] or rmeta[1]:
            return -1, 0.0, popped, False
        ring, nxt = nxt, ring
        ring_len = nxt_len
    return -1, 0.0, popped, False


@njit(cache=True)
def _depth_first(lift, stance, n, s_init, budget, cand, ccount, cpos, W, T, R):
    """search_bfp._depth_first without recursion: a legal configuration by depth-first search,
    each expanded state's legal options tried nearest s_init first (ties: the shorter).
    Expanding a state needs all its options (the reference evaluates them in one call), so
    unknown ones are all requested.  Returns the pool id of the configuration or -1."""
    pool, plen, meta, vis, ring, nxt, scratch, slen, heap, hid, ok, eff, ids, sel, iota, one = W
    otab, opool, ost, tkeys, tval, skeys, sval = T
    rkeys, rlist, rmeta = R
    goal = ost[S_GOAL]
    row = scratch.shape[0] - 2                           # the path; rows 0.. hold a state's options
    depth = 0
    expansions = 0
    while True:
        # enter the node row[:depth]
        if depth == n or (depth > 0 and scratch[row, depth - 1] >= goal):
            slen[row] = depth
            sel[row] = True
            q = meta[0]
            if q >= pool.shape[0]:
                meta[1] = 1
                return -1
            for k in range(depth):
                pool[q, k] = scratch[row, k]
            plen[q] = depth
            meta[0] += 1
            return q
        if expansions < budget:
            expansions += 1
            a = lift if depth == 0 else (stance if depth == 1 else scratch[row, depth - 2])
            b = stance if depth == 0 else scratch[row, depth - 1]
            s = slot1(otab, b)
            if s >= 0:
                off, cnt = otab[s, 1], otab[s, 2]
            else:
                off, cnt = _new_options(b, -1 - s, otab, opool, ost)
            if cnt < 0:
                return -1
            for j in range(cnt):
                sel[j] = True
                scratch[j, 0] = opool[off + j]
                slen[j] = 1
            # one-step configurations from (a, b): score_rows scores from (lift, stance)
            score_rows(scratch, iota, cnt, slen, a, b, tkeys, tval, skeys, sval, rkeys, rlist, rmeta, ok, eff, ost)
            k = 0
            for j in range(cnt):
                if ok[j]:
                    c = opool[off + j]
                    key = abs(c - b - s_init)
                    i = k
                    while i > 0 and (abs(cand[depth, i - 1] - b - s_init) > key
                                     or (abs(cand[depth, i - 1] - b - s_init) == key and cand[depth, i - 1] > c)):
                        cand[depth, i] = cand[depth, i - 1]
                        i -= 1
                    cand[depth, i] = c
                    k += 1
            ccount[depth] = k
            cpos[depth] = 0
        else:
            depth -= 1                   # this node returns None without expanding
        # the node at ``depth`` tries its next candidate; exhausted nodes return None upwards
        while True:
            if depth < 0:
                return -1
            if cpos[depth] < ccount[depth]:
                scratch[row, depth] = cand[depth, cpos[depth]]
                cpos[depth] += 1
                depth += 1
                break
            depth -= 1


@njit(cache=True)
def _best_first(q0, eff0, lift, stance, n, init, max_expansions, W, T, R):
    """search_bfp._local_search's Fig. 4 loop from pool id q0: (best id, its efficiency, expanded)."""
    pool, plen, meta, vis, ring, nxt, scratch, slen, heap, hid, ok, eff, ids, sel, iota, one = W
    otab, opool, ost, tkeys, tval, skeys, sval = T
    rkeys, rlist, rmeta = R
    vis[:] = -1
    for k in range(plen[q0]):
        scratch[0, k] = pool[q0, k]
    slen[0] = plen[q0]
    sel[0] = True
    insert_rows(scratch, 1, slen, sel, vis, pool, plen, meta, ids)
    if ids[0] < 0:
        return q0, eff0, 0
    size = heap_push(heap, hid, 0, -eff0, 0, ids[0])
    counter = 0
    best, best_eff = ids[0], eff0
    expanded = 0
    while size > 0 and expanded < max_expansions:
        neg, q, size = heap_pop(heap, hid, size)
        e_q = -neg
        expanded += 1
        m = neighbours(pool, q, plen[q], stance, n, init, otab, opool, ost, scratch, slen)
        score_rows(scratch, iota, m, slen, lift, stance, tkeys, tval, skeys, sval, rkeys, rlist, rmeta, ok, eff, ost)
        improved = False
        for j in range(m):
            sel[j] = ok[j] and eff[j] > e_q
            improved = improved or sel[j]
        insert_rows(scratch, m, slen, sel, vis, pool, plen, meta, ids)
        if meta[1]:
            return best, best_eff, expanded
        for j in range(m):
            if ids[j] >= 0:
                counter += 1
                size = heap_push(heap, hid, size, -eff[j], counter, ids[j])
                if eff[j] > best_eff:
                    best, best_eff = ids[j], eff[j]
        if not improved:
            # Fig. 4 returns q here; keep a better configuration seen earlier if there is one
            if e_q >= best_eff:
                best, best_eff = q, e_q
            break
        if ost[S_FULL] or rmeta[1]:
            break
    return best, best_eff, expanded


@njit(cache=True)
def _put(pool, plen, meta, rows, s, which, length):
    """Copy ``rows[s, which, :length]`` into the pool: its id, or -1 (and the full flag)."""
    q = meta[0]
    if q >= pool.shape[0]:
        meta[1] = 1
        return -1
    for k in range(length):
        pool[q, k] = rows[s, which, k]
    plen[q] = length
    meta[0] += 1
    return q


@njit(cache=True)
def no_start_flag(W):
    """Whether the last _find_init found that q_init itself has no option (W's flag)."""
    return W[2][2] == 1


@njit(cache=True)
def _start(s, lift, stance, n, init, hint_len, hint_stance, hint_land, start0_row, start0_len, start0_eff,
           start0_visited, init_budget, W, T, R):
    """Where start s's local search begins (search_bfp.bfp / _local_search): the driver's
    fallback configuration (start 0), the previous plan one step on (starts > 0,
    search_bfp._shifted_hint) when it is legal, else FIND_INIT's rings.  (pool id or -1,
    efficiency, configurations visited)."""
    pool, plen, meta, vis, ring, nxt, scratch, slen, heap, hid, ok, eff, ids, sel, iota, one = W
    ost = T[2]
    hint_row = scratch.shape[0] - 1
    if s == 0 and start0_len > 0:
        q0 = meta[0]
        for k in range(start0_len):
            pool[q0, k] = start0_row[0, k]
        plen[q0] = start0_len
        meta[0] += 1
        return q0, start0_eff, start0_visited
    if s > 0 and hint_len[s] >= 2 and hint_land[s, 0] == stance and hint_stance[s] == lift:
        h = hint_len[s]
        for k in range(h - 1):
            scratch[hint_row, k] = hint_land[s, k + 1]
        filled = extend_rows(scratch, hint_row, h - 1, scratch, hint_row, 0, 0,
                             hint_land[s, h - 1] - hint_land[s, h - 2], stance, n, T[0], T[1], ost)
        if filled > 0:
            slen[hint_row] = filled
            one[0] = hint_row
            score_rows(scratch, one, 1, slen, lift, stance, T[3], T[4], T[5], T[6], R[0], R[1], R[2], ok, eff,
                       ost)
            if ok[0]:
                q0 = meta[0]
                if q0 >= pool.shape[0]:
                    meta[1] = 1
                    return -1, 0.0, 0
                for k in range(filled):
                    pool[q0, k] = scratch[hint_row, k]
                plen[q0] = filled
                meta[0] += 1
                return q0, eff[0], 1
    q0, eff0, visited, no_start = _find_init(lift, stance, n, init, init_budget, W, T, R)
    meta[2] = 1 if no_start else 0
    return q0, eff0, visited


@njit(cache=True)
def bfp_run(lift, stance, n, starts, hint_len, hint_stance, hint_land, start0_row, start0_len, start0_eff,
            start0_visited, init_budget, max_expansions, dfs_budget, pool_cap, req_cap, T, cache_state, cache_num,
            cache_row, cache_eff):
    """One run of search_bfp.bfp over the stores ``T`` = (otab, opool, ostate, step keys,
    step values, surrogate keys, surrogate values); search_jit.py's module doc.

    ``starts``: (S,) initial step lengths um (the paper's first); ``hint_*``: each start's
    previous plan (length -1: none); ``start0_*``: the paper start's configuration when the
    driver ran the fallback (length 0: run FIND_INIT).  Returns (status, best row, its length,
    efficiency, configurations FIND_INIT visited, expanded, (S, n) and (S,) new hints (length
    -1: unchanged), (k, 3) requested steps, popped by the paper start's FIND_INIT).
    NEED_FALLBACK: FIND_INIT's rings and its depth-first search (``dfs_budget`` expansions)
    found nothing; the driver asks the DP (search_exact) as the reference does.  ``cache_*``
    (S,), (S, 5), (S, 2, n), (S, 2): what each start found without a guess in an earlier
    round of the same call (state 1: its local optimum, 2: no start at all, 3: its start
    only), reused and filled here.
    """
    ost = T[2]
    n_starts = starts.shape[0]
    pool = np.zeros((pool_cap, n), dtype=np.int64)
    plen = np.zeros(pool_cap, dtype=np.int64)
    meta = np.zeros(3, dtype=np.int64)                   # pool used, full flag, q_init had no option
    vcap = 4
    while vcap < 2 * pool_cap:
        vcap *= 2
    n_opts = ost[S_K] + ost[S_M] + 1
    width = max(2 * n, n_opts) + 2
    cand = np.zeros((n, n_opts), dtype=np.int64)
    ccount = np.zeros(n, dtype=np.int64)
    cpos = np.zeros(n, dtype=np.int64)
    W = (pool, plen, meta, np.full(vcap, -1, dtype=np.int64), np.zeros(pool_cap, dtype=np.int64),
         np.zeros(pool_cap, dtype=np.int64), np.zeros((width, n), dtype=np.int64), np.zeros(width, dtype=np.int64),
         np.zeros((pool_cap, 2)), np.zeros(pool_cap, dtype=np.int64), np.zeros(pool_cap, dtype=np.bool_),
         np.zeros(pool_cap), np.zeros(pool_cap, dtype=np.int64), np.zeros(pool_cap, dtype=np.bool_),
         np.arange(width), np.zeros(1, dtype=np.int64))
    ok, eff, one = W[10], W[11], W[15]
    rcap = 4
    while rcap < 2 * req_cap:
        rcap *= 2
    rmeta = np.zeros(3, dtype=np.int64)                  # requests, full flag, guesses made
    R = (np.full((rcap, 3), EMPTY, dtype=np.int64), np.zeros((req_cap, 3), dtype=np.int64), rmeta)
    new_len = np.full(n_starts, -1, dtype=np.int64)
    new_land = np.zeros((n_starts, n), dtype=np.int64)
    best_row = np.zeros(n, dtype=np.int64)
    best, best_eff = -1, 0.0
    visited_init, expanded, popped0 = 0, 0, 0
    status = DONE
    for s in range(n_starts):
        if s > 0 and best < 0:
            break
        if cache_state[s] == 1 or cache_state[s] == 2:
            # this start's search needed no guess in an earlier round of this call: its
            # result cannot have changed (the steps it read were known; the store only grows)
            visited_init += cache_num[s, 0]
            if cache_state[s] == 2:
                continue
            expanded += cache_num[s, 1]
            q = _put(pool, plen, meta, cache_row, s, 0, cache_num[s, 2])
            if q < 0:
                break
            e_q = cache_eff[s, 0]
        else:
            guesses = rmeta[2]
            if cache_state[s] == 3:
                # its start (FIND_INIT, the depth-first search or the resumed plan) was found
                # without a guess in an earlier round: only the local search runs again
                q0 = _put(pool, plen, meta, cache_row, s, 1, cache_num[s, 3])
                if q0 < 0:
                    break
                eff0, visited = cache_eff[s, 1], cache_num[s, 4]
            else:
                q0, eff0, visited = _start(s, lift, stance, n, starts[s], hint_len, hint_stance, hint_land,
                                           start0_row, start0_len, start0_eff, start0_visited, init_budget, W, T, R)
                if s == 0:
                    popped0 = visited
                    if q0 < 0 and not no_start_flag(W) and not (meta[1] or ost[S_FULL] or rmeta[1]) \
                            and dfs_budget > 0 and start0_len == 0:
                        q0 = _depth_first(lift, stance, n, starts[0], dfs_budget, cand, ccount, cpos, W, T, R)
                        if q0 >= 0:
                            one[0] = q0
                            score_rows(pool, one, 1, plen, lift, stance, T[3], T[4], T[5], T[6], R[0], R[1],
                                       rmeta, ok, eff, ost)
                            eff0 = eff[0]
                    if q0 < 0 and not (meta[1] or ost[S_FULL] or rmeta[1]):
                        status = NO_START if no_start_flag(W) else NEED_FALLBACK
                        break
                if meta[1] or ost[S_FULL] or rmeta[1]:
                    break
                if q0 >= 0 and rmeta[2] == guesses:
                    cache_state[s] = 3
                    cache_num[s, 3], cache_num[s, 4] = plen[q0], visited
                    cache_row[s, 1, :plen[q0]] = pool[q0, :plen[q0]]
                    cache_eff[s, 1] = eff0
            visited_init += visited
            if q0 < 0:
                if rmeta[2] == guesses:
                    cache_state[s], cache_num[s, 0] = 2, visited
                continue
            q, e_q, more = _best_first(q0, eff0, lift, stance, n, starts[s], max_expansions, W, T, R)
            if meta[1] or ost[S_FULL] or rmeta[1]:
                break
            expanded += more
            if rmeta[2] == guesses:
                cache_state[s] = 1
                cache_num[s, 0], cache_num[s, 1], cache_num[s, 2] = visited, more, plen[q]
                cache_row[s, 0, :plen[q]] = pool[q, :plen[q]]
                cache_eff[s, 0] = e_q
        if s == 0:
            best, best_eff = q, e_q
        else:
            new_len[s] = plen[q]
            new_land[s, :plen[q]] = pool[q, :plen[q]]
            if e_q > best_eff:
                best, best_eff = q, e_q
    if meta[1] or ost[S_FULL] or rmeta[1]:
        status = FULL
    best_len = 0
    if best >= 0 and status == DONE:
        best_len = plen[best]
        best_row[:best_len] = pool[best, :best_len]
    return (status, best_row, best_len, best_eff, visited_init, expanded, new_land, new_len,
            R[1][:rmeta[0]].copy(), popped0)
