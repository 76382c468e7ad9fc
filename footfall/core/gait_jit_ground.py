"""Ground profile and path look-ups for the gait kernels, compiled with numba (one point at a time).

The scalar forms of GroundProfile.height_at / height_max_at (footfall/core/profile.py), the sole's
clearance over the polyline ground (gait_ref_lift._sole_lift_m) and Path2D.point_at
(footfall/core/path.py), with the same operations in the same order: the same bits
(tests/core/test_gait_eval_parts.py).  ``prof`` is (n, 2) [s, z], ``pth`` (n, 5) [cum s, cos,
sin of the leg's heading, waypoint x, y]; an agent's rows are ``lo`` to ``hi``.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, error_model="numpy", _nrt=False)
def search_right(a, lo, hi, x):
    """np.searchsorted(a[lo:hi], x, side="right") + lo."""
    while lo < hi:
        mid = (lo + hi) >> 1
        if a[mid] <= x:
            lo = mid + 1
        else:
            hi = mid
    return lo


@njit(cache=True, error_model="numpy", _nrt=False)
def _search_s(prof, lo, hi, x):
    """search_right over column 0 (the profile's s, the path's cumulative s)."""
    while lo < hi:
        mid = (lo + hi) >> 1
        if prof[mid, 0] <= x:
            lo = mid + 1
        else:
            hi = mid
    return lo


@njit(cache=True, error_model="numpy", _nrt=False)
def _segment_height(prof, lo, hi, i_raw, s):
    """GroundProfile.height_at at ``s`` given i_raw = searchsorted(s column, s, "right") - 1."""
    i = min(max(i_raw, lo), hi - 2)
    s0, s1, z0, z1 = prof[i, 0], prof[i + 1, 0], prof[i, 1], prof[i + 1, 1]
    width = s1 - s0
    t = (s - s0) / width if width > 0.0 else 1.0
    z = z0 + min(max(t, 0.0), 1.0) * (z1 - z0)
    if s < prof[lo, 0]:
        z = prof[lo, 1]
    if s >= prof[hi - 1, 0]:
        z = prof[hi - 1, 1]
    return z


@njit(cache=True, error_model="numpy", _nrt=False)
def height_at(prof, lo, hi, s):
    """GroundProfile.height_at of the profile at vertices lo..hi-1 of ``prof``."""
    return _segment_height(prof, lo, hi, _search_s(prof, lo, hi, s) - 1, s)


@njit(cache=True, error_model="numpy", _nrt=False)
def height_max_at(prof, lo, hi, s):
    """GroundProfile.height_max_at (the higher of the left and right limits) and the search
    index of ``s`` (searchsorted right - 1, unclipped)."""
    i_raw = _search_s(prof, lo, hi, s) - 1
    z = _segment_height(prof, lo, hi, i_raw, s)
    # The left limit lies on the same segment unless s is exactly a vertex (one search saved).
    if i_raw < lo or prof[i_raw, 0] < s:
        i = min(max(i_raw, lo), hi - 2)
        if prof[i + 1, 1] >= prof[i, 1]:
            # A level or rising segment: the height there is z0 + clip((s - s0) / w) * (z1 - z0),
            # each operation monotone in s after rounding, so the left limit is not higher and the
            # max is z, bit for bit (before the first vertex both are its height).  Skips the
            # nextafter and the second height: most soles over most ground.
            return z, i_raw
        j_raw = i_raw
        left = np.nextafter(s, -np.inf)
    else:
        left = np.nextafter(s, -np.inf)
        j_raw = _search_s(prof, lo, hi, left) - 1
    return max(z, _segment_height(prof, lo, hi, j_raw, left)), i_raw


@njit(cache=True, error_model="numpy", _nrt=False)
def sole_lift(prof, lo, hi, hs, hz, ts, tz):
    """gait_ref._sole_lift_m for one sole (heel (hs, hz), toe (ts, tz))."""
    return sole_lift_at(prof, lo, hi, hs, hz, ts, tz)[0]


@njit(cache=True, error_model="numpy", _nrt=False)
def sole_lift_at(prof, lo, hi, hs, hz, ts, tz):
    """``sole_lift`` and the profile's search indices (searchsorted right) of the heel's and the
    toe's s."""
    ds = ts - hs
    slope = (tz - hz) / (ds if abs(ds) > 1e-12 else 1.0)
    h_heel, i_heel = height_max_at(prof, lo, hi, hs)
    h_toe, i_toe = height_max_at(prof, lo, hi, ts)
    lift = max(h_heel - hz, h_toe - tz)
    # The vertices with s_lo <= s <= s_hi (searchsorted left of s_lo, right of s_hi).
    if hs <= ts:
        s_lo, i0, i1 = hs, i_heel + 1, i_toe + 1
    else:
        s_lo, i0, i1 = ts, i_toe + 1, i_heel + 1
    while i0 > lo and prof[i0 - 1, 0] == s_lo:
        i0 -= 1
    for j in range(i0, i1):
        lift = max(lift, prof[j, 1] - (hz + (prof[j, 0] - hs) * slope))
    return max(lift, 0.0), i_heel + 1, i_toe + 1


# The per-frame lift's sole ends, this far in (m; gait_ref_lift.SOLE_END_M): an end less than this
# past a riser touches the riser's face (the motion checker's 1 mm tolerance, in depth) rather than
# standing inside the step above.  A foot landing flush against the step up ahead passes its
# riser by ~0.2 mm in its last swing frame; lifted clear of the step's top it rose 12 cm for one
# frame.  On sloping ground the end's height moves by at most the slope times this.
SOLE_END_M = 1e-3


@njit(cache=True, error_model="numpy", _nrt=False)
def sole_lift_inside(prof, lo, hi, hs, hz, ts, tz):
    """gait_ref_lift._sole_lift_inside_m for one sole (heel (hs, hz), toe (ts, tz)): the ground
    at each end taken SOLE_END_M inside the sole, vertices strictly between those points."""
    if abs(ts - hs) <= 2.0 * SOLE_END_M:
        return sole_lift(prof, lo, hi, hs, hz, ts, tz)
    ds = ts - hs
    slope = (tz - hz) / ds
    if hs < ts:
        s_lo, s_hi = hs + SOLE_END_M, ts - SOLE_END_M
        h_heel, h_toe = height_at(prof, lo, hi, s_lo), height_at(prof, lo, hi, s_hi)
    else:
        s_lo, s_hi = ts + SOLE_END_M, hs - SOLE_END_M
        h_heel, h_toe = height_at(prof, lo, hi, s_hi), height_at(prof, lo, hi, s_lo)
    lift = max(h_heel - hz, h_toe - tz)
    j = _search_s(prof, lo, hi, s_lo)                # the first vertex after s_lo
    while j < hi and prof[j, 0] < s_hi:
        lift = max(lift, prof[j, 1] - (hz + (prof[j, 0] - hs) * slope))
        j += 1
    return max(lift, 0.0)


@njit(cache=True, error_model="numpy", _nrt=False)
def path_xy(pth, lo, n_legs, s):
    """Path2D.point_at: the path's legs at rows lo..lo+n_legs-1 of ``pth`` (n_legs + 1 rows)."""
    i = min(max(_search_s(pth, lo, lo + n_legs + 1, s) - 1, lo), lo + n_legs - 1)   # (cum s column)
    d = s - pth[i, 0]
    return pth[i, 3] + pth[i, 1] * d, pth[i, 4] + pth[i, 2] * d
