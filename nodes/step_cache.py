"""Step models shared per terrain profile, and their evaluations shared across walks.

The footstep planner builds one ``footfall.core.legality.StepModel`` per ground profile, not
per request: agents walking the same profile (a crowd on one scenario, requests repeated along
one path) share it, and with it what it has computed.  ``SharedStepModel`` is duck-typed as the
StepModel the search uses (``evaluate_many``, ``support``, ``candidate_positions``, and the
model's attributes) and remembers

- every step (lift-off, stance, landing) it evaluated, with all of ``StepBatch``'s fields: a
  later walk's search asks the model only for the steps no walk on this profile asked before
  (the receding horizon's first call from standing evaluates a few hundred steps; a walk's
  ``StepTable`` keeps them only for that walk);
- the terrain candidates and support scans of a span (the per-walk ``StepTable`` asks for them
  when it is made).

A step's result does not depend on which other steps share its model call (each row is
computed on its own; only the last bit of a float may differ, see tests/recording), so a walk
planned with the shared model is the walk a fresh model plans.  Single-step calls (the walk's
committed step, ``walk._footstep``) always go to the model itself, so a committed step carries
exactly what a fresh ``plan_walk`` reports for it.
"""

from __future__ import annotations

import dataclasses
import hashlib
from collections import OrderedDict

import numpy as np

from footfall.core.legality import StepBatch, StepModel

_FIELDS = tuple(f.name for f in dataclasses.fields(StepBatch))
MAX_STEPS_PER_MODEL = 200_000        # remembered steps per profile (about 400 bytes each)
MAX_STEPS_TOTAL = 500_000            # ... over all profiles: least recently used models go first


def profile_key(vertices_sz: np.ndarray) -> bytes:
    """A digest of a profile's (n, 2) vertices: equal profiles, equal keys."""
    v = np.ascontiguousarray(vertices_sz, dtype="<f8")
    return hashlib.blake2b(v.tobytes(), digest_size=16, person=str(v.shape).encode()[:16]).digest()


class SharedStepModel:
    """A StepModel that remembers its evaluations (see the module docstring)."""

    def __init__(self, model: StepModel) -> None:
        self.model = model
        self._rows: dict[tuple[float, float, float], int] = {}   # step -> row of the columns
        self._cols: dict[str, np.ndarray] = {}                     # StepBatch field -> (capacity, ...)
        self._n = 0
        self._candidates: dict[tuple[float, float], np.ndarray] = {}
        self._support: dict[bytes, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        self.calls = 0          # evaluate_many calls made of the model itself
        self.hits = 0           # steps answered from memory

    def __getattr__(self, name: str):       # profile, body, energy, step, compiled, ...
        if name == "model":
            raise AttributeError(name)
        return getattr(self.model, name)

    def __len__(self) -> int:
        """Steps remembered."""
        return len(self._rows)

    def evaluate_many(self, lift_off_s_m, stance_s_m, landing_s_m) -> StepBatch:
        a, b, c = np.broadcast_arrays(*(np.atleast_1d(np.asarray(x, dtype=np.float64))
                                        for x in (lift_off_s_m, stance_s_m, landing_s_m)))
        if a.size <= 1 or a.ndim != 1:
            self.calls += 1
            return self.model.evaluate_many(a, b, c)
        keys = list(zip(a.tolist(), b.tolist(), c.tolist()))
        rows = self._rows
        get = rows.get
        idx = [get(k, -1) for k in keys]
        missing = [i for i, r in enumerate(idx) if r < 0]
        if missing:
            self.calls += 1
            todo = np.asarray(missing)
            batch = self.model.evaluate_many(a[todo], b[todo], c[todo])
            if len(missing) == len(keys):
                self._remember([keys[i] for i in missing], batch)
                return batch
            if not self._remember([keys[i] for i in missing], batch):
                return _merge(self._cols, idx, missing, batch)     # memory full: this call only
            idx = [get(k) for k in keys]
        self.hits += len(keys) - len(missing)
        sel = np.asarray(idx, dtype=np.int64)
        return StepBatch(**{name: col[sel] for name, col in self._cols.items()})

    def _remember(self, keys: list, batch: StepBatch) -> bool:
        """Store a batch's rows (the first time a step is seen); False when memory is full."""
        k = len(keys)
        if self._n + k > MAX_STEPS_PER_MODEL:
            return False
        if not self._cols:
            self._cols = {name: np.empty((max(1024, 2 * k),) + np.shape(getattr(batch, name))[1:],
                                         dtype=np.asarray(getattr(batch, name)).dtype) for name in _FIELDS}
        cap = len(next(iter(self._cols.values())))
        if self._n + k > cap:
            size = max(2 * cap, self._n + k)
            for name, col in self._cols.items():
                grown = np.empty((size,) + col.shape[1:], dtype=col.dtype)
                grown[:self._n] = col[:self._n]
                self._cols[name] = grown
        for name, col in self._cols.items():
            col[self._n:self._n + k] = getattr(batch, name)
        rows = self._rows
        for j, key in enumerate(keys):
            if key not in rows:           # a call may name one step twice: the first row wins
                rows[key] = self._n + j
        self._n += k
        return True

    def support(self, s_m):
        s = np.asarray(s_m, dtype=np.float64)
        key = s.tobytes() + str(s.shape).encode()
        hit = self._support.get(key)
        if hit is None:
            hit = self.model.support(s)
            if len(self._support) < 256:
                self._support[key] = hit
        return tuple(x.copy() for x in hit)

    def candidate_positions(self, s_from_m: float, s_to_m: float) -> np.ndarray:
        key = (float(s_from_m), float(s_to_m))
        hit = self._candidates.get(key)
        if hit is None:
            hit = np.asarray(self.model.candidate_positions(*key))
            if len(self._candidates) < 256:
                self._candidates[key] = hit
        return hit.copy()


def _merge(cols: dict, idx: list[int], missing: list[int], batch: StepBatch) -> StepBatch:
    """Remembered rows and a fresh batch's rows (the steps at ``missing``), in call order."""
    pos = {i: j for j, i in enumerate(missing)}
    out = {}
    for name, col in cols.items():
        fresh = getattr(batch, name)
        out[name] = np.stack([fresh[pos[i]] if i in pos else col[r] for i, r in enumerate(idx)])
    return StepBatch(**out)


class ModelCache:
    """One SharedStepModel per (profile, body, settings), the least recently used dropped first
    when there are more than ``max_models`` or they remember more than ``max_steps`` steps."""

    def __init__(self, *, max_models: int = 32, max_steps: int = MAX_STEPS_TOTAL) -> None:
        self.max_models, self.max_steps = max_models, max_steps
        self._models: OrderedDict[bytes, SharedStepModel] = OrderedDict()
        self.built = 0

    def get(self, profile, body, *, energy, step) -> SharedStepModel:
        key = profile_key(profile.vertices_sz) + repr((body, energy, step)).encode()
        model = self._models.get(key)
        if model is None:
            model = SharedStepModel(StepModel(profile, body, energy=energy, step=step))
            self._models[key] = model
            self.built += 1
        else:
            self._models.move_to_end(key)
        while len(self._models) > 1 and (len(self._models) > self.max_models or
                                         sum(len(m) for m in self._models.values()) > self.max_steps):
            self._models.popitem(last=False)        # never the model just asked for (the last)
        return model
