"""The key frames, IK, limits, shank clearance and swing of each step, compiled with numba.

``StepModel._evaluate_kinematics`` (footfall/core/legality.py) is the numpy reference: the
key-frame pelvis (footfall/core/keyframes.py, paper §5.1), two-link IK of both legs at the
key frames (footfall/core/ik.py), the joint limits, the shanks against the ground, the swing
adjustment (paper §5.2) and the rotation amounts of Eq. 3.  On the planner's batches its
cost is numpy's fixed cost per operation (~0.5 ms per call, docs/model.md); this module runs
the same arithmetic per step in one compiled loop.  Energies (Eq. 1-4) stay in
footfall/core/energy.py, computed from the rotation amounts returned here.
tests/core/test_legality.py compares both paths on random steps.

Per step the cost is the transcendental functions of the IK: the swing's poses are computed
without any (swing_jit._poses), and of the swing leg's angles along its final curve only those
at its turning points are evaluated (``_swing_leg``; Eq. 3 sums |d theta|, which over a run in
one direction is the run's end-to-end change).  tests/core/test_step_fast_paths.py compares
that with every sample's angles summed.  This file compiles swing_jit.py's functions into its
kernels (swing_jit.py, "Caching").
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from footfall.core.swing_jit import _angles, _clearance, _hip_angle, _leg_angles, _max_over, _run, _search

__all__ = ["keyframe_rotations", "kinematics_rows"]

# geo: heel, toe, ankle height, thigh, shank, reach, heel-strike fraction, toe-off fraction,
# hip min/max, knee min/max, ankle min/max (metres, radians)
_HEEL, _TOE, _ANKLE_H, _THIGH, _SHANK, _REACH, _HS, _TO, _HIP_LO, _HIP_HI, _KNEE_LO, _KNEE_HI, \
    _ANK_LO, _ANK_HI = range(14)
# swing: lift, spread, region s, region height, start above ground (0/1), box at risers (0/1)
_LIFT, _SPREAD, _REGION_S, _REGION_H, _ABOVE, _BOX = range(6)


@njit(cache=True)
def _pelvis(bs, bz, fs, fz, fraction, reach):
    """keyframes.double_support_pelvis_sz for one pair of ankles: (s, z, ok)."""
    s = bs + fraction * (fs - bs)
    dxb = s - bs
    dxf = s - fs
    ok = abs(dxb) < reach and abs(dxf) < reach
    zb = bz + math.sqrt(max(reach * reach - dxb * dxb, 0.0))
    zf = fz + math.sqrt(max(reach * reach - dxf * dxf, 0.0))
    return s, min(zb, zf), ok


@njit(cache=True)
def _ik(hs, hz, as_, az, l1, l2):
    """ik.leg_ik for one leg: (hip_rad, knee_rad, reachable, knee_s, knee_z, sin hip, cos hip,
    the knee's cosine value);
    the knee point from the hip angle's sine and cosine (swing_jit._leg_angles), not sin/cos calls."""
    hip, knee, d_raw, sin_h, cos_h, q = _leg_angles(as_ - hs, hz - az, l1, l2)
    reach = d_raw <= l1 + l2 + 1e-9 and d_raw >= abs(l1 - l2) - 1e-9
    return hip, knee, reach, hs + l1 * sin_h, hz - l1 * cos_h, sin_h, cos_h, q


@njit(cache=True)
def _within(hip, knee, reach, geo):
    """keyframes.legs_within_limits for one leg pose."""
    tol = 1e-9
    return (reach and hip >= geo[_HIP_LO] - tol and hip <= geo[_HIP_HI] + tol
            and knee >= geo[_KNEE_LO] - tol and knee <= geo[_KNEE_HI] + tol)


@njit(cache=True)
def _swing_leg(p, n_t, hip, knee, sin_k, cos_k, q_k, geo, l1, l2):
    """(within limits, hip rotation, knee rotation, largest knee flexion) of the swing leg on
    the final curve: poses p (16, T + 2) at the samples (positions, reach, sin/cos of the hip,
    the knee's cosine value; swing_jit._poses) and the key-frame angles hip/knee[4:7] (K0, K2,
    K3) with their sines, cosines and knee cosine values.

    Eq. 3 sums |d theta| along K0 -> samples -> K2 -> K3.  Over a run where theta moves one way
    that sum is |theta(end) - theta(start)|, so the angles are needed only where the direction
    turns, and a joint's extremes over the samples lie at turning points or the end samples.
    The knee's direction is that of its cosine value (acos is monotonic); the hip's is the sign
    of sin(theta_j - theta_{j-1}) = s_j c_{j-1} - c_j s_{j-1}, valid while consecutive angles
    differ by less than 90 degrees (checked: otherwise every sample's angle is computed).
    Equal to ik.leg_ik's angles summed sample by sample, to rounding."""
    m = n_t + 3                      # 0 = K0, 1..n_t the samples, n_t + 1 = K2, n_t + 2 = K3
    reach = True
    for j in range(1, n_t + 1):
        reach = reach and p[12, j] > 0.5
    # -- knee: turning points of its cosine value
    q_prev = q_k[4]
    k_start = knee[4]
    k_rot = 0.0
    direction = 0
    q_lo, q_hi = np.inf, -np.inf
    for j in range(1, m):
        if j <= n_t:
            q = p[15, j]
            q_lo = min(q_lo, q)
            q_hi = max(q_hi, q)
        else:
            q = q_k[4 + j - n_t]
        step = 1 if q > q_prev else (-1 if q < q_prev else 0)
        if step != 0:
            if direction != 0 and step != direction:
                v = _knee_at(p, knee, j - 1, n_t)
                k_rot += abs(v - k_start)
                k_start = v
            direction = step
        q_prev = q
    k_rot += abs(knee[6] - k_start)
    k_min = math.pi - math.acos(q_lo)
    k_max = math.pi - math.acos(q_hi)
    # -- hip: turning points of its angle, and its angle at the first and last sample
    h_lo = min(_hip_at(p, hip, 1, n_t), _hip_at(p, hip, n_t, n_t))
    h_hi = max(_hip_at(p, hip, 1, n_t), _hip_at(p, hip, n_t, n_t))
    h_start = hip[4]
    h_rot = 0.0
    direction = 0
    s_prev, c_prev = sin_k[4], cos_k[4]
    for j in range(1, m):
        if j <= n_t:
            s_j, c_j = p[13, j], p[14, j]
        else:
            s_j, c_j = sin_k[4 + j - n_t], cos_k[4 + j - n_t]
        if s_j * s_prev + c_j * c_prev <= 0.0:     # 90 degrees or more apart: no shortcut
            return _swing_leg_direct(p, n_t, hip, knee, geo, l1, l2)
        cross = s_j * c_prev - c_j * s_prev
        step = 1 if cross > 0.0 else (-1 if cross < 0.0 else 0)
        if step != 0:
            if direction != 0 and step != direction:
                v = _hip_at(p, hip, j - 1, n_t)
                h_rot += abs(v - h_start)
                h_start = v
                if 1 <= j - 1 <= n_t:
                    h_lo = min(h_lo, v)
                    h_hi = max(h_hi, v)
            direction = step
        s_prev, c_prev = s_j, c_j
    h_rot += abs(hip[6] - h_start)
    ok = reach and _within(h_lo, k_min, True, geo) and _within(h_hi, k_max, True, geo)
    return ok, h_rot, k_rot, k_max


@njit(cache=True)
def _knee_at(p, knee, j, n_t):
    """The swing knee angle at index j of K0, samples, K2, K3."""
    if j == 0:
        return knee[4]
    if j <= n_t:
        return math.pi - math.acos(p[15, j])
    return knee[4 + j - n_t]


@njit(cache=True)
def _hip_at(p, hip, j, n_t):
    """The swing hip angle at index j of K0, samples, K2, K3."""
    if j == 0:
        return hip[4]
    if j <= n_t:
        return _hip_angle(p[13, j], p[14, j], p[0, j] - p[8, j], p[9, j] - p[1, j])
    return hip[4 + j - n_t]


@njit(cache=True)
def _swing_leg_direct(p, n_t, hip, knee, geo, l1, l2):
    """``_swing_leg`` with every sample's angles computed and summed one by one."""
    _angles(p, l1, l2)
    ok = True
    kmax = -np.inf
    for i in range(1, n_t + 1):
        ok = ok and _within(p[10, i], p[11, i], p[12, i] > 0.5, geo)
        kmax = max(kmax, p[11, i])
    prev_h, prev_k = hip[4], knee[4]
    sw_h = 0.0
    sw_k = 0.0
    for i in range(1, n_t + 3):
        if i <= n_t:
            h, kn = p[10, i], p[11, i]
        else:
            h, kn = hip[5 + i - n_t - 1], knee[5 + i - n_t - 1]
        sw_h += abs(h - prev_h)
        sw_k += abs(kn - prev_k)
        prev_h, prev_k = h, kn
    return ok, sw_h, sw_k, kmax


@njit(cache=True)
def kinematics_rows(lift_s, lift_z, stance_s, stance_z, land_s, land_z, pitch_lift, pitch_stance,
                    pitch_land, geo, swing, codes, ground_sv, ground_zv, table, offsets, levels,
                    risers_s, gq, sched, consts, max_iterations, touch_m, code, hip_rot, knee_rot,
                    cps, iterations, knee_max):
    """Per step (ankle joints (s, z) of lift-off, stance, landing; sole pitches): the legality
    code (codes = LEGAL, OUT_OF_REACH, JOINT_LIMIT, SHANK_COLLISION, SWING_COLLISION,
    SWING_LIMIT), and for legal steps Eq. 3's rotation amounts, the swing's control points
    (4, 2), its iterations and the swing knee's largest flexion.  Outputs filled in place."""
    legal, out_of_reach, joint_limit, shank_collision, swing_collision, swing_limit = (
        codes[0], codes[1], codes[2], codes[3], codes[4], codes[5])
    basis, t, margin, side, w_first, w_second = sched
    s0, inv_bin, n_bins = gq
    n_t = t.shape[0] - 2
    heel, toe, ankle_h, l1, l2, reach = (geo[_HEEL], geo[_TOE], geo[_ANKLE_H], geo[_THIGH],
                                         geo[_SHANK], geo[_REACH])
    geo_swing = (heel, toe, ankle_h, l1, l2)
    p = np.empty((16, n_t + 2))
    slack = np.empty(2 * n_t + 1)
    hip = np.empty(7)
    knee = np.empty(7)
    sin_k = np.empty(7)
    cos_k = np.empty(7)
    q_k = np.empty(7)
    ps = np.empty(4)
    pz = np.empty(4)
    cs = np.empty(4)
    cz = np.empty(4)
    knots = np.empty((3, 2))
    for r in range(lift_s.shape[0]):
        a0s, a0z, a1s, a1z, a2s, a2z = lift_s[r], lift_z[r], stance_s[r], stance_z[r], land_s[r], land_z[r]
        # key-frame pelvis K0, K1, K2, K3 (keyframes.key_pelvis_sz)
        ps[0], pz[0], ok0 = _pelvis(a0s, a0z, a1s, a1z, geo[_TO], reach)
        ps[2], pz[2], ok2 = _pelvis(a1s, a1z, a2s, a2z, geo[_HS], reach)
        ps[3], pz[3], ok3 = _pelvis(a1s, a1z, a2s, a2z, geo[_TO], reach)
        ps[1], pz[1] = a1s, a1z + reach
        c = legal if (ok0 and ok2 and ok3) else out_of_reach
        # stance leg at K0..K3, swing leg at K0 (back), K2 and K3 (front)
        limits = True
        shanks = True
        for k in range(7):
            pk = k if k < 4 else (0, 2, 3)[k - 4]
            if k < 4:
                as_, az = a1s, a1z
            elif k == 4:
                as_, az = a0s, a0z
            else:
                as_, az = a2s, a2z
            h, kn, rc, ks, kz, sin_k[k], cos_k[k], q_k[k] = _ik(ps[pk], pz[pk], as_, az, l1, l2)
            hip[k], knee[k] = h, kn
            limits = limits and _within(h, kn, rc, geo)
            # the shank knee -> ankle out of the ground (GroundQuery.segments_clear, no dilation)
            lo, hi = min(ks, as_), max(ks, as_)
            if min(kz, az) - _max_over(table, offsets, levels, s0, inv_bin, n_bins, lo, hi) < touch_m:
                if _clearance(ground_sv, ground_zv, ks, kz, as_, az, 0.0) < touch_m:
                    shanks = False
        ankle_k1 = pitch_stance[r] - (hip[1] - knee[1])
        within = ankle_k1 >= geo[_ANK_LO] and ankle_k1 <= geo[_ANK_HI]
        if c == legal and not (limits and within):
            c = joint_limit
        if c == legal and not shanks:
            c = shank_collision
        iterations[r] = 0
        if c != legal:
            code[r] = c
            continue
        # the swing (swing.adjust_swing): start points, then the adjustment loop
        lo_s, hi_s = min(a0s, a2s), max(a0s, a2s)
        span = math.sqrt((a2s - a0s) * (a2s - a0s) + (a2z - a0z) * (a2z - a0z))
        mid_s, mid_z = 0.5 * (a0s + a2s), 0.5 * (a0z + a2z)
        cs[0], cz[0], cs[3], cz[3] = a0s, a0z, a2s, a2z
        cs[1] = mid_s + -swing[_SPREAD] * span
        cs[2] = mid_s + swing[_SPREAD] * span
        cz[1] = cz[2] = mid_z + swing[_LIFT]
        if swing[_ABOVE] > 0.5:
            top = _max_over(table, offsets, levels, s0, inv_bin, n_bins, lo_s, hi_s)
            cz[1] = cz[2] = max(cz[1], top + ankle_h + swing[_LIFT])
        start1_s, start2_s, start_z = cs[1], cs[2], cz[1]
        box = False
        if swing[_BOX] > 0.5:
            box = (_search(risers_s, hi_s + toe, False) > _search(risers_s, lo_s - heel, True))
            if box:
                cs[1], cs[2] = a0s, a2s
        knots[0, 0], knots[0, 1] = ps[0], pz[0]
        knots[1, 0], knots[1, 1] = ps[1], pz[1]
        knots[2, 0], knots[2, 1] = ps[2], pz[2]
        s_lo, s_hi = lo_s - swing[_REGION_S], hi_s + swing[_REGION_S]
        z_top = max(a0z, a2z) + swing[_REGION_H]
        free, it = _run(cs, cz, a0s, a2s, mid_s, mid_z, s_lo, s_hi, z_top, pitch_lift[r], pitch_land[r],
                        knots, a1s, geo_swing, ground_sv, ground_zv, table, offsets, levels, gq, sched,
                        consts, max_iterations, p, slack, False)
        if not free and box:
            cs[1], cs[2] = start1_s, start2_s
            cz[1] = cz[2] = start_z
            spent = it
            free, it = _run(cs, cz, a0s, a2s, mid_s, mid_z, s_lo, s_hi, z_top, pitch_lift[r],
                            pitch_land[r], knots, a1s, geo_swing, ground_sv, ground_zv, table, offsets,
                            levels, gq, sched, consts, max_iterations, p, slack, False)
            it += spent
        iterations[r] = it
        if not free:
            code[r] = swing_collision
            continue
        # the swing leg's limits and Eq. 3 rotation amounts (stance leg K0..K3, swing leg
        # K0 -> swing samples -> K2 -> K3) from its angles at the turning points only
        ok, sw_h, sw_k, kmax = _swing_leg(p, n_t, hip, knee, sin_k, cos_k, q_k, geo, l1, l2)
        if not ok:
            code[r] = swing_limit
            continue
        code[r] = legal
        hip_rot[r] = abs(hip[1] - hip[0]) + abs(hip[2] - hip[1]) + abs(hip[3] - hip[2]) + sw_h
        knee_rot[r] = abs(knee[1] - knee[0]) + abs(knee[2] - knee[1]) + abs(knee[3] - knee[2]) + sw_k
        for k in range(4):
            cps[r, k, 0] = cs[k]
            cps[r, k, 1] = cz[k]
        knee_max[r] = kmax


@njit(cache=True)
def keyframe_rotations(ab, bc, ab_idx, bc_idx, geo, hip_rot, knee_rot):
    """Eq. 3's rotation amounts over the key frames only, per step: the stance leg K0..K3 and
    the swing leg K0 -> K2 -> K3, by the same pelvis and IK arithmetic as ``kinematics_rows``.

    The model's swing leg passes through its Bezier samples between K0 and K2, and sum |d theta|
    along a path is at least its end-to-end change, so these are lower bounds of the model's
    rotation amounts (the lazy exact search's energy bound, footfall/core/search_lazy.py).
    Steps share frames: K0 and K1 depend on (lift-off, stance) only, K2 and K3 on (stance,
    landing).  ``ab`` (m, 4): distinct (lift-off, stance) ankle joints as (s0, z0, s1, z1);
    ``bc`` (k, 4): distinct (stance, landing) as (s1, z1, s2, z2); step r uses ``ab[ab_idx[r]]``
    and ``bc[bc_idx[r]]``.  Outputs (n,) filled in place."""
    l1, l2, reach = geo[_THIGH], geo[_SHANK], geo[_REACH]
    # per (lift-off, stance): stance leg at K0 and K1, swing leg at K0 (hip, knee each)
    first = np.empty((ab.shape[0], 6))
    for i in range(ab.shape[0]):
        a0s, a0z, a1s, a1z = ab[i, 0], ab[i, 1], ab[i, 2], ab[i, 3]
        ps, pz, _ = _pelvis(a0s, a0z, a1s, a1z, geo[_TO], reach)
        first[i, 0], first[i, 1], _, _, _, _, _, _ = _ik(ps, pz, a1s, a1z, l1, l2)
        first[i, 2], first[i, 3], _, _, _, _, _, _ = _ik(a1s, a1z + reach, a1s, a1z, l1, l2)
        first[i, 4], first[i, 5], _, _, _, _, _, _ = _ik(ps, pz, a0s, a0z, l1, l2)
    # per (stance, landing): stance leg at K2 and K3, swing leg at K2 and K3
    second = np.empty((bc.shape[0], 8))
    for i in range(bc.shape[0]):
        a1s, a1z, a2s, a2z = bc[i, 0], bc[i, 1], bc[i, 2], bc[i, 3]
        s2, z2, _ = _pelvis(a1s, a1z, a2s, a2z, geo[_HS], reach)
        s3, z3, _ = _pelvis(a1s, a1z, a2s, a2z, geo[_TO], reach)
        second[i, 0], second[i, 1], _, _, _, _, _, _ = _ik(s2, z2, a1s, a1z, l1, l2)
        second[i, 2], second[i, 3], _, _, _, _, _, _ = _ik(s3, z3, a1s, a1z, l1, l2)
        second[i, 4], second[i, 5], _, _, _, _, _, _ = _ik(s2, z2, a2s, a2z, l1, l2)
        second[i, 6], second[i, 7], _, _, _, _, _, _ = _ik(s3, z3, a2s, a2z, l1, l2)
    for r in range(ab_idx.shape[0]):
        f, g = first[ab_idx[r]], second[bc_idx[r]]
        hip_rot[r] = (abs(f[2] - f[0]) + abs(g[0] - f[2]) + abs(g[2] - g[0])
                      + abs(g[4] - f[4]) + abs(g[6] - g[4]))
        knee_rot[r] = (abs(f[3] - f[1]) + abs(g[1] - f[3]) + abs(g[3] - g[1])
                       + abs(g[5] - f[5]) + abs(g[7] - g[5]))


def _load() -> None:
    """Compile, or load from numba's cache, the lazy bound's kernel at import (the step model's
    kernel loads on its first call; the planner's benchmark makes that call before timing)."""
    from footfall.core.legality import StepParams, step_geo
    from footfall.core.body import Body

    pair = np.array([[0.0, 0.1, 0.6, 0.1]])
    idx = np.zeros(1, dtype=np.int64)
    keyframe_rotations(pair, pair, idx, idx, step_geo(Body(), StepParams()), np.empty(1), np.empty(1))


_load()
