"""terrain node: owns the world; publishes its mesh and the ground profile along each agent's path.

- On start: ``terrain/mesh`` (latched) and, for a spec terrain, ``terrain/profile`` along the
  scenario's own path for each of ``agents`` agents (``a0``, ``a1``, ...; latched per agent).
- On every ``nav/path``: the profile along the requested path for the requesting agent.  Along
  the spec's own path the profile is the spec's (exact); along any other path it is found by ray
  casting the mesh (footfall.terrain.raycast, vertical risers recovered exactly).
- A path that leaves the terrain, or a terrain file that cannot be loaded: a Diagnostic naming
  the cause (level error), no crash; the node keeps serving.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from footfall.bus.node import Node
from footfall.core.path import Path2D
from footfall.core.profile import GroundProfile
from footfall.errors import FootfallError
from footfall.msg import DiagnosticMsg, GroundProfileMsg, PathRequestMsg, TerrainMeshMsg

log = logging.getLogger(__name__)

GOAL_MARGIN_M = 0.3     # default goal: this far before the end of a requested path (toe stays on)


@dataclass(frozen=True, slots=True, kw_only=True)
class TerrainParams:
    scenario: str = "demo_course"       # a scenario of config/terrains/ (by name)
    terrain: str = ""                   # a file instead: spec YAML, heightmap (.npy/.png) or mesh; wins if given
    width_m: float = 1.5                # extrusion width of a spec terrain
    cell_m: float = 0.0                 # heightmap cell size (m); required for heightmaps
    height_scale_m: float = 1.0         # heightmap: metres per unit (16-bit PNG: per count)
    agents: int = 1                     # agents walking the scenario's own path at start (0 = none)
    agent_prefix: str = "a"             # their ids: a0, a1, ...
    agent_spacing_m: float = 0.0        # lateral spacing of those agents' paths (0 = all on the path)
    sample_m: float = 0.01              # ray-casting sample spacing along a path
    switch_terrain: bool = True         # a path request naming another scenario switches the world to it

    def __post_init__(self) -> None:
        if self.agents < 0 or self.agents > 10_000:
            raise ValueError("agents must be in 0..10000")
        if self.width_m <= 0 or self.sample_m <= 0 or self.cell_m < 0:
            raise ValueError("width_m and sample_m must be > 0, cell_m >= 0")


def offset_path(path: Path2D, offset_m: float) -> Path2D:
    """``path`` shifted ``offset_m`` to its left (mitred at the corners), (m, 2) waypoints."""
    if offset_m == 0.0:
        return path
    w = path.waypoints_xy
    legs = np.diff(w, axis=0)
    normals = np.column_stack([-legs[:, 1], legs[:, 0]]) / np.hypot(legs[:, 0], legs[:, 1])[:, None]
    at = np.concatenate([normals[:1], normals[:-1] + normals[1:], normals[-1:]])
    at /= np.hypot(at[:, 0], at[:, 1])[:, None]
    cos_half = np.concatenate([[1.0], np.einsum("ij,ij->i", normals[:-1], at[1:-1]), [1.0]])
    return Path2D(w + at * (offset_m / np.maximum(cos_half, 0.2))[:, None])


class TerrainNode(Node):
    """Loads one terrain; answers path requests with ground profiles."""

    subscribes = {"nav/path": PathRequestMsg}
    publishes = {"terrain/mesh": TerrainMeshMsg, "terrain/profile": GroundProfileMsg}
    Params = TerrainParams

    def setup(self) -> None:
        p = self.params
        self.mesh = None
        self.spec = None
        self.name_ = ""
        self.load_error = self._load(p.terrain or p.scenario)
        if self.load_error:
            self.log.error("%s", self.load_error)   # no crash: the node stays up and says why

    def _load(self, source: str) -> str:
        """Load ``source`` as the world; returns '' or why it failed (the world is then unchanged)."""
        from footfall.terrain.mesh import load_terrain_mesh

        p = self.params
        try:
            width = p.width_m + max(0, p.agents - 1) * p.agent_spacing_m
            mesh, spec = load_terrain_mesh(source, width_m=width, cell_m=p.cell_m or None,
                                           height_scale_m=p.height_scale_m)
        except (FootfallError, ValueError, OSError) as exc:
            return f"cannot load terrain {source!r}: {exc}"
        self.source, self.mesh, self.spec, self.load_error = source, mesh, spec, ""
        self.name_ = spec.name if spec is not None else source.rsplit("/", 1)[-1].split(".")[0]
        return ""

    def _publish_mesh(self) -> None:
        v = np.ascontiguousarray(self.mesh.vertices, dtype="<f8")
        f = np.ascontiguousarray(self.mesh.faces, dtype="<u4")
        self.publish("terrain/mesh", TerrainMeshMsg(name=self.name_, vertices=v, faces=f), frame_id="world")
        self.log.info("terrain %s: %d vertices, %d faces", self.name_, len(v), len(f))

    def on_start(self) -> None:
        if self.load_error:
            self.report(self.load_error, level="error", topic="terrain/mesh", field="terrain")
            return
        self._publish_mesh()
        if self.spec is None:
            return
        n = self.params.agents
        for i in range(n):
            agent = f"{self.params.agent_prefix}{i}"
            offset = (i - (n - 1) / 2.0) * self.params.agent_spacing_m
            path = offset_path(self.spec.path, offset)
            self._answer(agent, path, start_s_m=self.spec.start_s_m, goal_s_m=self.spec.goal_s_m, request_id=0)

    def on_path(self, msg: PathRequestMsg, topic: str) -> None:
        agent = msg.header.agent
        if msg.terrain and msg.terrain != self.name_:
            self._switch(agent, msg.terrain)
        if self.load_error:
            self._diagnose(agent, "terrain", f"no terrain to plan on ({self.load_error})")
            return
        path = Path2D(msg.waypoints_xy)
        goal = msg.goal_s_m if msg.goal_s_m is not None else path.length_m - GOAL_MARGIN_M
        if not goal > msg.start_s_m:
            self._diagnose(agent, "goal_s_m", f"path of {path.length_m:.2f} m is too short to walk "
                                              f"(goal {goal:.2f} m <= start {msg.start_s_m:.2f} m)")
            return
        self._answer(agent, path, start_s_m=msg.start_s_m, goal_s_m=goal, request_id=msg.request_id)

    def _switch(self, agent: str, name: str) -> None:
        """A request names another terrain (the viewer's scenario picker): with ``switch_terrain``
        and a scenario of config/terrains/ by that name, it becomes the world for everyone and
        terrain/mesh is published again; otherwise the request is answered on this terrain."""
        from footfall.terrain.spec import scenario_names

        if not self.params.switch_terrain or name not in scenario_names():
            why = "switch_terrain is off" if not self.params.switch_terrain else "no such scenario"
            self.log.warning("agent %s asked for terrain %r (%s): answering on %r", agent, name, why, self.name_)
            return
        self.log.info("agent %s asked for terrain %r: switching the world from %r", agent, name, self.name_)
        error = self._load(name)
        if error:
            self._diagnose(agent, "terrain", f"{error}; still on {self.name_!r}")
        else:
            self._publish_mesh()

    def _diagnose(self, agent: str, field: str, reason: str) -> None:
        """An error about one agent's request: on ``diagnostics`` with the agent in the header
        (footfall.client turns it into the exception of that agent's walk)."""
        self.log.error("agent %s: %s", agent, reason)
        diag = DiagnosticMsg(level="error", node=self.name, topic=self.resolve("terrain/profile"), field=field,
                             reason=reason[:1024])
        self.publish("diagnostics", diag, agent=agent)

    def profile_along(self, path: Path2D) -> GroundProfile:
        """The ground along ``path``: the spec's own profile on the spec's path, else ray cast."""
        from footfall.terrain.raycast import profile_from_mesh

        spec = self.spec
        if spec is not None and spec.path.waypoints_xy.shape == path.waypoints_xy.shape \
                and np.array_equal(spec.path.waypoints_xy, path.waypoints_xy):
            return spec.profile
        return profile_from_mesh(self.mesh, path, sample_m=self.params.sample_m)

    def _answer(self, agent: str, path: Path2D, *, start_s_m: float, goal_s_m: float, request_id: int) -> None:
        try:
            profile = self.profile_along(path)
        except (FootfallError, ValueError) as exc:
            self._diagnose(agent, "waypoints_xy", str(exc))
            return
        msg = GroundProfileMsg(vertices_sz=np.ascontiguousarray(profile.vertices_sz, dtype="<f8"),
                               waypoints_xy=np.ascontiguousarray(path.waypoints_xy, dtype="<f8"),
                               start_s_m=float(start_s_m), goal_s_m=float(goal_s_m), terrain=self.name_,
                               request_id=int(request_id))
        self.publish("terrain/profile", msg, agent=agent, frame_id="path")
        self.log.info("profile for agent %s: %d vertices, start %.2f m, goal %.2f m", agent,
                      len(profile.vertices_sz), start_s_m, goal_s_m)


NODE = TerrainNode
