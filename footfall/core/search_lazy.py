"""Lazy exact horizon optimiser: the optimum of search_exact, evaluating only the steps that matter.

The eager optimiser runs the full step model (key frames, IK, the iterative swing of paper §5.2)
on every reachable step.  Most of them cannot be in the optimum.  A cheap lower bound on a step's
energy (below) gives every configuration an optimistic efficiency, and:

1. the incumbent lambda_lo is the best efficiency among configurations whose steps are all
   evaluated and legal (Dinkelbach over that subgraph);
2. a step is *useful* when some configuration through it, with optimistic energies for its
   unevaluated steps, reaches sum(s - lambda E) >= 0;
3. the useful unevaluated steps at lambda = lambda_lo go to the model in one batch; before an
   incumbent exists, lambda steps down from just below the optimistic optimum.

When no unevaluated step is useful at lambda_lo, the optimum is in the evaluated subgraph: an
optimal q* has sum(s - lambda_lo E_true) >= 0, its optimistic sum is at least as large, so every
step of q* is useful, hence evaluated.  The answer equals the eager one (tests compare both
with enumeration).

The bound: Eq. 4 with the internal energy (Eq. 3) taken over the key frames only.  The model's
rotation amounts follow the swing leg through its Bezier samples between K0 and K2, and
sum |d theta| along a path is at least its end-to-end change, so leaving the samples out can
only lower E_i.  It needs the step model's key-frame functions.  Every evaluated step checks it
(E >= bound); if the model ever changes so that the bound fails, the table falls back to the
eager optimiser for good, with a warning.
"""

from __future__ import annotations

import logging

import numpy as np

from footfall.core import keyframes as kf
from footfall.core.energy import step_energy_j_per_kg
from footfall.core.ik import leg_ik
from footfall.core.search_exact import Graph, Layer, best_path, dinkelbach, pair_keys
from footfall.core.search_space import Entry, StepTable, to_m

log = logging.getLogger(__name__)


def keyframe_energy_bound(model: object, a_um: np.ndarray, b_um: np.ndarray, c_um: np.ndarray) -> np.ndarray:
    """Lower bound on each step's energy (J/kg), +inf where a placement is not supported."""
    a, b, c = to_m(a_um), to_m(b_um), to_m(c_um)
    body, sp = model.body, model.step
    ok3, z3, _ = model.support(np.stack([a, b, c]))
    h = body.ankle_height_m
    zz = np.where(ok3, z3, 0.0)
    p0, p1, p3 = (np.stack([x, z + h], axis=-1) for x, z in ((a, zz[0]), (b, zz[1]), (c, zz[2])))
    pelvis, _ = kf.key_pelvis_sz(p0, p1, p3, body=body, reach_fraction=sp.reach_fraction,
                                 heel_strike_fraction=sp.heel_strike_fraction, toe_off_fraction=sp.toe_off_fraction)
    st_hip, st_knee, _ = kf.stance_leg_angles(pelvis, p1, body=body)
    sw_hip, sw_knee, _ = leg_ik(pelvis[:, [0, 2, 3]], np.stack([p0, p3, p3], axis=1),
                                thigh_m=body.thigh_m, shank_m=body.shank_m)
    hip = kf.rotation_amount_rad(st_hip) + kf.rotation_amount_rad(sw_hip)
    knee = kf.rotation_amount_rad(st_knee) + kf.rotation_amount_rad(sw_knee)
    bound = step_energy_j_per_kg(c - b, zz[2] - zz[1], hip, knee, params=model.energy)
    return np.where(ok3.all(axis=0) & np.isfinite(bound), bound, np.inf)


def supports_lazy(model: object) -> bool:
    return all(hasattr(model, name) for name in ("body", "step", "energy", "support"))


def _bounds(table: StepTable, entries: list[Entry]) -> None:
    todo = [e for e in entries if e.bound is None]
    if not todo:
        return
    counts = [len(e.landing_um) for e in todo]
    aa = np.repeat([e.a_um for e in todo], counts).astype(np.int64)
    bb = np.repeat([e.b_um for e in todo], counts).astype(np.int64)
    cc = np.concatenate([e.landing_um for e in todo]) if todo else np.zeros(0, np.int64)
    try:
        lb = keyframe_energy_bound(table.model, aa, bb, cc) if len(cc) else np.zeros(0)
    except (TypeError, AttributeError, ValueError) as exc:     # the key-frame API moved on
        raise BoundBroken(f"key-frame bound unavailable: {exc}") from None
    start = 0
    for e, k in zip(todo, counts):
        e.bound = lb[start:start + k]
        start += k


class _Optimistic:
    """The horizon's layered graph over every step not known to be illegal.

    ``energy`` per layer is the true energy of evaluated legal steps and the bound elsewhere;
    ``known`` marks evaluated steps.  The states never change: a step found illegal gets
    energy +inf and drops out of every maximum.
    """

    def __init__(self, table: StepTable, lift_um: int, stance_um: int, horizon: int) -> None:
        self.table, self.horizon = table, horizon
        self.entries: list[list[Entry]] = []
        self.rows: list[np.ndarray] = []       # per layer: index into the concatenated options
        layers = []
        a = np.array([lift_um], dtype=np.int64)
        b = np.array([stance_um], dtype=np.int64)
        for depth in range(horizon):
            entries = [table.entry(int(x), int(y)) for x, y in zip(a.tolist(), b.tolist())]
            _bounds(table, entries)
            counts = np.array([len(e.landing_um) for e in entries])
            src = np.repeat(np.arange(len(entries)), counts)
            if len(src) == 0:
                break
            land = np.concatenate([e.landing_um for e in entries])
            energy = self._energy(entries)
            keep = np.flatnonzero(np.isfinite(energy))
            if len(keep) == 0:
                break
            src, land = src[keep], land[keep]
            stance = b[src]
            terminal = land >= table.goal_um
            dest = np.full(len(src), -1, dtype=np.int64)
            live = ~terminal
            uniq, inverse = np.unique(pair_keys(stance[live], land[live]), return_inverse=True)
            dest[live] = inverse
            order = np.flatnonzero(live)[np.argsort(inverse, kind="stable")]
            starts = np.searchsorted(dest[order], np.arange(len(uniq)))
            first = order[starts] if len(uniq) else np.zeros(0, np.int64)
            layers.append(Layer(src=src, land_um=land, gain_m=(land - stance) / 1e6, energy=energy[keep].copy(),
                                terminal=terminal, dest=dest, order=order, starts=starts,
                                next_a_um=stance[first], next_b_um=land[first]))
            self.entries.append(entries)
            self.rows.append(keep)
            a, b = layers[-1].next_a_um, layers[-1].next_b_um
            if len(a) == 0:
                break
        self.layers = layers

    @staticmethod
    def _energy(entries: list[Entry]) -> np.ndarray:
        known = np.concatenate([e.known for e in entries])
        legal = np.concatenate([e.legal for e in entries])
        true = np.concatenate([e.energy for e in entries])
        bound = np.concatenate([e.bound for e in entries])
        return np.where(known, np.where(legal, true, np.inf), bound)

    def refresh(self) -> None:
        for layer, entries, rows in zip(self.layers, self.entries, self.rows):
            layer.energy[:] = self._energy(entries)[rows]

    def known(self, i: int) -> np.ndarray:
        return np.concatenate([e.known for e in self.entries[i]])[self.rows[i]]

    def graph(self, *, known_only: bool) -> Graph:
        layers = []
        for i, layer in enumerate(self.layers):
            energy = np.where(self.known(i), layer.energy, np.inf) if known_only else layer.energy
            layers.append(Layer(**{**{f: getattr(layer, f) for f in Layer.__slots__}, "energy": energy}))
        return Graph(layers=tuple(layers), horizon=self.horizon, depth=len(layers),
                     has_final=len(layers) > 0, first_reasons=())

    def useful(self, lam: float) -> list[np.ndarray]:
        """Per layer, the steps on some configuration with optimistic sum(s - lam E) >= 0."""
        n, last = len(self.layers), self.horizon - 1
        w = [np.where(np.isfinite(l.energy), l.gain_m - lam * l.energy, -np.inf) for l in self.layers]
        pre = [np.zeros(1)]
        for i, layer in enumerate(self.layers[:-1]):
            ev = pre[i][layer.src] + w[i]
            nxt = np.full(len(layer.next_a_um), -np.inf)
            live = layer.dest >= 0
            np.maximum.at(nxt, layer.dest[live], ev[live])
            pre.append(nxt)
        suf_next = None
        out: list[np.ndarray] = [np.zeros(0, dtype=bool)] * n
        for i in range(n - 1, -1, -1):
            layer = self.layers[i]
            tail = w[i].copy()
            if i < last:
                inner = ~layer.terminal
                tail[inner] = (w[i][inner] + suf_next[layer.dest[inner]]) if suf_next is not None else -np.inf
            out[i] = pre[i][layer.src] + tail >= -1e-12
            suf = np.full(len(pre[i]), -np.inf)
            np.maximum.at(suf, layer.src, tail)
            suf_next = suf
        return out


# Thresholds as fractions of the optimistic optimum while no evaluated configuration exists:
# high first (few steps, likely the optimum's), lower only when nothing is left above.  Each
# model call costs about as much as 50 extra steps, so once there is an incumbent the threshold
# is the incumbent itself (one round usually ends the call).
_NO_INCUMBENT_FRACTIONS = (0.97, 0.9, 0.75, 0.5, 0.0)


def lazy_dinkelbach(table: StepTable, lift_um: int, stance_um: int, horizon: int, *,
                    max_rounds: int = 64) -> tuple[float, list[int], int] | None:
    """(efficiency, landings um, model rounds) of the optimum, or None when nothing is final.

    Raises ``BoundBroken`` when an evaluated step costs less than its bound.
    """
    opt = _Optimistic(table, lift_um, stance_um, horizon)
    if not opt.layers:
        return None
    rounds, level = 0, 0
    while rounds < max_rounds:
        found = dinkelbach(opt.graph(known_only=True))
        upper = dinkelbach(opt.graph(known_only=False))
        if upper is None:
            return None
        if found is not None:
            lam = found[0]
        elif level < len(_NO_INCUMBENT_FRACTIONS):
            lam = _NO_INCUMBENT_FRACTIONS[level] * upper[0]
        else:
            return None
        work = []
        for i, mask in enumerate(opt.useful(lam)):
            pick = mask & ~opt.known(i)
            if pick.any():
                work += _work(opt, i, np.flatnonzero(pick))
        if not work:
            if found is not None:
                return found[0], found[1], rounds
            level += 1
            continue
        rounds += 1
        table.evaluate_options(work)
        _check_bound(work)
        opt.refresh()
    found = dinkelbach(opt.graph(known_only=True))
    return None if found is None else (found[0], found[1], rounds)   # pragma: no cover - bounded rounds


def _work(opt: _Optimistic, i: int, rows: np.ndarray) -> list[tuple[Entry, np.ndarray]]:
    """(entry, option indices) of the given rows of layer i."""
    entries = opt.entries[i]
    counts = np.array([len(e.landing_um) for e in entries])
    offsets = np.concatenate([[0], np.cumsum(counts)])
    flat = opt.rows[i][rows]
    which = np.searchsorted(offsets, flat, side="right") - 1
    out = []
    for k in np.unique(which):
        out.append((entries[int(k)], flat[which == k] - offsets[k]))
    return out


class BoundBroken(RuntimeError):
    """An evaluated step cost less than the lazy search's lower bound (the model changed)."""


def _check_bound(work: list[tuple[Entry, np.ndarray]]) -> None:
    for e, idx in work:
        legal = e.legal[idx]
        if legal.any():
            true, lb = e.energy[idx][legal], e.bound[idx][legal]
            if (true < lb - 1e-9 * np.maximum(1.0, np.abs(true))).any():
                raise BoundBroken(f"step energy below its key-frame bound at stance {e.b_um} um")
