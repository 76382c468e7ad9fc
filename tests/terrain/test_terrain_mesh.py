"""Extruded spec meshes, heightmap files (.npy, 16-bit PNG) and mesh files (OBJ, STL, PLY, GLB)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from PIL import Image

from footfall.errors import ConfigError
from footfall.terrain.mesh import extrude_profile, load_heightmap, load_mesh, load_terrain_mesh
from footfall.terrain.raycast import ground_heights, profile_from_mesh
from footfall.terrain.spec import load_terrain, scenario_names


@pytest.mark.parametrize("name", scenario_names())
def test_extruded_scenario_is_a_consistent_solid_of_the_right_size(name):
    spec = load_terrain(name)
    mesh = extrude_profile(spec.profile, spec.path, width_m=1.2)
    assert mesh.is_winding_consistent and mesh.volume > 0.0        # outward normals
    z = spec.profile.vertices_sz[:, 1]
    assert mesh.bounds[1, 2] == pytest.approx(z.max())
    if len(spec.path.waypoints_xy) == 2:
        # Straight path along +x: faces facing +-x are the risers and the two end caps, exactly.
        facing_x = np.abs(mesh.face_normals[:, 0]) > 1.0 - 1e-9
        risers = spec.profile.risers()
        z_base = z.min() - 0.5
        expected = 1.2 * (np.abs(risers[:, 2] - risers[:, 1]).sum() + (z[0] - z_base) + (z[-1] - z_base))
        assert mesh.area_faces[facing_x].sum() == pytest.approx(expected)

def test_extrusion_edges_stay_width_apart_along_a_corner():
    spec = load_terrain("curved_180")
    mesh = extrude_profile(spec.profile, spec.path, width_m=1.5)
    s = np.linspace(0.1, spec.profile.s_max_m - 0.1, 300)
    centre = spec.path.point_at(s)
    heading = spec.path.heading_at(s)
    left = np.stack([-np.sin(heading), np.cos(heading)], axis=-1)
    # Ground 0.7 m either side of the path everywhere, none 0.8 m out on the straight legs.
    assert np.isfinite(ground_heights(mesh, centre + 0.7 * left)).all()
    assert np.isfinite(ground_heights(mesh, centre - 0.7 * left)).all()
    straight = (s < 2.9)
    assert np.isnan(ground_heights(mesh, centre[straight] + 0.8 * left[straight])).all()


def test_npy_heightmap_loads_with_cell_size_and_scale(tmp_path):
    rng = np.random.default_rng(5)
    grid = rng.uniform(0.0, 100.0, size=(6, 9))
    p = tmp_path / "h.npy"
    np.save(p, grid)
    mesh = load_heightmap(p, cell_m=0.25, height_scale_m=0.01)
    np.testing.assert_allclose(mesh.bounds[:, :2], [[0.0, 0.0], [8 * 0.25, 5 * 0.25]])
    # The height at grid point (row 2, col 3) is value * scale (cast just inside the point).
    z = ground_heights(mesh, np.array([[3 * 0.25 + 1e-6, 2 * 0.25 + 1e-6]]))
    assert z[0] == pytest.approx(grid[2, 3] * 0.01, abs=1e-4)


def test_16_bit_png_heightmap_loads(tmp_path):
    grid = np.zeros((4, 50), dtype=np.uint16)
    grid[:, 25:] = 40000                          # 40000 grey levels * 5 um = 0.2 m step
    p = tmp_path / "h.png"
    Image.fromarray(grid).save(p)
    mesh = load_heightmap(p, cell_m=0.04, height_scale_m=5e-6)
    assert mesh.bounds[1, 2] == pytest.approx(0.2)
    prof = profile_from_mesh(mesh, _straight_at_y(0.06, 1.96))
    assert prof.height_at(0.5) == pytest.approx(0.0) and prof.height_at(1.5) == pytest.approx(0.2)


def _straight_at_y(y: float, length: float):
    from footfall.core.path import Path2D
    return Path2D(np.array([[0.0, y], [length, y]]))


@pytest.mark.parametrize("suffix", [".obj", ".stl", ".ply", ".glb"])
def test_mesh_files_load_and_give_the_same_profile(tmp_path, suffix):
    spec = load_terrain("fig10a")
    mesh = extrude_profile(spec.profile, spec.path)
    p = tmp_path / f"t{suffix}"
    mesh.export(p)
    loaded = load_mesh(p)
    got = profile_from_mesh(loaded, spec.path, s_range_m=(0.0, spec.profile.s_max_m))
    r_got, r_want = got.risers(), spec.profile.risers()
    assert r_got.shape == r_want.shape
    assert np.abs(r_got - r_want).max() < 1e-3   # float32 formats round coordinates


@pytest.mark.parametrize("content,fragment", [
    (None, "no such mesh file"),
    (b"this is not a mesh", "cannot load mesh"),
])
def test_bad_mesh_file_is_one_line_config_error(tmp_path, content, fragment):
    p = tmp_path / "bad.stl"
    if content is not None:
        p.write_bytes(content)
    with pytest.raises(ConfigError) as info:
        load_mesh(p)
    assert str(info.value).startswith(str(p)) and fragment in str(info.value)
    assert "\n" not in str(info.value)


def test_bad_heightmaps(tmp_path):
    with pytest.raises(ConfigError, match="no such heightmap file"):
        load_heightmap(tmp_path / "none.npy", cell_m=0.1, height_scale_m=1.0)
    p = tmp_path / "h.npy"
    np.save(p, np.zeros(7))
    with pytest.raises(ConfigError, match=r"h.npy: cannot read heightmap: .*2-D grid"):
        load_heightmap(p, cell_m=0.1, height_scale_m=1.0)
    np.save(p, np.zeros((3, 3)))
    with pytest.raises(ConfigError, match="cell_m: must be a positive number"):
        load_heightmap(p, cell_m=-1.0, height_scale_m=1.0)
    rgb = tmp_path / "c.png"
    Image.fromarray(np.zeros((3, 3, 3), dtype=np.uint8)).save(rgb)
    with pytest.raises(ConfigError, match="expected a grayscale 16-bit PNG"):
        load_heightmap(rgb, cell_m=0.1, height_scale_m=1.0)


def test_load_terrain_mesh_dispatches_on_the_file_kind(tmp_path):
    mesh, spec = load_terrain_mesh("upstairs", width_m=1.0)
    assert spec is not None and spec.name == "upstairs"
    assert mesh.bounds[1, 1] - mesh.bounds[0, 1] == pytest.approx(1.0)
    p = tmp_path / "h.npy"
    np.save(p, np.zeros((3, 3)))
    with pytest.raises(ConfigError, match="needs cell_m"):
        load_terrain_mesh(p)
    mesh, spec = load_terrain_mesh(p, cell_m=0.5)
    assert spec is None and math.isclose(mesh.bounds[1, 0], 1.0)


def _nearest_s(path, xy):
    """Arc length and distance of the nearest point of ``path`` to each of ``xy`` (k, 2)."""
    a, b = path.waypoints_xy[:-1], path.waypoints_xy[1:]
    ab = b - a
    t = np.clip(np.einsum("kij,ij->ki", xy[:, None, :] - a[None], ab) / np.einsum("ij,ij->i", ab, ab), 0, 1)
    foot = a[None] + t[..., None] * ab[None]
    dist = np.linalg.norm(xy[:, None, :] - foot, axis=-1)
    leg = dist.argmin(axis=1)
    rows = np.arange(len(xy))
    s = path.cumulative_s_m[leg] + t[rows, leg] * np.linalg.norm(ab[leg], axis=1)
    return s, dist[rows, leg]


@pytest.mark.parametrize("width_m", [1.5, 3.0, 5.0])
def test_wide_strip_on_a_corner_is_single_valued_nearest_point_ground(width_m):
    from footfall.core.path import Path2D
    from footfall.core.profile import GroundProfile

    # Stairs up to a 90 degree corner (a riser on it) and a slope soon after; then a 45 degree
    # corner in the middle of a slope, where the outside is level at the corner's height.
    prof = GroundProfile([[0, 0], [2.7, 0], [2.7, 0.17], [3.0, 0.17], [3.0, 0.34], [3.2, 0.34],
                          [4.5, 0.1], [5.0, 0.1], [7.5, 0.4], [9.0, 0.4]])
    path = Path2D(np.array([[0.0, 0.0], [3.0, 0.0], [3.0, 3.0], [6.0, 6.0]]))
    mesh = extrude_profile(prof, path, width_m=width_m)
    rng = np.random.default_rng(21)
    xy = rng.uniform([-1.0, -3.0], [9.0, 9.0], size=(4000, 2))
    s, dist = _nearest_s(path, xy)
    inside = (dist < width_m / 2 - 1e-3) & (s > 1e-3) & (s < path.length_m - 1e-3)
    # Single-valued: at most one upward-facing hit per vertical ray.
    origins = np.column_stack([xy, np.full(len(xy), 5.0)])
    _, index_ray, index_tri = mesh.ray.intersects_location(origins, np.tile([0, 0, -1.0], (len(xy), 1)),
                                                          multiple_hits=True)
    up = mesh.face_normals[index_tri][:, 2] > 1e-9
    assert np.bincount(index_ray[up], minlength=len(xy)).max() <= 1
    # The ground is the profile at the nearest point of the path, away from risers and the
    # inner bisector (where the nearest point jumps between legs).
    z = ground_heights(mesh, xy)
    far_from_riser = np.all(np.abs(s[:, None] - np.array([2.7, 3.0])[None]) > 1e-3, axis=1)
    s2, _ = _nearest_s(path, xy + 1e-3)
    s3, _ = _nearest_s(path, xy - 1e-3)
    steady = (np.abs(s2 - s) < 0.01) & (np.abs(s3 - s) < 0.01)
    check = inside & far_from_riser & steady
    assert check.sum() > 400
    np.testing.assert_allclose(z[check], prof.height_at(s[check]), atol=1e-9)
