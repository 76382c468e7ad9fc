"""Foot placements on a curved path (paper §5.4; reconstruction.md §7).

The planner works on the profile along the path's arc length s.  Here each placement (an ankle
at ``s`` of the left or right foot) is mapped back onto the path's xy polyline: the ankle sits
``hip_width_m / 2`` to the left or right of the path, the foot heading follows the tangent, and
a heading change above ``threshold_rad`` is split into several rotations over consecutive steps
(paper: "the system will divide the rotation into several smaller ones"; a 180 degree turn takes
four rotations on both feet, Fig. 8).  Each foot turns by at most the threshold per step, and
never by more than the threshold relative to the other (planted) foot, so the feet rotate
alternately.  A placement's pose never changes while the foot is planted: no slide, no twist.
"""

from __future__ import annotations

import math

import numpy as np

from footfall.core.path import Path2D


def wrap_rad(angle_rad: object) -> np.ndarray:
    """Angles wrapped to (-pi, pi]."""
    a = np.asarray(angle_rad, dtype=np.float64)
    return np.pi - (np.pi - a) % (2.0 * np.pi)


def placement_yaws_rad(path: Path2D, s_m: object, side: object, *, threshold_rad: float = math.radians(45.0),
                       known_rad: object = ()) -> np.ndarray:
    """Unwrapped heading (rad) of each placement, in walking order.

    ``s_m``: (m,) ankle arc lengths; ``side``: (m,) +1 left / -1 right.  The first two entries are
    the initial stance (both feet, taken as already aligned with the path).  ``known_rad``: the
    headings of the first k placements, already computed by this function (a growing walk: they
    never change, so only the rest is computed).  Returns (m,).
    """
    s = np.asarray(s_m, dtype=np.float64)
    sides = np.asarray(side)
    k0 = len(known_rad)
    yaws = np.empty(len(s))
    yaws[:k0] = known_rad
    target = np.zeros(len(s))
    target[k0:] = path.heading_at(s[k0:])
    out = yaws.tolist()
    tgt = target.tolist()
    foot_of = [int(f) for f in sides.tolist()]
    last = {foot_of[k]: out[k] for k in range(k0)}      # side -> the foot's current yaw
    two_pi = 2.0 * math.pi
    for k in range(k0, len(s)):                # sequential by nature: each yaw depends on the last
        foot = foot_of[k]
        # (wrap_rad on Python floats: the same fmod-based remainder, bit for bit, without numpy's
        # cost per scalar call)
        if k < 2 or foot not in last:
            prev = out[k - 1] if k > 0 else tgt[0]
            out[k] = prev + (math.pi - (math.pi - (tgt[k] - prev)) % two_pi)
            last[foot] = out[k]
            continue
        own, other = last[foot], last[-foot]
        want = own + (math.pi - (math.pi - (tgt[k] - own)) % two_pi)
        lo = max(own - threshold_rad, other - threshold_rad)
        hi = min(own + threshold_rad, other + threshold_rad)
        out[k] = min(max(want, lo), hi) if lo <= hi else other
        last[foot] = out[k]
    return np.array(out, dtype=np.float64)


def placement_xy(path: Path2D, s_m: object, side: object) -> np.ndarray:
    """World xy (m, 2) of ankles at ``s_m``, offset half the hip width left/right of the path.

    The offset is perpendicular to the path tangent at s (``hip_half_m`` is applied by the
    caller through ``side`` already scaled: ``side`` = +-hip_width/2).
    """
    s = np.asarray(s_m, dtype=np.float64)
    h = path.heading_at(s)
    normal = np.stack([-np.sin(h), np.cos(h)], axis=-1)
    return path.point_at(s) + np.asarray(side, dtype=np.float64)[..., None] * normal


def yaw_steps_rad(yaws_rad: np.ndarray, side: np.ndarray) -> np.ndarray:
    """Rotation of each placement relative to the same foot's previous one (0 for the first two)."""
    out = np.zeros(len(yaws_rad))
    last = {}
    for k, foot in enumerate(np.asarray(side).tolist()):
        if foot in last:
            out[k] = yaws_rad[k] - last[foot]
        last[foot] = yaws_rad[k]
    return out
