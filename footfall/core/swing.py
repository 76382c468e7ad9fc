"""The swing ankle's cubic Bezier and its collision-driven adjustment (paper §5.2; reconstruction §5).

The ankle of the swing foot follows ``B(t) = (1-t)^3 P0 + 3(1-t)^2 t P1 + 3(1-t) t^2 P2 + t^3 P3``
from lift-off ``P0`` to landing ``P3``.  The control points start slightly above the midpoint M
of the end points; while the swung foot or shank hits the ground, the curve is split at its
summit, each colliding half moves its control point a fixed distance from M toward its
intersection points (up and outward), the other half's point rising by the same height when
only one half collides, until the swing is clear or a control point leaves the legal region.

What is checked at every sample ``t`` (and between samples, see ``swing_clearance_m``):

* the sole: the heel-to-toe segment ``ankle_height_m`` below the ankle, pitched by the foot
  pitch, which goes linearly in t from the lift-off ground slope to the landing ground slope;
* the shank: knee to ankle, the knee from two-link IK with the hip on the piecewise-linear
  pelvis path through K0, K1 and K2 of footfall/core/keyframes.py, driven by the ankle's
  horizontal progress (``swing_hip_sz``: the hip is at K1 when the ankle passes the stance ankle).

The gait generator plays the ankle along exactly these control points with this foot pitch
law; ``swing_pose_sz`` gives the poses this module checked so both sides agree.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from footfall.core.body import Body
from footfall.core.ik import leg_ik


@dataclass(frozen=True, slots=True, kw_only=True)
class SwingParams:
    """Bezier adjustment settings (reconstruction §5).  Lengths in metres."""

    lift_m: float = 0.06             # start control points this far above the midpoint M
    spread_fraction: float = 0.10    # ... and this fraction of |P3 - P0| either side of it
    move_m: float = 0.03             # distance a control point moves per adjustment
    clearance_m: float = 0.01        # margin the sole and shank keep from the ground (and sideways)
    ramp_fraction: float = 0.12      # the margin ramps in over this much of t after lift-off/before landing
    samples: int = 24                # interior samples of t checked (between them: swept paths)
    region_s_m: float = 0.20         # legal region: P0.s - this .. P3.s + this ...
    region_height_m: float = 0.50    # ... and at most max(z0, z3) + this high
    max_iterations: int = 40         # hard bound on adjustments (the region bounds them anyway)

    def __post_init__(self) -> None:
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f"swing.{field.name} must be a finite number, got {value!r}")
        for name in ("lift_m", "move_m", "ramp_fraction", "region_height_m"):
            if getattr(self, name) <= 0:
                raise ValueError(f"swing.{name} must be > 0, got {getattr(self, name)!r}")
        if not isinstance(self.samples, int) or self.samples < 4:
            raise ValueError(f"swing.samples must be an integer >= 4, got {self.samples!r}")
        if not isinstance(self.max_iterations, int) or self.max_iterations < 0:
            raise ValueError(f"swing.max_iterations must be an integer >= 0, got {self.max_iterations!r}")
        if self.clearance_m < 0 or self.spread_fraction < 0 or self.region_s_m < 0:
            raise ValueError("swing.clearance_m, spread_fraction and region_s_m must be >= 0")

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
    """Hip along the swing, driven by the swing ankle's progress (n, T, 2).

    ``hip_knots_sz`` (n, 3, 2): pelvis at K0, K1, K2.  The ankle's progress
    ``u = (s - s0) / (s3 - s0)`` (clipped to [0, 1]) moves the hip linearly from K0 to K1 while
    the ankle goes from lift-off to ``k1_s_m`` (n,), the stance ankle, which it passes at K1 by
    definition, then from K1 to K2 until the landing.
    """
    s0 = ankle_sz[:, :1, 0]
    s3 = ankle_sz[:, -1:, 0]
    k1 = k1_s_m[:, None]
    s = ankle_sz[..., 0]
    first = s <= k1
    w1 = np.clip((s - s0) / np.where(k1 - s0 > 1e-9, k1 - s0, 1.0), 0.0, 1.0)
    w2 = np.clip((s - k1) / np.where(s3 - k1 > 1e-9, s3 - k1, 1.0), 0.0, 1.0)
    a = hip_knots_sz[:, None, 0]
    b = hip_knots_sz[:, None, 1]
    c = hip_knots_sz[:, None, 2]
    return np.where(first[..., None], a + w1[..., None] * (b - a), b + w2[..., None] * (c - b))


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


def segment_clearance_m(profile_sz: np.ndarray, a_sz: np.ndarray, b_sz: np.ndarray,
                        dilation_m: np.ndarray) -> np.ndarray:
    """Vertical clearance of segments a-b (..., 2) above the ground, dilated sideways by ``dilation_m``.

    The clearance is ``min over s of (segment z - max ground z within dilation_m of s)``: exact
    for the polyline ground (the minimum of a linear minus a piecewise-linear function is at an
    end or a vertex), negative when the segment dips into the solid.  A vertical segment counts
    its lower end.  ``profile_sz``: (m, 2) vertices.  Returns shape ``a_sz.shape[:-1]``.
    """
    sv, zv = profile_sz[:, 0], profile_sz[:, 1]
    a_s, a_z, b_s, b_z = a_sz[..., 0], a_sz[..., 1], b_sz[..., 0], b_sz[..., 1]
    lo, hi = np.minimum(a_s, b_s), np.maximum(a_s, b_s)
    ds = b_s - a_s
    steep = np.abs(ds) < 1e-12
    slope = np.where(steep, 0.0, (b_z - a_z) / np.where(steep, 1.0, ds))
    z_low = np.minimum(a_z, b_z)

    def seg_z(s: np.ndarray) -> np.ndarray:
        return np.where(steep, z_low, a_z + (s - a_s) * slope)

    d = np.broadcast_to(dilation_m, lo.shape)
    clearance = np.minimum(
        seg_z(lo) - _height_at(sv, zv, lo - d),
        seg_z(hi) - _height_at(sv, zv, hi + d))
    clearance = np.minimum(clearance, np.minimum(seg_z(lo) - _height_at(sv, zv, lo),
                                                 seg_z(hi) - _height_at(sv, zv, hi)))
    i0 = np.searchsorted(sv, lo - d, side="left")
    i1 = np.searchsorted(sv, hi + d, side="right")
    count = i1 - i0
    k = int(count.max()) if count.size else 0
    if k > 0:
        idx = i0[..., None] + np.arange(k)
        inside = idx < i1[..., None]
        idx = np.minimum(idx, len(sv) - 1)
        vs, vz = sv[idx], zv[idx]
        probe = np.clip(vs, lo[..., None], hi[..., None])
        zs = np.where(steep[..., None], z_low[..., None], a_z[..., None] + (probe - a_s[..., None]) * slope[..., None])
        gap = np.where(inside, zs - vz, np.inf)
        clearance = np.minimum(clearance, gap.min(axis=-1))
    return clearance


def _height_at(sv: np.ndarray, zv: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Ground height at s (right-continuous at risers, flat beyond the ends).  Same shape as s.

    Probes that fall exactly on a vertex also meet it in the vertex gather of
    ``segment_clearance_m``, which sees both ends of a riser.
    """
    i = np.clip(np.searchsorted(sv, s, side="right") - 1, 0, len(sv) - 2)
    s0, s1, z0, z1 = sv[i], sv[i + 1], zv[i], zv[i + 1]
    width = s1 - s0
    t = np.clip((s - s0) / np.where(width > 0.0, width, 1.0), 0.0, 1.0)
    return np.where(width > 0.0, z0 + t * (z1 - z0), z1)


def swing_clearance_m(poses, *, profile_sz: np.ndarray, dilation_m: np.ndarray) -> np.ndarray:
    """Worst clearance at each sample (n, T): sole, shank, and the heel/toe paths to the next sample.

    The heel and toe paths close the swept sole between samples: ground inside the swept
    quadrilateral would have to cross one of its four edges (the ground is solid below).
    """
    ankle, heel, toe, knee, _hip = poses
    sole = segment_clearance_m(profile_sz, heel, toe, dilation_m)
    shank = segment_clearance_m(profile_sz, knee, ankle, dilation_m)
    worst = np.minimum(sole, shank)
    d_next = np.minimum(dilation_m[..., :-1], dilation_m[..., 1:])
    heel_path = segment_clearance_m(profile_sz, heel[:, :-1], heel[:, 1:], d_next)
    toe_path = segment_clearance_m(profile_sz, toe[:, :-1], toe[:, 1:], d_next)
    path = np.minimum(heel_path, toe_path)
    worst[:, :-1] = np.minimum(worst[:, :-1], path)
    return worst


def adjust_swing(p0_sz: np.ndarray, p3_sz: np.ndarray, hip_knots_sz: np.ndarray, pitch_rad: np.ndarray, *,
                 k1_s_m: np.ndarray, profile_sz: np.ndarray, body: Body, params: SwingParams) -> SwingResult:
    """Paper §5.2 for n swings at once: lift-off/landing ankles (n, 2), pelvis knots (n, 3, 2), pitches (n, 2).

    ``k1_s_m`` (n,): the stance ankle's s, where the swing ankle passes at K1.

    Each iteration evaluates only the still-colliding swings.  Bounded: at most
    ``max_iterations`` adjustments, and a swing fails as soon as a control point leaves the
    legal region.
    """
    n = len(p0_sz)
    t = params.sample_t()
    n_t = len(t)
    ramp = np.clip(np.minimum(t, 1.0 - t) / params.ramp_fraction, 0.0, 1.0)
    margin = params.clearance_m * ramp                                   # (T,)
    cp = initial_control_points_sz(p0_sz, p3_sz, spread_fraction=params.spread_fraction, lift_m=params.lift_m)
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
    up = np.array([0.0, 1.0])
    for it in range(params.max_iterations + 1):
        if active.size == 0:
            break
        poses, angles = swing_pose_sz(cp[active], hip_knots_sz[active], pitch_rad[active], k1_s_m[active], t,
                                      body=body)
        dilation = np.broadcast_to(margin, (active.size, n_t))
        bad = swing_clearance_m(poses, profile_sz=profile_sz, dilation_m=dilation) < margin
        clean = ~bad.any(axis=1)
        done = active[clean]
        free[done] = True
        iterations[done] = it
        hip_rad[done], knee_rad[done], reachable[done] = (a[clean] for a in angles)
        active, bad, ankle = active[~clean], bad[~clean], poses[0][~clean]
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
            direction = _unit(target - mid[active])
            # biased upward: an intersection below M (a toe scuff near an end) must still lift
            direction = _unit(direction + up)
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


def _unit(v: np.ndarray) -> np.ndarray:
    norm = np.linalg.norm(v, axis=-1, keepdims=True)
    return np.where(norm > 1e-12, v / np.where(norm > 1e-12, norm, 1.0), np.array([0.0, 1.0]))
