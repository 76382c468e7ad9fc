"""The live viewer: bounded per-agent state fed from any thread, drawn at the display rate.

Feeding (``add_pose``, ``set_steps``, ...) only writes into bounded buffers under a lock; a
render thread wakes ``display_hz`` times a second on a deadline schedule and pushes at most one
skeleton update per agent per tick to viser. So a crowd streaming at 60 fps each never builds a
queue: the view shows the newest frame (or the scrubbed instant) and skips the rest. Browsers
that connect late get the current scene from viser's own state buffer (latched, in effect).
"""

from __future__ import annotations

import dataclasses
import logging
import threading
import time
from collections.abc import Callable, Sequence

import numpy as np

from footfall.viz.scene import SceneLayer
from footfall.viz.server import start_server, stop_server
from footfall.viz.timeline import Playback, Pose, Track
from footfall.viz.walk import StepsView

log = logging.getLogger(__name__)

FOLLOW_OFFSET_M = np.array([-2.0, -3.2, 1.6])      # camera from the walker: behind-left, above
PathRequestFn = Callable[[str, np.ndarray], None]   # (agent, waypoints (m, 2) xy metres)
ScenarioFn = Callable[[str], None]                  # scenario name (config/terrains/NAME.yaml)


@dataclasses.dataclass(slots=True)
class AgentState:
    """What the viewer holds for one agent (all bounded)."""

    track: Track
    steps: StepsView = dataclasses.field(default_factory=StepsView.empty)
    steps_dirty: bool = False
    path_xyz_m: np.ndarray | None = None
    path_dirty: bool = False
    shown_stamp_ns: int | None = None
    shown_step: int | None = None
    frames_received: int = 0
    lag_ms: float = float("nan")   # receive wall time minus header wall time, last frame


class Viewer:
    """A viser server with footfall's scene, timeline and GUI.

    ``on_path_request(agent, waypoints_xy)`` is called (from a viser thread) when a user clicks
    the terrain or types a goal; ``on_scenario(name)`` when one is picked. Nothing is queued for
    them: a request is one call.
    """

    def __init__(self, *, host: str = "127.0.0.1", port: int = 8080, display_hz: float = 30.0,
                 track_capacity: int = 3600, scenarios: Sequence[str] = (),
                 on_path_request: PathRequestFn | None = None,
                 on_scenario: ScenarioFn | None = None, gui: bool = True) -> None:
        if not display_hz > 0:
            raise ValueError(f"display_hz must be > 0, got {display_hz!r}")
        self.server = start_server(host=host, port=port)
        self.layer = SceneLayer(self.server)
        self.layer.on_terrain_click = self._terrain_clicked
        self.display_hz = float(display_hz)
        self.track_capacity = int(track_capacity)
        self.on_path_request = on_path_request
        self.on_scenario = on_scenario
        self.playback = Playback()
        self.agents: dict[str, AgentState] = {}
        self.selected: str | None = None
        self.follow = True
        self.ticks = 0
        self.updates_sent = 0
        self.late_ticks = 0
        self._lock = threading.Lock()
        self._frames_cv = threading.Condition(self._lock)
        self._terrain: tuple[np.ndarray, np.ndarray] | None = None
        self._terrain_dirty = False
        self._stop = threading.Event()
        self._framed: set[int] = set()
        self._thread: threading.Thread | None = None
        self.panel = None
        if gui:
            from footfall.viz.panel import Panel   # the GUI is optional (benchmarks run without)
            self.panel = Panel(self, scenarios=scenarios)

    @property
    def port(self) -> int:
        return self.server.get_port()

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}/"

    # feeding (any thread) -----------------------------------------------------------------
    def _agent(self, agent: str) -> AgentState:
        state = self.agents.get(agent)
        if state is None:
            state = self.agents[agent] = AgentState(track=Track(self.track_capacity))
            if self.selected is None:
                self.selected = agent
        return state

    def set_terrain(self, vertices_m: np.ndarray, faces: np.ndarray) -> None:
        with self._lock:
            self._terrain = (np.asarray(vertices_m), np.asarray(faces))
            self._terrain_dirty = True

    def add_pose(self, agent: str, pose: Pose, *, wall_lag_ms: float = float("nan")) -> None:
        with self._lock:
            state = self._agent(agent)
            state.track.append(pose)
            state.frames_received += 1
            state.lag_ms = wall_lag_ms
            self._frames_cv.notify_all()

    def set_steps(self, agent: str, steps: StepsView) -> None:
        with self._lock:
            state = self._agent(agent)
            state.steps, state.steps_dirty = steps, True

    def set_path(self, agent: str, path_xyz_m: np.ndarray) -> None:
        with self._lock:
            state = self._agent(agent)
            state.path_xyz_m, state.path_dirty = np.asarray(path_xyz_m, dtype=np.float64), True

    def _count(self, agent: str | None) -> int:
        if agent is not None:
            return self.agents[agent].frames_received if agent in self.agents else 0
        return sum(a.frames_received for a in self.agents.values())

    def clear_agent(self, agent: str) -> None:
        """Forget an agent's frames (a new walk replaces the one on screen)."""
        with self._lock:
            state = self.agents.get(agent)
            if state is not None:
                state.track.clear()
                state.shown_stamp_ns = state.shown_step = None

    def replay_from_start(self) -> None:
        """Play what is buffered from its oldest frame (offline viewing: the whole walk is there)."""
        with self._lock:
            oldest, _ = self.window()
            if oldest is not None:
                self.playback.scrub(oldest)
                self.playback.play()

    def frames_received(self, agent: str | None = None) -> int:
        with self._lock:
            return self._count(agent)

    def wait_for_frames(self, count: int, *, agent: str | None = None,
                        timeout_s: float = 10.0) -> bool:
        """Block until ``count`` frames (of ``agent``, or in all) have arrived; False on timeout."""
        with self._frames_cv:
            return self._frames_cv.wait_for(lambda: self._count(agent) >= count, timeout=timeout_s)

    # requests (viser threads) -------------------------------------------------------------
    def _terrain_clicked(self, hit_xyz: np.ndarray, _client_id: int) -> None:
        self.request_goal(hit_xyz[:2])

    def request_goal(self, goal_xy: np.ndarray) -> bool:
        """Ask for a path from the selected agent's pelvis to ``goal_xy``; False if no agent."""
        goal = np.asarray(goal_xy, dtype=np.float64).reshape(2)
        with self._lock:
            agent = self.selected
            state = self.agents.get(agent) if agent is not None else None
            start = None
            if state is not None and len(state.track):
                start = state.track.pose(len(state.track) - 1).positions_m[0, :2]
        if agent is None or self.on_path_request is None:
            log.info("goal %s ignored: no agent selected or no path publisher", goal)
            return False
        if start is None or np.hypot(*(goal - start)) < 1e-3:
            start = goal - (1.0, 0.0) if start is None else start
        waypoints = np.stack([start, goal])
        log.info("path request for %s: %s -> %s", agent, start.round(3), goal.round(3))
        self.layer.set_goal(np.array([goal[0], goal[1], self._ground_z(goal)]))
        self.on_path_request(agent, waypoints)
        return True

    def _ground_z(self, xy: np.ndarray) -> float:
        from footfall.viz.geometry import ray_mesh_hit
        if self._terrain is None:
            return 0.0
        hit = ray_mesh_hit(np.array([xy[0], xy[1], 1e3]), np.array([0.0, 0.0, -1.0]),
                           *self._terrain)
        return 0.0 if hit is None else float(hit[2])

    # drawing (render thread) --------------------------------------------------------------
    def start(self) -> "Viewer":
        if self._thread is None:
            self._thread = threading.Thread(target=self._run, name="viewer-render", daemon=True)
            self._thread.start()
        return self

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
        stop_server(self.server)

    def _run(self) -> None:
        period = 1.0 / self.display_hz
        next_tick = time.monotonic()
        last = next_tick
        while not self._stop.is_set():
            now = time.monotonic()
            try:
                self.tick(now - last)
            except Exception:  # a draw error must not stop the view; it is logged with its cause
                log.exception("viewer tick failed")
            last = now
            next_tick += period
            delay = next_tick - time.monotonic()
            if delay < 0:
                self.late_ticks += 1
                next_tick = time.monotonic()   # skip missed ticks rather than bursting to catch up
                delay = 0.0
            self._stop.wait(delay)

    def window(self) -> tuple[int | None, int | None]:
        olds = [a.track.oldest_ns for a in self.agents.values() if len(a.track)]
        news = [a.track.newest_ns for a in self.agents.values() if len(a.track)]
        return (min(olds), max(news)) if olds else (None, None)

    def tick(self, wall_dt_s: float) -> None:
        """Draw what changed since the last tick (at most one pose per agent)."""
        with self._lock:
            oldest, newest = self.window()
            view_ns = self.playback.advance(wall_dt_s, oldest_ns=oldest, newest_ns=newest)
            terrain = self._terrain if self._terrain_dirty else None
            self._terrain_dirty = False
            work = []
            for agent, state in self.agents.items():
                idx = state.track.index_at(view_ns)
                pose = None
                if idx is not None and state.track.stamp(idx) != state.shown_stamp_ns:
                    pose = state.track.pose(idx)
                    state.shown_stamp_ns = pose.stamp_ns
                steps = state.steps if state.steps_dirty else None
                path = state.path_xyz_m if state.path_dirty else None
                state.steps_dirty = state.path_dirty = False
                work.append((agent, state, pose, steps, path))
        with self.server.atomic():
            if terrain is not None:
                self.layer.set_terrain(*terrain)
                lo, hi = terrain[0].min(axis=0), terrain[0].max(axis=0)
                self.layer.frame_view((lo + hi) / 2,
                                      distance_m=float(np.clip(0.6 * (hi - lo).max(), 3.0, 12.0)))
            for agent, state, pose, steps, path in work:
                if steps is not None:
                    self.layer.set_steps(agent, steps)
                    state.shown_step = None
                if path is not None:
                    self.layer.set_path(agent, path)
                if pose is not None:
                    self.layer.set_pose(agent, pose.positions_m)
                    self.updates_sent += 1
                    if pose.step_index != state.shown_step:
                        self.layer.set_swings(agent, state.steps, pose.step_index)
                        state.shown_step = pose.step_index
                    if agent == self.selected and self.follow:
                        self._follow(pose)
        self.ticks += 1
        if self.panel is not None:
            self.panel.refresh(view_ns)

    def _follow(self, pose: Pose) -> None:
        """Move each browser's camera with the selected pelvis. A browser seen for the first
        time is placed behind-left of the walker (FOLLOW_OFFSET_M); after that viser's
        ``position`` setter translates the camera and its look-at point together, so the
        user's orbit and zoom are kept and only the target travels with the walker."""
        target = pose.positions_m[0] - (0.0, 0.0, 0.45)
        for client_id, client in self.server.get_clients().items():
            cam = client.camera
            try:
                look_at = np.asarray(cam.look_at)
            except AssertionError:   # viser asserts until the browser reported its camera once
                continue
            if client_id not in self._framed:
                self._framed.add(client_id)
                with client.atomic():
                    cam.position = target + FOLLOW_OFFSET_M
                    cam.look_at = target
                continue
            delta = target - look_at
            if np.linalg.norm(delta) > 1e-4:
                cam.position = np.asarray(cam.position) + delta

    def notify(self, title: str, body: str) -> None:
        """A short message in every connected browser."""
        for client in self.server.get_clients().values():
            client.add_notification(title, body, auto_close_seconds=8.0)

    def snapshot(self, agent: str) -> Pose | None:
        """The newest pose of ``agent`` (a copy), or None."""
        with self._lock:
            state = self.agents.get(agent)
            if state is None or not len(state.track):
                return None
            return state.track.pose(len(state.track) - 1)
