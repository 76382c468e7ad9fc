"""Ray-cast profiles: risers back within 1 cm and heights within 5 mm, on meshes we did not extrude too."""

from __future__ import annotations

import math

import numpy as np
import pytest
import trimesh

from footfall.core.path import Path2D
from footfall.core.profile import GroundProfile
from footfall.errors import InfeasibleError
from footfall.terrain.mesh import extrude_profile, heightmap_to_mesh
from footfall.terrain.pieces import random_terrain
from footfall.terrain.raycast import ground_heights, profile_from_mesh
from footfall.terrain.spec import load_terrain, scenario_names

RISER_S_TOL_M = 0.01
HEIGHT_TOL_M = 0.005


def assert_same_ground(got: GroundProfile, want: GroundProfile) -> None:
    """Risers pair up within the tolerances; heights agree away from risers."""
    r_got, r_want = got.risers(), want.risers()
    assert r_got.shape == r_want.shape, (r_got, r_want)
    if len(r_want):
        assert np.abs(r_got[:, 0] - r_want[:, 0]).max() <= RISER_S_TOL_M
        assert np.abs(r_got[:, 1:] - r_want[:, 1:]).max() <= HEIGHT_TOL_M
    s = np.linspace(want.s_min_m, want.s_max_m, 4001)
    away = np.ones(len(s), dtype=bool)
    for s_r in r_want[:, 0]:
        away &= np.abs(s - s_r) > RISER_S_TOL_M
    assert np.abs(got.height_at(s[away]) - want.height_at(s[away])).max() <= HEIGHT_TOL_M
    assert got.s_min_m == pytest.approx(want.s_min_m) and got.s_max_m == pytest.approx(want.s_max_m)


def box_stairs(count: int, rise_m: float, run_m: float, lead_m: float, *, yaw_rad: float,
               offset_xy: tuple[float, float]) -> trimesh.Trimesh:
    """Stairs built from trimesh boxes (not our extrusion), yawed and moved in the world."""
    parts = [trimesh.creation.box(extents=[lead_m + count * run_m + 1.0, 2.0, 0.2],
                                  transform=trimesh.transformations.translation_matrix(
                                      [(lead_m + count * run_m + 1.0) / 2, 0, -0.1]))]
    for i in range(count):
        x0 = lead_m + i * run_m
        length = (count - i) * run_m + 1.0        # each box runs to the far end: a solid staircase
        parts.append(trimesh.creation.box(
            extents=[length, 2.0, (i + 1) * rise_m],
            transform=trimesh.transformations.translation_matrix([x0 + length / 2, 0, (i + 1) * rise_m / 2])))
    mesh = trimesh.util.concatenate(parts)
    move = trimesh.transformations.rotation_matrix(yaw_rad, [0, 0, 1])
    move[:2, 3] = offset_xy
    mesh.apply_transform(move)
    return mesh


def test_trimesh_stairs_give_back_riser_positions_and_heights():
    count, rise, run, lead = 5, 0.17, 0.28, 1.2
    yaw, offset = math.radians(30.0), (2.0, -1.0)
    mesh = box_stairs(count, rise, run, lead, yaw_rad=yaw, offset_xy=offset)
    length = lead + count * run + 0.8
    start = np.array(offset)
    path = Path2D(np.array([start, start + length * np.array([math.cos(yaw), math.sin(yaw)])]))
    prof = profile_from_mesh(mesh, path)
    risers = prof.risers()
    assert len(risers) == count
    np.testing.assert_allclose(risers[:, 0], lead + run * np.arange(count), atol=RISER_S_TOL_M)
    np.testing.assert_allclose(risers[:, 1], rise * np.arange(count), atol=HEIGHT_TOL_M)
    np.testing.assert_allclose(risers[:, 2], rise * np.arange(1, count + 1), atol=HEIGHT_TOL_M)
    # Treads come back level and as two vertices each: the profile is compact, not 1 cm samples.
    assert len(prof.vertices_sz) == 2 + 2 * count


@pytest.mark.parametrize("name", scenario_names())
def test_extrude_then_raycast_reproduces_every_scenario(name):
    spec = load_terrain(name)
    mesh = extrude_profile(spec.profile, spec.path, width_m=1.5)
    got = profile_from_mesh(mesh, spec.path, s_range_m=(spec.profile.s_min_m, spec.profile.s_max_m))
    assert_same_ground(got, spec.profile)
    # Along the whole path (curved paths are a little longer than their profiles): the strip
    # goes on at the end height, so the terrain node can cast any path along the strip to its end.
    whole = profile_from_mesh(mesh, spec.path)
    assert whole.s_max_m == pytest.approx(max(spec.path.length_m, spec.profile.s_max_m))
    s = np.linspace(0.0, whole.s_max_m, 2001)
    away = np.all(np.abs(s[:, None] - spec.profile.risers()[:, 0][None, :]) > RISER_S_TOL_M, axis=1)
    np.testing.assert_allclose(whole.height_at(s[away]), spec.profile.height_at(s[away]), atol=HEIGHT_TOL_M)


def test_round_trip_on_random_terrains():
    rng = np.random.default_rng(11)
    for _ in range(6):
        poly = random_terrain(rng, length_m=float(rng.uniform(5.0, 9.0)))
        want = GroundProfile(poly)
        heading = float(rng.uniform(-math.pi, math.pi))
        path = Path2D.straight(want.s_max_m, heading_rad=heading)
        mesh = extrude_profile(want, path, width_m=1.0)
        assert_same_ground(profile_from_mesh(mesh, path), want)


def test_curved_path_across_a_heightmap_follows_arc_length():
    # A plane rising 0.1 m per metre in x: along a quarter circle the height is 0.1 * x(s).
    xs = np.arange(0, 61) * 0.1
    heights = np.tile(0.1 * xs, (61, 1))
    mesh = heightmap_to_mesh(heights, cell_m=0.1)
    r, c = 2.0, np.array([1.0, 3.0])
    angles = np.linspace(-math.pi / 2, 0.0, 19)
    path = Path2D(c + r * np.column_stack([np.cos(angles), np.sin(angles)]))
    prof = profile_from_mesh(mesh, path)
    s = np.linspace(0.0, path.length_m, 200)
    np.testing.assert_allclose(prof.height_at(s), 0.1 * path.point_at(s)[:, 0], atol=1e-3)
    assert len(prof.risers()) == 0


def test_heightmap_step_is_a_steep_ramp_within_one_cell():
    heights = np.zeros((5, 40))
    heights[:, 20:] = 0.15                     # a 15 cm step between column 19 and 20 (5 cm cells)
    mesh = heightmap_to_mesh(heights, cell_m=0.05)
    prof = profile_from_mesh(mesh, Path2D(np.array([[0.0, 0.1], [1.9, 0.1]])))
    assert prof.height_at(0.9) == pytest.approx(0.0, abs=1e-9)
    assert prof.height_at(1.05) == pytest.approx(0.15, abs=1e-9)
    rising = np.diff(prof.vertices_sz[:, 1]) > 0
    assert prof.vertices_sz[:-1][rising, 0].min() >= 0.95 - 1e-9
    assert prof.vertices_sz[1:][rising, 0].max() <= 1.0 + 1e-9


def test_path_off_the_terrain_is_a_clear_error():
    spec = load_terrain("upstairs")
    mesh = extrude_profile(spec.profile, spec.path, width_m=1.5)
    sideways = Path2D(np.array([[1.0, 0.0], [1.0, 3.0]]))
    with pytest.raises(InfeasibleError, match=r"leaves the terrain at s = 0\.7\d\d m \(x = 1\.000, y = 0\.7"):
        profile_from_mesh(mesh, sideways)
    too_long = Path2D.straight(spec.profile.s_max_m + 1.0)
    with pytest.raises(InfeasibleError, match=r"leaves the terrain at s = 5\.3[01]\d m"):
        profile_from_mesh(mesh, too_long)


def test_ground_heights_take_the_highest_surface():
    low = trimesh.creation.box(extents=[2, 2, 0.1])
    high = trimesh.creation.box(extents=[1, 1, 0.1],
                                transform=trimesh.transformations.translation_matrix([0, 0, 0.5]))
    mesh = trimesh.util.concatenate([low, high])
    z = ground_heights(mesh, np.array([[0.0, 0.0], [0.8, 0.8], [3.0, 0.0]]))
    np.testing.assert_allclose(z[:2], [0.55, 0.05])
    assert np.isnan(z[2])


def test_risers_at_and_after_a_right_angle_corner():
    want = GroundProfile([[0, 0], [2, 0], [2, 0.17], [3, 0.17], [3, 0.34], [3.5, 0.34], [4.5, 0.2], [6, 0.2]])
    path = Path2D(np.array([[0, 0], [2, 0], [2, 3], [0, 5]]))      # 90 deg left at s = 2 (on the riser)
    mesh = extrude_profile(want, path, width_m=1.5)
    assert_same_ground(profile_from_mesh(mesh, path, s_range_m=(0.0, 6.0)), want)


@pytest.mark.parametrize("name", ["upstairs", "fig10b", "fig11_obstacle"])
def test_parallel_paths_across_a_wide_strip_see_the_same_ground(name):
    # A crowd walks side by side: the terrain node ray casts each agent's offset path.
    spec = load_terrain(name)
    mesh = extrude_profile(spec.profile, spec.path, width_m=3.0)
    for offset in (-1.2, 0.7):
        path = Path2D(spec.path.waypoints_xy + np.array([0.0, offset]))
        assert_same_ground(profile_from_mesh(mesh, path), spec.profile)


def test_round_trip_along_random_winding_paths():
    # Corners anywhere, risers and slopes near them, strips up to 3 m wide: the centre line is
    # always the profile (headings stay within +-80 deg of +x so the path never comes back).
    rng = np.random.default_rng(17)
    for _ in range(6):
        want = GroundProfile(random_terrain(rng, length_m=float(rng.uniform(5.0, 9.0))))
        heading, pts, length = 0.0, [np.zeros(2)], 0.0
        while length < want.s_max_m:
            heading = float(np.clip(heading + rng.uniform(-1.0, 1.0), -1.4, 1.4))
            leg = rng.uniform(0.5, 2.0)
            pts.append(pts[-1] + leg * np.array([np.cos(heading), np.sin(heading)]))
            length += leg
        path = Path2D(np.array(pts))
        mesh = extrude_profile(want, path, width_m=float(rng.uniform(0.5, 3.0)))
        got = profile_from_mesh(mesh, path, s_range_m=(want.s_min_m, want.s_max_m))
        assert_same_ground(got, want)
