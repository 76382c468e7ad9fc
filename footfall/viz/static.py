"""A self-contained HTML page of one walk that opens with no server (``footfall view --static``).

viser 1.1.1 does the heavy part: ``ViserServer.get_scene_serializer()`` records scene messages
with ``insert_sleep`` between frames, and ``StateSerializer.as_html()`` embeds the recording
(zstd + base64, in ``window.__VISER_EMBED_DATA__``) into its single-file client, which plays it
back with its own play/pause/scrub bar. We build the scene, pace the frames, and append the
side panel (``static_panel.py``: readout, timeline, both legs' angle plots, energy and planning
time per step) that follows viser's playback clock.
"""

from __future__ import annotations

import logging
import pathlib

import numpy as np
from footfall.viz.server import start_server, stop_server

from footfall.viz.scene import SceneLayer
from footfall.viz.static_panel import add_panel, panel_data
from footfall.viz.walk import WalkData

log = logging.getLogger(__name__)

DEFAULT_FPS = 30.0   # the page's frame rate: enough for a smooth walk, half the file of 60


def _resample(walk: WalkData, fps: float) -> list[int]:
    """Indices of the poses to keep so the page plays at about ``fps``."""
    if not walk.poses:
        return []
    stamps = np.array([p.stamp_ns for p in walk.poses], dtype=np.int64)
    period_ns = int(1e9 / fps)
    wanted = np.arange(stamps[0], stamps[-1] + 1, period_ns)
    idx = np.clip(np.searchsorted(stamps, wanted, side="right") - 1, 0, len(stamps) - 1)
    return sorted(set(idx.tolist()) | {len(stamps) - 1})


def walk_html(walk: WalkData, *, fps: float = DEFAULT_FPS, dark_mode: bool = False) -> str:
    """The page as a string: terrain, path, energy-coloured footsteps, and the skeleton animated
    with the swing curves of the current step, paced at the walk's own timing."""
    if not fps > 0:
        raise ValueError(f"static page fps must be > 0, got {fps!r}")
    server = start_server(host="127.0.0.1", port=0)
    try:
        layer = SceneLayer(server)
        layer.set_terrain(walk.terrain_vertices_m, walk.terrain_faces)
        if len(walk.path_xyz_m) >= 2:
            layer.set_path(walk.agent, walk.path_xyz_m)
        layer.set_steps(walk.agent, walk.steps)
        keep = _resample(walk, fps)
        if keep:
            first = walk.poses[keep[0]]
            layer.set_pose(walk.agent, first.positions_m)
            layer.set_swings(walk.agent, walk.steps, first.step_index)
            centre = np.mean([walk.poses[i].positions_m[0] for i in keep], axis=0)
            span = np.ptp([walk.poses[i].positions_m[0] for i in keep], axis=0)
            layer.frame_view(centre - (0, 0, 0.5), distance_m=max(2.5, 0.9 * float(span.max())))
        serializer = server.get_scene_serializer()
        if keep:
            # The player does not reset the scene when it loops: restate the first pose at t = 0
            # so a loop starts from the first frame, not from the last one.
            layer.set_pose(walk.agent, walk.poses[keep[0]].positions_m)
            layer.set_swings(walk.agent, walk.steps, walk.poses[keep[0]].step_index)
        prev_ns = walk.poses[keep[0]].stamp_ns if keep else 0
        shown_step = walk.poses[keep[0]].step_index if keep else -1
        for i in keep[1:]:
            pose = walk.poses[i]
            serializer.insert_sleep((pose.stamp_ns - prev_ns) / 1e9)
            prev_ns = pose.stamp_ns
            layer.set_pose(walk.agent, pose.positions_m)
            if pose.step_index != shown_step:
                layer.set_swings(walk.agent, walk.steps, pose.step_index)
                shown_step = pose.step_index
        html = add_panel(serializer.as_html(dark_mode=dark_mode), panel_data(walk, keep))
    finally:
        stop_server(server)
    log.info("static page of %s: %d frames, %d steps, %.1f MB", walk.name, len(keep),
             len(walk.steps), len(html) / 1e6)
    return html


def write_walk_html(walk: WalkData, out: pathlib.Path, *, fps: float = DEFAULT_FPS) -> pathlib.Path:
    """Write ``walk_html`` to ``out`` (parent folders created)."""
    out = pathlib.Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(walk_html(walk, fps=fps), encoding="utf-8")
    return out
