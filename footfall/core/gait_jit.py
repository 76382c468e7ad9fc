"""The lowering pass and the frame evaluation of phase tables, compiled with numba (paper §5.1).

``prepare_agents`` and ``evaluate_agents`` run the numpy reference (footfall/core/gait_ref.py:
``prepare``, ``evaluate``) one sample or frame at a time in one compiled loop, for any number of
agents whose phase tables are concatenated row-wise (agent ``a`` owns rows ``row_lo[a]`` to
``row_hi[a]``, its ground profile vertices ``prof_lo[a]`` to ``prof_hi[a]`` and path legs from
``path_lo[a]``, ``path_n[a]`` of them).  numpy's cost was its fixed cost per call (the reach
bisection alone made ~40 calls per pass, 16 passes); here a frame costs its arithmetic only.
The per-sample pieces and the packed row layout ``R`` are in footfall/core/gait_jit_parts.py, the
swing-lift rule in gait_jit_lift.py.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from footfall.core.gait_jit_parts import (
    FIXED, F_MODE, F_SWING, F_TOE_PITCH, F_TOES_DOWN, K_2AB, K_ANKLE_H, K_BALL, K_CLEARANCE, K_DEFICIT_REACH,
    K_HALF_HIP, K_HEEL, K_LEN2, K_PELVIC_TILT, K_THIGH, K_TOE_SEG, N_ROW, P_CH, P_CY, P_DUR, P_EASE, P_LOW0,
    P_LOW1, P_LOW2, P_PIV_S, P_PIV_Z, P_R0, P_R1, P_SH, P_SY, P_T0, P_TH0, P_TH1, P_YAW0, P_YAW1,
    P_YAW_SAME, Q_B0, Q_B1, SWING, ease, fixed_foot, height_at, leg_base, leg_ik_trig, pack_row, path_xy,
    provisional_pitch, search_right, shank_angle, sole_lift_at, sole_lift_inside, sole_offsets,
    swing_bend, swing_pitch, toe_trig)
from footfall.core.gait_jit_lift import swing_lifts
from footfall.core.gait_jit_reach import reach_limited

__all__ = ["prepare_agents", "evaluate_agents"]

# W[j, leg, :]: a sample's leg: hip xyz, ankle xyz, foot yaw, its cos, sin, pitch, planted (1/0),
# swing Bezier parameter, swing sagittal ankle s, z, a planted foot's pitch cos, sin
W_HIP, W_ANKLE, W_YAW, W_COS, W_SIN, W_PITCH, W_PLANTED, W_B, W_SAG, W_CP, W_SP = 0, 3, 6, 7, 8, 9, 10, 11, 12, 14, 15
N_W = 16

@njit(cache=True, error_model="numpy", _nrt=False)
def _sample(R, pth, kc, r, u, lowered, a_lo, a_n, W, j):
    """gait_ref._pelvis, _hips and _feet at row ``r``, local time ``u``: the legs into W[j];
    returns the pelvis x, y, z and yaw."""
    ue = ease(u, R[r, P_EASE])
    t = R[r, P_TH0] + ue * (R[r, P_TH1] - R[r, P_TH0])
    knee = R[r, P_R0] + ue * (R[r, P_R1] - R[r, P_R0])          # the pivot leg's knee
    radius = math.sqrt(kc[K_LEN2] + kc[K_2AB] * math.cos(knee))
    s = R[r, P_PIV_S] + radius * math.sin(t)
    pz = R[r, P_PIV_Z] + radius * math.cos(t)
    if lowered:
        # (a row without a bump adds 0.0 * sin = +0.0: the sine skipped, the same bits)
        bump = R[r, P_LOW2] * math.sin(np.pi * ue) if R[r, P_LOW2] != 0.0 else 0.0
        pz = pz - (R[r, P_LOW0] * (1.0 - ue) + R[r, P_LOW1] * ue + bump)
    yaw = R[r, P_YAW0] + ue * (R[r, P_YAW1] - R[r, P_YAW0])
    px, py = path_xy(pth, a_lo, a_n, s)
    half = kc[K_HALF_HIP]
    if R[r, P_YAW_SAME] != 0.0:
        lx, ly = -R[r, P_SY], R[r, P_CY]
    else:
        lx, ly = -math.sin(yaw), math.cos(yaw)
    W[j, 0, W_HIP], W[j, 0, W_HIP + 1], W[j, 0, W_HIP + 2] = px + half * lx, py + half * ly, pz + half * 0.0
    W[j, 1, W_HIP], W[j, 1, W_HIP + 1], W[j, 1, W_HIP + 2] = px - half * lx, py - half * ly, pz - half * 0.0
    for leg in range(2):
        o = leg_base(leg)
        if R[r, o + F_MODE] == FIXED:
            ax, ay, az, fy, cf, sf, p, cp, sp = fixed_foot(R, r, o, u, kc)
            W[j, leg, W_PLANTED], W[j, leg, W_B] = 1.0, -1.0
            W[j, leg, W_CP], W[j, leg, W_SP] = cp, sp
        else:
            q = o + F_SWING
            # Swing time tau over T3 + T1, the Bezier parameter eased in and out (smoothstep).
            tau = R[r, q + Q_B0] + ue * (R[r, q + Q_B1] - R[r, q + Q_B0])
            b = tau * tau * (3.0 - 2.0 * tau)
            b, point = reach_limited(R, r, q, b, tau, W[j, leg, W_HIP], W[j, leg, W_HIP + 1], W[j, leg, W_HIP + 2],
                                     kc)
            ax, ay, az, fy, cf, sf, a_s, a_z = point
            p = provisional_pitch(R, r, q, b)
            W[j, leg, W_PLANTED], W[j, leg, W_B] = 0.0, b
            W[j, leg, W_SAG], W[j, leg, W_SAG + 1] = a_s, a_z
        W[j, leg, W_ANKLE], W[j, leg, W_ANKLE + 1], W[j, leg, W_ANKLE + 2] = ax, ay, az
        W[j, leg, W_YAW], W[j, leg, W_COS], W[j, leg, W_SIN], W[j, leg, W_PITCH] = fy, cf, sf, p
    return px, py, pz, yaw


@njit(cache=True, error_model="numpy", _nrt=False)
def _leg_offsets(W, j, leg):
    """The ankle from the hip along the foot's forward axis, across it and up: d_u, d_l, dz."""
    dx = W[j, leg, W_ANKLE] - W[j, leg, W_HIP]
    dy = W[j, leg, W_ANKLE + 1] - W[j, leg, W_HIP + 1]
    dz = W[j, leg, W_ANKLE + 2] - W[j, leg, W_HIP + 2]
    c, s = W[j, leg, W_COS], W[j, leg, W_SIN]
    return dx * c + dy * s, -dx * s + dy * c, dz


@njit(cache=True, error_model="numpy", _nrt=False)
def _leg_plane(W, j, leg, kc):
    """The leg in the plane of hip, ankle and the foot's forward axis: the ankle's forward,
    lateral and vertical offsets d_u, d_l, dz, the in-plane drop d_n = hypot(d_l, dz), hip and
    knee (rad) and the hip's sine and cosine."""
    d_u, d_l, dz = _leg_offsets(W, j, leg)
    d_n = math.sqrt(d_l * d_l + dz * dz)
    hip, knee, sh, ch = leg_ik_trig(d_u, d_n, kc)
    return d_u, d_l, dz, d_n, hip, knee, sh, ch


@njit(cache=True, error_model="numpy", _nrt=False)
def _leg_shank(W, j, leg, kc):
    """``_leg_plane``'s hip - knee only (the shank's angle: the lowering's swing pitch needs no more)."""
    d_u, d_l, dz = _leg_offsets(W, j, leg)
    return shank_angle(d_u, math.sqrt(d_l * d_l + dz * dz), kc)


@njit(cache=True, error_model="numpy", _nrt=False)
def _prepare_agent(R, rb, pth, prof, kc, lin_u, lo, m0, hi, p_lo, p_hi, a_lo, a_n, lower, swing_lift, end_deficit,
                   bumps, W, deficit, need, level, swing_b, sole, vidx, times, jump, per_row):
    """gait_ref.prepare for rows m0..hi-1 of one agent (rows lo..hi-1); row r is R[r - rb].

    One pass over the samples (a sample's legs in W[0], its deficit and, per swinging leg, what
    the swing lift needs: gait_ref._swing_lifts' need, level and b), then per row; the work
    arrays come from the caller, sized for the largest agent, so they stay in cache (and no
    reference counting: numba's atomic increments per array argument were a tenth of the time)."""
    k = lin_u.shape[0]
    n_rows = hi - m0
    n = n_rows * k
    reach = kc[K_DEFICIT_REACH]
    h = kc[K_ANKLE_H]
    for j in range(n):
        r = m0 + j // k
        u = lin_u[j % k]
        times[j] = R[r - rb, P_T0] + u * R[r - rb, P_DUR]
        _sample(R, pth, kc, r - rb, u, False, a_lo, a_n, W, 0)
        worst = -np.inf
        for leg in range(2):
            dx = W[0, leg, W_ANKLE] - W[0, leg, W_HIP]
            dy = W[0, leg, W_ANKLE + 1] - W[0, leg, W_HIP + 1]
            dz = W[0, leg, W_ANKLE + 2] - W[0, leg, W_HIP + 2]
            worst = max(worst, -dz - math.sqrt(max(reach * reach - (dx * dx + dy * dy), 0.0)))
            o = leg_base(leg)
            if R[r - rb, o + F_MODE] != SWING:
                continue
            # gait_ref._swing_lifts at this sample: the sole's need at the provisional pitch.
            q = o + F_SWING
            b = W[0, leg, W_B]
            p = swing_pitch(R, r - rb, q, b, _leg_shank(W, 0, leg, kc), kc)
            c, s = math.cos(p), math.sin(p)
            ct, st = toe_trig(p, c, s, swing_bend(R, r - rb, q, b, kc))
            hx, hz, tx, tz = sole_offsets(c, s, ct, st, kc)
            a_s, a_z = W[0, leg, W_SAG], W[0, leg, W_SAG + 1]
            # (with the profile vertices before the heel and toe, searchsorted right: a crossing
            # between samples is where these differ)
            nd, vidx[j, leg, 0], vidx[j, leg, 1] = sole_lift_at(prof, p_lo, p_hi, a_s + hx, a_z + hz, a_s + tx,
                                                                a_z + tz)
            need[j, leg], swing_b[j, leg] = nd, b
            sole[j, leg, 0], sole[j, leg, 1], sole[j, leg, 2], sole[j, leg, 3] = a_s + hx, a_z + hz, a_s + tx, a_z + tz
            # What the terrain adds over level ground at the higher end of the swing.
            top = max(R[r - rb, q + 1] - h, R[r - rb, q + 7] - h)
            level[j, leg] = max(top - min(a_z + hz, a_z + tz), 0.0)
        deficit[j] = worst + 1e-4 if worst > 0.0 else 0.0
    # Per phase: the ends matched to the neighbouring phases, a sine bump inside.
    for i in range(n_rows):
        row, base = m0 + i, i * k
        end = deficit[base + k - 1]
        if i > 0:
            start = deficit[base - 1]
        else:
            start = end_deficit[row - 1] if m0 > lo else deficit[base]
        bump_k = 0.0
        kind = int(R[row - rb, P_EASE])
        for j in range(1, k - 1):
            ue = ease(lin_u[j], kind)
            lin = start * (1.0 - ue) + end * ue
            bump_k = max(bump_k, (deficit[base + j] - lin) / bumps[kind, j])
        lower[row, 0], lower[row, 1], lower[row, 2] = start, end, max(bump_k, 0.0)
    swing_lifts(R, rb, kc, prof, p_lo, p_hi, lo, m0, hi, k, jump, need, level, swing_b, sole, vidx, times,
                 swing_lift, per_row)
    for i in range(n_rows):
        end_deficit[m0 + i] = deficit[i * k + k - 1]


@njit(cache=True, error_model="numpy")
def prepare_agents(pv, fx, sw, prof, pth, kc, lin_u, row_lo, row_m0, row_hi, prof_lo, prof_hi, path_lo, path_n,
                   end_deficit):
    """Fill ``lower`` (pv[9]), ``swing_lift`` (sw[5]) and ``end_deficit`` for rows row_m0[a]..row_hi[a]
    of every agent (rows before row_m0[a] were prepared before)."""
    # One agent's rows at a time in R (kept in cache); from the row before the first one to
    # prepare, whose swing a T1 row shares.
    most = 1
    for a in range(row_lo.shape[0]):
        most = max(most, row_hi[a] - row_m0[a] + 1)
    R = np.empty((most, N_ROW))
    k = lin_u.shape[0]
    # max(sin(pi ue), 1e-3) of the k samples per easing kind (ue depends on u and the kind only)
    bumps = np.empty((3, k))
    for kind in range(3):
        for j in range(k):
            bumps[kind, j] = max(math.sin(np.pi * ease(lin_u[j], kind)), 1e-3)
    W = np.zeros((1, 2, N_W))
    n = most * k
    deficit, need, level, swing_b = np.empty(n), np.empty((n, 2)), np.empty((n, 2)), np.empty((n, 2))
    sole, vidx, times = np.empty((n, 2, 4)), np.empty((n, 2, 2), dtype=np.int64), np.empty(n)
    rows = 1
    for a in range(row_lo.shape[0]):
        rows = max(rows, row_hi[a] - row_lo[a])
    jump, per_row = np.empty((rows, 2)), np.empty(rows)
    for a in range(row_lo.shape[0]):
        if row_m0[a] < row_hi[a]:
            rb = max(row_lo[a], row_m0[a] - 1)
            for r in range(rb, row_hi[a]):
                pack_row(pv, fx, sw, R, r - rb, r, kc)
            _prepare_agent(R, rb, pth, prof, kc, lin_u, row_lo[a], row_m0[a], row_hi[a], prof_lo[a], prof_hi[a],
                           path_lo[a], path_n[a], pv[9], sw[5], end_deficit, bumps, W, deficit, need, level, swing_b,
                           sole, vidx, times, jump, per_row)


@njit(cache=True, error_model="numpy")
def evaluate_agents(pv, fx, sw, prof, pth, kc, t, frame_lo, frame_hi, row_lo, row_hi, prof_lo, prof_hi, path_lo,
                    path_n, positions, angles, pose, rotation, adduction, support, step_index, phase_out, toe_out):
    """Frames of every agent at times ``t[frame_lo[a]:frame_hi[a]]`` (gait_ref.evaluate), into the
    output arrays (n, ...) in place."""
    t0, dur, step, phase = pv[0], pv[1], pv[4], pv[3]
    most = 1
    for a in range(row_lo.shape[0]):
        most = max(most, row_hi[a] - row_lo[a])
    R = np.empty((most, N_ROW))         # one agent's rows at a time (kept in cache)
    W = np.zeros((1, 2, N_W))
    l1, h = kc[K_THIGH], kc[K_ANKLE_H]
    heel, ball, seg = kc[K_HEEL], kc[K_BALL], kc[K_TOE_SEG]
    clearance = kc[K_CLEARANCE]
    tilt = kc[K_PELVIC_TILT]            # the sacroiliac: hip angles are measured from the tilted pelvis
    for a in range(frame_lo.shape[0]):
        lo, hi, p_lo, p_hi = row_lo[a], row_hi[a], prof_lo[a], prof_hi[a]
        if frame_hi[a] <= frame_lo[a]:
            continue
        t_min, t_max = t[frame_lo[a]], t[frame_lo[a]]
        for i in range(frame_lo[a], frame_hi[a]):
            t_min, t_max = min(t_min, t[i]), max(t_max, t[i])
        r_min = min(max(search_right(t0, lo, hi, t_min) - 1, lo), hi - 1)
        r_max = min(max(search_right(t0, lo, hi, t_max) - 1, lo), hi - 1)
        for r in range(r_min, r_max + 1):           # the rows these frames fall in
            pack_row(pv, fx, sw, R, r - r_min, r, kc)
        r = r_min
        for i in range(frame_lo[a], frame_hi[a]):
            # Frames mostly come in time order: the last frame's row, or the next one, is this
            # frame's when its start is at or before t and the next row's start after it (what
            # the search gives on the sorted starts); else search.
            ti = t[i]
            if not (t0[r] <= ti and (r + 1 == hi or ti < t0[r + 1])):
                if r + 1 < hi and t0[r + 1] <= ti and (r + 2 == hi or ti < t0[r + 2]):
                    r += 1
                else:
                    r = min(max(search_right(t0, lo, hi, ti) - 1, lo), hi - 1)
            u = min(max((t[i] - t0[r]) / dur[r], 0.0), 1.0)
            px, py, pz, yaw = _sample(R, pth, kc, r - r_min, u, True, path_lo[a], path_n[a], W, 0)
            positions[i, 0, 0], positions[i, 0, 1], positions[i, 0, 2] = px, py, pz
            for leg in range(2):
                d_u, d_l, dz, d_n, hip, knee, sh, ch = _leg_plane(W, 0, leg, kc)
                pitch, cp, sp = W[0, leg, W_PITCH], W[0, leg, W_CP], W[0, leg, W_SP]
                if W[0, leg, W_PLANTED] == 0.0:
                    # The swing foot's pitch, and the ankle lifted where the sole would touch.
                    b = W[0, leg, W_B]
                    q = leg_base(leg) + F_SWING
                    bend = swing_bend(R, r - r_min, q, b, kc)
                    for _ in range(2):
                        pitch = swing_pitch(R, r - r_min, q, b, hip - knee, kc)
                        cp, sp = math.cos(pitch), math.sin(pitch)
                        ct, st = toe_trig(pitch, cp, sp, bend)
                        hx, hz, tx, tz = sole_offsets(cp, sp, ct, st, kc)
                        a_s, a_z = W[0, leg, W_SAG], W[0, leg, W_SAG + 1]
                        if bend > 0.0:
                            # Toes bent up: the ball is the sole's lowest corner (heel-ball, ball-toe).
                            bs, bz = a_s + (ball * cp + h * sp), a_z + (ball * sp - h * cp) - clearance
                            lift = max(sole_lift_inside(prof, p_lo, p_hi, a_s + hx, a_z + hz - clearance, bs, bz),
                                       sole_lift_inside(prof, p_lo, p_hi, bs, bz, a_s + tx, a_z + tz - clearance),
                                       height_at(prof, p_lo, p_hi, bs) - bz)
                        else:
                            lift = sole_lift_inside(prof, p_lo, p_hi, a_s + hx, a_z + hz - clearance, a_s + tx,
                                                    a_z + tz - clearance)
                        if not lift > 0.0:
                            break
                        W[0, leg, W_ANKLE + 2] += lift
                        W[0, leg, W_SAG + 1] += lift
                        dz = W[0, leg, W_ANKLE + 2] - W[0, leg, W_HIP + 2]
                        d_n = math.sqrt(d_l * d_l + dz * dz)
                        hip, knee, sh, ch = leg_ik_trig(d_u, d_n, kc)
                else:
                    # The toes stay on the ground as the rear foot rolls about the ball (or turn with
                    # the foot as it comes down about its heel).
                    o = leg_base(leg)
                    bend = R[r - r_min, o + F_TOE_PITCH] - pitch if R[r - r_min, o + F_TOES_DOWN] != 0.0 else 0.0
                    ct, st = toe_trig(pitch, cp, sp, bend)
                alpha = math.atan2(d_l, -dz)
                if d_n > 0.0:
                    ca, sa = -dz / d_n, d_l / d_n        # cos, sin of alpha (d_n = hypot(d_l, dz))
                else:
                    ca, sa = math.cos(alpha), math.sin(alpha)
                fy, cf, sf = W[0, leg, W_YAW], W[0, leg, W_COS], W[0, leg, W_SIN]
                base = 1 + 5 * leg
                for c in range(3):
                    positions[i, base, c] = W[0, leg, W_HIP + c]
                    positions[i, base + 2, c] = W[0, leg, W_ANKLE + c]
                hx_, hy_, hz_ = W[0, leg, W_HIP], W[0, leg, W_HIP + 1], W[0, leg, W_HIP + 2]
                positions[i, base + 1, 0] = hx_ + l1 * (sh * cf - ch * (sa * sf))
                positions[i, base + 1, 1] = hy_ + l1 * (sh * sf - ch * (-sa * cf))
                positions[i, base + 1, 2] = hz_ + l1 * (sh * 0.0 - ch * ca)
                ax, ay, az = W[0, leg, W_ANKLE], W[0, leg, W_ANKLE + 1], W[0, leg, W_ANKLE + 2]
                for pt in range(2):
                    x = -heel if pt == 0 else ball
                    along = x * cp + h * sp
                    up = x * sp - h * cp
                    if pt == 1:                    # the toe tip: the ball, then the toes
                        along, up = along + seg * ct, up + seg * st
                    positions[i, base + 3 + pt, 0] = ax + along * cf + up * 0.0
                    positions[i, base + 3 + pt, 1] = ay + along * sf + up * 0.0
                    positions[i, base + 3 + pt, 2] = az + along * 0.0 + up * 1.0
                toe_out[i, leg] = bend
                angles[i, 1 + 3 * leg] = hip + tilt
                angles[i, 2 + 3 * leg] = knee
                angles[i, 3 + 3 * leg] = pitch - (hip - knee)
                rotation[i, leg] = fy - yaw
                adduction[i, leg] = alpha
            angles[i, 0] = tilt
            left, right = W[0, 0, W_PLANTED] == 1.0, W[0, 1, W_PLANTED] == 1.0
            support[i] = 0 if (left and right) else (1 if left else (2 if right else 3))
            half = 0.5 * yaw
            pose[i, 0], pose[i, 1], pose[i, 2] = px, py, pz
            if R[r - r_min, P_YAW_SAME] != 0.0:
                ch_, sh_ = R[r - r_min, P_CH], R[r - r_min, P_SH]
            else:
                ch_, sh_ = math.cos(half), math.sin(half)
            pose[i, 3], pose[i, 4], pose[i, 5], pose[i, 6] = ch_, 0.0, 0.0, sh_
            step_index[i] = step[r]
            phase_out[i] = phase[r]
