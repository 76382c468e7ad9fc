"""The motion checker: SPEC §3's invariants on any frame sequence (tests, benchmarks, nodes).

``check_motion`` returns the violations found (an empty list = every invariant holds):

* ``penetration``: a heel, ball, toe, ankle or shank point more than ``tol_m`` inside the ground
  (points are mapped onto the profile by their nearest point on the path);
* ``segment_length``: thigh, shank, foot (ankle-heel, ankle-ball, ball-toe) or hip spacing off
  by > tol (the ball of the foot, the toe joint, is not published: it is placed from the
  published ankle and angles, so ball-toe tests the toe tip against the toe joint's angle);
* ``planted_moved``: a foot the frame calls planted (in contact, not sliding: flat, rolling
  about its ball on bent toes in push-off, or about its heel after heel strike) moved > tol
  since the previous frame (its ball and toe tip while the toes are bent up; else its heel, or
  its toe tip, whichever it turns about), or its sole (heel-ball, ball-toe) does not touch the
  ground;
* ``no_support``: a frame with no planted foot;
* ``joint_limit`` / ``joint_speed``: angles (the toe joints' included) outside the Body's range,
  or changing faster than ``joint_speed_max_rad_s`` between consecutive frames;
* ``fk_mismatch``: forward kinematics of the published angles misses a published point by > tol;
* ``not_finite``: NaN or inf anywhere.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from footfall.core.body import Body
from footfall.core.path import Path2D
from footfall.core.profile import GroundProfile
from footfall.core.skeleton import foot_pitch_rad, foot_sole_points, forward_kinematics, quaternion_yaw_rad

_SHANK_SAMPLES = np.linspace(0.0, 1.0, 5)
# Toes bent up by more than this (rad) mean the foot rolls about its ball, which must then stay
# put; a foot with straight toes turns about its heel (heel strike) or may pivot on its toe tip
# (its ball moving), as the rigid foot did.
_TOES_BENT_RAD = 1e-3


@dataclass(frozen=True, slots=True, kw_only=True)
class Violation:
    kind: str
    frame: int          # first frame index (within the checked block) where it happens
    count: int          # frames affected
    worst: float        # the worst value (m, rad or rad/s)
    detail: str

    def __str__(self) -> str:
        return f"{self.kind} at frame {self.frame} ({self.count} frames, worst {self.worst:.4g}): {self.detail}"


def path_s_m(path: Path2D, xy: object) -> np.ndarray:
    """Arc length of the nearest point on the path to each xy (..., 2)."""
    p = np.asarray(xy, dtype=np.float64)
    flat = p.reshape(-1, 2)
    a = path.waypoints_xy[:-1]
    ab = path.waypoints_xy[1:] - a
    length2 = (ab**2).sum(axis=1)
    rel = flat[:, None, :] - a[None]
    t = np.clip((rel * ab[None]).sum(axis=2) / length2[None], 0.0, 1.0)
    # The end legs extend beyond the path's ends, as Path2D.point_at does.
    t[:, 0] = np.minimum(t[:, 0], 1.0) if len(a) > 1 else t[:, 0]
    raw0 = (rel[:, 0] * ab[0]).sum(axis=1) / length2[0]
    rawn = (rel[:, -1] * ab[-1]).sum(axis=1) / length2[-1]
    t[:, 0] = np.where(raw0 < 0, raw0, t[:, 0])
    t[:, -1] = np.where(rawn > 1, rawn, t[:, -1])
    dist2 = ((rel - t[..., None] * ab[None]) ** 2).sum(axis=2)
    j = np.argmin(dist2, axis=1)
    s = path.cumulative_s_m[j] + t[np.arange(len(flat)), j] * np.sqrt(length2[j])
    return s.reshape(p.shape[:-1])


def _sole_clearance_m(profile: GroundProfile, path: Path2D, heel: np.ndarray, toe: np.ndarray) -> np.ndarray:
    """Smallest height of the sole segment (heel -> toe, (n, 3)) above the ground, metres:
    at its ends and over every profile vertex between them (exact for the polyline ground)."""
    s_h, s_t = path_s_m(path, heel[:, :2]), path_s_m(path, toe[:, :2])
    gap = np.minimum(heel[:, 2] - profile.height_max_at(s_h), toe[:, 2] - profile.height_max_at(s_t))
    lo, hi = np.minimum(s_h, s_t), np.maximum(s_h, s_t)
    return np.minimum(gap, _line_over_vertices_m(profile, s_h, heel[:, 2], s_t, toe[:, 2], lo, hi))


def _line_over_vertices_m(profile: GroundProfile, s_a: np.ndarray, z_a: np.ndarray, s_b: np.ndarray,
                          z_b: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Smallest height (n,) of the line through (s_a, z_a) and (s_b, z_b) above the profile's
    vertices with lo <= s <= hi, metres; inf where there are none."""
    sv, zv = profile.vertices_sz[:, 0], profile.vertices_sz[:, 1]
    out = np.full(len(lo), np.inf)
    i0, i1 = np.searchsorted(sv, lo, side="left"), np.searchsorted(sv, hi, side="right")
    k = int(np.maximum(i1 - i0, 0).max()) if len(lo) else 0
    if k > 0:
        idx = i0[:, None] + np.arange(k)
        inside = idx < i1[:, None]
        idx = np.minimum(idx, len(sv) - 1)
        span = np.where(np.abs(s_b - s_a) > 1e-12, s_b - s_a, 1.0)
        line = z_a[:, None] + (sv[idx] - s_a[:, None]) / span[:, None] * (z_b - z_a)[:, None]
        out = np.where(inside, line - zv[idx], np.inf).min(axis=1)
    return out


def _corner_in_sole_m(profile: GroundProfile, path: Path2D, a: np.ndarray, b: np.ndarray, tol_m: float) -> np.ndarray:
    """How far (n,) a corner of the ground stands inside the sole segment a -> b ((n, 3)),
    metres, measured square to the sole; 0 where none does.  Corners within ``tol_m`` of the
    segment's ends are left to the end points' own check (a sole end touching a riser's face)."""
    s_a, s_b = path_s_m(path, a[:, :2]), path_s_m(path, b[:, :2])
    lo, hi = np.minimum(s_a, s_b) + tol_m, np.maximum(s_a, s_b) - tol_m
    gap = _line_over_vertices_m(profile, s_a, a[:, 2], s_b, b[:, 2], lo, hi)
    run = np.abs(s_b - s_a)
    square = run / np.maximum(np.hypot(run, b[:, 2] - a[:, 2]), 1e-12)
    return np.maximum(-gap * square, 0.0)


def _report(out: list, kind: str, bad: np.ndarray, values: np.ndarray, detail: str) -> None:
    frames = np.nonzero(bad.reshape(len(bad), -1).any(axis=1))[0]
    if len(frames):
        worst = float(np.max(np.where(bad, values, -np.inf)))
        out.append(Violation(kind=kind, frame=int(frames[0]), count=len(frames), worst=worst, detail=detail))


def check_motion(frames, profile: GroundProfile, path: Path2D, body: Body, *, tol_m: float = 1e-3,
                 angle_tol_rad: float = 1e-6) -> list[Violation]:
    """Every invariant violated by ``frames`` (footfall.core.gait.Frames); empty when all hold."""
    out: list[Violation] = []
    pos = np.asarray(frames.positions_m, dtype=np.float64)
    ang = np.asarray(frames.angles_rad, dtype=np.float64)
    n = len(pos)
    if n == 0:
        return out
    toe_ang = np.asarray(frames.toe_angles_rad, dtype=np.float64)
    arrays = (pos, ang, frames.pelvis_pose, frames.hip_rotation_rad, frames.hip_adduction_rad, frames.t_s, toe_ang)
    finite = np.all([np.isfinite(np.asarray(a, dtype=np.float64)).reshape(n, -1).all(axis=1) for a in arrays], axis=0)
    if not finite.all():
        _report(out, "not_finite", ~finite, np.ones(n), "NaN or inf in the frame data")
        return out

    # The ball of each foot (n, 2, 3): from the published ankle, foot heading and pitch.
    yaw = quaternion_yaw_rad(np.asarray(frames.pelvis_pose, dtype=np.float64)[:, 3:7])
    rot = np.asarray(frames.hip_rotation_rad, dtype=np.float64)
    ball = np.stack([foot_sole_points(pos[:, base + 2], yaw + rot[:, leg],
                                      foot_pitch_rad(ang, leg),
                                      body=body, toe_rad=toe_ang[:, leg])[1]
                     for leg, base in ((0, 1), (1, 6))], axis=1)

    # Ground: heel, ball, toe, ankle and points along each shank (knee -> ankle).
    probes = []
    for leg, base in ((0, 1), (1, 6)):
        knee, ankle = pos[:, base + 1], pos[:, base + 2]
        probes += [pos[:, base + 3], ball[:, leg], pos[:, base + 4], ankle]
        probes += [knee + f * (ankle - knee) for f in _SHANK_SAMPLES[:-1]]
    pts = np.stack(probes, axis=1)                                  # (n, k, 3)
    s = path_s_m(path, pts[..., :2])
    depth = profile.penetration_m(np.stack([s, pts[..., 2]], axis=-1))
    _report(out, "penetration", depth > tol_m, depth, f"a foot or shank point is more than {tol_m} m inside the ground")
    # ... and no corner of the ground inside a sole (heel - ball, ball - toe), between its points.
    corner = np.stack([_corner_in_sole_m(profile, path, p, q, tol_m)
                       for leg, base in ((0, 1), (1, 6))
                       for p, q in ((pos[:, base + 3], ball[:, leg]), (ball[:, leg], pos[:, base + 4]))], axis=1)
    _report(out, "penetration", corner > tol_m, corner, f"a ground corner is more than {tol_m} m inside a sole")

    # Segment lengths (point pairs; the balls, not published, are columns 11 and 12 here).
    pts_b = np.concatenate([pos, ball], axis=1)
    lengths = {
        "thigh": (body.thigh_m, [(1, 2), (6, 7)]),
        "shank": (body.shank_m, [(2, 3), (7, 8)]),
        "heel": (float(np.hypot(body.heel_m, body.ankle_height_m)), [(3, 4), (8, 9)]),
        "ball": (float(np.hypot(body.ball_m, body.ankle_height_m)), [(3, 11), (8, 12)]),
        "toes": (body.toe_m - body.ball_m, [(11, 5), (12, 10)]),
        "hips": (body.hip_width_m, [(1, 6)]),
    }
    for name, (want, pairs) in lengths.items():
        err = np.stack([np.abs(np.linalg.norm(pts_b[:, a] - pts_b[:, b], axis=1) - want) for a, b in pairs], axis=1)
        _report(out, "segment_length", err > tol_m, err, f"{name} length differs from {want:.4f} m")

    # Support: the planted feet must be on the ground and must not move.
    support = np.asarray(frames.support)
    planted = np.stack([(support == 0) | (support == 1), (support == 0) | (support == 2)], axis=1)
    _report(out, "no_support", ~planted.any(axis=1), np.ones(n), "no foot is planted")
    for leg, base in ((0, 1), (1, 6)):
        # Planted = in contact without sliding: the sole (heel-ball, ball-toe) touches the ground
        # (a flat foot may rest on a convex vertex, a pushing-off foot on its ball and toes) and
        # the foot turns, if at all, about a point that stays put: while the toes are bent up (in
        # either frame: the heel rising, the foot rolling about its ball) the ball and the toe
        # tip; while they are straight, the heel (a flat foot, or one coming down about its heel
        # after heel strike) or the toe tip (a straight foot pivoting on it).  The toe angle, not
        # the heel's height, tells a rising heel: a heel that rests a little inside the ground can
        # rise by more than tol_m in its first frame and still end within tol_m of it.
        name = "left" if leg == 0 else "right"
        heel, toe, ball_leg = pos[:, base + 3], pos[:, base + 4], ball[:, leg]
        sole_gap = np.minimum(_sole_clearance_m(profile, path, heel, ball_leg),
                              _sole_clearance_m(profile, path, ball_leg, toe))
        _report(out, "planted_moved", planted[:, leg] & (sole_gap > tol_m), sole_gap,
                f"{name} foot called planted but its sole is off the ground")
        if n > 1:
            move_toe = np.linalg.norm(toe[1:] - toe[:-1], axis=1)
            move_ball = np.linalg.norm(ball_leg[1:] - ball_leg[:-1], axis=1)
            move_heel = np.linalg.norm(heel[1:] - heel[:-1], axis=1)
            rolling = (toe_ang[1:, leg] > _TOES_BENT_RAD) | (toe_ang[:-1, leg] > _TOES_BENT_RAD)
            move = np.where(rolling, np.maximum(move_toe, move_ball), np.minimum(move_heel, move_toe))
            both = planted[1:, leg] & planted[:-1, leg]
            bad = np.concatenate([[False], both & (move > tol_m)])
            _report(out, "planted_moved", bad, np.concatenate([[0.0], move]), f"{name} planted foot moved")

    # Joint limits and speeds.
    # Columns: the seven of JOINT_NAMES, then the toe joints (7 left, 8 right).
    joints = np.concatenate([ang, toe_ang], axis=1)
    limits = [(0, -np.pi / 2, np.pi / 2)]
    for leg in (0, 1):
        limits += [(1 + 3 * leg, body.hip_min_rad, body.hip_max_rad), (2 + 3 * leg, body.knee_min_rad, body.knee_max_rad),
                   (3 + 3 * leg, body.ankle_min_rad, body.ankle_max_rad), (7 + leg, body.toe_min_rad, body.toe_max_rad)]
    over = np.zeros((n, joints.shape[1]))
    for j, lo, hi in limits:
        over[:, j] = np.maximum(lo - joints[:, j], joints[:, j] - hi)
    _report(out, "joint_limit", over > angle_tol_rad, over, "a joint angle is outside the body's limits")
    if n > 1:
        dt = np.diff(np.asarray(frames.t_s, dtype=np.float64))
        extra = np.concatenate([joints, frames.hip_rotation_rad, frames.hip_adduction_rad], axis=1)
        speed = np.abs(np.diff(extra, axis=0)) / np.maximum(dt, 1e-9)[:, None]
        bad = np.concatenate([np.zeros((1, extra.shape[1]), bool), speed > body.joint_speed_max_rad_s])
        _report(out, "joint_speed", bad, np.concatenate([np.zeros((1, extra.shape[1])), speed]),
                f"a joint turns faster than {body.joint_speed_max_rad_s} rad/s")

    # Forward kinematics of what was published reproduces the published points.
    fk = forward_kinematics(frames.pelvis_pose, ang, frames.hip_rotation_rad, frames.hip_adduction_rad, body=body,
                            toe_angles_rad=toe_ang)
    miss = np.linalg.norm(fk - pos, axis=2)
    _report(out, "fk_mismatch", miss > tol_m, miss, "forward kinematics of the angles misses a published point")
    return out
