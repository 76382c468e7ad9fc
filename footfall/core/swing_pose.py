"""The swing pose law: where the swung ankle, sole, knee and hip are at Bezier parameter t.

This is what the collision check of footfall/core/swing.py assumes and what a gait generator
replays (``swing_pose_sz``; ``StepModel.swing_poses``):

* the ankle on the cubic Bezier ``B(t) = (1-t)^3 P0 + 3(1-t)^2 t P1 + 3(1-t) t^2 P2 + t^3 P3``;
* the sole (heel-to-toe) ``ankle_height_m`` vertically below the ankle at the heel/toe
  horizontal offsets, pitched by a foot pitch that goes linearly in t from the lift-off ground
  slope to the landing ground slope (sheared like a planted foot: it spans s - heel .. s + toe);
* the hip on the polyline K0 -> K1 -> K2 of footfall/core/keyframes.py, driven by the ankle's
  arc-length progress (at K1 when the ankle passes the stance ankle);
* the knee by two-link IK (footfall/core/ik.py), knee ahead of the hip-ankle line.
"""

from __future__ import annotations

import numpy as np

from footfall.core.body import Body


def bezier_sz(control_points_sz: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Points of cubic Beziers: control points (n, 4, 2), t (T,) in [0, 1] -> (n, T, 2) metres."""
    basis = _bernstein(np.asarray(t, dtype=np.float64))
    return np.einsum("tk,nkj->ntj", basis, control_points_sz)


def _bernstein(t: np.ndarray) -> np.ndarray:
    u = 1.0 - t
    return np.stack([u**3, 3 * u * u * t, 3 * u * t * t, t**3], axis=-1)   # (T, 4)


def sole_points_sz(ankle_sz: np.ndarray, pitch_rad: np.ndarray, *, body: Body):
    """Heel and toe (..., 2) of a foot whose ankle is at ``ankle_sz`` (..., 2), sole pitched ``pitch_rad``."""
    tan_p = np.tan(pitch_rad)
    sole_z = ankle_sz[..., 1] - body.ankle_height_m
    heel = np.stack([ankle_sz[..., 0] - body.heel_m, sole_z - body.heel_m * tan_p], axis=-1)
    toe = np.stack([ankle_sz[..., 0] + body.toe_m, sole_z + body.toe_m * tan_p], axis=-1)
    return heel, toe


class _Poses:
    """Swing poses at T parameters, coordinates split into (n, T) arrays (fewer copies than (n, T, 2))."""

    __slots__ = ("ankle_s", "ankle_z", "heel_s", "heel_z", "toe_s", "toe_z", "knee_s", "knee_z",
                 "hip_s", "hip_z", "hip_rad", "knee_rad", "reachable")


def _poses(cs: np.ndarray, cz: np.ndarray, basis: np.ndarray, t: np.ndarray, pitch_rad: np.ndarray,
           hip_knots_sz: np.ndarray, k1_s_m: np.ndarray, body: Body) -> _Poses:
    """The swing law at ``t`` (T,), with t[0] = 0 and t[-1] = 1: control points (n, 4) each."""
    p = _Poses()
    # einsum's own loop, not a BLAS product: results must not depend on the batch size
    n = len(cs)
    both = np.einsum("nk,tk->nt", np.concatenate([cs, cz]), basis)
    p.ankle_s, p.ankle_z = both[:n], both[n:]
    tan_p = _tan_pitch(pitch_rad, t)
    sole_z = p.ankle_z - body.ankle_height_m
    p.heel_s = p.ankle_s - body.heel_m
    p.toe_s = p.ankle_s + body.toe_m
    p.heel_z = sole_z - body.heel_m * tan_p
    p.toe_z = sole_z + body.toe_m * tan_p
    p.hip_s, p.hip_z = _hip_path(p.ankle_s, p.ankle_z, hip_knots_sz, k1_s_m)
    # two-link IK (footfall/core/ik.py, inlined on split coordinates)
    l1, l2 = body.thigh_m, body.shank_m
    ds = p.ankle_s - p.hip_s
    dz = p.hip_z - p.ankle_z
    d_raw = np.sqrt(ds * ds + dz * dz)
    d_min, d_max = abs(l1 - l2), l1 + l2
    p.reachable = (d_raw <= d_max + 1e-9) & (d_raw >= d_min - 1e-9)
    d = _clip(d_raw, d_min + 1e-12, d_max)
    p.knee_rad = np.pi - np.arccos(_clip((l1 * l1 + l2 * l2 - d * d) / (2.0 * l1 * l2), -1.0, 1.0))
    p.hip_rad = np.arctan2(ds, dz) + np.arccos(_clip((l1 * l1 + d * d - l2 * l2) / (2.0 * l1 * d), -1.0, 1.0))
    p.knee_s = p.hip_s + l1 * np.sin(p.hip_rad)
    p.knee_z = p.hip_z - l1 * np.cos(p.hip_rad)
    return p


def _tan_pitch(pitch_rad: np.ndarray, t: np.ndarray) -> np.ndarray:
    """tan of the foot pitch, linear in t from lift-off to landing: (n, T).

    Rows with equal end pitches (level ground, one slope) take one tan per row: p0 + t * 0 is
    p0 exactly, so the result is bit-identical to the full (n, T) evaluation.
    """
    p0, p1 = pitch_rad[:, 0], pitch_rad[:, 1]
    same = p0 == p1
    if same.all():
        out = np.empty((len(p0), len(t)))
        out[:] = np.tan(p0)[:, None]
        return out
    out = np.tan(p0[:, None] + t[None, :] * (p1 - p0)[:, None])
    return out


def _hip_path(ankle_s: np.ndarray, ankle_z: np.ndarray, hip_knots_sz: np.ndarray, k1_s_m: np.ndarray):
    """Hip (s, z), each (n, T), on the polyline K0 -> K1 -> K2 driven by the ankle's arc-length progress.

    The hip reaches K1 when the ankle has travelled the part of its path that lies behind the
    stance ankle ``k1_s_m`` (K1 = the swing foot passing the stance foot).  Arc length, not s,
    drives it so that an ankle lifting straight up out of a tread lifts the pelvis too.
    """
    s_a, s_b = ankle_s[:, :-1], ankle_s[:, 1:]
    seg = np.hypot(s_b - s_a, ankle_z[:, 1:] - ankle_z[:, :-1])
    arc = np.zeros_like(ankle_s)
    np.cumsum(seg, axis=1, out=arc[:, 1:])
    total = np.maximum(arc[:, -1:], 1e-12)
    progress = arc / total
    lo, hi = np.minimum(s_a, s_b), np.maximum(s_a, s_b)
    # the share of each path segment behind the stance ankle (a vertical one: all or nothing)
    behind = _clip((k1_s_m[:, None] - lo) / np.maximum(hi - lo, 1e-12), 0.0, 1.0)
    p1 = (seg * behind).sum(axis=1, keepdims=True) / total
    w1 = _clip(progress / np.maximum(p1, 1e-9), 0.0, 1.0)
    w2 = _clip((progress - p1) / np.maximum(1.0 - p1, 1e-9), 0.0, 1.0)
    # per coordinate: the same arithmetic as on (n, T, 2) points, without the 3-D temporaries
    k = hip_knots_sz
    d01_s, d01_z = (k[:, 1, 0] - k[:, 0, 0])[:, None], (k[:, 1, 1] - k[:, 0, 1])[:, None]
    d12_s, d12_z = (k[:, 2, 0] - k[:, 1, 0])[:, None], (k[:, 2, 1] - k[:, 1, 1])[:, None]
    hip_s = k[:, 0, 0][:, None] + w1 * d01_s + w2 * d12_s
    hip_z = k[:, 0, 1][:, None] + w1 * d01_z + w2 * d12_z
    return hip_s, hip_z


def swing_pose_sz(control_points_sz: np.ndarray, hip_knots_sz: np.ndarray, pitch_rad: np.ndarray,
                  k1_s_m: np.ndarray, t: np.ndarray, *, body: Body):
    """Poses along the swing at parameters ``t`` (T,) in [0, 1]: the law the collision check uses.

    ``hip_knots_sz``: (n, 3, 2) pelvis at K0, K1, K2; ``k1_s_m``: (n,) the stance ankle's s;
    ``pitch_rad``: (n, 2) foot pitch at lift-off and landing.  Returns ``(ankle, heel, toe,
    knee, hip)`` each (n, T, 2) and ``(hip_rad, knee_rad, reachable)`` each (n, T).  The sole
    points are ``ankle_height_m`` vertically below the ankle at the heel/toe horizontal
    offsets, sheared by the pitch (as for a planted foot: the sole spans s - heel .. s + toe).
    The hip follows ``_hip_path`` along the ankle path through the end points and ``t``.
    """
    t = np.asarray(t, dtype=np.float64)
    cp = np.asarray(control_points_sz, dtype=np.float64)
    # the hip law needs the whole path: evaluate at t plus the two ends, then drop them
    t_all = np.concatenate([[0.0], t, [1.0]])
    p = _poses(cp[..., 0], cp[..., 1], _bernstein(t_all), t_all, np.asarray(pitch_rad, dtype=np.float64),
               np.asarray(hip_knots_sz, dtype=np.float64), np.asarray(k1_s_m, dtype=np.float64), body)
    inner = slice(1, -1)

    def pair(a, b):
        return np.stack([a[:, inner], b[:, inner]], axis=-1)

    points = (pair(p.ankle_s, p.ankle_z), pair(p.heel_s, p.heel_z), pair(p.toe_s, p.toe_z),
              pair(p.knee_s, p.knee_z), pair(p.hip_s, p.hip_z))
    return points, (p.hip_rad[:, inner], p.knee_rad[:, inner], p.reachable[:, inner])


def _clip(x, lo, hi):
    """``np.clip`` without its Python-level dispatch (a measurable share of a small batch)."""
    return np.minimum(np.maximum(x, lo), hi)
