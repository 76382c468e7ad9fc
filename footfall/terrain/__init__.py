"""Terrains: spec files and scenarios -> ground profiles; meshes, heightmaps and ray casting.

``spec`` and ``pieces`` need only numpy and PyYAML; ``mesh`` and ``raycast`` import trimesh, so
import them explicitly (``from footfall.terrain.mesh import extrude_profile``).
"""

from footfall.terrain.pieces import random_terrain, pieces_to_polyline
from footfall.terrain.spec import TerrainSpec, load_terrain, terrain_from_mapping

__all__ = ["TerrainSpec", "load_terrain", "terrain_from_mapping", "pieces_to_polyline", "random_terrain"]
