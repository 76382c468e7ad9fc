"""The live viewer: bounded per-agent state fed from any thread, drawn at the display rate.

Feeding (``add_pose``, ``set_steps``, ...) only writes into bounded buffers under a lock; a
render thread wakes ``display_hz`` times a second on a deadline schedule and pushes at most one
skeleton update per agent per tick to viser. So a crowd streaming at 60 fps each never builds a
queue: the view shows the newest frame (or the scrubbed instant) and skips the rest. Browsers
that connect late get the current scene from viser's own state buffer (latched, in effect).

The render thread's CPU is bounded, so a viewer on the pipeline's machine does not take time the
gait generator needs: plan updates are coalesced per agent (a marker rebuild at most every
``STEPS_MIN_INTERVAL_S``), a tick rebuilds at most ``MAX_REBUILDS_PER_TICK`` footstep/path
nodes and ``MAX_SWINGS_PER_TICK`` swing curves (the rest wait for the next ticks), and when a
tick's own CPU time would exceed ``cpu_budget`` of one core at ``display_hz`` the ticks are
spaced out instead.
"""

from __future__ import annotations

import dataclasses
import logging
import threading
import time
from collections.abc import Callable, Sequence

import numpy as np

from footfall.viz.follow import FOLLOW_OFFSET_M, CameraFollow, follow_target  # noqa: F401 (re-exported)
from footfall.viz.scene import SceneLayer
from footfall.viz.server import start_server, stop_server
from footfall.viz.timeline import Playback, Pose, Track
from footfall.viz.walk import StepsView

log = logging.getLogger(__name__)

STEPS_MIN_INTERVAL_S = 0.5   # a planner sends a plan in pieces (~4 per agent per walk start)
MAX_REBUILDS_PER_TICK = 2    # footstep-marker / path node rebuilds per tick (a crowd's burst)
MAX_SWINGS_PER_TICK = 6      # swing-curve redraws per tick (20 agents step ~40 times a second)
CPU_EWMA = 0.2               # weight of the newest tick in the render CPU average
PathRequestFn = Callable[[str, np.ndarray], None]   # (agent, waypoints (m, 2) xy metres)
ScenarioFn = Callable[[str], None]                  # scenario name (config/terrains/NAME.yaml)


@dataclasses.dataclass(slots=True)
class AgentState:
    """What the viewer holds for one agent (all bounded)."""

    track: Track
    steps: StepsView = dataclasses.field(default_factory=StepsView.empty)
    steps_dirty: bool = False
    steps_drawn_s: float = -1e9     # monotonic time of the last marker rebuild
    path_xyz_m: np.ndarray | None = None
    path_dirty: bool = False
    shown_stamp_ns: int | None = None
    shown_step: int | None = None   # step whose swing curves are drawn
    pose_step: int | None = None    # step of the pose on screen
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
                 on_scenario: ScenarioFn | None = None, gui: bool = True,
                 cpu_budget: float = 0.1) -> None:
        if not display_hz > 0:
            raise ValueError(f"display_hz must be > 0, got {display_hz!r}")
        if not 0 < cpu_budget <= 1:
            raise ValueError(f"cpu_budget must be in (0, 1] of one core, got {cpu_budget!r}")
        self.server = start_server(host=host, port=port)
        self.layer = SceneLayer(self.server)
        self.layer.on_terrain_click = self._terrain_clicked
        # An initial camera from the start: viser 1.1.1 resets a connected browser's camera to
        # the first initial camera it receives, so one set only when the terrain came would
        # throw every browser that connected before it off the walker it follows.
        self.layer.frame_view(np.zeros(3))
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
        self.cpu_budget = float(cpu_budget)
        self.tick_cpu_s = 0.0          # moving average of one tick's CPU time (render thread)
        self.deferred = 0              # rebuilds put off to a later tick by the per-tick caps
        self._lock = threading.Lock()
        self._frames_cv = threading.Condition(self._lock)
        self._terrain: tuple[np.ndarray, np.ndarray] | None = None
        self._terrain_dirty = False
        self._stop = threading.Event()
        self.camera_follow = CameraFollow(self.server)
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
                state.shown_stamp_ns = state.shown_step = state.pose_step = None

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

    def period_s(self) -> float:
        """Seconds between ticks: 1 / display_hz, longer when ticks cost more than the budget."""
        return max(1.0 / self.display_hz, self.tick_cpu_s / self.cpu_budget)

    def _run(self) -> None:
        next_tick = time.monotonic()
        last = next_tick
        while not self._stop.is_set():
            now = time.monotonic()
            cpu0 = time.thread_time()
            try:
                self.tick(now - last)
            except Exception:  # a draw error must not stop the view; it is logged with its cause
                log.exception("viewer tick failed")
            cpu = time.thread_time() - cpu0
            self.tick_cpu_s += CPU_EWMA * (cpu - self.tick_cpu_s)
            last = now
            next_tick += self.period_s()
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
        """Draw what changed since the last tick: at most one pose per agent (all in one
        message), and a bounded number of marker, path and swing rebuilds."""
        mono = time.monotonic()
        with self._lock:
            oldest, newest = self.window()
            view_ns = self.playback.advance(wall_dt_s, oldest_ns=oldest, newest_ns=newest)
            terrain = self._terrain if self._terrain_dirty else None
            self._terrain_dirty = False
            poses: dict[str, Pose] = {}
            focus = None           # the selected agent's pose on screen (the camera's walker)
            rebuilds = []          # (agent, state, steps or None, path or None)
            for agent, state in self.agents.items():
                idx = state.track.index_at(view_ns)
                if idx is not None and state.track.stamp(idx) != state.shown_stamp_ns:
                    pose = poses[agent] = state.track.pose(idx)
                    state.shown_stamp_ns, state.pose_step = pose.stamp_ns, pose.step_index
                if agent == self.selected and self.follow and idx is not None:
                    focus = poses[agent] if agent in poses else state.track.pose(idx)
            # The capped work starts at a different agent each tick, so none waits for ever.
            order = list(self.agents.items())
            if order:
                k = self.ticks % len(order)
                order = order[k:] + order[:k]
            for agent, state in order:
                want_steps = state.steps_dirty and mono - state.steps_drawn_s >= STEPS_MIN_INTERVAL_S
                if not (want_steps or state.path_dirty):
                    continue
                if len(rebuilds) >= MAX_REBUILDS_PER_TICK:
                    self.deferred += 1
                    continue
                steps = state.steps if want_steps else None
                path = state.path_xyz_m if state.path_dirty else None
                if want_steps:
                    state.steps_dirty, state.steps_drawn_s = False, mono
                state.path_dirty = False
                rebuilds.append((agent, state, steps, path))
            swings = []
            for agent, state in order:
                step = state.pose_step
                if step is not None and step != state.shown_step:
                    if len(swings) >= MAX_SWINGS_PER_TICK:
                        self.deferred += 1
                        continue
                    swings.append((agent, state, state.steps, step))
        with self.server.atomic():
            if terrain is not None:
                self.layer.set_terrain(*terrain)
                lo, hi = terrain[0].min(axis=0), terrain[0].max(axis=0)
                self.layer.frame_view((lo + hi) / 2,
                                      distance_m=float(np.clip(0.6 * (hi - lo).max(), 3.0, 12.0)))
            for agent, state, steps, path in rebuilds:
                if steps is not None:
                    self.layer.set_steps(agent, steps)
                    state.shown_step = None        # its swing curves come from the new plan
                if path is not None:
                    self.layer.set_path(agent, path)
            if poses:
                self.layer.set_poses({a: p.positions_m for a, p in poses.items()})
                self.updates_sent += len(poses)
            for agent, state, steps, step in swings:
                self.layer.set_swings(agent, steps, step)
                state.shown_step = step
            if focus is not None:
                # A browser not framed yet is placed even while the view is paused; the others
                # move only when the walker's frame on screen changed (a pan while paused stays).
                self.camera_follow.update(follow_target(focus.positions_m[0]),
                                          moved=self.selected in poses)
        self.ticks += 1
        if self.panel is not None:
            self.panel.refresh(view_ns)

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
