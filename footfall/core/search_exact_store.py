"""The exact optimisers' cache of expanded states: every option of every state, in flat arrays.

``search_exact.build_graph`` and ``search_lazy`` expand each state (lift-off a, stance b) into
all of its landing options (``StepTable.options(b)``).  Keeping those per state in Python
objects (``search_space.Entry``) costs microseconds per state, and a receding-horizon call of
the exact search touches about a thousand states, most of them expanded by earlier calls of the
walk.  Here the options of every expanded state are rows of flat arrays, each state a contiguous
slice, found through a sorted array of state keys: one ``searchsorted`` per depth finds every
known state, and one gather builds the depth's rows.

A row is evaluated on demand (``evaluate``: the rows asked for, one step-model call through
``StepTable._evaluate``, which keeps the table's counters), so the results are exactly the step
model's, as in the per-entry path that ``search_exact.enumerate_best`` still uses (the tests
compare the two).  The lazy search also keeps a lower bound of each row's energy (``bound``).
"""

from __future__ import annotations

import weakref

import numpy as np

from footfall.core.search_exact_jit import options_rows, state_rows
from footfall.core.search_space import StepTable, pair_keys

_STORES: "weakref.WeakKeyDictionary[StepTable, StateStore]" = weakref.WeakKeyDictionary()


def store_of(table: StepTable) -> "StateStore":
    """The table's store (made on first use; it lives as long as the table)."""
    store = _STORES.get(table)
    if store is None:
        store = _STORES[table] = StateStore()
    return store


class StateStore:
    """Expanded states and their options (rows), for one table.

    ``keys`` (k,) sorted ``pair_keys(a, b)`` of the expanded states and ``ids`` their state
    numbers; per state number, ``off`` and ``cnt`` its slice of the rows.  Rows: ``land`` (int64
    um), ``a``/``b`` (the state's lift-off and stance, um), ``known`` (evaluated), ``legal``,
    ``energy`` (J/kg, NaN until known), ``reason`` (the model's code), ``bound`` (a lower bound
    of the energy, +inf = certainly illegal, NaN until computed).  ``last_lambda``: the optimal
    efficiency of the latest exact call on this table (the lazy search's first guess).
    """

    __slots__ = ("keys", "ids", "off", "cnt", "land", "a", "b", "known", "legal", "energy", "reason",
                 "bound", "states", "rows", "last_lambda")

    def __init__(self) -> None:
        self.keys = np.zeros(0, dtype=np.int64)
        self.ids = np.zeros(0, dtype=np.int64)
        self.off = np.zeros(64, dtype=np.int64)
        self.cnt = np.zeros(64, dtype=np.int64)
        self.land = np.zeros(1024, dtype=np.int64)
        self.a = np.zeros(1024, dtype=np.int64)
        self.b = np.zeros(1024, dtype=np.int64)
        self.known = np.zeros(1024, dtype=bool)
        self.legal = np.zeros(1024, dtype=bool)
        self.energy = np.full(1024, np.nan)
        self.reason = np.zeros(1024, dtype=np.int64)
        self.bound = np.full(1024, np.nan)
        self.states = 0
        self.rows = 0
        self.last_lambda: float | None = None

    def rows_of(self, table: StepTable, a_um: np.ndarray, b_um: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(src, rows)``: the row index of every option of the states (a_um[i], b_um[i]) (k,)
        each, and the index i of its state; options in state order and, per state, in landing
        order (as ``search_space.legal_options`` lists them).  New states are added unevaluated."""
        keys = pair_keys(a_um, b_um)
        pos = np.searchsorted(self.keys, keys)
        hit = pos < len(self.keys)
        hit[hit] = self.keys[pos[hit]] == keys[hit]
        if not hit.all():
            self._add(table, a_um, b_um, keys, np.flatnonzero(~hit))
            pos = np.searchsorted(self.keys, keys)
        ids = self.ids[pos]
        # every row of every state, in one compiled pass (search_exact_jit.state_rows)
        return state_rows(self.off[ids], self.cnt[ids])

    def evaluate(self, table: StepTable, rows: np.ndarray) -> np.ndarray:
        """Evaluate the unknown ones of ``rows`` in one model call; returns the rows evaluated."""
        todo = rows[~self.known[rows]]
        if len(todo):
            todo = np.unique(todo)
            legal, energy, reason = table._evaluate(self.a[todo], self.b[todo], self.land[todo])
            self.legal[todo], self.energy[todo], self.reason[todo] = legal, energy, reason
            self.known[todo] = True
        return todo

    def _add(self, table: StepTable, a_um: np.ndarray, b_um: np.ndarray, keys: np.ndarray,
             new: np.ndarray) -> None:
        """Add the states at indices ``new`` with their options, unevaluated."""
        keys_new, first = np.unique(keys[new], return_index=True)
        new = new[first]
        a_new, b_new = a_um[new], b_um[new]
        stances, inverse = np.unique(b_new, return_inverse=True)
        flat, cnt_u = options_many(table, stances)
        cnt = cnt_u[inverse]
        k = int(cnt.sum())
        self._reserve(len(new), k)
        s0, r0 = self.states, self.rows
        ids = np.arange(s0, s0 + len(new))
        self.off[ids] = r0 + np.cumsum(cnt) - cnt
        self.cnt[ids] = cnt
        if k:
            off_u = np.cumsum(cnt_u) - cnt_u
            self.land[r0:r0 + k] = flat[np.arange(k) + np.repeat(off_u[inverse] - (np.cumsum(cnt) - cnt), cnt)]
            self.a[r0:r0 + k] = np.repeat(a_new, cnt)
            self.b[r0:r0 + k] = np.repeat(b_new, cnt)
        self.states, self.rows = s0 + len(new), r0 + k
        at = np.searchsorted(self.keys, keys_new)
        self.keys = np.insert(self.keys, at, keys_new)
        self.ids = np.insert(self.ids, at, ids)

    def _reserve(self, states: int, rows: int) -> None:
        """Grow the arrays (doubling) to hold ``states`` more states and ``rows`` more rows."""
        need = self.states + states
        if need > len(self.off):
            size = max(need, 2 * len(self.off))
            self.off, self.cnt = _grown(self.off, size, 0), _grown(self.cnt, size, 0)
        need = self.rows + rows
        if need > len(self.land):
            size = max(need, 2 * len(self.land))
            for name, fill in (("land", 0), ("a", 0), ("b", 0), ("known", False), ("legal", False),
                               ("energy", np.nan), ("reason", 0), ("bound", np.nan)):
                setattr(self, name, _grown(getattr(self, name), size, fill))


def options_many(table: StepTable, b_um: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(landings, counts)``: ``table.options(b)`` of every stance of ``b_um`` (m,) int64 um,
    concatenated (sum of counts,), and each one's count (m,).  The same landings as ``options``
    (a test compares them) from one compiled pass, not ~20 us of numpy per stance."""
    b_um = np.ascontiguousarray(b_um, dtype=np.int64)
    levels = np.ascontiguousarray(table.levels_um, dtype=np.int64)
    cands = table.candidates_um
    if len(cands):
        lo = np.searchsorted(cands, b_um + table.candidate_min_um, side="left").astype(np.int64)
        hi = np.searchsorted(cands, b_um + table.max_um, side="right").astype(np.int64)
        lattice_run = table._run_of((b_um[:, None] + levels[None, :]).ravel()).reshape(len(b_um), len(levels))
    else:
        lo = hi = np.zeros(len(b_um), dtype=np.int64)
        lattice_run = np.full((len(b_um), len(levels)), -1, dtype=np.int64)
    cap = len(levels) + hi - lo + 1
    out = np.empty(int(cap.sum()), dtype=np.int64)
    cnt = np.empty(len(b_um), dtype=np.int64)
    options_rows(b_um, levels, np.ascontiguousarray(lattice_run, dtype=np.int64),
                 np.ascontiguousarray(cands, dtype=np.int64),
                 np.ascontiguousarray(table._candidate_run, dtype=np.int64), lo, hi, int(table.goal_um),
                 int(table.max_um), int(table.goal_um + table.window_um), out, cnt)
    keep = np.arange(cnt.sum()) + np.repeat(np.cumsum(cap) - cap - (np.cumsum(cnt) - cnt), cnt)
    return out[keep], cnt


def _grown(a: np.ndarray, size: int, fill) -> np.ndarray:
    out = np.full(size, fill, dtype=a.dtype)
    out[:len(a)] = a
    return out
