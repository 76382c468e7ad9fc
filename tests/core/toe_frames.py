"""Hand-built frames with bent toes (the motion checker and exporter tests), independent of the gait.

Not a test module of its own.  Each frame places the feet (the ball of the foot, the rear foot's
pitch and the toe joint's angle), solves each leg in its sagittal plane (two links, knee forward)
and takes the 11 points from footfall.core.skeleton.forward_kinematics.
"""

from __future__ import annotations

import numpy as np

from footfall.core.body import Body
from footfall.core.gait import Frames
from footfall.core.skeleton import forward_kinematics

BODY = Body()
FPS = 60.0
HALF_M = 0.5 * BODY.hip_width_m
BALL_X_M = 0.15          # the left foot's ball in push-off
RIGHT_X_M = 0.3          # the right ankle, flat on the ground ahead
PELVIS_Z_M = 0.905


def ankle_from_ball(ball_m: np.ndarray, pitch_rad: np.ndarray, *, body: Body = BODY) -> np.ndarray:
    """The ankle (n, 3) of a foot heading +x whose ball is at ``ball_m`` (n, 3), rear foot pitched."""
    cp, sp = np.cos(pitch_rad), np.sin(pitch_rad)
    b, h = body.ball_m, body.ankle_height_m
    return ball_m - np.stack([b * cp + h * sp, np.zeros_like(cp), b * sp - h * cp], axis=1)


def _leg_angles(hip: np.ndarray, ankle: np.ndarray, pitch: np.ndarray, body: Body) -> np.ndarray:
    """(n, 3) hip, knee, ankle angles of a leg in the x-z plane."""
    d = ankle - hip
    dist = np.hypot(d[:, 0], d[:, 2])
    l1, l2 = body.thigh_m, body.shank_m
    assert (dist < l1 + l2).all(), "a foot is out of reach"
    knee = np.arccos(np.clip((dist**2 - l1**2 - l2**2) / (2 * l1 * l2), -1.0, 1.0))
    hip_rad = np.arctan2(d[:, 0], -d[:, 2]) + np.arctan2(l2 * np.sin(knee), l1 + l2 * np.cos(knee))
    return np.stack([hip_rad, knee, pitch - (hip_rad - knee)], axis=1)


def build_frames(pelvis_m: np.ndarray, feet: dict, *, support: np.ndarray | None = None,
                 body: Body = BODY) -> Frames:
    """Frames of a walker heading +x: ``pelvis_m`` (n, 3); ``feet`` = {"left"/"right": (ankle (n, 3),
    rear foot pitch (n,), toe angle (n,))}; support codes (n,) (default both feet planted)."""
    n = len(pelvis_m)
    angles = np.zeros((n, 7))
    toes = np.zeros((n, 2))
    for leg, (name, sign) in enumerate((("left", 1.0), ("right", -1.0))):
        ankle, pitch, toe = feet[name]
        hip = pelvis_m + np.array([0.0, sign * HALF_M, 0.0])
        angles[:, 1 + 3 * leg: 4 + 3 * leg] = _leg_angles(hip, ankle, np.asarray(pitch, float), body)
        toes[:, leg] = toe
    pose = np.column_stack([pelvis_m, np.ones(n), np.zeros((n, 3))])
    zeros2 = np.zeros((n, 2))
    pos = forward_kinematics(pose, angles, zeros2, zeros2, body=body, toe_angles_rad=toes)
    return Frames(np.arange(n) / FPS, pos, angles, pose, zeros2.copy(), zeros2.copy(),
                  np.zeros(n, np.int8) if support is None else np.asarray(support, np.int8),
                  np.zeros(n, np.int64), np.full(n, 2, np.int8), toes)


def push_off(n: int = 30, *, heel_rise_deg: float = 35.0, body: Body = BODY) -> Frames:
    """Double support on level ground (z = 0): the right foot flat, the left rolling about its
    ball (fixed at x = BALL_X_M) with its toes flat on the ground, the heel rising to ``heel_rise_deg``."""
    theta = np.radians(np.linspace(0.0, heel_rise_deg, n))
    ball = np.tile([BALL_X_M, HALF_M, 0.0], (n, 1))
    right = np.tile([RIGHT_X_M, -HALF_M, body.ankle_height_m], (n, 1))
    pelvis = np.column_stack([np.linspace(0.15, 0.25, n), np.zeros(n), np.full(n, PELVIS_Z_M)])
    return build_frames(pelvis, {"left": (ankle_from_ball(ball, -theta, body=body), -theta, theta),
                                 "right": (right, np.zeros(n), np.zeros(n))}, body=body)


def random_pose(n: int, seed: int, *, body: Body = BODY) -> Frames:
    """Frames of random joint angles (bent toes, turned and rolled legs, any heading): for
    exporters, whose output must reproduce forward kinematics whatever the pose."""
    rng = np.random.default_rng(seed)
    angles = rng.uniform(-0.5, 0.5, (n, 7))
    angles[:, [2, 5]] = rng.uniform(0.0, 1.2, (n, 2))          # knees bend one way
    angles[:, 0] = rng.uniform(-0.3, 0.3, n)                   # the pelvis tilted either way
    yaw = rng.uniform(-np.pi, np.pi, n)
    pose = np.column_stack([rng.uniform(-1, 1, (n, 2)), rng.uniform(0.8, 1.0, n), np.cos(yaw / 2),
                            np.zeros((n, 2)), np.sin(yaw / 2)])
    rot, add = rng.uniform(-0.4, 0.4, (n, 2)), rng.uniform(-0.1, 0.1, (n, 2))
    toes = rng.uniform(body.toe_min_rad, body.toe_max_rad, (n, 2))
    pos = forward_kinematics(pose, angles, rot, add, body=body, toe_angles_rad=toes)
    return Frames(np.arange(n) / FPS, pos, angles, pose, rot, add, np.zeros(n, np.int8), np.zeros(n, np.int64),
                  np.full(n, 2, np.int8), toes)
