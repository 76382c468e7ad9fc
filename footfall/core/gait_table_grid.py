"""The push-off searches over the roll grid, many back feet at once, numpy's bits at a fraction of the rolls.

Each step's back foot is rolled about its ball by the angles of ``gait_table.roll_grid`` (137 by default)
(paper §5.1's push-off; gait_keys_pushoff.py): K3 is the roll of least toe-off cost
(``toe_off_cost``), the level K2 and the Table-1 heel-strike pitch the first roll that fits.
Evaluated on every roll (as gait_table_steps.step_keys did), the IK over (steps, rolls) was most
of a table's time.  Here the compiled filters of footfall/core/gait_table_jit.py rule rolls out
with margins far above rounding, numpy evaluates only the rest, with the same functions
(``toe_off_cost``, ``leg_ik``) and so the same bits per roll, and a step whose filter cannot
decide (no roll surely costs less than the limit, a fit test left uncertain) is evaluated on
the whole grid as before.  The answers are the full grid's: the same argmin (first of equal
minima) and the same first fit.

``RollRows`` shares the rolled offsets among steps whose back feet have the same pitch (on
level ground, nearly all): ``cos``/``sin`` of (rows, rolls) instead of (steps, rolls).
"""

from __future__ import annotations

import numpy as np

from footfall.core.body import Body
from footfall.core.gait_keys_pushoff import K2_ANKLE_MARGIN_RAD, toe_off_cost
from footfall.core.gait_table import roll_grid, roll_offsets_sz
from footfall.core.gait_table_jit import first_fits, segment_argmin, toe_off_mask
from footfall.core.ik import leg_ik

__all__ = ["RollRows", "toe_off_choice", "first_fit", "warm_kernels"]

TOE_OFF_LIMIT_RAD = 0.01     # rolls whose toe-off cost surely exceeds this are not evaluated
_CAP = 6                     # uncertain rolls kept per step by the fit filter before the full grid
_TOE_OFF_CAP = 32            # rolls kept per step by the toe-off filter before the full grid
_FEW = 24                    # fewer steps than this: the whole grid costs less than filtering (a stream's rebuild)


class RollRows:
    """The roll grid of back feet with pitches ``pitch`` (m,): one row per distinct pitch (by its
    bits) of pitches (u, g) = pitch + _ROLL_GRID and the rolled ankle's offsets from the toe
    tip dx, dz (u, g) (gait_table.roll_offsets_sz, as Placement.rolled); ``row_of`` (m,)."""

    __slots__ = ("pitch", "dx", "dz", "row_of")

    def __init__(self, pitch: np.ndarray, body: Body) -> None:
        pitch = np.ascontiguousarray(pitch, dtype=np.float64)
        _, first, inverse = np.unique(pitch.view(np.int64), return_index=True, return_inverse=True)
        self.pitch = pitch[first][:, None] + roll_grid(body)
        self.dx, self.dz = roll_offsets_sz(self.pitch, pitch[first][:, None], body)
        self.row_of = inverse.reshape(-1).astype(np.int64)

    def ankle(self, q: np.ndarray, j: np.ndarray, toe: np.ndarray) -> np.ndarray:
        """Rolled ankles (c, 2) of steps ``q`` (toes ``toe`` (c, 2)) at rolls ``j``."""
        r = self.row_of[q]
        return np.stack([toe[:, 0] - self.dx[r, j], toe[:, 1] - self.dz[r, j]], axis=-1)


def _full_toe_off(rolls: RollRows, q: np.ndarray, toe: np.ndarray, pelvis: np.ndarray, reach: float, body: Body,
                  params):
    r = rolls.row_of[q]
    ankle = np.stack([toe[:, 0, None] - rolls.dx[r], toe[:, 1, None] - rolls.dz[r]], axis=-1)
    z, angle, cost = toe_off_cost(rolls.pitch[r], ankle, pelvis, reach, body, params)
    j = np.argmin(cost, axis=1)
    m = np.arange(len(q))
    return j, z[m, j], angle[m, j]


def toe_off_choice(rolls: RollRows, toe: np.ndarray, pelvis: np.ndarray, reach: float, body: Body, params):
    """K3's roll of each step (gait_keys_pushoff._push_offs): argmin over the grid of
    ``toe_off_cost`` for back feet with toes ``toe`` (m, 2) under pelvis ``pelvis`` (m, 2).
    Returns the roll index (m,), the pelvis height and the ankle angle there (m,)."""
    m = len(toe)
    if not m:
        return np.zeros(0, dtype=np.int64), np.zeros(0), np.zeros(0)
    if m < _FEW:
        return _full_toe_off(rolls, np.arange(m), toe, pelvis, reach, body, params)
    toe, pelvis = np.ascontiguousarray(toe), np.ascontiguousarray(pelvis)
    psi = rolls.pitch - params.toe_off_ankle_rad
    keep, count = np.empty((m, _TOE_OFF_CAP), dtype=np.int64), np.empty(m, dtype=np.int64)
    l1, l2 = body.thigh_m, body.shank_m
    toe_off_mask(rolls.row_of, rolls.dx, rolls.dz, np.cos(psi), np.sin(psi), toe, pelvis, float(reach),
                 TOE_OFF_LIMIT_RAD, l1, l2, abs(l1 - l2) + 1e-12, l1 + l2, keep, count)
    kept = np.minimum(count, _TOE_OFF_CAP)
    q = np.repeat(np.arange(m), kept)
    j = keep[np.arange(_TOE_OFF_CAP) < kept[:, None]]
    z, angle, cost = toe_off_cost(rolls.pitch[rolls.row_of[q], j][:, None], rolls.ankle(q, j, toe[q])[:, None, :],
                                  pelvis[q], reach, body, params)
    z, angle, cost = z[:, 0], angle[:, 0], cost[:, 0]
    best = segment_argmin(q, cost, m)
    ok = best >= 0
    ok[ok] = cost[best[ok]] < TOE_OFF_LIMIT_RAD        # then every roll left out costs more
    ok[q[np.isnan(cost)]] = False
    ok[count > _TOE_OFF_CAP] = False
    out_j, out_z, out_angle = np.empty(m, dtype=np.int64), np.empty(m), np.empty(m)
    out_j[ok], out_z[ok], out_angle[ok] = j[best[ok]], z[best[ok]], angle[best[ok]]
    rest = np.nonzero(~ok)[0]
    if len(rest):
        out_j[rest], out_z[rest], out_angle[rest] = _full_toe_off(rolls, rest, toe[rest], pelvis[rest], reach, body,
                                                                  params)
    return out_j, out_z, out_angle


def _fits(rolls: RollRows, q, j, toe, hips, level: bool, nominal, body: Body, params) -> np.ndarray:
    """The exact fit test (gait_table_steps.step_keys) of steps ``q`` at rolls ``j``: (c,) or (c, g)."""
    r = rolls.row_of[q]
    if j is None:                                    # the whole grid
        pitch = rolls.pitch[r]
        ankle = np.stack([toe[:, 0, None] - rolls.dx[r], toe[:, 1, None] - rolls.dz[r]], axis=-1)
        hips = np.broadcast_to(hips[:, None, :], ankle.shape)
        nominal = nominal[:, None]
    else:
        pitch = rolls.pitch[r, j]
        ankle = rolls.ankle(q, j, toe)
    hip, knee, ok = leg_ik(hips, ankle, thigh_m=body.thigh_m, shank_m=body.shank_m)
    if level:
        return (ok & (knee >= params.level_push_off.back_knee_rad)
                & (pitch - (hip - knee) <= body.ankle_max_rad - K2_ANKLE_MARGIN_RAD) & (hip >= body.hip_min_rad + 0.05))
    return ok & (pitch - (hip - knee) <= body.ankle_max_rad - K2_ANKLE_MARGIN_RAD) & (pitch <= nominal + 1e-12)


def first_fit(rolls: RollRows, q: np.ndarray, toe: np.ndarray, hips: np.ndarray, *, level: bool,
              nominal: np.ndarray | None, body: Body, params) -> tuple[np.ndarray, np.ndarray]:
    """The first roll (grid order) of steps ``q`` (toes ``toe``, pelvis ``hips`` (c, 2)) that
    passes the level K2 test (``level``) or the Table-1 heel-strike test (pitch at most
    ``nominal`` (c,)): (found (c,), roll index (c,), 0 where none)."""
    c = len(q)
    found, out = np.zeros(c, dtype=bool), np.zeros(c, dtype=np.int64)
    if not c:
        return found, out
    toe, hips = np.ascontiguousarray(toe), np.ascontiguousarray(hips)
    nominal = np.zeros(c) if nominal is None else np.ascontiguousarray(nominal, dtype=np.float64)
    if c < _FEW:
        good = _fits(rolls, q, None, toe, hips, level, nominal, body, params)
        return good.any(axis=1), np.argmax(good, axis=1)
    maybe = np.zeros((c, _CAP), dtype=np.int64)
    count, complete = np.zeros(c, dtype=np.int64), np.zeros(c, dtype=np.bool_)
    l1, l2 = body.thigh_m, body.shank_m
    sub = rolls.row_of[q]
    first_fits(sub, rolls.pitch, rolls.dx, rolls.dz, toe, hips, nominal, level, l1, l2, abs(l1 - l2), l1 + l2,
               body.ankle_max_rad - K2_ANKLE_MARGIN_RAD, params.level_push_off.back_knee_rad, body.hip_min_rad + 0.05,
               _CAP, maybe, count, complete)
    open_ = np.arange(c)
    for k in range(_CAP):                            # the uncertain rolls in grid order, exactly
        sel = open_[count[open_] > k]
        if not len(sel):
            break
        jj = maybe[sel, k]
        good = _fits(rolls, q[sel], jj, toe[sel], hips[sel], level, nominal[sel], body, params)
        found[sel[good]], out[sel[good]] = True, jj[good]
        open_ = np.setdiff1d(open_, sel[good], assume_unique=True)
    full = open_[~complete[open_]]                  # the filter could not decide: the whole grid
    if len(full):
        good = _fits(rolls, q[full], None, toe[full], hips[full], level, nominal[full], body, params)
        found[full], out[full] = good.any(axis=1), np.argmax(good, axis=1)
    return found, out


def warm_kernels(body: Body, params) -> None:
    """Compile (or load) the roll filters now: walks of fewer than ``_FEW`` steps never call them,
    so a short warm-up walk would leave them to compile in the first long batch."""
    m = _FEW
    rolls = RollRows(np.zeros(m), body)
    toe = np.stack([np.linspace(0.0, 1.0, m), np.zeros(m)], axis=-1)
    pelvis = toe + np.array([0.3, 0.85])
    j, _, _ = toe_off_choice(rolls, toe, pelvis, body.leg_m - params.reach_margin_m, body, params)
    for level in (True, False):
        first_fit(rolls, np.arange(m), toe, pelvis, level=level, nominal=None if level else rolls.pitch[0, j],
                  body=body, params=params)
