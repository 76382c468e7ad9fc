"""footfall.client: send "walk there" for an agent, get its plan and its frames (for agent systems).

    from footfall.client import Client

    with Client() as c:                                   # the broker of a running launch
        walk = c.walk("npc7", [[0, 0], [6, 0]])           # a nav/path request
        plan = walk.plan(timeout_s=10)                    # FootstepPlanMsg, status complete/infeasible
        for frame in walk.frames(timeout_s=10):           # JointFrameMsg until the walk is streamed
            print(frame.t_s, frame.joint_angles_rad, frame.toe_angles_rad)

The broker address comes from the arguments, else ``FOOTFALL_BROKER_PUB`` / ``FOOTFALL_BROKER_SUB``
(set by ``footfall launch`` for the programs it starts), else the defaults on loopback.  Every wait
has a timeout; a missing node is a ``ClientTimeout`` naming what did not answer; a terrain or
planner refusal (a path off the terrain) is a ``WalkError`` with the node's reason.  One client
serves many agents: messages are sorted per agent as they arrive.
"""

from __future__ import annotations

import collections
import itertools
import os
import time
from typing import Iterator

import numpy as np

from footfall.bus.client import Bus
from footfall.bus.transport import DEFAULT_PUB_ADDR, DEFAULT_SUB_ADDR
from footfall.errors import FootfallError, MessageError
from footfall.msg import (DiagnosticMsg, FootstepPlanMsg, GroundProfileMsg, JointFrameMsg, PathRequestMsg,
                          TerrainMeshMsg)

DONE_FIELD = "done"           # nodes/gait_generator.py: the walk has been streamed completely
INVARIANTS_FIELD = "invariants"   # ... a frame broke a motion invariant (reported, not raised)
_TOPICS = {"terrain/mesh": TerrainMeshMsg, "terrain/profile": GroundProfileMsg, "planner/footsteps": FootstepPlanMsg,
           "gait/frames": JointFrameMsg, "diagnostics": DiagnosticMsg}


class ClientTimeout(FootfallError, TimeoutError):
    """Nothing answered in time (names the node that should have)."""


class WalkError(FootfallError):
    """A node refused the walk (the path leaves the terrain, the terrain failed to load...)."""


class _Agent:
    def __init__(self) -> None:
        self.profile: GroundProfileMsg | None = None
        self.plan_steps: dict[int, object] = {}
        self.plan: FootstepPlanMsg | None = None        # the last final (complete/infeasible) plan
        self.partial = False                            # a planning message arrived
        self.frames: collections.deque[JointFrameMsg] = collections.deque()
        self.done = 0                                   # walks streamed completely
        self.errors: list[str] = []
        self.violations: list[str] = []                 # motion-checker reports from the gait
        self.step_in_motion = -1                        # the highest step index of a frame received


class Client:
    """A connection to the broker that sends path requests and sorts what comes back per agent."""

    def __init__(self, *, broker_pub: str | None = None, broker_sub: str | None = None,
                 ready_timeout_s: float = 10.0, namespace: str = "") -> None:
        pub = broker_pub or os.environ.get("FOOTFALL_BROKER_PUB") or DEFAULT_PUB_ADDR
        sub = broker_sub or os.environ.get("FOOTFALL_BROKER_SUB") or DEFAULT_SUB_ADDR
        self.bus = Bus(pub_addr=pub, sub_addr=sub)
        self.agents: dict[str, _Agent] = collections.defaultdict(_Agent)
        self.terrain: TerrainMeshMsg | None = None      # the latched terrain/mesh, once seen
        self.ready_timeout_s = ready_timeout_s
        self.namespace = namespace.strip("/")
        self._base = {self._wire(t): t for t in _TOPICS}     # wire topic -> what it is
        self._ids = itertools.count(int.from_bytes(os.urandom(3), "little") << 16)
        try:
            for topic, cls in _TOPICS.items():
                self.bus.subscribe(self._wire(topic), cls)
            self.bus.wait_ready(ready_timeout_s)
        except FootfallError as exc:
            self.bus.close()
            raise ClientTimeout(f"footfall.client: {exc} (is `footfall launch` running?)") from None

    def _wire(self, topic: str) -> str:
        """A pipeline topic under this client's namespace (diagnostics stays global)."""
        return f"{self.namespace}/{topic}" if self.namespace and topic != "diagnostics" else topic

    # ------------------------------------------------------------------ requests
    def walk(self, agent: str, waypoints_xy, *, start_s_m: float = 0.0,
             goal_s_m: float | None = None) -> "Walk":
        """Ask for ``agent`` to walk along ``waypoints_xy`` ((m, 2) metres, world xy)."""
        xy = np.ascontiguousarray(np.asarray(waypoints_xy, dtype="<f8"))
        if xy.ndim != 2 or xy.shape[1] != 2 or len(xy) < 2 or not np.isfinite(xy).all():
            raise ValueError(f"waypoints_xy must be (m >= 2, 2) finite metres, got shape {xy.shape}")
        self.wait_for_terrain(self.ready_timeout_s)
        request_id = next(self._ids)
        state = self.agents[agent]
        walks_before = state.done
        self.bus.publish(self._wire("nav/path"), PathRequestMsg(waypoints_xy=xy, start_s_m=float(start_s_m),
                                                    goal_s_m=None if goal_s_m is None else float(goal_s_m),
                                                    request_id=request_id), header=_header(agent))
        return Walk(self, agent, request_id, xy, walks_before)

    def wait_for_terrain(self, timeout_s: float) -> TerrainMeshMsg:
        """Block until a terrain node is up (its latched terrain/mesh arrived): a path request is
        a stream message, lost if no terrain node listens yet."""
        deadline = time.monotonic() + timeout_s
        while self.terrain is None:
            left = deadline - time.monotonic()
            if left <= 0:
                raise ClientTimeout(f"footfall.client: no terrain node on the bus within {timeout_s:g} s "
                                    f"(no terrain/mesh at {self.bus.sub_addr})")
            self.pump(min(left, 0.1))
        return self.terrain

    # ------------------------------------------------------------------ receiving
    def pump(self, timeout_s: float) -> bool:
        """Receive and sort what arrives within ``timeout_s``; True when anything came."""
        got = False
        deadline = time.monotonic() + timeout_s
        while True:
            raw = self.bus.recv_raw(max(0.0, deadline - time.monotonic()) if not got else 0.0)
            if raw is None:
                return got
            got = True
            try:
                msg = self.bus.decode(raw)
            except MessageError:
                continue
            topic = self._base.get(raw.topic, raw.topic)
            if topic == "terrain/mesh":
                self.terrain = msg
                continue
            agent = msg.header.agent
            state = self.agents[agent]
            if topic == "gait/frames":
                state.frames.append(msg)
                state.step_in_motion = max(state.step_in_motion, msg.step_index)
            elif topic == "terrain/profile":
                state.profile = msg
            elif topic == "planner/footsteps":
                for k in [k for k in state.plan_steps if k >= msg.first_index]:
                    del state.plan_steps[k]
                for step in msg.steps:
                    state.plan_steps[step.index] = step
                if msg.status == "planning":
                    state.partial = True
                else:
                    state.plan = msg
            elif topic == "diagnostics" and agent and msg.topic in self._base:
                if msg.field == DONE_FIELD and self._base[msg.topic] == "gait/frames":
                    state.done += 1
                    state.step_in_motion = -1               # the next walk counts from 0 again
                elif msg.field == INVARIANTS_FIELD:
                    state.violations.append(msg.reason)
                elif msg.level == "error":
                    state.errors.append(f"{msg.node}: {msg.reason}")

    def close(self) -> None:
        self.bus.close()

    def __enter__(self) -> "Client":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class Walk:
    """One path request of one agent; ``plan()`` and ``frames()`` wait with timeouts."""

    def __init__(self, client: Client, agent: str, request_id: int, waypoints_xy: np.ndarray, walks_before: int) -> None:
        self.client, self.agent, self.request_id = client, agent, request_id
        self.waypoints_xy = waypoints_xy
        self._walks_before = walks_before

    @property
    def violations(self) -> list[str]:
        """Motion invariant violations the gait generator reported for this agent (should be [])."""
        return list(self._state.violations)

    @property
    def _state(self) -> _Agent:
        return self.client.agents[self.agent]

    def _raise_errors(self) -> None:
        if self._state.errors:
            raise WalkError(f"agent {self.agent!r}: " + "; ".join(self._state.errors))

    def plan(self, *, timeout_s: float = 10.0) -> FootstepPlanMsg:
        """The final plan of this request (status complete or infeasible)."""
        deadline = time.monotonic() + timeout_s
        st = self._state
        while not (st.plan is not None and st.plan.plan_id == self.request_id):
            self._raise_errors()
            left = deadline - time.monotonic()
            if left <= 0:
                if st.profile is None or st.profile.request_id != self.request_id:
                    raise ClientTimeout(f"agent {self.agent!r}: no terrain node answered the path request "
                                        f"within {timeout_s:g} s")
                raise ClientTimeout(f"agent {self.agent!r}: no footstep planner answered within {timeout_s:g} s "
                                    f"(is one running, with a shard that takes this agent?)")
            self.client.pump(min(left, 0.1))
        return st.plan

    def frames(self, *, timeout_s: float = 10.0) -> Iterator[JointFrameMsg]:
        """This agent's frames as they arrive, until its walk has been streamed completely.

        ``timeout_s`` bounds the wait for each next frame (not the whole walk).
        """
        st = self._state
        while True:
            if st.frames:
                yield st.frames.popleft()
                continue
            if st.done > self._walks_before:
                return
            self._raise_errors()
            deadline = time.monotonic() + timeout_s
            while not st.frames and st.done <= self._walks_before:
                left = deadline - time.monotonic()
                if left <= 0:
                    raise ClientTimeout(f"agent {self.agent!r}: no frame from a gait generator within {timeout_s:g} s")
                self.client.pump(min(left, 0.1))
                self._raise_errors()

    def reroute(self, waypoints_xy, *, goal_s_m: float | None = None) -> "Walk":
        """A new path from where the agent is: the walked part of this path (up to two steps past
        the step in motion, which the planner keeps), then ``waypoints_xy``.  After the walk has
        ended, the new walk starts standing at the furthest foot's place."""
        from footfall.core.path import Path2D

        st = self._state
        path = Path2D(self.waypoints_xy)
        self.client.pump(0.0)
        known = sorted(st.plan_steps.items())
        ended = st.done > self._walks_before
        in_motion = len(known) if ended else st.step_in_motion
        keep = [s for i, s in known if i <= in_motion + 2]
        s_cut = max((s.s_m for s in keep), default=0.0) + 0.35
        ahead = np.asarray(waypoints_xy, dtype=np.float64)
        walked = [p for p, s in zip(path.waypoints_xy, path.cumulative_s_m) if s < s_cut]
        xy = np.vstack([walked, path.point_at(s_cut)[None], ahead])
        keep_rows = np.concatenate([[True], np.hypot(*np.diff(xy, axis=0).T) > 1e-6])
        # A walk that has ended starts again standing where it stopped (the front foot's place).
        start = max((s.s_m for s in keep), default=0.0) if ended else 0.0
        return self.client.walk(self.agent, xy[keep_rows], start_s_m=start, goal_s_m=goal_s_m)


def _header(agent: str):
    from footfall.msg import Header

    now = time.time_ns()
    return Header(agent=agent, stamp_ns=now, wall_ns=now)
