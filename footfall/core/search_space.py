"""The space the footstep search runs over: landing options and a cache of step evaluations.

A step is the triple (lift-off, stance, landing) of ankle positions along the path: the swing
foot leaves its previous placement, passes the stance foot and lands ``landing - stance`` ahead
(paper §4.2: a configuration is the sequence of the next n step lengths).  Positions are kept
as integer micrometres inside the search, so that lattice arithmetic is exact and positions
can be dictionary keys without float-key misses (one cache per walk on one terrain).

Landing options from a stance ``b`` (all sorted, deduplicated, integer micrometres):

- the lattice ``b + levels`` (K step lengths, ``PlannerConfig.step_levels_m``);
- the step model's terrain-aware candidates within ``[b + candidate_min_step, b + max_step]`` (a tread
  barely longer than the foot leaves a window the lattice can miss; issue 2), but only on the
  supported stretches that no lattice landing from ``b`` hits: on open ground the lattice
  already covers the stretch and extra options would only multiply the states;
- the goal itself when it lies within ``(b, b + max_step]``: the last step may be shorter than
  ``min_step`` so that a walk ends on its goal.

Options beyond ``goal + goal_window`` are dropped; a landing at or past the goal ends the walk.

The model is duck-typed as ``footfall.core.legality.StepModel``: ``evaluate_many(lift_off_s_m,
stance_s_m, landing_s_m)`` returning a batch with ``legal``, ``reason`` and ``energy_j_per_kg``
arrays, and ``candidate_positions(s_from_m, s_to_m)``.  The search never looks at anything else,
so a seeded random oracle with the same two methods tests it exactly (tests/core/test_search.py).
"""

from __future__ import annotations

import bisect

import numpy as np

from footfall.core.plan import PlannerConfig
from footfall.core.search_store import StepStore

UM_PER_M = 1_000_000
# bfp also runs its local search from q_init = (0.75, ...): the paper's single start from 0.6 m
# steps stops on the Fig. 11 box, walled in by straddling landings (docs/planning.md)
BFP_EXTRA_STARTS_M: tuple[float, ...] = (0.75,)
# Pair keys pack (stance, landing - stance) into one int64: the step must stay under 2^21 um.
_PAIR_SHIFT = 21


def to_um(s_m: object) -> np.ndarray:
    """Metres -> integer micrometres (int64, same shape)."""
    return np.round(np.asarray(s_m, dtype=np.float64) * UM_PER_M).astype(np.int64)


def to_m(s_um: object) -> np.ndarray:
    """Integer micrometres -> metres (float64, same shape)."""
    return np.asarray(s_um, dtype=np.float64) / UM_PER_M


class Entry:
    """Every landing option from one state (lift-off ``a``, stance ``b``), evaluated lazily.

    ``landing_um``: (k,) int64 sorted; ``known``, ``legal``: (k,) bool; ``energy``: (k,) float64
    J/kg (NaN until known); ``reason``: (k,) int64 (the model's reason code, 0 = legal);
    ``bound``: (k,) lower bounds on the energy (+inf = certainly illegal), when the lazy exact
    search has computed them.
    """

    __slots__ = ("a_um", "b_um", "landing_um", "known", "legal", "energy", "reason", "complete", "bound")

    def __init__(self, a_um: int, b_um: int, landing_um: np.ndarray) -> None:
        k = len(landing_um)
        self.a_um, self.b_um, self.landing_um = a_um, b_um, landing_um
        self.known = np.zeros(k, dtype=bool)
        self.legal = np.zeros(k, dtype=bool)
        self.energy = np.full(k, np.nan)
        self.reason = np.zeros(k, dtype=np.int64)
        self.complete = k == 0
        self.bound: np.ndarray | None = None   # (k,) lower bounds on energy, for the lazy search


class StepTable:
    """Landing options and cached step evaluations for one walk on one terrain.

    ``span_s_m``: the stretch of path the walk may use (for the terrain-aware candidates, asked
    of the model once).  Counters ``triples_evaluated`` and ``model_calls`` tell the benchmark
    where the time goes.  ``compiled_bfp``: bfp runs the compiled search (search_fast.py);
    False = the Python reference (search_bfp.py), same results.
    """

    def __init__(self, model: object, config: PlannerConfig, *, goal_s_m: float,
                 span_s_m: tuple[float, float], goal_window_m: float | None = None,
                 lazy_exact: bool = True, bfp_extra_starts_m: tuple[float, ...] = BFP_EXTRA_STARTS_M,
                 compiled_bfp: bool = True) -> None:
        levels = config.step_levels_m()
        self.model = model
        self.config = config
        # the exact optimiser skips steps that cannot be in the optimum (search_lazy): the same
        # optimum from 4-8x fewer evaluations; False = the eager optimiser (docs/planning.md)
        self.lazy_exact = lazy_exact
        self.levels_um = to_um(levels)
        self.min_um = int(self.levels_um[0])
        self.candidate_min_um = int(to_um(config.candidate_min_step_m))
        self.max_um = int(self.levels_um[-1])
        if self.max_um >= 1 << _PAIR_SHIFT:
            raise ValueError("planner.max_step_m must be below 2 m")
        self.initial_um = int(to_um(config.initial_step_m))
        # rounded up, so that a landing on the goal option is never short of the goal itself
        self.goal_um = int(to_um(goal_s_m))
        if to_m(self.goal_um) < goal_s_m:
            self.goal_um += 1
        spacing_m = (config.max_step_m - config.min_step_m) / (config.levels - 1)
        self.window_um = int(to_um(spacing_m if goal_window_m is None else goal_window_m))
        self.candidates_um = np.zeros(0, dtype=np.int64)
        self._runs_um = np.zeros((0, 2), dtype=np.int64)
        self._candidate_run = np.zeros(0, dtype=np.int64)
        if config.terrain_candidates:
            lo, hi = span_s_m
            cand = np.asarray(model.candidate_positions(float(lo), float(hi)), dtype=np.float64)
            cand = cand[np.isfinite(cand)] if cand.ndim == 1 else np.zeros(0)
            self.candidates_um = np.unique(to_um(cand))
            self._runs_um = _supported_runs_um(model, lo, hi)
            self._candidate_run = self._run_of(self.candidates_um)
        # the same steps in arrays, for the compiled bfp (search_store, search_fast); every
        # model evaluation of this table goes into it
        self.store = StepStore(levels_um=self.levels_um, candidates_um=self.candidates_um,
                               candidate_run=self._candidate_run, runs_um=self._runs_um, goal_um=self.goal_um,
                               window_um=self.window_um, candidate_min_um=self.candidate_min_um, max_um=self.max_um)
        self.compiled_bfp = compiled_bfp
        self._store_only = 0       # steps evaluated for the compiled bfp (in the store, not in _triples)
        self._options: dict[int, np.ndarray] = {}
        self._option_lists: dict[int, list[int]] = {}
        self._entries: dict[tuple[int, int], Entry] = {}
        self._triples: dict[tuple[int, int, int], tuple[bool, float, int]] = {}
        self.triples_evaluated = 0
        self.model_calls = 0
        # (stance, landings) per bfp start (0: the returned plan) of the last call: where the
        # next call prefetches, and where an extra start resumes its local search
        self.bfp_hints: dict[int, tuple[int, tuple[int, ...]]] = {}
        # bfp's extra starts (beyond the paper; docs/planning.md "Fig. 11"): () = the paper's search
        self.bfp_extra_starts_um = tuple(int(x) for x in to_um(list(bfp_extra_starts_m)))

    # -- options -------------------------------------------------------------------------
    def _run_of(self, s_um: np.ndarray) -> np.ndarray:
        """Index of the supported run containing each position, -1 outside every run."""
        if len(self._runs_um) == 0:
            return np.full(len(s_um), -1, dtype=np.int64)
        i = np.searchsorted(self._runs_um[:, 0], s_um, side="right") - 1
        inside = (i >= 0) & (s_um <= self._runs_um[np.maximum(i, 0), 1])
        return np.where(inside, i, -1)

    def options(self, b_um: int) -> np.ndarray:
        """Sorted landing options (int64 um) from a stance at ``b_um``."""
        opts = self._options.get(b_um)
        if opts is None:
            lattice = b_um + self.levels_um
            parts = [lattice]
            if len(self.candidates_um):
                lo = np.searchsorted(self.candidates_um, b_um + self.candidate_min_um, side="left")
                hi = np.searchsorted(self.candidates_um, b_um + self.max_um, side="right")
                hit = self._run_of(lattice)
                missed = ~np.isin(self._candidate_run[lo:hi], hit[hit >= 0])
                parts.append(self.candidates_um[lo:hi][missed])
            if 0 < self.goal_um - b_um <= self.max_um:
                parts.append(np.array([self.goal_um], dtype=np.int64))
            opts = np.unique(np.concatenate(parts))
            opts = opts[opts <= self.goal_um + self.window_um]
            self._options[b_um] = opts
            self._option_lists[b_um] = opts.tolist()
        return opts

    def option_list(self, b_um: int) -> list[int]:
        """``options`` as a Python list (for the best-first search's neighbour moves)."""
        if b_um not in self._option_lists:
            self.options(b_um)
        return self._option_lists[b_um]

    def is_terminal(self, landing_um: int) -> bool:
        return landing_um >= self.goal_um

    # -- evaluation ------------------------------------------------------------------------
    def _evaluate(self, a_um: np.ndarray, b_um: np.ndarray, c_um: np.ndarray):
        """One batched call of the step model: (legal bool, energy float, reason int) arrays."""
        self.model_calls += 1
        self.triples_evaluated += len(c_um)
        batch = self.model.evaluate_many(to_m(a_um), to_m(b_um), to_m(c_um))
        legal = np.asarray(batch.legal, dtype=bool)
        energy = np.asarray(batch.energy_j_per_kg, dtype=np.float64)
        reason = np.asarray(batch.reason, dtype=np.int64)
        # A legal step with a non-positive or non-finite energy would break the ratio objective.
        legal = legal & np.isfinite(energy) & (energy > 0.0)
        self.store.insert(a_um, b_um, c_um, legal, energy, reason)
        return legal, energy, reason

    def evaluate_steps(self, steps_um: np.ndarray) -> None:
        """Evaluate (k, 3) int64 um (lift-off, stance, landing) steps in one model call, into the
        store only (the compiled bfp's requests; ``peek`` and ``lookup`` read the store too)."""
        steps_um = np.ascontiguousarray(steps_um, dtype=np.int64).reshape(-1, 3)
        self._evaluate(steps_um[:, 0], steps_um[:, 1], steps_um[:, 2])
        self._store_only += len(steps_um)

    def _stored(self, triples: list[tuple[int, int, int]]) -> list[tuple[bool, float, int] | None]:
        """(legal, energy, reason) of each triple from the store, None where it is not there."""
        if not self._store_only or not triples:
            return [None] * len(triples)
        arr = np.array(triples, dtype=np.int64).reshape(-1, 3)
        found, legal, energy, reason = self.store.query(arr[:, 0], arr[:, 1], arr[:, 2])
        return [(lg, en, rs) if f else None
                for f, lg, en, rs in zip(found.tolist(), legal.tolist(), energy.tolist(), reason.tolist())]

    def entry(self, a_um: int, b_um: int) -> Entry:
        e = self._entries.get((a_um, b_um))
        if e is None:
            e = Entry(a_um, b_um, self.options(b_um))
            self._entries[(a_um, b_um)] = e
        return e

    def complete_entries(self, a_um: np.ndarray, b_um: np.ndarray) -> list[Entry]:
        """Entries of the states ``(a_um[i], b_um[i])`` with every option evaluated (one model call)."""
        entries = [self.entry(int(a), int(b)) for a, b in zip(a_um.tolist(), b_um.tolist())]
        self.evaluate_options([(e, np.flatnonzero(~e.known)) for e in entries if not e.complete])
        return entries

    def evaluate_options(self, work: list[tuple[Entry, np.ndarray]]) -> None:
        """Evaluate the given option indices of each entry (those not known yet) in one model call."""
        work = [(e, i[~e.known[i]]) for e, i in work]
        if self._triples or self._store_only:
            work = [(e, self._from_triples(e, i)) for e, i in work]
        work = [(e, i) for e, i in work if len(i)]
        if not work:
            return
        counts = [len(i) for _, i in work]
        aa = np.repeat(np.array([e.a_um for e, _ in work], dtype=np.int64), counts)
        bb = np.repeat(np.array([e.b_um for e, _ in work], dtype=np.int64), counts)
        cc = np.concatenate([e.landing_um[i] for e, i in work])
        legal, energy, reason = self._evaluate(aa, bb, cc)
        start = 0
        for (e, i), k in zip(work, counts):
            e.legal[i], e.energy[i] = legal[start:start + k], energy[start:start + k]
            e.reason[i] = reason[start:start + k]
            e.known[i] = True
            e.complete = bool(e.known.all())
            start += k

    def _from_triples(self, e: Entry, idx: np.ndarray) -> np.ndarray:
        """Fill options ``idx`` of ``e`` from the triple cache; the indices still unknown."""
        cache, a, b = self._triples, e.a_um, e.b_um
        rest = []
        for i, c in zip(idx.tolist(), e.landing_um[idx].tolist()):
            hit = cache.get((a, b, c))
            if hit is None:
                rest.append(i)
            else:
                e.legal[i], e.energy[i], e.reason[i] = hit
                e.known[i] = True
        if rest and self._store_only:
            left = []
            for i, hit in zip(rest, self._stored([(a, b, int(e.landing_um[i])) for i in rest])):
                if hit is None:
                    left.append(i)
                else:
                    e.legal[i], e.energy[i], e.reason[i] = hit
                    e.known[i] = True
            rest = left
        e.complete = bool(e.known.all())
        return np.array(rest, dtype=np.int64)

    def peek(self, t: tuple[int, int, int]) -> tuple[bool, float, int] | None:
        """(legal, energy, reason) of triple ``t`` if it is known (no model call), else None."""
        hit = self._triples.get(t)
        if hit is None:
            e = self._entries.get((t[0], t[1]))
            if e is not None:
                j = bisect.bisect_left(self.option_list(t[1]), t[2])
                if j < len(e.landing_um) and e.landing_um[j] == t[2] and e.known[j]:
                    hit = self._triples[t] = (bool(e.legal[j]), float(e.energy[j]), int(e.reason[j]))
            if hit is None and self._store_only:
                hit = self._stored([t])[0]
                if hit is not None:
                    self._triples[t] = hit
        return hit

    def lookup(self, triples: list[tuple[int, int, int]], *,
               prefetch: object = ()) -> list[tuple[bool, float, int]]:
        """(legal, energy, reason) of each (a, b, c) triple; unknown ones in one model call.

        ``prefetch``: more triples to evaluate in that call, if one is needed at all.
        """
        cache = self._triples
        missing = [t for t in dict.fromkeys(triples) if t not in cache]
        if missing and prefetch:
            missing += [t for t in dict.fromkeys(prefetch) if t not in cache]
            missing = list(dict.fromkeys(missing))
        if missing:
            fill = []
            for t in missing:
                e = self._entries.get((t[0], t[1]))
                if e is not None:
                    j = bisect.bisect_left(self.option_list(t[1]), t[2])
                    if j < len(e.landing_um) and e.landing_um[j] == t[2] and e.known[j]:
                        cache[t] = (bool(e.legal[j]), float(e.energy[j]), int(e.reason[j]))
                        continue
                fill.append(t)
            if fill and self._store_only:
                stored = self._stored(fill)
                for t, hit in zip(fill, stored):
                    if hit is not None:
                        cache[t] = hit
                fill = [t for t, hit in zip(fill, stored) if hit is None]
            if fill:
                arr = np.array(fill, dtype=np.int64)
                legal, energy, reason = self._evaluate(arr[:, 0], arr[:, 1], arr[:, 2])
                for t, lg, en, rs in zip(fill, legal.tolist(), energy.tolist(), reason.tolist()):
                    cache[t] = (lg, en, rs)
        return [cache[t] for t in triples]


def _supported_runs_um(model: object, lo_m: float, hi_m: float, *, grid_m: float = 0.005) -> np.ndarray:
    """(k, 2) int64 um: the stretches where a foot can stand, scanned every ``grid_m``.

    Used only to decide which candidates the lattice misses (never for legality), so the grid's
    resolution only shifts that decision by a few millimetres.
    """
    grid = np.arange(lo_m, hi_m + 0.5 * grid_m, grid_m)
    if grid.size == 0:
        return np.zeros((0, 2), dtype=np.int64)
    ok = np.asarray(model.support(grid)[0], dtype=bool)
    d = np.diff(np.concatenate([[0], ok.astype(np.int8), [0]]))
    starts, ends = np.nonzero(d == 1)[0], np.nonzero(d == -1)[0] - 1
    return np.column_stack([to_um(grid[starts]), to_um(grid[ends])]).astype(np.int64).reshape(-1, 2)


def legal_options(entries: list[Entry]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The legal options of complete entries, flattened: ``(src, landing_um, energy)``, each (k,),
    where ``src[j]`` is the index in ``entries`` of the state that option j leaves from."""
    if not entries:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty, np.zeros(0)
    counts = [len(e.landing_um) for e in entries]
    src = np.repeat(np.arange(len(entries)), counts)
    land = np.concatenate([e.landing_um for e in entries])
    legal = np.concatenate([e.legal for e in entries])
    energy = np.concatenate([e.energy for e in entries])
    return src[legal], land[legal], energy[legal]


def pair_keys(b_um: np.ndarray, c_um: np.ndarray) -> np.ndarray:
    """One int64 per (stance, landing) pair, landing ahead of stance by less than 2^21 um."""
    return (b_um << _PAIR_SHIFT) + (c_um - b_um)
