"""The numpy reference of the swing foot's pitch and the per-swing lift (paper §5.2): the sole's
clearance over the polyline ground, the smooth sin(pi b) rise that covers a riser or a bump in the
swing's way, decided by a rule that converges as samples are added (docs/gait.md "Swing lift and
sampling").

Part of the reference of footfall/core/gait_ref.py (which re-exports these names); the kernels in
gait_jit.py take the same steps and constants (LIFT_*).
"""

from __future__ import annotations

import numpy as np

from footfall.core.body import Body
from footfall.core.gait_keys import SWING, PhaseTable, rotate_sz
from footfall.core.gait_ref_swing import _smooth
from footfall.core.ik import leg_ik
from footfall.core.profile import GroundProfile


def _vertices_lift(sv, zv, i0: np.ndarray, i1: np.ndarray, heel_sz: np.ndarray, slope: np.ndarray,
                   lift: np.ndarray) -> np.ndarray:
    """``lift`` raised to clear the profile vertices ``i0[k]..i1[k] - 1`` under each sole line
    (through ``heel_sz`` with ``slope``)."""
    k = int((i1 - i0).max()) if len(i0) else 0
    if k > 0:
        idx = i0[:, None] + np.arange(k)
        inside = idx < i1[:, None]
        idx = np.minimum(idx, len(sv) - 1)
        line = heel_sz[:, 1, None] + (sv[idx] - heel_sz[:, 0, None]) * slope[:, None]
        lift = np.maximum(lift, np.where(inside, zv[idx] - line, -np.inf).max(axis=1))
    return lift


def _sole_lift_m(profile: GroundProfile, heel_sz: np.ndarray, toe_sz: np.ndarray) -> np.ndarray:
    """How far a sole segment (heel, toe: (k, 2)) must rise to clear the polyline ground."""
    sv, zv = profile.vertices_sz[:, 0], profile.vertices_sz[:, 1]
    lo, hi = np.minimum(heel_sz[:, 0], toe_sz[:, 0]), np.maximum(heel_sz[:, 0], toe_sz[:, 0])
    ds = toe_sz[:, 0] - heel_sz[:, 0]
    slope = (toe_sz[:, 1] - heel_sz[:, 1]) / np.where(np.abs(ds) > 1e-12, ds, 1.0)
    lift = np.maximum(profile.height_max_at(heel_sz[:, 0]) - heel_sz[:, 1],
                      profile.height_max_at(toe_sz[:, 0]) - toe_sz[:, 1])
    i0 = np.searchsorted(sv, lo, side="left")
    i1 = np.searchsorted(sv, hi, side="right")
    lift = _vertices_lift(sv, zv, i0, i1, heel_sz, slope, lift)
    return np.maximum(lift, 0.0)


SOLE_END_M = 1e-3        # (gait_jit_ground.SOLE_END_M, the same value and why)


def _sole_lift_inside_m(profile: GroundProfile, heel_sz: np.ndarray, toe_sz: np.ndarray) -> np.ndarray:
    """``_sole_lift_m`` with the ground under each end of the sole taken ``SOLE_END_M`` inside it
    and the vertices strictly between those points: a sole that ends less than that past a riser
    (a foot landing flush against the step up ahead) touches the riser's face, it is not inside
    the step above.  The per-frame lift uses it; ``_sole_lift_m``'s conservative ends (the higher
    limit) stay in the swing-lift rule, whose crossings rest on them."""
    sv, zv = profile.vertices_sz[:, 0], profile.vertices_sz[:, 1]
    forward = heel_sz[:, 0] < toe_sz[:, 0]
    lo = np.minimum(heel_sz[:, 0], toe_sz[:, 0]) + SOLE_END_M
    hi = np.maximum(heel_sz[:, 0], toe_sz[:, 0]) - SOLE_END_M
    ds = toe_sz[:, 0] - heel_sz[:, 0]
    slope = (toe_sz[:, 1] - heel_sz[:, 1]) / np.where(np.abs(ds) > 1e-12, ds, 1.0)
    h_heel = profile.height_at(np.where(forward, lo, hi))
    h_toe = profile.height_at(np.where(forward, hi, lo))
    lift = np.maximum(h_heel - heel_sz[:, 1], h_toe - toe_sz[:, 1])
    i0 = np.searchsorted(sv, lo, side="right")
    i1 = np.searchsorted(sv, hi, side="left")
    lift = _vertices_lift(sv, zv, i0, i1, heel_sz, slope, lift)
    lift = np.maximum(lift, 0.0)
    same = np.abs(ds) <= 2.0 * SOLE_END_M
    if same.any():
        lift[same] = _sole_lift_m(profile, heel_sz[same], toe_sz[same])
    return lift


def _swing_bend(table: PhaseTable, r: np.ndarray, leg: int, b: np.ndarray, params) -> np.ndarray:
    """The swing toe's angle: its bend at lift-off (the toes were on the ground, the rear foot
    rolled about the ball), straightened by Bezier t ``params.toe_straight_b``."""
    return (table.toe_pitch[r, leg] - table.pitch_ll[r, leg, 0]) * (1.0 - _smooth(b / params.toe_straight_b))


def _bent_sole_lift_inside_m(profile: GroundProfile, heel_sz: np.ndarray, ball_sz: np.ndarray, toe_sz: np.ndarray,
                             bend: np.ndarray) -> np.ndarray:
    """``_sole_lift_inside_m`` of a sole whose toes may be bent up by ``bend`` (n,) about the ball:
    then the ball is the sole's lowest corner, below the heel-toe chord, and the sole is the two
    segments heel-ball and ball-toe, with the ball itself kept on or above the ground under it
    (it is a corner of the sole, not an end: no SOLE_END_M there).  Straight or curled-down toes
    keep the chord (which then lies under the sole, so clearing it clears the sole)."""
    lift = _sole_lift_inside_m(profile, heel_sz, toe_sz)
    bent = bend > 0.0
    if bent.any():
        ball = ball_sz[bent]
        lift[bent] = np.maximum.reduce([_sole_lift_inside_m(profile, heel_sz[bent], ball),
                                        _sole_lift_inside_m(profile, ball, toe_sz[bent]),
                                        profile.height_at(ball[:, 0]) - ball[:, 1]])
    return lift


def _ball_offset(p: np.ndarray, body: Body):
    """The ball of the foot relative to the ankle (x, z) at pitch ``p``."""
    return rotate_sz(body.ball_m, -body.ankle_height_m, p)


def _sole_offsets(p: np.ndarray, bend: np.ndarray, body: Body):
    """Heel and toe tip relative to the ankle (x, z) of a foot at pitch ``p`` with its toes bent
    ``bend`` about the ball (skeleton.foot_sole_points; gait_jit_parts.sole_offsets)."""
    hx, hz = rotate_sz(-body.heel_m, -body.ankle_height_m, p)
    bx, bz = rotate_sz(body.ball_m, -body.ankle_height_m, p)
    seg = body.toe_m - body.ball_m
    q = p + bend
    return hx, hz, bx + seg * np.cos(q), bz + seg * np.sin(q)


def _swing_pitch(table: PhaseTable, r: np.ndarray, leg: int, b: np.ndarray, shank: np.ndarray, body: Body, params):
    """The swing foot's pitch: from its toe-off pitch to a neutral ankle, then onto its landing
    pitch, always inside the ankle's range (1 degree margin)."""
    g0 = _smooth(b / table.unroll_b[r, leg])
    lb = table.land_b[r, leg]
    g1 = _smooth((b - lb) / np.maximum(1.0 - lb, 1e-9))
    # Neutral ankle, but the toe hangs at most ``swing_toe_down_rad`` below the landing pitch: a
    # folded leg over a riser would otherwise point the toe into the step above (the planner's
    # curve assumed a level foot), and lifting the ankle there jumps.
    # Half of the excess is taken out (smoothly), so the ankle turns at most half as fast as the shank.
    excess = table.pitch_ll[r, leg, 1] - params.swing_toe_down_rad - shank
    w = np.radians(10.0)
    neutral = shank + 0.5 * w * np.logaddexp(0.0, excess / w)
    want = (1.0 - g0) * table.pitch_ll[r, leg, 0] + g0 * neutral
    p = (1.0 - g1) * want + g1 * table.pitch_ll[r, leg, 1]
    margin = np.radians(1.0)
    return np.clip(p, shank + body.ankle_min_rad + margin, shank + body.ankle_max_rad - margin)


# The swing lift's rule (``_swing_lifts``; the kernels take the same values): an edge's two
# sides are the sole's passing point this far before and after the vertex (m), and the rule's
# ramps (need in m, sin(pi b)).
LIFT_EDGE_M = 1e-9
LIFT_B_JUMP_LO, LIFT_B_JUMP_HI = 0.06, 0.09
LIFT_NEED_LO_M, LIFT_NEED_HI_M = 0.005, 0.01
LIFT_SIN_LO, LIFT_SIN_HI = 0.2, 0.3


def _timing_jumps(need: np.ndarray, b: np.ndarray, t: np.ndarray, key: np.ndarray, rows: int) -> np.ndarray:
    """Per swing (``key``: its T3 row; samples in order at times ``t``, s) the need's step where
    the swing parameter b jumps (the reach limit letting a waiting foot go): between samples i,
    i + 1 the change of b less what its rate in the neighbouring intervals predicts (smooth b:
    -> 0 as the samples get closer; a jump: its size), ramped from LIFT_B_JUMP_LO to _HI, times
    the need's change there.  Returns (rows,) in m."""
    jump = np.zeros(rows)
    n = len(need)
    for i in range(n - 1):
        if key[i + 1] != key[i] or not t[i + 1] > t[i]:
            continue
        dt, db = t[i + 1] - t[i], b[i + 1] - b[i]
        left = i >= 1 and key[i - 1] == key[i] and t[i] > t[i - 1]
        right = i + 2 < n and key[i + 2] == key[i] and t[i + 2] > t[i + 1]
        if left and right:
            pred = dt * (0.5 * ((b[i] - b[i - 1]) / (t[i] - t[i - 1]) + (b[i + 2] - b[i + 1]) / (t[i + 2] - t[i + 1])))
        elif left or right:
            rate = (b[i] - b[i - 1]) / (t[i] - t[i - 1]) if left else (b[i + 2] - b[i + 1]) / (t[i + 2] - t[i + 1])
            pred = dt * rate
        else:
            continue
        w = _smooth(np.float64((abs(db - pred) - LIFT_B_JUMP_LO) / (LIFT_B_JUMP_HI - LIFT_B_JUMP_LO)))
        jump[key[i]] = max(jump[key[i]], float(w * abs(need[i + 1] - need[i])))
    return jump


def _crossings(heel: np.ndarray, toe: np.ndarray, b: np.ndarray, key: np.ndarray, sv: np.ndarray) -> tuple:
    """Virtual samples where the heel or toe passes a profile vertex between consecutive samples
    i, i + 1 of one swing (the need is discontinuous at a riser's edge and kinked at a corner,
    so its peak is there; the samples alone would miss it by their spacing times its slope):
    heel and toe linearly interpolated, the passing point at the vertex's s exactly.
    ``heel``, ``toe``: (n, 2) s, z; ``sv``: the profile's vertex s.  Returns (i, heel, toe, b)
    of each and the offsets (LIFT_EDGE_M along s on the passing point) to its edge's two sides,
    shapes (p,), (p, 2), (p, 2), (p,), (p, 2), (p, 2)."""
    same = np.nonzero(key[1:] == key[:-1])[0]
    out = []
    for which in (0, 1):
        pt = heel if which == 0 else toe
        s0, s1 = pt[same, 0], pt[same + 1, 0]
        i0 = np.searchsorted(sv, np.minimum(s0, s1), side="right")
        i1 = np.searchsorted(sv, np.maximum(s0, s1), side="right")
        count = i1 - i0
        i = np.repeat(same, count)
        v = np.repeat(i0, count) + (np.arange(count.sum()) - np.repeat(np.cumsum(count) - count, count))
        f = (sv[v] - pt[i, 0]) / (pt[i + 1, 0] - pt[i, 0])
        h = heel[i] + f[:, None] * (heel[i + 1] - heel[i])
        t = toe[i] + f[:, None] * (toe[i + 1] - toe[i])
        (h if which == 0 else t)[:, 0] = sv[v]
        side = np.zeros_like(h)
        side[:, 0] = LIFT_EDGE_M
        out.append((i, h, t, b[i] + f * (b[i + 1] - b[i]), side if which == 0 else np.zeros_like(h),
                    side if which == 1 else np.zeros_like(t)))
    return tuple(np.concatenate([o[c] for o in out]) for c in range(6))


def _lift_ratio(need, level, b, jump, lift_jump_m):
    """Per sample the rise ``sin(pi b)`` needs (m), with the rule's smooth ramps (LIFT_*)."""
    half = 0.5 * lift_jump_m
    need = need - level * (1.0 - _smooth((jump - half) / half))
    bump = np.sin(np.pi * b)
    weight = _smooth((need - LIFT_NEED_LO_M) / (LIFT_NEED_HI_M - LIFT_NEED_LO_M)) * \
        _smooth((bump - LIFT_SIN_LO) / (LIFT_SIN_HI - LIFT_SIN_LO))
    return weight * (need + 0.002) / np.maximum(bump, LIFT_SIN_HI)


def _swing_lifts(table: PhaseTable, seg: np.ndarray, u: np.ndarray, hips: np.ndarray, feet: tuple, *,
                 profile: GroundProfile, body: Body, params) -> None:
    """Per swing (its T3 and T1 rows together) the height of a ``sin(pi t)`` rise of the ankle
    that keeps the sole (at its provisional pitch) off the ground at every sample, so that the
    per-frame clearance lift rarely has anything left to do (it would jump at a riser).

    ``feet`` = (ankle, yaw, sagittal, swing b) of ``_feet`` at these samples: a leg's swing there
    was re-timed with its ``swing_lift`` as it is before this call changes it (leg by leg)."""
    ankle, foot_yaw, sagittal, swing_b = feet
    for leg in (0, 1):
        sw = np.nonzero(table.mode[seg, leg] == SWING)[0]
        if not len(sw):
            continue
        r = seg[sw]
        b, a3, fy, a_sz = swing_b[sw, leg], ankle[sw, leg], foot_yaw[sw, leg], sagittal[sw, leg]
        d = a3 - hips[sw, leg]
        c, s_ = np.cos(fy), np.sin(fy)
        d_u, d_l = d[:, 0] * c + d[:, 1] * s_, -d[:, 0] * s_ + d[:, 1] * c
        hip_rad, knee_rad, _ = leg_ik(np.zeros((len(sw), 2)), np.stack([d_u, -np.hypot(d_l, d[:, 2])], axis=-1),
                                      thigh_m=body.thigh_m, shank_m=body.shank_m)
        p = _swing_pitch(table, r, leg, b, hip_rad - knee_rad, body, params)
        hx, hz, tx, tz = _sole_offsets(p, _swing_bend(table, r, leg, b, params), body)
        heel = np.stack([a_sz[:, 0] + hx, a_sz[:, 1] + hz], axis=-1)
        toe = np.stack([a_sz[:, 0] + tx, a_sz[:, 1] + tz], axis=-1)
        need = _sole_lift_m(profile, heel, toe)
        # What the terrain adds over level ground at the higher end of the swing: a toe that
        # merely brushes a level floor is left to the per-frame lift (continuous there); a riser
        # or a bump in the way is not.
        ends = table.ctrl[r, leg][:, [0, 3], 1] - body.ankle_height_m
        level = np.maximum(ends.max(axis=1) - np.minimum(a_sz[:, 1] + hz, a_sz[:, 1] + tz), 0.0)
        # ... unless the per-frame lift would jump (the sole passing a riser's edge, or the reach
        # limit letting a waiting foot go): then the whole need is covered by the smooth rise.
        # The jump is the need's step where the heel or toe passes a vertex (its two sides
        # evaluated at virtual samples there) or where b jumps, not a difference between samples,
        # which grows with their spacing; and every threshold is a smooth ramp, so that the rise
        # converges as samples are added (docs/gait.md, "Swing lift and sampling").  The virtual
        # samples' need (at the vertex: a riser's top) is where a need's peak is: a sample would
        # miss it by its spacing times its slope.
        key = np.where(table.phase[r] == 1, r - 1, r)
        i, v_heel, v_toe, v_b, d_heel, d_toe = _crossings(heel, toe, b, key, profile.vertices_sz[:, 0])
        v_need = _sole_lift_m(profile, v_heel, v_toe)
        v_level = np.maximum(ends[i].max(axis=1) - np.minimum(v_heel[:, 1], v_toe[:, 1]), 0.0)
        jump = _timing_jumps(need, b, table.t0[r] + u[sw] * table.dur[r], key, len(table))
        np.maximum.at(jump, key[i], np.abs(_sole_lift_m(profile, v_heel + d_heel, v_toe + d_toe)
                                           - _sole_lift_m(profile, v_heel - d_heel, v_toe - d_toe)))
        ratio = np.concatenate([_lift_ratio(need, level, b, jump[key], params.lift_jump_m),
                                _lift_ratio(v_need, v_level, v_b, jump[key[i]], params.lift_jump_m)])
        per_row = np.zeros(len(table))
        np.maximum.at(per_row, np.concatenate([r, r[i]]), ratio)
        # One value per swing: the T3 row and the T1 row that follows it share it.
        # (``r`` is sorted: the samples come in row order; this is np.unique without its sort.)
        swing_rows = r[np.concatenate([[True], r[1:] != r[:-1]])]
        for row in swing_rows:
            partner = row + 1 if table.phase[row] == 3 else row - 1
            if 0 <= partner < len(table) and table.mode[partner, leg] == SWING:
                value = max(per_row[row], per_row[partner], table.swing_lift[partner, leg])
                table.swing_lift[row, leg] = table.swing_lift[partner, leg] = value
            else:
                table.swing_lift[row, leg] = max(per_row[row], table.swing_lift[row, leg])
