"""Pure numpy geometry for the viewer: skeleton segments, foot markers, colours, curves, picking.

Nothing here imports viser, so the scene layer's arithmetic is tested without a browser.
Points of a skeleton frame follow ``POINTS`` (issue 3's frames.json order), world frame, z up.
The foot is drawn heel - ball - toe tip: the ball of the foot (the toe joint, not one of the 11
published points) is placed from the ankle and heel (``ball_points``), so bent toes show.
"""

from __future__ import annotations

import numpy as np

from footfall.core.body import Body

POINTS: tuple[str, ...] = (
    "pelvis", "l_hip", "l_knee", "l_ankle", "l_heel", "l_toe",
    "r_hip", "r_knee", "r_ankle", "r_heel", "r_toe",
)
_P = {name: i for i, name in enumerate(POINTS)}

# Leg segments (bones) as pairs of point indices; index BALL + leg (11, 12) is that leg's ball of
# the foot (``ball_points``). The rear foot is the ankle-heel-ball triangle; the sole (heel -
# ball - toe tip) is drawn apart (thicker, darker).
BALL = len(POINTS)
_Q = {**_P, "l_ball": BALL, "r_ball": BALL + 1}
_BONES = tuple((_Q[a], _Q[b]) for a, b in (
    ("pelvis", "l_hip"), ("pelvis", "r_hip"),
    ("l_hip", "l_knee"), ("l_knee", "l_ankle"), ("l_ankle", "l_heel"), ("l_ankle", "l_ball"),
    ("r_hip", "r_knee"), ("r_knee", "r_ankle"), ("r_ankle", "r_heel"), ("r_ankle", "r_ball"),
))
_SOLES = tuple((_Q[a], _Q[b]) for a, b in (("l_heel", "l_ball"), ("l_ball", "l_toe"),
                                           ("r_heel", "r_ball"), ("r_ball", "r_toe")))
LEFT_RGB = np.array([0, 70, 255], dtype=np.uint8)
RIGHT_RGB = np.array([255, 80, 0], dtype=np.uint8)
PELVIS_RGB = np.array([20, 20, 20], dtype=np.uint8)
# The figure is lower-body only (H-Anim LOA 1); a short trunk stub keeps it readable from afar.
TRUNK_M = 0.35


def check_points(positions_m: object) -> np.ndarray:
    """``positions_m`` as a finite (11, 3) float64 array, or ValueError naming the problem."""
    p = np.asarray(positions_m, dtype=np.float64)
    if p.shape != (len(POINTS), 3):
        raise ValueError(f"skeleton points: expected shape (11, 3), got {p.shape}")
    if not np.isfinite(p).all():
        raise ValueError("skeleton points: not all finite")
    return p


def ball_points(positions_m: object, *, body: Body | None = None) -> np.ndarray:
    """The ball of each foot (..., 2, 3) (left, right) from points (..., 11, 3), metres.

    The rear foot is rigid and level sideways (footfall.core.skeleton): in the foot's vertical
    plane the ankle is at (heel_m, ankle_height_m) from the heel turned by the foot's pitch, and
    the ball at (heel_m + ball_m, 0).  The pitch comes from ankle - heel, the plane's forward
    axis from heel to toe tip, the size from |ankle - heel| (so any body scaled from ``body``,
    default ``Body()``, is drawn exactly; the toe angle needs no separate input).  Exact while
    the toe tip is ahead of the heel (a rear foot pitched less than about 80 deg either way; the
    ankle's limits keep it within 40).
    """
    b = Body() if body is None else body
    p = np.asarray(positions_m, dtype=np.float64)
    out = np.empty(p.shape[:-2] + (2, 3))
    rest = np.hypot(b.heel_m, b.ankle_height_m)
    for leg, (ankle, heel, toe) in enumerate(((3, 4, 5), (8, 9, 10))):
        a, h = p[..., ankle, :], p[..., heel, :]
        ahead = p[..., toe, :2] - h[..., :2]
        norm = np.linalg.norm(ahead, axis=-1, keepdims=True)
        f = np.where(norm > 1e-9, ahead / np.maximum(norm, 1e-12), [1.0, 0.0])
        v = a - h
        u, w = (v[..., :2] * f).sum(axis=-1), v[..., 2]
        pitch = np.arctan2(w, u) - np.arctan2(b.ankle_height_m, b.heel_m)
        reach = np.hypot(u, w) / rest * (b.heel_m + b.ball_m)
        out[..., leg, :2] = h[..., :2] + (reach * np.cos(pitch))[..., None] * f
        out[..., leg, 2] = h[..., 2] + reach * np.sin(pitch)
    return out


def _with_balls(positions_m: np.ndarray) -> np.ndarray:
    p = check_points(positions_m)
    return np.concatenate([p, ball_points(p)])


def bone_segments(positions_m: np.ndarray) -> np.ndarray:
    """Leg bones plus the trunk stub of one frame: (11, 2, 3) float32, metres."""
    p = _with_balls(positions_m)
    segs = np.empty((len(_BONES) + 1, 2, 3), dtype=np.float32)
    idx = np.array(_BONES)
    segs[:-1, 0] = p[idx[:, 0]]
    segs[:-1, 1] = p[idx[:, 1]]
    segs[-1, 0] = p[_P["pelvis"]]
    segs[-1, 1] = p[_P["pelvis"]] + (0.0, 0.0, TRUNK_M)
    return segs


def bone_colors() -> np.ndarray:
    """Per-vertex colours matching ``bone_segments``: (11, 2, 3) uint8 (left blue, right orange)."""
    colors = np.empty((len(_BONES) + 1, 2, 3), dtype=np.uint8)
    for k, (a, b) in enumerate(_BONES):
        name = POINTS[b] if b < BALL else "lr"[b - BALL] + "_ball"
        colors[k] = LEFT_RGB if name.startswith("l_") else RIGHT_RGB
    colors[:2] = PELVIS_RGB
    colors[-1] = PELVIS_RGB
    return colors


def sole_segments(positions_m: np.ndarray) -> np.ndarray:
    """The sole of each foot, heel - ball and ball - toe tip: (4, 2, 3) float32, metres (left
    heel-ball, left ball-toe, right heel-ball, right ball-toe)."""
    p = _with_balls(positions_m)
    return np.stack([p[[h, t]] for h, t in _SOLES]).astype(np.float32)


def foot_outline_mesh(*, heel_m: float = 0.045, toe_m: float = 0.22,
                      width_m: float = 0.09) -> tuple[np.ndarray, np.ndarray]:
    """A flat foot-shaped marker in the foot frame (x forward from the ankle, z up).

    Returns (vertices (n, 3) float32 m, faces (m, 3) uint32): a triangle fan of a sole outline,
    narrow at the heel and widest at the ball, spanning x in [-heel_m, toe_m].
    """
    # Outline as (x fraction of length from heel, half-width fraction) pairs.
    prof = np.array([(0.0, 0.30), (0.08, 0.42), (0.25, 0.40), (0.55, 0.46), (0.75, 0.50),
                     (0.90, 0.42), (1.0, 0.20)])
    length = heel_m + toe_m
    xs = -heel_m + prof[:, 0] * length
    hw = prof[:, 1] * width_m
    right = np.stack([xs, -hw, np.zeros_like(xs)], axis=1)
    left = np.stack([xs[::-1], hw[::-1], np.zeros_like(xs)], axis=1)
    ring = np.concatenate([right, left])
    centre = np.array([[(toe_m - heel_m) / 2.0, 0.0, 0.0]])
    verts = np.concatenate([centre, ring]).astype(np.float32)
    n = len(ring)
    faces = np.array([(0, 1 + i, 1 + (i + 1) % n) for i in range(n)], dtype=np.uint32)
    return verts, faces


def quat_wxyz_from_yaw_pitch(yaw_rad: np.ndarray, pitch_rad: np.ndarray) -> np.ndarray:
    """Rotation yaw about z then toe-up pitch about the foot's y: (n, 4) float64 wxyz.

    Toe up (+pitch) is a rotation of -pitch about +y (which would tip +x down).
    """
    yaw = np.asarray(yaw_rad, dtype=np.float64)
    pitch = -np.asarray(pitch_rad, dtype=np.float64)
    cy, sy = np.cos(yaw / 2), np.sin(yaw / 2)
    cp, sp = np.cos(pitch / 2), np.sin(pitch / 2)
    # q_yaw (cy, 0, 0, sy) * q_pitch (cp, 0, sp, 0)
    return np.stack([cy * cp, -sy * sp, cy * sp, sy * cp], axis=-1)


# Viridis at five stops, cut at 85 %: readable for colour-blind readers, and the pale yellow
# end that vanishes on the sand-coloured ground is left out.
_VIRIDIS = np.array([(68, 1, 84), (59, 82, 139), (33, 145, 140), (94, 201, 98), (170, 220, 50)],
                    dtype=np.float64)


ENERGY_SPAN_J_PER_KG = 2.0   # colour scale: the cheapest step .. at least this much dearer


def energy_colors(energy_j_per_kg: np.ndarray, *, lo: float | None = None,
                  hi: float | None = None) -> np.ndarray:
    """Colour per step, low energy dark purple to high energy yellow-green: (n, 3) uint8.

    By default the scale starts at the plan's cheapest step and spans at least
    ``ENERGY_SPAN_J_PER_KG``, so a flat walk's near-equal steps share one colour instead of
    having tiny differences stretched over the whole scale.
    """
    e = np.asarray(energy_j_per_kg, dtype=np.float64).reshape(-1)
    if e.size == 0:
        return np.zeros((0, 3), dtype=np.uint8)
    lo = float(np.nanmin(e)) if lo is None else lo
    hi = max(float(np.nanmax(e)), lo + ENERGY_SPAN_J_PER_KG) if hi is None else hi
    u = np.zeros_like(e) if hi - lo <= 1e-12 else np.clip((e - lo) / (hi - lo), 0.0, 1.0)
    u = np.nan_to_num(u, nan=0.0) * (len(_VIRIDIS) - 1)
    k = np.minimum(u.astype(int), len(_VIRIDIS) - 2)
    f = (u - k)[:, None]
    return np.round(_VIRIDIS[k] * (1 - f) + _VIRIDIS[k + 1] * f).astype(np.uint8)


def bezier_sz(control_points_sz: np.ndarray, samples: int = 16) -> np.ndarray:
    """Cubic Bezier (paper §5.2) sampled at ``samples`` parameters: (samples, 2) (s, z) metres."""
    c = np.asarray(control_points_sz, dtype=np.float64)
    if c.shape != (4, 2):
        raise ValueError(f"swing control points: expected shape (4, 2), got {c.shape}")
    t = np.linspace(0.0, 1.0, samples)[:, None]
    return ((1 - t) ** 3 * c[0] + 3 * (1 - t) ** 2 * t * c[1] + 3 * (1 - t) * t ** 2 * c[2]
            + t ** 3 * c[3])


def swing_curve_world(control_points_sz: np.ndarray, *, landing_xy: np.ndarray,
                      yaw_rad: float, samples: int = 16) -> np.ndarray:
    """The swing ankle's Bezier placed in the world: (samples, 3) metres.

    The planner's curve lives in the sagittal (s, z) plane; the viewer places it on the straight
    line that ends at the landing ankle with the landing heading (exact on straight paths, a
    close picture on the gently split turns of paper §5.4).
    """
    sz = bezier_sz(control_points_sz, samples)
    back_m = sz[-1, 0] - sz[:, 0]
    d = np.array([np.cos(yaw_rad), np.sin(yaw_rad)])
    xy = np.asarray(landing_xy, dtype=np.float64)[None, :] - back_m[:, None] * d[None, :]
    return np.column_stack([xy, sz[:, 1]])


def polyline_segments(points: np.ndarray) -> np.ndarray:
    """(n, 3) polyline to (n - 1, 2, 3) float32 line segments."""
    p = np.asarray(points, dtype=np.float32)
    if p.ndim != 2 or p.shape[1] != 3 or len(p) < 2:
        return np.zeros((0, 2, 3), dtype=np.float32)
    return np.stack([p[:-1], p[1:]], axis=1)


def ray_mesh_hit(origin: np.ndarray, direction: np.ndarray, vertices: np.ndarray,
                 faces: np.ndarray) -> np.ndarray | None:
    """Nearest intersection of a ray with a triangle mesh (Moller-Trumbore, vectorised).

    origin, direction: (3,); vertices (n, 3) metres; faces (m, 3) int. Returns (3,) or None.
    """
    o = np.asarray(origin, dtype=np.float64)
    d = np.asarray(direction, dtype=np.float64)
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    if f.size == 0 or not np.isfinite(o).all() or not np.isfinite(d).all():
        return None
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    e1, e2 = b - a, c - a
    pvec = np.cross(d, e2)
    det = np.einsum("ij,ij->i", e1, pvec)
    ok = np.abs(det) > 1e-12
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    tvec = o - a
    u = np.einsum("ij,ij->i", tvec, pvec) * inv
    qvec = np.cross(tvec, e1)
    w = (qvec @ d) * inv
    t = np.einsum("ij,ij->i", e2, qvec) * inv
    hit = ok & (u >= 0) & (w >= 0) & (u + w <= 1) & (t > 0)
    if not hit.any():
        return None
    t_best = float(np.min(t[hit]))
    return o + t_best * d


def ribbon_mesh(path_xy: np.ndarray, heights_z: np.ndarray, *,
                width_m: float = 1.2) -> tuple[np.ndarray, np.ndarray]:
    """A strip of ground along a sampled path, for when no terrain mesh is known.

    path_xy (n, 2) and heights_z (n,) metres, n >= 2. Returns (vertices (2n, 3), faces (2n-2, 3)).
    """
    xy = np.asarray(path_xy, dtype=np.float64)
    z = np.asarray(heights_z, dtype=np.float64)
    tangent = np.gradient(xy, axis=0)
    norm = np.linalg.norm(tangent, axis=1, keepdims=True)
    tangent = tangent / np.where(norm > 1e-12, norm, 1.0)
    normal = np.column_stack([-tangent[:, 1], tangent[:, 0]]) * (width_m / 2)
    left = np.column_stack([xy + normal, z])
    right = np.column_stack([xy - normal, z])
    verts = np.empty((2 * len(xy), 3))
    verts[0::2], verts[1::2] = left, right
    n = len(xy)
    faces = [(2 * i, 2 * i + 1, 2 * i + 2) for i in range(n - 1)]
    faces += [(2 * i + 1, 2 * i + 3, 2 * i + 2) for i in range(n - 1)]
    return verts.astype(np.float32), np.array(faces, dtype=np.uint32)


def srgb_to_linear_u8(rgb: np.ndarray) -> np.ndarray:
    """sRGB colours (n, 3) uint8 to linear-light uint8.

    viser 1.1.1 treats per-instance colours of batched meshes as linear (single meshes as sRGB),
    so without this a dark purple marker renders a light magenta; see docs/viewer.md.
    """
    c = np.asarray(rgb, dtype=np.float64) / 255.0
    lin = np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)
    return np.round(lin * 255.0).astype(np.uint8)
