"""The paper's FIND_INIT + best-first search (§4.2, Fig. 3-4) compiled with numba.

``search_bfp`` is the reference: this kernel runs the same search, move for move (the same
neighbour order, the same snapping, the same heap order (-efficiency, push counter), the same
sums in the same order, so the same floats), over the array caches of search_store.  It never
calls the step model.  When a step it needs is not in the store, it records the step as a
*request*, goes on with a guess for it, and keeps collecting what the search would need next.
The guess: illegal when the landing lies off every supported stretch (StepTable's scan for
the candidates); else the same step shifted by one or two lattice spacings, if known; else
the surrogate, the last evaluated step with the same two lengths (on uniform ground the same
step translated); else legal, with the energy of the surrogate's nearest pair of lengths (a
lattice spacing or up to three off) scaled to the landing's length; else legal at 0.3 m.kg/J.
The driver (search_fast.py) evaluates all requests in one model
call and runs the kernel again; only a run that needed no guess is a result, so guesses
change how many model calls a planning call makes, never what it returns.

Configurations are rows of landing positions (int64 um) in a per-run pool, with their lengths
(shorter than n when a landing reaches the goal).  Status codes of a run:
``DONE``, ``NEED_FALLBACK`` (the paper's start found nothing in FIND_INIT's rings: the driver
runs search_bfp's depth-first / DP fallback), ``NO_START`` (q_init itself has no option),
``FULL`` (the options store, the config pool or the request list is full: grow and rerun).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from footfall.core.search_store import (EMPTY, S_COUNT, S_DATA, S_FULL, S_GOAL, S_K, S_M, S_R, S_USED, _run_of,
                                        bisect_left, options_into, slot1, slot2, slot3)

DONE, NEED_FALLBACK, NO_START, FULL = 0, 1, 2, 3
# a guess for a step no stored step resembles: legal, with every config's efficiency 0.3 m.kg/J
_GUESS_EFFICIENCY = 0.3
# before that: the energy of a stored step whose two lengths are one to three lattice spacings
# off, scaled to the length (nearest first; up to 3 rather than 2 or 6: least CPU per step, measured)
_NEAR = np.array([(i, j) for d in (1, 2, 3) for j in range(-d, d + 1) for i in range(-d, d + 1)
                  if abs(i) + abs(j) == d], dtype=np.int64)

# Why the helpers are few and take whole batches: numba reference-counts every array a
# compiled function touches (an atomic increment and decrement per array per call, ~10 ns);
# with small helpers per snap and per score that was most of the search's time (measured
# with perf: NRT_incref/NRT_decref 48 %).  So the neighbours of a configuration are made in
# one call, the scores of a batch in one call, and the inserts of a batch in one call.


@njit(cache=True)
def _new_options(b, i, otab, opool, ost):
    """Compute and store the options of stance b (free slot i of ``otab``): (offset, count),
    or (0, -1) with the full flag when the tables are full (the driver grows them)."""
    if 2 * (ost[S_COUNT] + 1) > otab.shape[0] or ost[S_USED] + ost[S_K] + ost[S_M] + 1 > opool.shape[0]:
        ost[S_FULL] = 1
        return 0, -1
    off = ost[S_USED]
    cnt = options_into(opool, off, b, ost)
    otab[i, 0], otab[i, 1], otab[i, 2] = b, off, cnt
    ost[S_COUNT] += 1
    ost[S_USED] += cnt
    return off, cnt


@njit(cache=True)
def extend_rows(out, r, filled, src, sr, t0, src_len, fill, stance, n, otab, opool, ost):
    """search_bfp._Space.extend: append steps to ``out[r, :filled]`` until n steps or the goal.

    Step lengths: those of ``src[sr, :src_len]`` from index ``t0`` on, then ``fill``; each
    landing snapped to the option nearest its target (ties: the shorter step).  Returns the
    new length, or -1 when a stance has no option (or the options tables are full).
    """
    goal = ost[S_GOAL]
    k = t0
    while filled < n and not (filled > 0 and out[r, filled - 1] >= goal):
        if k < src_len:
            length = src[sr, k] - (src[sr, k - 1] if k > 0 else stance)
        else:
            length = fill
        k += 1
        b = out[r, filled - 1] if filled > 0 else stance
        i = slot1(otab, b)
        if i >= 0:
            off, cnt = otab[i, 1], otab[i, 2]
        else:
            off, cnt = _new_options(b, -1 - i, otab, opool, ost)
        if cnt <= 0:
            return -1
        target = b + length
        j = bisect_left(opool, off, off + cnt, target)
        if j < off + cnt and opool[j] == target:
            c = target
        elif j == off:
            c = opool[j]
        elif j == off + cnt:
            c = opool[j - 1]
        elif opool[j] - target < target - opool[j - 1]:
            c = opool[j]
        else:
            c = opool[j - 1]
        out[r, filled] = c
        filled += 1
    return filled


@njit(cache=True)
def neighbours(src, sr, qlen, stance, n, init, otab, opool, ost, out, out_len):
    """search_bfp._Space.neighbours of ``src[sr, :qlen]`` into ``out`` rows (lengths in
    ``out_len``): the count.  Step i moves to the adjacent option (below, then above); the
    later step lengths are kept, each snapped from its new stance, then ``init``."""
    m = 0
    for i in range(qlen):
        b = stance if i == 0 else src[sr, i - 1]
        s = slot1(otab, b)
        if s >= 0:
            off, cnt = otab[s, 1], otab[s, 2]
        else:
            off, cnt = _new_options(b, -1 - s, otab, opool, ost)
        if cnt <= 0:
            continue
        j = bisect_left(opool, off, off + cnt, src[sr, i])
        for j2 in (j - 1, j + 1):
            if off <= j2 < off + cnt:
                for k in range(i):
                    out[m, k] = src[sr, k]
                out[m, i] = opool[j2]
                filled = extend_rows(out, m, i + 1, src, sr, i + 1, qlen, init, stance, n, otab, opool, ost)
                if filled > 0:
                    out_len[m] = filled
                    m += 1
    return m


@njit(cache=True)
def score_rows(rows, idx, m, lens, lift, stance, tkeys, tval, skeys, sval, rkeys, rlist, rmeta, ok, eff, ost):
    """search_bfp._Space.score of configurations ``rows[r, :lens[r]]``, r = idx[j] for j < m,
    into ``ok[j]`` / ``eff[j]``.

    Unknown steps are appended to the requests (``rkeys`` set, ``rlist`` rows, ``rmeta`` =
    (count, full flag, guesses)) and guessed (module doc); ``ost``: the options constants
    (search_store's layout: the lattice spacing and the supported runs)."""
    n_lev, n_cand, n_run = ost[S_K], ost[S_M], ost[S_R]
    spacing = ost[S_DATA + 1] - ost[S_DATA] if n_lev > 1 else 50_000
    runs0 = S_DATA + n_lev + 2 * n_cand
    for j in range(m):
        r = idx[j]
        energy = 0.0
        a, b = lift, stance
        legal = True
        for k in range(lens[r]):
            c = rows[r, k]
            i = slot3(tkeys, a, b, c)
            if i >= 0:
                legal, e = tval[i, 0] > 0.5, tval[i, 1]
            else:
                rmeta[2] += 1
                q = slot3(rkeys, a, b, c)
                if q < 0:
                    if rmeta[0] >= rlist.shape[0]:
                        rmeta[1] = 1          # request list full: the run stops, the driver evaluates
                    else:
                        q = -1 - q
                        rkeys[q, 0], rkeys[q, 1], rkeys[q, 2] = a, b, c
                        rlist[rmeta[0], 0], rlist[rmeta[0], 1], rlist[rmeta[0], 2] = a, b, c
                        rmeta[0] += 1
                # the guess: illegal if the landing is off every supported stretch (the scan
                # StepTable made for the candidates); else the same step shifted by a lattice
                # spacing or two (nearby ground); else the last step with the same two lengths;
                # else one with nearby lengths (a better climb direction than a flat 0.3 on a
                # walk's first calls and where the ground changes: fig10a 75 -> 65 steps
                # evaluated per committed step)
                g = -1
                if n_run > 0 and _run_of(c, ost, runs0, n_run) < 0:
                    legal, e = False, 0.0
                    break
                for shift in (spacing, -spacing, 2 * spacing, -2 * spacing):
                    g = slot3(tkeys, a + shift, b + shift, c + shift)
                    if g >= 0:
                        break
                if g >= 0:
                    legal, e = tval[g, 0] > 0.5, tval[g, 1]
                else:
                    g = slot2(skeys, b - a, c - b)
                    if g >= 0:
                        legal, e = sval[g, 0] > 0.5, sval[g, 1]
                    else:
                        legal, e = True, (c - b) / 1e6 / _GUESS_EFFICIENCY
                        for o in range(_NEAR.shape[0]):
                            l0, l1 = b - a + _NEAR[o, 0] * spacing, c - b + _NEAR[o, 1] * spacing
                            if l1 > 0:
                                g = slot2(skeys, l0, l1)
                                if g >= 0:
                                    legal, e = True, sval[g, 1] * (c - b) / l1
                                    break
            if not legal:
                break
            energy += e
            a, b = b, c
        ok[j] = legal
        eff[j] = (rows[r, lens[r] - 1] - stance) / 1e6 / energy if legal else 0.0
    return m


@njit(cache=True)
def insert_rows(rows, m, lens, sel, vis, pool, plen, meta, ids):
    """Configurations ``rows[j, :lens[j]]`` (j < m with ``sel[j]``) into the visited set and
    the pool, in order: ``ids[j]`` = the new pool id, -1 when already visited (or not
    selected).  ``vis``: pool ids by hash slot (-1 free); ``meta`` = (pool used, full flag)."""
    mask = vis.shape[0] - 1
    for j in range(m):
        ids[j] = -1
        if not sel[j]:
            continue
        rlen = lens[j]
        h = np.uint64(rlen) * np.uint64(0x9E3779B97F4A7C15)
        for k in range(rlen):
            h = (h ^ np.uint64(rows[j, k])) * np.uint64(0xFF51AFD7ED558CCD)
            h ^= h >> np.uint64(29)
        i = np.int64(h & np.uint64(mask))
        found = False
        while vis[i] >= 0:
            p = vis[i]
            if plen[p] == rlen:
                same = True
                for k in range(rlen):
                    if pool[p, k] != rows[j, k]:
                        same = False
                        break
                if same:
                    found = True
                    break
            i = (i + 1) & mask
        if found:
            continue
        p = meta[0]
        if p >= pool.shape[0]:
            meta[1] = 1
            return
        for k in range(rlen):
            pool[p, k] = rows[j, k]
        plen[p] = rlen
        meta[0] += 1
        vis[i] = p
        ids[j] = p


@njit(cache=True)
def heap_push(heap, hid, size, key, cnt, pid):
    """Push (key, counter) -> pool id onto the binary min-heap ``heap`` ((cap, 2): key,
    counter) / ``hid``: heapq's order, so ties of key pop in push order."""
    i = size
    while i > 0:
        parent = (i - 1) >> 1
        if heap[parent, 0] < key or (heap[parent, 0] == key and heap[parent, 1] < cnt):
            break
        heap[i, 0], heap[i, 1], hid[i] = heap[parent, 0], heap[parent, 1], hid[parent]
        i = parent
    heap[i, 0], heap[i, 1], hid[i] = key, cnt, pid
    return size + 1


@njit(cache=True)
def heap_pop(heap, hid, size):
    """Remove the least (key, counter) entry: (key, pool id, new size)."""
    key, pid = heap[0, 0], hid[0]
    size -= 1
    lk, lc, li = heap[size, 0], heap[size, 1], hid[size]
    i = 0
    while True:
        c = 2 * i + 1
        if c >= size:
            break
        if c + 1 < size and (heap[c + 1, 0] < heap[c, 0] or (heap[c + 1, 0] == heap[c, 0]
                                                             and heap[c + 1, 1] < heap[c, 1])):
            c += 1
        if lk < heap[c, 0] or (lk == heap[c, 0] and lc < heap[c, 1]):
            break
        heap[i, 0], heap[i, 1], hid[i] = heap[c, 0], heap[c, 1], hid[c]
        i = c
    heap[i, 0], heap[i, 1], hid[i] = lk, lc, li
    return key, pid, size
