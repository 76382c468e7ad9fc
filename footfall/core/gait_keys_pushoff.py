"""The push-off of the phase table: heel rise, heel-strike roll and toe-off (paper §5.1; SPEC §3).

The stance foot of a step rolls about its ball, its toes still on the ground (it never slides;
gait_table.roll_offsets_sz): its heel rises in
terminal stance (T1) toward its pitch at the other foot's heel strike (K2), and the roll goes on
through double support (T2) to toe-off (K3), where its ankle is at ``toe_off_ankle_rad``.

* ``_push_offs``: K3 and the Table-1 heel-strike pitch of every step, vectorised over steps;
* ``_level_keys``: on level ground (``level_weight`` > 0) K2 further ahead with the back heel up
  already (``GaitParams.level_push_off``, docs/gait.md "Key poses"), so that the stance hip is extended around the
  other heel strike, as in adult gait (about -10..-20 degrees, reconstruction §9);
* ``_heel_rise_start`` / ``level_heel_rise_start``: when in T1 the heel starts to rise.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from footfall.core import turning
from footfall.core.body import Body
from footfall.core.gait_table import Placement, knee_for_reach_rad, roll_offsets_sz
from footfall.core.ik import leg_ik


@dataclass(frozen=True, slots=True, kw_only=True)
class LevelPushOff:
    """The push-off on level ground (docs/gait.md "Key poses"); blended out by ``level_weight``."""

    k2_fraction: float = 0.58                  # pelvis at K2, from the back ankle toward the front one
    back_knee_rad: float = math.radians(8.0)   # back knee at K2 at least this bent (heel already up)
    heel_rise_t1: float = 1.0                  # the heel rises over this last share of T1 (see _level_rise)
    roll_exponent: float = 2.0
    t2_exponent: float = 1.3                   # the double-support roll starts slower than it ends
    # A back heel well up at K2 (terminal stance) goes on at an even pace: K3 further ahead, the
    # double-support roll even; a heel barely up (long steps, the walk's first) keeps the above.
    k3_fraction: float = 0.78                  # pelvis at K3 (toe-off), from the back ankle forward
    k3_t2_exponent: float = 1.0                # ... and the double-support roll ~ u**this
    k3_roll_from_rad: float = math.radians(8.0)    # from this back-foot roll at K2 ...
    k3_roll_full_rad: float = math.radians(14.0)   # ... fully from this one (smoothly between)
    margin_rad: float = math.radians(2.0)      # ankle kept this far inside its dorsiflexion limit
    knee_speed_share: float = 0.8              # ... and the knee below this share of the speed limit
    rise_m: float = 0.03                       # weight 0 from this height difference of the two ankles
    pitch_rad: float = math.radians(4.0)       # ... or this ground slope under either foot
    yaw_rad: float = math.radians(30.0)        # ... or this heading difference of the feet (a turn)
    end_exponent: float = 0.7                  # walk's end: the raised back heel comes down sooner than linear
    end_split: float = 0.8                     # ... while the pelvis goes this share of the end's eased arc,
    end_heel_t2: float = 2.0                   # ... in this many double-support times; then it comes to rest as usual

    def __post_init__(self) -> None:
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f"level_push_off.{field.name} must be a finite number, got {value!r}")
        for name in ("k2_fraction", "k3_fraction", "heel_rise_t1", "knee_speed_share", "end_split"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"level_push_off.{name} must be in [0, 1], got {getattr(self, name)!r}")
        for name in ("roll_exponent", "t2_exponent", "k3_t2_exponent", "k3_roll_full_rad", "end_exponent", "end_heel_t2", "rise_m", "pitch_rad", "yaw_rad"):
            if getattr(self, name) <= 0:
                raise ValueError(f"level_push_off.{name} must be > 0, got {getattr(self, name)!r}")
        if self.margin_rad < 0:
            raise ValueError(f"level_push_off.margin_rad must be >= 0, got {self.margin_rad!r}")
        if not 0.0 <= self.k3_roll_from_rad < self.k3_roll_full_rad:
            raise ValueError("level_push_off.k3_roll_from must be >= 0 and below k3_roll_full, got "
                             f"{math.degrees(self.k3_roll_from_rad):g} and {math.degrees(self.k3_roll_full_rad):g} deg")


LEVEL = LevelPushOff()   # the defaults (GaitParams.level_push_off); readers take it from params

# The back ankle at heel strike is kept this far inside its dorsiflexion limit by the heel's rise:
# the frames' pelvis, lowered between keys, bends that leg a little more than the key pose does.
K2_ANKLE_MARGIN_RAD = math.radians(3.0)


def level_weight(back: "Placement", front: "Placement", body: Body, push: LevelPushOff = LEVEL) -> float:
    """1 on level ground, down to 0 at ``push.rise_m`` of height difference or ``push.pitch_rad``
    of slope (slopes and stairs keep the Table-1 push-off: they add dorsiflexion of their own);
    ``push`` is ``GaitParams.level_push_off``."""
    rise = abs(float(front.ankle_sz(body)[1] - back.ankle_sz(body)[1]))
    slope = max(abs(back.pitch), abs(front.pitch))
    turn = abs(float(turning.wrap_rad(front.yaw - back.yaw)))
    return (max(0.0, 1.0 - rise / push.rise_m) * max(0.0, 1.0 - slope / push.pitch_rad)
            * max(0.0, 1.0 - turn / push.yaw_rad))


def toe_off_cost(pitch: np.ndarray, ankle: np.ndarray, pelvis: np.ndarray, reach: float, body: Body, params):
    """For back-foot rolls ``pitch`` (m, g) with ankles ``ankle`` (m, g, 2) under pelvis
    positions ``pelvis`` (m, 2): the pelvis height each roll allows (m, g), the ankle angle
    (m, g, rad) and the K3 choice's cost (ankle-angle error + 5 rad/m of lowering, +10 near a
    limit).  Shared by the per-step and the all-steps table builders, which must agree."""
    ds = np.minimum(np.abs(ankle[..., 0] - pelvis[:, 0, None]), reach)
    z = np.minimum(pelvis[:, 1, None], ankle[..., 1] + np.sqrt(reach * reach - ds * ds))
    hips = np.stack([np.broadcast_to(pelvis[:, 0, None], z.shape), z], axis=-1)
    hip, knee, _ = leg_ik(hips, ankle, thigh_m=body.thigh_m, shank_m=body.shank_m)
    angle = pitch - (hip - knee)
    cost = np.abs(angle - params.toe_off_ankle_rad) + 5.0 * (pelvis[:, 1, None] - z)
    cost = np.where((angle < body.ankle_min_rad + 0.05) | (hip < body.hip_min_rad + 0.05), cost + 10.0, cost)
    return z, angle, cost


def _push_offs(pending: list, body: Body, params, reach: float) -> dict:
    """Toe-off (K3) and the heel-strike roll of each ``(step, back foot, K3 start, K2)``.

    K3: roll the back foot about its ball until its ankle angle reaches the target; every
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
    z, angle, cost = toe_off_cost(pitch, ankle, pelvis, reach, body, params)
    m = np.arange(len(pending))
    j = np.argmin(cost, axis=1)
    pitch3 = pitch[m, j]
    back = np.array([p[1].pitch for p in pending])
    nominal = back + params.heel_strike_roll_share * (pitch3 - back)
    hip, knee, ok = leg_ik(np.broadcast_to(k2[:, None, :], ankle.shape), ankle, thigh_m=body.thigh_m,
                           shank_m=body.shank_m)
    fine = ok & (pitch - (hip - knee) <= body.ankle_max_rad - K2_ANKLE_MARGIN_RAD) & (pitch <= nominal[:, None] + 1e-12)
    pitch2 = np.where(fine.any(axis=1), pitch[m, np.argmax(fine, axis=1)], nominal)
    return {p[0]: (np.array([pelvis[q, 0], z[q, j[q]]]), float(pitch3[q]), ankle[q, j[q]], float(angle[q, j[q]]),
                   float(pitch2[q])) for q, p in enumerate(pending)}


def heel_up_weight(roll_rad, push: LevelPushOff):
    """0..1, smoothly: how far the back foot's roll at K2 (|pitch at K2 - flat pitch|, rad; a
    number or an array) is from ``k3_roll_from_rad`` to ``k3_roll_full_rad``."""
    x = np.clip((np.abs(roll_rad) - push.k3_roll_from_rad) / (push.k3_roll_full_rad - push.k3_roll_from_rad),
                0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def level_k3_share(toe_off_fraction: float, lam, up, push: LevelPushOff):
    """The K3 pelvis's share of the step from the back ankle: ``toe_off_fraction``, moved toward
    ``k3_fraction`` by the level weight ``lam`` times the heel-up weight ``up``."""
    return toe_off_fraction + lam * up * (push.k3_fraction - toe_off_fraction)


def level_t2_exponent(lam, up, push: LevelPushOff):
    """The double-support roll's exponent: 1 off level ground, ``t2_exponent`` for a heel barely
    up at K2, ``k3_t2_exponent`` for one well up."""
    return 1.0 + lam * (push.t2_exponent + up * (push.k3_t2_exponent - push.t2_exponent) - 1.0)


def _level_keys(level: list, body: Body, push: LevelPushOff = LEVEL) -> dict:
    """K2 on level ground of each ``(step, back foot, level K2, weight)``: the least heel rise that
    lets the back leg reach the K2 pelvis with its knee at least ``push.back_knee_rad``, inside
    the ankle range, so that the hip is extended around the other heel strike (terminal stance).
    Returns {step: (K2, back pitch at K2, T1 arc pivot, weight)}; steps with no such pitch keep
    the Table-1 K2.  All steps at once over _ROLL_GRID."""
    if not level:
        return {}
    k2 = np.array([p[2] for p in level])
    rolled = [p[1].rolled(body) for p in level]
    pitch = np.stack([q[0] for q in rolled])                        # (m, g)
    ankle = np.stack([q[1] for q in rolled])                        # (m, g, 2)
    hip, knee, ok = leg_ik(np.broadcast_to(k2[:, None, :], ankle.shape), ankle, thigh_m=body.thigh_m,
                           shank_m=body.shank_m)
    good = (ok & (knee >= push.back_knee_rad) & (pitch - (hip - knee) <= body.ankle_max_rad - K2_ANKLE_MARGIN_RAD)
            & (hip >= body.hip_min_rad + 0.05))
    found, j = good.any(axis=1), np.argmax(good, axis=1)
    out = {}
    for q, (i, back, _, lam) in enumerate(level):
        if found[q]:
            a_st = back.ankle_sz(body)
            # The T1 pelvis arc turns about a point between the flat ankle and the ankle at K2
            # (the flat ankle is out of the leg's reach from the level K2).
            out[i] = (k2[q], float(pitch[q, j[q]]), a_st + lam * (ankle[q, j[q]] - a_st), lam)
    return out


def _roll_exponent(params, rise_m: float) -> float:
    """The terminal-stance roll's exponent: ``roll_exponent`` on level ground (a late heel rise
    that starts slowly, so the straight knee bends steadily), 1 on stairs (blended by the rise)."""
    w = min(1.0, abs(rise_m) / params.full_rise_m)
    return 1.0 + (1.0 - w) * (params.roll_exponent - 1.0)


def _heel_rise_start(a_st: np.ndarray, k1: np.ndarray, k2: np.ndarray, stance: Placement, body: Body,
                     params, rise_m: float = 0.0, pitch2: float | None = None, *, pivot: np.ndarray | None = None,
                     level: float = 0.0, t1_s: float = 0.27) -> tuple[float, float]:
    """Share of T1 after which the stance heel starts to rise toward ``pitch2`` (its pitch at
    heel strike): the last ``heel_rise_t1`` on level ground (the hip extends over a flat foot
    first, terminal stance), all of T1 on stairs (blended by the rise); earlier where, rolling
    with the roll law from there, the ankle would come within ``heel_rise_margin_rad`` of its
    dorsiflexion limit as the pelvis goes over it (long strides), and failing that from the start
    of T1 with a linear roll.  Returns (start, roll exponent)."""
    w = min(1.0, abs(rise_m) / params.full_rise_m)
    start = (1.0 - w) * (1.0 - params.heel_rise_t1)
    exp_ = _roll_exponent(params, rise_m)
    if level > 0.0:
        return level_heel_rise_start(pivot, k1, k2, stance, body, params, pitch2, t1_s,
                                     *level_rise_law(params, rise_m, level))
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
        dx, dz = roll_offsets_sz(p, p0, body)
        ankle = np.stack([toe[0] - dx, toe[1] - dz], axis=-1)
        hip, knee, _ = leg_ik(hips, ankle, thigh_m=body.thigh_m, shank_m=body.shank_m)
        if (p - (hip - knee)).max() <= limit:
            return float(u0), exp_
    return 0.0, 1.0


def level_rise_law(params, rise_m: float, level: float) -> tuple[float, float]:
    """The latest heel-rise start (share of T1) and the roll exponent of a step with level weight
    ``level``: the Table-1 law (``heel_rise_t1``, ``roll_exponent``, by the rise) blended toward
    ``params.level_push_off``'s."""
    w = min(1.0, abs(rise_m) / params.full_rise_m)
    start = (1.0 - w) * (1.0 - params.heel_rise_t1)
    exp_ = _roll_exponent(params, rise_m)
    push = params.level_push_off
    return start + level * (1.0 - push.heel_rise_t1 - start), exp_ + level * (push.roll_exponent - exp_)


def level_knee_step_rad(body: Body, t1_s: float, samples: int, push: LevelPushOff = LEVEL) -> float:
    """The knee change allowed between two of ``samples`` samples of a T1 of ``t1_s``."""
    return push.knee_speed_share * body.joint_speed_max_rad_s * t1_s / (samples - 1)


def level_heel_rise_start(pivot, k1, k2, stance: Placement, body: Body, params, pitch2: float, t1_s: float,
                          start: float, exp_: float) -> tuple[float, float]:
    """The latest heel-rise start (share of T1, from ``start`` back) whose roll toward ``pitch2``
    keeps the stance leg within reach, its ankle ``params.level_push_off.margin_rad`` inside the dorsiflexion limit
    and its knee below its ``knee_speed_share`` of the joint speed limit, along the pelvis arc the
    frames follow (knee-interpolated radius about ``pivot``, as footfall/core/gait_eval.py moves it)."""
    u = np.linspace(0.0, 1.0, 41)
    r0, r1 = knee_for_reach_rad(math.hypot(k1[0] - pivot[0], k1[1] - pivot[1]), body), \
        knee_for_reach_rad(math.hypot(k2[0] - pivot[0], k2[1] - pivot[1]), body)
    th0 = math.atan2(k1[0] - pivot[0], k1[1] - pivot[1])
    th1 = math.atan2(k2[0] - pivot[0], k2[1] - pivot[1])
    knee_arc, th = r0 + u * (r1 - r0), th0 + u * (th1 - th0)
    radius = np.sqrt(body.thigh_m**2 + body.shank_m**2 + 2 * body.thigh_m * body.shank_m * np.cos(knee_arc))
    hips = np.stack([pivot[0] + radius * np.sin(th), pivot[1] + radius * np.cos(th)], axis=-1)
    p0, toe = stance.pitch, stance.toe_sz(body)
    push = params.level_push_off
    limit = body.ankle_max_rad - push.margin_rad
    speed = level_knee_step_rad(body, t1_s, len(u), push)                   # rad per sample
    for u0 in np.arange(start, -1e-9, -0.025):
        local = np.clip((u - u0) / max(1.0 - u0, 1e-9), 0.0, 1.0)
        p = p0 + local ** exp_ * (pitch2 - p0)
        dx, dz = roll_offsets_sz(p, p0, body)
        ankle = np.stack([toe[0] - dx, toe[1] - dz], axis=-1)
        hip, knee, ok = leg_ik(hips, ankle, thigh_m=body.thigh_m, shank_m=body.shank_m)
        reach = np.hypot(*(ankle - hips).T) <= body.leg_m - params.reach_margin_m
        if reach.all() and (p - (hip - knee)).max() <= limit and np.abs(np.diff(knee)).max() <= speed:
            return float(u0), exp_
    return 0.0, exp_


def _heel_strike_roll(pelvis: np.ndarray, back: Placement, body: Body, params, pitch3: float) -> float:
    """Back-foot pitch at K2: a share of the push-off roll, more if the ankle would pass its
    dorsiflexion limit (long strides lift the heel sooner; reconstruction §9)."""
    return float(_heel_strike_rolls(np.asarray(pelvis, dtype=np.float64)[None], [back], body, params,
                                    np.array([pitch3], dtype=np.float64))[0])


def _heel_strike_rolls(pelvis: np.ndarray, backs: list, body: Body, params, pitch3: np.ndarray) -> np.ndarray:
    """``_heel_strike_roll`` of many back feet at once (pelvis (m, 2), ``backs`` m Placements,
    ``pitch3`` (m,)): their pitches at K2 (m,), elementwise the same operations (many walks'
    ends, footfall/core/gait_tables_many.py, and one walk's share this code)."""
    back_pitch = np.array([b.pitch for b in backs], dtype=np.float64)
    nominal = back_pitch + params.heel_strike_roll_share * (pitch3 - back_pitch)
    rolled = [b.rolled(body) for b in backs]
    pitch = np.stack([q[0] for q in rolled])                        # (m, g)
    ankle = np.stack([q[1] for q in rolled])                        # (m, g, 2)
    hip, knee, ok = leg_ik(np.broadcast_to(pelvis[:, None, :], ankle.shape), ankle, thigh_m=body.thigh_m,
                           shank_m=body.shank_m)
    fine = ok & (pitch - (hip - knee) <= body.ankle_max_rad - K2_ANKLE_MARGIN_RAD) & (pitch <= nominal[:, None] + 1e-12)
    first = pitch[np.arange(len(backs)), np.argmax(fine, axis=1)]
    return np.where(fine.any(axis=1), first, nominal)
