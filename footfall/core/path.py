"""The walking path in the horizontal plane: a polyline of xy waypoints, parameterised by arc length.

The ground profile is taken along this path (paper §5.4): s in the profile is arc length here.
"""

from __future__ import annotations

import numpy as np


class Path2D:
    """``waypoints_xy``: (m, 2) float64 metres, m >= 2, no zero-length legs."""

    __slots__ = ("waypoints_xy", "cumulative_s_m", "_headings")

    def __init__(self, waypoints_xy: object) -> None:
        w = np.asarray(waypoints_xy, dtype=np.float64)
        if w.ndim != 2 or w.shape[1] != 2 or len(w) < 2:
            raise ValueError(f"path: expected (m >= 2, 2) xy waypoints, got shape {w.shape}")
        if not np.isfinite(w).all():
            raise ValueError("path: waypoints must be finite")
        legs = np.diff(w, axis=0)
        lengths = np.hypot(legs[:, 0], legs[:, 1])
        if (lengths <= 1e-9).any():
            i = int(np.argmax(lengths <= 1e-9))
            raise ValueError(f"path: waypoints {i} and {i + 1} coincide")
        w.setflags(write=False)
        self.waypoints_xy = w
        self.cumulative_s_m = np.concatenate([[0.0], np.cumsum(lengths)])
        self._headings = np.arctan2(legs[:, 1], legs[:, 0])

    @classmethod
    def straight(cls, length_m: float, *, heading_rad: float = 0.0) -> "Path2D":
        """A straight path from the origin."""
        end = length_m * np.array([np.cos(heading_rad), np.sin(heading_rad)])
        return cls(np.array([[0.0, 0.0], end]))

    @property
    def length_m(self) -> float:
        return float(self.cumulative_s_m[-1])

    def _leg(self, s: np.ndarray) -> np.ndarray:
        return np.clip(np.searchsorted(self.cumulative_s_m, s, side="right") - 1, 0, len(self._headings) - 1)

    def point_at(self, s_m: object) -> np.ndarray:
        """xy at arc length ``s_m`` (shape (..., 2)); beyond the ends the end legs extend."""
        s = np.asarray(s_m, dtype=np.float64)
        i = self._leg(s)
        d = s - self.cumulative_s_m[i]
        h = self._headings[i]
        base = self.waypoints_xy[i]
        return base + np.stack([np.cos(h) * d, np.sin(h) * d], axis=-1)

    def heading_at(self, s_m: object) -> np.ndarray:
        """Tangent heading (rad, from +x, counter-clockwise) of the leg containing ``s_m``."""
        return self._headings[self._leg(np.asarray(s_m, dtype=np.float64))]

    def corner_s_m(self) -> np.ndarray:
        """Arc lengths of the interior waypoints, where the heading changes."""
        return self.cumulative_s_m[1:-1].copy()

    def heading_changes_rad(self) -> np.ndarray:
        """Signed heading change at each interior waypoint, wrapped to (-pi, pi]."""
        d = np.diff(self._headings)
        return (d + np.pi) % (2 * np.pi) - np.pi
