"""The compiled per-sample pieces (gait_jit_parts.py) against the functions they reproduce."""

from __future__ import annotations

import numpy as np
from numba import njit

from footfall.core import gait_eval
from footfall.core.gait import GaitParams
from footfall.core.gait_jit_parts import (ease, height_at, height_max_at, leg_ik0, logaddexp0, path_xy,
                                          sole_lift)
from footfall.core.gait_keys import EASE_LINEAR, EASE_OUT, EASE_SMOOTH
from footfall.core.gait_ref import _ease, _sole_lift_m
from footfall.core.ik import leg_ik
from footfall.core.path import Path2D
from footfall.core.profile import GroundProfile
from test_gait_support import BODY


@njit(cache=True)
def _heights(prof, lo, hi, s):
    out = np.empty((len(s), 2))
    for i in range(len(s)):
        out[i, 0] = height_at(prof, lo, hi, s[i])
        out[i, 1] = height_max_at(prof, lo, hi, s[i])[0]
    return out


@njit(cache=True)
def _lifts(prof, lo, hi, heel, toe):
    out = np.empty(len(heel))
    for i in range(len(heel)):
        out[i] = sole_lift(prof, lo, hi, heel[i, 0], heel[i, 1], toe[i, 0], toe[i, 1])
    return out


@njit(cache=True)
def _points(pth, lo, n, arc):
    out = np.empty((len(arc), 2))
    for i in range(len(arc)):
        out[i, 0], out[i, 1] = path_xy(pth, lo, n, arc[i])
    return out


@njit(cache=True)
def _scalar_fns(x, d_u, d_n, kinds, kc):
    out = np.empty((len(x), 4))
    for i in range(len(x)):
        out[i, 0] = logaddexp0(x[i])
        out[i, 1], out[i, 2] = leg_ik0(d_u[i], d_n[i], kc)
        out[i, 3] = ease(abs(x[i]) % 1.0, kinds[i])
    return out


def _profile(rng: np.random.Generator) -> GroundProfile:
    """Level runs, slopes and vertical risers, with vertices on a 5 cm grid."""
    s, z, pts = -0.5, 0.0, [[-1.0, 0.0], [-0.5, 0.0]]
    for _ in range(12):
        kind = rng.integers(3)
        if kind == 2:
            z += float(rng.choice([-0.17, 0.15, 0.2]))         # a riser: same s twice
            pts.append([s, z])
        s += 0.05 * int(rng.integers(2, 10))
        z += 0.0 if kind != 1 else float(rng.uniform(-0.2, 0.2))
        pts.append([s, z])
    return GroundProfile(pts)


def test_profile_look_ups_equal_ground_profile_with_points_on_vertices_and_risers():
    rng = np.random.default_rng(5)
    for _ in range(12):
        profile = _profile(rng)
        other = _profile(rng)                                  # a second agent's profile before it
        v = np.concatenate([other.vertices_sz, profile.vertices_sz])
        lo, hi = len(other.vertices_sz), len(v)
        # (the compiled max of the two limits skips the left one on level and rising segments:
        # points just either side of every vertex and dense ones along the slopes check that)
        s = np.concatenate([rng.uniform(profile.s_min_m - 1, profile.s_max_m + 1, 3000), profile.vertices_sz[:, 0],
                            np.nextafter(profile.vertices_sz[:, 0], np.inf),
                            np.nextafter(profile.vertices_sz[:, 0], -np.inf)])
        got = _heights(v, lo, hi, s)
        assert np.array_equal(got[:, 0], profile.height_at(s))
        assert np.array_equal(got[:, 1], profile.height_max_at(s))
        # soles: random ones and ones with a heel or toe exactly on a vertex, either way round
        heel = np.column_stack([rng.choice(s, 300), rng.uniform(-0.4, 0.6, 300)])
        toe = heel + np.column_stack([rng.uniform(-0.3, 0.3, 300), rng.uniform(-0.1, 0.1, 300)])
        toe[:40, 0] = heel[:40, 0]                               # vertical soles
        assert np.abs(_lifts(v, lo, hi, heel, toe) - _sole_lift_m(profile, heel, toe)).max() <= 1e-12


def test_path_points_equal_path2d():
    rng = np.random.default_rng(9)
    first = Path2D(np.array([[0.0, 0.0], [1.0, 0.5]]))
    path = Path2D(np.cumsum(rng.uniform(-1.0, 1.0, (6, 2)) + [1.5, 0.0], axis=0))
    _, _, _, arrays, lo, n = gait_eval._world([GroundProfile([[0, 0], [1, 0]])] * 2, [first, path])
    arc = np.concatenate([rng.uniform(-1.0, path.length_m + 1.0, 400), path.cumulative_s_m])
    got = _points(arrays, int(lo[1]), int(n[1]), arc)
    assert np.abs(got - path.point_at(arc)).max() <= 1e-12


def test_scalar_helpers_equal_numpy():
    rng = np.random.default_rng(2)
    x = np.concatenate([[0.0, -0.0, 1e-300, -800.0, 800.0, 40.0, -40.0], rng.normal(0.0, 5.0, 300)])
    d_u = rng.uniform(-0.6, 0.6, len(x))
    d_n = rng.uniform(0.05, 1.1, len(x))               # out of reach and too close included
    kinds = rng.choice([EASE_LINEAR, EASE_SMOOTH, EASE_OUT], len(x)).astype(np.int64)
    got = _scalar_fns(x, d_u, d_n, kinds, gait_eval.constants(BODY, GaitParams()))
    assert np.abs(got[:, 0] - np.logaddexp(0.0, x)).max() <= 1e-12
    hip, knee, _ = leg_ik(np.zeros((len(x), 2)), np.stack([d_u, -d_n], axis=-1), thigh_m=BODY.thigh_m,
                          shank_m=BODY.shank_m)
    assert np.abs(got[:, 1] - hip).max() <= 1e-12 and np.abs(got[:, 2] - knee).max() <= 1e-12
    assert np.abs(got[:, 3] - _ease(np.abs(x) % 1.0, kinds)).max() <= 1e-15
