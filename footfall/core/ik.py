"""Two-link planar inverse and forward kinematics of a leg in the sagittal plane.

Coordinates ``(s, z)``: s forward along the path, z up (metres).  Angles (rad):
hip = thigh angle from the downward vertical, + forward (flexion); knee flexion >= 0, the knee
ahead of the hip-ankle line; shank angle = hip - knee.  Standard result, reconstruction.md §4.
Everything is vectorised over leading dimensions.
"""

from __future__ import annotations

import numpy as np


def leg_ik(hip_sz: object, ankle_sz: object, *, thigh_m: float, shank_m: float):
    """Hip and knee angles that put the ankle at ``ankle_sz`` from a hip at ``hip_sz``.

    Returns ``(hip_rad, knee_rad, reachable)`` with the shape of the inputs' leading
    dimensions.  Unreachable targets (farther than thigh + shank, or nearer than their
    difference) are clamped to the reach limit and flagged ``reachable = False``.
    """
    hip = np.asarray(hip_sz, dtype=np.float64)
    ankle = np.asarray(ankle_sz, dtype=np.float64)
    ds = ankle[..., 0] - hip[..., 0]
    dz = hip[..., 1] - ankle[..., 1]
    d_raw = np.hypot(ds, dz)
    d_max = thigh_m + shank_m
    d_min = abs(thigh_m - shank_m)
    reachable = (d_raw <= d_max + 1e-9) & (d_raw >= d_min - 1e-9)
    # (np.minimum(np.maximum(...)) is np.clip, to the bit, without its per-call overhead: the
    # phase tables call this on small arrays a few hundred times a batch)
    d = np.minimum(np.maximum(d_raw, d_min + 1e-12), d_max)
    cos_gamma = (thigh_m**2 + shank_m**2 - d**2) / (2.0 * thigh_m * shank_m)
    knee = np.pi - np.arccos(np.minimum(np.maximum(cos_gamma, -1.0), 1.0))
    phi = np.arctan2(ds, dz)
    cos_beta = (thigh_m**2 + d**2 - shank_m**2) / (2.0 * thigh_m * d)
    hip_angle = phi + np.arccos(np.minimum(np.maximum(cos_beta, -1.0), 1.0))
    return hip_angle, knee, reachable


def leg_fk(hip_sz: object, hip_rad: object, knee_rad: object, *, thigh_m: float, shank_m: float):
    """Knee and ankle positions, each (..., 2), from the hip position and the two angles."""
    hip = np.asarray(hip_sz, dtype=np.float64)
    th = np.asarray(hip_rad, dtype=np.float64)
    shank_angle = th - np.asarray(knee_rad, dtype=np.float64)
    knee = hip + thigh_m * np.stack([np.sin(th), -np.cos(th)], axis=-1)
    ankle = knee + shank_m * np.stack([np.sin(shank_angle), -np.cos(shank_angle)], axis=-1)
    return knee, ankle


def ankle_angle(foot_pitch_rad: object, hip_rad: object, knee_rad: object) -> np.ndarray:
    """Ankle angle (+ dorsiflexion) for a foot pitched ``foot_pitch_rad`` (+ toe up)."""
    return np.asarray(foot_pitch_rad) - (np.asarray(hip_rad) - np.asarray(knee_rad))
