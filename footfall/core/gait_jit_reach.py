"""The swing's reach limit for the gait kernels, compiled with numba (paper §5.1, §5.2).

``reach_limited`` re-times the swing foot along its Bezier so that the hip-ankle distance stays
under its soft target: a safeguarded secant back from the free parameter b to the crossing
nearest b, and the point beside the hip by regula falsi only where needed; the same steps and
constants (REACH_*) as the numpy reference (footfall/core/gait_ref_swing.py).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from footfall.core.gait_jit_parts import (K_LOG2, K_NEAR_T1, K_NEAR_T3, K_REACH_LAND, K_REACH_T1, K_REACH_T3,
                                          K_SOFT, K_FADE, P_PHASE, Q_B0, Q_B1, Q_REACH_SHIFT, Q_REACH_START,
                                          REACH_ITERATIONS, REACH_PROBE, REACH_TOL_B, REACH_TOL_M, logaddexp0,
                                          smooth, swing_point)


@njit(cache=True, error_model="numpy", _nrt=False)
def reach_limited(R, r, q, b, tau, hx, hy, hz, kc):
    """gait_ref._reach_limited for one swing sample: the Bezier parameter kept within reach
    (T1: the foot waits for the hip; T3: it hurries ahead of it), by the same root finder.
    Returns it and ``swing_point`` there (computed once when the swing is not re-timed)."""
    fade = kc[K_FADE]
    here = swing_point(R, r, q, b, fade)
    phase = R[r, P_PHASE]
    if phase != 1.0 and phase != 3.0:
        return b, here
    late = phase == 1.0
    ax, ay, az, fy, cf, sf, _, _ = here
    dx, dy, dz = ax - hx, ay - hy, az - hz
    dist = math.sqrt(dx * dx + dy * dy + dz * dz)
    ahead = dx * cf + dy * sf
    if late:
        reach, near, side = kc[K_REACH_T1], dist > kc[K_NEAR_T1], ahead > 0.0
    else:
        reach, near, side = kc[K_REACH_T3], dist > kc[K_NEAR_T3], ahead < 0.0
    if not (near and tau < 1.0 and side):
        return b, here
    b0, b1 = R[r, q + Q_B0], R[r, q + Q_B1]
    soft = kc[K_SOFT]
    u = (tau - b0) / max(b1 - b0, 1e-9)
    if late:
        limit = reach + (kc[K_REACH_LAND] - reach) * smooth((u - 0.5) / 0.5)
    else:
        start = max(R[r, q + Q_REACH_START], reach)
        limit = reach + (start - reach) * (1.0 - smooth(u / 0.6))
    target = limit - soft * logaddexp0((limit - dist) / soft)
    if not late:
        shift = R[r, q + Q_REACH_SHIFT] * soft * kc[K_LOG2]
        if shift > 0.0:
            target = min(limit, target + shift)
    f_b = dist - target
    if f_b <= 0.0:                              # within the target at b already (a T3 shift)
        return b, here
    # gait_ref._reach_root for one row: from b toward the edge (the swing's parameter at the
    # phase boundary on the hip's side), the crossing nearest b.
    edge = b0 if late else b1
    sign = 1.0 if late else -1.0                # the foot's forward offset times this > 0: past the hip
    e = edge * edge * (3.0 - 2.0 * edge)
    x, f_x, g_x, p_x, found = _reach_secant(R, r, q, hx, hy, hz, fade, target, sign, e, np.inf, 0.0, here, False,
                                            b, f_b)
    if found and g_x > 0.0:
        return x, p_x
    if not found:
        # Nothing within reach from b back to the edge: the edge, if past the hip already.
        x, p_x = e, swing_point(R, r, q, e, fade)
        f_x, g_x = _reach_fg(p_x, hx, hy, hz, target, sign)
        if f_x > 0.0 and g_x > 0.0:
            return x, p_x
        if f_x <= 0.0 and g_x > 0.0:
            x, f_x, g_x, p_x, found = _reach_secant(R, r, q, hx, hy, hz, fade, target, sign, x, f_x, g_x, p_x,
                                                    True, b, f_b)
            return x, p_x
    # The crossing is behind the hip (or none): from the point of the curve beside the hip, where
    # the foot waits if it is out of reach there.
    x, f_x, g_x, p_x = _reach_beside(R, r, q, hx, hy, hz, fade, target, sign, x, g_x, p_x, b, sign * ahead)
    if f_x > 0.0:
        return x, p_x
    x, f_x, g_x, p_x, found = _reach_secant(R, r, q, hx, hy, hz, fade, target, sign, x, f_x, g_x, p_x, True, b,
                                            f_b)
    return x, p_x


@njit(cache=True, error_model="numpy", _nrt=False)
def _reach_fg(point, hx, hy, hz, target, sign):
    """At a swing point: its distance from the hip less the target, and its forward offset from
    the hip times ``sign`` (> 0: past the hip)."""
    ax, ay, az, _, cf, sf, _, _ = point
    dx, dy, dz = ax - hx, ay - hy, az - hz
    return math.sqrt(dx * dx + dy * dy + dz * dz) - target, sign * (dx * cf + dy * sf)


@njit(cache=True, error_model="numpy", _nrt=False)
def _reach_secant(R, r, q, hx, hy, hz, fade, target, sign, ok, f_ok, g_ok, p_ok, found, b, f_b):
    """gait_ref._reach_secant for one row: from b (f > 0) toward ``ok`` (f <= 0 where ``found``,
    else not evaluated).  Returns ok, f, g, the swing point there, and whether it was found."""
    if found and not f_ok < -REACH_TOL_M:
        return ok, f_ok, g_ok, p_ok, found
    aim = 0.5 * REACH_TOL_M
    bad, x_prev, f_prev = b, b, f_b
    x = b + REACH_PROBE * (ok - b)
    for _ in range(REACH_ITERATIONS):
        here = swing_point(R, r, q, x, fade)
        f_x, g_x = _reach_fg(here, hx, hy, hz, target, sign)
        if f_x <= 0.0:
            ok, f_ok, g_ok, p_ok, found = x, f_x, g_x, here, True
            if f_x >= -REACH_TOL_M:
                break
        else:
            bad = x
        if abs(bad - ok) <= REACH_TOL_B:
            break
        s = x - (f_x + aim) * (x - x_prev) / (f_x - f_prev)
        if not (min(ok, bad) < s < max(ok, bad)):
            s = 0.5 * (ok + bad)
        x_prev, f_prev, x = x, f_x, s
    return ok, f_ok, g_ok, p_ok, found


@njit(cache=True, error_model="numpy", _nrt=False)
def _reach_beside(R, r, q, hx, hy, hz, fade, target, sign, lo, g_lo, p_lo, hi, g_hi):
    """gait_ref._reach_beside for one row: the point beside the hip on [lo (g <= 0), hi (g > 0)],
    from the side behind the hip: x, f, g and the swing point there."""
    w_lo, w_hi, kept = g_lo, g_hi, 0           # the values the false position uses (Illinois)
    for _ in range(REACH_ITERATIONS):
        if abs(hi - lo) <= REACH_TOL_B or g_lo >= -REACH_TOL_M:
            break
        x = _false_position(lo, w_lo, hi, w_hi)
        here = swing_point(R, r, q, x, fade)
        _, g_x = _reach_fg(here, hx, hy, hz, target, sign)
        if g_x > 0.0:
            hi, w_hi = x, g_x
            if kept == 1:
                w_lo *= 0.5
            kept = 1
        else:
            lo, g_lo, w_lo, p_lo = x, g_x, g_x, here
            if kept == -1:
                w_hi *= 0.5
            kept = -1
    f_lo, g_lo = _reach_fg(p_lo, hx, hy, hz, target, sign)
    return lo, f_lo, g_lo, p_lo


@njit(cache=True, error_model="numpy", _nrt=False)
def _false_position(a, fa, c, fc):
    """The root of the line through (a, fa), (c, fc) (signs opposite), or the midpoint where
    rounding puts it outside the open bracket."""
    x = (a * fc - c * fa) / (fc - fa)
    if not (min(a, c) < x < max(a, c)):
        x = 0.5 * (a + c)
    return x
