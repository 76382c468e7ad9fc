"""One walk from files: plan.json + frames.json (issues 2 and 3) or an MCAP recording.

Errors are ``ConfigError`` naming the file (and the field), for the CLI's one-line messages.
"""

from __future__ import annotations

import logging
import pathlib

import numpy as np

from footfall.errors import ConfigError, FootfallError
from footfall.io.jsonfile import load_json
from footfall.viz import geometry as geo
from footfall.viz.walk import StepsView, WalkData, poses_from_frames, steps_from_rows

log = logging.getLogger(__name__)


def _read_json(path: pathlib.Path) -> dict:
    doc = load_json(path)
    if not isinstance(doc, dict):
        raise ConfigError(f"{path}: expected a JSON object at the top")
    return doc


def _terrain_for(name: str, steps: StepsView, poses) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(vertices, faces, path xyz) of scenario ``name`` from config/terrains; when it is not a
    known scenario, a strip under the feet so the walk still has ground under it."""
    try:
        from footfall.terrain.mesh import extrude_profile
        from footfall.terrain.spec import load_terrain
        from footfall.viz.adapt import path_xyz
        spec = load_terrain(name)
        mesh = extrude_profile(spec.profile, spec.path)
        path = path_xyz(spec.profile.vertices_sz, spec.path.waypoints_xy,
                        start_s_m=spec.start_s_m, goal_s_m=spec.goal_s_m)
        return np.asarray(mesh.vertices), np.asarray(mesh.faces), path
    except FootfallError as exc:
        log.warning("terrain %r not loaded (%s): drawing a strip under the feet", name, exc)
    pts = np.array([p.positions_m[0] for p in poses]) if poses else steps.xyz_m
    if len(pts) < 2:
        pts = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    xy = pts[:, :2]
    ground = (np.array([min(p.positions_m[[4, 5, 9, 10], 2]) for p in poses])
              if poses else pts[:, 2])
    keep = np.concatenate([[True], np.hypot(*np.diff(xy, axis=0).T) > 0.05])
    xy, ground = xy[keep], ground[keep]
    v, f = geo.ribbon_mesh(xy, ground, width_m=1.5)
    return v, f, np.column_stack([xy, ground])


def walk_from_files(plan_path: pathlib.Path, frames_path: pathlib.Path) -> WalkData:
    """A walk from ``footfall plan --out plan.json --frames frames.json`` outputs."""
    plan = _read_json(pathlib.Path(plan_path))
    frames = _read_json(pathlib.Path(frames_path))
    if plan.get("format") != "footfall.plan/1":
        raise ConfigError(f"{plan_path}: format must be 'footfall.plan/1', got {plan.get('format')!r}")
    rows = plan.get("steps")
    if not isinstance(rows, list):
        raise ConfigError(f"{plan_path}: steps must be a list")
    steps = steps_from_rows(rows, planning_ms=plan.get("planning_ms", []) or [],
                            status=str(plan.get("status", "complete")), source=str(plan_path))
    poses = poses_from_frames(frames, source=str(frames_path))
    name = str(plan.get("terrain", "walk"))
    v, f, path = _terrain_for(name, steps, poses)
    return WalkData(name=name, terrain_vertices_m=v, terrain_faces=f, path_xyz_m=path,
                    steps=steps, poses=poses, fps=float(frames.get("fps", 60.0)))


class _Collector:
    """A viewer stand-in that keeps everything of a recording (for static pages)."""

    def __init__(self) -> None:
        self.terrain: tuple[np.ndarray, np.ndarray] | None = None
        self.poses: dict[str, list] = {}
        self.steps: dict[str, StepsView] = {}
        self.paths: dict[str, np.ndarray] = {}

    def set_terrain(self, v, f) -> None:
        self.terrain = (v, f)

    def add_pose(self, agent, pose, *, wall_lag_ms=float("nan")) -> None:
        track = self.poses.setdefault(agent, [])
        if track and pose.stamp_ns <= track[-1].stamp_ns:
            track.clear()   # a new walk of this agent: keep the last one whole
        track.append(pose)

    def set_steps(self, agent, steps) -> None:
        self.steps[agent] = steps

    def set_path(self, agent, path) -> None:
        self.paths[agent] = path


def feed_recording(path: pathlib.Path, viewer) -> int:
    """Decode every viewer topic of an MCAP recording into ``viewer``; returns messages used."""
    from footfall.bus.codec import decode
    from footfall.msg import topic_info
    from footfall.recording.reader import iter_messages
    from footfall.viz.adapt import ViewerFeed
    path = pathlib.Path(path)
    if not path.exists():
        raise ConfigError(f"{path}: no such file")
    feed = ViewerFeed(viewer)
    wanted = {"terrain/mesh", "terrain/profile", "planner/footsteps", "gait/frames",
              "gait/frames_batch"}
    used = bad = 0
    for rec in iter_messages(path):
        info = topic_info(rec.topic)   # namespaced topics (ns/gait/frames) count too
        if info is None or info.name not in wanted:
            continue
        try:
            msg = decode(rec.payload, info.type, topic=rec.topic)
        except FootfallError as exc:
            bad += 1
            log.warning("%s: skipped a bad message: %s", path, exc)
            continue
        feed.handle(msg, recv_wall_ns=rec.log_time_ns)
        used += 1
    if bad:
        log.warning("%s: %d messages did not decode and were skipped", path, bad)
    return used


def walk_from_recording(path: pathlib.Path, *, agent: str | None = None) -> WalkData:
    """The walk of ``agent`` (default: the first agent with frames) in a recording."""
    col = _Collector()
    feed_recording(path, col)
    if not col.poses:
        raise ConfigError(f"{path}: no gait/frames in the recording")
    if agent is None:
        agent = next(iter(col.poses))
    if agent not in col.poses:
        raise ConfigError(f"{path}: no agent {agent!r} (agents: {', '.join(col.poses)})")
    poses = tuple(col.poses[agent])
    steps = col.steps.get(agent, StepsView.empty())
    if col.terrain is not None:
        v, f = col.terrain
        path_xyz = col.paths.get(agent, np.zeros((0, 3)))
    else:
        v, f, path_xyz = _terrain_for("", steps, poses)
    return WalkData(name=pathlib.Path(path).stem, terrain_vertices_m=v, terrain_faces=f,
                    path_xyz_m=path_xyz, steps=steps, poses=poses, agent=agent or "walker")


def walk_from_plan(spec, plan, frames, *, agent: str = "walker") -> WalkData:
    """A walk straight from the core: a ``TerrainSpec``, its placed ``WalkPlan`` and the gait's
    ``Frames`` (footfall.core.gait), with no files in between."""
    from footfall.terrain.mesh import extrude_profile
    from footfall.viz.adapt import path_xyz
    from footfall.viz.timeline import Pose
    from footfall.viz.walk import steps_from_footsteps
    mesh = extrude_profile(spec.profile, spec.path)
    path = path_xyz(spec.profile.vertices_sz, spec.path.waypoints_xy, start_s_m=spec.start_s_m,
                    goal_s_m=spec.goal_s_m)
    steps = steps_from_footsteps(plan.steps, planning_ms=plan.planning_ms, status=plan.status)
    supports, phases = frames.support_names, frames.phase_names
    poses = tuple(Pose(stamp_ns=int(round(float(frames.t_s[i]) * 1e9)),
                       positions_m=frames.positions_m[i], angles_rad=frames.angles_rad[i],
                       step_index=int(frames.step_index[i]), phase=phases[i], support=supports[i],
                       toe_angles_rad=frames.toe_angles_rad[i])
                  for i in range(len(frames)))
    return WalkData(name=spec.name, terrain_vertices_m=np.asarray(mesh.vertices),
                    terrain_faces=np.asarray(mesh.faces), path_xyz_m=path, steps=steps,
                    poses=poses, agent=agent)


def walk_of_scenario(name: str, *, planner: str = "bfp", agent: str = "walker") -> WalkData:
    """Plan and animate scenario ``name`` (config/terrains/) in this process, with the core
    planner and gait: what the pipeline would stream, without the pipeline."""
    from footfall.core.body import Body
    from footfall.core.gait import generate_frames
    from footfall.core.plan import PlannerConfig
    from footfall.core.walk import place_on_path, plan_walk
    from footfall.terrain.spec import load_terrain

    spec = load_terrain(name)
    body = Body()
    plan = plan_walk(spec.profile, body, PlannerConfig(kind=planner), start_s_m=spec.start_s_m,
                     goal_s_m=spec.goal_s_m)
    plan = place_on_path(plan, spec.path, hip_width_m=body.hip_width_m)
    frames = generate_frames(plan, spec.profile, spec.path, body)
    if plan.status != "complete":
        log.warning("scenario %s: plan %s (%s); showing the steps up to %.2f m", name,
                    plan.status, plan.reason, plan.reached_s_m)
    return walk_from_plan(spec, plan, frames, agent=agent)
