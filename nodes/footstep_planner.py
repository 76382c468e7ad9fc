"""footstep_planner node: ground profiles in, footstep plans out, progressively (paper §4.2).

For every ``terrain/profile`` of an agent in its shard it plans from start to goal by receding
horizon (footfall.core.walk.plan_walk) and publishes ``planner/footsteps``:

- while planning, each newly committed step as soon as it is known (``status = planning``,
  ``first_index`` = its index, the step's planning time in ``planning_ms``), at most one message
  per ``update_period_s`` after the first (steps are batched in between);
- at the end, the whole plan (``first_index = 0``, status ``complete`` or ``infeasible`` with the
  reason and the furthest reached point), which is what the broker keeps for late joiners.

Replanning: a new profile for an agent that is walking (``gait/progress`` says which step is in
motion, k) keeps steps 0..k+1 of the current plan, which the gait may already be executing, and
plans the rest from the stance they leave, on the new profile; its messages start at
``first_index = k + 2``.  The new path must begin like the walked one (the client sends the
walked part plus the new continuation); if it does not, the walk starts afresh and a warning
says so.  ``shard: k/N`` takes only the agents whose id hashes (CRC-32) to k modulo N.
"""

from __future__ import annotations

import gc
import dataclasses
import math
import time
import zlib
from dataclasses import dataclass
from typing import Literal

import numpy as np

from footfall.bus.node import Node
from footfall.core.path import Path2D
from footfall.core.plan import Footstep, PlannerConfig, other_foot
from footfall.core.profile import GroundProfile
from footfall.msg import FootstepMsg, FootstepPlanMsg, GroundProfileMsg, JointFrameMsg
from footfall.nodes.step_cache import ModelCache

PATH_AGREEMENT_M = 0.01      # a replan's path must match the walked one this closely


@dataclass(frozen=True, slots=True, kw_only=True)
class PlannerParams:
    kind: Literal["bfp", "exact"] = "bfp"     # the paper's search, or the exact optimum
    horizon: int = 4                          # steps per search (0 = whole walk, exact only)
    levels: int = 13                          # step-length levels K
    min_step_m: float = 0.30
    max_step_m: float = 0.90
    body: str = ""                            # humanoid file; "" = config/humanoid/default.yaml
    shard: str = "0/1"                        # k/N: plan only the agents with crc32(id) % N == k
    update_period_s: float = 0.05             # progressive updates at most this often (after the first)

    def __post_init__(self) -> None:
        shard_of(self.shard)
        if self.update_period_s < 0:
            raise ValueError("update_period_s must be >= 0")
        self.config()

    def config(self) -> PlannerConfig:
        return PlannerConfig(kind=self.kind, horizon=self.horizon, levels=self.levels,
                             min_step_m=self.min_step_m, max_step_m=self.max_step_m)


def shard_of(text: str) -> tuple[int, int]:
    """``"k/N"`` -> (k, N) with 0 <= k < N, or ValueError."""
    k, sep, n = text.partition("/")
    try:
        k_i, n_i = int(k), int(n)
    except ValueError:
        raise ValueError(f"shard must look like k/N (e.g. 0/2), got {text!r}") from None
    if not sep or n_i < 1 or not 0 <= k_i < n_i:
        raise ValueError(f"shard must be k/N with 0 <= k < N, got {text!r}")
    return k_i, n_i


def in_shard(agent: str, shard: tuple[int, int]) -> bool:
    """Stable across processes and hosts (unlike ``hash``)."""
    return zlib.crc32(agent.encode("utf-8")) % shard[1] == shard[0]


def place_step(step: Footstep, path: Path2D, hip_width_m: float) -> Footstep:
    """World x, y, yaw of a step's ankle, as footfall.core.walk.place_on_path does for a plan."""
    xy = path.point_at(step.s_m)
    yaw = float(path.heading_at(step.s_m))
    side = 0.5 * hip_width_m * (1.0 if step.foot == "left" else -1.0)
    return dataclasses.replace(step, x_m=float(xy[0] - side * math.sin(yaw)), y_m=float(xy[1] + side * math.cos(yaw)),
                               yaw_rad=yaw)


@dataclass
class AgentPlan:
    """The planner's memory of one agent's walk (mutable)."""

    plan_id: int
    path: Path2D
    steps: list[Footstep]
    planning_ms: list[float]
    initial: tuple[float, float, float]
    revision: int = 0
    step_in_motion: int = -1        # from gait/progress
    finished: bool = False          # the gait streamed the whole walk


class FootstepPlannerNode(Node):
    """Plans every agent of its shard; many agents, one at a time, each walk in one call."""

    subscribes = {"terrain/profile": GroundProfileMsg, "gait/progress": JointFrameMsg}
    publishes = {"planner/footsteps": FootstepPlanMsg}
    Params = PlannerParams

    def setup(self) -> None:
        from footfall.io.body import load_body

        self.body = load_body(self.params.body or None)
        self.config = self.params.config()
        self.shard = shard_of(self.params.shard)
        self.agents: dict[str, AgentPlan] = {}
        self.progress: dict[str, tuple[int, bool]] = {}
        self.models = ModelCache()

    def on_start(self) -> None:
        """Right after ready: the warm-up walk (nodes/warm_up.py), then ``gc.freeze``.  After
        readiness, not in setup: on a fresh clone the warm-up compiles the numba kernels, which
        can take longer than the launcher waits for readiness; a request that comes meanwhile
        waits for it, as it would wait for the compile anyway."""
        from footfall.nodes.warm_up import warm_planner

        t0 = time.perf_counter()
        if warm_planner(self.body, self.config):
            self.log.info("planner warmed up in %.0f ms", (time.perf_counter() - t0) * 1e3)
        gc.freeze()     # what setup and the warm-up made lives as long as the node: collections skip it

    def on_progress(self, msg: JointFrameMsg, topic: str) -> None:
        agent = msg.header.agent
        if not in_shard(agent, self.shard):
            return
        state = (msg.step_index, msg.phase == "stand" and msg.step_index >= 0)
        self.progress[agent] = state
        if agent in self.agents:
            self.agents[agent].step_in_motion, self.agents[agent].finished = state

    def on_profile(self, msg: GroundProfileMsg, topic: str) -> None:
        agent = msg.header.agent
        if not in_shard(agent, self.shard):
            return
        try:
            profile = GroundProfile(msg.vertices_sz)
            path = Path2D(msg.waypoints_xy)
        except ValueError as exc:
            self.report(f"agent {agent!r}: unusable profile: {exc}", level="error", topic=topic,
                        field="vertices_sz", cause=f"profile:{agent}")
            return
        prev = self.agents.get(agent)
        if prev is not None and prev.plan_id == msg.request_id and prev.path.waypoints_xy.shape == path.waypoints_xy.shape \
                and np.array_equal(prev.path.waypoints_xy, path.waypoints_xy):
            return      # the broker re-sent what we planned already (a late subscription)
        kept: list[Footstep] = []
        kept_ms: list[float] = []
        initial = None
        walking = prev is not None and not prev.finished
        candidate = prev.steps[:max(0, prev.step_in_motion + 2)] if walking else []
        if walking and self._continues(prev.path, path, candidate):
            kept = candidate
            kept_ms = prev.planning_ms[:len(kept)]
            initial = prev.initial
        elif walking:
            self.report(f"agent {agent!r}: the new path does not begin like the walked one; starting a new walk",
                        level="warning", topic=topic, field="waypoints_xy", cause=f"newwalk:{agent}")
        self._plan(agent, msg, profile, path, kept, kept_ms, initial, revision=(prev.revision + 1) if prev else 0)

    @staticmethod
    def _continues(old: Path2D, new: Path2D, steps: list[Footstep]) -> bool:
        # The kept steps (and the sole of the last one) must lie where they lay before.
        until = min(old.length_m, new.length_m, max((s.s_m for s in steps), default=0.0) + 0.3)
        s = np.linspace(0.0, until, max(2, int(until / 0.05) + 1))
        return bool(np.all(np.hypot(*(old.point_at(s) - new.point_at(s)).T) <= PATH_AGREEMENT_M))

    def _plan(self, agent: str, msg: GroundProfileMsg, profile: GroundProfile, path: Path2D,
              kept: list[Footstep], kept_ms: list[float], initial, *, revision: int) -> None:
        from footfall.core.energy import EnergyParams
        from footfall.core.legality import StepParams
        from footfall.core.walk import plan_walk_with

        model = self.models.get(profile, self.body, energy=EnergyParams(), step=StepParams())
        first = len(kept)
        pos = {"left": None, "right": None}
        for st in kept:
            pos[st.foot] = st.s_m
        start = msg.start_s_m
        if initial is None:
            # The same initial height plan_walk computes, known before the first step is sent.
            ok, z0, _ = model.support(np.array([start, start]))
            z = float(z0[1]) if bool(ok[1]) and math.isfinite(float(z0[1])) else float(profile.height_at(start))
            initial = (start, start, z)
        left = pos["left"] if pos["left"] is not None else initial[0]
        right = pos["right"] if pos["right"] is not None else initial[1]
        first_foot = other_foot(kept[-1].foot) if kept else "left"
        state = AgentPlan(plan_id=msg.request_id, path=path, steps=list(kept), planning_ms=list(kept_ms),
                          initial=initial, revision=revision, step_in_motion=-1)
        if agent in self.progress and kept:
            state.step_in_motion, state.finished = self.progress[agent]
        self.agents[agent] = state
        pending: list[tuple[Footstep, float]] = []
        last_publish = [0.0]
        t_prev = [time.perf_counter()]

        def on_step(step: Footstep) -> None:
            now = time.perf_counter()
            step = place_step(dataclasses.replace(step, index=first + step.index), path, self.body.hip_width_m)
            pending.append((step, (now - t_prev[0]) * 1e3))
            t_prev[0] = now
            if not last_publish[0] or now - last_publish[0] >= self.params.update_period_s:
                self._flush(agent, state, pending, msg)
                last_publish[0] = now

        plan = plan_walk_with(model, self.config, start_s_m=start, goal_s_m=msg.goal_s_m,
                              left_s_m=left if kept else None, right_s_m=right if kept else None,
                              first_foot=first_foot, on_step=on_step)
        self._flush(agent, state, pending, msg)
        # The whole plan, for late joiners (the broker keeps the last message per agent).
        if len(plan.planning_ms) == len(plan.steps):
            state.planning_ms[first:] = list(plan.planning_ms)
        self._send(agent, state, msg, status=plan.status, reason=plan.reason, reached_s_m=plan.reached_s_m,
                   first_index=0, steps=state.steps, planning_ms=state.planning_ms)
        self.log.info("agent %s: %s, %d steps (%d kept), %.2f ms/step", agent, plan.status, len(state.steps),
                      first, sum(plan.planning_ms) / max(1, len(plan.steps)))

    def _flush(self, agent: str, state: AgentPlan, pending: list, msg: GroundProfileMsg) -> None:
        if not pending:
            return
        steps = [p[0] for p in pending]
        ms = [p[1] for p in pending]
        state.steps.extend(steps)
        state.planning_ms.extend(ms)
        pending.clear()
        self._send(agent, state, msg, status="planning", reason="", reached_s_m=max(s.s_m for s in state.steps),
                   first_index=steps[0].index, steps=steps, planning_ms=ms)

    def _send(self, agent: str, state: AgentPlan, msg: GroundProfileMsg, *, status: str, reason: str,
              reached_s_m: float, first_index: int, steps, planning_ms) -> None:
        energy = sum(s.energy_j_per_kg for s in state.steps)
        eff = sum(s.length_m for s in state.steps) / energy if energy > 0 else 0.0
        left, right, z0 = state.initial
        out = FootstepPlanMsg(
            status=status, reason=reason[:1024], goal_s_m=float(msg.goal_s_m), reached_s_m=float(reached_s_m),
            initial_left_s_m=float(left), initial_right_s_m=float(right), initial_z_m=float(z0),
            steps=tuple(FootstepMsg.from_core(s) for s in steps),
            planning_ms=np.asarray(planning_ms, dtype="<f8"), efficiency_m_kg_per_j=float(max(0.0, eff)),
            planner_kind=self.config.kind, planner_horizon=self.config.horizon, planner_levels=self.config.levels,
            plan_id=state.plan_id, revision=state.revision, first_index=first_index,
        )
        self.publish("planner/footsteps", out, agent=agent, frame_id="path")


NODE = FootstepPlannerNode
