"""The 3-D scene over viser: terrain, skeletons, footstep markers, swing curves, paths.

``SceneLayer`` turns plain arrays into viser scene nodes and keeps one handle per drawable, so
a frame update is a property assignment (one small websocket message), never a rebuild. All
agents' skeletons share ONE bones node and ONE soles node: a crowd's tick is two messages, not
two per agent (each viser message costs the sender ~40 us of Python and the browser a scene
update). It is used both live (``Viewer``) and to write static pages (``static.py``).
"""

from __future__ import annotations

import logging
import re
from collections.abc import Callable, Mapping

import numpy as np
import viser

from footfall.viz import geometry as geo
from footfall.viz.walk import StepsView

log = logging.getLogger(__name__)

TERRAIN_RGB = (150, 135, 110)
PATH_RGB = (200, 30, 60)
SWING_RGB = (20, 160, 90)
LEG_THICKNESS_M = 0.045
SOLE_THICKNESS_M = 0.03
MARKER_LIFT_M = 0.004     # above the ground, so markers do not z-fight the terrain
SWING_SAMPLES = 16


def node_name(agent: str) -> str:
    """A scene-tree-safe name for an agent id."""
    return re.sub(r"[^A-Za-z0-9_.-]", "_", agent) or "_"


class SceneLayer:
    """Drawables of one viser server. Every method takes arrays in world metres, z up."""

    def __init__(self, server: viser.ViserServer) -> None:
        self.server = server
        self.scene = server.scene
        self.scene.set_up_direction("+z")
        # No HDR environment map: prefiltering it takes a software-WebGL browser ~15 s before
        # the first true-colour frame (and washes flat colours out). Plain lights instead: a
        # sky/ground hemisphere, some ambient, and a key light from behind-left and above so
        # risers and treads read differently.
        self.scene.configure_environment_map(None)
        self.scene.configure_fog(20.0, 80.0, enabled=False)
        self.scene.add_light_hemisphere("/lights/sky", sky_color=(255, 255, 255),
                                        ground_color=(120, 100, 80), intensity=1.2)
        self.scene.add_light_ambient("/lights/ambient", intensity=0.5)
        self.scene.add_light_directional("/lights/key", intensity=1.5, position=(-3.0, -5.0, 8.0))
        self._terrain: viser.MeshHandle | None = None
        self._terrain_vf: tuple[np.ndarray, np.ndarray] | None = None
        self._bones: dict[str, np.ndarray] = {}       # agent -> (11, 2, 3) its bones now
        self._sole_segs: dict[str, np.ndarray] = {}   # agent -> (4, 2, 3) its soles now (heel-ball-toe)
        self._skel_order: tuple[str, ...] | None = None
        self._legs: viser.LineSegmentsHandle | None = None
        self._soles: viser.LineSegmentsHandle | None = None
        self._steps: dict[str, viser.BatchedMeshHandle] = {}
        self._swing: dict[str, viser.LineSegmentsHandle] = {}
        self._paths: dict[str, viser.LineSegmentsHandle] = {}
        self._goal: viser.IcosphereHandle | None = None
        self._marker_vf = geo.foot_outline_mesh()
        self._bone_colors = geo.bone_colors()
        self.on_terrain_click: Callable[[np.ndarray, int], None] | None = None

    # terrain ------------------------------------------------------------------------------
    def set_terrain(self, vertices_m: np.ndarray, faces: np.ndarray) -> None:
        """Replace the terrain mesh: vertices (v, 3) float metres, faces (f, 3) int."""
        v = np.asarray(vertices_m, dtype=np.float32)
        f = np.asarray(faces, dtype=np.uint32)
        if v.ndim != 2 or v.shape[1] != 3 or f.ndim != 2 or f.shape[1] != 3:
            raise ValueError(f"terrain mesh: bad shapes vertices {v.shape}, faces {f.shape}")
        self._terrain_vf = (v, f)
        self._terrain = self.scene.add_mesh_simple(
            "/terrain", v, f, color=TERRAIN_RGB, flat_shading=True, side="double",
            cast_shadow=False)
        self._terrain.on_click(self._clicked)
        # A metre grid just under the lowest ground gives scale and a floor to orbit over.
        lo, hi = v.min(axis=0), v.max(axis=0)
        size = float(np.ceil(max(hi[0] - lo[0], hi[1] - lo[1]) + 4.0))
        self.scene.add_grid("/grid", width=size, height=size, cell_size=0.5, section_size=1.0,
                            position=((lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, lo[2] - 0.01),
                            shadow_opacity=0.0)

    @property
    def terrain(self) -> tuple[np.ndarray, np.ndarray] | None:
        return self._terrain_vf

    def _clicked(self, event: viser.SceneNodePointerEvent) -> None:
        if self._terrain_vf is None or self.on_terrain_click is None:
            return
        hit = geo.ray_mesh_hit(np.array(event.ray_origin), np.array(event.ray_direction),
                               *self._terrain_vf)
        if hit is None:
            log.debug("terrain click ray missed the mesh")
            return
        self.on_terrain_click(hit, event.client_id)

    def set_goal(self, xyz_m: np.ndarray | None) -> None:
        """Mark the last requested goal (None hides it)."""
        if xyz_m is None:
            if self._goal is not None:
                self._goal.visible = False
            return
        self._goal = self.scene.add_icosphere("/goal", radius=0.06, color=PATH_RGB,
                                              position=tuple(float(c) for c in xyz_m))

    # per agent ----------------------------------------------------------------------------
    def set_pose(self, agent: str, positions_m: np.ndarray) -> None:
        """Move one agent's skeleton: positions_m (11, 3) in ``geometry.POINTS`` order."""
        self.set_poses({agent: positions_m})

    def set_poses(self, poses: Mapping[str, np.ndarray]) -> None:
        """Move the skeletons of ``poses`` (agent -> (11, 3) points); the others stay put.

        Every agent's bones go in one line-segments node (and soles in another), so this is two
        websocket messages whatever the crowd; the nodes are rebuilt only when an agent comes
        or goes."""
        for agent, positions_m in poses.items():
            self._bones[agent] = geo.bone_segments(positions_m)
            self._sole_segs[agent] = geo.sole_segments(positions_m)
        if poses or self._skel_order != tuple(self._bones):
            self._draw_skeletons()

    def _draw_skeletons(self) -> None:
        order = tuple(self._bones)
        if not order:
            for handle in (self._legs, self._soles):
                if handle is not None:
                    handle.remove()
            self._legs = self._soles = None
            self._skel_order = order
            return
        bones = np.concatenate([self._bones[a] for a in order])
        soles = np.concatenate([self._sole_segs[a] for a in order])
        if order == self._skel_order and self._legs is not None:
            self._legs.points = bones
            self._soles.points = soles
            return
        colors = np.tile(self._bone_colors, (len(order), 1, 1))
        self._legs = self.scene.add_line_segments("/agents/skeletons/legs", bones, colors,
                                                  thickness=LEG_THICKNESS_M)
        self._soles = self.scene.add_line_segments("/agents/skeletons/soles", soles, (30, 30, 30),
                                                   thickness=SOLE_THICKNESS_M)
        self._skel_order = order

    def set_steps(self, agent: str, steps: StepsView) -> None:
        """Foot-shaped markers at every planned landing, coloured by step energy."""
        name = f"/agents/{node_name(agent)}/steps"
        old = self._steps.pop(agent, None)
        if old is not None:
            old.remove()
        if len(steps) == 0:
            return
        v, f = self._marker_vf
        pos = steps.xyz_m + (0.0, 0.0, MARKER_LIFT_M)
        self._steps[agent] = self.scene.add_batched_meshes_simple(
            name, v, f, batched_wxyzs=geo.quat_wxyz_from_yaw_pitch(steps.yaw_rad, steps.pitch_rad),
            batched_positions=pos, batched_colors=geo.srgb_to_linear_u8(geo.energy_colors(steps.energy_j_per_kg)),
            side="double", cast_shadow=False, receive_shadow=False, lod="off")

    def set_swings(self, agent: str, steps: StepsView, current: int, ahead: int = 2) -> None:
        """The swing-ankle Bezier curves of steps ``current .. current + ahead - 1``."""
        rows = np.nonzero((steps.index >= current) & (steps.index < current + ahead))[0]
        segs = [geo.polyline_segments(geo.swing_curve_world(
            steps.swing_sz[k], landing_xy=steps.xyz_m[k, :2], yaw_rad=float(steps.yaw_rad[k]),
            samples=SWING_SAMPLES)) for k in rows]
        pts = np.concatenate(segs) if segs else np.zeros((1, 2, 3), dtype=np.float32)
        handle = self._swing.get(agent)
        if handle is None or len(handle.points) != len(pts):
            if handle is not None:
                handle.remove()
            self._swing[agent] = self.scene.add_line_segments(
                f"/agents/{node_name(agent)}/swing", pts, SWING_RGB, thickness=0.012,
                visible=bool(segs))
            return
        handle.points = pts
        handle.visible = bool(segs)

    def set_path(self, agent: str, path_xyz_m: np.ndarray) -> None:
        """The walking path as a polyline (p, 3) metres, drawn just above the ground."""
        segs = geo.polyline_segments(np.asarray(path_xyz_m) + (0.0, 0.0, 0.01))
        old = self._paths.pop(agent, None)
        if old is not None:
            old.remove()
        if len(segs):
            self._paths[agent] = self.scene.add_line_segments(
                f"/agents/{node_name(agent)}/path", segs, PATH_RGB, thickness=0.008)

    def remove_agent(self, agent: str) -> None:
        for table in (self._steps, self._swing, self._paths):
            handle = table.pop(agent, None)
            if handle is not None:
                handle.remove()
        if self._bones.pop(agent, None) is not None:
            self._sole_segs.pop(agent, None)
            self._draw_skeletons()

    def frame_view(self, centre_m: np.ndarray, *, distance_m: float = 4.0) -> None:
        """Initial camera for clients that connect from now on: behind-left, looking down."""
        c = np.asarray(centre_m, dtype=np.float64)
        self.server.initial_camera.look_at = tuple(c)
        self.server.initial_camera.position = tuple(c + np.array([-0.6, -1.0, 0.55]) * distance_m)
