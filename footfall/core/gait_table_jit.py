"""Which rolls of the roll grid can matter, compiled with numba (no trigonometric call per roll).

The phase table's push-offs search, per step, the back foot rolled about its ball over the
rolls of ``gait_table.roll_grid`` (footfall/core/gait_table_grid.py): an argmin of the
toe-off cost and first fits of the level and Table-1 heel-strike tests, each roll costing a
two-link IK (two ``arccos`` and an ``arctan2``).  The table must keep its bits, and numpy's
``arccos``/``arctan2`` (SVML on this machine) differ from libm's in the last bit, so the exact
values stay numpy's; these kernels only rule rolls OUT, by algebra (square roots, no
trigonometric call) or a 13th-order arctangent (error < 2e-10 rad), with margins of 1e-6 rad
(1e-4 for the toe-off's cosine test), orders above every rounding difference.  A roll that is not ruled out is evaluated by numpy
exactly as before; so the searches' answers are the full grid's, bit for bit
(tests/core/test_gait_keys.py, tests/core/test_gait_tables_many.py).

IK geometry (footfall/core/ik.py): hip h, ankle a, ``d`` = |a - h| clipped to the legs'
range, ``phi`` = atan2(a_s - h_s, h_z - a_z); the shank's angle is ``phi - alpha`` with
``cos alpha = (shank^2 + d^2 - thigh^2) / (2 shank d)`` (the triangle's angle at the ankle), the
hip's ``phi + beta``, the knee ``pi - gamma``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["toe_off_mask", "first_fits", "segment_argmin", "placement_yaws", "fill_legs", "scatter_rows", "step_times"]

_MARGIN = 1e-6          # rad: far above the few-ulp differences of numpy's and these angles
_TAN_PI_12 = 0.2679491924311227
_SQRT3 = 1.7320508075688772


@njit(cache=True, error_model="numpy")
def toe_off_mask(row_of, dx, dz, cos_psi, sin_psi, toe, pelvis, reach, limit, l1, l2, d_lo, d_hi, keep, count):
    """The rolls ``j`` of each step ``q`` whose toe-off cost (gait_keys_pushoff.toe_off_cost) may
    be at most ``limit``, in grid order in ``keep[q, :count[q]]``; the others surely cost more
    (their lowering alone, or their ankle angle's error).  ``count[q]`` > keep's width: too
    many to keep (the caller evaluates the whole grid).

    row_of (m,): each step's row of the roll tables dx, dz, cos_psi, sin_psi (u, g) (the roll's
    ankle offset from the toe tip; cos and sin of pitch - target ankle angle); toe, pelvis (m, 2)."""
    r2 = reach * reach
    # (1e-4 rad, not _MARGIN: near a small limit cos is flat, so its test needs the wider margin
    # to stay above the ~1e-8 an almost straight leg's sqrt loses)
    cos_lim = math.cos(limit + 1e-4)
    c0, c1 = l2 * l2 - l1 * l1, 1.0 / (2.0 * l2)
    lo2, hi2 = d_lo * d_lo, d_hi * d_hi
    g = dx.shape[1]
    cap = keep.shape[1]
    flag = np.empty(g, dtype=np.bool_)
    for q in range(len(row_of)):
        r = row_of[q]
        ps, pz, ts, tz = pelvis[q, 0], pelvis[q, 1], toe[q, 0], toe[q, 1]
        dxr, dzr, cpr, spr = dx[r], dz[r], cos_psi[r], sin_psi[r]
        for j in range(g):                    # (no branch, no division: vectorised, ~2 ns a roll)
            a_s = ts - dxr[j]
            a_z = tz - dzr[j]
            ds = a_s - ps
            ds0 = min(abs(ds), reach)
            z = min(pz, a_z + math.sqrt(r2 - ds0 * ds0))
            dzz = z - a_z
            d2 = ds * ds + dzz * dzz
            # cos(x - psi) d^2 = E A + (d sin alpha) B, with d cos alpha = E (the law of cosines),
            # A = d cos(phi - psi), B = d sin(phi - psi); x = phi - alpha the shank's angle
            e = (c0 + d2) * c1
            sad = math.sqrt(max(0.0, d2 - e * e))
            far = (e * (dzz * cpr[j] + ds * spr[j]) + sad * (ds * cpr[j] - dzz * spr[j]) < cos_lim * d2
                   and d2 <= hi2 and d2 >= lo2)       # (a clipped leg is kept: numpy decides)
            # cost >= its lowering term; |ankle angle - target| > limit (mod 2 pi: a wrapped
            # angle only ever looks nearer); NaN is kept
            flag[j] = not (5.0 * (pz - z) > limit + 1e-9 or far)
        n = 0
        for j in range(g):
            if flag[j]:
                if n < cap:
                    keep[q, n] = j
                n += 1
        count[q] = n


@njit(cache=True, error_model="numpy")
def _atan01(a):
    # arctan on [0, 1]: reduced to |t| <= tan(pi/12) (atan a = pi/6 + atan t), then Taylor to
    # t^13 (alternating: error <= t^15 / 15 < 2e-10)
    base = 0.0
    if a > _TAN_PI_12:
        a = (a * _SQRT3 - 1.0) / (a + _SQRT3)
        base = math.pi / 6.0
    t2 = a * a
    p = 1.0 / 13.0
    p = 1.0 / 11.0 - t2 * p
    p = 1.0 / 9.0 - t2 * p
    p = 1.0 / 7.0 - t2 * p
    p = 1.0 / 5.0 - t2 * p
    p = 1.0 / 3.0 - t2 * p
    p = 1.0 - t2 * p
    return base + a * p


@njit(cache=True, error_model="numpy")
def _atan2(y, x):
    ay, ax = abs(y), abs(x)
    if ay == 0.0 and ax == 0.0:
        return 0.0
    t = _atan01(ay / ax) if ay <= ax else math.pi / 2.0 - _atan01(ax / ay)
    if x < 0.0:
        t = math.pi - t
    return -t if y < 0.0 else t


@njit(cache=True, error_model="numpy")
def _acos(c):
    c = min(1.0, max(-1.0, c))
    return _atan2(math.sqrt(max(0.0, 1.0 - c * c)), c)


@njit(cache=True, error_model="numpy")
def _side(v, lo):
    """+1 surely v >= lo, -1 surely v < lo, 0 uncertain (or NaN)."""
    if v >= lo + _MARGIN:
        return 1
    if v < lo - _MARGIN:
        return -1
    return 0


@njit(cache=True, error_model="numpy")
def first_fits(row_of, pitch, dx, dz, toe, hips, nominal, level, l1, l2, d_min, d_max, ankle_lim, knee_lo, hip_lo,
               cap, maybe, count, complete):
    """For each step ``q``: the first ``cap`` rolls (in grid order) that are not surely failing
    the fit test, in ``maybe[q, :count[q]]``; ``complete[q]`` when the scan covered the grid
    (every other roll surely fails).  The test (gait_table_steps.step_keys) of leg_ik(hips[q],
    the rolled ankle): reachable, ankle angle <= ankle_lim, and either (``level``) knee >=
    knee_lo and hip >= hip_lo, or (Table 1) pitch <= nominal[q] + 1e-12 (exact here).  The scan
    stops at a roll that surely passes."""
    g = dx.shape[1]
    c1 = (l1 * l1 + l2 * l2) / (2.0 * l1 * l2)
    c2 = 1.0 / (2.0 * l1 * l2)
    cos_knee = math.cos(math.pi - knee_lo)          # knee >= knee_lo <=> cos gamma >= this
    for q in range(len(row_of)):
        r = row_of[q]
        hs, hz = hips[q, 0], hips[q, 1]
        n = 0
        done = True
        for j in range(g):
            if not level and not (pitch[r, j] <= nominal[q] + 1e-12):
                continue                                        # exact: the same floats as numpy's
            ds = (toe[q, 0] - dx[r, j]) - hs
            dzz = hz - (toe[q, 1] - dz[r, j])
            d_raw = math.sqrt(ds * ds + dzz * dzz)
            state = 1
            if d_raw > d_max + 1e-9 + 1e-12 or d_raw < d_min - 1e-9 - 1e-12:
                state = -1
            elif not (d_raw <= d_max + 1e-9 - 1e-12 and d_raw >= d_min - 1e-9 + 1e-12):
                state = 0
            if state != -1:
                if not dzz > 1e-3 * d_raw:
                    state = 0                                   # near atan2's cut: leave it to numpy
                else:
                    d = min(max(d_raw, d_min + 1e-12), d_max)
                    cg = c1 - d * d * c2
                    if level and cg < cos_knee - 1e-9:
                        continue                    # knee surely < knee_lo (acos decreasing)
                    knee = math.pi - _acos(cg)
                    hip = _atan2(ds, dzz) + _acos((l1 * l1 + d * d - l2 * l2) / (2.0 * l1 * d))
                    state = min(state, _side(ankle_lim, pitch[r, j] - (hip - knee)))
                    if level:
                        state = min(state, _side(knee, knee_lo), _side(hip, hip_lo))
            if state == -1:
                continue
            maybe[q, n] = j
            n += 1
            if state == 1 or n == cap:
                done = j == g - 1
                break
        count[q] = n
        complete[q] = done


@njit(cache=True)
def segment_argmin(q, cost, m):
    """Per step ``s`` < m: the index into ``cost`` of the first least cost among the entries
    with ``q == s`` (q sorted), -1 where there are none; np.argmin's first-minimum rule."""
    best = np.full(m, -1, dtype=np.int64)
    for i in range(len(q)):
        s = q[i]
        if best[s] < 0 or cost[i] < cost[best[s]]:
            best[s] = i
    return best


@njit(cache=True)
def placement_yaws(target, side, seg, threshold, out):
    """turning.placement_yaws_rad of walks ``seg[w]:seg[w + 1]`` (target headings and sides (m,),
    each walk from its two initial feet), the same operations in the same order, into ``out``
    (numba's float % is Python's: fmod, then the divisor's sign)."""
    two_pi = 2.0 * math.pi
    for w in range(len(seg) - 1):
        lo = seg[w]
        last_l, last_r = 0.0, 0.0
        for k in range(lo, seg[w + 1]):
            foot = side[k]
            if k - lo < 2:
                prev = out[k - 1] if k > lo else target[lo]
                out[k] = prev + (math.pi - ((math.pi - (target[k] - prev)) % two_pi))
            else:
                own, other = (last_l, last_r) if foot == 1 else (last_r, last_l)
                want = own + (math.pi - ((math.pi - (target[k] - own)) % two_pi))
                a, b = own - threshold, other - threshold
                lo_ = b if b > a else a                         # Python's max(a, b)
                a, b = own + threshold, other + threshold
                hi_ = b if b < a else a                         # Python's min(a, b)
                if lo_ <= hi_:
                    v = lo_ if lo_ > want else want
                    out[k] = hi_ if hi_ < v else v
                else:
                    out[k] = other
            if foot == 1:
                last_l = out[k]
            else:
                last_r = out[k]


@njit(cache=True)
def _copy_pair(out, rows, left, mover, other):
    # rows (n,): each step's row; the moving leg's values (``mover``) go to leg 0 where left,
    # else leg 1, the other leg's to the other; a (1, P) source is a default shared by all rows
    one_m, one_o = mover.shape[0] == 1, other.shape[0] == 1
    size = mover.shape[1]
    for j in range(len(rows)):
        row = rows[j]
        jm = 0 if one_m else j
        jo = 0 if one_o else j
        if left[j]:
            for p in range(size):
                out[row, 0, p] = mover[jm, p]
            for p in range(size):
                out[row, 1, p] = other[jo, p]
        else:
            for p in range(size):
                out[row, 0, p] = other[jo, p]
            for p in range(size):
                out[row, 1, p] = mover[jm, p]


@njit(cache=True)
def fill_legs(out, dst, left, m0, o0, m1, o1, m2, o2):
    """A leg column of the rows of steps (gait_table_steps.middle_columns): row ``dst[j, r]``
    (r = T3, T1, T2 of step j) gets the moving leg's values ``m_r[j]`` on the step's side (leg 0
    where ``left[j]``) and ``o_r[j]`` on the other leg.  Sources are (n, P), or (1, P) for a
    default shared by every step; ``out`` is (rows, 2, P).  Values are copied as they are.
    (Both legs of a row at once: a pass per source wrote every row's cache lines twice.)"""
    _copy_pair(out, dst[:, 0], left, m0, o0)
    _copy_pair(out, dst[:, 1], left, m1, o1)
    _copy_pair(out, dst[:, 2], left, m2, o2)


@njit(cache=True)
def scatter_rows(out, dst, src):
    """out[dst[i]] = src[i] for the rows of 2-D arrays, as numpy's fancy-index assignment copies
    them (a third of its time: no per-element iterator).  ``dst`` must lie in ``out``'s rows
    (not checked here: gait_table_store._placed checks it)."""
    for i in range(dst.shape[0]):
        row = dst[i]
        for p in range(src.shape[1]):
            out[row, p] = src[i, p]


@njit(cache=True)
def step_times(t3, t1, t2, bounds, t0, start, k1_s, final_s, end):
    """gait_table_steps.step_times' loop: per walk ``bounds[w]:bounds[w + 1]`` from ``t0[w]``,
    each step's lift-off, K1, heel strike and end, added up one at a time in walking order."""
    for w in range(len(t0)):
        t = t0[w]
        for j in range(bounds[w], bounds[w + 1]):
            start[j] = t
            t += t3[j]
            k1_s[j] = t
            t += t1[j]
            final_s[j] = t
            t += t2[j]
            end[j] = t
