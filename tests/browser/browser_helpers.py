"""Helpers of the browser tier (a module with a unique name, so test modules can import it
whatever other tiers' conftest modules are loaded).

Walks are real: a scenario from config/terrains planned by the core planner and animated by the
core gait, so the page shows what the system would stream.
"""

from __future__ import annotations

import functools
import pathlib
import time

import numpy as np
from browser_cdp import non_background_fraction

SHOTS = pathlib.Path(__file__).resolve().parents[2] / "out" / "browser-shots"   # for a human to look at


@functools.lru_cache(maxsize=None)
def real_walk(name: str = "upstairs"):
    """(spec, placed plan, frames, WalkData) of scenario ``name``, planned and animated now."""
    from footfall.core.body import Body
    from footfall.core.gait import generate_frames
    from footfall.core.plan import PlannerConfig
    from footfall.core.walk import place_on_path, plan_walk
    from footfall.terrain.spec import load_terrain
    from footfall.viz.files import walk_from_plan

    spec = load_terrain(name)
    body = Body()
    plan = plan_walk(spec.profile, body, PlannerConfig(), start_s_m=spec.start_s_m,
                     goal_s_m=spec.goal_s_m)
    plan = place_on_path(plan, spec.path, hip_width_m=body.hip_width_m)
    frames = generate_frames(plan, spec.profile, spec.path, body)
    assert plan.status == "complete" and len(frames) > 100
    return spec, plan, frames, walk_from_plan(spec, plan, frames)


def record_walk(path, walk, *, agent: str = "a0"):
    """An MCAP recording of one walk as the pipeline would publish it."""
    from footfall.bus.codec import encode
    from footfall.msg import POINT_NAMES, Header, JointFrameMsg, TerrainMeshMsg
    from footfall.recording.writer import BagWriter
    from footfall.viz.geometry import POINTS
    view_to_wire = np.array([POINTS.index(n) for n in POINT_NAMES])
    with BagWriter(path) as bag:
        v, f = walk.terrain_vertices_m, walk.terrain_faces
        mesh = TerrainMeshMsg(name="upstairs", vertices=np.asarray(v, "<f8"), faces=np.asarray(f, "<u4"))
        bag.write("terrain/mesh", encode(mesh, header=Header(agent="", stamp_ns=1)),
                  log_time_ns=1, publish_time_ns=1, type_name="TerrainMesh")
        for k, pose in enumerate(walk.poses):
            msg = JointFrameMsg(t_s=pose.stamp_ns / 1e9, step_index=pose.step_index,
                                phase=pose.phase, support=pose.support,
                                pelvis_position_m=pose.positions_m[0], pelvis_rpy_rad=np.zeros(3),
                                joint_angles_rad=pose.angles_rad, toe_angles_rad=pose.toe_angles_rad,
                                points_m=np.ascontiguousarray(pose.positions_m[view_to_wire]))
            stamp = 10**9 + pose.stamp_ns
            bag.write("gait/frames", encode(msg, header=Header(seq=k, stamp_ns=stamp, wall_ns=stamp,
                                                               agent=agent)),
                      log_time_ns=stamp, publish_time_ns=stamp, sequence=k, type_name="JointFrame")


def canvas_shot(page, *, min_fraction: float = 0.02, min_leg_px: int = 0,
                timeout_s: float = 45.0) -> np.ndarray:
    """Screenshots until the 3-D canvas shows something (and, with ``min_leg_px``, the
    skeleton's leg colours at full strength: viser fades a new scene in, which takes seconds in
    software WebGL); returns the last one. Each screenshot is itself the wait: no sleeps."""
    deadline = time.monotonic() + timeout_s
    while True:
        dismiss_notifications(page)
        shot = page.screenshot()
        region = canvas_region(page, shot)
        if (non_background_fraction(region) >= min_fraction
                and leg_mask(region).sum() >= min_leg_px):
            return shot
        if time.monotonic() > deadline:
            return shot


def dismiss_notifications(page) -> None:
    """Close viser's toasts (e.g. 'software WebGL detected') so they do not hide the view."""
    page.eval("""document.querySelectorAll('.mantine-Notification-closeButton, '
                 + '[class*="Notification-closeButton"]').forEach(b => b.click())""")


def canvas_region(page, shot: np.ndarray) -> np.ndarray:
    """The part of a screenshot left of viser's side panel and inside the 3-D canvas (the
    static page's own panel sits right of the canvas and draws in the legs' colours)."""
    h, w = shot.shape[:2]
    right = page.eval("""(() => {
        const panel = document.querySelector('.mantine-Paper-root, [class*="Paper"]');
        const canvas = document.querySelector('canvas');
        const edges = [panel && panel.getBoundingClientRect().left,
                       canvas && canvas.getBoundingClientRect().right].filter(x => x > 100);
        return edges.length ? Math.min(...edges) : null; })()""")
    x1 = int(right) if isinstance(right, (int, float)) and 100 < right < w else w
    return shot[int(0.2 * h):int(0.95 * h), : x1]


def leg_mask(shot: np.ndarray) -> np.ndarray:
    """Pixels of the skeleton's leg colours, (h, w) bool: strongly blue (left) or orange (right).

    By hue, not exact value (lighting and antialiasing shift the shade); the thresholds leave
    out the viridis footstep markers (their blue is dull, their yellow has green ~ red).
    """
    r, g, b = (shot[..., k].astype(np.int16) for k in range(3))
    blue = (b - r > 120) & (b - g > 30)
    orange = (r - b > 150) & (r - g > 40)
    return blue | orange


def save(shot: np.ndarray, name: str) -> pathlib.Path:
    from browser_cdp import save_png
    SHOTS.mkdir(parents=True, exist_ok=True)
    path = SHOTS / name
    save_png(shot, path)
    return path
