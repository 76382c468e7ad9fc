"""A terrain mesh seen from straight above: the highest surface under many points at once.

Profiles only ever cast vertical rays, and a vertical ray against a triangle is a 2-D
point-in-triangle test plus a barycentric height.  Binning the triangles on a uniform xy grid
once per mesh turns a batch of rays into a few vectorised numpy operations: about a
millisecond for a 10 m profile, where trimesh's general ray caster (``mesh.ray``, rtree) loops
over rays in Python and takes 10-40 ms.  Results agree with trimesh's to 1e-9 m
(tests/terrain/test_heightfield.py); ``ground_heights(..., backend="trimesh")`` uses trimesh.
"""

from __future__ import annotations

import weakref

import numpy as np
import trimesh

# Barycentric slack, so a ray exactly on an edge shared by two triangles hits one of them.
_EDGE_EPS = 1e-9
_MAX_PAIRS = 20_000_000          # triangle-cell entries; coarser cells beyond this
_MAX_CELLS = 4_000_000


class HeightField:
    """Vertical-ray caster over one mesh's non-vertical triangles.

    ``heights(xy)``: (k, 2) metres -> (k,) height of the highest surface, NaN where none.
    Vertical faces (risers) are skipped: a vertical ray meets them only along an edge, where
    the horizontal faces beside them answer.
    """

    __slots__ = ("_a", "_inv", "_dz", "_za", "_origin", "_cell", "_shape", "_start", "_tri")

    def __init__(self, mesh: trimesh.Trimesh) -> None:
        tri = np.asarray(mesh.triangles, dtype=np.float64)                    # (t, 3, 3)
        e1, e2 = tri[:, 1, :2] - tri[:, 0, :2], tri[:, 2, :2] - tri[:, 0, :2]
        det = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
        keep = np.abs(det) > 1e-14
        tri, e1, e2, det = tri[keep], e1[keep], e2[keep], det[keep]
        self._a = tri[:, 0, :2]
        # Inverse of [e1 e2] (2 x 2) per triangle: (u, v) = inv @ (p - a).
        self._inv = np.stack([np.stack([e2[:, 1], -e2[:, 0]], -1), np.stack([-e1[:, 1], e1[:, 0]], -1)], 1) \
            / det[:, None, None]
        self._za = tri[:, 0, 2]
        self._dz = np.column_stack([tri[:, 1, 2] - tri[:, 0, 2], tri[:, 2, 2] - tri[:, 0, 2]])
        lo, hi = tri[:, :, :2].min(axis=1), tri[:, :, :2].max(axis=1)
        if len(tri) == 0:
            lo = hi = np.zeros((1, 2))
        self._origin = lo.min(axis=0)
        extent = np.maximum(hi.max(axis=0) - self._origin, 1e-9)
        # About one triangle per cell, and no coarser than 10 cm (a spec mesh has few, long
        # triangles whose boxes would otherwise share every cell); coarser again only if the
        # grid or the triangles' boxes would fill too many cells.
        cell = max(min(float(np.sqrt(extent[0] * extent[1] / max(len(tri), 1))), 0.1), 1e-3)
        while True:
            i0 = np.floor((lo - self._origin) / cell).astype(np.int64)
            i1 = np.floor((hi - self._origin) / cell).astype(np.int64)
            span = i1 - i0 + 1
            count = span[:, 0] * span[:, 1]
            cells_total = (np.floor(extent / cell) + 1).prod()
            if count.sum() <= _MAX_PAIRS and cells_total <= _MAX_CELLS:
                break
            cell *= 2.0
        shape = (int(np.floor(extent[0] / cell)) + 1, int(np.floor(extent[1] / cell)) + 1)
        self._cell, self._shape = cell, shape
        # Every (cell, triangle) pair a triangle's box touches, grouped by cell.
        owner = np.repeat(np.arange(len(tri)), count)
        offset = np.arange(int(count.sum())) - np.repeat(np.cumsum(count) - count, count)
        ix = i0[owner, 0] + offset // span[owner, 1]
        iy = i0[owner, 1] + offset % span[owner, 1]
        cells = ix * shape[1] + iy
        order = np.argsort(cells, kind="stable")
        self._tri = owner[order]
        self._start = np.concatenate([[0], np.cumsum(np.bincount(cells, minlength=shape[0] * shape[1]))])

    def heights(self, xy: np.ndarray) -> np.ndarray:
        """Height (m) of the highest surface above each point ``xy`` (k, 2); NaN where none."""
        p = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        out = np.full(len(p), -np.inf)
        ij = np.floor((p - self._origin) / self._cell).astype(np.int64)
        inside = (ij >= 0).all(axis=1) & (ij[:, 0] < self._shape[0]) & (ij[:, 1] < self._shape[1])
        pts = np.nonzero(inside)[0]
        cell = ij[pts, 0] * self._shape[1] + ij[pts, 1]
        first, last = self._start[cell], self._start[cell + 1]
        n = last - first
        point = np.repeat(pts, n)
        tri = self._tri[np.repeat(first, n) + np.arange(int(n.sum())) - np.repeat(np.cumsum(n) - n, n)]
        d = p[point] - self._a[tri]
        uv = np.einsum("kij,kj->ki", self._inv[tri], d)
        hit = (uv >= -_EDGE_EPS).all(axis=1) & (uv.sum(axis=1) <= 1.0 + _EDGE_EPS)
        z = self._za[tri[hit]] + np.einsum("ki,ki->k", uv[hit], self._dz[tri[hit]])
        np.maximum.at(out, point[hit], z)
        out[np.isneginf(out)] = np.nan
        return out


_CACHE: dict[int, tuple[weakref.ref, int, HeightField]] = {}


def height_field(mesh: trimesh.Trimesh) -> HeightField:
    """The ``HeightField`` of ``mesh``, built once and kept while the mesh lives and is unchanged."""
    key, stamp = id(mesh), hash(mesh)        # trimesh's hash follows the vertex and face data
    entry = _CACHE.get(key)
    if entry is not None and entry[0]() is mesh and entry[1] == stamp:
        return entry[2]
    field = HeightField(mesh)
    _CACHE[key] = (weakref.ref(mesh, lambda _ref, k=key: _CACHE.pop(k, None)), stamp, field)
    return field
