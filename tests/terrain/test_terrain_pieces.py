"""Pieces expand to the right polyline; random_terrain is deterministic per seed and valid."""

from __future__ import annotations

import math

import numpy as np
import pytest

from footfall.core.profile import GroundProfile, check_polyline
from footfall.terrain.pieces import (
    Box, Flat, Gap, Riser, Slope, Stairs, pieces_to_polyline, random_pieces, random_terrain, simplify_polyline,
)


def test_stairs_counts_rises_and_ends():
    poly = pieces_to_polyline([Flat(run_m=1.5), Stairs(count=5, rise_m=0.17, run_m=0.30), Flat(run_m=2.0)])
    prof = GroundProfile(poly)
    risers = prof.risers()
    assert len(risers) == 5
    np.testing.assert_allclose(risers[:, 0], 1.5 + 0.30 * np.arange(5), atol=1e-12)
    np.testing.assert_allclose(risers[:, 2] - risers[:, 1], 0.17, atol=1e-12)
    np.testing.assert_allclose(poly[-1], [1.5 + 1.5 + 2.0, 5 * 0.17], atol=1e-12)
    # The last tread and the flat after it merge into one edge: 2 + 2 * 5 vertices.
    assert len(poly) == 12


def test_slope_riser_box_gap_geometry():
    poly = pieces_to_polyline([Flat(run_m=1.0), Slope(run_m=2.0, angle_deg=-10), Riser(rise_m=0.1),
                               Flat(run_m=0.5), Box(run_m=0.4, height_m=0.05), Flat(run_m=0.5),
                               Gap(run_m=1.2, depth_m=1.0), Flat(run_m=1.0)], start_s_m=0.5, start_z_m=2.0)
    drop = 2.0 * math.tan(math.radians(10))
    expected = [[0.5, 2.0], [1.5, 2.0], [3.5, 2.0 - drop], [3.5, 2.1 - drop], [4.0, 2.1 - drop],
                [4.0, 2.15 - drop], [4.4, 2.15 - drop], [4.4, 2.1 - drop], [4.9, 2.1 - drop],
                [4.9, 1.1 - drop], [6.1, 1.1 - drop], [6.1, 2.1 - drop], [7.1, 2.1 - drop]]
    np.testing.assert_allclose(poly, expected, atol=1e-12)
    check_polyline(poly)


def test_simplify_merges_collinear_and_cancelled_risers():
    poly = simplify_polyline(np.array([[0, 0], [1, 0], [1, 0], [2, 0], [2, 0.1], [2, 0.0], [3, 0]]))
    np.testing.assert_array_equal(poly, [[0, 0], [3, 0]])


@pytest.mark.parametrize("bad,fragment", [
    (Flat(run_m=0.0), "pieces[0].flat.run_m"),
    (Stairs(count=0, rise_m=0.1, run_m=0.3), "pieces[0].stairs.count"),
    (Slope(run_m=1.0, angle_deg=70), "pieces[0].slope.angle_deg"),
    (Box(run_m=0.2, height_m=-0.1), "pieces[0].box.height_m"),
    (Gap(run_m=0.2, depth_m=0.0), "pieces[0].gap.depth_m"),
])
def test_bad_pieces_raise_naming_the_field(bad, fragment):
    with pytest.raises(ValueError, match=fragment.replace("[", r"\[").replace("]", r"\]")):
        pieces_to_polyline([bad, Flat(run_m=1.0)])


def test_ending_with_a_riser_is_refused():
    with pytest.raises(ValueError, match="end with a riser"):
        pieces_to_polyline([Flat(run_m=1.0), Riser(rise_m=0.2)])


def test_random_terrain_is_deterministic_per_seed():
    a = random_terrain(np.random.default_rng(7))
    b = random_terrain(np.random.default_rng(7))
    c = random_terrain(np.random.default_rng(8))
    np.testing.assert_array_equal(a, b)
    assert a.shape != c.shape or not np.array_equal(a, c)


def test_random_terrains_are_valid_profiles_with_level_ends():
    rng = np.random.default_rng(2024)
    for _ in range(200):
        length = float(rng.uniform(5.0, 12.0))
        poly = random_terrain(rng, length_m=length)
        prof = GroundProfile(poly)            # validates: finite, s non-decreasing, no riser at the ends
        assert poly[0].tolist() == [0.0, 0.0]
        assert poly[1, 0] >= 1.5 - 1e-9 and poly[1, 1] == 0.0
        assert poly[-1, 0] - poly[-2, 0] >= 1.5 - 1e-9 and poly[-1, 1] == poly[-2, 1]
        assert prof.s_max_m >= length - 1e-9
        risers = prof.risers()
        assert (np.abs(risers[:, 2] - risers[:, 1]) < 0.40).all()


def test_random_pieces_respect_requested_ranges():
    rng = np.random.default_rng(3)
    pieces = random_pieces(rng, length_m=30.0, rise_range_m=(0.15, 0.16), slope_range_deg=(5.0, 6.0))
    for p in pieces:
        if isinstance(p, Stairs):
            assert 0.15 <= abs(p.rise_m) <= 0.16
            assert p.run_m > 0.265                    # a tread is longer than the foot
        if isinstance(p, Slope):
            assert 5.0 <= abs(p.angle_deg) <= 6.0


def test_expansion_conserves_runs_and_rises_for_random_piece_lists():
    rng = np.random.default_rng(99)
    for _ in range(300):
        pieces = [Flat(run_m=float(rng.uniform(0.1, 2.0)))]
        for _ in range(int(rng.integers(0, 8))):
            kind = int(rng.integers(0, 5))
            if kind == 0:
                pieces.append(Stairs(count=int(rng.integers(1, 6)), rise_m=float(rng.uniform(-0.2, 0.2)) or 0.1,
                                     run_m=float(rng.uniform(0.2, 0.4))))
            elif kind == 1:
                pieces.append(Slope(run_m=float(rng.uniform(0.1, 2.0)), angle_deg=float(rng.uniform(-30, 30))))
            elif kind == 2:
                pieces.append(Riser(rise_m=float(rng.choice([-1, 1]) * rng.uniform(0.01, 0.3))))
            elif kind == 3:
                pieces.append(Box(run_m=float(rng.uniform(0.05, 0.5)), height_m=float(rng.uniform(0.01, 0.2))))
            else:
                pieces.append(Gap(run_m=float(rng.uniform(0.05, 0.5)), depth_m=float(rng.uniform(0.01, 0.5))))
        pieces.append(Flat(run_m=float(rng.uniform(0.1, 2.0))))
        s0, z0 = float(rng.uniform(-1, 1)), float(rng.uniform(-1, 1))
        poly = pieces_to_polyline(pieces, start_s_m=s0, start_z_m=z0)
        check_polyline(poly)
        run = sum(p.count * p.run_m if isinstance(p, Stairs) else getattr(p, "run_m", 0.0) for p in pieces)
        rise = sum(p.count * p.rise_m if isinstance(p, Stairs) else p.rise_m if isinstance(p, Riser)
                   else p.run_m * math.tan(math.radians(p.angle_deg)) if isinstance(p, Slope) else 0.0
                   for p in pieces)
        assert poly[0].tolist() == [s0, z0]
        assert poly[-1, 0] == pytest.approx(s0 + run, abs=1e-9)
        assert poly[-1, 1] == pytest.approx(z0 + rise, abs=1e-9)
        # Simplified: no repeated points, no two consecutive risers.
        d = np.diff(poly, axis=0)
        assert (np.abs(d).sum(axis=1) > 0).all()
        assert not ((d[:-1, 0] == 0) & (d[1:, 0] == 0)).any()
