"""Array-based caches of the footstep search, for the compiled bfp (search_jit.py).

Three open-addressing hash tables over int64 keys, kept in numpy arrays so that numba code
reads them by indexing (no Python objects on the search's hot path):

- the triple store: every step (lift-off, stance, landing) the step model has evaluated for
  this walk, with its legality, energy (J/kg) and reason code;
- the surrogate: per pair of step lengths (stance - lift-off, landing - stance) the last
  evaluated step with those lengths.  The compiled search only uses it to *guess* unknown
  steps while it collects the steps it needs (a guess never reaches a result, see
  search_jit.py); on uniform ground the step model is translation-invariant and the guess
  is nearly exact, which is what lets one model call serve a whole planning call;
- the landing options of each stance (search_space.StepTable.options, recomputed in numba by
  the same integer operations, ``options_into``), in one pool array.

Positions are integer micrometres.  ``EMPTY`` (int64 min) marks a free slot; no position is
ever that value.
"""

from __future__ import annotations

import numpy as np
from numba import njit

EMPTY = np.iinfo(np.int64).min
_M1 = np.uint64(0x9E3779B97F4A7C15)
_M2 = np.uint64(0xC2B2AE3D27D4EB4F)
_M3 = np.uint64(0x165667B19E3779F9)
_M4 = np.uint64(0xFF51AFD7ED558CCD)


@njit(cache=True)
def _mix(h):
    h ^= h >> np.uint64(31)
    h *= _M4
    h ^= h >> np.uint64(29)
    return h


@njit(cache=True)
def slot3(keys, a, b, c):
    """Slot of triple (a, b, c) in ``keys`` ((cap, 3) int64, cap a power of two): ``i`` when
    found, ``-1 - i`` for the free slot where it would go."""
    mask = keys.shape[0] - 1
    h = _mix(np.uint64(a) * _M1 ^ np.uint64(b) * _M2 ^ np.uint64(c) * _M3)
    i = np.int64(h & np.uint64(mask))
    while True:
        k0 = keys[i, 0]
        if k0 == EMPTY:
            return -1 - i
        if k0 == a and keys[i, 1] == b and keys[i, 2] == c:
            return i
        i = (i + 1) & mask


@njit(cache=True)
def slot2(keys, a, b):
    """``slot3`` for pairs ((cap, 2) int64)."""
    mask = keys.shape[0] - 1
    h = _mix(np.uint64(a) * _M1 ^ np.uint64(b) * _M2)
    i = np.int64(h & np.uint64(mask))
    while True:
        k0 = keys[i, 0]
        if k0 == EMPTY:
            return -1 - i
        if k0 == a and keys[i, 1] == b:
            return i
        i = (i + 1) & mask


@njit(cache=True)
def slot1(keys, a):
    """``slot3`` for single keys in column 0 of ``keys`` ((cap, w) int64)."""
    mask = keys.shape[0] - 1
    i = np.int64(_mix(np.uint64(a) * _M1) & np.uint64(mask))
    while True:
        k0 = keys[i, 0]
        if k0 == EMPTY:
            return -1 - i
        if k0 == a:
            return i
        i = (i + 1) & mask


@njit(cache=True)
def _insert_steps(keys, val, reason, skeys, sval, a, b, c, lg, en, rs):
    """Put evaluated steps into the triple store and the surrogate: (new steps, new pairs)."""
    added = 0
    pairs = 0
    for j in range(a.shape[0]):
        i = slot3(keys, a[j], b[j], c[j])
        if i < 0:
            i = -1 - i
            keys[i, 0], keys[i, 1], keys[i, 2] = a[j], b[j], c[j]
            added += 1
        val[i, 0], val[i, 1], reason[i] = 1.0 if lg[j] else 0.0, en[j], rs[j]
        k = slot2(skeys, b[j] - a[j], c[j] - b[j])
        if k < 0:
            k = -1 - k
            skeys[k, 0], skeys[k, 1] = b[j] - a[j], c[j] - b[j]
            pairs += 1
        sval[k, 0], sval[k, 1] = 1.0 if lg[j] else 0.0, en[j]
    return added, pairs


@njit(cache=True)
def _query_steps(keys, val, reason, a, b, c):
    """(found, legal, energy, reason) of each step, each (k,)."""
    k = a.shape[0]
    found = np.zeros(k, dtype=np.bool_)
    lg = np.zeros(k, dtype=np.bool_)
    en = np.full(k, np.nan)
    rs = np.zeros(k, dtype=np.int64)
    for j in range(k):
        i = slot3(keys, a[j], b[j], c[j])
        if i >= 0:
            found[j], lg[j], en[j], rs[j] = True, val[i, 0] > 0.5, val[i, 1], reason[i]
    return found, lg, en, rs


@njit(cache=True)
def bisect_left(a, lo, hi, x):
    """The first index i in [lo, hi) with a[i] >= x (a sorted there), hi when there is none."""
    while lo < hi:
        mid = (lo + hi) >> 1
        if a[mid] < x:
            lo = mid + 1
        else:
            hi = mid
    return lo


# ostate layout (int64): stances stored, pool used, full flag, goal, goal window, candidate
# min step, max step, K, M, R, then levels (K), candidates (M), their runs (M), run starts
# (R), run ends (R), scratch (K)
S_COUNT, S_USED, S_FULL, S_GOAL, S_WINDOW, S_CMIN, S_MAX, S_K, S_M, S_R, S_DATA = range(11)


@njit(cache=True)
def _run_of(s, ost, lo0, r):
    """search_space.StepTable._run_of for one position (run starts at ost[lo0:lo0 + r])."""
    i = bisect_left(ost, lo0, lo0 + r, s + 1) - lo0 - 1        # searchsorted(..., side="right") - 1
    if i >= 0 and s <= ost[lo0 + r + i]:
        return i
    return -1


@njit(cache=True)
def options_into(out, off, b, ost):
    """StepTable.options(b) written into ``out[off:]`` (room for K + M + 1); returns the count.

    ``ost``: the constants (layout above).  Same integer operations as the numpy version:
    lattice, the candidates on supported runs no lattice landing hits, the goal within one
    maximal step; sorted, unique, none past goal + window.  Nothing is allocated.
    """
    goal, limit, cmin, max_um = ost[S_GOAL], ost[S_GOAL] + ost[S_WINDOW], ost[S_CMIN], ost[S_MAX]
    n_lev, n_cand, n_run = ost[S_K], ost[S_M], ost[S_R]
    lev0 = S_DATA
    cand0 = lev0 + n_lev
    crun0 = cand0 + n_cand
    lo0 = crun0 + n_cand
    hits0 = lo0 + 2 * n_run
    count = 0
    for i in range(n_lev):
        count = _insert_sorted(out, off, count, b + ost[lev0 + i], limit)
    if n_cand > 0:
        lo = bisect_left(ost, cand0, cand0 + n_cand, b + cmin)
        hi = bisect_left(ost, cand0, cand0 + n_cand, b + max_um + 1)          # side="right"
        if hi > lo:
            for i in range(n_lev):
                ost[hits0 + i] = _run_of(b + ost[lev0 + i], ost, lo0, n_run)
            for j in range(lo, hi):
                r = ost[crun0 + j - cand0]
                missed = True
                if r >= 0:
                    for i in range(n_lev):
                        if ost[hits0 + i] == r:
                            missed = False
                            break
                if missed:
                    count = _insert_sorted(out, off, count, ost[j], limit)
    d = goal - b
    if d > 0 and d <= max_um:
        count = _insert_sorted(out, off, count, goal, limit)
    return count


@njit(cache=True)
def _insert_sorted(out, off, count, v, limit):
    """Insert v into the sorted, unique ``out[off:off + count]`` unless present or above limit."""
    if v > limit:
        return count
    j = bisect_left(out, off, off + count, v)
    if j < off + count and out[j] == v:
        return count
    for k in range(off + count, j, -1):
        out[k] = out[k - 1]
    out[j] = v
    return count + 1


@njit(cache=True)
def _rehash(keys, val, cap, width):
    """``keys`` ((c, w) int64, column 0 EMPTY = free) and their rows of ``val`` ((c, v)) in new
    tables of ``cap`` slots; ``width``: how many key columns identify a row (1, 2 or 3)."""
    nk = np.full((cap, keys.shape[1]), EMPTY, dtype=np.int64)
    nv = np.zeros((cap, val.shape[1]), dtype=val.dtype)
    for i in range(keys.shape[0]):
        if keys[i, 0] != EMPTY:
            if width == 3:
                j = -1 - slot3(nk, keys[i, 0], keys[i, 1], keys[i, 2])
            elif width == 2:
                j = -1 - slot2(nk, keys[i, 0], keys[i, 1])
            else:
                j = -1 - slot1(nk, keys[i, 0])
            nk[j] = keys[i]
            nv[j] = val[i]
    return nk, nv


def _capacity(needed: int, cap: int) -> int:
    """A power of two at least twice ``needed`` (load factor <= 1/2), never below ``cap``."""
    while cap < 2 * needed:
        cap *= 2
    return cap


class StepStore:
    """The triple store, the surrogate and the options of one StepTable (arrays, see module doc).

    ``keys`` (cap, 3) int64 steps, ``val`` (cap, 2) float64 (legal 1/0, energy J/kg),
    ``reason`` (cap,) int64; ``skeys`` (cap, 2) length pairs, ``sval`` (cap, 2); ``otab``
    (cap, 3) int64 (stance, offset, count) into ``opool``; ``ostate``: counters and constants
    (layout above).  ``steps``: distinct steps stored.  Tables grow by doubling.
    """

    def __init__(self, *, levels_um: np.ndarray, candidates_um: np.ndarray, candidate_run: np.ndarray,
                 runs_um: np.ndarray, goal_um: int, window_um: int, candidate_min_um: int, max_um: int) -> None:
        self.keys = np.full((1024, 3), EMPTY, dtype=np.int64)
        self.val = np.zeros((1024, 2))
        self.reason = np.zeros((1024, 1), dtype=np.int64)
        self.steps = 0
        self.skeys = np.full((256, 2), EMPTY, dtype=np.int64)
        self.sval = np.zeros((256, 2))
        self.pairs = 0
        self.otab = np.full((256, 3), EMPTY, dtype=np.int64)
        levels = np.asarray(levels_um, dtype=np.int64)
        cands = np.asarray(candidates_um, dtype=np.int64)
        runs = np.asarray(runs_um, dtype=np.int64).reshape(-1, 2)
        head = [0, 0, 0, goal_um, window_um, candidate_min_um, max_um, len(levels), len(cands), len(runs)]
        self.ostate = np.concatenate([np.array(head, dtype=np.int64), levels, cands,
                                      np.asarray(candidate_run, dtype=np.int64), runs[:, 0], runs[:, 1],
                                      np.zeros(len(levels), dtype=np.int64)]).astype(np.int64)
        self.options_width = len(levels) + len(cands) + 1
        self.opool = np.zeros(64 * self.options_width, dtype=np.int64)

    def insert(self, a_um: np.ndarray, b_um: np.ndarray, c_um: np.ndarray, legal: np.ndarray,
               energy: np.ndarray, reason: np.ndarray) -> None:
        """Store evaluated steps ((k,) each; positions int64 um, energy J/kg)."""
        k = len(c_um)
        if k == 0:
            return
        cap = _capacity(self.steps + k, self.keys.shape[0])
        if cap != self.keys.shape[0]:
            both = np.concatenate([self.val, self.reason.astype(np.float64)], axis=1)
            self.keys, both = _rehash(self.keys, both, cap, 3)
            self.val, self.reason = np.ascontiguousarray(both[:, :2]), both[:, 2:].astype(np.int64)
        cap = _capacity(self.pairs + k, self.skeys.shape[0])
        if cap != self.skeys.shape[0]:
            self.skeys, self.sval = _rehash(self.skeys, self.sval, cap, 2)
        added, pairs = _insert_steps(self.keys, self.val, self.reason[:, 0], self.skeys, self.sval,
                                     np.ascontiguousarray(a_um, dtype=np.int64),
                                     np.ascontiguousarray(b_um, dtype=np.int64),
                                     np.ascontiguousarray(c_um, dtype=np.int64),
                                     np.ascontiguousarray(legal, dtype=np.bool_),
                                     np.ascontiguousarray(energy, dtype=np.float64),
                                     np.ascontiguousarray(reason, dtype=np.int64))
        self.steps += added
        self.pairs += pairs

    def query(self, a_um: np.ndarray, b_um: np.ndarray, c_um: np.ndarray):
        """(found, legal, energy, reason) of each step ((k,) each)."""
        return _query_steps(self.keys, self.val, self.reason[:, 0],
                            np.ascontiguousarray(a_um, dtype=np.int64), np.ascontiguousarray(b_um, dtype=np.int64),
                            np.ascontiguousarray(c_um, dtype=np.int64))

    def grow_options(self) -> None:
        """Double the options tables (the compiled search asks when they are full)."""
        count, used = int(self.ostate[S_COUNT]), int(self.ostate[S_USED])
        cap = _capacity(count + 64, self.otab.shape[0])
        if cap != self.otab.shape[0]:
            self.otab, _ = _rehash(self.otab, np.zeros((self.otab.shape[0], 1)), cap, 1)
        if used + 64 * self.options_width > len(self.opool):
            pool = np.zeros(max(2 * len(self.opool), used + 64 * self.options_width), dtype=np.int64)
            pool[:len(self.opool)] = self.opool
            self.opool = pool
        self.ostate[S_FULL] = 0
