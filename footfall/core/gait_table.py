"""The phase table's data: placements, rows of per-phase interpolation data, their columns.

A ``PhaseTable`` row is one phase of the walk (paper §5.1): for its whole duration it knows how
the pelvis moves (an arc about ``pivot`` whose radius is a two-link leg with its knee
interpolated between ``r``, its angle between ``th``) and what each foot does, ``FIXED`` (flat,
or rolling about its ball, its toes at ``toe_pitch``, from ``pitch0`` to ``pitch1`` as ``((u - roll_u0) / (1 - roll_u0))
** roll_exp``) or ``SWING`` (along its Bezier between a lift-off and a landing placement).  The
rows are built as dicts (``_row``, ``_fixed_leg``, ``_swing_leg``) and gathered into columns,
arrays (m, ...) with a leg axis [left, right] where the column is per leg.  The evaluators
(footfall/core/gait_ref.py, gait_jit.py) read the columns only; their names and meaning are
stable (add, don't rename).  footfall/core/gait_keys.py builds the rows.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from footfall.core.body import Body
from footfall.core.ik import leg_ik

EASE_LINEAR, EASE_SMOOTH, EASE_OUT = 0, 1, 2
FIXED, SWING = 0, 1

_ROLL_GRID = np.radians(np.linspace(0.0, -85.0, 171))


def roll_grid(body: Body) -> np.ndarray:
    """The rolls of _ROLL_GRID a foot can make about its ball: its toes bend by the roll, so at
    most ``body.toe_max_rad`` less a 2 degree margin."""
    return _ROLL_GRID[-_ROLL_GRID <= body.toe_max_rad - math.radians(2.0)]


def reach_m(knee_rad: float, body: Body) -> float:
    """Hip-ankle distance with the knee flexed ``knee_rad``."""
    return float(np.sqrt(body.thigh_m**2 + body.shank_m**2 + 2 * body.thigh_m * body.shank_m * np.cos(knee_rad)))


def knee_for_reach_rad(r: float, body: Body) -> float:
    """Knee flexion (rad) that puts the ankle ``r`` from the hip (law of cosines)."""
    l1, l2 = body.thigh_m, body.shank_m
    c = (r * r - l1 * l1 - l2 * l2) / (2 * l1 * l2)
    return math.acos(min(1.0, max(-1.0, float(c))))


def _height_for(anchor_sz: np.ndarray, s: float, radius: float) -> float:
    ds = min(abs(float(s) - float(anchor_sz[0])), radius)
    return float(anchor_sz[1]) + math.sqrt(radius * radius - ds * ds)


def rotate_sz(x: object, z: object, pitch: object):
    """Rotate local (x, z) by ``pitch`` (+ toe up)."""
    c, s = np.cos(pitch), np.sin(pitch)
    return x * c - z * s, x * s + z * c


def roll_offsets_sz(pitch: object, toe_pitch: object, body: Body):
    """Toe tip minus ankle (dx, dz) of a foot pitched ``pitch`` whose toes lie at ``toe_pitch``:
    in push-off the rear foot turns about the ball of the foot (``body.ball_m`` ahead of the
    ankle) while the toes stay on the ground, as real feet roll over the metatarsal heads.
    ``toe_pitch == pitch`` is the straight foot."""
    bx, bz = rotate_sz(body.ball_m, -body.ankle_height_m, pitch)
    seg = body.toe_m - body.ball_m
    # (toe_pitch spread over pitch's shape: every caller then takes cos and sin of the same
    # contiguous arrays, so their tables agree to the bit)
    tp = toe_pitch + 0.0 * np.asarray(pitch)
    return bx + seg * np.cos(tp), bz + seg * np.sin(tp)


@dataclass(slots=True)
class Placement:
    side: int            # +1 left, -1 right
    s: float             # ankle arc length
    ground_z: float
    pitch: float
    xy: np.ndarray       # (2,) world ankle xy
    yaw: float
    ankle: np.ndarray | None = None      # set when the foot is tipped onto its toe (see _settle)
    seat_lift: float = 0.0               # raised this much above its profile by _seat (a yawed foot)
    # Caches filled by build_table (a placement never changes once made): its toe tip (s, z),
    # the ground height under that toe, and the foot rolled about its ball over roll_grid.
    toe: np.ndarray | None = None
    toe_ground_z: float = math.nan
    roll: tuple | None = None
    heel_down: bool = False              # its heel rests on the ground (place_feet): it may strike heel first

    def ankle_sz(self, body: Body) -> np.ndarray:
        if self.ankle is not None:
            return self.ankle
        return np.array([self.s, self.ground_z + body.ankle_height_m / np.cos(self.pitch)])

    def toe_sz(self, body: Body) -> np.ndarray:
        if self.toe is not None:
            return self.toe
        dx, dz = rotate_sz(body.toe_m, -body.ankle_height_m, self.pitch)
        return self.ankle_sz(body) + np.array([dx, dz])

    def rolled(self, body: Body) -> tuple[np.ndarray, np.ndarray]:
        """The foot rolled about its ball by each angle of ``_ROLL_GRID``, its toes still on the
        ground (``roll_offsets_sz``): pitches (g,) and ankles (g, 2); computed once per placement
        (_push_offs and _heel_strike_roll share it)."""
        if self.roll is None:
            toe = self.toe_sz(body)
            pitch = self.pitch + roll_grid(body)
            dx, dz = roll_offsets_sz(pitch, self.pitch, body)
            self.roll = (pitch, np.stack([toe[0] - dx, toe[1] - dz], axis=-1))
        return self.roll


def swing_knee_lift_m(ctrl: np.ndarray, off0: np.ndarray, b_k1: np.ndarray, k1: np.ndarray, body: Body,
                      params) -> np.ndarray:
    """The knee lift (m, the ``knee_lift`` column): how far the swing ankle is raised at K1 so that
    its knee bends to ``params.knee_swing_peak_rad`` there, mid-swing, where adult gait has its
    60-70 degree peak (reconstruction §9): the plan's curve (paper §5.2) is the least-energy path
    that clears the ground, lower than a real foot goes.  The lift rises from lift-off to K1 and is
    gone by ``params.knee_lift_end`` of the way on to the landing (gait_ref_swing._knee_bump).
    ``ctrl`` (n, 4, 2), ``off0`` (n, 2) the push-off offset (fading as gait_ref_swing does),
    ``b_k1`` (n,) the Bezier t at K1, ``k1`` (n, 2) the pelvis there (sagittal s, z).  0 where the knee bends that far already; faded out over the
    first 10 cm of a swing's rise or descent (stairs have their own knee: up it bends to about 90
    degrees later in the swing, down it lands less bent) and where the curve rises 10 to 20 cm
    above its higher end (over an obstacle the foot is high already: lifted more, it would have
    to drop past the joint speed limit)."""
    b = b_k1[:, None]
    u = 1.0 - b
    bez = u**3 * ctrl[:, 0] + 3 * u * u * b * ctrl[:, 1] + 3 * u * b * b * ctrl[:, 2] + b**3 * ctrl[:, 3]
    x = np.clip(b_k1 / params.offset_fade_b, 0.0, 1.0)
    ankle = bez + off0 * (1.0 - x * x * (3.0 - 2.0 * x))[:, None]
    d_t = reach_m(params.knee_swing_peak_rad, body)
    ds, dz = ankle[:, 0] - k1[:, 0], ankle[:, 1] - k1[:, 1]
    need = np.maximum(-dz - np.sqrt(np.maximum(d_t * d_t - ds * ds, 0.0)), 0.0)
    level = np.clip(1.0 - np.abs(ctrl[:, 3, 1] - ctrl[:, 0, 1]) / 0.10, 0.0, 1.0)
    top = np.maximum(ctrl[:, 1, 1], ctrl[:, 2, 1]) - np.maximum(ctrl[:, 0, 1], ctrl[:, 3, 1])
    low = np.clip(2.0 - top / 0.10, 0.0, 1.0)
    return level * low * need


def heel_strike_pose(b_land: np.ndarray, land_pitch: np.ndarray, hip_s: np.ndarray, reach: np.ndarray,
                     weight: np.ndarray, body: Body, params) -> tuple[np.ndarray, np.ndarray]:
    """The landing foot at heel strike (K2): its pitch (n,) and ankle (n, 2), the foot turned toe
    up about its heel so that the ankle is at ``params.heel_strike_ankle_rad`` (adult gait: about
    0 at heel strike, then the forefoot comes down in loading; reconstruction §9) under a hip at
    ``hip_s`` (n,) as high as the flat ankle ``b_land`` (n, 2) allows at ``reach`` (n,), by at
    most ``params.heel_strike_pitch_max_rad``, scaled by ``weight`` (n,; 0: a flat landing).
    One vectorised function for both table builders (their tables agree to the bit)."""
    ds = np.minimum(np.abs(hip_s - b_land[:, 0]), reach)
    hips = np.stack([hip_s, b_land[:, 1] + np.sqrt(reach * reach - ds * ds)], axis=-1)
    hip, knee, _ = leg_ik(hips, b_land, thigh_m=body.thigh_m, shank_m=body.shank_m)
    flat_ankle = land_pitch - (hip - knee)
    up = np.minimum(np.maximum(params.heel_strike_ankle_rad - flat_ankle, 0.0), params.heel_strike_pitch_max_rad)
    pitch = land_pitch + weight * up
    hx, hz = rotate_sz(-body.heel_m, -body.ankle_height_m, land_pitch)
    ax, az = rotate_sz(-body.heel_m, -body.ankle_height_m, pitch)
    return pitch, np.stack([(b_land[:, 0] + hx) - ax, (b_land[:, 1] + hz) - az], axis=-1)


def heel_strike_weight(lift_z: np.ndarray, land_z: np.ndarray, heel_down: np.ndarray, params) -> np.ndarray:
    """1 where the landing foot strikes heel first: a landing about level with the lift-off
    (faded out over ``params.heel_rocker_rise_m`` of rise or drop: stairs land on a flat foot)
    on a heel that rests on the ground (not a foot tipped over a break or seated on a slope)."""
    return np.where(heel_down, np.maximum(1.0 - np.abs(land_z - lift_z) / params.heel_rocker_rise_m, 0.0), 0.0)


class PhaseTable:
    """Rows = phases in time order; columns are arrays (m, ...).  See the module docstring."""

    COLUMNS = ("t0", "dur", "ease", "phase", "step", "pivot", "r", "th", "yaw", "lower",
               "mode", "place_s", "place_xy", "foot_yaw", "toe_sz", "toe_pitch", "pitch0", "pitch1", "roll_u0",
               "roll_exp", "heel_pivot",
               "ctrl", "b01", "lift_s", "land_s", "lift_xy", "land_xy", "yaw_ll", "off0", "off1", "knee_lift",
               "pitch_ll", "unroll_b", "land_b", "ankle_off", "swing_lift", "reach_start", "reach_shift")

    def __init__(self, rows: list, *, horizon_s: float, end_s: float,
                 lift_off_s: list[float], final_start_s: list[float], k1_s: list[float],
                 prefix: "PhaseTable | None" = None, prefix_rows: int = 0, snapshots: list | None = None) -> None:
        # ``rows`` come after the first ``prefix_rows`` rows of ``prefix`` (a stream's growing walk):
        # row dicts (``_row``), or blocks of many rows already in columns (a dict of arrays).
        keep = prefix_rows if prefix is not None else 0
        parts, run = [], []
        for row in rows:
            if "legs" in row:
                run.append(row)
                continue
            if run:
                parts.append(_gather(run))
                run = []
            parts.append(row)
        if run or not parts:
            parts.append(_gather(run))
        for name in self.COLUMNS:
            pieces = [np.asarray(getattr(prefix, name), dtype=np.float64)[:keep]] if keep else []
            pieces += [part[name] for part in parts if len(part["t0"])]
            if not pieces:
                pieces = [parts[0][name]]
            new = pieces[0] if len(pieces) == 1 else np.concatenate(
                [x.reshape((-1,) + pieces[0].shape[1:]) for x in pieces])
            setattr(self, name, new)
        self.snapshots = snapshots if snapshots is not None else []
        # Rows whose pelvis lowering is known already (footfall.core.gait_eval.prepare).
        self.prepared_rows = min(keep, getattr(prefix, "prepared_rows", 0)) if keep else 0
        self.end_deficit = np.zeros(len(self.t0))
        if self.prepared_rows:
            self.end_deficit[:self.prepared_rows] = prefix.end_deficit[:self.prepared_rows]
        self.ease = self.ease.astype(np.int64)
        self.mode = self.mode.astype(np.int64)
        self.phase = self.phase.astype(np.int8)
        self.step = self.step.astype(np.int64)
        self.horizon_s = horizon_s
        self.end_s = end_s
        self._lift_off_s = lift_off_s
        self._final_start_s = final_start_s
        self._k1_s = k1_s
        self.t_end = self.t0 + self.dur
        self.block = None                     # its own columns (see from_columns)

    @classmethod
    def from_columns(cls, columns: dict, *, horizon_s: float, end_s: float, lift_off_s: list[float],
                     final_start_s: list[float], k1_s: list[float], block: tuple | None = None) -> "PhaseTable":
        """A table whose columns are given whole (each C-contiguous, the integer columns typed, plus
        ``t_end`` and ``end_deficit``; views of arrays shared by many tables are fine): what
        ``__init__`` makes of its rows, without gathering them (footfall/core/gait_tables_many.py).

        ``block = (arrays, first row)``: the columns are rows ``first row ..`` of ``arrays`` (a dict
        by column name), shared with other tables; the kernels then read them in place."""
        table = cls.__new__(cls)
        for name in cls.COLUMNS + ("t_end", "end_deficit"):
            setattr(table, name, columns[name])
        table.block = block
        table.snapshots = []
        table.prepared_rows = 0
        table.horizon_s, table.end_s = horizon_s, end_s
        table._lift_off_s, table._final_start_s, table._k1_s = lift_off_s, final_start_s, k1_s
        return table

    def __len__(self) -> int:
        return len(self.t0)

    def step_lift_off_s(self, index: int) -> float:
        """When step ``index``'s foot starts to move (inf when not yet scheduled)."""
        return self._lift_off_s[index] if index < len(self._lift_off_s) else float("inf")

    def step_last_safe_s(self, index: int) -> float:
        """Until when step ``index`` may still become the last one: its K1 (the stance foot's
        push-off, which starts in T1, exists only when another step follows)."""
        if index < 0:
            return self._lift_off_s[0] if self._lift_off_s else float("inf")
        return self._k1_s[index] if index < len(self._k1_s) else float("inf")


def _gather(rows: list[dict]) -> dict:
    """Row dicts -> columns (arrays (m, ...)); a leg column is (left, right) per row, the leg's own
    value or the default."""
    lefts, rights = [row["legs"][0] for row in rows], [row["legs"][1] for row in rows]
    out = {}
    for name in PhaseTable.COLUMNS:
        if name in _LEG_DEFAULTS:
            d = _LEG_DEFAULTS[name]
            out[name] = np.stack([np.array([leg.get(name, d) for leg in lefts], dtype=np.float64),
                                  np.array([leg.get(name, d) for leg in rights], dtype=np.float64)], axis=1)
        else:
            out[name] = np.array([row[name] for row in rows], dtype=np.float64)
    return out


def _fixed_leg(place: Placement, body: Body, *, pitch0: float | None = None, pitch1: float | None = None,
               roll_u0: float = 0.0, roll_exp: float = 1.0, heel_pivot: bool = False) -> dict:
    """A foot on the ground: flat, or rolling about its ball from ``pitch0`` to ``pitch1``
    (push-off) as ``((u - roll_u0) / (1 - roll_u0)) ** roll_exp``."""
    toe = place.toe_sz(body)
    return {"mode": FIXED, "place_s": place.s, "place_xy": place.xy, "foot_yaw": place.yaw, "toe_sz": toe,
            "toe_pitch": place.pitch,
            "pitch0": place.pitch if pitch0 is None else pitch0, "pitch1": place.pitch if pitch1 is None else pitch1,
            "roll_u0": roll_u0, "roll_exp": roll_exp, "heel_pivot": 1.0 if heel_pivot else 0.0}


def _swing_leg(lift: Placement, land: Placement, ctrl: np.ndarray, b01: tuple[float, float], *,
               off0: np.ndarray, pitch_off: float, ankle_off: float, unroll_b: float, body: Body, params,
               knee_lift: tuple[float, float] = (0.0, 0.5), land_ankle: np.ndarray | None = None,
               land_pitch: float | None = None) -> dict:
    # The curve's ends are the plan's ankle s; a settled placement (_settle) may sit a little
    # off it, so the world points of those ends are taken along each foot's heading: the swing
    # then starts exactly where the push-off left the ankle and lands where the foot is planted.
    f_lift = np.array([math.cos(lift.yaw), math.sin(lift.yaw)])
    f_land = np.array([math.cos(land.yaw), math.sin(land.yaw)])
    return {"mode": SWING, "ctrl": ctrl, "b01": b01, "lift_s": ctrl[0, 0], "land_s": ctrl[3, 0],
            "lift_xy": lift.xy + (ctrl[0, 0] - lift.s) * f_lift, "land_xy": land.xy + (ctrl[3, 0] - land.s) * f_land, "yaw_ll": (lift.yaw, land.yaw), "off0": off0,
            "off1": (land.ankle_sz(body) if land_ankle is None else land_ankle) - ctrl[3],
            "pitch_ll": (pitch_off, land.pitch if land_pitch is None else land_pitch), "toe_pitch": lift.pitch,
            "unroll_b": max(unroll_b, 1e-6), "land_b": params.land_blend_start, "ankle_off": ankle_off,
            "knee_lift": knee_lift}


_LEG_DEFAULTS = {"mode": FIXED, "place_s": 0.0, "place_xy": np.zeros(2), "foot_yaw": 0.0, "toe_sz": np.zeros(2),
                 "toe_pitch": 0.0, "knee_lift": (0.0, 0.5), "heel_pivot": 0.0,
                 "pitch0": 0.0, "pitch1": 0.0, "roll_u0": 0.0, "roll_exp": 1.0, "ctrl": np.zeros((4, 2)), "b01": (0.0, 0.0),
                 "lift_s": 0.0, "land_s": 0.0, "lift_xy": np.zeros(2), "land_xy": np.zeros(2),
                 "yaw_ll": (0.0, 0.0), "off0": np.zeros(2), "off1": np.zeros(2), "pitch_ll": (0.0, 0.0),
                 "unroll_b": 1.0, "land_b": 0.5, "ankle_off": 0.0, "swing_lift": 0.0, "reach_start": 0.0, "reach_shift": 0.0}


_LEG_KEYS = tuple(_LEG_DEFAULTS)


def _row(t0: float, dur: float, ease: int, phase: int, step: int, pivot: np.ndarray, k0: np.ndarray,
         k1: np.ndarray, yaw: tuple[float, float], legs: dict[int, dict], body: Body) -> dict:
    # The pivot leg's length is interpolated through its knee angle, not linearly: near a
    # straight knee a linear length change would snap the knee (flexion ~ sqrt of shortening).
    r0 = knee_for_reach_rad(math.hypot(k0[0] - pivot[0], k0[1] - pivot[1]), body)
    r1 = knee_for_reach_rad(math.hypot(k1[0] - pivot[0], k1[1] - pivot[1]), body)
    th0 = math.atan2(k0[0] - pivot[0], k0[1] - pivot[1])
    th1 = math.atan2(k1[0] - pivot[0], k1[1] - pivot[1])
    row = {"t0": t0, "dur": dur, "ease": ease, "phase": phase, "step": step, "pivot": pivot,
           "r": (r0, r1), "th": (th0, th1), "yaw": yaw, "lower": (0.0, 0.0, 0.0)}
    row["legs"] = (legs[1], legs[-1])          # gathered into columns by PhaseTable
    return row
