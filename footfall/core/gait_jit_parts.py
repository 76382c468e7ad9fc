"""Per-sample pieces of the gait evaluation, compiled with numba (one frame or sample at a time).

Each function here is the scalar form of a vectorised function of the numpy reference
(footfall/core/gait_ref.py), written with the same operations in the same order, so that the
compiled path agrees with it to rounding (tests/core/test_gait_eval_jit.py compares them):
two-link IK (footfall/core/ik.py), the swing ankle on its Bezier (paper §5.1, §5.2), a planted
or rolling foot, and the swing foot's pitch.  The ground and path look-ups are in
gait_jit_ground.py (re-exported here), the swing's reach limit in gait_jit_reach.py.

The phase table travels as one float array ``R`` (m, N_ROW) per call, a row per phase with the
pelvis fields (P_*) and per leg (at offset ``leg_base(leg)``) the planted-foot fields (F_*) and
the swing fields (at + F_SWING, Q_*), gathered by ``pack_row`` from the PhaseTable columns; the
profile as ``prof`` (n, 2) [s, z], the path as ``pth`` (n, 5) [cum s, cos, sin of the leg's
heading, waypoint x, y]; constants in ``kc`` (K_*).  Few arrays per call keep numba's
reference counting (an atomic operation per array argument and view) out of the hot loops.

numba caches each function with the machine code of what it calls, keyed on its own file only;
footfall/numba_cache.py therefore names the cache by a hash of every kernel module.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from footfall.core.gait_jit_ground import (height_at, height_max_at, path_xy, search_right,  # noqa: F401
                                           sole_lift, sole_lift_at, sole_lift_inside)
from footfall.core.gait_keys import EASE_OUT, EASE_SMOOTH, FIXED, SWING

# kc: indices of the constants (lengths m, angles rad), filled by gait_eval.constants
(K_THIGH, K_SHANK, K_LEN2, K_2AB, K_HALF_HIP, K_ANKLE_H, K_HEEL, K_TOE, K_ANK_MIN, K_ANK_MAX, K_REACH_T1,
 K_REACH_T3, K_REACH_LAND, K_SOFT, K_FADE, K_TOE_DOWN, K_DEFICIT_REACH, K_CLEARANCE, K_LIFT_JUMP, K_FPS,
 K_NEAR_T1, K_NEAR_T3, K_LOG2, K_W10, K_HALF_W10, K_MARGIN1, K_THIGH2, K_SHANK2, K_2A, K_2B, K_BALL,
 K_TOE_SEG, K_TOE_STRAIGHT, K_KNEE_LIFT_END, K_PELVIC_TILT) = range(35)
N_CONSTANTS = 35

__all__ = ["N_CONSTANTS", "N_ROW", "FIXED", "SWING"]

# The reach limit's root finder (gait_ref.REACH_*, the same values): at most this many points per
# search; done within this distance under the target, or at this bracket width in b; the first
# point after b this share of the way back to the within-reach end.
REACH_ITERATIONS = 40
REACH_TOL_M = 1e-11
REACH_TOL_B = 1e-13
REACH_PROBE = 0.1


@njit(cache=True, error_model="numpy", _nrt=False)
def smooth(x):
    x = min(max(x, 0.0), 1.0)
    return x * x * (3.0 - 2.0 * x)


@njit(cache=True, error_model="numpy", _nrt=False)
def ease(u, kind):
    if kind == EASE_SMOOTH:
        return u * u * (3.0 - 2.0 * u)
    if kind == EASE_OUT:
        return u + u * u - u * u * u
    return u


@njit(cache=True, error_model="numpy", _nrt=False)
def logaddexp0(x):
    """np.logaddexp(0.0, x), by numpy's formula."""
    if x == 0.0:
        return 0.0 + 0.6931471805599453
    tmp = 0.0 - x
    if tmp > 0.0:
        return 0.0 + math.log1p(math.exp(-tmp))
    if tmp <= 0.0:
        return x + math.log1p(math.exp(tmp))
    return tmp


# R: pelvis fields of a row, then per leg the planted-foot fields and the swing fields
# (P_YAW_SAME: the yaw is constant over the row, then P_CY, P_SY, P_CH, P_SH are the cos, sin of it
# and of half of it; F_FLAT: the planted foot does not roll, then F_AX..F_SP are its ankle, pitch
# and the pitch's cos, sin: what a frame would compute, once per row; F_PIV_S, F_PIV_Z: the point a
# planted foot rolls about, F_PIV_X its place on the sole (from the ankle): the ball, the toes
# staying on the ground at F_TOE_PITCH (F_TOES_DOWN 1: push-off), or the heel, the toes turning
# with the foot (0: the heel rocker after heel strike); Q_BEND0: a swing's toe angle at lift-off,
# straightened as the foot unrolls.)
(P_T0, P_DUR, P_EASE, P_PHASE, P_PIV_S, P_PIV_Z, P_R0, P_R1, P_TH0, P_TH1, P_YAW0, P_YAW1, P_LOW0, P_LOW1,
 P_LOW2, P_YAW_SAME, P_CY, P_SY, P_CH, P_SH) = range(20)
N_PELVIS = 20
(F_MODE, F_PLACE_S, F_PLACE_X, F_PLACE_Y, F_YAW, F_COS, F_SIN, F_TOE_S, F_TOE_Z, F_PITCH0, F_PITCH1, F_ROLL_U0,
 F_ROLL_EXP, F_FLAT, F_AX, F_AY, F_AZ, F_P, F_CP, F_SP, F_TOE_PITCH, F_PIV_S, F_PIV_Z, F_PIV_X, F_TOES_DOWN) = range(25)
F_SWING = 25
# swing fields (after F_SWING): the control points (s, z) x 4 at 0..7, then
Q_UNROLL, Q_LAND_B, Q_LAND_DEN, Q_OFF0, Q_OFF1, Q_LIFT, Q_PL0, Q_PL1, Q_LIFT_S, Q_SPAN, Q_SPAN_OK, Q_Y0, Q_Y1, \
    Q_LIFT_X, Q_LIFT_Y, Q_DX, Q_DY, Q_B0, Q_B1, Q_REACH_START, Q_REACH_SHIFT, Q_STRAIGHT, Q_COS0, Q_SIN0 = (
        8, 9, 10, 11, 13, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29, 30, 31, 32, 33)
Q_BEND0, Q_KLIFT, Q_KB, Q_KSPAN = 34, 35, 36, 37
N_LEG = F_SWING + 38
N_ROW = N_PELVIS + 2 * N_LEG


@njit(cache=True, error_model="numpy", _nrt=False)
def leg_base(leg):
    return N_PELVIS + leg * N_LEG


@njit(cache=True, error_model="numpy", _nrt=False)
def pack_row(pv, fx, sw, R, i, r, kc):
    """Gather row ``r`` of the PhaseTable columns (tuples pv, fx, sw: see gait_eval) into R[i],
    with the derived values computed as gait_ref computes them (_SwingRows)."""
    t0, dur, ease_, phase, _, pivot, rr, th, yaw, lower = pv
    mode, place_s, place_xy, foot_yaw, toe_sz, pitch0, pitch1, roll_u0, roll_exp, toe_pitch, heel_pivot = fx
    ctrl, unroll_b, land_b, off0, off1, swing_lift, pitch_ll, lift_s, land_s, yaw_ll, lift_xy, land_xy, b01, \
        reach_start, reach_shift, knee_lift = sw
    R[i, P_T0], R[i, P_DUR], R[i, P_EASE], R[i, P_PHASE] = t0[r], dur[r], ease_[r], phase[r]
    R[i, P_PIV_S], R[i, P_PIV_Z], R[i, P_R0], R[i, P_R1] = pivot[r, 0], pivot[r, 1], rr[r, 0], rr[r, 1]
    R[i, P_TH0], R[i, P_TH1], R[i, P_YAW0], R[i, P_YAW1] = th[r, 0], th[r, 1], yaw[r, 0], yaw[r, 1]
    R[i, P_LOW0], R[i, P_LOW1], R[i, P_LOW2] = lower[r, 0], lower[r, 1], lower[r, 2]
    # yaw0 + ue * 0.0 is yaw0 + 0.0 for every ue in [0, 1] (and -0.0 becomes 0.0 as there).
    same = yaw[r, 1] == yaw[r, 0]
    y = yaw[r, 0] + 0.0
    R[i, P_YAW_SAME] = 1.0 if same else 0.0
    R[i, P_CY], R[i, P_SY] = math.cos(y), math.sin(y)
    R[i, P_CH], R[i, P_SH] = math.cos(0.5 * y), math.sin(0.5 * y)
    for leg in range(2):
        o = leg_base(leg)
        fy = foot_yaw[r, leg]
        R[i, o + F_MODE], R[i, o + F_PLACE_S] = mode[r, leg], place_s[r, leg]
        R[i, o + F_PLACE_X], R[i, o + F_PLACE_Y] = place_xy[r, leg, 0], place_xy[r, leg, 1]
        R[i, o + F_YAW], R[i, o + F_COS], R[i, o + F_SIN] = fy, math.cos(fy), math.sin(fy)
        R[i, o + F_TOE_S], R[i, o + F_TOE_Z] = toe_sz[r, leg, 0], toe_sz[r, leg, 1]
        tp = toe_pitch[r, leg]
        R[i, o + F_TOE_PITCH] = tp
        if heel_pivot[r, leg] != 0.0:
            x_p, toes_down = -kc[K_HEEL], 0.0
        else:
            x_p, toes_down = kc[K_BALL], 1.0
        arm = kc[K_TOE] - x_p                    # toe tip to the pivot, along the placed sole
        R[i, o + F_PIV_S] = toe_sz[r, leg, 0] - arm * math.cos(tp)
        R[i, o + F_PIV_Z] = toe_sz[r, leg, 1] - arm * math.sin(tp)
        R[i, o + F_PIV_X], R[i, o + F_TOES_DOWN] = x_p, toes_down
        R[i, o + F_PITCH0], R[i, o + F_PITCH1] = pitch0[r, leg], pitch1[r, leg]
        R[i, o + F_ROLL_U0], R[i, o + F_ROLL_EXP] = roll_u0[r, leg], roll_exp[r, leg]
        # A foot that does not roll: p0 + progress * 0.0 = p0 + 0.0 for every finite progress >= 0.
        R[i, o + F_FLAT] = 1.0 if (pitch1[r, leg] == pitch0[r, leg] and roll_exp[r, leg] >= 0.0) else 0.0
        if R[i, o + F_FLAT] != 0.0 and mode[r, leg] == FIXED:
            ax, ay, az, p, c, s = _fixed_pose(R, i, o, pitch0[r, leg] + 0.0, kc)
            R[i, o + F_AX], R[i, o + F_AY], R[i, o + F_AZ] = ax, ay, az
            R[i, o + F_P], R[i, o + F_CP], R[i, o + F_SP] = p, c, s
        q = o + F_SWING
        for c in range(4):
            R[i, q + 2 * c], R[i, q + 2 * c + 1] = ctrl[r, leg, c, 0], ctrl[r, leg, c, 1]
        R[i, q + Q_UNROLL], R[i, q + Q_LAND_B] = unroll_b[r, leg], land_b[r, leg]
        R[i, q + Q_LAND_DEN] = max(1.0 - land_b[r, leg], 1e-9)
        R[i, q + Q_OFF0], R[i, q + Q_OFF0 + 1] = off0[r, leg, 0], off0[r, leg, 1]
        R[i, q + Q_OFF1], R[i, q + Q_OFF1 + 1] = off1[r, leg, 0], off1[r, leg, 1]
        R[i, q + Q_LIFT], R[i, q + Q_PL0], R[i, q + Q_PL1] = swing_lift[r, leg], pitch_ll[r, leg, 0], pitch_ll[r, leg, 1]
        R[i, q + Q_BEND0] = tp - pitch_ll[r, leg, 0]
        R[i, q + Q_KLIFT], R[i, q + Q_KB] = knee_lift[r, leg, 0], knee_lift[r, leg, 1]
        R[i, q + Q_KSPAN] = kc[K_KNEE_LIFT_END] * (1.0 - knee_lift[r, leg, 1])
        R[i, q + Q_LIFT_S] = lift_s[r, leg]
        span = land_s[r, leg] - lift_s[r, leg]
        R[i, q + Q_SPAN], R[i, q + Q_SPAN_OK] = span, 1.0 if abs(span) > 1e-9 else 0.0
        y0, y1 = yaw_ll[r, leg, 0], yaw_ll[r, leg, 1]
        R[i, q + Q_Y0], R[i, q + Q_Y1] = y0, y1
        R[i, q + Q_LIFT_X], R[i, q + Q_LIFT_Y] = lift_xy[r, leg, 0], lift_xy[r, leg, 1]
        R[i, q + Q_DX] = land_xy[r, leg, 0] - lift_xy[r, leg, 0]
        R[i, q + Q_DY] = land_xy[r, leg, 1] - lift_xy[r, leg, 1]
        R[i, q + Q_B0], R[i, q + Q_B1] = b01[r, leg, 0], b01[r, leg, 1]
        R[i, q + Q_REACH_START], R[i, q + Q_REACH_SHIFT] = reach_start[r, leg], reach_shift[r, leg]
        # A foot whose heading does not change: fy = y0 + smooth(lam) * 0 = y0 exactly.
        R[i, q + Q_STRAIGHT] = 1.0 if y1 == y0 else 0.0
        R[i, q + Q_COS0], R[i, q + Q_SIN0] = math.cos(y0), math.sin(y0)


@njit(cache=True, error_model="numpy", _nrt=False)
def leg_ik0(d_u, d_n, kc):
    """ik.leg_ik from a hip at (0, 0) to an ankle at (d_u, -d_n): (hip_rad, knee_rad)."""
    l1, l2 = kc[K_THIGH], kc[K_SHANK]
    ds = d_u - 0.0
    dz = 0.0 - (-d_n)
    d_raw = math.hypot(ds, dz)
    d = min(max(d_raw, abs(l1 - l2) + 1e-12), l1 + l2)
    cos_gamma = (kc[K_LEN2] - d * d) / kc[K_2AB]
    knee = np.pi - math.acos(min(max(cos_gamma, -1.0), 1.0))
    cos_beta = (kc[K_THIGH2] + d * d - kc[K_SHANK2]) / (kc[K_2A] * d)
    hip = math.atan2(ds, dz) + math.acos(min(max(cos_beta, -1.0), 1.0))
    return hip, knee


@njit(cache=True, error_model="numpy", _nrt=False)
def leg_ik_trig(d_u, d_n, kc):
    """``leg_ik0`` and the sine and cosine of the hip angle, by the angle-sum identity from the
    triangle's sides (two libm calls fewer than sin(hip), cos(hip); equal to rounding):
    (hip_rad, knee_rad, sin hip, cos hip).  sqrt for hypot: the lengths are far from overflow."""
    l1, l2 = kc[K_THIGH], kc[K_SHANK]
    d_raw = math.sqrt(d_u * d_u + d_n * d_n)
    d = min(max(d_raw, abs(l1 - l2) + 1e-12), l1 + l2)
    cos_gamma = (kc[K_LEN2] - d * d) / kc[K_2AB]
    knee = np.pi - math.acos(min(max(cos_gamma, -1.0), 1.0))
    cb = min(max((kc[K_THIGH2] + d * d - kc[K_SHANK2]) / (kc[K_2A] * d), -1.0), 1.0)
    hip = math.atan2(d_u, d_n) + math.acos(cb)
    if d_raw > 0.0:
        sp, cp = d_u / d_raw, d_n / d_raw           # sin, cos of atan2(d_u, d_n)
    else:
        sp, cp = 0.0, 1.0
    sb = math.sqrt(max(1.0 - cb * cb, 0.0))         # sin(acos(cb))
    return hip, knee, sp * cb + cp * sb, cp * cb - sp * sb


@njit(cache=True, error_model="numpy", _nrt=False)
def shank_angle(d_u, d_n, kc):
    """hip_rad - knee_rad of ``leg_ik0``: the shank's angle, atan2(d_u, d_n) less the triangle's
    angle at the ankle (hip = phi + beta, knee = beta + gamma at the ankle); equal to rounding."""
    l1, l2 = kc[K_THIGH], kc[K_SHANK]
    d = min(max(math.sqrt(d_u * d_u + d_n * d_n), abs(l1 - l2) + 1e-12), l1 + l2)
    cos_ankle = (kc[K_SHANK2] + d * d - kc[K_THIGH2]) / (kc[K_2B] * d)
    return math.atan2(d_u, d_n) - math.acos(min(max(cos_ankle, -1.0), 1.0))


@njit(cache=True, error_model="numpy", _nrt=False)
def swing_point(R, r, q, b, fade):
    """gait_ref._swing_pose_rows at one Bezier parameter ``b`` of the swing at R[r, q:]:
    world ankle x, y, z, foot yaw and its cos, sin, sagittal ankle s, z."""
    v = 1.0 - b
    # v**3 by multiplication: numpy's power and libm's pow differ from it (and from each other)
    # in the last bit now and then; pow cost a quarter of the bisection.
    w0, w1, w2, w3 = v * v * v, 3 * v * v * b, 3 * v * b * b, b * b * b
    bez_s = w0 * R[r, q] + w1 * R[r, q + 2] + w2 * R[r, q + 4] + w3 * R[r, q + 6]
    bez_z = w0 * R[r, q + 1] + w1 * R[r, q + 3] + w2 * R[r, q + 5] + w3 * R[r, q + 7]
    g1 = smooth((b - R[r, q + Q_LAND_B]) / R[r, q + Q_LAND_DEN])
    keep = 1.0 - smooth(b / fade)
    a_s = bez_s + R[r, q + Q_OFF0] * keep + R[r, q + Q_OFF1] * g1
    a_z = bez_z + R[r, q + Q_OFF0 + 1] * keep + R[r, q + Q_OFF1 + 1] * g1
    lift, klift = R[r, q + Q_LIFT], R[r, q + Q_KLIFT]
    # (gait_ref_swing adds lift * sin(pi b) + klift * bump; 0 * x = 0, so a term that is 0 is
    # skipped here, the sine most of all: level swings have a knee lift but no clearance lift)
    if lift != 0.0 and klift != 0.0:
        kb = R[r, q + Q_KB]
        a_z += lift * math.sin(np.pi * b) + klift * (smooth(b / kb) * (1.0 - smooth((b - kb) / R[r, q + Q_KSPAN])))
    elif lift != 0.0:
        a_z += lift * math.sin(np.pi * b)
    elif klift != 0.0:
        kb = R[r, q + Q_KB]
        a_z += klift * (smooth(b / kb) * (1.0 - smooth((b - kb) / R[r, q + Q_KSPAN])))
    l_s, span = R[r, q + Q_LIFT_S], R[r, q + Q_SPAN]
    lam = min(max((bez_s - l_s) / span, 0.0), 1.0) if R[r, q + Q_SPAN_OK] != 0.0 else b
    y0 = R[r, q + Q_Y0]
    if R[r, q + Q_STRAIGHT] != 0.0:
        fy, cf, sf = y0, R[r, q + Q_COS0], R[r, q + Q_SIN0]
    else:
        fy = y0 + smooth(lam) * (R[r, q + Q_Y1] - y0)
        cf, sf = math.cos(fy), math.sin(fy)
    shift = a_s - (l_s + lam * span)
    ax = R[r, q + Q_LIFT_X] + lam * R[r, q + Q_DX] + shift * cf
    ay = R[r, q + Q_LIFT_Y] + lam * R[r, q + Q_DY] + shift * sf
    return ax, ay, a_z, fy, cf, sf, a_s, a_z


@njit(cache=True, error_model="numpy", _nrt=False)
def provisional_pitch(R, r, q, b):
    pl0, pl1 = R[r, q + Q_PL0], R[r, q + Q_PL1]
    return pl1 + (pl0 - pl1) * (1.0 - smooth(b / R[r, q + Q_UNROLL]))


@njit(cache=True, error_model="numpy", _nrt=False)
def _fixed_pose(R, r, o, p, kc):
    """A planted foot's ankle x, y, z at pitch ``p`` (rolling about its pivot: the ball, or the
    heel), and p, cos p, sin p."""
    c, s = math.cos(p), math.sin(p)
    x, h = R[r, o + F_PIV_X], -kc[K_ANKLE_H]
    dx, dz = x * c - h * s, x * s + h * c
    k = (R[r, o + F_PIV_S] - dx) - R[r, o + F_PLACE_S]
    cf, sf = R[r, o + F_COS], R[r, o + F_SIN]
    return R[r, o + F_PLACE_X] + k * cf, R[r, o + F_PLACE_Y] + k * sf, R[r, o + F_PIV_Z] - dz, p, c, s


@njit(cache=True, error_model="numpy", _nrt=False)
def fixed_foot(R, r, o, u, kc):
    """A planted foot (flat, or rolling about its ball or its heel) of the leg at R[r, o:]:
    ankle x, y, z, yaw, its cos, sin, pitch, the pitch's cos, sin."""
    if R[r, o + F_FLAT] != 0.0:             # packed once per row (pack_row)
        return (R[r, o + F_AX], R[r, o + F_AY], R[r, o + F_AZ], R[r, o + F_YAW], R[r, o + F_COS], R[r, o + F_SIN],
                R[r, o + F_P], R[r, o + F_CP], R[r, o + F_SP])
    u0 = R[r, o + F_ROLL_U0]
    local = min(max((u - u0) / max(1.0 - u0, 1e-9), 0.0), 1.0)
    e = R[r, o + F_ROLL_EXP]
    # pow(x, 1) is x exactly; pow(x, 2) is x * x to the last bit or two (glibc's pow is within
    # 0.52 ulp), and e = 2 is a common roll exponent: half the pow calls of a walk.
    progress = local if e == 1.0 else (local * local if e == 2.0 else local ** e)
    p0 = R[r, o + F_PITCH0]
    ax, ay, az, p, c, s = _fixed_pose(R, r, o, p0 + progress * (R[r, o + F_PITCH1] - p0), kc)
    return ax, ay, az, R[r, o + F_YAW], R[r, o + F_COS], R[r, o + F_SIN], p, c, s


@njit(cache=True, error_model="numpy", _nrt=False)
def swing_pitch(R, r, q, b, shank, kc):
    """gait_ref._swing_pitch for one sample of the swing at R[r, q:]."""
    g0 = smooth(b / R[r, q + Q_UNROLL])
    g1 = smooth((b - R[r, q + Q_LAND_B]) / R[r, q + Q_LAND_DEN])
    pl0, pl1 = R[r, q + Q_PL0], R[r, q + Q_PL1]
    excess = pl1 - kc[K_TOE_DOWN] - shank
    neutral = shank + kc[K_HALF_W10] * logaddexp0(excess / kc[K_W10])
    want = (1.0 - g0) * pl0 + g0 * neutral
    p = (1.0 - g1) * want + g1 * pl1
    return min(max(p, shank + kc[K_ANK_MIN] + kc[K_MARGIN1]), shank + kc[K_ANK_MAX] - kc[K_MARGIN1])


@njit(cache=True, error_model="numpy", _nrt=False)
def swing_bend(R, r, q, b, kc):
    """The swing toe's angle (gait_ref_lift._swing_bend): its lift-off bend, straightened by
    Bezier t ``toe_straight_b``."""
    return R[r, q + Q_BEND0] * (1.0 - smooth(b / kc[K_TOE_STRAIGHT]))


@njit(cache=True, error_model="numpy", _nrt=False)
def toe_trig(p, c, s, bend):
    """cos, sin of the toes' pitch ``p + bend`` (those of the foot, ``c``, ``s``, when straight)."""
    if bend == 0.0:
        return c, s
    return math.cos(p + bend), math.sin(p + bend)


@njit(cache=True, error_model="numpy", _nrt=False)
def sole_offsets(c, s, ct, st, kc):
    """Heel and toe tip relative to the ankle (x, z) at a pitch of cosine ``c``, sine ``s``, the
    toes at cosine ``ct``, sine ``st`` (about the ball; skeleton.foot_sole_points)."""
    heel, ball, h, seg = -kc[K_HEEL], kc[K_BALL], -kc[K_ANKLE_H], kc[K_TOE_SEG]
    return heel * c - h * s, heel * s + h * c, (ball * c - h * s) + seg * ct, (ball * s + h * c) + seg * st
