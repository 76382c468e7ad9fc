"""Watch the bus during a launch: when is every agent's walk streamed, and a summary of each walk.

The watcher subscribes (before any node starts, right after the broker is ready) to
``terrain/profile`` (which agents exist), ``planner/footsteps`` (their plans), ``gait/frames`` and
``gait/frames_batch`` (frames streamed, counted without decoding single frames) and
``diagnostics``.  The gait generator announces the end of a walk with a Diagnostic on topic
``gait/frames``, field ``done`` (level info), and any broken motion invariant with field
``invariants`` (level error); see docs/nodes.md.

An agent is done when its last plan is final (complete or infeasible) and the gait announced the
end of a walk after the agent's latest profile.  ``--exit-when-done`` stops the launch when every
agent seen is done.
"""

from __future__ import annotations

import logging
import threading
import time
from dataclasses import dataclass, field
from typing import Callable

from footfall.bus.client import Bus
from footfall.bus.codec import peek_header
from footfall.errors import FootfallError
from footfall.launch.spec import BrokerSpec
from footfall.msg import DiagnosticMsg, FootstepPlanMsg, GroundProfileMsg, JointFramesMsg

log = logging.getLogger(__name__)

DONE_FIELD = "done"
INVARIANTS_FIELD = "invariants"
WATCHED = ("terrain/profile", "planner/footsteps", "gait/frames", "gait/frames_batch")
_TYPES = {"terrain/profile": GroundProfileMsg, "planner/footsteps": FootstepPlanMsg,
          "gait/frames_batch": JointFramesMsg, "diagnostics": DiagnosticMsg}


def watched_topics(published: list[str]) -> dict[str, str]:
    """The wire topics of a launch that the watcher needs: ``ns/gait/frames`` -> ``gait/frames``."""
    out = {}
    for topic in published:
        for base in WATCHED:
            if topic == base or topic.endswith("/" + base):
                out[topic] = base
    return out


def _namespace(wire: str, base: str) -> str:
    return wire[: -len(base)].rstrip("/") if wire.endswith(base) else ""


@dataclass
class AgentWalk:
    """What the watcher has seen of one agent (mutable, owned by the watcher thread)."""

    profiles: int = 0
    status: str = ""
    reason: str = ""
    lengths_m: dict = field(default_factory=dict)       # step index -> length
    energies: dict = field(default_factory=dict)        # step index -> J/kg
    planning_ms: dict = field(default_factory=dict)     # step index -> ms
    frames: int = 0
    done_after_profile: int = -1                        # value of ``profiles`` when done came
    violations: int = 0

    @property
    def done(self) -> bool:
        if self.status == "refused":         # the terrain node turned the request down: nothing to stream
            return True
        return self.status in ("complete", "infeasible") and self.done_after_profile == self.profiles

    @property
    def efficiency(self) -> float:
        e = sum(self.energies.values())
        return sum(self.lengths_m.values()) / e if e > 0 else 0.0


class DoneWatcher:
    """A thread on the bus; ``on_done`` is called once when every agent's walk was streamed."""

    def __init__(self, broker: BrokerSpec, *, on_done: Callable[[], None] | None = None,
                 timeout_s: float | None = None, on_timeout: Callable[[], None] | None = None,
                 topics: dict[str, str] | None = None) -> None:
        self.broker = broker
        # wire topic -> what it is (e.g. "left/gait/frames" -> "gait/frames"): namespaced pipelines
        self.topics = dict(topics) if topics else {b: b for b in WATCHED}
        self.on_done, self.on_timeout, self.timeout_s = on_done, on_timeout, timeout_s
        self.agents: dict[str, AgentWalk] = {}
        self._stop = threading.Event()
        self._ready = threading.Event()
        self._error: str | None = None
        self._thread = threading.Thread(target=self._run, name="done-watcher", daemon=True)
        self._lock = threading.Lock()
        self._fired = False

    @property
    def violations(self) -> int:
        return sum(a.violations for a in self.agents.values())

    def start(self) -> None:
        """Start and block until the subscriptions reached the broker (called by the supervisor)."""
        self._thread.start()
        self._ready.wait(15.0)
        if self._error:
            log.warning("done watcher: %s", self._error)

    def stop(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(5.0)

    def _run(self) -> None:
        try:
            bus = Bus(pub_addr=self.broker.pub, sub_addr=self.broker.sub)
        except (ValueError, FootfallError) as exc:
            self._error = str(exc)
            self._ready.set()
            return
        try:
            for topic in [*self.topics, "diagnostics"]:
                bus.subscribe(topic)
            try:
                bus.wait_ready(10.0)
            except FootfallError as exc:
                self._error = str(exc)
                return
            finally:
                self._ready.set()
            started = time.monotonic()
            while not self._stop.is_set():
                raw = bus.recv_raw(0.1)
                if raw is not None:
                    self._handle(bus, raw)
                if self.timeout_s is not None and time.monotonic() - started > self.timeout_s:
                    self._fire(self.on_timeout)
                    return
        finally:
            bus.close()

    def _fire(self, callback: Callable[[], None] | None) -> None:
        with self._lock:
            if self._fired:
                return
            self._fired = True
        if callback is not None:
            callback()

    def _handle(self, bus: Bus, raw) -> None:
        base = self.topics.get(raw.topic, raw.topic)
        try:
            if base == "gait/frames":
                self._agent(_key(_namespace(raw.topic, base), peek_header(raw.payload).agent)).frames += 1
                return
            msg = bus.decode(raw, _TYPES[base])
        except (FootfallError, KeyError) as exc:
            log.debug("done watcher: dropped a message on %s: %s", raw.topic, exc)
            return
        if base == "diagnostics":
            # the nodes name their own wire topic in ``topic``: that gives the namespace
            diag_base = self.topics.get(msg.topic, msg.topic)
            agent = self._agent(_key(_namespace(msg.topic, diag_base), msg.header.agent)) if msg.header.agent else None
        else:
            agent = self._agent(_key(_namespace(raw.topic, base), msg.header.agent))
            diag_base = ""
        if base == "terrain/profile":
            if not raw.replay or agent.profiles == 0:
                agent.profiles += 1
                agent.status = ""
        elif base == "planner/footsteps":
            agent.status, agent.reason = msg.status, msg.reason
            for d in (agent.lengths_m, agent.energies, agent.planning_ms):
                for k in [k for k in d if k >= msg.first_index]:
                    del d[k]
            for i, step in enumerate(msg.steps):
                agent.lengths_m[step.index] = step.length_m
                agent.energies[step.index] = step.energy_j_per_kg
                if msg.planning_ms is not None and len(msg.planning_ms) == len(msg.steps):
                    agent.planning_ms[step.index] = float(msg.planning_ms[i])
        elif base == "gait/frames_batch":
            agent.frames += len(msg)
        elif agent is not None and diag_base == "terrain/profile" and msg.level == "error":
            agent.status, agent.reason = "refused", msg.reason
        elif agent is not None and diag_base == "gait/frames":
            if msg.field == DONE_FIELD:
                agent.done_after_profile = agent.profiles
            elif msg.field == INVARIANTS_FIELD:
                # ``count`` carries the walk's running total of violating checks
                agent.violations = max(agent.violations, int(msg.count))
        if self.agents and all(a.done for a in self.agents.values()) and self.on_done is not None:
            self._fire(self.on_done)

    def _agent(self, name: str) -> AgentWalk:  # name: "ns/agent" in a namespaced pipeline
        walk = self.agents.get(name)
        if walk is None:
            walk = self.agents[name] = AgentWalk()
        return walk

    def summary_text(self) -> str:
        """The end-of-launch summary: one line per agent and the totals."""
        lines = ["summary:"]
        for name, a in sorted(self.agents.items()):
            steps = len(a.lengths_m)
            ms = sum(a.planning_ms.values()) / max(1, len(a.planning_ms))
            status = a.status or "no plan"
            extra = f" ({a.reason})" if a.reason and a.status in ("infeasible", "refused") else ""
            lines.append(f"  agent {name or '(default)'}: {status}{extra}, {steps} steps, efficiency "
                         f"{a.efficiency:.3f} m*kg/J, planning {ms:.2f} ms/step, {a.frames} frames streamed, "
                         f"walk {'streamed' if a.done else 'NOT finished'}")
        frames = sum(a.frames for a in self.agents.values())
        steps = sum(len(a.lengths_m) for a in self.agents.values())
        lines.append(f"  total: {len(self.agents)} agents, {steps} steps, {frames} frames streamed, "
                     f"invariant violations: {self.violations}")
        return "\n".join(lines)


def _key(namespace: str, agent: str) -> str:
    return f"{namespace}/{agent}" if namespace else agent
