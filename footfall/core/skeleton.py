"""Forward kinematics of the published gait (the H-Anim LOA 1 lower body) to the 11 points.

A frame publishes the pelvis pose (HumanoidRoot: the midpoint of the hip joints, xyz and a
yaw-only quaternion wxyz), the seven sagittal angles of ``body.JOINT_NAMES`` and, per leg, the
two angles that place the leg's plane: ``hip_rotation_rad`` (the foot's heading minus the
pelvis heading, + = toe turned left) and ``hip_adduction_rad`` (the roll of the leg plane about
the foot's forward axis, + = ankle toward the body's left).  On a straight path both are 0.

Leg geometry (docs/conventions.md, extended in docs/gait.md): the leg plane has forward axis
``f = (cos psi, sin psi, 0)`` (psi = the foot heading) and up axis ``w = -sin(a) l + cos(a) z``
(``l`` the foot's left axis, a the adduction).  A sagittal point (u forward, v up) of the leg
is ``hip + u f + v w``; the thigh points at ``hip - sacroiliac`` from -w, + toward f (the hip
angle is measured from the pelvis, which the sacroiliac tilts forward), the shank at
``thigh - knee``.  The rear foot is rigid and level sideways: heading psi, pitch ``ankle + shank``
(+ toe up); heel and ball are on its sole, ``ankle_height_m`` below the ankle joint.  The toes
turn about the ball (``body.ball_m`` ahead of the ankle) by the toe joint's angle (+ bent up,
``body.TOE_JOINT_NAMES``); the toe tip ends them.
"""

from __future__ import annotations

import numpy as np

from footfall.core.body import Body

POINTS: tuple[str, ...] = (
    "pelvis", "l_hip", "l_knee", "l_ankle", "l_heel", "l_toe",
    "r_hip", "r_knee", "r_ankle", "r_heel", "r_toe",
)

# H-Anim LOA 1, lower body: (joint, parent joint, segment).  HumanoidRoot carries the pelvis pose.
# The toe joint is H-Anim 2.0's (it adds l_metatarsophalangeal to LOA 1); its segment keeps the
# 1.1 name of the toes, l_forefoot (1.1's l_metatarsal : l_forefoot, whose end is the feature point
# l_forefoot_tip), like the 1.1 joint names here; 2.0's LOA 1 table says l_middistal, a name its
# own review marks inconsistent (1.1 uses it for the midfoot, behind the toes).
HIERARCHY: tuple[tuple[str, str | None, str], ...] = (
    ("HumanoidRoot", None, "sacrum"),
    ("sacroiliac", "HumanoidRoot", "pelvis"),
    ("l_hip", "sacroiliac", "l_thigh"),
    ("l_knee", "l_hip", "l_calf"),
    ("l_ankle", "l_knee", "l_hindfoot"),
    ("l_metatarsophalangeal", "l_ankle", "l_forefoot"),
    ("r_hip", "sacroiliac", "r_thigh"),
    ("r_knee", "r_hip", "r_calf"),
    ("r_ankle", "r_knee", "r_hindfoot"),
    ("r_metatarsophalangeal", "r_ankle", "r_forefoot"),
)

SIDES = (("l", 1.0, 0), ("r", -1.0, 1))   # prefix, lateral sign, leg column


def yaw_quaternion_wxyz(yaw_rad: object) -> np.ndarray:
    """(..., 4) unit quaternions of rotations about +z."""
    h = 0.5 * np.asarray(yaw_rad, dtype=np.float64)
    zeros = np.zeros_like(h)
    return np.stack([np.cos(h), zeros, zeros, np.sin(h)], axis=-1)


def quaternion_yaw_rad(q_wxyz: object) -> np.ndarray:
    """Heading (rad) of quaternions (..., 4) wxyz."""
    q = np.asarray(q_wxyz, dtype=np.float64)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def leg_axes(yaw_rad: np.ndarray, adduction_rad: np.ndarray):
    """Forward ``f`` and up ``w`` axes (..., 3) of the leg plane."""
    c, s = np.cos(yaw_rad), np.sin(yaw_rad)
    ca, sa = np.cos(adduction_rad), np.sin(adduction_rad)
    zeros = np.zeros_like(c)
    f = np.stack([c, s, zeros], axis=-1)
    w = np.stack([sa * s, -sa * c, ca], axis=-1)       # -sin(a) * (-s, c, 0) + cos(a) * z
    return f, w


def foot_points(ankle_m: np.ndarray, yaw_rad: np.ndarray, pitch_rad: np.ndarray, *, body: Body,
                toe_rad: object = 0.0):
    """Heel and toe tip (..., 3) of a foot: ankle (..., 3), heading and pitch (...) of the rear
    foot, and the toe joint's angle ``toe_rad`` (...; + toes bent up): the toes turn about the
    ball of the foot, ``body.ball_m`` ahead of the ankle on the sole."""
    heel, ball, toe = foot_sole_points(ankle_m, yaw_rad, pitch_rad, body=body, toe_rad=toe_rad)
    return heel, toe


def foot_sole_points(ankle_m: np.ndarray, yaw_rad: np.ndarray, pitch_rad: np.ndarray, *, body: Body,
                     toe_rad: object = 0.0):
    """Heel, ball and toe tip (..., 3) of a foot (see ``foot_points``)."""
    cp, sp = np.cos(pitch_rad), np.sin(pitch_rad)
    f = np.stack([np.cos(yaw_rad), np.sin(yaw_rad), np.zeros_like(cp)], axis=-1)
    h = body.ankle_height_m
    up_axis = np.array([0.0, 0.0, 1.0])

    def at(x: float) -> np.ndarray:
        along = x * cp + h * sp                          # rotate (x, -h) by the pitch
        up = x * sp - h * cp
        return ankle_m + along[..., None] * f + up[..., None] * up_axis

    ball = at(body.ball_m)
    q = np.asarray(pitch_rad, dtype=np.float64) + np.asarray(toe_rad, dtype=np.float64)
    seg = body.toe_m - body.ball_m
    toe = ball + (seg * np.cos(q))[..., None] * f + (seg * np.sin(q))[..., None] * up_axis
    return at(-body.heel_m), ball, toe


def hip_positions(pelvis_pose: np.ndarray, *, body: Body) -> tuple[np.ndarray, np.ndarray]:
    """Left and right hip joints (..., 3) from the pelvis pose (..., 7)."""
    yaw = quaternion_yaw_rad(pelvis_pose[..., 3:7])
    left = np.stack([-np.sin(yaw), np.cos(yaw), np.zeros_like(yaw)], axis=-1)
    half = 0.5 * body.hip_width_m
    p = pelvis_pose[..., :3]
    return p + half * left, p - half * left


def thigh_pitch_rad(angles_rad: np.ndarray, leg: int) -> np.ndarray:
    """The thigh's angle from the downward vertical in its leg plane (..., ) of ``leg`` (0 left,
    1 right), + forward: the hip angle less the pelvis's forward tilt (the sacroiliac)."""
    return angles_rad[..., 1 + 3 * leg] - angles_rad[..., 0]


def foot_pitch_rad(angles_rad: np.ndarray, leg: int) -> np.ndarray:
    """The rear foot's pitch (..., ), + toe up: ankle + shank angle (thigh - knee)."""
    return angles_rad[..., 3 + 3 * leg] + thigh_pitch_rad(angles_rad, leg) - angles_rad[..., 2 + 3 * leg]


def forward_kinematics(pelvis_pose: object, angles_rad: object, hip_rotation_rad: object,
                       hip_adduction_rad: object, *, body: Body, toe_angles_rad: object) -> np.ndarray:
    """The 11 points of ``POINTS`` (n, 11, 3), metres, world frame.

    ``pelvis_pose`` (n, 7); ``angles_rad`` (n, 7) in ``JOINT_NAMES`` order (the sacroiliac tilts
    the pelvis about the line through the hip joints, so it turns the thighs, not the hips'
    positions); ``hip_rotation_rad``,
    ``hip_adduction_rad`` and ``toe_angles_rad`` (``TOE_JOINT_NAMES``) (n, 2) left, right.
    """
    toe_ang = np.asarray(toe_angles_rad, dtype=np.float64)
    pose = np.asarray(pelvis_pose, dtype=np.float64)
    ang = np.asarray(angles_rad, dtype=np.float64)
    rot = np.asarray(hip_rotation_rad, dtype=np.float64)
    add = np.asarray(hip_adduction_rad, dtype=np.float64)
    pelvis_yaw = quaternion_yaw_rad(pose[:, 3:7])
    hips = hip_positions(pose, body=body)
    out = np.empty((len(pose), 11, 3))
    out[:, 0] = pose[:, :3]
    for prefix, _, leg in SIDES:
        hip_rad, knee_rad, ankle_rad = thigh_pitch_rad(ang, leg), ang[:, 2 + 3 * leg], ang[:, 3 + 3 * leg]
        yaw = pelvis_yaw + rot[:, leg]
        f, w = leg_axes(yaw, add[:, leg])
        shank = hip_rad - knee_rad
        hip = hips[leg]
        knee = hip + body.thigh_m * (np.sin(hip_rad)[:, None] * f - np.cos(hip_rad)[:, None] * w)
        ankle = knee + body.shank_m * (np.sin(shank)[:, None] * f - np.cos(shank)[:, None] * w)
        heel, toe = foot_points(ankle, yaw, ankle_rad + shank, body=body, toe_rad=toe_ang[:, leg])
        base = 1 + 5 * leg
        out[:, base], out[:, base + 1], out[:, base + 2] = hip, knee, ankle
        out[:, base + 3], out[:, base + 4] = heel, toe
    return out


def rest_offsets_m(body: Body) -> dict[str, np.ndarray]:
    """Each joint's offset from its parent in the standing rest pose (z up, x forward), metres.

    The toe joint sits at the ball of the foot, on the sole: ``(ball_m, 0, -ankle_height_m)``
    from the ankle."""
    half = 0.5 * body.hip_width_m
    offsets = {"HumanoidRoot": np.zeros(3), "sacroiliac": np.zeros(3)}
    for prefix, sign, _ in SIDES:
        offsets[f"{prefix}_hip"] = np.array([0.0, sign * half, 0.0])
        offsets[f"{prefix}_knee"] = np.array([0.0, 0.0, -body.thigh_m])
        offsets[f"{prefix}_ankle"] = np.array([0.0, 0.0, -body.shank_m])
        offsets[f"{prefix}_metatarsophalangeal"] = np.array([body.ball_m, 0.0, -body.ankle_height_m])
    return offsets


def toe_tip_offset_m(body: Body) -> np.ndarray:
    """The toe tip's offset (3,) from the toe joint at rest (the End Site / tip node of exporters)."""
    return np.array([body.toe_m - body.ball_m, 0.0, 0.0])


def _rot_z(a: np.ndarray) -> np.ndarray:
    c, s, o, i = np.cos(a), np.sin(a), np.zeros_like(a), np.ones_like(a)
    return np.stack([np.stack([c, -s, o], -1), np.stack([s, c, o], -1), np.stack([o, o, i], -1)], -2)


def _rot_x(a: np.ndarray) -> np.ndarray:
    c, s, o, i = np.cos(a), np.sin(a), np.zeros_like(a), np.ones_like(a)
    return np.stack([np.stack([i, o, o], -1), np.stack([o, c, -s], -1), np.stack([o, s, c], -1)], -2)


def _rot_y(a: np.ndarray) -> np.ndarray:
    c, s, o, i = np.cos(a), np.sin(a), np.zeros_like(a), np.ones_like(a)
    return np.stack([np.stack([c, o, s], -1), np.stack([o, i, o], -1), np.stack([-s, o, c], -1)], -2)


def local_rotations(pelvis_pose: object, angles_rad: object, hip_rotation_rad: object,
                    hip_adduction_rad: object, *, toe_angles_rad: object) -> dict[str, np.ndarray]:
    """Each joint's rotation relative to its parent, (n, 3, 3), for the exporters.

    With the rest pose of ``rest_offsets_m`` (and ``toe_tip_offset_m``) these reproduce
    ``forward_kinematics``: sacroiliac = Ry(tilt); hip = Ry(-tilt) Rz(rotation) Rx(adduction)
    Ry(tilt) Ry(-hip) (= Ry(-hip) on a straight path; the leg plane is set in the root's frame);
    knee = Ry(knee); ankle = Ry(shank) Rx(-adduction) Ry(-foot pitch) (the foot kept level
    sideways); toe joint =
    Ry(-toe angle) (``toe_angles_rad`` (n, 2) left, right; + bent up, as a + pitch is toe up).
    """
    toe = np.asarray(toe_angles_rad, dtype=np.float64)
    pose = np.asarray(pelvis_pose, dtype=np.float64)
    ang = np.asarray(angles_rad, dtype=np.float64)
    rot = np.asarray(hip_rotation_rad, dtype=np.float64)
    add = np.asarray(hip_adduction_rad, dtype=np.float64)
    tilt = ang[:, 0]
    out = {"HumanoidRoot": _rot_z(quaternion_yaw_rad(pose[:, 3:7])), "sacroiliac": _rot_y(tilt)}
    for prefix, _, leg in SIDES:
        hip_rad, knee_rad, ankle_rad = ang[:, 1 + 3 * leg], ang[:, 2 + 3 * leg], ang[:, 3 + 3 * leg]
        shank = thigh_pitch_rad(ang, leg) - knee_rad
        out[f"{prefix}_hip"] = _rot_y(-tilt) @ _rot_z(rot[:, leg]) @ _rot_x(add[:, leg]) @ _rot_y(tilt - hip_rad)
        out[f"{prefix}_knee"] = _rot_y(knee_rad)
        out[f"{prefix}_ankle"] = _rot_y(shank) @ _rot_x(-add[:, leg]) @ _rot_y(-(ankle_rad + shank))
        out[f"{prefix}_metatarsophalangeal"] = _rot_y(-toe[:, leg])
    return out
