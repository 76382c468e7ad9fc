"""The lowering pass and the frame evaluation of phase tables, compiled with numba (paper §5.1).

``prepare_agents`` and ``evaluate_agents`` run the numpy reference (footfall/core/gait_ref.py:
``prepare``, ``evaluate``) one sample or frame at a time in one compiled loop, for any number of
agents whose phase tables are concatenated row-wise (agent ``a`` owns rows ``row_lo[a]`` to
``row_hi[a]``, its ground profile vertices ``prof_lo[a]`` to ``prof_hi[a]`` and path legs from
``path_lo[a]``, ``path_n[a]`` of them).  numpy's cost was its fixed cost per call (the reach
bisection alone made ~40 calls per pass, 16 passes); here a frame costs its arithmetic only.
The per-sample pieces are in footfall/core/gait_jit_parts.py; the column tuples ``pv``, ``fx``,
``sw`` and the constants ``kc`` are described there.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from footfall.core.gait_jit_parts import (
    FIXED, K_2AB, K_ANKLE_H, K_CLEARANCE, K_DEFICIT_REACH, K_FADE, K_HALF_HIP, K_HEEL, K_LEN2, K_LIFT_JUMP, K_THIGH,
    K_TOE, N_SWING, Q_B0, Q_B1, SWING, ease, fixed_foot, leg_ik0, pack_swing, path_xy, provisional_pitch, reach_limited,
    search_right, sole_lift, sole_offsets, swing_pitch, swing_point)

__all__ = ["prepare_agents", "evaluate_agents"]


@njit(cache=True)
def _pelvis(pv, pth, a_lo, a_n, r, ue, lowered, kc):
    """gait_ref._pelvis for one sample: pelvis x, y, z and yaw."""
    pivot, rr, th, yaw, lower = pv[5], pv[6], pv[7], pv[8], pv[9]
    cum, cos_h, sin_h, wx, wy = pth
    t = th[r, 0] + ue * (th[r, 1] - th[r, 0])
    knee = rr[r, 0] + ue * (rr[r, 1] - rr[r, 0])
    radius = math.sqrt(kc[K_LEN2] + kc[K_2AB] * math.cos(knee))
    s = pivot[r, 0] + radius * math.sin(t)
    z = pivot[r, 1] + radius * math.cos(t)
    if lowered:
        z = z - (lower[r, 0] * (1.0 - ue) + lower[r, 1] * ue + lower[r, 2] * math.sin(np.pi * ue))
    y = yaw[r, 0] + ue * (yaw[r, 1] - yaw[r, 0])
    x, yy = path_xy(cum, cos_h, sin_h, wx, wy, a_lo, a_n, s)
    return x, yy, z, y


@njit(cache=True)
def _sample(pv, fx, swp, pth, a_lo, a_n, r, u, lowered, kc, hips, ankle, foot, sag):
    """Pelvis, hips and both feet at row ``r``, local time ``u``: fills hips (2, 3), ankle (2, 3),
    foot (2, 6) = yaw, pitch, planted (1/0), swing b, cos and sin of the yaw, and sag (2, 2) (the
    swing's sagittal ankle); returns the pelvis (x, y, z, yaw)."""
    ue = ease(u, pv[2][r])
    px, py, pz, yaw = _pelvis(pv, pth, a_lo, a_n, r, ue, lowered, kc)
    half = kc[K_HALF_HIP]
    lx, ly = -math.sin(yaw), math.cos(yaw)
    hips[0, 0], hips[0, 1], hips[0, 2] = px + half * lx, py + half * ly, pz + half * 0.0
    hips[1, 0], hips[1, 1], hips[1, 2] = px - half * lx, py - half * ly, pz - half * 0.0
    mode, phase = fx[0], pv[3]
    for leg in range(2):
        if mode[r, leg] == FIXED:
            ax, ay, az, fy, cf, sf, p = fixed_foot(fx, r, leg, u, kc)
            foot[leg, 2], foot[leg, 3] = 1.0, -1.0
        else:
            q = swp[r, leg]
            # Swing time tau over T3 + T1, the Bezier parameter eased in and out (smoothstep).
            tau = q[Q_B0] + ue * (q[Q_B1] - q[Q_B0])
            b = tau * tau * (3.0 - 2.0 * tau)
            b = reach_limited(q, phase[r], b, tau, hips[leg, 0], hips[leg, 1], hips[leg, 2], kc)
            ax, ay, az, fy, cf, sf, a_s, a_z = swing_point(q, b, kc[K_FADE])
            p = provisional_pitch(q, b)
            foot[leg, 2], foot[leg, 3] = 0.0, b
            sag[leg, 0], sag[leg, 1] = a_s, a_z
        ankle[leg, 0], ankle[leg, 1], ankle[leg, 2] = ax, ay, az
        foot[leg, 0], foot[leg, 1], foot[leg, 4], foot[leg, 5] = fy, p, cf, sf
    return px, py, pz, yaw


@njit(cache=True)
def _leg_plane(hips, ankle, leg, c, s, kc):
    """The leg in the plane of hip, ankle and the foot's forward axis (cos, sin of its yaw):
    d_u, d_l, alpha, hip, knee."""
    dx, dy, dz = ankle[leg, 0] - hips[leg, 0], ankle[leg, 1] - hips[leg, 1], ankle[leg, 2] - hips[leg, 2]
    d_u = dx * c + dy * s
    d_l = -dx * s + dy * c
    alpha = math.atan2(d_l, -dz)
    hip, knee = leg_ik0(d_u, math.hypot(d_l, dz), kc)
    return d_u, d_l, alpha, hip, knee


@njit(cache=True)
def _pack_rows(sw, swp, lo, hi):
    for r in range(lo, hi):
        pack_swing(sw, swp, r)


@njit(cache=True)
def _prepare_agent(pv, fx, sw, swp, prof, pth, kc, lin_u, lo, m0, hi, p_lo, p_hi, a_lo, a_n, lower_out,
                   end_deficit):
    k = lin_u.shape[0]
    n_rows = hi - m0
    n = n_rows * k
    mode, phase, ctrl, swing_lift = fx[0], pv[3], sw[0], sw[5]
    sv, zv = prof
    ue_all = np.empty(n)
    deficit = np.empty(n)
    hips_all = np.empty((n, 2, 3))
    ankle_all = np.empty((n, 2, 3))
    foot_all = np.empty((n, 2, 6))
    sag_all = np.zeros((n, 2, 2))
    reach = kc[K_DEFICIT_REACH]
    for j in range(n):
        r = m0 + j // k
        u = lin_u[j % k]
        ue_all[j] = ease(u, pv[2][r])
        _sample(pv, fx, swp, pth, a_lo, a_n, r, u, False, kc, hips_all[j], ankle_all[j], foot_all[j], sag_all[j])
        worst = -np.inf
        for leg in range(2):
            dx = ankle_all[j, leg, 0] - hips_all[j, leg, 0]
            dy = ankle_all[j, leg, 1] - hips_all[j, leg, 1]
            dz = ankle_all[j, leg, 2] - hips_all[j, leg, 2]
            d = -dz - math.sqrt(max(reach * reach - (dx * dx + dy * dy), 0.0))
            worst = max(worst, d)
        deficit[j] = worst + 1e-4 if worst > 0.0 else 0.0
    # Per phase: the ends matched to the neighbouring phases, a sine bump inside (gait_ref.prepare).
    for i in range(n_rows):
        row, base = m0 + i, i * k
        end = deficit[base + k - 1]
        start = deficit[base] if i == 0 and m0 == lo else (end_deficit[row - 1] if i == 0 else deficit[base - 1])
        bump_k = 0.0
        for j in range(1, k - 1):
            ue = ue_all[base + j]
            lin = start * (1.0 - ue) + end * ue
            bump_k = max(bump_k, (deficit[base + j] - lin) / max(math.sin(np.pi * ue), 1e-3))
        lower_out[row, 0], lower_out[row, 1], lower_out[row, 2] = start, end, max(bump_k, 0.0)
    _swing_lifts(pv, fx, sw, swp, prof, kc, lo, m0, hi, p_lo, p_hi, k, hips_all, ankle_all, foot_all, sag_all)
    for i in range(n_rows):
        end_deficit[m0 + i] = deficit[i * k + k - 1]


@njit(cache=True)
def _swing_lifts(pv, fx, sw, swp, prof, kc, lo, m0, hi, p_lo, p_hi, k, hips_all, ankle_all, foot_all, sag_all):
    """gait_ref._swing_lifts: per swing, the height of a sin(pi t) rise keeping the sole off the
    ground at every sample (the swing samples of a leg in row order)."""
    mode, phase, ctrl, swing_lift = fx[0], pv[3], sw[0], sw[5]
    sv, zv = prof
    n = (hi - m0) * k
    h = kc[K_ANKLE_H]
    need = np.empty(n)
    level = np.empty(n)
    for leg in range(2):
        jump = np.zeros(hi - lo)
        per_row = np.zeros(hi - lo)
        prev_key, prev_need = -1, 0.0
        for j in range(n):
            r = m0 + j // k
            if mode[r, leg] != SWING:
                continue
            b = foot_all[j, leg, 3]
            _, _, _, hip, knee = _leg_plane(hips_all[j], ankle_all[j], leg, foot_all[j, leg, 4], foot_all[j, leg, 5], kc)
            p = swing_pitch(swp[r, leg], b, hip - knee, kc)
            hx, hz, tx, tz = sole_offsets(p, kc)
            a_s, a_z = sag_all[j, leg, 0], sag_all[j, leg, 1]
            need[j] = sole_lift(sv, zv, p_lo, p_hi, a_s + hx, a_z + hz, a_s + tx, a_z + tz)
            # What the terrain adds over level ground at the higher end of the swing.
            top = max(ctrl[r, leg, 0, 1] - h, ctrl[r, leg, 3, 1] - h)
            level[j] = max(top - min(a_z + hz, a_z + tz), 0.0)
            key = r - 1 if phase[r] == 1 else r
            if key == prev_key:
                jump[key - lo] = max(jump[key - lo], abs(need[j] - prev_need))
            prev_key, prev_need = key, need[j]
        for j in range(n):
            r = m0 + j // k
            if mode[r, leg] != SWING:
                continue
            key = r - 1 if phase[r] == 1 else r
            nd = need[j] if jump[key - lo] > kc[K_LIFT_JUMP] else need[j] - level[j]
            bump = math.sin(np.pi * foot_all[j, leg, 3])
            ratio = (nd + 0.002) / max(bump, 0.3) if (nd > 0.01 and bump > 0.3) else 0.0
            per_row[r - lo] = max(per_row[r - lo], ratio)
        # One value per swing: its T3 row and the T1 row after it share it.
        for row in range(m0, hi):
            if mode[row, leg] != SWING:
                continue
            partner = row + 1 if phase[row] == 3 else row - 1
            if lo <= partner < hi and mode[partner, leg] == SWING:
                value = max(per_row[row - lo], per_row[partner - lo], swing_lift[partner, leg])
                swing_lift[row, leg] = value
                swing_lift[partner, leg] = value
            else:
                swing_lift[row, leg] = max(per_row[row - lo], swing_lift[row, leg])


@njit(cache=True)
def prepare_agents(pv, fx, sw, prof, pth, kc, lin_u, row_lo, row_m0, row_hi, prof_lo, prof_hi, path_lo, path_n,
                   end_deficit):
    """Fill ``lower`` (pv[9]), ``swing_lift`` (sw[5]) and ``end_deficit`` for rows row_m0[a]..row_hi[a]
    of every agent (rows before row_m0[a] were prepared before)."""
    swp = np.empty((pv[0].shape[0], 2, N_SWING))
    for a in range(row_lo.shape[0]):
        if row_m0[a] < row_hi[a]:
            _pack_rows(sw, swp, row_m0[a], row_hi[a])
            _prepare_agent(pv, fx, sw, swp, prof, pth, kc, lin_u, row_lo[a], row_m0[a], row_hi[a], prof_lo[a],
                           prof_hi[a], path_lo[a], path_n[a], pv[9], end_deficit)


@njit(cache=True)
def evaluate_agents(pv, fx, sw, prof, pth, kc, t, frame_lo, frame_hi, row_lo, row_hi, prof_lo, prof_hi, path_lo,
                    path_n, positions, angles, pose, rotation, adduction, support, step_index, phase_out):
    """Frames of every agent at times ``t[frame_lo[a]:frame_hi[a]]`` (gait_ref.evaluate), into the
    output arrays (n, ...) in place."""
    t0, dur, step, phase = pv[0], pv[1], pv[4], pv[3]
    sv, zv = prof
    hips = np.empty((2, 3))
    ankle = np.empty((2, 3))
    foot = np.empty((2, 6))
    swp = np.empty((t0.shape[0], 2, N_SWING))
    sag = np.zeros((2, 2))
    l1 = kc[K_THIGH]
    h = kc[K_ANKLE_H]
    heel, toe = kc[K_HEEL], kc[K_TOE]
    clearance = kc[K_CLEARANCE]
    for a in range(frame_lo.shape[0]):
        lo, hi, p_lo, p_hi = row_lo[a], row_hi[a], prof_lo[a], prof_hi[a]
        if frame_hi[a] <= frame_lo[a]:
            continue
        t_min, t_max = t[frame_lo[a]], t[frame_lo[a]]
        for i in range(frame_lo[a], frame_hi[a]):
            t_min, t_max = min(t_min, t[i]), max(t_max, t[i])
        r_min = min(max(search_right(t0, lo, hi, t_min) - 1, lo), hi - 1)
        r_max = min(max(search_right(t0, lo, hi, t_max) - 1, lo), hi - 1)
        _pack_rows(sw, swp, r_min, r_max + 1)       # the rows these frames fall in
        for i in range(frame_lo[a], frame_hi[a]):
            r = min(max(search_right(t0, lo, hi, t[i]) - 1, lo), hi - 1)
            u = min(max((t[i] - t0[r]) / dur[r], 0.0), 1.0)
            px, py, pz, yaw = _sample(pv, fx, swp, pth, path_lo[a], path_n[a], r, u, True, kc, hips, ankle, foot, sag)
            positions[i, 0, 0], positions[i, 0, 1], positions[i, 0, 2] = px, py, pz
            for leg in range(2):
                fy, cf, sf = foot[leg, 0], foot[leg, 4], foot[leg, 5]
                d_u, d_l, alpha, hip, knee = _leg_plane(hips, ankle, leg, cf, sf, kc)
                pitch = foot[leg, 1]
                if foot[leg, 2] == 0.0:
                    # The swing foot's pitch, and the ankle lifted where the sole would touch.
                    b = foot[leg, 3]
                    for _ in range(2):
                        pitch = swing_pitch(swp[r, leg], b, hip - knee, kc)
                        hx, hz, tx, tz = sole_offsets(pitch, kc)
                        a_s, a_z = sag[leg, 0], sag[leg, 1]
                        lift = sole_lift(sv, zv, p_lo, p_hi, a_s + hx, a_z + hz - clearance, a_s + tx,
                                         a_z + tz - clearance)
                        if not lift > 0.0:
                            break
                        ankle[leg, 2] += lift
                        sag[leg, 1] += lift
                        dz = ankle[leg, 2] - hips[leg, 2]
                        alpha = math.atan2(d_l, -dz)
                        hip, knee = leg_ik0(d_u, math.hypot(d_l, dz), kc)
                ca, sa = math.cos(alpha), math.sin(alpha)
                sh, ch = math.sin(hip), math.cos(hip)
                base = 1 + 5 * leg
                for c in range(3):
                    positions[i, base, c] = hips[leg, c]
                    positions[i, base + 2, c] = ankle[leg, c]
                positions[i, base + 1, 0] = hips[leg, 0] + l1 * (sh * cf - ch * (sa * sf))
                positions[i, base + 1, 1] = hips[leg, 1] + l1 * (sh * sf - ch * (-sa * cf))
                positions[i, base + 1, 2] = hips[leg, 2] + l1 * (sh * 0.0 - ch * ca)
                cp, sp = math.cos(pitch), math.sin(pitch)
                for q, x in ((3, -heel), (4, toe)):
                    along = x * cp + h * sp
                    up = x * sp - h * cp
                    positions[i, base + q, 0] = ankle[leg, 0] + along * cf + up * 0.0
                    positions[i, base + q, 1] = ankle[leg, 1] + along * sf + up * 0.0
                    positions[i, base + q, 2] = ankle[leg, 2] + along * 0.0 + up * 1.0
                angles[i, 1 + 3 * leg] = hip
                angles[i, 2 + 3 * leg] = knee
                angles[i, 3 + 3 * leg] = pitch - (hip - knee)
                rotation[i, leg] = fy - yaw
                adduction[i, leg] = alpha
            angles[i, 0] = 0.0
            left, right = foot[0, 2] == 1.0, foot[1, 2] == 1.0
            support[i] = 0 if (left and right) else (1 if left else (2 if right else 3))
            half = 0.5 * yaw
            pose[i, 0], pose[i, 1], pose[i, 2] = px, py, pz
            pose[i, 3], pose[i, 4], pose[i, 5], pose[i, 6] = math.cos(half), 0.0, 0.0, math.sin(half)
            step_index[i] = step[r]
            phase_out[i] = phase[r]
