"""The lowering pass and the frame evaluation of phase tables, compiled with numba (paper §5.1).

``prepare_agents`` and ``evaluate_agents`` run the numpy reference (footfall/core/gait_ref.py:
``prepare``, ``evaluate``) one sample or frame at a time in one compiled loop, for any number of
agents whose phase tables are concatenated row-wise (agent ``a`` owns rows ``row_lo[a]`` to
``row_hi[a]``, its ground profile vertices ``prof_lo[a]`` to ``prof_hi[a]`` and path legs from
``path_lo[a]``, ``path_n[a]`` of them).  numpy's cost was its fixed cost per call (the reach
bisection alone made ~40 calls per pass, 16 passes); here a frame costs its arithmetic only.
The per-sample pieces and the packed row layout ``R`` are in footfall/core/gait_jit_parts.py.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from footfall.core.gait_jit_parts import (
    FIXED, F_MODE, F_SWING, F_TOE_PITCH, F_TOES_DOWN, K_2AB, K_ANKLE_H, K_BALL, K_CLEARANCE, K_DEFICIT_REACH,
    K_HALF_HIP, K_HEEL, K_LEN2, K_LIFT_JUMP, K_PELVIC_TILT, K_THIGH, K_TOE_SEG, N_ROW, P_CH, P_CY, P_DUR, P_EASE, P_LOW0,
    P_LOW1, P_LOW2, P_PHASE, P_PIV_S, P_PIV_Z, P_R0, P_R1, P_SH, P_SY, P_T0, P_TH0, P_TH1, P_YAW0, P_YAW1,
    P_YAW_SAME, Q_B0, Q_B1, SWING, ease, fixed_foot, height_at, leg_base, leg_ik_trig, pack_row, path_xy,
    provisional_pitch, search_right, shank_angle, smooth, sole_lift, sole_lift_at, sole_lift_inside, sole_offsets,
    swing_bend, swing_pitch, toe_trig)
from footfall.core.gait_jit_reach import reach_limited

__all__ = ["prepare_agents", "evaluate_agents"]

# W[j, leg, :]: a sample's leg: hip xyz, ankle xyz, foot yaw, its cos, sin, pitch, planted (1/0),
# swing Bezier parameter, swing sagittal ankle s, z, a planted foot's pitch cos, sin
W_HIP, W_ANKLE, W_YAW, W_COS, W_SIN, W_PITCH, W_PLANTED, W_B, W_SAG, W_CP, W_SP = 0, 3, 6, 7, 8, 9, 10, 11, 12, 14, 15
N_W = 16

# gait_ref.LIFT_* (the same values; a test compares them): an edge's two sides (m either side
# of the vertex), the swing lift's ramps (need in m, sin(pi b)).
LIFT_EDGE_M = 1e-9
LIFT_B_JUMP_LO, LIFT_B_JUMP_HI = 0.06, 0.09
LIFT_NEED_LO_M, LIFT_NEED_HI_M = 0.005, 0.01
LIFT_SIN_LO, LIFT_SIN_HI = 0.2, 0.3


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
    _swing_lifts(R, rb, kc, prof, p_lo, p_hi, lo, m0, hi, k, jump, need, level, swing_b, sole, vidx, times,
                 swing_lift, per_row)
    for i in range(n_rows):
        end_deficit[m0 + i] = deficit[i * k + k - 1]


@njit(cache=True, error_model="numpy", _nrt=False)
def _lift_ratio(nd, lv, b, jump, half):
    """gait_ref._lift_ratio for one sample."""
    nd = nd - lv * (1.0 - smooth((jump - half) / half))
    if not nd > LIFT_NEED_LO_M:          # (the ramp is 0 there: no sine needed)
        return 0.0
    bump = math.sin(np.pi * b)
    weight = smooth((nd - LIFT_NEED_LO_M) / (LIFT_NEED_HI_M - LIFT_NEED_LO_M)) * \
        smooth((bump - LIFT_SIN_LO) / (LIFT_SIN_HI - LIFT_SIN_LO))
    return weight * (nd + 0.002) / max(bump, LIFT_SIN_HI)


@njit(cache=True, error_model="numpy", _nrt=False)
def _key(R, rb, r):
    return r - 1 if R[r - rb, P_PHASE] == 1.0 else r


@njit(cache=True, error_model="numpy", _nrt=False)
def _crossings(R, rb, kc, prof, p_lo, p_hi, lo, i0, i1, leg, r_of, key, need, swing_b, sole, vidx, jump, per_row, half):
    """gait_ref._crossings and what _swing_lifts does with them, over one swing's samples i0..i1:
    the virtual samples where the heel or toe passes a profile vertex between samples i, i + 1;
    with an empty ``per_row`` the need's step there into ``jump``, else their ratios into
    ``per_row`` (``r_of``: the first row and samples per row, for a sample's row)."""
    q = leg_base(leg) + F_SWING
    h = kc[K_ANKLE_H]
    m0, k = r_of
    for i in range(i0, i1):
        for which in range(2):
            a, c = vidx[i, leg, which], vidx[i + 1, leg, which]
            if a == c:
                continue
            s0, s1 = sole[i, leg, 2 * which], sole[i + 1, leg, 2 * which]
            for v in range(min(a, c), max(a, c)):
                f = (prof[v, 0] - s0) / (s1 - s0)
                hs = sole[i, leg, 0] + f * (sole[i + 1, leg, 0] - sole[i, leg, 0])
                hz = sole[i, leg, 1] + f * (sole[i + 1, leg, 1] - sole[i, leg, 1])
                ts = sole[i, leg, 2] + f * (sole[i + 1, leg, 2] - sole[i, leg, 2])
                tz = sole[i, leg, 3] + f * (sole[i + 1, leg, 3] - sole[i, leg, 3])
                if which == 0:
                    hs = prof[v, 0]
                else:
                    ts = prof[v, 0]
                if per_row.shape[0] == 0:
                    # the need's step at the vertex: its two sides, LIFT_EDGE_M before and after
                    e_h = LIFT_EDGE_M if which == 0 else 0.0
                    e_t = LIFT_EDGE_M if which == 1 else 0.0
                    step = abs(sole_lift(prof, p_lo, p_hi, hs + e_h, hz, ts + e_t, tz)
                               - sole_lift(prof, p_lo, p_hi, hs - e_h, hz, ts - e_t, tz))
                    jump[key - lo, leg] = max(jump[key - lo, leg], step)
                else:
                    r = m0 + i // k
                    top = max(R[r - rb, q + 1] - h, R[r - rb, q + 7] - h)
                    lv = max(top - min(hz, tz), 0.0)
                    b = swing_b[i, leg] + f * (swing_b[i + 1, leg] - swing_b[i, leg])
                    nd = sole_lift(prof, p_lo, p_hi, hs, hz, ts, tz)
                    per_row[r - lo] = max(per_row[r - lo], _lift_ratio(nd, lv, b, jump[key - lo, leg], half))


@njit(cache=True, error_model="numpy", _nrt=False)
def _timing_jumps(lo, i0, i1, leg, key, need, swing_b, times, jump):
    """gait_ref._timing_jumps over one swing's samples i0..i1 (inclusive)."""
    for i in range(i0, i1):
        t0, t1 = times[i], times[i + 1]
        if not t1 > t0:
            continue
        dt, db = t1 - t0, swing_b[i + 1, leg] - swing_b[i, leg]
        left = i > i0 and t0 > times[i - 1]
        right = i + 1 < i1 and times[i + 2] > t1
        if left and right:
            pred = dt * (0.5 * ((swing_b[i, leg] - swing_b[i - 1, leg]) / (t0 - times[i - 1])
                                + (swing_b[i + 2, leg] - swing_b[i + 1, leg]) / (times[i + 2] - t1)))
        elif left:
            pred = dt * ((swing_b[i, leg] - swing_b[i - 1, leg]) / (t0 - times[i - 1]))
        elif right:
            pred = dt * ((swing_b[i + 2, leg] - swing_b[i + 1, leg]) / (times[i + 2] - t1))
        else:
            continue
        w = smooth((abs(db - pred) - LIFT_B_JUMP_LO) / (LIFT_B_JUMP_HI - LIFT_B_JUMP_LO))
        jump[key - lo, leg] = max(jump[key - lo, leg], w * abs(need[i + 1, leg] - need[i, leg]))


@njit(cache=True, error_model="numpy", _nrt=False)
def _swing_lifts(R, rb, kc, prof, p_lo, p_hi, lo, m0, hi, k, jump, need, level, swing_b, sole, vidx, times,
                 swing_lift, per_row):
    """gait_ref._swing_lifts: per swing, the height of a sin(pi t) rise keeping the sole off the
    ground at every sample and virtual sample (from the samples' need, level, b and sole points).
    A swing's samples (its T3 and T1 rows, or the part of them in m0..hi) are consecutive."""
    n = (hi - m0) * k
    half = 0.5 * kc[K_LIFT_JUMP]
    for leg in range(2):
        o = leg_base(leg)
        for row in range(hi - lo):
            per_row[row] = 0.0
            jump[row, leg] = 0.0
        i0 = 0
        while i0 < n:
            r = m0 + i0 // k
            if R[r - rb, o + F_MODE] != SWING:
                i0 += k                 # (a row's samples start at a multiple of k)
                continue
            key = _key(R, rb, r)
            i1 = i0 + k - 1             # the swing's last sample: to the end of the next row if it shares it
            if i1 + 1 < n and R[r + 1 - rb, o + F_MODE] == SWING and _key(R, rb, r + 1) == key:
                i1 += k
            # The jumps: the need's steps where b jumps and at the vertices the heel or toe passes.
            _timing_jumps(lo, i0, i1, leg, key, need, swing_b, times, jump)
            _crossings(R, rb, kc, prof, p_lo, p_hi, lo, i0, i1, leg, (m0, k), key, need, swing_b, sole, vidx, jump,
                       per_row[:0], half)
            for j in range(i0, i1 + 1):
                rj = m0 + j // k
                per_row[rj - lo] = max(per_row[rj - lo], _lift_ratio(need[j, leg], level[j, leg], swing_b[j, leg],
                                                                     jump[key - lo, leg], half))
            _crossings(R, rb, kc, prof, p_lo, p_hi, lo, i0, i1, leg, (m0, k), key, need, swing_b, sole, vidx, jump,
                       per_row, half)
            i0 = i1 + 1
        # One value per swing: its T3 row and the T1 row after it share it.
        for row in range(m0, hi):
            if R[row - rb, o + F_MODE] != SWING:
                continue
            partner = row + 1 if R[row - rb, P_PHASE] == 3.0 else row - 1
            if lo <= partner < hi and R[partner - rb, o + F_MODE] == SWING:
                value = max(per_row[row - lo], per_row[partner - lo], swing_lift[partner, leg])
                swing_lift[row, leg] = value
                swing_lift[partner, leg] = value
            else:
                swing_lift[row, leg] = max(per_row[row - lo], swing_lift[row, leg])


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
