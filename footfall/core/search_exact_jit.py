"""The exact optimiser's dynamic programme over a layered graph, compiled with numba.

``search_exact.best_path`` runs one pass per Dinkelbach iteration over the horizon's layers
(paper §4.2's configurations as paths; docs/planning.md "Exact").  In numpy each layer costs a
dozen array calls (segment maxima, first-of-group picks), which on a receding-horizon call is
more than the arithmetic.  This is the same pass over the layers concatenated: the same values,
and the same tie-breaking (the first row, in layer order, of a best value wins), so the same
path as the numpy version.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["best_path_flat", "dinkelbach_loop", "optimistic_energy", "options_rows", "state_rows", "useful_flat"]


@njit(cache=True)
def best_path_flat(src, w, final, dest, row_off, state_off, value, back):
    """Max-sum path over layers given as flat rows.

    Layer i holds rows ``row_off[i]:row_off[i + 1]``; row r leaves state ``src[r]`` of its layer
    (states of layer i are ``state_off[i]:state_off[i + 1]`` in ``value``) with weight ``w[r]``;
    ``final[r]``: a configuration may end with it; ``dest[r]``: the state it leads to in layer
    i + 1 (-1: none).  ``value``, ``back`` (states,): scratch, the best value into each state and
    the row achieving it.  Returns (best value, its row, its layer), row -1 when nothing is
    final.
    """
    n_layers = row_off.shape[0] - 1
    value[0] = 0.0
    best_v = -np.inf
    best_r = -1
    best_layer = -1
    for i in range(n_layers):
        s_in = state_off[i]
        propagate = i + 1 < n_layers
        if propagate:
            s_out = state_off[i + 1]
            for k in range(s_out, state_off[i + 2]):
                value[k] = -np.inf
                back[k] = -1
        for r in range(row_off[i], row_off[i + 1]):
            ev = value[s_in + src[r]] + w[r]
            if final[r] and ev > best_v:
                best_v, best_r, best_layer = ev, r, i
            if propagate and dest[r] >= 0:
                k = s_out + dest[r]
                if ev > value[k]:
                    value[k] = ev
                    back[k] = r
    return best_v, best_r, best_layer


@njit(cache=True)
def useful_flat(src, w, final, dest, row_off, state_off, pre, suf, out):
    """Rows on some final path of value >= 0 (-1e-12): the lazy search's useful steps.

    The layout of ``best_path_flat``; ``pre``, ``suf`` (states,): scratch for the best value into
    and out of each state.  ``out`` (rows,) bool, filled in place."""
    n_layers = row_off.shape[0] - 1
    pre[0] = 0.0
    for i in range(n_layers - 1):
        s_in, s_out = state_off[i], state_off[i + 1]
        for k in range(s_out, state_off[i + 2]):
            pre[k] = -np.inf
        for r in range(row_off[i], row_off[i + 1]):
            if dest[r] >= 0:
                ev = pre[s_in + src[r]] + w[r]
                if ev > pre[s_out + dest[r]]:
                    pre[s_out + dest[r]] = ev
    for i in range(n_layers - 1, -1, -1):
        s_in = state_off[i]
        for k in range(s_in, state_off[i + 1]):
            suf[k] = -np.inf
        for r in range(row_off[i], row_off[i + 1]):
            if final[r]:
                tail = w[r]
            elif dest[r] >= 0 and i + 1 < n_layers:
                tail = w[r] + suf[state_off[i + 1] + dest[r]]
            else:
                tail = -np.inf
            if tail > suf[s_in + src[r]]:
                suf[s_in + src[r]] = tail
            out[r] = pre[s_in + src[r]] + tail >= -1e-12


@njit(cache=True)
def options_rows(b_um, levels_um, lattice_run, cand_um, cand_run, lo, hi, goal_um, max_um, limit_um,
                 out, cnt):
    """``StepTable.options`` of many stances at once (the same sorted landings, um).

    ``b_um`` (m,) stances; ``lattice_run`` (m, L) the supported run of each lattice landing
    (-1: none); ``lo``/``hi`` (m,) each stance's slice of the candidates ``cand_um`` (C,) (with
    their runs ``cand_run``): a candidate is an option unless a lattice landing already lies on
    its run.  The goal is one when within ``max_um``; nothing beyond ``limit_um``.  ``out``
    (sum of the capacities,) receives each stance's options at offset ``sum(L + hi - lo + 1)``
    of the ones before; ``cnt`` (m,) their number."""
    n_lev = levels_um.shape[0]
    base = 0
    for j in range(b_um.shape[0]):
        b = b_um[j]
        cap = n_lev + hi[j] - lo[j] + 1
        tmp = np.empty(cap, dtype=np.int64)
        k = 0
        for q in range(n_lev):
            tmp[k] = b + levels_um[q]
            k += 1
        for c in range(lo[j], hi[j]):
            r = cand_run[c]
            keep = True
            if r >= 0:
                for q in range(n_lev):
                    if lattice_run[j, q] == r:
                        keep = False
                        break
            if keep:
                tmp[k] = cand_um[c]
                k += 1
        if 0 < goal_um - b <= max_um:
            tmp[k] = goal_um
            k += 1
        srt = np.sort(tmp[:k])
        n = 0
        for q in range(k):
            v = srt[q]
            if v > limit_um:
                break
            if n == 0 or out[base + n - 1] != v:
                out[base + n] = v
                n += 1
        cnt[j] = n
        base += cap


@njit(cache=True)
def dinkelbach_loop(src, gain, energy, final, dest, row_off, state_off, value, back, lam0, max_iterations,
                    rows_out):
    """``search_exact.dinkelbach_flat``'s iterations in one compiled call: the same weights
    (gain - lambda E, -inf where E is not finite), the same ``best_path_flat`` pass, the same
    sums in layer order and the same stopping test, so the same answer bit for bit; in Python
    each iteration cost ~40 us of array calls around a ~10 us pass.

    ``rows_out`` (layers,): receives the best path's flat rows.  Returns (ratio, path length,
    iterations): path length -1 when nothing is final."""
    n = w_len = src.shape[0]
    w = np.empty(w_len)
    path = np.empty(rows_out.shape[0], dtype=np.int64)
    lam = lam0
    best_ratio = 0.0
    best_len = -1
    for iteration in range(1, max_iterations + 1):
        for r in range(n):
            e = energy[r]
            if np.isfinite(e):
                w[r] = gain[r] - lam * e
            else:
                w[r] = -np.inf
        v, r, layer = best_path_flat(src, w, final, dest, row_off, state_off, value, back)
        if r < 0:
            return 0.0, -1, iteration
        path[layer] = r
        for k in range(layer, 0, -1):
            r = back[state_off[k] + src[r]]
            path[k - 1] = r
        g = 0.0
        t = 0.0
        for k in range(layer + 1):
            g += gain[path[k]]
        for k in range(layer + 1):
            t += energy[path[k]]
        ratio = g / t
        if best_len >= 0 and (v <= 1e-12 * max(1.0, g) or ratio <= best_ratio):
            return best_ratio, best_len, iteration
        best_ratio = ratio
        best_len = layer + 1
        for k in range(layer + 1):
            rows_out[k] = path[k]
        lam = ratio
    return best_ratio, best_len, max_iterations


@njit(cache=True)
def state_rows(off, cnt):
    """``(src, rows)`` of states with row slices ``off[i]:off[i] + cnt[i]`` (k,) each: every
    row of every state in state order, and its state's index (search_exact_store.rows_of)."""
    n = 0
    for i in range(off.shape[0]):
        n += cnt[i]
    src = np.empty(n, dtype=np.int64)
    rows = np.empty(n, dtype=np.int64)
    j = 0
    for i in range(off.shape[0]):
        for q in range(cnt[i]):
            src[j] = i
            rows[j] = off[i] + q
            j += 1
    return src, rows


@njit(cache=True)
def optimistic_energy(known, legal, energy, bound, rows):
    """Per row of ``rows`` (n,): the energy if evaluated and legal, +inf if evaluated and
    illegal, else the bound (search_lazy's optimistic energy)."""
    out = np.empty(rows.shape[0])
    for j in range(rows.shape[0]):
        r = rows[j]
        if known[r]:
            out[j] = energy[r] if legal[r] else np.inf
        else:
            out[j] = bound[r]
    return out


def _load() -> None:
    """Compile, or load from numba's cache, at import: a planning call never pays for it."""
    one = np.zeros(1, dtype=np.int64)
    best_path_flat(one, np.zeros(1), np.ones(1, dtype=np.bool_), np.full(1, -1, dtype=np.int64),
                   np.array([0, 1], dtype=np.int64), np.array([0, 1, 1], dtype=np.int64), np.zeros(1), one.copy())
    useful_flat(one, np.zeros(1), np.ones(1, dtype=np.bool_), np.full(1, -1, dtype=np.int64),
                np.array([0, 1], dtype=np.int64), np.array([0, 1, 1], dtype=np.int64), np.zeros(1), np.zeros(1),
                np.zeros(1, dtype=np.bool_))
    state_rows(one, one)
    optimistic_energy(np.ones(1, dtype=np.bool_), np.ones(1, dtype=np.bool_), np.zeros(1), np.zeros(1), one)
    rows = np.zeros(1, dtype=np.int64)
    dinkelbach_loop(one, np.ones(1), np.ones(1), np.ones(1, dtype=np.bool_), np.full(1, -1, dtype=np.int64),
                    np.array([0, 1], dtype=np.int64), np.array([0, 1, 1], dtype=np.int64), np.zeros(1),
                    one.copy(), 0.0, 64, rows)
    options_rows(one, one, np.full((1, 1), -1, dtype=np.int64), one, one, one, one, 0, 0, 0,
                 np.zeros(3, dtype=np.int64), one.copy())


_load()
