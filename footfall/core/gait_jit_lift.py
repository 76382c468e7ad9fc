"""The lowering pass's swing-lift rule, compiled (gait_ref_lift: ``_swing_lifts`` and its parts).

Per swing, the height of a sin(pi b) rise that keeps the sole off the ground at every lowering
sample: from each sample's need, level and swing parameter b, the steps of the need where b
jumps (re-timing) and at the terrain vertices the heel or toe passes (docs/gait.md, "Swing lift
and sampling").  Called by gait_jit's lowering pass, one agent at a time.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from footfall.core.gait_jit_parts import (F_MODE, F_SWING, K_ANKLE_H, K_LIFT_JUMP, P_PHASE, SWING, leg_base, smooth,
                                          sole_lift)

__all__ = ["swing_lifts"]

# gait_ref.LIFT_* (the same values; a test compares them): an edge's two sides (m either side
# of the vertex), the swing lift's ramps (need in m, sin(pi b)).
LIFT_EDGE_M = 1e-9
LIFT_B_JUMP_LO, LIFT_B_JUMP_HI = 0.06, 0.09
LIFT_NEED_LO_M, LIFT_NEED_HI_M = 0.005, 0.01
LIFT_SIN_LO, LIFT_SIN_HI = 0.2, 0.3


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
def swing_lifts(R, rb, kc, prof, p_lo, p_hi, lo, m0, hi, k, jump, need, level, swing_b, sole, vidx, times,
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
