"""gait_generator node: footstep plans in, joint frames out, paced on a deadline schedule.

Per agent a ``footfall.core.gait.GaitStream`` is fed the steps as ``planner/footsteps`` brings
them (paper §5: key frames, per-phase interpolation, Bezier swing) and its frames are published
on ``gait/frames``: frame i of a walk is due at ``t0 + t_s[i] / rate`` (t0 = when its first frame
was known), a fixed schedule never re-based on "now" (STYLE.md point 3); ``rate: 0`` publishes
every frame as soon as it is known, nothing dropped.  Frames that fall due before they are known
(a slow planner) go out at once and are counted as late.

Also published: ``gait/skeleton`` and ``humanoid/model`` (latched, per agent, at the start of a
walk); ``gait/progress`` (a copy of the first frame of every step, and of the last frame with
phase ``stand``: the planner replans from it); on ``diagnostics`` (topic ``gait/frames``) the
field ``done`` when a walk has been streamed completely and ``invariants`` (level error) if the
motion checker (footfall.core.motion_check) finds any frame breaking an invariant.

Replans (see nodes/footstep_planner.py): a plan with the walk's ``plan_id`` replaces the steps
from its ``first_index`` on, never a step already in motion; a plan with a new ``plan_id`` and
``first_index > 0`` continues the walk on the new profile and path (the stream is rebuilt with
the kept steps and fast-forwarded, so the frames already sent are reproduced exactly); with
``first_index = 0`` it starts a new walk.
"""

from __future__ import annotations

import gc
import time
from dataclasses import dataclass

import numpy as np

from footfall.bus.node import Node
from footfall.core.body import JOINT_NAMES, TOE_JOINT_NAMES
from footfall.core.gait import Frames, GaitParams, GaitStream
from footfall.core.path import Path2D
from footfall.core.plan import Footstep
from footfall.core.profile import GroundProfile
from footfall.core.skeleton import HIERARCHY, POINTS, rest_offsets_m
from footfall.msg import (
    POINT_NAMES, DiagnosticMsg, FootstepPlanMsg, GroundProfileMsg, HumanoidModelMsg, JointFrameMsg, SkeletonMsg,
)

_POINT_ORDER = np.array([POINTS.index(name) for name in POINT_NAMES])   # core order -> wire order
_PHASES = ("T1", "T2", "T3")
_SUPPORTS = ("double", "left", "right")
MAX_FRAMES_PER_TICK = 100_000
MAX_WAITING_PLANS = 1000         # plan messages kept per request while its profile is missing
DONE_FIELD = "done"              # Diagnostic.field when a walk has been streamed completely
INVARIANTS_FIELD = "invariants"  # ... when a frame would break a motion invariant


@dataclass(frozen=True, slots=True, kw_only=True)
class GaitNodeParams:
    rate: float = 1.0               # x real time; 0 = as fast as possible (nothing dropped)
    fps: float = 60.0               # frames per second of walk time
    tick_hz: float = 240.0          # how often due frames are looked for (rate > 0)
    body: str = ""                  # humanoid file; "" = config/humanoid/default.yaml
    check_motion: bool = True       # run the motion checker on every block of frames
    lookahead_s: float = 0.25       # frames computed ahead of their send time (rate > 0)

    def __post_init__(self) -> None:
        if self.rate < 0 or self.fps <= 0 or self.tick_hz <= 0 or self.lookahead_s < 0:
            raise ValueError("rate and lookahead_s must be >= 0, fps and tick_hz > 0")


class Walk:
    """One agent's walk in progress (mutable)."""

    def __init__(self, *, plan_id: int, stream: GaitStream, profile: GroundProfile, path: Path2D,
                 initial: tuple[float, float, float]) -> None:
        self.plan_id, self.stream, self.profile, self.path, self.initial = plan_id, stream, profile, path, initial
        self.t0_ns: int | None = None
        self.sent = 0
        self.late = 0
        self.last_step = -2
        self.last_frame: JointFrameMsg | None = None
        self.prev_block = None
        self.done = False
        self.violations = 0
        self.body_pending = False
        self.rejected: set[int] = set()     # plan ids of replans that came too late
        self.buffer = None      # frames computed, not yet sent (footfall.core.gait.Frames)
        self.buf_i = 0
        self.reported: set[str] = set()
        self.first_ms = float("nan")        # its first plan message handled -> frame 0 sent (ms)
        self.received_ns = time.perf_counter_ns()


class GaitGeneratorNode(Node):
    subscribes = {"planner/footsteps": FootstepPlanMsg, "terrain/profile": GroundProfileMsg}
    publishes = {"gait/frames": JointFrameMsg, "gait/progress": JointFrameMsg, "gait/skeleton": SkeletonMsg,
                 "humanoid/model": HumanoidModelMsg}
    Params = GaitNodeParams

    def setup(self) -> None:
        from footfall.io.body import load_body

        self.body = load_body(self.params.body or None)
        self.gait = GaitParams(fps=self.params.fps)
        self.profiles: dict[tuple[str, int], GroundProfileMsg] = {}
        self.walks: dict[str, Walk] = {}
        # Profile and plan come from two publishers, so a plan may arrive first: it waits here.
        self.waiting: dict[tuple[str, int], list[FootstepPlanMsg]] = {}
        self._handler_ns = time.perf_counter_ns()

    def on_start(self) -> None:
        """Right after ready: the warm-up walk (nodes/warm_up.py), then ``gc.freeze``.  After
        readiness, not in setup: on a fresh clone the warm-up compiles the numba kernels, which
        can take longer than the launcher waits for readiness; a request that comes meanwhile
        waits for it, as it would wait for the compile anyway.  The tick's schedule starts after
        it (a schedule started at readiness would count the warm-up as skipped ticks)."""
        from footfall.nodes.warm_up import warm_gait

        t0 = time.perf_counter()
        if warm_gait(self.body, self.gait):
            self.log.info("gait warmed up in %.0f ms", (time.perf_counter() - t0) * 1e3)
        gc.freeze()     # what setup and the warm-up made lives as long as the node: collections skip it
        self.add_timer(1.0 / self.params.tick_hz, self.tick, name="tick")

    # ------------------------------------------------------------------ inputs
    def on_profile(self, msg: GroundProfileMsg, topic: str) -> None:
        key = (msg.header.agent, msg.request_id)
        self.profiles[key] = msg
        walk = self.walks.get(msg.header.agent)
        keep = {msg.request_id, walk.plan_id if walk is not None else msg.request_id}
        for old in [k for k in self.profiles if k[0] == msg.header.agent and k[1] not in keep]:
            del self.profiles[old]          # bounded: the walk's profile and the newest one
        for plan in self.waiting.pop(key, []):      # plans that came in before their profile
            self.on_footsteps(plan, "planner/footsteps")

    def on_footsteps(self, msg: FootstepPlanMsg, topic: str) -> None:
        self._handler_ns = time.perf_counter_ns()
        agent = msg.header.agent
        walk = self.walks.get(agent)
        if (agent, msg.plan_id) not in self.profiles and (walk is None or walk.plan_id != msg.plan_id):
            queue = self.waiting.setdefault((agent, msg.plan_id), [])
            if len(queue) < MAX_WAITING_PLANS:
                queue.append(msg)
            else:
                self.report(f"agent {agent!r}: plans of request {msg.plan_id} wait for a terrain/profile that "
                            f"does not come", topic=topic, field="plan_id", cause=f"noprofile:{agent}:{msg.plan_id}")
            return
        steps = [s.to_core() for s in msg.steps]
        final = msg.status != "planning"
        if walk is not None and walk.plan_id == msg.plan_id:
            if not walk.done:
                self._apply(agent, walk, msg.first_index, steps, final)
        elif walk is not None and msg.plan_id in walk.rejected:
            return       # a replan that came too late: its final whole plan must not restart the walk
        elif walk is not None and msg.first_index > 0 and not walk.done:
            self._continue_on_new_path(agent, walk, msg, steps, final)
        elif msg.first_index == 0:
            self._start(agent, msg, steps, final)
        else:
            self.report(f"agent {agent!r}: plan {msg.plan_id} continues a walk this node does not have",
                        topic=topic, field="first_index", cause=f"orphan:{agent}:{msg.plan_id}")
            return
        self._pump(agent)

    def _profile_for(self, agent: str, plan_id: int):
        prof = self.profiles.get((agent, plan_id))
        if prof is None:
            self.report(f"agent {agent!r}: plan {plan_id} arrived before its terrain/profile", level="error",
                        topic="planner/footsteps", field="plan_id", cause=f"noprofile:{agent}:{plan_id}")
            return None
        return GroundProfile(prof.vertices_sz), Path2D(prof.waypoints_xy)

    def _start(self, agent: str, msg: FootstepPlanMsg, steps: list[Footstep], final: bool) -> None:
        found = self._profile_for(agent, msg.plan_id)
        if found is None:
            return
        profile, path = found
        initial = (msg.initial_left_s_m, msg.initial_right_s_m, msg.initial_z_m)
        stream = GaitStream(profile, path, self.body, params=self.gait, initial_left_s_m=initial[0],
                            initial_right_s_m=initial[1], initial_z_m=initial[2])
        walk = Walk(plan_id=msg.plan_id, stream=stream, profile=profile, path=path, initial=initial)
        walk.received_ns = self._handler_ns
        self.walks[agent] = walk
        walk.body_pending = True        # skeleton and model go out right after frame 0 (latency)
        self._apply(agent, walk, 0, steps, final)

    def _apply(self, agent: str, walk: Walk, first: int, steps: list[Footstep], final: bool) -> None:
        """Steps ``first..`` from a plan of the walk's own plan_id; steps in motion stay."""
        stream = walk.stream
        have = stream.steps
        if first > len(have):
            self.report(f"agent {agent!r}: plan skips from step {len(have)} to {first}", topic="planner/footsteps",
                        field="first_index", cause=f"gap:{agent}:{walk.plan_id}")
            return
        j = max(first, self._first_free(walk))
        new = steps[j - first:]
        same = all(_same_step(a, b) for a, b in zip(have[j:], new))
        if not final and same and len(new) <= len(have) - j:
            return       # nothing new (e.g. a respawned planner re-sending the same steps)
        if final and same and len(new) == len(have) - j and stream.complete:
            return
        if j == len(have):
            stream.add_steps(new, complete=final)
        else:
            stream.replace_future_steps(j, new, complete=final)

    def _first_free(self, walk: Walk) -> int:
        """Index of the first step whose foot has not started to move (replaceable)."""
        have = walk.stream.steps
        if walk.stream.frames_emitted == 0:
            return 0            # nothing has moved yet
        for j in range(max(0, walk.last_step), len(have) + 1):
            if self._replaceable(walk, j):
                return j
        return len(have)

    @staticmethod
    def _replaceable(walk: Walk, j: int) -> bool:
        stream = walk.stream
        try:
            limit_s = stream.lift_off_s(j)     # step j's lift-off, or the horizon past the known steps
        except (IndexError, ValueError):
            return j >= len(stream.steps)
        emitted_until_s = (stream.frames_emitted - 1) / stream.params.fps if stream.frames_emitted else -1.0
        return emitted_until_s <= limit_s + 1e-12

    def _continue_on_new_path(self, agent: str, walk: Walk, msg: FootstepPlanMsg, steps: list[Footstep],
                              final: bool) -> None:
        found = self._profile_for(agent, msg.plan_id)
        if found is None:
            return
        if msg.first_index < self._first_free(walk) or msg.first_index > len(walk.stream.steps):
            self.report(f"agent {agent!r}: replan from step {msg.first_index} came too late (the gait is past it)",
                        topic="planner/footsteps", field="first_index", cause=f"late:{agent}:{msg.plan_id}")
            walk.rejected.add(msg.plan_id)
            return
        profile, path = found
        kept = list(walk.stream.steps[:msg.first_index])
        left, right, z = walk.initial
        stream = GaitStream(profile, path, self.body, params=self.gait, initial_left_s_m=left,
                            initial_right_s_m=right, initial_z_m=z)
        stream.add_steps(kept + steps, complete=final)
        skip = walk.stream.frames_emitted
        while stream.frames_emitted < skip:      # reproduce (and drop) the frames already sent
            if not len(stream.next_frames(skip - stream.frames_emitted)):
                break
        walk.stream, walk.profile, walk.path, walk.plan_id = stream, profile, path, msg.plan_id

    # ------------------------------------------------------------------ outputs
    def _publish_body(self, agent: str) -> None:
        offsets = rest_offsets_m(self.body)
        # JointFrame order: the seven joint angles, then the two toe joints (children of the ankles).
        names = [*JOINT_NAMES, *TOE_JOINT_NAMES]
        parent_of = {j: p for j, p, _ in HIERARCHY}
        parents = [names.index(parent_of[j]) if parent_of[j] in names else -1 for j in names]
        self.publish("gait/skeleton", SkeletonMsg(joint_names=tuple(names), parents=tuple(parents),
                                                  offsets_m=np.array([offsets[n] for n in names], dtype="<f8")),
                     agent=agent, frame_id="world")
        self.publish("humanoid/model", HumanoidModelMsg.from_body(self.body, name=self.params.body or "default"),
                     agent=agent)

    def tick(self) -> None:
        """Every 1 / tick_hz s (the timer is added in on_start): frames that fell due."""
        for agent in [a for a, w in self.walks.items() if not w.done]:
            self._pump(agent)

    def _pump(self, agent: str) -> None:
        walk = self.walks[agent]
        if walk.done:
            return
        if walk.t0_ns is None:
            if not self._send_first_frame(agent, walk):
                return
            if self.params.rate > 0:
                return          # the rest on the schedule
        now = self.now_ns()
        fps, rate = self.gait.fps, self.params.rate
        if rate > 0:
            due = int((now - walk.t0_ns) * 1e-9 * rate * fps) + 1
            want = max(0, min(MAX_FRAMES_PER_TICK, due - walk.sent))
        else:
            want = MAX_FRAMES_PER_TICK
        if want == 0:
            return
        self._fill(agent, walk, want)
        n = min(want, len(walk.buffer) - walk.buf_i) if walk.buffer is not None else 0
        if n:
            block = walk.buffer.slice(walk.buf_i, walk.buf_i + n)
            walk.buf_i += n
            if rate > 0:
                # Late: sent more than two ticks after its slot on the fixed schedule.
                due_ns = walk.t0_ns + (np.arange(walk.sent, walk.sent + n) / (fps * rate)) * 1e9
                walk.late += int(np.count_nonzero(now - due_ns > 2e9 / self.params.tick_hz))
            self._send_block(agent, walk, block)
        drained = walk.buffer is None or walk.buf_i == len(walk.buffer)
        if walk.stream.finished and drained and not walk.done:
            self._finish(agent, walk)

    def _send_first_frame(self, agent: str, walk: Walk) -> bool:
        """Frame 0 of a walk, the moment its first steps are known: it is the request's latency
        (bench/pipeline.py) and fixes t0.  Sent first, then checked (the check only reports).
        False when the stream has no frame yet."""
        frame0 = walk.stream.next_frames(1)
        if not len(frame0):
            return False
        walk.t0_ns = self.now_ns()
        self._send_block(agent, walk, frame0)
        walk.first_ms = (time.perf_counter_ns() - walk.received_ns) / 1e6
        if walk.body_pending:
            walk.body_pending = False
            self._publish_body(agent)
        if self.params.check_motion:
            self._check(agent, walk, frame0)        # a diagnostic: after the send, off the latency
        walk.buffer, walk.buf_i = None, 0
        return True

    def _fill(self, agent: str, walk: Walk, want: int) -> None:
        """Compute frames ahead in blocks (one call per ``lookahead_s``, not per frame), checked
        as they are made.  Pulled frames fix their steps, so the look-ahead stays short."""
        left = len(walk.buffer) - walk.buf_i if walk.buffer is not None else 0
        if left >= want:
            return
        if self.params.rate == 0:
            ahead = MAX_FRAMES_PER_TICK
        else:
            ahead = int(self.params.lookahead_s * self.gait.fps)
        new = walk.stream.next_frames(want - left + ahead)
        if not len(new):
            return
        if self.params.check_motion:
            self._check(agent, walk, new)
        rest = walk.buffer.slice(walk.buf_i, len(walk.buffer)) if left else None
        walk.buffer = Frames.concatenate([rest, new]) if rest is not None else new
        walk.buf_i = 0

    def _send_block(self, agent: str, walk: Walk, block) -> None:
        pos = block.positions_m[:, _POINT_ORDER]
        for i in range(len(block)):
            frame = JointFrameMsg(
                t_s=float(block.t_s[i]), step_index=int(block.step_index[i]),
                phase=_PHASES[int(block.phase[i]) - 1], support=_SUPPORTS[int(block.support[i])],
                pelvis_position_m=block.pelvis_pose[i, :3].astype("<f8"),
                pelvis_rpy_rad=np.array([0.0, 0.0, _yaw(block.pelvis_pose[i, 3:])]),
                joint_angles_rad=block.angles_rad[i].astype("<f8"), points_m=pos[i].astype("<f8"),
                toe_angles_rad=block.toe_angles_rad[i].astype("<f8"),
            )
            stamp = walk.t0_ns + int(block.t_s[i] * 1e9)
            self.publish("gait/frames", frame, agent=agent, stamp_ns=stamp, frame_id="world")
            if frame.step_index != walk.last_step:
                walk.last_step = frame.step_index
                self.publish("gait/progress", frame, agent=agent, stamp_ns=stamp, frame_id="world")
            walk.last_frame = frame
            walk.sent += 1

    def _check(self, agent: str, walk: Walk, block) -> None:
        from footfall.core.motion_check import check_motion

        frames = Frames.concatenate([walk.prev_block, block]) if walk.prev_block is not None else block
        problems = check_motion(frames, walk.profile, walk.path, self.body)
        walk.prev_block = block.slice(len(block) - 1, len(block))
        for v in problems:
            walk.violations += 1
            if v.kind not in walk.reported:
                walk.reported.add(v.kind)
                self._diagnose(agent, "error", INVARIANTS_FIELD, f"motion invariant broken: {v}",
                               count=walk.violations)

    def _finish(self, agent: str, walk: Walk) -> None:
        walk.done = True
        last = walk.last_frame
        if last is not None:
            stand = JointFrameMsg(t_s=last.t_s, step_index=last.step_index, phase="stand", support=last.support,
                                  pelvis_position_m=last.pelvis_position_m, pelvis_rpy_rad=last.pelvis_rpy_rad,
                                  joint_angles_rad=last.joint_angles_rad, points_m=last.points_m,
                                  toe_angles_rad=last.toe_angles_rad)
            self.publish("gait/progress", stand, agent=agent, frame_id="world")
        if walk.violations:
            self._diagnose(agent, "error", INVARIANTS_FIELD, f"{walk.violations} motion invariant violations "
                           f"in this walk", count=walk.violations)
        self._diagnose(agent, "info", DONE_FIELD, f"walk streamed: plan {walk.plan_id}, {walk.sent} frames, "
                       f"{len(walk.stream.steps)} steps, {walk.late} late frames, {walk.violations} violations, "
                       f"first frame {walk.first_ms:.2f} ms after its plan")
        # A streamed walk is only a record (plan id, counts): its stream, table and frames go, so
        # a long-running node's memory and garbage-collection passes do not grow with every walk.
        walk.stream = walk.buffer = walk.prev_block = None

    def _diagnose(self, agent: str, level: str, field: str, reason: str, *, count: int = 1) -> None:
        """A Diagnostic about one agent's stream (the header names the agent; the launcher's
        --exit-when-done and the client read these)."""
        log_fn = self.log.error if level == "error" else self.log.info
        log_fn("agent %s: %s", agent, reason)
        diag = DiagnosticMsg(level=level, node=self.name, topic=self.resolve("gait/frames"), field=field,
                             reason=reason[:1024], count=count)
        self.publish("diagnostics", diag, agent=agent)


def _yaw(q_wxyz: np.ndarray) -> float:
    w, x, y, z = (float(v) for v in q_wxyz)
    return float(np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z)))


def _same_step(a: Footstep, b: Footstep) -> bool:
    return a.index == b.index and a.foot == b.foot and a.s_m == b.s_m and a.z_m == b.z_m \
        and np.array_equal(a.swing_control_points_sz, b.swing_control_points_sz)


NODE = GaitGeneratorNode
