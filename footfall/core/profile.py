"""The 2-D ground profile along a path: arc length s (m) -> height z (m), with vertical risers.

A profile is a polyline of vertices ``(s, z)`` with ``s`` non-decreasing; two consecutive
vertices with the same ``s`` are an exact vertical riser (paper §3: "the locations where height
changes along a given path").  The solid ground is everything below the polyline.
"""

from __future__ import annotations

import numpy as np


def check_polyline(vertices_sz: object, *, what: str = "profile") -> np.ndarray:
    """Validate and normalise a polyline: (n, 2) float64, n >= 2, finite, s non-decreasing.

    Raises ``ValueError`` naming the first bad vertex.
    """
    arr = np.asarray(vertices_sz, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 2 or arr.shape[0] < 2:
        raise ValueError(f"{what}: expected (n >= 2, 2) [s, z] points, got shape {arr.shape}")
    bad = ~np.isfinite(arr).all(axis=1)
    if bad.any():
        raise ValueError(f"{what}: point {int(np.argmax(bad))} is not finite: {arr[bad][0].tolist()}")
    ds = np.diff(arr[:, 0])
    if (ds < 0).any():
        i = int(np.argmax(ds < 0)) + 1
        raise ValueError(f"{what}: s decreases at point {i} ({arr[i - 1, 0]} -> {arr[i, 0]})")
    if arr[-1, 0] <= arr[0, 0]:
        raise ValueError(f"{what}: the profile has no horizontal extent")
    for i in range(len(arr) - 2):
        if ds[i] == 0.0 and ds[i + 1] == 0.0:
            raise ValueError(f"{what}: three points share s = {arr[i, 0]} (merge the riser)")
    if ds[0] == 0.0 or ds[-1] == 0.0:
        raise ValueError(f"{what}: a profile must not start or end with a vertical riser")
    return arr


class GroundProfile:
    """Ground height along a path.

    ``vertices_sz``: (n, 2) float64, metres.  Immutable after construction.
    """

    __slots__ = ("vertices_sz", "_s", "_z")

    def __init__(self, vertices_sz: object) -> None:
        arr = check_polyline(vertices_sz)
        arr.setflags(write=False)
        self.vertices_sz = arr
        self._s = arr[:, 0]
        self._z = arr[:, 1]

    @property
    def s_min_m(self) -> float:
        return float(self._s[0])

    @property
    def s_max_m(self) -> float:
        return float(self._s[-1])

    def segments(self) -> tuple[np.ndarray, np.ndarray]:
        """Start and end points of every edge (risers included): two (n-1, 2) arrays."""
        return self.vertices_sz[:-1], self.vertices_sz[1:]

    def risers(self) -> np.ndarray:
        """(k, 3) rows ``[s, z_before, z_after]`` of the vertical risers, in walking order."""
        idx = np.nonzero(np.diff(self._s) == 0.0)[0]
        return np.column_stack([self._s[idx], self._z[idx], self._z[idx + 1]])

    def height_at(self, s_m: object) -> np.ndarray:
        """Ground height at ``s_m`` (any shape), right-continuous at risers (the height just after).

        Outside the profile the end heights extend flat.
        """
        s = np.asarray(s_m, dtype=np.float64)
        sv, zv = self._s, self._z
        i = np.clip(np.searchsorted(sv, s, side="right") - 1, 0, len(sv) - 2)
        s0, s1, z0, z1 = sv[i], sv[i + 1], zv[i], zv[i + 1]
        width = s1 - s0
        with np.errstate(invalid="ignore", divide="ignore"):
            t = np.where(width > 0.0, (s - s0) / np.where(width > 0.0, width, 1.0), 1.0)
        z = z0 + np.clip(t, 0.0, 1.0) * (z1 - z0)
        z = np.where(s < sv[0], zv[0], z)
        return np.where(s >= sv[-1], zv[-1], z)

    def height_max_at(self, s_m: object) -> np.ndarray:
        """The higher of the left and right limits: the conservative height at a riser."""
        s = np.asarray(s_m, dtype=np.float64)
        left = self.height_at(np.nextafter(s, -np.inf))
        return np.maximum(self.height_at(s), left)

    def penetration_m(self, points_sz: object) -> np.ndarray:
        """How deep each point lies inside the ground (0 when on or above it), metres.

        ``points_sz``: (..., 2).  Depth is the Euclidean distance to the nearest edge of the
        profile for points below it, so a heel touching a riser face has depth 0.
        Returns an array of shape ``points_sz.shape[:-1]``.
        """
        p = np.asarray(points_sz, dtype=np.float64)
        flat = p.reshape(-1, 2)
        below = flat[:, 1] < self.height_at(flat[:, 0]) - 1e-12
        depth = np.zeros(len(flat))
        if below.any():
            q = flat[below][:, None, :]                     # (m, 1, 2)
            a, b = self.segments()                          # (k, 2) each
            ab = (b - a)[None, :, :]
            len2 = np.einsum("mkj,mkj->mk", ab, ab)
            t = np.clip(np.einsum("mkj,mkj->mk", q - a[None], ab) / np.where(len2 > 0, len2, 1.0), 0, 1)
            nearest = a[None] + t[..., None] * ab
            depth[below] = np.sqrt(((q - nearest) ** 2).sum(axis=-1)).min(axis=1)
        return depth.reshape(p.shape[:-1])
