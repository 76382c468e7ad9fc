"""FIND_INIT, the best-first local search and bfp's starts, compiled (search_jit.py's pieces).

Each function mirrors its reference in search_bfp.py; see search_jit.py for how unknown steps
are requested and guessed, and search_fast.py for the driver.  ``W`` is the per-run work
space, ``T`` the stores (options and steps), ``R`` the requests; tuples are unpacked once per
function, outside the loops (search_jit.py: reference counting).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from footfall.core.search_jit import (DONE, FULL, NEED_FALLBACK, NO_START, extend_rows, heap_pop, heap_push,
                                      insert_rows, neighbours, score_rows)
from footfall.core.search_store import EMPTY, S_FULL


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
        score_rows(pool, ring, ring_len, plen, lift, stance, tkeys, tval, skeys, sval, rkeys, rlist, rmeta, ok, eff)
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
        score_rows(scratch, iota, m, slen, lift, stance, tkeys, tval, skeys, sval, rkeys, rlist, rmeta, ok, eff)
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
def bfp_run(lift, stance, n, starts, hint_len, hint_stance, hint_land, start0_row, start0_len, start0_eff,
            start0_visited, init_budget, max_expansions, pool_cap, req_cap, T):
    """One run of search_bfp.bfp over the stores ``T`` = (otab, opool, ostate, step keys,
    step values, surrogate keys, surrogate values); search_jit.py's module doc.

    ``starts``: (S,) initial step lengths um (the paper's first); ``hint_*``: each start's
    previous plan (length -1: none); ``start0_*``: the paper start's configuration when the
    driver ran the fallback (length 0: run FIND_INIT).  Returns (status, best row, its length,
    efficiency, configurations FIND_INIT visited, expanded, (S, n) and (S,) new hints (length
    -1: unchanged), (k, 3) requested steps, popped by the paper start's FIND_INIT).
    """
    ost = T[2]
    n_starts = starts.shape[0]
    pool = np.zeros((pool_cap, n), dtype=np.int64)
    plen = np.zeros(pool_cap, dtype=np.int64)
    meta = np.zeros(2, dtype=np.int64)                   # pool used, full flag
    vcap = 4
    while vcap < 2 * pool_cap:
        vcap *= 2
    width = 2 * n + 2
    W = (pool, plen, meta, np.full(vcap, -1, dtype=np.int64), np.zeros(pool_cap, dtype=np.int64),
         np.zeros(pool_cap, dtype=np.int64), np.zeros((width, n), dtype=np.int64), np.zeros(width, dtype=np.int64),
         np.zeros((pool_cap, 2)), np.zeros(pool_cap, dtype=np.int64), np.zeros(pool_cap, dtype=np.bool_),
         np.zeros(pool_cap), np.zeros(pool_cap, dtype=np.int64), np.zeros(pool_cap, dtype=np.bool_),
         np.arange(width), np.zeros(1, dtype=np.int64))
    scratch, slen, ok, eff, one = W[6], W[7], W[10], W[11], W[15]
    rcap = 4
    while rcap < 2 * req_cap:
        rcap *= 2
    rmeta = np.zeros(2, dtype=np.int64)                  # requests, full flag
    R = (np.full((rcap, 3), EMPTY, dtype=np.int64), np.zeros((req_cap, 3), dtype=np.int64), rmeta)
    new_len = np.full(n_starts, -1, dtype=np.int64)
    new_land = np.zeros((n_starts, n), dtype=np.int64)
    best_row = np.zeros(n, dtype=np.int64)
    best, best_eff = -1, 0.0
    visited_init, expanded, popped0 = 0, 0, 0
    status = DONE
    hint_row = 2 * n + 1
    for s in range(n_starts):
        if s > 0 and best < 0:
            break
        init = starts[s]
        q0, eff0, visited = -1, 0.0, 0
        if s == 0 and start0_len > 0:
            for k in range(start0_len):
                pool[meta[0], k] = start0_row[0, k]
            plen[meta[0]] = start0_len
            q0 = meta[0]
            meta[0] += 1
            eff0, visited = start0_eff, start0_visited
        else:
            if s > 0 and hint_len[s] >= 2 and hint_land[s, 0] == stance and hint_stance[s] == lift:
                # search_bfp._shifted_hint: the previous plan one step on, its last length repeated
                h = hint_len[s]
                for k in range(h - 1):
                    scratch[hint_row, k] = hint_land[s, k + 1]
                filled = extend_rows(scratch, hint_row, h - 1, scratch, hint_row, 0, 0,
                                     hint_land[s, h - 1] - hint_land[s, h - 2], stance, n, T[0], T[1], ost)
                if filled > 0:
                    slen[hint_row] = filled
                    one[0] = hint_row
                    score_rows(scratch, one, 1, slen, lift, stance, T[3], T[4], T[5], T[6], R[0], R[1], rmeta,
                               ok, eff)
                    if ok[0] and meta[0] < pool_cap:
                        q0 = meta[0]
                        for k in range(filled):
                            pool[q0, k] = scratch[hint_row, k]
                        plen[q0] = filled
                        meta[0] += 1
                        eff0, visited = eff[0], 1
                    elif ok[0]:
                        meta[1] = 1
            if q0 < 0:
                q0, eff0, visited, no_start = _find_init(lift, stance, n, init, init_budget, W, T, R)
                if s == 0:
                    popped0 = visited
                    if q0 < 0 and not (meta[1] or ost[S_FULL] or rmeta[1]):
                        status = NO_START if no_start else NEED_FALLBACK
                        break
        if meta[1] or ost[S_FULL] or rmeta[1]:
            break
        visited_init += visited
        if q0 < 0:
            continue
        q, e_q, more = _best_first(q0, eff0, lift, stance, n, init, max_expansions, W, T, R)
        if meta[1] or ost[S_FULL] or rmeta[1]:
            break
        expanded += more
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
