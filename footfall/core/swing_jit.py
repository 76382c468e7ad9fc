"""The swing adjustment of footfall/core/swing.py compiled with numba, one swing at a time.

The numpy version in swing.py is the reference: it batches the still-colliding swings, but on
the planner's batches (tens of rows, 18 samples) its cost is numpy's per-call overhead, about
0.3 ms per adjustment iteration (docs/model.md).  This module runs the same arithmetic per row
in a compiled loop (paper §5.2: Bezier samples, the range-maximum bound and the exact
segment-vs-profile clearance, the moves of the control points), so an iteration costs what
its arithmetic costs.  Results agree with the reference to rounding (sums in another order);
tests/core/test_swing.py compares the two on random swings.

The adjustment loop needs positions only: the knee is placed from the hip angle's sine and
cosine by algebra (no trigonometric call), and the angles are computed once, on the final
curve (``_angles``; step_jit.py takes only the few it needs).  ``support_rows`` is
legality.StepModel.support's loop.

Caching: numba's cache (``cache=True``) keeps a caller's compiled code keyed on the caller's
own file, and step_jit.py's kernels compile these functions into themselves, so an edit here
alone would leave step_jit's cached kernels running the old code.  footfall/numba_cache.py
names the cache directory by a hash of every kernel module, so any edit starts a fresh cache.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["adjust_rows", "support_rows"]


@njit(cache=True)
def _search(a, v, right):
    """``np.searchsorted(a, v, side)`` for one value."""
    lo, hi = 0, a.shape[0]
    while lo < hi:
        mid = (lo + hi) // 2
        if (a[mid] <= v) if right else (a[mid] < v):
            lo = mid + 1
        else:
            hi = mid
    return lo


@njit(cache=True)
def _height(sv, zv, s):
    """GroundQuery.height_at for one s."""
    i = min(max(_search(sv, s, True) - 1, 0), sv.shape[0] - 2)
    s0, s1, z0, z1 = sv[i], sv[i + 1], zv[i], zv[i + 1]
    width = s1 - s0
    if width > 0.0:
        t = min(max((s - s0) / width, 0.0), 1.0)
        return z0 + t * (z1 - z0)
    return z1


@njit(cache=True)
def _max_over(table, offsets, levels, s0, inv_bin, n_bins, lo, hi):
    """GroundQuery.max_over for one interval."""
    top = n_bins - 1
    i0 = min(max(int((lo - s0) * inv_bin), 0), top)
    i1 = min(max(int((hi - s0) * inv_bin), i0), top)
    level = levels[i1 - i0]
    base = offsets[level]
    return max(table[base + i0], table[base + i1 + 1 - (1 << level)])


@njit(cache=True)
def _clearance(sv, zv, a_s, a_z, b_s, b_z, dil):
    """GroundQuery.clearance_split for one segment."""
    lo, hi = min(a_s, b_s), max(a_s, b_s)
    ds = b_s - a_s
    steep = abs(ds) < 1e-12
    slope = 0.0 if steep else (b_z - a_z) / ds
    z_low = min(a_z, b_z)
    z_lo = z_low if steep else a_z + (lo - a_s) * slope
    z_hi = z_low if steep else a_z + (hi - a_s) * slope
    c = min(z_lo - _height(sv, zv, lo), z_hi - _height(sv, zv, hi))
    i0 = _search(sv, lo - dil, False)
    i1 = _search(sv, hi + dil, True)
    for i in range(i0, i1):
        probe = min(max(sv[i], lo), hi)
        zs = z_low if steep else a_z + (probe - a_s) * slope
        c = min(c, zs - zv[i])
    return c


@njit(cache=True)
def _poses(cs, cz, basis, t, pitch0, pitch1, knots, k1_s, heel_m, toe_m, ankle_h, l1, l2, out):
    """swing_pose._poses for one row, positions only; out (16, T + 2): ankle s z, heel s z,
    toe s z, knee s z, hip s z, (rows 10, 11 left for ``_angles``), reachable (1.0/0.0), and
    the sine and cosine of the hip angle and the knee's law-of-cosines value (rows 13-15).

    The knee is placed without trigonometry: with alpha = atan2(ds, dz) (hip to ankle) and
    beta = acos(c) (the law of cosines), sin and cos of alpha + beta follow from ds / d, dz / d,
    c and sqrt(1 - c^2), the same point as hip + l1 (sin, -cos)(alpha + beta) to rounding.  The
    adjustment loop needs only positions; the angles are computed once, on the final curve."""
    n = t.shape[0]
    for j in range(n):
        out[0, j] = cs[0] * basis[j, 0] + cs[1] * basis[j, 1] + cs[2] * basis[j, 2] + cs[3] * basis[j, 3]
        out[1, j] = cz[0] * basis[j, 0] + cz[1] * basis[j, 1] + cz[2] * basis[j, 2] + cz[3] * basis[j, 3]
    same = pitch0 == pitch1
    tan0 = math.tan(pitch0)
    for j in range(n):
        tp = tan0 if same else math.tan(pitch0 + t[j] * (pitch1 - pitch0))
        sole_z = out[1, j] - ankle_h
        out[2, j] = out[0, j] - heel_m
        out[4, j] = out[0, j] + toe_m
        out[3, j] = sole_z - heel_m * tp
        out[5, j] = sole_z + toe_m * tp
    # hip on K0 -> K1 -> K2 by the ankle's arc-length progress (swing_pose._hip_path); the
    # cumulative arc length goes to row 10 for the moment (``_angles`` overwrites it)
    arc = out[10]
    arc[0] = 0.0
    behind_sum = 0.0
    for j in range(n - 1):
        sa, sb = out[0, j], out[0, j + 1]
        dzj = out[1, j + 1] - out[1, j]
        seg = math.sqrt((sb - sa) * (sb - sa) + dzj * dzj)
        arc[j + 1] = arc[j] + seg
        lo, hi = min(sa, sb), max(sa, sb)
        behind = min(max((k1_s - lo) / max(hi - lo, 1e-12), 0.0), 1.0)
        behind_sum += seg * behind
    total = max(arc[n - 1], 1e-12)
    p1 = behind_sum / total
    d01_s, d01_z = knots[1, 0] - knots[0, 0], knots[1, 1] - knots[0, 1]
    d12_s, d12_z = knots[2, 0] - knots[1, 0], knots[2, 1] - knots[1, 1]
    d_min, d_max = abs(l1 - l2), l1 + l2
    for j in range(n):
        progress = arc[j] / total
        w1 = min(max(progress / max(p1, 1e-9), 0.0), 1.0)
        w2 = min(max((progress - p1) / max(1.0 - p1, 1e-9), 0.0), 1.0)
        hip_s = knots[0, 0] + w1 * d01_s + w2 * d12_s
        hip_z = knots[0, 1] + w1 * d01_z + w2 * d12_z
        out[8, j], out[9, j] = hip_s, hip_z
        ds = out[0, j] - hip_s
        dz = hip_z - out[1, j]
        d_raw = math.sqrt(ds * ds + dz * dz)
        out[12, j] = 1.0 if (d_raw <= d_max + 1e-9) and (d_raw >= d_min - 1e-9) else 0.0
        d = min(max(d_raw, d_min + 1e-12), d_max)
        sin_h, cos_h = _hip_sin_cos(ds, dz, d_raw, d, l1, l2)
        out[6, j] = hip_s + l1 * sin_h
        out[7, j] = hip_z - l1 * cos_h
        out[13, j], out[14, j] = sin_h, cos_h
        out[15, j] = _knee_cos(d, l1, l2)


@njit(cache=True)
def _hip_sin_cos(ds, dz, d_raw, d, l1, l2):
    """sin and cos of the IK hip angle atan2(ds, dz) + acos(c), without calling either."""
    if d_raw > 0.0:
        sa, ca = ds / d_raw, dz / d_raw
    else:
        sa, ca = 0.0, 1.0                 # atan2(0, 0) = 0
    cb = min(max((l1 * l1 + d * d - l2 * l2) / (2.0 * l1 * d), -1.0), 1.0)
    sb = math.sqrt(max((1.0 - cb) * (1.0 + cb), 0.0))
    return sa * cb + ca * sb, ca * cb - sa * sb


@njit(cache=True)
def _knee_cos(d, l1, l2):
    """The knee's law-of-cosines value: knee_rad = pi - acos(this), increasing with it."""
    return min(max((l1 * l1 + l2 * l2 - d * d) / (2.0 * l1 * l2), -1.0), 1.0)


@njit(cache=True)
def _hip_angle(sin_h, cos_h, ds, dz):
    """The IK hip angle atan2(ds, dz) + acos(c) from its sine and cosine (``_hip_sin_cos``), on
    the branch atan2(ds, dz) + [0, pi]: when atan2(ds, dz) > 0 (ds > 0, or ds = 0 with the ankle
    above the hip) the sum lies in (0, 2 pi)."""
    hip = math.atan2(sin_h, cos_h)
    if hip < 0.0 and (ds > 0.0 or (ds == 0.0 and dz < 0.0)):
        hip += 2.0 * math.pi
    return hip


@njit(cache=True)
def _leg_angles(ds, dz, l1, l2):
    """ik.leg_ik's (hip_rad, knee_rad) for the ankle (ds, dz) from the hip (ds along s, dz down),
    with the hip-ankle distance, the hip angle's sine and cosine and the knee's cosine value.

    The hip atan2(ds, dz) + acos(c) is one atan2 of its sine and cosine (``_hip_sin_cos``),
    taken on the branch of atan2(ds, dz) + [0, pi]: equal to rounding, one call fewer."""
    d_min, d_max = abs(l1 - l2), l1 + l2
    d_raw = math.sqrt(ds * ds + dz * dz)
    d = min(max(d_raw, d_min + 1e-12), d_max)
    q = _knee_cos(d, l1, l2)
    sin_h, cos_h = _hip_sin_cos(ds, dz, d_raw, d, l1, l2)
    return _hip_angle(sin_h, cos_h, ds, dz), math.pi - math.acos(q), d_raw, sin_h, cos_h, q


@njit(cache=True)
def _angles(p, l1, l2):
    """The swing hip and knee angles (rows 10, 11 of poses p) at the interior samples, from the
    hip and ankle positions: ik.leg_ik to rounding, run once on the final curve."""
    for j in range(1, p.shape[1] - 1):
        p[10, j] = _hip_angle(p[13, j], p[14, j], p[0, j] - p[8, j], p[9, j] - p[1, j])
        p[11, j] = math.pi - math.acos(p[15, j])


@njit(cache=True)
def _slack(p, sv, zv, table, offsets, levels, s0, inv_bin, n_bins, margin, side, slack):
    """swing._collisions for one row: slack[:T] from poses p (16, T + 2); slack (2 T + 1,), its
    tail a scratch buffer (no allocation per iteration)."""
    n_t = p.shape[1] - 2
    foot = slack[n_t:]
    for j in range(n_t + 1):
        k = j + 1
        d_cell = max(side[j], side[k])
        lo = min(p[2, j], p[2, k]) - d_cell
        hi = max(p[4, j], p[4, k]) + d_cell
        low = min(min(p[3, j], p[5, j]), min(p[3, k], p[5, k]))
        f = low - _max_over(table, offsets, levels, s0, inv_bin, n_bins, lo, hi) - min(margin[j], margin[k])
        if f < 0.0:
            # exact: the sole at pose k, the heel and toe paths j -> k
            m_path, d_path = min(margin[j], margin[k]), min(side[j], side[k])
            f = _clearance(sv, zv, p[2, k], p[3, k], p[4, k], p[5, k], side[k]) - margin[k]
            f = min(f, _clearance(sv, zv, p[2, j], p[3, j], p[2, k], p[3, k], d_path) - m_path)
            f = min(f, _clearance(sv, zv, p[4, j], p[5, j], p[4, k], p[5, k], d_path) - m_path)
        foot[j] = f
    for i in range(n_t):
        c = i + 1
        ks, kz, an_s, an_z = p[6, c], p[7, c], p[0, c], p[1, c]
        lo = min(ks, an_s) - side[c]
        hi = max(ks, an_s) + side[c]
        sh = min(kz, an_z) - _max_over(table, offsets, levels, s0, inv_bin, n_bins, lo, hi) - margin[c]
        if sh < 0.0:
            sh = _clearance(sv, zv, ks, kz, an_s, an_z, side[c]) - margin[c]
        slack[i] = min(sh, foot[i])
    slack[n_t - 1] = min(slack[n_t - 1], foot[n_t])


@njit(cache=True)
def _run(cs, cz, p0s, p3s, mid_s, mid_z, s_lo, s_hi, z_top, pitch0, pitch1, knots, k1_s, geo,
         ground_sv, ground_zv, table, offsets, levels, gq, sched, consts, max_iterations, p, slack,
         angles=True):
    """The adjustment loop of one row from control points cs, cz (4,) (moved in place).

    Returns (free, iterations); when free, p holds the final curve's poses, with the angles
    (rows 10, 11) only if ``angles``."""
    basis, t, margin, side, w_first, w_second = sched
    heel_m, toe_m, ankle_h, l1, l2 = geo
    s0, inv_bin, n_bins = gq
    move_m, max_move, sin_tilt, cos_tilt = consts
    n_t = t.shape[0] - 2
    for it in range(max_iterations + 1):
        _poses(cs, cz, basis, t, pitch0, pitch1, knots, k1_s, heel_m, toe_m, ankle_h, l1, l2, p)
        _slack(p, ground_sv, ground_zv, table, offsets, levels, s0, inv_bin, n_bins, margin, side, slack)
        clean = True
        for i in range(n_t):
            if slack[i] < 0.0:
                clean = False
                break
        if clean:
            if angles:
                _angles(p, l1, l2)
            return True, it
        if it == max_iterations:
            return False, it
        # split at the summit (first maximum of the interior ankle z); moves as in swing.py
        summit = 0
        for i in range(1, n_t):
            if p[1, i + 1] > p[1, summit + 1]:
                summit = i
        hit = np.zeros(2, dtype=np.bool_)
        move_s = np.zeros(2)
        move_z = np.zeros(2)
        for h in range(2):
            count = 0
            sum_s = 0.0
            sum_z = 0.0
            worst = 0
            worst_v = np.inf
            for i in range(n_t):
                if slack[i] < 0.0 and ((i <= summit) == (h == 0)):
                    count += 1
                    sum_s += p[0, i + 1]
                    sum_z += p[1, i + 1]
                    if slack[i] < worst_v:
                        worst_v = slack[i]
                        worst = i
            if count == 0:
                continue
            hit[h] = True
            inv = 1.0 / count
            ds = sum_s * inv - mid_s
            dz = sum_z * inv - mid_z
            norm = max(math.hypot(ds, dz), 1e-12)
            if dz / norm >= cos_tilt:
                unit_s, unit_z = ds / norm, dz / norm
            else:
                unit_s, unit_z = (-sin_tilt if ds < 0 else sin_tilt), cos_tilt
            w = w_first[worst] if h == 0 else w_second[worst]
            distance = min(max(-worst_v / max(w * unit_z, 0.05), move_m), max_move)
            move_s[h], move_z[h] = distance * unit_s, distance * unit_z
        cs[1] += move_s[0] if hit[0] else 0.0
        cz[1] += move_z[0] if hit[0] else move_z[1]
        cs[2] += move_s[1] if hit[1] else 0.0
        cz[2] += move_z[1] if hit[1] else move_z[0]
        inside = (cs[1] >= s_lo and cs[2] <= s_hi and cs[2] >= s_lo and cs[1] <= s_hi
                  and cz[1] <= z_top and cz[2] <= z_top)
        if not inside:
            return False, it + 1
    return False, max_iterations


@njit(cache=True)
def adjust_rows(cp, cs, cz, box, p0_sz, p3_sz, hip_knots_sz, pitch_rad, k1_s_m, geo,
                ground_sv, ground_zv, table, offsets, levels, gq, sched, consts, max_iterations,
                region_s_m, region_height_m, hip_out, knee_out, reach_out, free, iterations):
    """swing.adjust_swing's loop for every row: cp (n, 4, 2) the start from M, cs/cz (n, 4) the
    first start (moved in place, the final points), box (n,) rows that retry from cp."""
    n = cs.shape[0]
    n_t = sched[1].shape[0] - 2
    p = np.empty((16, n_t + 2))
    slack = np.empty(2 * n_t + 1)
    for r in range(n):
        p0s, p3s = p0_sz[r, 0], p3_sz[r, 0]
        mid_s = 0.5 * (p0s + p3s)
        mid_z = 0.5 * (p0_sz[r, 1] + p3_sz[r, 1])
        s_lo = min(p0s, p3s) - region_s_m
        s_hi = max(p0s, p3s) + region_s_m
        z_top = max(p0_sz[r, 1], p3_sz[r, 1]) + region_height_m
        ok, it = _run(cs[r], cz[r], p0s, p3s, mid_s, mid_z, s_lo, s_hi, z_top, pitch_rad[r, 0],
                      pitch_rad[r, 1], hip_knots_sz[r], k1_s_m[r], geo, ground_sv, ground_zv, table,
                      offsets, levels, gq, sched, consts, max_iterations, p, slack)
        if not ok and box[r]:
            for k in range(4):
                cs[r, k] = cp[r, k, 0]
                cz[r, k] = cp[r, k, 1]
            spent = it
            ok, it = _run(cs[r], cz[r], p0s, p3s, mid_s, mid_z, s_lo, s_hi, z_top, pitch_rad[r, 0],
                          pitch_rad[r, 1], hip_knots_sz[r], k1_s_m[r], geo, ground_sv, ground_zv,
                          table, offsets, levels, gq, sched, consts, max_iterations, p, slack)
            it += spent
        free[r] = ok
        iterations[r] = it
        if ok:
            for i in range(n_t):
                hip_out[r, i] = p[10, i + 1]
                knee_out[r, i] = p[11, i + 1]
                reach_out[r, i] = p[12, i + 1] > 0.5


@njit(cache=True)
def _height_side(sv, zv, s, right):
    """legality.StepModel._height for one s: the right (or left) limit at a riser."""
    n = sv.shape[0]
    i = min(max(_search(sv, s, right) - 1, 0), n - 2)
    s0, s1, z0, z1 = sv[i], sv[i + 1], zv[i], zv[i + 1]
    width = s1 - s0
    if width > 0.0:
        z = z0 + min(max((s - s0) / width, 0.0), 1.0) * (z1 - z0)
    else:
        z = z1 if right else z0
    if s <= sv[0]:
        z = zv[0]
    if s >= sv[n - 1]:
        z = zv[n - 1]
    return z


@njit(cache=True)
def support_rows(s, heel_m, toe_m, ankle_h, eps, risers_s, sv, zv, tolerance_m, ok, z, slope_out):
    """legality.StepModel.support for positions s (n,), the same arithmetic in the same order:
    the sole s - heel .. s + toe on one riser-free stretch, the ground under it within
    ``tolerance_m`` of the chord lifted over any bump, and the sole pitched along the chord about
    the ankle (``ankle_h`` above it) on one riser-free stretch too.  Fills ok (bool, before the pitch test),
    z (the sole line under the ankle) and the chord's slope; the caller takes the pitch with
    numpy's arctan, so that the results are the reference's bit for bit."""
    for r in range(s.shape[0]):
        x = s[r]
        finite = math.isfinite(x)
        if not finite:
            x = 0.0
        heel = x - heel_m
        toe = x + toe_m
        straddle = _search(risers_s, toe - eps, False) - _search(risers_s, heel + eps, True) > 0
        z_heel = _height_side(sv, zv, heel + eps, True)
        z_toe = _height_side(sv, zv, toe - eps, False)
        slope = (z_toe - z_heel) / (toe - heel - 2 * eps)
        i0 = _search(sv, heel + eps, True)
        i1 = _search(sv, toe - eps, False)
        lift = 0.0
        dip = 0.0
        if i1 > i0:
            hi, lo = -np.inf, np.inf
            for i in range(i0, i1):
                excess = zv[i] - (z_heel + (sv[i] - heel - eps) * slope)
                hi = max(hi, excess)
                lo = min(lo, excess)
            lift = max(hi, 0.0)
            dip = max(-lo, 0.0)
        norm = math.sqrt(1.0 + slope * slope)
        cos_p, sin_p = 1.0 / norm, slope / norm
        heel_p = x - heel_m * cos_p + ankle_h * sin_p
        toe_p = x + toe_m * cos_p + ankle_h * sin_p
        if _search(risers_s, toe_p - eps, False) - _search(risers_s, heel_p + eps, True) > 0:
            straddle = True
        ok[r] = finite and not straddle and lift + dip <= tolerance_m + 1e-12
        z[r] = z_heel + (x - heel - eps) * slope + lift
        slope_out[r] = slope
