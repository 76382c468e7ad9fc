"""The exact horizon optimiser: the best of all K^n configurations, by DP over lattice positions.

Beyond the paper (§4.2 says enumeration is too slow for real time): the legality and energy of a
step depend only on the triple (lift-off, stance, landing), so a configuration is a path in a
layered graph whose states are the last two placements (a, b).  Step i's states are the distinct
pairs reachable in i steps: lattice positions collapse (0.30 + 0.35 = 0.35 + 0.30), so the graph
has about 13 + 169 + 325 + 481 states for K = 13, n = 4 instead of 28,561 leaves.

The objective Eff(q) = sum(s) / sum(E) is a ratio, not additive, so it is maximised by
Dinkelbach's method: lambda = Eff(q_k); q_{k+1} = argmax sum(s - lambda E) (one additive DP);
stop when the maximum is 0, at which point lambda is the optimal efficiency.  The set is finite
and lambda strictly increases, so this ends exactly, in a handful of iterations.

A configuration is final when it has n legal steps, or fewer whose last lands at the goal.

Speed: the expanded states and their evaluated options live in flat arrays across the calls of
a walk (search_exact_store.py), and the DP pass is compiled (search_exact_jit.py; same values,
same tie-breaking as the numpy pass the tests keep).  This eager optimiser evaluates every
reachable step; search_lazy.py reaches the same optimum evaluating a few percent of them.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass

import numpy as np

from footfall.core.search_exact_jit import best_path_flat, dinkelbach_loop
from footfall.core.search_exact_store import store_of
from footfall.core.search_space import StepTable, legal_options, pair_keys


@dataclass(frozen=True, slots=True)
class Layer:
    """The legal steps of one depth of the horizon.  All arrays (m,), one row per legal step.

    ``src``: index of the source state in the previous layer; ``land_um``: landing position;
    ``gain_m``: step length ``land - stance``; ``energy``: J/kg; ``terminal``: lands at or past
    the goal; ``dest``: index of the next state (-1 when terminal).  ``order``/``starts`` group
    the non-terminal rows by ``dest`` for segment maxima.
    """

    src: np.ndarray
    land_um: np.ndarray
    gain_m: np.ndarray
    energy: np.ndarray
    terminal: np.ndarray
    dest: np.ndarray
    order: np.ndarray
    starts: np.ndarray
    next_a_um: np.ndarray
    next_b_um: np.ndarray


@dataclass(frozen=True, slots=True, kw_only=True)
class Graph:
    """The layered graph of one horizon call; ``layers[i]`` holds step i + 1.

    ``depth``: the deepest step with a legal option (n or the goal when a final configuration
    exists); ``first_reasons``: the model's reason codes of the illegal options of the first step.
    """

    layers: tuple[Layer, ...]
    horizon: int
    depth: int
    has_final: bool
    first_reasons: tuple[int, ...]


def build_graph(table: StepTable, lift_um: int, stance_um: int, horizon: int) -> Graph:
    """Evaluate every step reachable in ``horizon`` legal steps from (lift-off, stance).

    One model call per depth (the missing triples of the whole depth in one batch); the states
    and their evaluated options are kept in the table's ``StateStore`` (search_exact_store.py)
    across the calls of a walk.
    """
    a = np.array([lift_um], dtype=np.int64)
    b = np.array([stance_um], dtype=np.int64)
    layers: list[Layer] = []
    first_reasons: tuple[int, ...] = ()
    has_final = False
    store = store_of(table)
    for depth in range(horizon):
        src, rows = store.rows_of(table, a, b)
        store.evaluate(table, rows)
        legal = store.legal[rows]
        if depth == 0:
            first_reasons = tuple(int(r) for r in store.reason[rows][~legal])
        src, rows = src[legal], rows[legal]
        land, energy = store.land[rows], store.energy[rows]
        if len(src) == 0:
            break
        stance = b[src]
        terminal = land >= table.goal_um
        dest = np.full(len(src), -1, dtype=np.int64)
        live = ~terminal
        keys = pair_keys(stance[live], land[live])
        uniq, inverse = np.unique(keys, return_inverse=True)
        dest[live] = inverse
        live_rows = np.flatnonzero(live)
        order = live_rows[np.argsort(inverse, kind="stable")]
        starts = np.searchsorted(dest[order], np.arange(len(uniq))) if len(uniq) else np.zeros(0, np.int64)
        first_of = order[starts] if len(uniq) else np.zeros(0, np.int64)
        layers.append(Layer(src=src, land_um=land, gain_m=(land - stance) / 1e6, energy=energy,
                            terminal=terminal, dest=dest, order=order, starts=starts,
                            next_a_um=stance[first_of], next_b_um=land[first_of]))
        has_final = has_final or bool(terminal.any()) or depth == horizon - 1
        a, b = layers[-1].next_a_um, layers[-1].next_b_um
        if len(a) == 0:
            break
    return Graph(layers=tuple(layers), horizon=horizon, depth=len(layers),
                 has_final=has_final and len(layers) > 0, first_reasons=first_reasons)


class _Flat:
    """A graph's layers concatenated for ``search_exact_jit.best_path_flat`` (built once per
    optimisation; only the weights change between Dinkelbach iterations)."""

    __slots__ = ("src", "gain", "energy", "land", "final", "dest", "row_off", "state_off", "value", "back")

    def __init__(self, graph: Graph) -> None:
        layers = graph.layers
        last = graph.horizon - 1
        n = [len(l.src) for l in layers]
        self.row_off = np.concatenate([[0], np.cumsum(n)]).astype(np.int64)
        states = [1] + [len(l.next_a_um) for l in layers]
        self.state_off = np.concatenate([[0], np.cumsum(states)]).astype(np.int64)
        cat = np.concatenate
        self.src = cat([l.src for l in layers]).astype(np.int64, copy=False)
        self.gain = cat([l.gain_m for l in layers])
        self.energy = cat([l.energy for l in layers])
        self.land = cat([l.land_um for l in layers])
        self.final = cat([l.terminal if i < last else np.ones(len(l.src), dtype=bool) for i, l in enumerate(layers)])
        self.dest = cat([l.dest for l in layers]).astype(np.int64, copy=False)
        self.value = np.empty(int(self.state_off[-1]))
        self.back = np.empty(int(self.state_off[-1]), dtype=np.int64)

    def best(self, w: np.ndarray) -> tuple[float, list[int]] | None:
        """``best_path`` for flat weights w (rows,): (value, local row per layer) or None."""
        v, r, layer = best_path_flat(self.src, w, self.final, self.dest, self.row_off, self.state_off,
                                     self.value, self.back)
        if r < 0:
            return None
        rows = [int(r)]
        for k in range(layer, 0, -1):
            r = self.back[self.state_off[k] + self.src[r]]
            rows.append(int(r))
        rows = rows[::-1]
        return float(v), [g - int(self.row_off[i]) for i, g in enumerate(rows)]


def best_path(graph: Graph, weights: list[np.ndarray]) -> tuple[float, list[int]] | None:
    """Max-sum final configuration for per-step weights (``weights[i]`` aligned with layer i).

    Returns (value, row index per layer along the path), or None when nothing is final.  Ties
    go to the first best row in layer order (search_exact_jit.py runs the pass).
    """
    if not graph.layers:
        return None
    return _Flat(graph).best(np.concatenate(weights))


def path_totals(graph: Graph, rows: list[int]) -> tuple[float, float, list[int]]:
    """(sum of step lengths m, sum of energies J/kg, landings um) along a path of rows."""
    gain = sum(float(graph.layers[i].gain_m[r]) for i, r in enumerate(rows))
    energy = sum(float(graph.layers[i].energy[r]) for i, r in enumerate(rows))
    return gain, energy, [int(graph.layers[i].land_um[r]) for i, r in enumerate(rows)]


def dinkelbach(graph: Graph, *, max_iterations: int = 64) -> tuple[float, list[int], int] | None:
    """The most efficient final configuration: (efficiency, landings um, iterations) or None."""
    if not graph.layers:
        return None
    flat = _Flat(graph)
    return dinkelbach_flat(flat, flat.energy, max_iterations=max_iterations)


def dinkelbach_flat(flat: _Flat, energy: np.ndarray, *, lam0: float = 0.0,
                    max_iterations: int = 64) -> tuple[float, list[int], int] | None:
    """``dinkelbach`` over a flattened graph with the energies ``energy`` (rows,), starting from
    lambda = ``lam0`` (any start converges: a first lambda above the optimum gives a path
    whose ratio lies below it; the lazy search starts near its answer)."""
    # compiled (search_exact_jit.dinkelbach_loop): the same iterations without ~40 us of array
    # calls each; "_dinkelbach_flat_py" below is the reference the tests compare it with
    rows = np.empty(len(flat.row_off) - 1, dtype=np.int64)
    ratio, length, iterations = dinkelbach_loop(flat.src, flat.gain, np.ascontiguousarray(energy, dtype=np.float64),
                                                flat.final, flat.dest, flat.row_off, flat.state_off, flat.value,
                                                flat.back, float(lam0), int(max_iterations), rows)
    if length < 0:
        return None
    return float(ratio), [int(flat.land[g]) for g in rows[:length]], int(iterations)


def _dinkelbach_flat_py(flat: _Flat, energy: np.ndarray, *, lam0: float = 0.0,
                        max_iterations: int = 64) -> tuple[float, list[int], int] | None:
    """``dinkelbach_flat`` in Python (the reference for tests)."""
    lam = lam0
    best: tuple[float, list[int]] | None = None
    finite = np.isfinite(energy)
    for iteration in range(1, max_iterations + 1):
        with np.errstate(invalid="ignore"):     # 0 * inf for known-illegal steps, masked
            weights = np.where(finite, flat.gain - lam * energy, -np.inf)
        found = flat.best(weights)
        if found is None:
            return None
        value, rows = found
        at = [int(flat.row_off[i]) + r for i, r in enumerate(rows)]
        gain = sum(float(flat.gain[g]) for g in at)
        total = sum(float(energy[g]) for g in at)
        ratio = gain / total
        # F(lambda) = max sum(s - lambda E) is 0 exactly at the optimum; stop when no path beats lambda.
        if best is not None and (value <= 1e-12 * max(1.0, gain) or ratio <= best[0]):
            return best[0], best[1], iteration
        best = (ratio, [int(flat.land[g]) for g in at])
        lam = ratio
    return best[0], best[1], max_iterations  # pragma: no cover - finite set ends long before


def nearest_feasible(graph: Graph, initial_m: float) -> list[int] | None:
    """The final configuration closest (sum |s_i - s_init|) to (s_init, ...): FIND_INIT's fallback."""
    found = best_path(graph, [-np.abs(l.gain_m - initial_m) for l in graph.layers])
    return None if found is None else path_totals(graph, found[1])[2]


def enumerate_best(table: StepTable, lift_um: int, stance_um: int, horizon: int) -> tuple[float, list[int]] | None:
    """Brute force over every configuration (for tests): (best efficiency, landings um) or None.

    Expands the full tree of legal sequences, leaf by leaf, without merging states.
    """
    a = np.array([lift_um], dtype=np.int64)
    b = np.array([stance_um], dtype=np.int64)
    gain = np.zeros(1)
    energy = np.zeros(1)
    paths = np.zeros((1, 0), dtype=np.int64)
    best: tuple[float, list[int]] | None = None

    def offer(g: np.ndarray, e: np.ndarray, p: np.ndarray) -> None:
        nonlocal best
        if len(g):
            ratio = g / e
            j = int(np.argmax(ratio))
            if best is None or ratio[j] > best[0]:
                best = (float(ratio[j]), p[j].tolist())

    for depth in range(horizon):
        if len(a) == 0:
            break
        row, land, en = legal_options(table.complete_entries(a, b))
        g = gain[row] + (land - b[row]) / 1e6
        e = energy[row] + en
        p = np.column_stack([paths[row], land])
        terminal = land >= table.goal_um
        if depth == horizon - 1:
            offer(g, e, p)
            break
        offer(g[terminal], e[terminal], p[terminal])
        live = ~terminal
        a, b, gain, energy, paths = b[row][live], land[live], g[live], e[live], p[live]
    return best


def reason_counts(reasons: tuple[int, ...]) -> list[tuple[int, int]]:
    """(reason code, count) pairs, most frequent first."""
    return Counter(reasons).most_common()
