"""visualiser node: a browser 3-D view of the bus (footfall.viz over viser) that can send walks.

- Subscribes terrain/mesh, terrain/profile, planner/footsteps, gait/frames, gait/skeleton; all
  go into the viewer's bounded per-agent buffers (footfall.viz.viewer), drawn at ``display_hz``.
  The broker's latched cache gives a visualiser that starts late the terrain, paths and plans.
- Publishes nav/path when a user clicks the terrain, types a goal or picks a scenario (the
  scenario's own path, start and goal, with ``terrain`` = its name for a terrain node that
  can switch; today's terrain node answers on the terrain it loaded). viser
  calls back on its own threads and ZeroMQ sockets are single-threaded, so requests wait in a
  small bounded queue that a 20 Hz timer of the node's own loop drains.
- Serves http://HOST:PORT/ (loopback by default). ``stats_out``: a JSON file written on stop
  with frames received and lag percentiles (receive wall time minus the header's wall time).
- Yields to the pipeline: the render thread keeps to ``cpu_budget`` of one core, and with
  ``sched_idle`` (the default) every thread of the process runs under Linux's SCHED_IDLE
  policy, so the node only gets CPU time no other process wants. ``nice`` alone is weaker: a
  nice-10 process still takes ~10 % of a core from busy nice-0 neighbours and, once running,
  delays their wake-ups by up to a scheduler slice (see docs/viewer.md, "Measured").
"""

from __future__ import annotations

import collections
import json
import os
import pathlib
import threading
import time
from dataclasses import dataclass

import numpy as np

from footfall.bus.node import Node, timer
from footfall.msg import (
    POINT_NAMES, FootstepPlanMsg, GroundProfileMsg, JointFrameMsg, PathRequestMsg, SkeletonMsg,
    TerrainMeshMsg,
)
from footfall.viz import adapt
from footfall.viz.adapt import ViewerFeed
from footfall.viz.geometry import POINTS

MAX_PENDING_REQUESTS = 16
LAG_WINDOW = 20_000          # lags kept for the percentiles (a ring: bounded memory)


@dataclass(frozen=True, slots=True, kw_only=True)
class VisualiserParams:
    host: str = "127.0.0.1"      # bind address of the page; 0.0.0.0 exposes it to the network
    port: int = 8080
    display_hz: float = 30.0     # at most this many skeleton updates per agent per second
    history_s: float = 60.0      # seconds of frames kept per agent for scrubbing (at 60 fps)
    stats_out: str = ""          # JSON file written on stop (frames, lag p50/p99), "" = none
    cpu_budget: float = 0.1      # render thread: at most this share of one core (ticks spaced out)
    sched_idle: bool = True      # run under SCHED_IDLE (Linux): only CPU nothing else wants

    def __post_init__(self) -> None:
        if not 0 <= self.port <= 65535:
            raise ValueError("port must be in 0..65535")
        if not (self.display_hz > 0 and self.history_s > 0):
            raise ValueError("display_hz and history_s must be > 0")
        if not 0 < self.cpu_budget <= 1:
            raise ValueError("cpu_budget must be in (0, 1] (a share of one core)")


class VisualiserNode(Node):
    subscribes = {"terrain/mesh": TerrainMeshMsg, "terrain/profile": GroundProfileMsg,
                  "planner/footsteps": FootstepPlanMsg, "gait/frames": JointFrameMsg,
                  "gait/skeleton": SkeletonMsg}
    publishes = {"nav/path": PathRequestMsg}
    Params = VisualiserParams

    def setup(self) -> None:
        from footfall.errors import ConfigError
        from footfall.terrain.spec import scenario_names
        try:
            from footfall.viz.viewer import Viewer
        except ImportError as exc:
            raise ConfigError(f"visualiser: needs viser, the optional [viz] extra "
                              f"(pip install -e '.[viz]'): {exc}") from None

        p = self.params
        if p.sched_idle:
            self.sched_idle_threads = set_sched_idle()   # before viser starts its threads
        self._requests: collections.deque = collections.deque(maxlen=MAX_PENDING_REQUESTS)
        self._requests_lock = threading.Lock()
        self._request_id = 0
        self._lags_ms = np.full(LAG_WINDOW, np.nan)
        self._lag_i = 0
        self.frames = 0
        self.terrain_name = ""
        self.viewer = Viewer(host=p.host, port=p.port, display_hz=p.display_hz,
                             track_capacity=max(2, int(p.history_s * 60)),
                             scenarios=scenario_names(), on_path_request=self._queue_path,
                             on_scenario=self._queue_scenario, cpu_budget=p.cpu_budget)
        self.feed = ViewerFeed(self.viewer)
        self.viewer.start()
        if p.sched_idle:
            self.sched_idle_threads += set_sched_idle()  # viser's threads inherit; this is a check
        self.log.info("visualiser at http://%s:%d/", p.host, self.viewer.port)

    # inputs ---------------------------------------------------------------------------------
    def on_mesh(self, msg: TerrainMeshMsg, topic: str) -> None:
        self.terrain_name = msg.name
        self.feed.handle(msg)

    def on_profile(self, msg: GroundProfileMsg, topic: str) -> None:
        self.feed.handle(msg)

    def on_footsteps(self, msg: FootstepPlanMsg, topic: str) -> None:
        self.feed.handle(msg)

    def on_frames(self, msg: JointFrameMsg, topic: str) -> None:
        now_ns = time.time_ns()
        if msg.header.wall_ns:
            self._lags_ms[self._lag_i % LAG_WINDOW] = (now_ns - msg.header.wall_ns) / 1e6
            self._lag_i += 1
        self.frames += 1
        self.feed.handle(msg, recv_wall_ns=now_ns)

    def on_skeleton(self, msg: SkeletonMsg, topic: str) -> None:
        """Follow the publisher's point order when it names every point we draw."""
        names = tuple(msg.point_names)
        if names != POINT_NAMES and set(POINTS) <= set(names):
            adapt.WIRE_TO_VIEW = np.array([names.index(n) for n in POINTS])
            self.log.info("gait/skeleton reorders the points: %s", names)

    # outputs (requests come from viser threads; published from the node's loop) ------------
    def _queue_path(self, agent: str, waypoints_xy: np.ndarray) -> None:
        with self._requests_lock:
            self._requests.append((agent, np.asarray(waypoints_xy, dtype="<f8"), "", 0.0, None))

    def _queue_scenario(self, name: str) -> None:
        from footfall.errors import FootfallError
        from footfall.terrain.spec import load_terrain
        try:
            spec = load_terrain(name)
        except FootfallError as exc:
            self.log.warning("scenario %s: %s", name, exc)
            return
        agent = self.viewer.selected or "a0"
        if self.terrain_name and self.terrain_name != spec.name:
            self.viewer.notify(f"Scenario {spec.name}", f"sent its path for {agent}; the terrain node "
                               f"switches from '{self.terrain_name}' to it (unless its "
                               "switch_terrain param is off)")
        with self._requests_lock:
            self._requests.append((agent, np.asarray(spec.path.waypoints_xy, dtype="<f8"), spec.name,
                                   spec.start_s_m, spec.goal_s_m))

    @timer(0.05)
    def send_requests(self) -> None:
        with self._requests_lock:
            pending = list(self._requests)
            self._requests.clear()
        for agent, waypoints, terrain, start_s_m, goal_s_m in pending:
            self._request_id += 1
            msg = PathRequestMsg(waypoints_xy=np.ascontiguousarray(waypoints), terrain=terrain,
                                 start_s_m=float(start_s_m), goal_s_m=goal_s_m,
                                 request_id=self._request_id)
            self.publish("nav/path", msg, agent=agent, frame_id="world")
            self.log.info("nav/path for %s: %s", agent, np.round(waypoints, 3).tolist())

    def lag_stats(self) -> dict[str, float]:
        lags = self._lags_ms[~np.isnan(self._lags_ms)]
        if not len(lags):
            return {"frames": self.frames, "lag_p50_ms": float("nan"), "lag_p99_ms": float("nan")}
        return {"frames": self.frames, "lag_p50_ms": float(np.percentile(lags, 50)),
                "lag_p99_ms": float(np.percentile(lags, 99)),
                "lag_max_ms": float(lags.max()), "updates_sent": self.viewer.updates_sent,
                "ticks": self.viewer.ticks, "late_ticks": self.viewer.late_ticks,
                "deferred": self.viewer.deferred, "tick_cpu_ms": 1e3 * self.viewer.tick_cpu_s,
                "sched_idle_threads": getattr(self, "sched_idle_threads", 0)}

    def on_stop(self) -> None:
        stats = self.lag_stats()
        self.log.info("visualiser: %d frames, lag p50 %.2f ms, p99 %.2f ms", stats["frames"],
                      stats["lag_p50_ms"], stats["lag_p99_ms"])
        if self.params.stats_out:
            pathlib.Path(self.params.stats_out).write_text(json.dumps(stats))
        self.viewer.close()


def set_sched_idle() -> int:
    """Put every thread of this process under SCHED_IDLE (threads started later inherit it).

    Returns how many threads were changed; 0 where the OS has no SCHED_IDLE (then the launch
    file's ``nice`` is what is left)."""
    policy = getattr(os, "SCHED_IDLE", None)
    if policy is None:
        return 0
    changed = 0
    for tid in os.listdir("/proc/self/task"):
        try:
            if os.sched_getscheduler(int(tid)) != policy:
                os.sched_setscheduler(int(tid), policy, os.sched_param(0))
                changed += 1
        except OSError:      # a thread that just ended
            continue
    return changed


NODE = VisualiserNode
