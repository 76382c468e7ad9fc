"""The key frames, IK, limits, shank clearance and swing of each step, compiled with numba.

``StepModel._evaluate_kinematics`` (footfall/core/legality.py) is the numpy reference: the
key-frame pelvis (footfall/core/keyframes.py, paper §5.1), two-link IK of both legs at the
key frames (footfall/core/ik.py), the joint limits, the shanks against the ground, the swing
adjustment (paper §5.2) and the rotation amounts of Eq. 3.  On the planner's batches its
cost is numpy's fixed cost per operation (~0.5 ms per call, docs/model.md); this module runs
the same arithmetic per step in one compiled loop.  Energies (Eq. 1-4) stay in
footfall/core/energy.py, computed from the rotation amounts returned here.
tests/core/test_legality.py compares both paths on random steps.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from footfall.core.swing_jit import _clearance, _max_over, _run, _search

__all__ = ["kinematics_rows"]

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
    """ik.leg_ik for one leg: (hip_rad, knee_rad, reachable)."""
    ds = as_ - hs
    dz = hz - az
    d_raw = math.hypot(ds, dz)
    d_max, d_min = l1 + l2, abs(l1 - l2)
    reach = d_raw <= d_max + 1e-9 and d_raw >= d_min - 1e-9
    d = min(max(d_raw, d_min + 1e-12), d_max)
    knee = math.pi - math.acos(min(max((l1 * l1 + l2 * l2 - d * d) / (2.0 * l1 * l2), -1.0), 1.0))
    hip = math.atan2(ds, dz) + math.acos(min(max((l1 * l1 + d * d - l2 * l2) / (2.0 * l1 * d), -1.0), 1.0))
    return hip, knee, reach


@njit(cache=True)
def _within(hip, knee, reach, geo):
    """keyframes.legs_within_limits for one leg pose."""
    tol = 1e-9
    return (reach and hip >= geo[_HIP_LO] - tol and hip <= geo[_HIP_HI] + tol
            and knee >= geo[_KNEE_LO] - tol and knee <= geo[_KNEE_HI] + tol)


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
    p = np.empty((13, n_t + 2))
    slack = np.empty(n_t)
    hip = np.empty(7)
    knee = np.empty(7)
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
            h, kn, rc = _ik(ps[pk], pz[pk], as_, az, l1, l2)
            hip[k], knee[k] = h, kn
            limits = limits and _within(h, kn, rc, geo)
            # the shank knee -> ankle out of the ground (GroundQuery.segments_clear, no dilation)
            ks = ps[pk] + l1 * math.sin(h)
            kz = pz[pk] - l1 * math.cos(h)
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
                        consts, max_iterations, p, slack)
        if not free and box:
            cs[1], cs[2] = start1_s, start2_s
            cz[1] = cz[2] = start_z
            spent = it
            free, it = _run(cs, cz, a0s, a2s, mid_s, mid_z, s_lo, s_hi, z_top, pitch_lift[r],
                            pitch_land[r], knots, a1s, geo_swing, ground_sv, ground_zv, table, offsets,
                            levels, gq, sched, consts, max_iterations, p, slack)
            it += spent
        iterations[r] = it
        if not free:
            code[r] = swing_collision
            continue
        ok = True
        kmax = -np.inf
        for i in range(1, n_t + 1):
            ok = ok and _within(p[10, i], p[11, i], p[12, i] > 0.5, geo)
            kmax = max(kmax, p[11, i])
        if not ok:
            code[r] = swing_limit
            continue
        code[r] = legal
        # Eq. 3 rotation amounts: stance leg K0..K3, swing leg K0 -> swing samples -> K2 -> K3
        h_rot = abs(hip[1] - hip[0]) + abs(hip[2] - hip[1]) + abs(hip[3] - hip[2])
        k_rot = abs(knee[1] - knee[0]) + abs(knee[2] - knee[1]) + abs(knee[3] - knee[2])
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
        hip_rot[r] = h_rot + sw_h
        knee_rot[r] = k_rot + sw_k
        for k in range(4):
            cps[r, k, 0] = cs[k]
            cps[r, k, 1] = cz[k]
        knee_max[r] = kmax
