"""The ground profile along a path on a terrain mesh, by casting rays straight down (SPEC §1).

Samples every ``sample_m`` along the path give the ground; a jump between two samples steeper
than ``max_slope_deg`` is a riser, located by bisection with more downward rays until the
bracket is below ``riser_tol_m``, and its two heights are read just before and just after it.
So a vertical riser comes back as two vertices with equal s (paper §3: the profile is "the
locations where height changes"), within micrometres, not within a sample.  Runs between risers
are simplified (Ramer-Douglas-Peucker, ``simplify_m``) so that flat ground costs two vertices,
which keeps the planner's collision checks cheap.  Features shorter than one sample (a box
narrower than ``sample_m``) can be missed; that is the resolution of the method.
"""

from __future__ import annotations

import logging

import numpy as np
import trimesh

from footfall.core.path import Path2D
from footfall.core.profile import GroundProfile
from footfall.errors import InfeasibleError
from footfall.terrain.heightfield import height_field

log = logging.getLogger(__name__)


def ground_heights(mesh: trimesh.Trimesh, xy: np.ndarray, *, backend: str = "heightfield") -> np.ndarray:
    """Height (m) of the highest surface of ``mesh`` above each point ``xy`` (k, 2); NaN = none.

    ``backend``: ``"heightfield"`` (default; vertical rays as vectorised point-in-triangle
    tests on a grid built once per mesh, ``footfall.terrain.heightfield``) or ``"trimesh"``
    (``mesh.ray``, rtree; the reference the tests compare with).  With trimesh, a ray exactly
    on a shared edge can slip between two triangles in floating point, so misses are cast
    again a micrometre aside before they count as no ground.
    """
    xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    if backend == "heightfield":
        return height_field(mesh).heights(xy)
    if backend != "trimesh":
        raise ValueError(f"backend must be 'heightfield' or 'trimesh', got {backend!r}")
    z = _cast_down(mesh, xy)
    for nudge in ((1e-6, 1e-6), (-1e-6, -1e-6)):
        miss = np.isnan(z)
        if not miss.any():
            break
        z[miss] = _cast_down(mesh, xy[miss] + np.array(nudge))
    return z


def _cast_down(mesh: trimesh.Trimesh, xy: np.ndarray) -> np.ndarray:
    if len(xy) == 0:
        return np.zeros(0)
    z_top = float(mesh.bounds[1, 2]) + 1.0
    origins = np.column_stack([xy, np.full(len(xy), z_top)])
    directions = np.tile([0.0, 0.0, -1.0], (len(xy), 1))
    locations, index_ray, _ = mesh.ray.intersects_location(origins, directions, multiple_hits=False)
    z = np.full(len(xy), -np.inf)
    if len(index_ray):
        np.maximum.at(z, index_ray, locations[:, 2])   # the highest hit is the ground
    z[np.isneginf(z)] = np.nan
    return z


def _rdp_keep(points: np.ndarray, tol: float) -> np.ndarray:
    """Boolean mask of the vertices Ramer-Douglas-Peucker keeps in ``points`` (n, 2)."""
    keep = np.zeros(len(points), dtype=bool)
    keep[0] = keep[-1] = True
    stack = [(0, len(points) - 1)]
    while stack:
        a, b = stack.pop()
        if b - a < 2:
            continue
        p0, p1 = points[a], points[b]
        d = p1 - p0
        seg = points[a + 1:b] - p0
        # Vertical distance to the chord: the error that matters for a height profile.
        dist = np.abs(seg[:, 1] - (seg[:, 0] / d[0]) * d[1]) if d[0] > 0 else np.abs(seg[:, 1])
        k = int(np.argmax(dist))
        if dist[k] > tol:
            m = a + 1 + k
            keep[m] = True
            stack += [(a, m), (m, b)]
    return keep


def profile_from_mesh(mesh: trimesh.Trimesh, path: Path2D, *, sample_m: float = 0.01,
                      s_range_m: tuple[float, float] | None = None, max_slope_deg: float = 45.0,
                      min_riser_m: float = 0.002, riser_tol_m: float = 1e-5,
                      simplify_m: float = 0.001, backend: str = "heightfield") -> GroundProfile:
    """The ground along ``path`` on ``mesh``, as a ``GroundProfile`` with exact vertical risers.

    ``s_range_m``: the arc-length interval to sample (default the whole path); s in the result
    is arc length along ``path``.  The two end samples are taken 0.5 mm inside the interval (a
    ray exactly on a mesh's edge may miss) and reported at its ends.  A jump of height steeper
    than ``max_slope_deg`` between neighbouring samples and at least ``min_riser_m`` high becomes
    a riser.  ``backend`` as in ``ground_heights``.  Raises ``InfeasibleError`` naming s and xy
    when the path leaves the terrain.
    """
    s0, s1 = (0.0, path.length_m) if s_range_m is None else (float(s_range_m[0]), float(s_range_m[1]))
    if not (np.isfinite(s0) and np.isfinite(s1) and s1 > s0):
        raise ValueError(f"s_range_m must be an increasing pair, got {s_range_m!r}")
    if not sample_m > 0.0:
        raise ValueError(f"sample_m must be > 0, got {sample_m!r}")
    n = max(2, int(np.ceil((s1 - s0) / sample_m)) + 1)
    s = np.linspace(s0, s1, n)
    inset = min(5e-4, (s1 - s0) / 4)
    s_cast = s.copy()
    s_cast[0] += inset
    s_cast[-1] -= inset
    z = ground_heights(mesh, path.point_at(s_cast), backend=backend)
    missing = np.isnan(z)
    if missing.any():
        k = int(np.argmax(missing))
        x, y = path.point_at(s_cast[k])
        raise InfeasibleError(f"the path leaves the terrain at s = {s_cast[k]:.3f} m (x = {x:.3f}, y = {y:.3f} m): "
                              f"no ground below ({int(missing.sum())} of {n} samples off the mesh)")

    jump = np.abs(np.diff(z)) > np.maximum(np.diff(s) * np.tan(np.radians(max_slope_deg)), min_riser_m)
    idx = np.nonzero(jump)[0]
    risers = _locate_risers(mesh, path, s, z, idx, tol_m=riser_tol_m, min_riser_m=min_riser_m, backend=backend)

    # Assemble: samples, with each riser's two vertices inserted inside its interval.
    pieces_s, pieces_z, is_riser_vertex = [s], [z], [np.zeros(n, dtype=bool)]
    for s_r, z_before, z_after, real in risers:
        if real:
            pieces_s.append(np.array([s_r, s_r]))
            pieces_z.append(np.array([z_before, z_after]))
            is_riser_vertex.append(np.ones(2, dtype=bool))
        else:                          # a steep ramp, not a step: one more vertex on it
            pieces_s.append(np.array([s_r]))
            pieces_z.append(np.array([0.5 * (z_before + z_after)]))
            is_riser_vertex.append(np.zeros(1, dtype=bool))
    all_s = np.concatenate(pieces_s)
    all_z = np.concatenate(pieces_z)
    pinned = np.concatenate(is_riser_vertex)
    # Within a riser, keep the before-height first: sort by s, then by insertion order.
    order = np.lexsort((np.arange(len(all_s)), all_s))
    pts = np.column_stack([all_s[order], all_z[order]])
    pinned = pinned[order]
    return GroundProfile(_simplify(pts, pinned, simplify_m))


def _locate_risers(mesh: trimesh.Trimesh, path: Path2D, s: np.ndarray, z: np.ndarray, idx: np.ndarray,
                   *, tol_m: float, min_riser_m: float, backend: str) -> list[tuple[float, float, float, bool]]:
    """Bisect every jump interval ``[s[i], s[i+1]]`` (all at once, one ray batch per halving).

    Returns ``(s_riser, z_before, z_after, is_real_riser)`` per interval.
    """
    if len(idx) == 0:
        return []
    lo, hi = s[idx].copy(), s[idx + 1].copy()
    z_lo, z_hi = z[idx].copy(), z[idx + 1].copy()
    while (hi - lo).max() > tol_m:
        mid = 0.5 * (lo + hi)
        z_mid = ground_heights(mesh, path.point_at(mid), backend=backend)
        z_mid = np.where(np.isnan(z_mid), 0.5 * (z_lo + z_hi), z_mid)
        # The step lies on the side whose end height z_mid is farther from.
        step_after = np.abs(z_mid - z_lo) < np.abs(z_hi - z_mid)
        lo = np.where(step_after, mid, lo)
        z_lo = np.where(step_after, z_mid, z_lo)
        hi = np.where(step_after, hi, mid)
        z_hi = np.where(step_after, z_hi, z_mid)
    s_r = 0.5 * (lo + hi)
    # Heights just beside the riser, so slopes that meet it are read at the riser, not a sample away.
    eps = np.minimum(tol_m, 0.5 * (hi - lo) + 1e-7)
    z_before = ground_heights(mesh, path.point_at(lo - eps), backend=backend)
    z_after = ground_heights(mesh, path.point_at(hi + eps), backend=backend)
    z_before = np.where(np.isnan(z_before), z_lo, z_before)
    z_after = np.where(np.isnan(z_after), z_hi, z_after)
    real = np.abs(z_after - z_before) >= min_riser_m
    log.debug("located %d risers (%d steep ramps)", int(real.sum()), int((~real).sum()))
    return list(zip(s_r.tolist(), z_before.tolist(), z_after.tolist(), real.tolist()))


def _simplify(pts: np.ndarray, pinned: np.ndarray, tol: float) -> np.ndarray:
    """RDP on each run between riser vertices; riser vertices always stay."""
    keep = pinned.copy()
    keep[0] = keep[-1] = True
    breaks = np.concatenate([[0], np.nonzero(pinned)[0], [len(pts) - 1]])
    for a, b in zip(breaks[:-1], breaks[1:]):
        if b - a >= 2:
            keep[a:b + 1] |= _rdp_keep(pts[a:b + 1], tol)
    out = pts[keep]
    # Drop exact duplicates a riser landing on a sample can leave.
    dup = np.concatenate([[False], (np.diff(out, axis=0) == 0.0).all(axis=1)])
    return out[~dup]
