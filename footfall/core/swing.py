"""The swing ankle's cubic Bezier and its collision-driven adjustment (paper §5.2; reconstruction §5).

The ankle of the swing foot follows ``B(t) = (1-t)^3 P0 + 3(1-t)^2 t P1 + 3(1-t) t^2 P2 + t^3 P3``
from lift-off ``P0`` to landing ``P3``.  The control points start slightly above the midpoint M
of the end points; while the swung foot or shank hits the ground, the curve is split at its
summit, each colliding half moves its control point a fixed distance from M toward its
intersection points (up and outward), the other half's point rising by the same height when
only one half collides, until the swing is clear or a control point leaves the legal region.

What is checked at every sample ``t`` (and between samples, see ``swing_collides``):

* the sole: the heel-to-toe segment ``ankle_height_m`` below the ankle, pitched by the foot
  pitch, which goes linearly in t from the lift-off ground slope to the landing ground slope;
* the shank: knee to ankle, the knee from two-link IK with the hip on the piecewise-linear
  pelvis path through K0, K1 and K2 of footfall/core/keyframes.py, driven by the ankle's
  arc-length progress (``swing_hip_sz``: the hip is at K1 when the ankle passes the stance ankle).

The gait generator plays the ankle along exactly these control points with this foot pitch
law; ``swing_pose_sz`` gives the poses this module checked so both sides agree.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from footfall.core.body import Body
from footfall.core.clearance import GroundQuery
from footfall.core.ik import leg_ik


@dataclass(frozen=True, slots=True, kw_only=True)
class SwingParams:
    """Bezier adjustment settings (reconstruction §5).  Lengths in metres."""

    lift_m: float = 0.06             # start control points this far above the midpoint M
    start_above_ground: bool = True  # ... and at least this far (+ ankle height) above the ground between
    spread_fraction: float = 0.10    # ... and this fraction of |P3 - P0| either side of it
    move_m: float = 0.03             # distance a control point moves per adjustment
    clearance_m: float = 0.01        # vertical margin the sole and shank keep above the ground
    side_clearance_m: float = 0.005  # horizontal margin from a riser face: below the 7.5 mm a 28 cm
                                     # tread leaves either side of a centred 26.5 cm foot
    ramp_fraction: float = 0.12      # the margin ramps in over this much of t after lift-off/before landing
    samples: int = 16                # interior samples of t checked (between them: swept paths)
    region_s_m: float = 0.20         # legal region: P0.s - this .. P3.s + this ...
    region_height_m: float = 0.50    # ... and at most max(z0, z3) + this high
    max_tilt_rad: float = math.radians(60.0)   # a move leans at most this far from vertical
    max_iterations: int = 40         # hard bound on adjustments (the region bounds them anyway)

    def __post_init__(self) -> None:
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            if field.name == "start_above_ground":
                if not isinstance(value, bool):
                    raise ValueError(f"swing.{field.name} must be true or false, got {value!r}")
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f"swing.{field.name} must be a finite number, got {value!r}")
        for name in ("lift_m", "move_m", "ramp_fraction", "region_height_m"):
            if getattr(self, name) <= 0:
                raise ValueError(f"swing.{name} must be > 0, got {getattr(self, name)!r}")
        if not isinstance(self.samples, int) or self.samples < 4:
            raise ValueError(f"swing.samples must be an integer >= 4, got {self.samples!r}")
        if not isinstance(self.max_iterations, int) or self.max_iterations < 0:
            raise ValueError(f"swing.max_iterations must be an integer >= 0, got {self.max_iterations!r}")
        for name in ("clearance_m", "side_clearance_m", "spread_fraction", "region_s_m"):
            if getattr(self, name) < 0:
                raise ValueError(f"swing.{name} must be >= 0, got {getattr(self, name)!r}")

    def sample_t(self) -> np.ndarray:
        """(samples,) interior Bezier parameters; the end points are the checked placements."""
        return np.linspace(0.0, 1.0, self.samples + 2)[1:-1]


@dataclass(frozen=True, slots=True)
class SwingResult:
    """Outcome of ``adjust_swing`` for n steps; angles at the ``SwingParams.sample_t`` samples."""

    control_points_sz: np.ndarray   # (n, 4, 2) metres
    collision_free: np.ndarray      # (n,) bool
    iterations: np.ndarray          # (n,) int, adjustments made
    hip_rad: np.ndarray             # (n, T) swing hip along the final curve (NaN when not free)
    knee_rad: np.ndarray            # (n, T) swing knee
    reachable: np.ndarray           # (n, T) bool


def bezier_sz(control_points_sz: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Points of cubic Beziers: control points (n, 4, 2), t (T,) in [0, 1] -> (n, T, 2) metres."""
    t = np.asarray(t, dtype=np.float64)
    u = 1.0 - t
    basis = np.stack([u**3, 3 * u * u * t, 3 * u * t * t, t**3], axis=-1)   # (T, 4)
    return np.einsum("tk,nkj->ntj", basis, control_points_sz)


def initial_control_points_sz(p0_sz: np.ndarray, p3_sz: np.ndarray, *, spread_fraction: float,
                              lift_m: float) -> np.ndarray:
    """Start points (reconstruction §5): ``P1,2 = M + (-/+ spread |P3 - P0|, lift)``; (n, 4, 2)."""
    mid = 0.5 * (p0_sz + p3_sz)
    span = np.linalg.norm(p3_sz - p0_sz, axis=-1)
    p1 = mid + np.stack([-spread_fraction * span, np.full_like(span, lift_m)], axis=-1)
    p2 = mid + np.stack([spread_fraction * span, np.full_like(span, lift_m)], axis=-1)
    return np.stack([p0_sz, p1, p2, p3_sz], axis=1)


def swing_hip_sz(hip_knots_sz: np.ndarray, ankle_sz: np.ndarray, k1_s_m: np.ndarray) -> np.ndarray:
    """Hip along the swing, driven by the swing ankle's arc-length progress: (n, T, 2).

    ``hip_knots_sz`` (n, 3, 2): pelvis at K0, K1, K2; ``ankle_sz`` (n, T, 2): the ankle path
    from lift-off (first) to landing (last); ``k1_s_m`` (n,): the stance ankle's s.  The hip
    moves linearly from K0 to K1 while the ankle travels from lift-off to where it first passes
    ``k1_s_m`` (K1 by definition), then from K1 to K2.  Arc length (not s) drives it so that an
    ankle lifting straight up out of a tread lifts the pelvis too (stairs, §5.1).
    """
    seg = np.linalg.norm(np.diff(ankle_sz, axis=1), axis=-1)
    arc = np.concatenate([np.zeros((len(ankle_sz), 1)), np.cumsum(seg, axis=1)], axis=1)
    total = np.maximum(arc[:, -1:], 1e-12)
    progress = arc / total                                               # (n, T), 0 .. 1
    s = ankle_sz[..., 0]
    k1 = k1_s_m[:, None]
    passed = s >= k1 - 1e-12
    first = np.argmax(passed, axis=1)                                    # first sample past K1
    rows = np.arange(len(s))
    prev = np.maximum(first - 1, 0)
    s_a, s_b = s[rows, prev], s[rows, first]
    w = np.clip((k1[:, 0] - s_a) / np.where(s_b - s_a > 1e-12, s_b - s_a, 1.0), 0.0, 1.0)
    p1 = np.where(first > 0, progress[rows, prev] + w * (progress[rows, first] - progress[rows, prev]), 0.0)
    p1 = np.where(passed.any(axis=1), p1, 1.0)[:, None]
    w1 = np.clip(progress / np.where(p1 > 1e-12, p1, 1.0), 0.0, 1.0)
    w2 = np.clip((progress - p1) / np.where(1.0 - p1 > 1e-12, 1.0 - p1, 1.0), 0.0, 1.0)
    a = hip_knots_sz[:, None, 0]
    b = hip_knots_sz[:, None, 1]
    c = hip_knots_sz[:, None, 2]
    return np.where((progress <= p1)[..., None], a + w1[..., None] * (b - a), b + w2[..., None] * (c - b))


def swing_pose_sz(control_points_sz: np.ndarray, hip_knots_sz: np.ndarray, pitch_rad: np.ndarray,
                  k1_s_m: np.ndarray, t: np.ndarray, *, body: Body):
    """Poses along the swing at parameters ``t`` (T,), end points included when t holds 0 and 1.

    ``hip_knots_sz``: (n, 3, 2) pelvis at K0, K1, K2; ``k1_s_m``: (n,) the stance ankle's s;
    ``pitch_rad``: (n, 2) foot pitch at lift-off and landing.  Returns ``(ankle, heel, toe, knee,
    hip)`` each (n, T, 2) and ``(hip_rad, knee_rad, reachable)`` each (n, T).  The sole points
    are ``ankle_height_m`` vertically below the ankle at the heel/toe horizontal offsets, sheared
    by the pitch (the same convention as a planted foot: the sole spans s - heel .. s + toe).
    """
    t = np.asarray(t, dtype=np.float64)
    ankle = bezier_sz(control_points_sz, t)
    pitch = pitch_rad[:, None, 0] + t[None, :] * (pitch_rad[:, None, 1] - pitch_rad[:, None, 0])
    heel, toe = sole_points_sz(ankle, pitch, body=body)
    ends = bezier_sz(control_points_sz, np.array([0.0, 1.0]))
    hip = swing_hip_sz(hip_knots_sz, np.concatenate([ends[:, :1], ankle, ends[:, 1:]], axis=1),
                       k1_s_m)[:, 1:-1]
    hip_rad, knee_rad, reachable = leg_ik(hip, ankle, thigh_m=body.thigh_m, shank_m=body.shank_m)
    shank_angle = hip_rad - knee_rad
    knee = ankle - body.shank_m * np.stack([np.sin(shank_angle), -np.cos(shank_angle)], axis=-1)
    return (ankle, heel, toe, knee, hip), (hip_rad, knee_rad, reachable)


def sole_points_sz(ankle_sz: np.ndarray, pitch_rad: np.ndarray, *, body: Body):
    """Heel and toe (..., 2) of a foot whose ankle is at ``ankle_sz`` (..., 2), sole pitched ``pitch_rad``."""
    tan_p = np.tan(pitch_rad)
    sole_z = ankle_sz[..., 1] - body.ankle_height_m
    heel = np.stack([ankle_sz[..., 0] - body.heel_m, sole_z - body.heel_m * tan_p], axis=-1)
    toe = np.stack([ankle_sz[..., 0] + body.toe_m, sole_z + body.toe_m * tan_p], axis=-1)
    return heel, toe


def swing_collides(poses, *, ground: GroundQuery, margin_m: np.ndarray, dilation_m: np.ndarray) -> np.ndarray:
    """Which interior samples collide: sole, shank, or the heel/toe paths to their neighbours.

    ``poses`` from ``swing_pose_sz`` at T + 2 parameters, lift-off first and landing last;
    ``margin_m``, ``dilation_m``: (T + 2,) vertical margin and sideways dilation at each.
    Returns (n, T) bool for the T interior samples.  The planted end poses are the support
    test's business, but the paths from lift-off and into the landing are checked here: the
    heel and toe paths close the swept sole between consecutive poses (ground inside the swept
    quadrilateral would have to cross one of its four edges, since the ground is solid below).
    """
    ankle, heel, toe, knee, _hip = poses
    n_t = ankle.shape[1] - 2
    inner = slice(1, n_t + 1)
    a = np.concatenate([heel[:, inner], knee[:, inner], heel[:, :-1], toe[:, :-1]], axis=1)
    b = np.concatenate([toe[:, inner], ankle[:, inner], heel[:, 1:], toe[:, 1:]], axis=1)
    m_next = np.minimum(margin_m[:-1], margin_m[1:])
    d_next = np.minimum(dilation_m[:-1], dilation_m[1:])
    margin = np.concatenate([margin_m[inner], margin_m[inner], m_next, m_next])
    dilation = np.concatenate([dilation_m[inner], dilation_m[inner], d_next, d_next])
    clear = ground.segments_clear(a, b, margin_m=margin[None, :], dilation_m=dilation[None, :])
    bad = ~(clear[:, :n_t] & clear[:, n_t:2 * n_t])
    path_bad = ~(clear[:, 2 * n_t:3 * n_t + 1] & clear[:, 3 * n_t + 1:])    # (n, T + 1)
    bad |= path_bad[:, 1:]
    bad[:, 0] |= path_bad[:, 0]
    return bad


def adjust_swing(p0_sz: np.ndarray, p3_sz: np.ndarray, hip_knots_sz: np.ndarray, pitch_rad: np.ndarray, *,
                 k1_s_m: np.ndarray, ground: GroundQuery, body: Body, params: SwingParams) -> SwingResult:
    """Paper §5.2 for n swings at once: lift-off/landing ankles (n, 2), pelvis knots (n, 3, 2), pitches (n, 2).

    ``k1_s_m`` (n,): the stance ankle's s, where the swing ankle passes at K1.

    Each iteration evaluates only the still-colliding swings.  Bounded: at most
    ``max_iterations`` adjustments, and a swing fails as soon as a control point leaves the
    legal region.
    """
    n = len(p0_sz)
    t = np.concatenate([[0.0], params.sample_t(), [1.0]])               # ends + T interior samples
    n_t = len(t) - 2
    ramp = np.clip(np.minimum(t, 1.0 - t) / params.ramp_fraction, 0.0, 1.0)
    margin = params.clearance_m * ramp
    margin[[0, -1]] = -_TOUCH_M                                          # the planted feet touch
    side = params.side_clearance_m * ramp
    cp = initial_control_points_sz(p0_sz, p3_sz, spread_fraction=params.spread_fraction, lift_m=params.lift_m)
    if params.start_above_ground:
        # "slightly above" read relative to the ground in between: on stairs the midpoint lies
        # inside the flight, and starting there only costs iterations of the same moves
        top = ground.max_over(np.minimum(p0_sz[:, 0], p3_sz[:, 0]), np.maximum(p0_sz[:, 0], p3_sz[:, 0]))
        cp[:, 1:3, 1] = np.maximum(cp[:, 1:3, 1], (top + body.ankle_height_m + params.lift_m)[:, None])
    mid = 0.5 * (p0_sz + p3_sz)
    s_lo = np.minimum(p0_sz[:, 0], p3_sz[:, 0]) - params.region_s_m
    s_hi = np.maximum(p0_sz[:, 0], p3_sz[:, 0]) + params.region_s_m
    z_top = np.maximum(p0_sz[:, 1], p3_sz[:, 1]) + params.region_height_m
    free = np.zeros(n, dtype=bool)
    iterations = np.zeros(n, dtype=np.int64)
    hip_rad = np.full((n, n_t), np.nan)
    knee_rad = np.full((n, n_t), np.nan)
    reachable = np.zeros((n, n_t), dtype=bool)
    active = np.arange(n)
    for it in range(params.max_iterations + 1):
        if active.size == 0:
            break
        poses, angles = swing_pose_sz(cp[active], hip_knots_sz[active], pitch_rad[active], k1_s_m[active], t,
                                      body=body)
        bad = swing_collides(poses, ground=ground, margin_m=margin, dilation_m=side)
        clean = ~bad.any(axis=1)
        done = active[clean]
        free[done] = True
        iterations[done] = it
        hip_rad[done], knee_rad[done], reachable[done] = (a[clean, 1:-1] for a in angles)
        active, bad, ankle = active[~clean], bad[~clean], poses[0][~clean, 1:-1]
        if active.size == 0 or it == params.max_iterations:
            iterations[active] = it
            break
        # split at the summit; each colliding half heads from M toward its intersections (§5.2)
        summit = np.argmax(ankle[..., 1], axis=1)
        left = np.arange(n_t)[None, :] <= summit[:, None]
        step = []
        for half in (bad & left, bad & ~left):
            hits = half.sum(axis=1)
            target = (ankle * half[..., None]).sum(axis=1) / np.maximum(hits, 1)[:, None]
            direction = _tilt_limited(_unit(target - mid[active]), params.max_tilt_rad)
            step.append((hits > 0, params.move_m * direction))
        (hit_l, move_l), (hit_r, move_r) = step
        rise_l = np.where(hit_l, move_l[:, 1], 0.0)
        rise_r = np.where(hit_r, move_r[:, 1], 0.0)
        move_l = np.where(hit_l[:, None], move_l, np.stack([np.zeros_like(rise_r), rise_r], axis=-1))
        move_r = np.where(hit_r[:, None], move_r, np.stack([np.zeros_like(rise_l), rise_l], axis=-1))
        cp[active, 1] += move_l
        cp[active, 2] += move_r
        inner = cp[active, 1:3]
        inside = ((inner[..., 0] >= s_lo[active, None]) & (inner[..., 0] <= s_hi[active, None])
                  & (inner[..., 1] <= z_top[active, None])).all(axis=1)
        iterations[active[~inside]] = it + 1
        active = active[inside]
    return SwingResult(control_points_sz=cp, collision_free=free, iterations=iterations,
                       hip_rad=hip_rad, knee_rad=knee_rad, reachable=reachable)


_TOUCH_M = 1e-9   # rounding slack for a planted sole lying exactly on the ground


def _tilt_limited(direction: np.ndarray, max_tilt_rad: float) -> np.ndarray:
    """Unit directions (m, 2) leaned at most ``max_tilt_rad`` from straight up, keeping their side.

    An intersection below M (a toe near a riser face just after lift-off) would otherwise pull
    a control point down or sideways; the paper's moves go "upward and outward".
    """
    tilt = np.minimum(np.abs(np.arctan2(direction[:, 0], direction[:, 1])), max_tilt_rad)
    side = np.where(direction[:, 0] < 0, -1.0, 1.0)
    return np.stack([side * np.sin(tilt), np.cos(tilt)], axis=-1)


def _unit(v: np.ndarray) -> np.ndarray:
    norm = np.linalg.norm(v, axis=-1, keepdims=True)
    return np.where(norm > 1e-12, v / np.where(norm > 1e-12, norm, 1.0), np.array([0.0, 1.0]))
