"""Lazy exact horizon optimiser: the optimum of search_exact, evaluating only the steps that matter.

The eager optimiser runs the full step model (key frames, IK, the iterative swing of paper §5.2)
on every reachable step.  Almost none of them can be in the optimum: on the Table 2 terrains, at
the optimum's efficiency, 1-6 % of a receding-horizon call's new steps lie on a configuration
that could still reach it.  A cheap lower bound on a step's energy (below) gives every
configuration an optimistic efficiency, and for a threshold lambda:

1. a step is *useful* when some configuration through it, with the bound for its unevaluated
   steps and the true energy for the evaluated ones, reaches sum(s - lambda E) >= 0 (one
   forward and one backward pass over the layered graph of search_exact);
2. the useful unevaluated steps go to the model in one batch;
3. Dinkelbach over the evaluated steps gives lambda_sub.  If lambda_sub >= lambda, it is the
   optimum: an optimal q* has sum(s - lambda E_true) >= 0, its optimistic sum is at least as
   large, so every step of q* was useful, hence evaluated.  Otherwise lambda = lambda_sub (a
   real configuration's efficiency) and one more round finishes.

The first lambda is the previous call's optimum on the same table when it is within 3 % of
the optimistic optimum (a walk's next call is the last one shifted by a step, and its optimum
is close: one round in a walk's steady state), else just below the optimistic optimum.  After a
round whose best evaluated configuration lies below lambda, the next lambda is halfway between
it and the refreshed optimistic optimum (fewer steps useful than at the incumbent, usually
still below the optimum), then the incumbent itself.  Any lambda schedule gives the same answer:
only the stopping test (step 3) decides it.  The answer equals the eager one (tests compare
both with enumeration).

The bound: Eq. 4 with the internal energy (Eq. 3) taken over the key frames only.  The model's
rotation amounts follow the swing leg through its Bezier samples between K0 and K2, and
sum |d theta| along a path is at least its end-to-end change, so leaving the samples out can
only lower E_i.  Every evaluated step checks it (E >= bound); if the model ever changes so that
the bound fails, the table falls back to the eager optimiser for good, with a warning.  Steps
that clearly fail one of the model's cheap tests (too short, rise too high, drop too deep) get
+inf: they are illegal, and a finite bound would make them look promising for a round.
"""

from __future__ import annotations

import logging

import numpy as np

from footfall.core.energy import step_energy_j_per_kg
from footfall.core.search_exact import Graph, Layer, _Flat, dinkelbach_flat
from footfall.core.search_exact_jit import optimistic_energy, useful_flat
from footfall.core.search_exact_store import StateStore, store_of
from footfall.core.search_space import StepTable, pair_keys, to_m

log = logging.getLogger(__name__)


def keyframe_energy_bound(model: object, a_um: np.ndarray, b_um: np.ndarray, c_um: np.ndarray) -> np.ndarray:
    """Lower bound on each step's energy (J/kg), +inf where a placement is not supported.

    Needs only the model's ``body``, ``step``, ``energy`` and ``support``.  The key frames run
    in footfall/core/step_jit.py (``keyframe_rotations``) once per run of rows with the same
    (lift-off, stance) and once per distinct (stance, landing) pair, support once per distinct
    position.
    """
    from footfall.core.legality import step_geo
    from footfall.core.step_jit import keyframe_rotations

    n = len(a_um)
    # rows come a state at a time (store.rows_of), so the (lift-off, stance) pairs are runs:
    # one pair per run, and positions deduplicated over the runs' a, b and every landing
    # (a third of the keys np.unique would sort over a, b, c of every row)
    change = np.empty(n, dtype=bool)
    change[:1] = True
    np.not_equal(a_um[1:], a_um[:-1], out=change[1:])
    change[1:] |= b_um[1:] != b_um[:-1]
    runs = np.flatnonzero(change)
    ab_idx = np.cumsum(change) - 1
    r = len(runs)
    pos, inverse = np.unique(np.concatenate([a_um[runs], b_um[runs], c_um]), return_inverse=True)
    ok_u, z_u, _ = model.support(to_m(pos))
    ok_u = np.asarray(ok_u, dtype=bool)
    ground_z = np.where(ok_u, np.asarray(z_u, dtype=np.float64), 0.0)
    joint_z = ground_z + model.body.ankle_height_m
    ra, rb, ic = inverse[:r], inverse[r:2 * r], inverse[2 * r:]
    ia, ib = ra[ab_idx], rb[ab_idx]
    s_m = to_m(pos)
    m = len(pos)
    bc_keys, bc_idx = np.unique(ib * m + ic, return_inverse=True)
    ab = np.column_stack([s_m[ra], joint_z[ra], s_m[rb], joint_z[rb]])
    bc = np.column_stack([s_m[bc_keys // m], joint_z[bc_keys // m], s_m[bc_keys % m], joint_z[bc_keys % m]])
    hip, knee = np.empty(n), np.empty(n)
    keyframe_rotations(ab, bc, ab_idx.astype(np.int64), bc_idx.astype(np.int64),
                       step_geo(model.body, model.step), hip, knee)
    with np.errstate(invalid="ignore", over="ignore"):
        bound = step_energy_j_per_kg(to_m(c_um) - to_m(b_um), ground_z[ic] - ground_z[ib], hip, knee,
                                     params=model.energy)
    illegal = _certainly_illegal(model, a_um, b_um, c_um, ground_z[ic] - ground_z[ib])
    return np.where(ok_u[ia] & ok_u[ib] & ok_u[ic] & np.isfinite(bound) & ~illegal, bound, np.inf)


# how far past a cheap test's limit a step must be for the bound to call it illegal: the model
# decides the steps near a limit (its own float arithmetic), the bound only the clear cases
_MARGIN_M = 1e-7


def _certainly_illegal(model: object, a_um: np.ndarray, b_um: np.ndarray, c_um: np.ndarray,
                       rise_m: np.ndarray) -> np.ndarray:
    """Steps that fail one of the model's cheap tests (StepModel.evaluate_many: too short, rise
    too high, drop too deep) by more than _MARGIN_M: +inf bounds, so the lazy search never
    counts them as promising (on fig10a a third of the steps it evaluated were such rises)."""
    sp = model.step
    length = to_m(c_um) - to_m(b_um)
    short = (length < sp.min_step_m - _MARGIN_M) | (to_m(a_um) > to_m(b_um) + 1e-9 + _MARGIN_M)
    high = rise_m >= min(sp.max_rise_m, model.energy.max_rise_m) + _MARGIN_M
    deep = -rise_m > sp.max_drop_m + _MARGIN_M
    return short | high | deep


def supports_lazy(model: object) -> bool:
    return all(hasattr(model, name) for name in ("body", "step", "energy", "support"))


class BoundBroken(RuntimeError):
    """An evaluated step cost less than the lazy search's lower bound (the model changed)."""


def _bounds(table: StepTable, store: StateStore, rows: np.ndarray) -> None:
    """Fill the bounds of ``rows`` that have none."""
    todo = rows[np.isnan(store.bound[rows])]
    if len(todo) == 0:
        return
    try:
        store.bound[todo] = keyframe_energy_bound(table.model, store.a[todo], store.b[todo], store.land[todo])
    except (TypeError, AttributeError, ValueError) as exc:     # the key-frame API moved on
        raise BoundBroken(f"key-frame bound unavailable: {exc}") from None


class _Optimistic:
    """The horizon's layered graph over every step not known to be illegal, flattened once.

    A row's optimistic energy is the true energy of an evaluated legal step, +inf for an
    evaluated illegal one (it drops out of every maximum; the states stay) and the bound
    elsewhere; ``rows`` (all rows,) are the store rows behind the graph's rows.
    """

    def __init__(self, table: StepTable, store: StateStore, lift_um: int, stance_um: int, horizon: int) -> None:
        self.store = store
        layers: list[Layer] = []
        parts: list[np.ndarray] = []
        a = np.array([lift_um], dtype=np.int64)
        b = np.array([stance_um], dtype=np.int64)
        for _ in range(horizon):
            src, rows = store.rows_of(table, a, b)
            if len(rows) == 0:
                break
            _bounds(table, store, rows)
            keep = np.flatnonzero(np.isfinite(self._energy(rows)))
            if len(keep) == 0:
                break
            src, rows = src[keep], rows[keep]
            land = store.land[rows]
            stance = b[src]
            terminal = land >= table.goal_um
            dest = np.full(len(src), -1, dtype=np.int64)
            live = ~terminal
            # next states in key order, each from its first row (as search_exact.build_graph)
            _, first, inverse = np.unique(pair_keys(stance[live], land[live]), return_index=True,
                                          return_inverse=True)
            dest[live] = inverse
            first = np.flatnonzero(live)[first]
            layers.append(Layer(src=src, land_um=land, gain_m=(land - stance) / 1e6, energy=np.zeros(len(src)),
                                terminal=terminal, dest=dest, order=np.zeros(0, np.int64),
                                starts=np.zeros(0, np.int64), next_a_um=stance[first], next_b_um=land[first]))
            parts.append(rows)
            a, b = layers[-1].next_a_um, layers[-1].next_b_um
            if len(a) == 0:
                break
        self.layers = layers
        self.rows = np.concatenate(parts) if parts else np.zeros(0, dtype=np.int64)
        if layers:
            self.flat = _Flat(Graph(layers=tuple(layers), horizon=horizon, depth=len(layers),
                                    has_final=True, first_reasons=()))
            self.pre = np.empty(len(self.flat.value))
            self.suf = np.empty(len(self.flat.value))

    def _energy(self, rows: np.ndarray) -> np.ndarray:
        s = self.store
        return optimistic_energy(s.known, s.legal, s.energy, s.bound, rows)

    def energies(self) -> tuple[np.ndarray, np.ndarray]:
        """(optimistic, evaluated-only) energies of every row; +inf where not available."""
        opt = self._energy(self.rows)
        return opt, np.where(self.store.known[self.rows], opt, np.inf)

    def useful_unknown(self, lam: float, energy: np.ndarray) -> np.ndarray:
        """Store rows not yet evaluated on some configuration with optimistic sum(s - lam E) >= 0."""
        f = self.flat
        with np.errstate(invalid="ignore"):
            w = np.where(np.isfinite(energy), f.gain - lam * energy, -np.inf)
        out = np.empty(len(w), dtype=bool)
        useful_flat(f.src, w, f.final, f.dest, f.row_off, f.state_off, self.pre, self.suf, out)
        return self.rows[out & ~self.store.known[self.rows]]


# Thresholds as fractions of the optimistic optimum: the first round's, and the next ones' while
# no evaluated configuration is final (lower only when nothing is left above).
_FIRST_FRACTION = 0.995
_LAST_FRACTION = 0.97
_SPLIT = 0.5
_NO_INCUMBENT_FRACTIONS = (0.98, 0.95, 0.9, 0.75, 0.5, 0.0)


def lazy_dinkelbach(table: StepTable, lift_um: int, stance_um: int, horizon: int, *,
                    max_rounds: int = 64) -> tuple[float, list[int], int] | None:
    """(efficiency, landings um, model rounds) of the optimum, or None when nothing is final.

    Raises ``BoundBroken`` when an evaluated step costs less than its bound.
    """
    store = store_of(table)
    opt = _Optimistic(table, store, lift_um, stance_um, horizon)
    if not opt.layers:
        return None
    optimistic, evaluated = opt.energies()
    upper = dinkelbach_flat(opt.flat, optimistic, lam0=store.last_lambda or 0.0)
    if upper is None:
        return None
    # the first threshold: just below the optimistic optimum (the bound is a few % low), or the
    # previous call's optimum when that is higher (then usually one round)
    last = store.last_lambda or 0.0
    lam = min(last if last >= _LAST_FRACTION * upper[0] else _FIRST_FRACTION * upper[0], upper[0])
    level, rounds, split = 0, 0, False
    while rounds < max_rounds:
        work = opt.useful_unknown(lam, optimistic)
        if len(work):
            rounds += 1
            _check_bound(store, store.evaluate(table, work))
            optimistic, evaluated = opt.energies()
        found = dinkelbach_flat(opt.flat, evaluated, lam0=lam)
        if found is not None and found[0] >= lam:
            store.last_lambda = found[0]
            return found[0], found[1], rounds
        if found is not None and split:
            lam = found[0]          # a real configuration's efficiency: the next round ends
            continue
        # the optimistic optimum with this round's true energies: still >= the optimum
        now = dinkelbach_flat(opt.flat, optimistic, lam0=lam)
        if now is None:
            return None             # no configuration can be final
        if found is not None:
            # found <= optimum <= now: the first time, try between them (fewer steps useful
            # than at found, and usually still below the optimum); then found itself
            lam = found[0] + _SPLIT * (min(now[0], lam) - found[0])
            split = True
            continue
        # nothing evaluated is final: the next threshold of the schedule
        if level >= len(_NO_INCUMBENT_FRACTIONS):
            return None
        lam = min(lam, _NO_INCUMBENT_FRACTIONS[level] * upper[0], _FIRST_FRACTION * now[0])
        level += 1
    found = dinkelbach_flat(opt.flat, evaluated)   # pragma: no cover - rounds are bounded
    return None if found is None else (found[0], found[1], rounds)


def _check_bound(store: StateStore, rows: np.ndarray) -> None:
    legal = rows[store.legal[rows]]
    if len(legal):
        true, lb = store.energy[legal], store.bound[legal]
        if (true < lb - 1e-9 * np.maximum(1.0, np.abs(true))).any():
            raise BoundBroken(f"step energy below its key-frame bound at stance {int(store.b[legal][0])} um")
