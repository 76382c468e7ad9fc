"""The phase table of a walk: key-frame poses and per-phase interpolation data (paper §5.1).

Each phase (a row of ``PhaseTable``) knows, for its whole duration, how the pelvis moves (an arc
about the stance ankle, paper §5.1: "when a leg is stretching out, we use the ankle as the
center to rotate the pelvis location": radius and angle interpolated between two key poses) and
what each foot does: planted (possibly rolling about its ball, the heel rising before toe-off)
or swinging along its Bezier (paper §5.2) between a lift-off and a landing placement.

Key poses, sagittal (s, z) of the pelvis = the hip joints' midpoint (reconstruction §4):
* K2 (heel strike): ``heel_strike_fraction`` of the way from the back ankle to the front one,
  as high as both legs allow with the front knee at ``knee_heel_strike_rad``;
* K3 (toe-off): ``toe_off_fraction`` of the way, the front knee at ``knee_loading_rad``; the back
  foot has rolled about its ball until its ankle angle is ``toe_off_ankle_rad``;
* K1 (mid-swing): between K3 and K2 in proportion to time, the stance knee at
  ``knee_midstance_rad``, lower if the swing ankle would be out of reach.
The table depends only on the steps known so far, so a stream and a batch build agree.

Split by idea: footfall/core/gait_table.py (the table's data and columns), gait_keys_pushoff.py
(heel rise, heel-strike roll, toe-off), gait_keys_place.py (placements on the ground) and
gait_table_steps.py (every step's rows as arrays over steps); this module builds the walk: its
start, the steps (through gait_table_steps, or one at a time as the reference), its end, and a
stream's table resumed from a snapshot.
"""

from __future__ import annotations

import math

import numpy as np

from footfall.core.body import Body
from footfall.core.gait_keys_place import place_feet
from footfall.core.gait_keys_pushoff import (LEVEL, LevelPushOff, _heel_rise_start, _heel_strike_roll, _level_keys,
                                             _push_offs, heel_up_weight, level_heel_rise_start, level_k3_share,
                                             level_rise_law, level_t2_exponent, level_weight)
from footfall.core.gait_keys_ends import _end_pose, _standing, _start_row
from footfall.core.gait_table_steps import middle_rows, set_leg
from footfall.core.gait_table import (EASE_LINEAR, EASE_OUT, EASE_SMOOTH, FIXED, SWING, PhaseTable, Placement,
                                      _fixed_leg, _height_for, _row, _swing_leg, knee_for_reach_rad, reach_m,
                                      heel_strike_pose, heel_strike_weight, rotate_sz, swing_knee_lift_m)
from footfall.core.ik import leg_ik
from footfall.core.path import Path2D
from footfall.core.profile import GroundProfile

__all__ = ["EASE_LINEAR", "EASE_OUT", "EASE_SMOOTH", "FIXED", "SWING", "LEVEL", "LevelPushOff", "PhaseTable",
           "Placement", "build_table", "knee_for_reach_rad", "level_weight", "reach_m", "rotate_sz"]


def _keys_ahead(steps, start_i: int, current: dict, side_all: list, places: list, body: Body, params,
                d_hs: float, d_load: float, d_max: float):
    """K2 of every step from ``start_i`` on, the K3 start that follows it, and the push-offs.

    These depend only on the placements (not on the time line), so they are computed before
    the per-step pass, the push-offs of all steps in one vectorised call.  Returns (k2 list,
    K3 list (None for the last step), {step index: (K3, pitch3, ankle3, angle3, pitch2)}, the
    level keys, and per step the landing foot at heel strike: (pitch, ankle (2,)))."""
    cur = dict(current)
    k2_all, k3_all, pending, level, strikes, ahead = [], [], [], [], [], []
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
        lam = level_weight(stance, land, body, params.level_push_off)
        touch = stance.toe_sz(body)[1] - stance.toe_ground_z - stance.seat_lift <= 5e-4
        level_s = k2[0] + lam * (a_st[0] + params.level_push_off.k2_fraction * length - k2[0])
        # The front foot strikes heel first (toe up): the K2 heights are those of that ankle.
        weight = heel_strike_weight(ctrl[None, 0, 1], ctrl[None, 3, 1], np.array([land.heel_down]), params)
        p_hs, a_hs = heel_strike_pose(b_land[None], np.array([land.pitch]),
                                      np.array([level_s if lam > 0.0 and touch else k2[0]]), np.array([d_hs_i]),
                                      weight, body, params)
        a_hs = a_hs[0]
        k2[1] = min(_height_for(a_hs, k2[0], d_hs_i), _height_for(a_st, k2[0], d_hs))
        k2_all.append(k2)
        strikes.append((float(p_hs[0]), a_hs))
        k3 = None
        if i + 1 < len(steps):
            # K3: toe-off of the back (stance) foot, which swings next (refined by _push_offs).
            k3 = np.array([a_st[0] + max(params.toe_off_fraction * length, k2[0] - a_st[0]), 0.0])
            k3[1] = _height_for(b_land, k3[0], d_load)
            # (A foot seated higher by _seat touches the ground its yawed toe meets.)
            if stance.toe_sz(body)[1] - stance.toe_ground_z - stance.seat_lift <= 5e-4:
                pending.append((i, stance, k3, k2))
                ahead.append((i, stance, k3, k2, a_st, length, b_land))
        k3_all.append(k3)
        if lam > 0.0 and touch:
            # Level ground: the pelvis further ahead at heel strike, as high as the front leg
            # allows; the back heel is up already (terminal stance).  The same whether or not
            # another step follows (the swing depends on this pose: a stream stays exact).
            s = level_s
            front, back = _height_for(a_hs, s, d_hs_i), _height_for(a_st, s, d_hs)
            level.append((i, stance, np.array([s, front - (1.0 - lam) * max(0.0, front - back)]), lam))
        cur[side] = land
    levels = _level_keys(level, body, params.level_push_off)
    for i, stance, k3, k2, a_st, length, b_land in ahead:
        if i in levels:
            # Level ground, the back heel up at K2: the pelvis goes on at an even pace to a K3
            # further ahead (the back knee about 40 degrees at toe-off; docs/gait.md "Key poses").
            up = float(heel_up_weight(levels[i][1] - stance.pitch, params.level_push_off))
            share = float(level_k3_share(params.toe_off_fraction, levels[i][3], up, params.level_push_off))
            k3[0] = a_st[0] + max(share * length, k2[0] - a_st[0])
            k3[1] = _height_for(b_land, k3[0], d_load)
    return k2_all, k3_all, _push_offs(pending, body, params, d_max), levels, strikes


def build_table(steps, *, profile: GroundProfile, path: Path2D, body: Body, params, initial_left_s_m: float,
                initial_right_s_m: float, initial_z_m: float, complete: bool,
                resume: "tuple[PhaseTable, int] | None" = None, vectorised: bool = True) -> PhaseTable:
    """The phase table of the known ``steps`` (a sequence of plan Footsteps).

    ``resume = (table, i)``: ``table`` was built (same settings) from the same steps before
    index ``i``; its rows before step ``i`` are kept and only the rest is built, so a stream
    that receives a step at a time does a constant amount of work per step.
    ``vectorised=False`` builds every step's rows one at a time (the reference of the array path,
    footfall/core/gait_table_steps.py, which makes all steps but the last at once).
    """
    s_all = [initial_left_s_m, initial_right_s_m] + [float(st.s_m) for st in steps]
    side_all = [1, -1] + [1 if st.foot == "left" else -1 for st in steps]
    # A resumed build reuses the placements it already made (their inputs are the same steps):
    # their headings, positions and settling onto the ground; only the new ones are computed.
    known = getattr(resume[0], "places", []) if resume is not None else []
    keep = min(len(known), 2 + (resume[1] if resume is not None else 0))
    places = known[:keep] + place_feet(steps, s_all, side_all, known[:keep], profile=profile, path=path, body=body,
                                       params=params, initial_z_m=initial_z_m)
    durations = params.timing.phase_durations_s([float(st.rise_m) for st in steps]) if steps else np.zeros((0, 3))
    d_stand = reach_m(params.knee_standing_rad, body)
    current = {1: places[0], -1: places[1]}
    rows: list[dict] = []
    lift_off_s: list[float] = []
    final_start_s: list[float] = []
    k1_s: list[float] = []
    t = 0.0
    if not steps:
        stand = _standing(places[0], places[1], body, d_stand)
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
                                                                         params, d_stand)

    block, last_keys = None, None
    if vectorised and params.heel_rise_t1 >= 1.0 and params.level_push_off.heel_rise_t1 >= 1.0:
        # Every step's rows at once (footfall/core/gait_table_steps.py) but the last step's stance
        # foot in T1 and its end, below: the rows a stream has evaluated are never rebuilt
        # another way (the last step's T3 and T1 rows come from the same code as the others').
        block, start_i, t, k3, yaw_prev, roll_pitch, roll_ankle, roll_angle, last_keys = middle_rows(
            steps, start_i, current, side_all, places, durations, rows, snapshots, lift_off_s, k1_s, final_start_s,
            t, k3, yaw_prev, (roll_pitch, roll_ankle, roll_angle), prefix_rows, body, params)
    t = _last_steps(steps, start_i, current, side_all, places, durations, rows, lift_off_s, k1_s, final_start_s,
                    snapshots, t, k3, yaw_prev, (roll_pitch, roll_ankle, roll_angle), block,
                    None if block is None else len(block["t0"]) - 1, prefix_rows, complete, body, params, last_keys)
    horizon = t if complete else k1_s[-1]
    table = PhaseTable(rows, horizon_s=horizon, end_s=t, lift_off_s=lift_off_s, final_start_s=final_start_s,
                       k1_s=k1_s, prefix=prefix, prefix_rows=prefix_rows, snapshots=snapshots)
    table.places = places
    return table


def _last_steps(steps, start_i: int, current: dict, side_all: list, places: list, durations: np.ndarray, rows: list,
                lift_off_s: list, k1_s: list, final_start_s: list, snapshots: list, t: float, k3: np.ndarray,
                yaw_prev: float, roll: tuple, block: dict | None, block_row: int | None, prefix_rows: int,
                complete: bool, body: Body, params, keys: tuple | None = None, end: tuple | None = None) -> float:
    """The rows of steps ``start_i``.. one at a time (all of them for the reference, else only
    the last step's stance foot, into row ``block_row`` of the column ``block``, and the walk's
    end), appended to ``rows``, their times and snapshots; returns the time at the end.
    ``keys``: _keys_ahead's result, when the caller made it; ``end``: the last step's
    ``_end_pose``, when the caller made it (``_end_poses`` of many walks)."""
    roll_pitch, roll_ankle, roll_angle = roll
    d_mid, d_max = reach_m(params.knee_midstance_rad, body), body.leg_m - params.reach_margin_m
    if keys is None:
        d_hs, d_load = reach_m(params.knee_heel_strike_rad, body), reach_m(params.knee_loading_rad, body)
        keys = _keys_ahead(steps, start_i, current, side_all, places, body, params, d_hs, d_load, d_max)
    k2_all, k3_all, push_offs, levels, strikes = keys
    for i in range(start_i, len(steps)):
        step = steps[i]
        side = side_all[2 + i]
        lift, stance, land = current[side], current[-side], places[2 + i]
        t1, t2, t3 = durations[i]
        ctrl = np.asarray(step.swing_control_points_sz, dtype=np.float64).reshape(4, 2)
        a_st, b_land = stance.ankle_sz(body), land.ankle_sz(body)
        k2 = k2_all[i - start_i]
        p_hs, a_hs = strikes[i - start_i]         # the landing foot at heel strike (heel first)
        # K1: mid-swing, the pelvis between K3 and K2 in proportion to time.
        tau_k1 = t3 / (t3 + t1)
        b_k1 = tau_k1 * tau_k1 * (3.0 - 2.0 * tau_k1)
        k1 = np.array([k3[0] + b_k1 * (k2[0] - k3[0]), 0.0])
        k1[1] = _height_for(a_st, k1[0], d_mid)
        swing_k1 = _bezier(ctrl, b_k1)
        k1[1] = min(k1[1], _height_for(swing_k1, k1[0], d_max))
        yaw_k1 = 0.5 * (stance.yaw + 0.5 * (lift.yaw + land.yaw))
        yaw_k2 = 0.5 * (stance.yaw + land.yaw)
        landed = _landed_leg(land, p_hs, body, params)
        more = i + 1 < len(steps)
        t1_pivot, lam, pitch2_level = a_st, 0.0, None
        if i in levels:
            k2, pitch2_level, t1_pivot, lam = levels[i]
        up2 = 0.0 if pitch2_level is None else float(heel_up_weight(pitch2_level - stance.pitch, params.level_push_off))
        if more:
            # K3: toe-off of the back (stance) foot, which swings next.  Its push-off roll starts
            # in the last ``heel_rise_t1`` of T1 (terminal stance: the heel rises before the
            # other heel strikes) and ends at K3, pitch ~ progress ** roll_exponent.
            k3_next = k3_all[i - start_i]
            if i in push_offs:               # the stance toe touches: it pushes off about it
                k3_next, pitch3, ankle3, angle3, pitch2 = push_offs[i]
                pitch2 = pitch2 if pitch2_level is None else pitch2_level
                if lam > 0.0:
                    stance_t1 = _level_rise(stance, t1_pivot, k1, k2, pitch2, float(step.rise_m), lam, float(t1),
                                            body, params)
                else:
                    u0, exp_ = _heel_rise_start(a_st, k1, k2, stance, body, params, float(step.rise_m), pitch2)
                    stance_t1 = _fixed_leg(stance, body, pitch1=pitch2, roll_u0=u0, roll_exp=exp_)
                stance_t2 = _fixed_leg(stance, body, pitch0=pitch2, pitch1=pitch3,
                                       roll_exp=float(level_t2_exponent(lam, up2, params.level_push_off)))
            else:
                # The toe does not touch (the foot rests on a convex break of the ground): no
                # push-off roll about it; the foot leaves flat, the back leg within reach.
                # Without push-off the flat back ankle would pass its limit as the pelvis goes on,
                # so the double support moves the pelvis only a quarter as far.
                ankle3 = a_st
                k3_next[0] = k2[0] + 0.25 * (k3_next[0] - k2[0])
                k3_next[1] = min(_height_for(b_land, k3_next[0], reach_m(params.knee_loading_rad, body)),
                                 _height_for(a_st, k3_next[0], d_max))
                pitch3 = stance.pitch
                hip3, knee3, _ = leg_ik(k3_next, a_st, thigh_m=body.thigh_m, shank_m=body.shank_m)
                angle3 = float(pitch3 - (hip3 - knee3))
                stance_t1 = stance_t2 = _fixed_leg(stance, body)
        else:
            # The last step: no push-off follows, but the back heel still rises as far as the
            # flat ankle would pass its range by heel strike, and comes down again as the walk
            # ends standing (K1, which T3 uses, does not depend on this: a stream stays exact).
            stance_t1, end_pitch = _fixed_leg(stance, body), stance.pitch
            end_pose, final_pitch = end if end is not None else _end_pose(
                land, stance, body, params, reach_m(params.knee_standing_rad, body))
            if pitch2_level is not None:
                # Level ground: the heel is up at K2 as if the walk went on (the K2 pose is the
                # same), or as far as it stays up standing, if that is further (a split stance).
                end_pitch = min(pitch2_level, final_pitch)
                stance_t1 = _level_rise(stance, t1_pivot, k1, k2, end_pitch, float(step.rise_m), lam, float(t1),
                                        body, params)
            else:
                toe = stance.toe_sz(body)
                hip2, knee2, _ = leg_ik(k2, a_st, thigh_m=body.thigh_m, shank_m=body.shank_m)
                flat_ankle = stance.pitch - (float(hip2) - float(knee2))
                if (flat_ankle > body.ankle_max_rad - math.radians(0.5)
                        and toe[1] - stance.toe_ground_z - stance.seat_lift <= 5e-4):
                    end_pitch = _heel_strike_roll(k2, stance, body, params, stance.pitch)
                    if end_pitch != stance.pitch:
                        u0, exp_ = _heel_rise_start(a_st, k1, k2, stance, body, params, float(step.rise_m),
                                                    end_pitch)
                        stance_t1 = _fixed_leg(stance, body, pitch1=end_pitch, roll_u0=u0, roll_exp=exp_)
        if block is not None:
            # (the last step's T3 and T1 rows are the block's last two: its stance foot goes in)
            set_leg(block, block_row, 0 if side == -1 else 1, stance_t1)
        else:
            knee_lift = swing_knee_lift_m(ctrl[None], (roll_ankle - ctrl[0])[None], np.array([b_k1]), k1[None], body,
                                          params)
            swing = dict(lift=lift, land=land, ctrl=ctrl, off0=roll_ankle - ctrl[0], pitch_off=roll_pitch,
                         ankle_off=roll_angle, unroll_b=params.unroll_fraction * b_k1, body=body, params=params,
                         knee_lift=(float(knee_lift[0]), b_k1), land_ankle=a_hs, land_pitch=p_hs)
            lift_off_s.append(t)
            # The lifting leg's hip-ankle distance at lift-off, where the T3 reach limit starts from.
            reach_start = math.hypot(k3[0] - roll_ankle[0], k3[1] - roll_ankle[1])
            rows.append(_row(t, t3, EASE_LINEAR, 3, i, a_st, k3, k1, (yaw_prev, yaw_k1),
                             {side: {**_swing_leg(b01=(0.0, tau_k1), **swing), "reach_start": reach_start,
                                     "reach_shift": 1.0 if i == 0 else 0.0},       # the first lifts from standing
                              -side: _fixed_leg(stance, body)}, body=body))
            t += t3
            k1_s.append(t)
            rows.append(_row(t, t1, EASE_LINEAR, 1, i, t1_pivot, k1, k2, (yaw_k1, yaw_k2),
                             {side: _swing_leg(b01=(tau_k1, 1.0), **swing), -side: stance_t1}, body=body))
            t += t1
        current[side] = land
        if block is None:
            final_start_s.append(t)
        if more:
            rows.append(_row(t, t2, EASE_LINEAR, 2, i, a_hs, k2, k3_next, (yaw_k2, yaw_k2),
                             {side: landed, -side: stance_t2}, body=body))
            t += t2
            yaw_prev = yaw_k2
            k3, roll_pitch, roll_ankle, roll_angle = k3_next, pitch3, ankle3, angle3
            snapshots.append((current[1], current[-1], k3, roll_pitch, roll_ankle, roll_angle, yaw_prev, t,
                              prefix_rows + len(rows), len(lift_off_s), len(final_start_s), len(k1_s)))
        else:
            snapshots.append(None)           # the walk may go on from here: nothing to resume from
        if not more and complete:
            yaw_end = 0.5 * (land.yaw + stance.yaw)
            if (lam > 0.0 and end_pitch != final_pitch) or p_hs != land.pitch:
                # Level ground: the raised back heel comes down first (a foot's roll cannot ease
                # out: it would still move in the last frame), then the pelvis comes to rest on
                # the rest of the eased arc over the usual time (a nearly straight knee amplifies
                # any late motion of the pelvis).  So does the front foot that struck heel first.
                a = params.level_push_off.end_split
                ue = a + a * a - a * a * a                 # the eased time of the one-row end there
                dur = params.level_push_off.end_heel_t2 * t2
                mid, yaw_mid = _arc_point(a_hs, k2, end_pose, ue, body), yaw_k2 + ue * (yaw_end - yaw_k2)
                rows.append(_row(t, dur, EASE_LINEAR, 2, i, a_hs, k2, mid, (yaw_k2, yaw_mid),
                                 {side: landed,
                                  -side: _fixed_leg(stance, body, pitch0=end_pitch, pitch1=final_pitch,
                                                    roll_exp=params.level_push_off.end_exponent)}, body=body))
                rows.append(_row(t + dur, t2 + t3, EASE_OUT, 2, i, a_hs, mid, end_pose, (yaw_mid, yaw_end),
                                 {side: _fixed_leg(land, body),
                                  -side: _fixed_leg(stance, body, pitch0=final_pitch, pitch1=final_pitch)},
                                 body=body))
                t += dur
            else:
                rows.append(_row(t, t2 + t3, EASE_OUT, 2, i, a_hs, k2, end_pose, (yaw_k2, yaw_end),
                                 {side: landed,
                                  -side: _fixed_leg(stance, body, pitch0=end_pitch, pitch1=final_pitch)},
                                 body=body))
            t += t2 + t3
    return t


def _level_rise(stance: Placement, pivot: np.ndarray, k1: np.ndarray, k2: np.ndarray, pitch2: float,
                rise_m: float, lam: float, t1_s: float, body: Body, params) -> dict:
    """The stance foot of a level T1, its heel rising toward ``pitch2``: over the whole T1 with
    the default law (a nearly straight knee bends ~10x faster than the heel rises, so a later,
    faster rise would pass the joint speed limit), later only if ``heel_rise_t1`` asks for it."""
    start, exp_ = level_rise_law(params, rise_m, lam)
    u0 = 0.0
    if start > 0.0:
        u0, exp_ = level_heel_rise_start(pivot, k1, k2, stance, body, params, pitch2, t1_s, start, exp_)
    return _fixed_leg(stance, body, pitch1=pitch2, roll_u0=u0, roll_exp=exp_)


def _arc_point(pivot: np.ndarray, k0: np.ndarray, k1: np.ndarray, ue: float, body: Body) -> np.ndarray:
    """The pelvis of a row from ``k0`` to ``k1`` about ``pivot`` at eased time ``ue`` (as the
    frames move it: knee and arc angle interpolated)."""
    r0 = knee_for_reach_rad(math.hypot(k0[0] - pivot[0], k0[1] - pivot[1]), body)
    r1 = knee_for_reach_rad(math.hypot(k1[0] - pivot[0], k1[1] - pivot[1]), body)
    th0 = math.atan2(k0[0] - pivot[0], k0[1] - pivot[1])
    th1 = math.atan2(k1[0] - pivot[0], k1[1] - pivot[1])
    radius = reach_m(r0 + ue * (r1 - r0), body)
    th = th0 + ue * (th1 - th0)
    return np.array([pivot[0] + radius * math.sin(th), pivot[1] + radius * math.cos(th)])


def _landed_leg(land: Placement, p_hs: float, body: Body, params) -> dict:
    """The foot that has just struck the ground, in the phase after heel strike: rolling down
    about its heel from ``p_hs`` (toe up) to flat (the heel rocker of loading), or flat."""
    if p_hs == land.pitch:
        return _fixed_leg(land, body)
    return _fixed_leg(land, body, pitch0=p_hs, pitch1=land.pitch, heel_pivot=True)


def _bezier(ctrl: np.ndarray, b: float) -> np.ndarray:
    u = 1.0 - b
    return u**3 * ctrl[0] + 3 * u * u * b * ctrl[1] + 3 * u * b * b * ctrl[2] + b**3 * ctrl[3]
