"""The phase table of a walk: key-frame poses and per-phase interpolation data (paper §5.1).

Each phase (a row of ``PhaseTable``) knows, for its whole duration, how the pelvis moves (an arc
about the stance ankle, paper §5.1: "when a leg is stretching out, we use the ankle as the
center to rotate the pelvis location": radius and angle interpolated between two key poses) and
what each foot does: planted (possibly rolling about its toe, the heel rising before toe-off)
or swinging along its Bezier (paper §5.2) between a lift-off and a landing placement.

Key poses, sagittal (s, z) of the pelvis = the hip joints' midpoint (reconstruction §4):
* K2 (heel strike): ``heel_strike_fraction`` of the way from the back ankle to the front one,
  as high as both legs allow with the front knee at ``knee_heel_strike_rad``;
* K3 (toe-off): ``toe_off_fraction`` of the way, the front knee at ``knee_loading_rad``; the back
  foot has rolled about its toe until its ankle angle is ``toe_off_ankle_rad``;
* K1 (mid-swing): between K3 and K2 in proportion to time, the stance knee at
  ``knee_midstance_rad``, lower if the swing ankle would be out of reach.
The table depends only on the steps known so far, so a stream and a batch build agree.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from footfall.core import turning
from footfall.core.body import Body
from footfall.core.ik import leg_ik
from footfall.core.path import Path2D
from footfall.core.profile import GroundProfile

EASE_LINEAR, EASE_SMOOTH, EASE_OUT = 0, 1, 2
FIXED, SWING = 0, 1
_ROLL_GRID = np.radians(np.linspace(0.0, -85.0, 171))


def reach_m(knee_rad: float, body: Body) -> float:
    """Hip-ankle distance with the knee flexed ``knee_rad``."""
    return float(np.sqrt(body.thigh_m**2 + body.shank_m**2 + 2 * body.thigh_m * body.shank_m * np.cos(knee_rad)))


def _height_for(anchor_sz: np.ndarray, s: float, radius: float) -> float:
    ds = min(abs(float(s) - float(anchor_sz[0])), radius)
    return float(anchor_sz[1]) + math.sqrt(radius * radius - ds * ds)


def rotate_sz(x: object, z: object, pitch: object):
    """Rotate local (x, z) by ``pitch`` (+ toe up)."""
    c, s = np.cos(pitch), np.sin(pitch)
    return x * c - z * s, x * s + z * c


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
    # the ground height under that toe, and the foot rolled about its toe over _ROLL_GRID.
    toe: np.ndarray | None = None
    toe_ground_z: float = math.nan
    roll: tuple | None = None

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
        """The foot rolled about its fixed toe tip by each angle of ``_ROLL_GRID``: pitches (g,)
        and ankles (g, 2); computed once per placement (_push_offs and _heel_strike_roll share it)."""
        if self.roll is None:
            toe = self.toe_sz(body)
            pitch = self.pitch + _ROLL_GRID
            dx, dz = rotate_sz(body.toe_m, -body.ankle_height_m, pitch)
            self.roll = (pitch, np.stack([toe[0] - dx, toe[1] - dz], axis=-1))
        return self.roll


class PhaseTable:
    """Rows = phases in time order; columns are arrays (m, ...).  See the module docstring."""

    COLUMNS = ("t0", "dur", "ease", "phase", "step", "pivot", "r", "th", "yaw", "lower",
               "mode", "place_s", "place_xy", "foot_yaw", "toe_sz", "pitch0", "pitch1", "roll_u0", "roll_exp",
               "ctrl", "b01", "lift_s", "land_s", "lift_xy", "land_xy", "yaw_ll", "off0", "off1",
               "pitch_ll", "unroll_b", "land_b", "ankle_off", "swing_lift", "reach_start", "reach_shift")

    def __init__(self, rows: list[dict], *, horizon_s: float, end_s: float,
                 lift_off_s: list[float], final_start_s: list[float], k1_s: list[float],
                 prefix: "PhaseTable | None" = None, prefix_rows: int = 0, snapshots: list | None = None) -> None:
        # ``rows`` come after the first ``prefix_rows`` rows of ``prefix`` (a stream's growing walk).
        keep = prefix_rows if prefix is not None else 0
        lefts, rights = [row["legs"][0] for row in rows], [row["legs"][1] for row in rows]
        for name in self.COLUMNS:
            if name in _LEG_DEFAULTS:
                # A leg column: (left, right) per row, the leg's own value or the default.
                d = _LEG_DEFAULTS[name]
                new = np.stack([np.array([leg.get(name, d) for leg in lefts], dtype=np.float64),
                                np.array([leg.get(name, d) for leg in rights], dtype=np.float64)], axis=1)
            else:
                new = np.array([row[name] for row in rows], dtype=np.float64)
            if keep:
                old = np.asarray(getattr(prefix, name), dtype=np.float64)[:keep]
                new = np.concatenate([old, new.reshape((-1,) + old.shape[1:])])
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


def _fixed_leg(place: Placement, body: Body, *, pitch0: float | None = None, pitch1: float | None = None,
               roll_u0: float = 0.0, roll_exp: float = 1.0) -> dict:
    """A foot on the ground: flat, or rolling about its toe tip from ``pitch0`` to ``pitch1``
    (push-off) as ``((u - roll_u0) / (1 - roll_u0)) ** roll_exp``."""
    toe = place.toe_sz(body)
    return {"mode": FIXED, "place_s": place.s, "place_xy": place.xy, "foot_yaw": place.yaw, "toe_sz": toe,
            "pitch0": place.pitch if pitch0 is None else pitch0, "pitch1": place.pitch if pitch1 is None else pitch1,
            "roll_u0": roll_u0, "roll_exp": roll_exp}


def _swing_leg(lift: Placement, land: Placement, ctrl: np.ndarray, b01: tuple[float, float], *,
               off0: np.ndarray, pitch_off: float, ankle_off: float, unroll_b: float, body: Body, params) -> dict:
    # The curve's ends are the plan's ankle s; a settled placement (_settle) may sit a little
    # off it, so the world points of those ends are taken along each foot's heading: the swing
    # then starts exactly where the push-off left the ankle and lands where the foot is planted.
    f_lift = np.array([math.cos(lift.yaw), math.sin(lift.yaw)])
    f_land = np.array([math.cos(land.yaw), math.sin(land.yaw)])
    return {"mode": SWING, "ctrl": ctrl, "b01": b01, "lift_s": ctrl[0, 0], "land_s": ctrl[3, 0],
            "lift_xy": lift.xy + (ctrl[0, 0] - lift.s) * f_lift, "land_xy": land.xy + (ctrl[3, 0] - land.s) * f_land, "yaw_ll": (lift.yaw, land.yaw), "off0": off0,
            "off1": land.ankle_sz(body) - ctrl[3], "pitch_ll": (pitch_off, land.pitch),
            "unroll_b": max(unroll_b, 1e-6), "land_b": params.land_blend_start, "ankle_off": ankle_off}


_LEG_DEFAULTS = {"mode": FIXED, "place_s": 0.0, "place_xy": np.zeros(2), "foot_yaw": 0.0, "toe_sz": np.zeros(2),
                 "pitch0": 0.0, "pitch1": 0.0, "roll_u0": 0.0, "roll_exp": 1.0, "ctrl": np.zeros((4, 2)), "b01": (0.0, 0.0),
                 "lift_s": 0.0, "land_s": 0.0, "lift_xy": np.zeros(2), "land_xy": np.zeros(2),
                 "yaw_ll": (0.0, 0.0), "off0": np.zeros(2), "off1": np.zeros(2), "pitch_ll": (0.0, 0.0),
                 "unroll_b": 1.0, "land_b": 0.5, "ankle_off": 0.0, "swing_lift": 0.0, "reach_start": 0.0, "reach_shift": 0.0}
_LEG_KEYS = tuple(_LEG_DEFAULTS)


def knee_for_reach_rad(r: float, body: Body) -> float:
    """Knee flexion (rad) that puts the ankle ``r`` from the hip (law of cosines)."""
    l1, l2 = body.thigh_m, body.shank_m
    c = (r * r - l1 * l1 - l2 * l2) / (2 * l1 * l2)
    return math.acos(min(1.0, max(-1.0, float(c))))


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


def _keys_ahead(steps, start_i: int, current: dict, side_all: list, places: list, body: Body, params,
                d_hs: float, d_load: float, d_max: float):
    """K2 of every step from ``start_i`` on, the K3 start that follows it, and the push-offs.

    These depend only on the placements (not on the time line), so they are computed before
    the per-step pass, the push-offs of all steps in one vectorised call.  Returns (k2 list,
    K3 list (None for the last step), {step index: (K3, pitch3, ankle3, angle3, pitch2)})."""
    cur = dict(current)
    k2_all, k3_all, pending = [], [], []
    for i in range(start_i, len(steps)):
        side = side_all[2 + i]
        stance, land = cur[-side], places[2 + i]
        ctrl = np.asarray(steps[i].swing_control_points_sz, dtype=np.float64).reshape(4, 2)
        a_st, b_land = stance.ankle_sz(body), land.ankle_sz(body)
        length = b_land[0] - a_st[0]
        # K2: heel strike (reconstruction §4), limited so the flat back ankle stays within its range.
        k2 = np.array([a_st[0] + min(params.heel_strike_fraction * length, params.back_offset_max_leg * body.leg_m), 0.0])
        # After a long descent of the swing curve (onto a lower step, or over an obstacle) the
        # front knee lands a little bent, as in stair descent: it then does not have to
        # straighten fully at the end of a fast descent (joint speed, SPEC §3).
        drop = float(max(ctrl[1, 1], ctrl[2, 1]) - ctrl[3, 1])
        down = min(1.0, max(0.0, (drop - params.bent_landing_from_m) / params.bent_landing_span_m))
        d_hs_i = d_hs if down == 0.0 else reach_m(params.knee_heel_strike_rad
                                                  + down * (params.knee_step_down_rad - params.knee_heel_strike_rad), body)
        k2[1] = min(_height_for(b_land, k2[0], d_hs_i), _height_for(a_st, k2[0], d_hs))
        k2_all.append(k2)
        k3 = None
        if i + 1 < len(steps):
            # K3: toe-off of the back (stance) foot, which swings next (refined by _push_offs).
            k3 = np.array([a_st[0] + max(params.toe_off_fraction * length, k2[0] - a_st[0]), 0.0])
            k3[1] = _height_for(b_land, k3[0], d_load)
            # (A foot seated higher by _seat touches the ground its yawed toe meets.)
            if stance.toe_sz(body)[1] - stance.toe_ground_z - stance.seat_lift <= 5e-4:
                pending.append((i, stance, k3, k2))
        k3_all.append(k3)
        cur[side] = land
    return k2_all, k3_all, _push_offs(pending, body, params, d_max)


def _push_offs(pending: list, body: Body, params, reach: float) -> dict:
    """Toe-off (K3) and the heel-strike roll of each ``(step, back foot, K3 start, K2)``.

    K3: roll the back foot about its toe until its ankle angle reaches the target; every
    candidate pitch lowers the pelvis as far as its ankle needs to be reached, and the choice
    minimises the ankle-angle error plus the lowering (5 rad per metre).  K2: the back foot's
    pitch is a share of that roll, more if the ankle would pass its dorsiflexion limit (long
    strides lift the heel sooner; reconstruction §9).  All steps at once over _ROLL_GRID:
    elementwise the same operations as one step at a time (see ``_heel_strike_roll``)."""
    if not pending:
        return {}
    pelvis = np.array([p[2] for p in pending])                      # (m, 2)
    k2 = np.array([p[3] for p in pending])
    rolled = [p[1].rolled(body) for p in pending]
    pitch = np.stack([q[0] for q in rolled])                        # (m, g)
    ankle = np.stack([q[1] for q in rolled])                        # (m, g, 2)
    ds = np.minimum(np.abs(ankle[..., 0] - pelvis[:, 0, None]), reach)
    z = np.minimum(pelvis[:, 1, None], ankle[..., 1] + np.sqrt(reach * reach - ds * ds))
    hips = np.stack([np.broadcast_to(pelvis[:, 0, None], z.shape), z], axis=-1)
    hip, knee, _ = leg_ik(hips, ankle, thigh_m=body.thigh_m, shank_m=body.shank_m)
    angle = pitch - (hip - knee)
    cost = np.abs(angle - params.toe_off_ankle_rad) + 5.0 * (pelvis[:, 1, None] - z)
    cost = np.where((angle < body.ankle_min_rad + 0.05) | (hip < body.hip_min_rad + 0.05), cost + 10.0, cost)
    m = np.arange(len(pending))
    j = np.argmin(cost, axis=1)
    pitch3 = pitch[m, j]
    back = np.array([p[1].pitch for p in pending])
    nominal = back + params.heel_strike_roll_share * (pitch3 - back)
    hip, knee, ok = leg_ik(np.broadcast_to(k2[:, None, :], ankle.shape), ankle, thigh_m=body.thigh_m,
                           shank_m=body.shank_m)
    fine = ok & (pitch - (hip - knee) <= body.ankle_max_rad - np.radians(1.5)) & (pitch <= nominal[:, None] + 1e-12)
    pitch2 = np.where(fine.any(axis=1), pitch[m, np.argmax(fine, axis=1)], nominal)
    return {p[0]: (np.array([pelvis[q, 0], z[q, j[q]]]), float(pitch3[q]), ankle[q, j[q]], float(angle[q, j[q]]),
                   float(pitch2[q])) for q, p in enumerate(pending)}


def _roll_exponent(params, rise_m: float) -> float:
    """The terminal-stance roll's exponent: ``roll_exponent`` on level ground (a late heel rise
    that starts slowly, so the straight knee bends steadily), 1 on stairs (blended by the rise)."""
    w = min(1.0, abs(rise_m) / params.full_rise_m)
    return 1.0 + (1.0 - w) * (params.roll_exponent - 1.0)


def _heel_rise_start(a_st: np.ndarray, k1: np.ndarray, k2: np.ndarray, stance: Placement, body: Body,
                     params, rise_m: float = 0.0, pitch2: float | None = None) -> tuple[float, float]:
    """Share of T1 after which the stance heel starts to rise toward ``pitch2`` (its pitch at
    heel strike): the last ``heel_rise_t1`` on level ground (the hip extends over a flat foot
    first, terminal stance), all of T1 on stairs (blended by the rise); earlier where, rolling
    with the roll law from there, the ankle would come within ``heel_rise_margin_rad`` of its
    dorsiflexion limit as the pelvis goes over it (long strides), and failing that from the start
    of T1 with a linear roll.  Returns (start, roll exponent)."""
    w = min(1.0, abs(rise_m) / params.full_rise_m)
    start = (1.0 - w) * (1.0 - params.heel_rise_t1)
    exp_ = _roll_exponent(params, rise_m)
    if start <= 0.0:
        return 0.0, exp_
    u = np.linspace(0.0, 1.0, 21)
    r0, r1 = np.hypot(*(k1 - a_st)), np.hypot(*(k2 - a_st))
    th0 = np.arctan2(k1[0] - a_st[0], k1[1] - a_st[1])
    th1 = np.arctan2(k2[0] - a_st[0], k2[1] - a_st[1])
    r, th = r0 + u * (r1 - r0), th0 + u * (th1 - th0)
    hips = np.stack([a_st[0] + r * np.sin(th), a_st[1] + r * np.cos(th)], axis=-1)
    p0 = stance.pitch
    p1 = p0 if pitch2 is None else pitch2
    toe = stance.toe_sz(body)
    limit = body.ankle_max_rad - params.heel_rise_margin_rad
    for u0 in np.arange(start, -1e-9, -0.05):
        local = np.clip((u - u0) / max(1.0 - u0, 1e-9), 0.0, 1.0)
        p = p0 + local ** exp_ * (p1 - p0)
        dx, dz = rotate_sz(body.toe_m, -body.ankle_height_m, p)
        ankle = np.stack([toe[0] - dx, toe[1] - dz], axis=-1)
        hip, knee, _ = leg_ik(hips, ankle, thigh_m=body.thigh_m, shank_m=body.shank_m)
        if (p - (hip - knee)).max() <= limit:
            return float(u0), exp_
    return 0.0, 1.0


def _heel_strike_roll(pelvis: np.ndarray, back: Placement, body: Body, params, pitch3: float) -> float:
    """Back-foot pitch at K2: a share of the push-off roll, more if the ankle would pass its
    dorsiflexion limit (long strides lift the heel sooner; reconstruction §9)."""
    nominal = back.pitch + params.heel_strike_roll_share * (pitch3 - back.pitch)
    pitch, ankle = back.rolled(body)
    hip, knee, ok = leg_ik(np.broadcast_to(pelvis, ankle.shape), ankle, thigh_m=body.thigh_m, shank_m=body.shank_m)
    fine = ok & (pitch - (hip - knee) <= body.ankle_max_rad - np.radians(1.5)) & (pitch <= nominal + 1e-12)
    return float(pitch[int(np.argmax(fine))]) if fine.any() else nominal


def _settle(place: Placement, profile: GroundProfile, body: Body, toe_ground_z: float | None = None) -> Placement:
    """A foot laid over a convex break of the ground rests on that vertex with its toe in the
    air; tip it forward about the vertex until the toe touches too, so that the push-off can
    pivot on the toe (the heel then clears the ground a little)."""
    toe = place.toe_sz(body)
    ground = float(profile.height_max_at(toe[0])) if toe_ground_z is None else toe_ground_z
    if toe[1] - ground <= 5e-4:
        return place
    ankle = place.ankle_sz(body)
    hx, hz = rotate_sz(-body.heel_m, -body.ankle_height_m, place.pitch)
    sv, zv = profile.vertices_sz[:, 0], profile.vertices_sz[:, 1]
    inside = (sv > ankle[0] + hx) & (sv < toe[0])
    if not inside.any():
        return place
    j = np.nonzero(inside)[0][-1]
    vertex = np.array([sv[j], zv[j]])
    if 0 < j < len(sv) - 1:
        before = (zv[j] - zv[j - 1]) / max(sv[j] - sv[j - 1], 1e-12)
        after = (zv[j + 1] - zv[j]) / max(sv[j + 1] - sv[j], 1e-12)
        if after >= before - 1e-9:
            # A concave break (a slope running onto flatter ground): the foot rests on its heel,
            # not on the vertex; tip it about the heel until the toe touches.
            vertex = ankle + np.array([hx, hz])
    lo, hi = place.pitch - np.radians(30.0), place.pitch
    for _ in range(30):                      # bisection: the toe height above ground vs tip angle
        mid = 0.5 * (lo + hi)
        c, s_ = np.cos(mid - place.pitch), np.sin(mid - place.pitch)
        rel = ankle - vertex
        a = vertex + np.array([rel[0] * c - rel[1] * s_, rel[0] * s_ + rel[1] * c])
        tx, tz = rotate_sz(body.toe_m, -body.ankle_height_m, mid)
        gap = a[1] + tz - float(profile.height_max_at(a[0] + tx))
        lo, hi = (mid, hi) if gap < 0 else (lo, mid)
    if hi <= place.pitch - np.radians(29.0):
        return place
    c, s_ = np.cos(hi - place.pitch), np.sin(hi - place.pitch)
    rel = ankle - vertex
    a = vertex + np.array([rel[0] * c - rel[1] * s_, rel[0] * s_ + rel[1] * c])
    xy = place.xy + (a[0] - place.s) * np.array([np.cos(place.yaw), np.sin(place.yaw)])
    return Placement(place.side, float(a[0]), place.ground_z, float(hi), xy, place.yaw, ankle=a)


def _seat(place: Placement, profile: GroundProfile, path: Path2D, body: Body) -> Placement:
    """Raise a placed foot whose heel or toe would sink into the ground where the foot is not
    aligned with the path (a heading still turning, paper §5.4) on a slope: the ground under a
    point is the profile at its nearest path point, so a yawed foot meets a different height."""
    from footfall.core.motion_check import path_s_m

    heading = float(path.heading_at(place.s))
    if abs(float(turning.wrap_rad(place.yaw - heading))) < 1e-9:
        return place                         # aligned with the path: its profile is the foot's ground
    ankle = place.ankle_sz(body)
    f = np.array([np.cos(place.yaw), np.sin(place.yaw)])
    ankle_xy = place.xy + (ankle[0] - place.s) * f
    pts = []
    for x in (-body.heel_m, 0.0, body.toe_m):
        dx, dz = rotate_sz(x, -body.ankle_height_m, place.pitch)
        pts.append((ankle_xy + dx * f, ankle[1] + dz))
    s = path_s_m(path, np.array([p[0] for p in pts]))
    lift = max(float(profile.height_max_at(si)) - z for si, (_, z) in zip(s, pts))
    if lift <= 2e-4:
        return place
    return Placement(place.side, place.s, place.ground_z, place.pitch, place.xy, place.yaw,
                     ankle=ankle + np.array([0.0, lift]), seat_lift=lift)


def build_table(steps, *, profile: GroundProfile, path: Path2D, body: Body, params, initial_left_s_m: float,
                initial_right_s_m: float, initial_z_m: float, complete: bool,
                resume: "tuple[PhaseTable, int] | None" = None) -> PhaseTable:
    """The phase table of the known ``steps`` (a sequence of plan Footsteps).

    ``resume = (table, i)``: ``table`` was built (same settings) from the same steps before
    index ``i``; its rows before step ``i`` are kept and only the rest is built, so a stream
    that receives a step at a time does a constant amount of work per step.
    """
    half = 0.5 * body.hip_width_m
    s_all = [initial_left_s_m, initial_right_s_m] + [float(st.s_m) for st in steps]
    side_all = [1, -1] + [1 if st.foot == "left" else -1 for st in steps]
    # A resumed build reuses the placements it already made (their inputs are the same steps):
    # their headings, positions and settling onto the ground; only the new ones are computed,
    # the headings continuing from the known ones (each depends only on those before it).
    known = getattr(resume[0], "places", []) if resume is not None else []
    keep = min(len(known), 2 + (resume[1] if resume is not None else 0))
    yaws = turning.placement_yaws_rad(path, s_all, side_all, threshold_rad=params.turn_threshold_rad,
                                      known_rad=[p.yaw for p in known[:keep]])
    xy = turning.placement_xy(path, s_all[keep:], np.asarray(side_all[keep:], dtype=np.float64) * half)
    init_pitch = [_slope(profile, s) for s in (initial_left_s_m, initial_right_s_m)] if keep < 2 else [0.0, 0.0]
    new = [Placement(side_all[k], s_all[k], initial_z_m if k < 2 else float(steps[k - 2].z_m),
                     init_pitch[k] if k < 2 else float(steps[k - 2].pitch_rad), xy[k - keep], float(yaws[k]))
           for k in range(keep, len(s_all))]
    if new:
        # The ground under every new toe in one vectorised call (the settle test), then again
        # under the settled toes (the push-off test below): profile look-ups dominate otherwise.
        toes = np.array([p.toe_sz(body) for p in new])
        ground = profile.height_max_at(toes[:, 0])
        new = [_seat(_settle(p, profile, body, float(g)), profile, path, body) for p, g in zip(new, ground)]
        toes = [p.toe_sz(body) for p in new]
        ground = profile.height_max_at(np.array([toe[0] for toe in toes]))
        for p, toe, g in zip(new, toes, ground):
            p.toe, p.toe_ground_z = toe, float(g)
    places = known[:keep] + new
    durations = params.timing.phase_durations_s([float(st.rise_m) for st in steps]) if steps else np.zeros((0, 3))
    d_hs, d_load = reach_m(params.knee_heel_strike_rad, body), reach_m(params.knee_loading_rad, body)
    d_mid, d_stand = reach_m(params.knee_midstance_rad, body), reach_m(params.knee_standing_rad, body)
    d_max = body.leg_m - params.reach_margin_m

    current = {1: places[0], -1: places[1]}
    stand = _standing(places[0], places[1], body, d_stand)
    rows: list[dict] = []
    lift_off_s: list[float] = []
    final_start_s: list[float] = []
    k1_s: list[float] = []
    t = 0.0
    if not steps:
        legs = {1: _fixed_leg(places[0], body), -1: _fixed_leg(places[1], body)}
        yaw = 0.5 * (places[0].yaw + places[1].yaw)
        rows.append(_row(0.0, params.step_time_s, EASE_LINEAR, 2, 0, places[0].ankle_sz(body), stand, stand,
                         (yaw, yaw), legs, body=body))
        end = params.step_time_s
        return PhaseTable(rows, horizon_s=end if complete else 0.0, end_s=end, lift_off_s=[], final_start_s=[],
                          k1_s=[])

    snapshots: list = []
    prefix, prefix_rows, start_i = None, 0, 0
    if resume is not None and 0 < resume[1] <= len(resume[0].snapshots) and resume[0].snapshots[resume[1] - 1]:
        prefix, start_i = resume
        (cur_l, cur_r, k3, roll_pitch, roll_ankle, roll_angle, yaw_prev, t, prefix_rows, n_lift, n_final,
         n_k1) = prefix.snapshots[start_i - 1]
        current = {1: cur_l, -1: cur_r}
        lift_off_s = list(prefix._lift_off_s[:n_lift])
        final_start_s = list(prefix._final_start_s[:n_final])
        k1_s = list(prefix._k1_s[:n_k1])
        snapshots = list(prefix.snapshots[:start_i])
    else:
        t, k3, yaw_prev, roll_pitch, roll_ankle, roll_angle = _start_row(rows, current, side_all, steps, body,
                                                                         params, stand, d_stand)

    k2_all, k3_all, push_offs = _keys_ahead(steps, start_i, current, side_all, places, body, params,
                                            d_hs, d_load, d_max)
    for i in range(start_i, len(steps)):
        step = steps[i]
        side = side_all[2 + i]
        lift, stance, land = current[side], current[-side], places[2 + i]
        t1, t2, t3 = durations[i]
        ctrl = np.asarray(step.swing_control_points_sz, dtype=np.float64).reshape(4, 2)
        a_st, b_land = stance.ankle_sz(body), land.ankle_sz(body)
        k2 = k2_all[i - start_i]
        # K1: mid-swing, the pelvis between K3 and K2 in proportion to time.
        tau_k1 = t3 / (t3 + t1)
        b_k1 = tau_k1 * tau_k1 * (3.0 - 2.0 * tau_k1)
        k1 = np.array([k3[0] + b_k1 * (k2[0] - k3[0]), 0.0])
        k1[1] = _height_for(a_st, k1[0], d_mid)
        swing_k1 = _bezier(ctrl, b_k1)
        k1[1] = min(k1[1], _height_for(swing_k1, k1[0], d_max))
        yaw_k1 = 0.5 * (stance.yaw + 0.5 * (lift.yaw + land.yaw))
        yaw_k2 = 0.5 * (stance.yaw + land.yaw)
        swing = dict(lift=lift, land=land, ctrl=ctrl, off0=roll_ankle - ctrl[0], pitch_off=roll_pitch,
                     ankle_off=roll_angle,
                     unroll_b=params.unroll_fraction * b_k1, body=body, params=params)
        more = i + 1 < len(steps)
        if more:
            # K3: toe-off of the back (stance) foot, which swings next.  Its push-off roll starts
            # in the last ``heel_rise_t1`` of T1 (terminal stance: the heel rises before the
            # other heel strikes) and ends at K3, pitch ~ progress ** roll_exponent.
            k3_next = k3_all[i - start_i]
            if i in push_offs:               # the stance toe touches: it pushes off about it
                k3_next, pitch3, ankle3, angle3, pitch2 = push_offs[i]
                u0, exp_ = _heel_rise_start(a_st, k1, k2, stance, body, params, float(step.rise_m), pitch2)
                stance_t1 = _fixed_leg(stance, body, pitch1=pitch2, roll_u0=u0, roll_exp=exp_)
                stance_t2 = _fixed_leg(stance, body, pitch0=pitch2, pitch1=pitch3)
            else:
                # The toe does not touch (the foot rests on a convex break of the ground): no
                # push-off roll about it; the foot leaves flat, the back leg within reach.
                # Without push-off the flat back ankle would pass its limit as the pelvis goes on,
                # so the double support moves the pelvis only a quarter as far.
                ankle3 = a_st
                k3_next[0] = k2[0] + 0.25 * (k3_next[0] - k2[0])
                k3_next[1] = min(_height_for(b_land, k3_next[0], d_load), _height_for(a_st, k3_next[0], d_max))
                pitch3 = stance.pitch
                hip3, knee3, _ = leg_ik(k3_next, a_st, thigh_m=body.thigh_m, shank_m=body.shank_m)
                angle3 = float(pitch3 - (hip3 - knee3))
                stance_t1 = stance_t2 = _fixed_leg(stance, body)
        else:
            # The last step: no push-off follows, but the back heel still rises as far as the
            # flat ankle would pass its range by heel strike, and comes down again as the walk
            # ends standing (K1, which T3 uses, does not depend on this: a stream stays exact).
            stance_t1, end_pitch = _fixed_leg(stance, body), stance.pitch
            toe = stance.toe_sz(body)
            hip2, knee2, _ = leg_ik(k2, a_st, thigh_m=body.thigh_m, shank_m=body.shank_m)
            flat_ankle = stance.pitch - (float(hip2) - float(knee2))
            if (flat_ankle > body.ankle_max_rad - math.radians(0.5)
                    and toe[1] - stance.toe_ground_z - stance.seat_lift <= 5e-4):
                end_pitch = _heel_strike_roll(k2, stance, body, params, stance.pitch)
                if end_pitch != stance.pitch:
                    u0, exp_ = _heel_rise_start(a_st, k1, k2, stance, body, params, float(step.rise_m), end_pitch)
                    stance_t1 = _fixed_leg(stance, body, pitch1=end_pitch, roll_u0=u0, roll_exp=exp_)
        lift_off_s.append(t)
        # The lifting leg's hip-ankle distance at lift-off, where the T3 reach limit starts from.
        reach_start = math.hypot(k3[0] - roll_ankle[0], k3[1] - roll_ankle[1])
        rows.append(_row(t, t3, EASE_LINEAR, 3, i, a_st, k3, k1, (yaw_prev, yaw_k1),
                         {side: {**_swing_leg(b01=(0.0, tau_k1), **swing), "reach_start": reach_start,
                                 "reach_shift": 1.0 if i == 0 else 0.0},       # the first lifts from standing
                          -side: _fixed_leg(stance, body)}, body=body))
        t += t3
        k1_s.append(t)
        rows.append(_row(t, t1, EASE_LINEAR, 1, i, a_st, k1, k2, (yaw_k1, yaw_k2),
                         {side: _swing_leg(b01=(tau_k1, 1.0), **swing), -side: stance_t1}, body=body))
        t += t1
        current[side] = land
        final_start_s.append(t)
        if more:
            rows.append(_row(t, t2, EASE_LINEAR, 2, i, b_land, k2, k3_next, (yaw_k2, yaw_k2),
                             {side: _fixed_leg(land, body), -side: stance_t2}, body=body))
            t += t2
            yaw_prev = yaw_k2
            k3, roll_pitch, roll_ankle, roll_angle = k3_next, pitch3, ankle3, angle3
            snapshots.append((current[1], current[-1], k3, roll_pitch, roll_ankle, roll_angle, yaw_prev, t,
                              prefix_rows + len(rows), len(lift_off_s), len(final_start_s), len(k1_s)))
        else:
            snapshots.append(None)           # the walk may go on from here: nothing to resume from
        if not more and complete:
            end_pose = _standing(land, stance, body, d_stand)
            yaw_end = 0.5 * (land.yaw + stance.yaw)
            # Standing in a split stance across a rise, the flat back ankle may be out of range:
            # that heel then stays as far up as it needs.
            final_pitch = stance.pitch
            hip_e, knee_e, _ = leg_ik(end_pose, a_st, thigh_m=body.thigh_m, shank_m=body.shank_m)
            if stance.pitch - (float(hip_e) - float(knee_e)) > body.ankle_max_rad - math.radians(3.0):
                toe = stance.toe_sz(body)
                if toe[1] - stance.toe_ground_z - stance.seat_lift <= 5e-4:
                    final_pitch = _heel_strike_roll(end_pose, stance, body, params, stance.pitch)
            rows.append(_row(t, t2 + t3, EASE_OUT, 2, i, b_land, k2, end_pose, (yaw_k2, yaw_end),
                             {side: _fixed_leg(land, body),
                              -side: _fixed_leg(stance, body, pitch0=end_pitch, pitch1=final_pitch)},
                             body=body))
            t += t2 + t3
    horizon = t if complete else k1_s[-1]
    table = PhaseTable(rows, horizon_s=horizon, end_s=t, lift_off_s=lift_off_s, final_start_s=final_start_s,
                       k1_s=k1_s, prefix=prefix, prefix_rows=prefix_rows, snapshots=snapshots)
    table.places = places
    return table


def _start_row(rows: list, current: dict, side_all: list, steps, body: Body, params, stand: np.ndarray,
               d_stand: float):
    """S: standing -> the first lift-off (the lifted foot leaves flat: there is no push-off yet).

    Appends the row; returns the time, K3 pose, pelvis yaw and the lifted foot's pitch, ankle
    and ankle angle at lift-off."""
    first_side = side_all[2]
    c0, a0 = current[-first_side], current[first_side]
    k3 = np.array([c0.s + 0.12 * (float(steps[0].s_m) - c0.s), 0.0])
    k3[1] = min(_height_for(c0.ankle_sz(body), k3[0], d_stand), _height_for(a0.ankle_sz(body), k3[0], d_stand))
    yaw = 0.5 * (a0.yaw + c0.yaw)
    rows.append(_row(0.0, params.start_time_s, EASE_SMOOTH, 2, 0, c0.ankle_sz(body), stand, k3, (yaw, yaw),
                     {first_side: _fixed_leg(a0, body), -first_side: _fixed_leg(c0, body)}, body=body))
    ankle = a0.ankle_sz(body)
    hip0, knee0, _ = leg_ik(k3, ankle, thigh_m=body.thigh_m, shank_m=body.shank_m)
    return params.start_time_s, k3, yaw, a0.pitch, ankle, float(a0.pitch - (hip0 - knee0))


def _standing(a: Placement, b: Placement, body: Body, radius: float) -> np.ndarray:
    sa, sb = a.ankle_sz(body), b.ankle_sz(body)
    s = 0.5 * (sa[0] + sb[0])
    return np.array([s, min(_height_for(sa, s, radius), _height_for(sb, s, radius))])


def _bezier(ctrl: np.ndarray, b: float) -> np.ndarray:
    u = 1.0 - b
    return u**3 * ctrl[0] + 3 * u * u * b * ctrl[1] + 3 * u * b * b * ctrl[2] + b**3 * ctrl[3]


def _slope(profile: GroundProfile, s: float) -> float:
    h = profile.height_at(np.array([s - 0.01, s + 0.01]))
    return float(np.arctan2(h[1] - h[0], 0.02))
