"""The vectorised vertical caster agrees with trimesh's ray caster, and is cached per mesh."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from footfall.terrain.heightfield import height_field
from footfall.terrain.mesh import extrude_profile, heightmap_to_mesh
from footfall.terrain.raycast import ground_heights, profile_from_mesh
from footfall.terrain.spec import load_terrain

SCENARIOS = ["demo_course", "curved_180", "fig10b", "gap_wide"]


def _compare(mesh: trimesh.Trimesh, xy: np.ndarray) -> None:
    fast = ground_heights(mesh, xy)
    ref = ground_heights(mesh, xy, backend="trimesh")
    np.testing.assert_array_equal(np.isnan(fast), np.isnan(ref))
    np.testing.assert_allclose(fast[~np.isnan(fast)], ref[~np.isnan(ref)], atol=1e-9)
    assert (~np.isnan(fast)).sum() > len(xy) // 4          # the points do land on the terrain


@pytest.mark.parametrize("name", SCENARIOS)
def test_agrees_with_trimesh_on_extruded_scenarios(name):
    spec = load_terrain(name)
    mesh = extrude_profile(spec.profile, spec.path, width_m=3.0)
    rng = np.random.default_rng(4)
    _compare(mesh, rng.uniform(mesh.bounds[0, :2] - 0.3, mesh.bounds[1, :2] + 0.3, size=(1500, 2)))


def test_agrees_with_trimesh_on_a_heightmap_and_overlapping_boxes():
    rng = np.random.default_rng(8)
    hm = heightmap_to_mesh(rng.normal(0.0, 0.05, size=(40, 60)), cell_m=0.1)
    _compare(hm, rng.uniform([-0.2, -0.2], [6.1, 4.1], size=(2000, 2)))
    boxes = trimesh.util.concatenate([
        trimesh.creation.box(extents=[2, 2, 0.2]),
        trimesh.creation.box(extents=[0.5, 3, 0.2], transform=trimesh.transformations.translation_matrix([0.3, 0, 0.4])),
        trimesh.creation.icosphere(radius=0.4).apply_translation([-0.5, 0.5, 0.3]),
    ])
    _compare(boxes, rng.uniform([-1.6, -1.6], [1.6, 1.6], size=(2000, 2)))


@pytest.mark.parametrize("name", ["demo_course", "fig10a"])
def test_profiles_agree_between_backends(name):
    spec = load_terrain(name)
    mesh = extrude_profile(spec.profile, spec.path)
    fast = profile_from_mesh(mesh, spec.path)
    ref = profile_from_mesh(mesh, spec.path, backend="trimesh")
    assert fast.vertices_sz.shape == ref.vertices_sz.shape
    np.testing.assert_allclose(fast.vertices_sz, ref.vertices_sz, atol=1e-6)


def test_built_once_per_mesh_and_rebuilt_when_it_changes():
    mesh = trimesh.creation.box(extents=[1, 1, 1])
    first = height_field(mesh)
    assert height_field(mesh) is first
    assert ground_heights(mesh, np.array([[0.0, 0.0]]))[0] == pytest.approx(0.5)
    mesh.apply_translation([0, 0, 1.0])
    assert height_field(mesh) is not first
    assert ground_heights(mesh, np.array([[0.0, 0.0]]))[0] == pytest.approx(1.5)


def test_unknown_backend_is_refused():
    with pytest.raises(ValueError, match="backend"):
        ground_heights(trimesh.creation.box(), np.zeros((1, 2)), backend="embree")
