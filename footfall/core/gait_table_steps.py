"""The phase-table rows of many steps at once: every step that another step follows (paper §5.1).

``footfall.core.gait_keys.build_table`` builds the walk's start and the last step's stance foot
and end one at a time (dicts, ``_row``); every step's rows are built here as arrays over steps:
the key poses (K1, K2, K3), the push-offs (K3 and the heel-strike roll over the roll grid,
gait_keys_pushoff.py) and the rows' columns (T3, T1, T2 of each step, interleaved), by the same
rules as the one-step path (``build_table(vectorised=False)``; tests/core/test_gait_keys.py
compares both on every scenario).  A step's rows depend on the previous step only through its toe-off pose, roll and
pelvis yaw, which are known from the placements before any row is made, so nothing here loops
over steps except the bookkeeping of which placement each foot stands on.
"""

from __future__ import annotations

import numpy as np

from footfall.core import turning
from footfall.core.body import Body
from footfall.core.gait_table import (_LEG_DEFAULTS, EASE_LINEAR, FIXED, SWING, Placement, heel_strike_pose,
                                      heel_strike_weight, swing_knee_lift_m)
from footfall.core.ik import leg_ik
from footfall.core.gait_keys_pushoff import heel_up_weight, level_k3_share, level_t2_exponent
from footfall.core.gait_table_grid import RollRows, first_fit, toe_off_choice
from footfall.core import gait_table_jit as jit
from footfall.core.gait_table_jit import fill_legs
from footfall.core.gait_table_store import _leg_store, _placed

__all__ = ["Places", "StepKeys", "step_keys", "last_step_keys", "middle_columns", "middle_rows", "set_leg", "levels_of",
           "step_times"]



# Each leg column's default as fill_legs' one-row source (1, P).
_DEFAULT_SOURCES = {name: np.asarray(d, dtype=np.float64).reshape(1, -1) for name, d in _LEG_DEFAULTS.items()}


class Places:
    """The placements of a walk as arrays over placement index k (footfall.core.gait_table.Placement)."""

    __slots__ = ("s", "pitch", "xy", "yaw", "ankle", "toe", "touch", "objects", "heel_down")

    def __init__(self, places: list[Placement], body: Body) -> None:
        self.objects = places
        self.s = np.array([p.s for p in places])
        self.pitch = np.array([p.pitch for p in places])
        self.xy = np.array([p.xy for p in places], dtype=np.float64).reshape(-1, 2)
        self.yaw = np.array([p.yaw for p in places])
        # Placement.ankle_sz: the flat ankle unless the foot was tipped or seated.
        ground = np.array([p.ground_z for p in places])
        self.ankle = np.stack([self.s, ground + body.ankle_height_m / np.cos(self.pitch)], axis=-1)
        for k, p in enumerate(places):
            if p.ankle is not None:
                self.ankle[k] = p.ankle
        self.toe = np.array([p.toe_sz(body) for p in places], dtype=np.float64).reshape(-1, 2)
        # (A foot seated higher by _seat touches the ground its yawed toe meets.)
        self.touch = self.toe[:, 1] - np.array([p.toe_ground_z + p.seat_lift for p in places]) <= 5e-4
        # (the heel rests on the ground, neither tipped over a break nor seated: place_feet)
        self.heel_down = np.array([p.heel_down for p in places], dtype=bool)

    @classmethod
    def from_arrays(cls, s, pitch, xy, yaw, ankle, toe, toe_ground, seat_lift, heel_down) -> "Places":
        """The same arrays made from those of the placements (gait_keys_place.PlacedFeet)."""
        pl = cls.__new__(cls)
        pl.objects, pl.s, pl.pitch, pl.xy, pl.yaw, pl.ankle, pl.toe = None, s, pitch, xy, yaw, ankle, toe
        pl.touch = toe[:, 1] - (toe_ground + seat_lift) <= 5e-4
        pl.heel_down = heel_down
        return pl


def _height_for(anchor: np.ndarray, s: np.ndarray, radius) -> np.ndarray:
    """gait_table._height_for over arrays: anchor (m, 2), s (m,), radius scalar or (m,)."""
    ds = np.minimum(np.abs(s - anchor[:, 0]), radius)
    return anchor[:, 1] + np.sqrt(radius * radius - ds * ds)


def _reach(knee_rad, body: Body):
    return np.sqrt(body.thigh_m**2 + body.shank_m**2 + 2 * body.thigh_m * body.shank_m * np.cos(knee_rad))


def _knee_for_reach(r: np.ndarray, body: Body) -> np.ndarray:
    l1, l2 = body.thigh_m, body.shank_m
    return np.arccos(np.clip((r * r - l1 * l1 - l2 * l2) / (2 * l1 * l2), -1.0, 1.0))


class StepKeys:
    """Key poses and push-offs of steps ``i`` (m,), all with another step after them."""

    __slots__ = ("i", "side", "lift", "stance", "land", "ctrl", "dur", "rise", "a_st", "b_land", "k2_time",
                 "k2", "k3", "touch", "pitch2", "pitch3", "ankle3", "angle3", "pivot", "lam", "level", "p_hs", "a_hs",
                 "up")


def step_keys(steps, idx: np.ndarray, lift: np.ndarray, stance: np.ndarray, land: np.ndarray, side: np.ndarray,
              pl: Places, durations: np.ndarray, body: Body, params, levels_of, *, ctrl: np.ndarray | None = None,
              rise: np.ndarray | None = None) -> StepKeys:
    """K2, K3 and the push-offs of the steps ``idx`` (placement indices ``lift``, ``stance``,
    ``land`` and ``side`` per step), as ``gait_keys._keys_ahead`` and the per-step pass make them.

    ``levels_of(stance, land)``: the level weights (m,) (gait_keys_pushoff.level_weight)."""
    k = StepKeys()
    k.i, k.side, k.lift, k.stance, k.land = idx, side, lift, stance, land
    # (one np.array, not np.stack: its per-array expand costs ~0.3 us a step; ``ctrl`` (m, 4, 2)
    # and ``rise`` (m,): the same, gathered by the caller)
    k.ctrl = ctrl if ctrl is not None else np.array([steps[i].swing_control_points_sz for i in idx.tolist()],
                                                    dtype=np.float64).reshape(-1, 4, 2)
    k.dur = durations[idx]
    k.rise = rise if rise is not None else np.array([float(steps[i].rise_m) for i in idx.tolist()])
    d_hs, d_load = _reach(params.knee_heel_strike_rad, body), _reach(params.knee_loading_rad, body)
    d_max = body.leg_m - params.reach_margin_m
    a_st, b_land = pl.ankle[stance], pl.ankle[land]
    k.a_st, k.b_land = a_st, b_land
    length = b_land[:, 0] - a_st[:, 0]
    # K2 (gait_keys._keys_ahead): heel strike, the front knee bent after a long swing descent.
    k2 = np.empty((len(idx), 2))
    k2[:, 0] = a_st[:, 0] + np.minimum(params.heel_strike_fraction * length, params.back_offset_max_leg * body.leg_m)
    drop = np.maximum(k.ctrl[:, 1, 1], k.ctrl[:, 2, 1]) - k.ctrl[:, 3, 1]
    down = np.clip((drop - params.bent_landing_from_m) / params.bent_landing_span_m, 0.0, 1.0)
    d_hs_i = np.where(down == 0.0, d_hs, _reach(params.knee_heel_strike_rad
                                                + down * (params.knee_step_down_rad - params.knee_heel_strike_rad), body))
    k.touch = pl.touch[stance]
    # Level ground (gait_keys_pushoff._level_keys): K2 further ahead, the back heel up already.
    lam = np.where(k.touch, levels_of(stance, land), 0.0)
    s = k2[:, 0] + lam * (a_st[:, 0] + params.level_push_off.k2_fraction * length - k2[:, 0])
    # The front foot strikes heel first (toe up): the K2 heights are those of that ankle.
    weight = heel_strike_weight(k.ctrl[:, 0, 1], k.ctrl[:, 3, 1], pl.heel_down[land], params)
    k.p_hs, k.a_hs = heel_strike_pose(b_land, pl.pitch[land], np.where(lam > 0.0, s, k2[:, 0]),
                                      np.broadcast_to(d_hs_i, (len(idx),)).astype(np.float64), weight, body, params)
    k2[:, 1] = np.minimum(_height_for(k.a_hs, k2[:, 0], d_hs_i), _height_for(a_st, k2[:, 0], d_hs))
    k.k2_time = k2                                   # the K2 that K1 is timed from
    front, back = _height_for(k.a_hs, s, d_hs_i), _height_for(a_st, s, d_hs)
    k2_level = np.stack([s, front - (1.0 - lam) * np.maximum(0.0, front - back)], axis=-1)
    # Each back foot rolled about its ball over the roll grid (Placement.rolled): K3 and the
    # Table-1 heel-strike pitch (gait_keys_pushoff._push_offs), every step at once, on the
    # rolls that can matter (footfall/core/gait_table_grid.py: the full grid's answers).
    rolls = RollRows(pl.pitch[stance], body)
    toe = pl.toe[stance]
    m = np.arange(len(idx))
    back_pitch = pl.pitch[stance]
    # The level K2 first (it does not depend on K3): where it is found, the Table-1 heel-strike
    # pitch is not needed: the least roll that fits (the first in grid order).
    k.level = np.zeros(len(idx), dtype=bool)
    jl = np.zeros(len(idx), dtype=np.int64)
    lv = np.nonzero(lam > 0.0)[0]
    k.level[lv], jl[lv] = first_fit(rolls, lv, toe[lv], k2_level[lv], level=True, nominal=None, body=body,
                                    params=params)
    # K3, further ahead on level ground where the back heel is up at K2 (gait_keys._keys_ahead).
    k.up = np.where(k.level, heel_up_weight(rolls.pitch[rolls.row_of, jl] - back_pitch, params.level_push_off), 0.0)
    share = level_k3_share(params.toe_off_fraction, np.where(k.level, lam, 0.0), k.up, params.level_push_off)
    k3 = np.empty((len(idx), 2))
    k3[:, 0] = a_st[:, 0] + np.maximum(share * length, k2[:, 0] - a_st[:, 0])
    k3[:, 1] = _height_for(b_land, k3[:, 0], d_load)
    j, z3, angle3 = toe_off_choice(rolls, toe, k3, d_max, body, params)
    pitch3 = rolls.pitch[rolls.row_of, j]
    nominal = back_pitch + params.heel_strike_roll_share * (pitch3 - back_pitch)
    rest = np.nonzero(~k.level)[0]
    fits, jr = first_fit(rolls, rest, toe[rest], k2[rest], level=False, nominal=nominal[rest], body=body,
                         params=params)
    pitch2 = nominal.copy()
    pitch2[rest] = np.where(fits, rolls.pitch[rolls.row_of[rest], jr], nominal[rest])
    ankle_j, ankle_jl = rolls.ankle(m, j, toe), rolls.ankle(m, jl, toe)
    k.lam = np.where(k.level, lam, 0.0)
    k.k2 = np.where(k.level[:, None], k2_level, k2)
    k.pivot = np.where(k.level[:, None], a_st + lam[:, None] * (ankle_jl - a_st), a_st)
    pitch2 = np.where(k.level, rolls.pitch[rolls.row_of, jl], pitch2)
    # A toe that does not touch (a foot on a convex break): no push-off; the double support moves
    # the pelvis a quarter as far, within reach of the flat back leg.
    k3_flat = np.empty_like(k3)
    k3_flat[:, 0] = k.k2[:, 0] + 0.25 * (k3[:, 0] - k.k2[:, 0])
    k3_flat[:, 1] = np.minimum(_height_for(b_land, k3_flat[:, 0], d_load), _height_for(a_st, k3_flat[:, 0], d_max))
    hip3, knee3, _ = leg_ik(k3_flat, a_st, thigh_m=body.thigh_m, shank_m=body.shank_m)
    t = k.touch
    k.k3 = np.where(t[:, None], np.stack([k3[:, 0], z3], axis=-1), k3_flat)
    k.pitch3 = np.where(t, pitch3, back_pitch)
    k.ankle3 = np.where(t[:, None], ankle_j, a_st)
    k.angle3 = np.where(t, angle3, back_pitch - (hip3 - knee3))
    k.pitch2 = np.where(t, pitch2, back_pitch)
    return k


def last_step_keys(k: StepKeys, q: int) -> tuple:
    """``gait_keys._keys_ahead``'s result for step ``q`` of ``k`` when it is its walk's last (no
    step follows: no K3, no push-off): its K2 (the Table-1 one, and the level one where found),
    and the landing foot at heel strike, taken from the keys made with the other steps' (the
    same operations on the same inputs, element by element, so the same bits)."""
    i = int(k.i[q])
    levels = {i: (k.k2[q], float(k.pitch2[q]), k.pivot[q], float(k.lam[q]))} if k.level[q] else {}
    return [k.k2_time[q]], [None], {}, levels, [(float(k.p_hs[q]), k.a_hs[q])]


def _bezier(ctrl: np.ndarray, b: np.ndarray) -> np.ndarray:
    u = (1.0 - b)[:, None]
    b = b[:, None]
    return u**3 * ctrl[:, 0] + 3 * u * u * b * ctrl[:, 1] + 3 * u * b * b * ctrl[:, 2] + b**3 * ctrl[:, 3]


def _after(first: np.ndarray, values: np.ndarray, starts: np.ndarray) -> np.ndarray:
    """``values`` (n, ...) moved one step on: each step gets its predecessor's, the first step of
    each walk (``starts``) its ``first`` (walks, ...)."""
    out = np.empty_like(values)
    out[1:] = values[:-1]
    out[starts] = first
    return out


def middle_columns(k: StepKeys, pl: Places, *, t0, k3_first: np.ndarray, roll_first: tuple, yaw_first,
                   body: Body, params, starts: np.ndarray | None = None,
                   rows_at: tuple[np.ndarray, int] | None = None) -> tuple[dict, dict]:
    """The T3, T1, T2 rows of the steps of ``k`` (interleaved, 3 per step) as PhaseTable columns,
    and per step the times and the state after it (for the snapshots and the next steps).  The
    caller drops the T2 row of a last step and puts its own stance foot into its T1 row.

    ``k3_first``, ``roll_first`` = (pitch, ankle (2,), ankle angle), ``yaw_first``: the toe-off
    pose, the lifted foot's roll and the pelvis yaw where the first of these steps starts, at
    time ``t0``.  Many walks at once (footfall/core/gait_tables_many.py): ``starts`` (walks,)
    the index of each walk's first step in ``k``, and per walk ``t0``, ``k3_first`` (walks, 2),
    ``roll_first`` ((walks,), (walks, 2), (walks,)) and ``yaw_first``."""
    n = len(k.i)
    t1, t2, t3 = k.dur[:, 0], k.dur[:, 1], k.dur[:, 2]
    if starts is None:
        starts, t0, yaw_first = np.zeros(1, dtype=np.int64), [t0], [yaw_first]
        k3_first, roll_first = np.asarray(k3_first, dtype=np.float64)[None], (
            [roll_first[0]], np.asarray(roll_first[1], dtype=np.float64)[None], [roll_first[2]])
    # The previous step's toe-off pose, roll and yaw (each walk's first step's from the caller).
    k3 = _after(k3_first, k.k3, starts)
    roll_pitch = _after(roll_first[0], k.pitch3, starts)
    roll_ankle = _after(roll_first[1], k.ankle3, starts)
    roll_angle = _after(roll_first[2], k.angle3, starts)
    st_yaw, lift_yaw, land_yaw = pl.yaw[k.stance], pl.yaw[k.lift], pl.yaw[k.land]
    yaw_k1 = 0.5 * (st_yaw + 0.5 * (lift_yaw + land_yaw))
    yaw_k2 = 0.5 * (st_yaw + land_yaw)
    yaw_prev = _after(yaw_first, yaw_k2, starts)
    # K1: mid-swing, between K3 and K2 in proportion to time; within reach of the swing ankle.
    tau = t3 / (t3 + t1)
    b_k1 = tau * tau * (3.0 - 2.0 * tau)
    k1 = np.empty((n, 2))
    k1[:, 0] = k3[:, 0] + b_k1 * (k.k2_time[:, 0] - k3[:, 0])
    k1[:, 1] = np.minimum(_height_for(k.a_st, k1[:, 0], _reach(params.knee_midstance_rad, body)),
                          _height_for(_bezier(k.ctrl, b_k1), k1[:, 0], body.leg_m - params.reach_margin_m))
    # Times added up in the per-step pass's order (its rows and these are then the same floats).
    start, k1_s, final_s, end = step_times(t3, t1, t2, starts, t0)
    # Rows: T3 (lift-off to K1), T1 (K1 to heel strike), T2 (double support to toe-off).
    rows = {"t0": np.stack([start, k1_s, final_s], axis=1),
            "dur": np.stack([t3, t1, t2], axis=1),
            "ease": np.full((n, 3), float(EASE_LINEAR)),
            "phase": np.tile([3.0, 1.0, 2.0], (n, 1)),
            "step": np.repeat(k.i[:, None].astype(np.float64), 3, axis=1),
            "pivot": np.stack([k.a_st, k.pivot, k.a_hs], axis=1),
            "yaw": np.stack([np.stack([yaw_prev, yaw_k1], -1), np.stack([yaw_k1, yaw_k2], -1),
                             np.stack([yaw_k2, yaw_k2], -1)], axis=1),
            "lower": np.zeros((n, 3, 3))}
    k0s = np.stack([k3, k1, k.k2], axis=1)
    k1s = np.stack([k1, k.k2, k.k3], axis=1)
    piv = rows["pivot"]
    rows["r"] = np.stack([_knee_for_reach(np.hypot(*(k0s - piv).transpose(2, 0, 1)), body),
                          _knee_for_reach(np.hypot(*(k1s - piv).transpose(2, 0, 1)), body)], axis=-1)
    rows["th"] = np.stack([np.arctan2(k0s[..., 0] - piv[..., 0], k0s[..., 1] - piv[..., 1]),
                           np.arctan2(k1s[..., 0] - piv[..., 0], k1s[..., 1] - piv[..., 1])], axis=-1)
    # The swinging leg (T3, T1) and the stance foot; in T2 the landed foot and the stance foot.
    swing = _swing_legs(k, pl, roll_pitch, roll_ankle, roll_angle, tau, b_k1, k1, body, params)
    flat_st, flat_land = _fixed(pl, k.stance), _fixed(pl, k.land)
    st_t1, st_t2 = _fixed(pl, k.stance), _fixed(pl, k.stance)
    t = k.touch
    lam = k.lam
    # gait_keys_pushoff._roll_exponent and level_rise_law over arrays
    w = np.minimum(1.0, np.abs(k.rise) / params.full_rise_m)
    exp_old = 1.0 + (1.0 - w) * (params.roll_exponent - 1.0)
    old_start = (1.0 - w) * (1.0 - params.heel_rise_t1)
    lstart = old_start + lam * (1.0 - params.level_push_off.heel_rise_t1 - old_start)
    lexp = exp_old + lam * (params.level_push_off.roll_exponent - exp_old)
    st_t1["pitch1"] = np.where(t, k.pitch2, st_t1["pitch0"])
    st_t1["roll_exp"] = np.where(t, np.where(lam > 0.0, lexp, exp_old), 1.0)
    st_t1["roll_u0"] = np.zeros(n)
    later = t & np.where(lam > 0.0, lstart > 0.0, old_start > 0.0)
    st_t2["pitch0"] = np.where(t, k.pitch2, st_t2["pitch0"])
    st_t2["pitch1"] = np.where(t, k.pitch3, st_t2["pitch1"])
    st_t2["roll_exp"] = np.where(t, level_t2_exponent(lam, k.up, params.level_push_off), 1.0)
    reach_start = np.hypot(k3[:, 0] - roll_ankle[:, 0], k3[:, 1] - roll_ankle[:, 1])
    t3_swing = {**swing[0], "reach_start": reach_start, "reach_shift": (k.i == 0).astype(np.float64)}
    # The landed foot in T2: down about its heel from its heel-strike pitch (gait_keys._landed_leg).
    rocks = k.p_hs != pl.pitch[k.land]
    flat_land["pitch0"] = np.where(rocks, k.p_hs, flat_land["pitch0"])
    flat_land["heel_pivot"] = rocks.astype(np.float64)
    legs = [(t3_swing, flat_st), (swing[1], st_t1), (flat_land, st_t2)]
    # Leg columns (rows, [left, right], ...): the moving leg is the step's side, the other the rest;
    # a column neither sets keeps its default.
    # (``rows_at`` = (dst (n, 3), total): the rows go to rows dst of columns of ``total`` rows.)
    cols = {}
    for name, v in rows.items():
        cols[name] = _placed(v, rows_at)
    dst, total = rows_at if rows_at is not None else (3 * np.arange(n)[:, None] + np.arange(3), 3 * n)
    left = k.side == 1
    # All leg columns in one allocation (views of it): one large block is faulted in by the
    # kernel as huge pages where it can (numpy madvises arrays >= 4 MiB), 25 small ones by 4 KiB.
    store = _leg_store(total * 2 * sum(d.shape[1] for d in _DEFAULT_SOURCES.values()))
    at = 0
    for name, default in _DEFAULT_SOURCES.items():
        size = default.shape[1]
        out = store[at:at + total * 2 * size].reshape(total, 2, size)     # (rows no step's: the caller's)
        at += total * 2 * size
        sources = [default if name not in leg else np.ascontiguousarray(leg[name], dtype=np.float64).reshape(n, size)
                   for pair in legs for leg in pair]
        fill_legs(out, dst, left, *sources)
        cols[name] = out.reshape((total, 2) + np.shape(_LEG_DEFAULTS[name]))
    out = {"start": start, "k1_s": k1_s, "final_s": final_s, "end": end,
           "yaw_k2": yaw_k2, "later": later, "k1": k1, "st_t1_u0": st_t1["roll_u0"]}
    return cols, out


def step_times(t3: np.ndarray, t1: np.ndarray, t2: np.ndarray, starts: np.ndarray, t0) -> tuple:
    """Each step's lift-off, K1, heel strike and end (n,) from its phase durations (n,), added
    up one at a time in walking order from each walk's ``t0`` at its first step ``starts``
    (the per-step pass's order: its rows and these are then the same floats)."""
    n = len(t3)
    out = tuple(np.empty(n) for _ in range(4))
    bounds = np.append(np.asarray(starts, dtype=np.int64), n)
    jit.step_times(*(np.ascontiguousarray(x, dtype=np.float64) for x in (t3, t1, t2)), bounds,
                   np.asarray(t0, dtype=np.float64).reshape(-1), *out)
    return out


def _fixed(pl: Places, k: np.ndarray) -> dict:
    """gait_table._fixed_leg of placements ``k``, flat."""
    return {"mode": np.full(len(k), float(FIXED)), "place_s": pl.s[k], "place_xy": pl.xy[k], "foot_yaw": pl.yaw[k],
            "toe_sz": pl.toe[k], "toe_pitch": pl.pitch[k], "pitch0": pl.pitch[k], "pitch1": pl.pitch[k], "roll_u0": np.zeros(len(k)),
            "roll_exp": np.ones(len(k))}


def _swing_legs(k: StepKeys, pl: Places, roll_pitch, roll_ankle, roll_angle, tau, b_k1, k1, body, params):
    """gait_table._swing_leg of each step in T3 and in T1: two dicts of arrays."""
    n = len(k.i)
    ctrl = k.ctrl
    f_lift = np.stack([np.cos(pl.yaw[k.lift]), np.sin(pl.yaw[k.lift])], axis=-1)
    f_land = np.stack([np.cos(pl.yaw[k.land]), np.sin(pl.yaw[k.land])], axis=-1)
    common = {"mode": np.full(n, float(SWING)), "ctrl": ctrl, "lift_s": ctrl[:, 0, 0], "land_s": ctrl[:, 3, 0],
              "lift_xy": pl.xy[k.lift] + (ctrl[:, 0, 0] - pl.s[k.lift])[:, None] * f_lift,
              "land_xy": pl.xy[k.land] + (ctrl[:, 3, 0] - pl.s[k.land])[:, None] * f_land,
              "yaw_ll": np.stack([pl.yaw[k.lift], pl.yaw[k.land]], axis=-1), "off0": roll_ankle - ctrl[:, 0],
              "off1": k.a_hs - ctrl[:, 3], "pitch_ll": np.stack([roll_pitch, k.p_hs], axis=-1),
              "toe_pitch": pl.pitch[k.lift],
              "unroll_b": np.maximum(params.unroll_fraction * b_k1, 1e-6), "land_b": np.full(n, params.land_blend_start),
              "ankle_off": roll_angle,
              "knee_lift": np.stack([swing_knee_lift_m(ctrl, roll_ankle - ctrl[:, 0], b_k1, k1, body, params), b_k1],
                                    axis=-1)}
    return ({**common, "b01": np.stack([np.zeros(n), tau], axis=-1)},
            {**common, "b01": np.stack([tau, np.ones(n)], axis=-1)})


def levels_of(pl: Places, params):
    """The level weights (m,) of back feet ``back`` and front feet ``front`` (placement indices):
    gait_keys_pushoff.level_weight over arrays."""
    def weights(back: np.ndarray, front: np.ndarray) -> np.ndarray:
        rise = np.abs(pl.ankle[front, 1] - pl.ankle[back, 1])
        slope = np.maximum(np.abs(pl.pitch[back]), np.abs(pl.pitch[front]))
        turn = np.abs(turning.wrap_rad(pl.yaw[front] - pl.yaw[back]))
        push = params.level_push_off
        return (np.maximum(0.0, 1.0 - rise / push.rise_m) * np.maximum(0.0, 1.0 - slope / push.pitch_rad)
                * np.maximum(0.0, 1.0 - turn / push.yaw_rad))
    return weights

def middle_rows(steps, start_i: int, current: dict, side_all: list, places: list, durations: np.ndarray, rows: list,
            snapshots: list, lift_off_s: list, k1_s: list, final_start_s: list, t: float, k3: np.ndarray,
            yaw_prev: float, roll: tuple, prefix_rows: int, body: Body, params):
    """The rows of steps ``start_i`` .. as one column block appended to ``rows`` (all but the last
    step's T2, which the walk's end replaces), their times and snapshots; ``current`` is moved on
    to the placements before the last step.  Returns the block and the state the last step
    starts from: (block, its index, t after its T1, K3, pelvis yaw, roll pitch, ankle, angle, the
    last step's keys (``last_step_keys``))."""
    at = {id(p): k for k, p in enumerate(places)}
    cur = {1: at[id(current[1])], -1: at[id(current[-1])]}
    end_i = len(steps)
    idx = np.arange(start_i, end_i)
    side = np.array(side_all[2 + start_i:2 + end_i])
    lift, stance, after = np.empty(len(idx), np.int64), np.empty(len(idx), np.int64), []
    for j, sd in enumerate(side.tolist()):
        lift[j], stance[j] = cur[sd], cur[-sd]
        after.append((cur[1], cur[-1]))            # (before step j moves its foot)
        cur[sd] = 2 + start_i + j
    land = idx + 2
    pl = Places(places, body)

    keys = step_keys(steps, idx, lift, stance, land, side, pl, durations, body, params, levels_of(pl, params))
    cols, out = middle_columns(keys, pl, t0=t, k3_first=np.asarray(k3, dtype=np.float64), roll_first=roll,
                               yaw_first=yaw_prev, body=body, params=params)
    cols = {name: v[:-1] for name, v in cols.items()}            # the last step's T2: its end
    n_rows = prefix_rows + len(rows)
    rows.append(cols)
    m = len(idx)
    n_lift = len(lift_off_s)
    lift_off_s += out["start"].tolist()
    k1_s += out["k1_s"].tolist()
    final_start_s += out["final_s"].tolist()
    pitch3, angle3, yaw_k2, end = (a.tolist() for a in (keys.pitch3, keys.angle3, out["yaw_k2"], out["end"]))
    for j in range(m - 1):
        left, right = after[j + 1]
        done = n_lift + j + 1
        snapshots.append((places[left], places[right], keys.k3[j], pitch3[j], keys.ankle3[j], angle3[j], yaw_k2[j],
                          end[j], n_rows + 3 * (j + 1), done, done, done))
    left, right = after[m - 1]
    current[1], current[-1] = places[left], places[right]
    q = m - 2                                     # the step before the last: where the last starts
    if q >= 0:
        state = (keys.k3[q], float(out["yaw_k2"][q]), float(keys.pitch3[q]), keys.ankle3[q], float(keys.angle3[q]))
    else:
        state = (np.asarray(k3, dtype=np.float64), yaw_prev) + tuple(roll)
    return (cols, end_i - 1, float(out["final_s"][m - 1]), state[0], state[1], state[2], state[3], state[4],
            last_step_keys(keys, m - 1))


def set_leg(block: dict, row: int, leg: int, values: dict) -> None:
    """Put a row dict's leg (``_fixed_leg``) into row ``row``, leg ``leg`` of a column block."""
    for name, d in _LEG_DEFAULTS.items():
        block[name][row, leg] = values.get(name, d)
