"""How far segments clear the ground profile: the collision test of the swing (paper §5.2).

The paper notes that collision checks between the swing curve and the ground dominate the
planner's run time, so this is vectorised over all segments of all candidate swings and has a
fast path: a conservative bound from a range-maximum table over fixed-width bins of the
profile accepts most segments (swung feet are usually well above the ground) and only the
rest get the exact test.

Clearance of a segment a-b is ``min over s in [lo, hi] of (segment z(s) - ground(s))`` against
the ground dilated sideways by ``dilation_m`` at the profile's vertices (a riser corner keeps
that distance horizontally).  Exact for the polyline ground: the minimum of a linear minus a
piecewise-linear function lies at an end or a vertex.  A vertical segment counts its lower end.
"""

from __future__ import annotations

import numpy as np


class GroundQuery:
    """Precomputed lookups over one profile's vertices ``profile_sz`` (m, 2), metres."""

    __slots__ = ("sv", "zv", "bin_m", "s0", "n_bins", "_table", "_offsets", "_level", "_inv_bin", "risers_s")

    def __init__(self, profile_sz: np.ndarray, *, bin_m: float = 0.02) -> None:
        p = np.asarray(profile_sz, dtype=np.float64)
        self.sv = np.ascontiguousarray(p[:, 0])
        self.zv = np.ascontiguousarray(p[:, 1])
        self.bin_m = float(bin_m)
        self.s0 = float(self.sv[0])
        self.n_bins = max(1, int(np.ceil((self.sv[-1] - self.s0) / self.bin_m)) + 1)
        # max ground over each bin [s0 + i w, s0 + (i+1) w]: its edges and the vertices inside
        edges = self.s0 + self.bin_m * np.arange(self.n_bins + 1)
        z_edges = self.height_at(edges)
        bin_max = np.maximum(z_edges[:-1], z_edges[1:])
        idx = _clip(((self.sv - self.s0) // self.bin_m).astype(np.int64), 0, self.n_bins - 1)
        np.maximum.at(bin_max, idx, self.zv)
        # a vertex exactly on a bin edge also belongs to the bin before it
        on_edge = (np.abs((self.sv - self.s0) - idx * self.bin_m) < 1e-12) & (idx > 0)
        np.maximum.at(bin_max, idx[on_edge] - 1, self.zv[on_edge])
        table = [bin_max]
        width = 1
        while 2 * width <= self.n_bins:
            prev = table[-1]
            table.append(np.maximum(prev[:-width], prev[width:]))
            width *= 2
        self._offsets = np.cumsum([0] + [len(row) for row in table[:-1]]).astype(np.int64)
        self._table = np.concatenate(table)
        spans = np.arange(1, self.n_bins + 1)
        self._level = np.floor(np.log2(spans)).astype(np.int64)        # table level per span - 1
        self._inv_bin = 1.0 / self.bin_m
        self.risers_s = self.sv[:-1][np.diff(self.sv) == 0.0]                # (k,) s of every riser

    def riser_between(self, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        """Is there a riser strictly inside ``(lo, hi)``?  Bool, same shape."""
        r = self.risers_s
        return np.searchsorted(r, hi, side="left") > np.searchsorted(r, lo, side="right")

    def height_at(self, s: np.ndarray) -> np.ndarray:
        """Ground height (right-continuous at risers, flat beyond the ends); shape of ``s``."""
        sv, zv = self.sv, self.zv
        i = _clip(np.searchsorted(sv, s, side="right") - 1, 0, len(sv) - 2)
        s0, s1, z0, z1 = sv[i], sv[i + 1], zv[i], zv[i + 1]
        width = s1 - s0
        t = _clip((s - s0) / np.where(width > 0.0, width, 1.0), 0.0, 1.0)
        return np.where(width > 0.0, z0 + t * (z1 - z0), z1)

    def max_over(self, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        """An upper bound of the ground height over ``[lo, hi]`` (same shapes), from whole bins."""
        top = self.n_bins - 1
        # truncation equals floor wherever the clip to bin 0 does not already apply; queries
        # beyond the ends land in the end bins, whose maxima hold the flat end heights
        i0 = np.minimum(np.maximum(((lo - self.s0) * self._inv_bin).astype(np.int64), 0), top)
        i1 = np.minimum(np.maximum(((hi - self.s0) * self._inv_bin).astype(np.int64), i0), top)
        level = self._level[i1 - i0]
        base = self._offsets[level]
        return np.maximum(self._table[base + i0], self._table[base + i1 + 1 - np.left_shift(1, level)])

    def segments_clear(self, a_sz: np.ndarray, b_sz: np.ndarray, *, margin_m: np.ndarray,
                       dilation_m: np.ndarray) -> np.ndarray:
        """Do segments a-b (..., 2) clear the ground by ``margin_m`` (broadcast to a's leading shape)?

        Bool of shape ``a_sz.shape[:-1]``.  Conservative bound first, exact test for the rest.
        """
        shape = a_sz.shape[:-1]
        a = a_sz.reshape(-1, 2)
        b = b_sz.reshape(-1, 2)
        margin = np.broadcast_to(margin_m, shape).reshape(-1)
        dil = np.broadcast_to(dilation_m, shape).reshape(-1)
        lo = np.minimum(a[:, 0], b[:, 0])
        hi = np.maximum(a[:, 0], b[:, 0])
        low_z = np.minimum(a[:, 1], b[:, 1])
        ok = low_z - self.max_over(lo - dil, hi + dil) >= margin
        rest = np.nonzero(~ok)[0]
        if rest.size:
            ok[rest] = self.clearance_m(a[rest], b[rest], dil[rest]) >= margin[rest]
        return ok.reshape(shape)

    def clearance_m(self, a_sz: np.ndarray, b_sz: np.ndarray, dilation_m: np.ndarray) -> np.ndarray:
        """Exact clearance of segments a-b, (k, 2) each, metres; negative inside the solid."""
        return self.clearance_split(a_sz[:, 0], a_sz[:, 1], b_sz[:, 0], b_sz[:, 1], dilation_m)

    def clearance_split(self, a_s: np.ndarray, a_z: np.ndarray, b_s: np.ndarray, b_z: np.ndarray,
                        dilation_m: np.ndarray) -> np.ndarray:
        """``clearance_m`` with the coordinates as four (k,) arrays."""
        sv, zv = self.sv, self.zv
        lo, hi = np.minimum(a_s, b_s), np.maximum(a_s, b_s)
        ds = b_s - a_s
        steep = np.abs(ds) < 1e-12
        slope = np.where(steep, 0.0, (b_z - a_z) / np.where(steep, 1.0, ds))
        z_low = np.minimum(a_z, b_z)

        def seg_z(s: np.ndarray) -> np.ndarray:
            return np.where(steep, z_low, a_z + (s - a_s) * slope)

        ends = np.empty((2, len(lo)))
        ends[0], ends[1] = lo, hi
        clearance = (seg_z(ends) - self.height_at(ends)).min(axis=0)
        i0 = np.searchsorted(sv, lo - dilation_m, side="left")
        i1 = np.searchsorted(sv, hi + dilation_m, side="right")
        count = i1 - i0
        k = int(count.max()) if count.size else 0
        if k == 0:
            return clearance
        # vertices under each segment, padded per group of similar counts (a dense profile
        # with a few long segments would otherwise pad every row to the longest)
        groups = [np.arange(len(count))] if k <= 8 else _count_groups(count)
        for rows in groups:
            width = int(count[rows].max())
            if width == 0:
                continue
            idx = i0[rows, None] + np.arange(width)
            inside = idx < i1[rows, None]
            idx = np.minimum(idx, len(sv) - 1)
            probe = _clip(sv[idx], lo[rows, None], hi[rows, None])
            zs = np.where(steep[rows, None], z_low[rows, None],
                          a_z[rows, None] + (probe - a_s[rows, None]) * slope[rows, None])
            gap = np.where(inside, zs - zv[idx], np.inf)
            clearance[rows] = np.minimum(clearance[rows], gap.min(axis=1))
        return clearance


def _count_groups(count: np.ndarray) -> list[np.ndarray]:
    """Row indices grouped by the power of two above their vertex count."""
    level = np.ceil(np.log2(np.maximum(count, 1))).astype(np.int64)
    return [np.nonzero(level == g)[0] for g in np.unique(level)]


def _clip(x, lo, hi):
    """``np.clip`` without its Python-level dispatch (a measurable share of a small batch)."""
    return np.minimum(np.maximum(x, lo), hi)
