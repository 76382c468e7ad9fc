"""The viewer's side panel (viser GUI): agent, timeline, status, plots, scenario, goal.

Every callback ignores events without a client: viser also fires them when the server assigns
a value, and the panel assigns values every refresh (slider position, agent list).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from footfall.viz.static_panel import JOINT_RGB, JOINTS, SERIES, leg_angles_deg

if TYPE_CHECKING:
    from footfall.viz.viewer import Viewer

log = logging.getLogger(__name__)

PLOT_WINDOW_S = 6.0        # joint-angle plot: the last seconds before the instant on screen
PLOT_HZ = 4.0              # plots and the status text refresh slower than the 3-D view
NO_AGENT = "(none)"
NO_SCENARIO = "(current)"


class Panel:
    def __init__(self, viewer: "Viewer", *, scenarios: Sequence[str] = ()) -> None:
        self.viewer = viewer
        gui = viewer.server.gui
        self._last_plot_tick = -10**9
        self._agents_shown: tuple[str, ...] = ()

        with gui.add_folder("Agent"):
            self.agent = gui.add_dropdown("Selected", (NO_AGENT,))
            self.follow = gui.add_checkbox("Camera follows", initial_value=True)
        with gui.add_folder("Timeline"):
            self.play = gui.add_button("Play / pause")
            self.live = gui.add_button("Live")
            with_buttons = gui.add_button_group("Step frame", ("<", ">"))
            self.step = with_buttons
            self.scrub = gui.add_slider("Scrub (%)", min=0.0, max=100.0, step=0.1,
                                        initial_value=100.0)
            self.speed = gui.add_dropdown("Speed", tuple(f"{s:g}x" for s in viewer.playback.SPEEDS),
                                          initial_value="1x")
            self.status = gui.add_markdown("waiting for frames")
        with gui.add_folder("Plots"):
            self.angles = gui.add_uplot(
                (np.zeros(2),) * (1 + len(SERIES)),
                ({"label": "t (s)"},
                 *({"label": f"{side} {joint}", "stroke": color, "width": 2,
                    **({} if side == "L" else {"dash": [8, 5]})}
                   for side in ("L", "R") for joint, color in zip(JOINTS, JOINT_RGB))),
                title="Leg angles (deg) over walk time (s): left solid, right dashed", aspect=1.4,
                scales={"x": {"time": False}},
                # labels only: with the live values (and "t (s)") the legend wrapped to 4 rows
                legend={"live": False})
            self.energy = gui.add_uplot(
                (np.zeros(2), np.zeros(2), np.zeros(2)),
                ({"label": "step"},
                 {"label": "energy (J/kg)", "stroke": "#440154", "width": 2, "scale": "e"},
                 {"label": "planning (ms)", "stroke": "#5ec962", "width": 2, "scale": "ms"}),
                title="Energy and planning time per step", aspect=1.6,
                scales={"x": {"time": False}, "e": {"auto": True}, "ms": {"auto": True}},
                axes=({}, {"scale": "e"}, {"scale": "ms", "side": 1, "grid": {"show": False}}))
        with gui.add_folder("Walk to"):
            self.scenario = gui.add_dropdown("Scenario", (NO_SCENARIO, *scenarios))
            self.goal = gui.add_text("Goal x, y (m)", initial_value="")
            self.walk = gui.add_button("Walk there")
            gui.add_markdown("Or click on the terrain.")

        self.agent.on_update(self._agent_changed)
        self.follow.on_update(self._follow_changed)
        self.play.on_click(self._play_clicked)
        self.live.on_click(lambda e: e.client and viewer.playback.go_live())
        self.step.on_click(self._step_clicked)
        self.scrub.on_update(self._scrubbed)
        self.speed.on_update(self._speed_changed)
        self.scenario.on_update(self._scenario_changed)
        self.walk.on_click(self._walk_clicked)

    # callbacks (viser threads) -----------------------------------------------------------
    def _agent_changed(self, event) -> None:
        if event.client is not None and self.agent.value != NO_AGENT:
            self.viewer.selected = self.agent.value

    def _follow_changed(self, event) -> None:
        if event.client is not None:
            self.viewer.follow = bool(self.follow.value)

    def _play_clicked(self, event) -> None:
        pb = self.viewer.playback
        if event.client is None:
            return
        if pb.mode == "paused":
            pb.play()
        else:
            pb.pause()

    def _step_clicked(self, event) -> None:
        if event.client is None:
            return
        state = self.viewer.agents.get(self.viewer.selected or "")
        if state is not None:
            with self.viewer._lock:
                self.viewer.playback.step(state.track, -1 if self.step.value == "<" else 1)

    def _scrubbed(self, event) -> None:
        if event.client is None:
            return
        with self.viewer._lock:
            oldest, newest = self.viewer.window()
            if oldest is not None:
                frac = float(self.scrub.value) / 100.0
                self.viewer.playback.scrub(int(oldest + frac * (newest - oldest)))

    def _speed_changed(self, event) -> None:
        if event.client is not None:
            self.viewer.playback.set_speed(float(self.speed.value.rstrip("x")))

    def _scenario_changed(self, event) -> None:
        if event.client is None or self.scenario.value == NO_SCENARIO:
            return
        if self.viewer.on_scenario is None:
            log.info("scenario %s picked but nothing loads scenarios here", self.scenario.value)
            return
        self.viewer.on_scenario(self.scenario.value)

    def _walk_clicked(self, event) -> None:
        if event.client is None:
            return
        goal = parse_goal(self.goal.value)
        if goal is None:
            event.client.add_notification("Bad goal", "type two numbers: x, y (metres)",
                                          auto_close_seconds=4.0, color="red")
            return
        self.viewer.request_goal(goal)

    # refresh (render thread) -------------------------------------------------------------
    def refresh(self, view_ns: int) -> None:
        v = self.viewer
        if v.ticks - self._last_plot_tick < v.display_hz / PLOT_HZ:
            return
        self._last_plot_tick = v.ticks
        with v._lock:
            agents = tuple(v.agents)
            state = v.agents.get(v.selected or "")
            oldest, newest = v.window()
            pose = None
            if state is not None and len(state.track):
                pose = state.track.pose(state.track.index_at(view_ns))
                stamps, angles, toes = state.track.joints_since(view_ns - int(PLOT_WINDOW_S * 1e9))
                keep = stamps <= view_ns
                stamps, angles, toes = stamps[keep], angles[keep], toes[keep]
                steps = state.steps
                lag = state.lag_ms
                origin_ns = state.track.origin_ns
        if agents != self._agents_shown:
            self.agent.options = agents or (NO_AGENT,)
            if v.selected in agents:
                self.agent.value = v.selected
            self._agents_shown = agents
        if self.follow.value != v.follow:
            self.follow.value = v.follow
        if oldest is not None and newest > oldest:
            self.scrub.value = round(100.0 * (view_ns - oldest) / (newest - oldest), 1)
        if pose is None:
            return
        self.status.content = status_text(v.playback.mode, v.playback.speed,
                                          (view_ns - origin_ns) / 1e9, pose, lag)
        if len(stamps) >= 2:
            t = (stamps - origin_ns) / 1e9
            deg = leg_angles_deg(angles, toes)   # SERIES: hip, knee, ankle, toe; left, right
            self.angles.data = (t, *(deg[:, j] for j in range(len(SERIES))))
        if len(steps) >= 1:
            x = steps.index.astype(np.float64)
            ms = np.nan_to_num(steps.planning_ms, nan=0.0)
            self.energy.data = (x, steps.energy_j_per_kg.astype(np.float64), ms)


def status_text(mode: str, speed: float, walk_t_s: float, pose, lag_ms: float) -> str:
    """The status line: playback mode, walk time (s since the walk's first frame), lag, step."""
    lag = "" if math.isnan(lag_ms) else f" · lag {lag_ms:.1f} ms"
    return (f"**{mode}** at {speed:g}x · t = {walk_t_s:.2f} s{lag}  \n"
            f"step **{pose.step_index}** · phase **{pose.phase}** · support **{pose.support}**")


def parse_goal(text: str) -> np.ndarray | None:
    """'x, y' or 'x y' in metres to a (2,) array; None when it is not two finite numbers."""
    parts = text.replace(",", " ").split()
    if len(parts) != 2:
        return None
    try:
        xy = np.array([float(p) for p in parts])
    except ValueError:
        return None
    return xy if np.isfinite(xy).all() else None
