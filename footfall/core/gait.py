"""Footsteps -> a walk: key frames, per-phase interpolation, streaming (paper §5.1, §5.3, §5.4).

``generate_frames`` turns a whole ``WalkPlan`` into frames at ``GaitParams.fps``; ``GaitStream``
does the same incrementally (the gait node feeds steps as the planner publishes them), and the
two agree to the last bit on the same steps because both build the same phase table
(footfall/core/gait_keys.py) and evaluate it with the same vectorised code
(footfall/core/gait_eval.py).  Frames are arrays with a leading frame axis; nothing here loops
over frames in Python.

Time line of a walk with steps 0..N-1 (step i moves one foot to ``steps[i].s_m``):

    S (standing -> the first lift-off)   T3 T1 T2 (step 0)   T3 T1 T2 (step 1) ...   T3 T1 END
                                         lift  land

T3 = K3 -> K1 (initial swing), T1 = K1 -> K2 (terminal swing), T2 = K2 -> K3 (double support);
the last step's T2 ends standing (END, also labelled T2).  Phase durations come from Table 1
(footfall/core/timing.py) by each step's rise.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from footfall.core import gait_eval, gait_keys
from footfall.core.body import Body
from footfall.core.gait_keys_pushoff import LevelPushOff
from footfall.core.path import Path2D
from footfall.core.plan import Footstep, WalkPlan
from footfall.core.profile import GroundProfile
from footfall.core.skeleton import POINTS
from footfall.core.timing import DOWN, FLAT, UP, TimingRow, TimingTable
from footfall.errors import InfeasibleError

__all__ = ["POINTS", "SUPPORT_NAMES", "PHASE_NAMES", "GaitParams", "Frames", "generate_frames",
           "generate_frames_batch", "GaitStream"]

SUPPORT_NAMES: tuple[str, ...] = ("double", "left", "right", "none")   # Frames.support codes 0..3 ("none" never valid)
PHASE_NAMES: tuple[str, ...] = ("T1", "T2", "T3")             # Frames.phase codes 1, 2, 3 -> [code - 1]


@dataclass(frozen=True, slots=True, kw_only=True)
class GaitParams:
    """Gait settings: frame rate, Table 1, key-frame targets.  Angles rad, lengths m, times s."""

    fps: float = 60.0
    step_time_s: float = 0.5                 # ~120 steps/min, the cadence of Eq. 1 (reconstruction §6)
    flat: TimingRow = FLAT
    up: TimingRow = UP
    down: TimingRow = DOWN
    full_rise_m: float = 0.17
    turn_threshold_rad: float = math.radians(45.0)
    pelvic_tilt_rad: float = math.radians(7.0)   # constant forward tilt (sacroiliac); hips are measured from it
    start_time_s: float = 0.35               # standing -> first lift-off
    heel_strike_fraction: float = 0.50       # pelvis at K2, from the back ankle toward the front one
    toe_off_fraction: float = 0.65           # ... at K3
    back_offset_max_leg: float = 0.36        # pelvis at most this many leg lengths ahead of a flat back foot
    knee_heel_strike_rad: float = math.radians(4.5)    # front knee at K2 (reconstruction §9: 0-5)
    heel_strike_ankle_rad: float = math.radians(-5.0)  # front ankle at K2: the foot lands heel first, toe up ...
    heel_strike_pitch_max_rad: float = math.radians(25.0)   # ... by at most this, and comes down in T2
    heel_rocker_rise_m: float = 0.05         # ... on a landing about level with the lift-off (none from this rise)
    knee_step_down_rad: float = math.radians(22.0)     # front knee at K2 after a long swing descent
    bent_landing_from_m: float = 0.10        # swing curve drop (top - landing) where that starts
    bent_landing_span_m: float = 0.30        # ... and the extra drop over which it is fully bent
    knee_loading_rad: float = math.radians(17.0)       # front knee at K3 (loading response 15-20)
    knee_midstance_rad: float = math.radians(8.0)      # stance knee at K1
    knee_standing_rad: float = math.radians(4.0)
    toe_off_ankle_rad: float = math.radians(-20.0)     # back ankle at K3 (toe-off: -15..-25)
    roll_exponent: float = 1.0               # back-foot pitch ~ u**this over the push-off
    heel_strike_roll_share: float = 0.4     # share of the push-off roll done by the other heel strike
    heel_rise_t1: float = 1.0                # the stance heel rises over this last share of T1
    heel_rise_margin_rad: float = math.radians(6.0)    # ... or from where the flat ankle comes this near its limit
    unroll_fraction: float = 1.0            # the lifted foot is level again at this share of T3
    offset_fade_b: float = 0.55              # the push-off offset fades out by this Bezier t
    toe_straight_b: float = 0.55             # the swing's toes, bent at toe-off, are straight by this Bezier t
    land_blend_start: float = 0.6            # Bezier t from which the ankle eases onto the planted pose
    swing_toe_down_rad: float = math.radians(15.0)     # swing foot at most this far toe-down from its landing pitch
    swing_clearance_m: float = 0.0           # the per-frame lift keeps a swing sole this far off the ground
    lift_jump_m: float = 0.01                # a step of the sole's need at an edge from half this to this is lifted smoothly
    knee_swing_min_rad: float = math.radians(30.0)     # T1: the swing foot waits on its curve to keep this
    knee_swing_peak_rad: float = math.radians(63.0)    # K1: the swing foot is lifted so its knee bends this far
    knee_lift_end: float = 0.6               # ... the lift gone by this share of the way from K1 to the landing
    reach_soft_m: float = 0.01                # the swing's reach limit engages over about this distance
    knee_lift_min_rad: float = math.radians(11.0)      # a lifting leg is hurried along its curve to keep this
    reach_margin_m: float = 1e-4            # legs kept this much short of straight between keys
    lowering_samples: int = 16               # samples per phase for the pelvis lowering and swing lift (§4)
    level_push_off: LevelPushOff = LevelPushOff()     # level-ground push-off (docs/gait.md "Key poses")

    def __post_init__(self) -> None:
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            if isinstance(value, (TimingRow, LevelPushOff)):
                continue
            if field.name == "level_push_off":
                raise ValueError(f"gait.level_push_off must be a LevelPushOff, got {value!r}")
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f"gait.{field.name} must be a finite number, got {value!r}")
        for name in ("fps", "step_time_s", "full_rise_m", "turn_threshold_rad", "start_time_s",
                     "back_offset_max_leg", "reach_margin_m", "toe_straight_b", "knee_lift_end", "heel_rocker_rise_m"):
            if getattr(self, name) <= 0:
                raise ValueError(f"gait.{name} must be > 0, got {getattr(self, name)!r}")
        for name in ("heel_strike_fraction", "toe_off_fraction", "heel_rise_t1", "heel_strike_roll_share", "unroll_fraction",
                     "land_blend_start", "offset_fade_b", "toe_straight_b", "knee_lift_end"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"gait.{name} must be in [0, 1], got {getattr(self, name)!r}")
        if abs(self.pelvic_tilt_rad) > math.radians(30.0):
            raise ValueError(f"gait.pelvic_tilt_rad must be within +-30 deg (0.5236 rad), got {self.pelvic_tilt_rad!r}")
        if self.heel_strike_pitch_max_rad < 0:
            raise ValueError(f"gait.heel_strike_pitch_max_rad must be >= 0, got {self.heel_strike_pitch_max_rad!r}")
        if not isinstance(self.lowering_samples, int) or self.lowering_samples < 4:
            raise ValueError("gait.lowering_samples must be an integer >= 4")

    @property
    def timing(self) -> TimingTable:
        return TimingTable(step_time_s=self.step_time_s, flat=self.flat, up=self.up, down=self.down,
                           full_rise_m=self.full_rise_m)


@dataclass(frozen=True, slots=True)
class Frames:
    """A block of n frames.  World frame z up, x forward at the start; metres, radians, seconds.

    t_s (n,); positions_m (n, 11, 3) in ``POINTS`` order; angles_rad (n, 7) in
    ``body.JOINT_NAMES`` order; pelvis_pose (n, 7) = pelvis xyz + yaw quaternion wxyz;
    hip_rotation_rad, hip_adduction_rad (n, 2) left/right (see footfall/core/skeleton.py);
    support (n,) int8 codes into ``SUPPORT_NAMES`` (the feet planted: flat and not moving);
    step_index (n,) int64 (the step whose foot swings or has just landed); phase (n,) int8 1..3;
    toe_angles_rad (n, 2) left/right, the toe joints (``body.TOE_JOINT_NAMES``: toes' pitch - foot
    pitch, + bent up; they bend while the heel rises in push-off and straighten in the swing).
    """

    t_s: np.ndarray
    positions_m: np.ndarray
    angles_rad: np.ndarray
    pelvis_pose: np.ndarray
    hip_rotation_rad: np.ndarray
    hip_adduction_rad: np.ndarray
    support: np.ndarray
    step_index: np.ndarray
    phase: np.ndarray
    toe_angles_rad: np.ndarray

    def __len__(self) -> int:
        return len(self.t_s)

    @classmethod
    def empty(cls) -> "Frames":
        return cls(np.zeros(0), np.zeros((0, 11, 3)), np.zeros((0, 7)), np.zeros((0, 7)),
                   np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0, np.int8), np.zeros(0, np.int64),
                   np.zeros(0, np.int8), np.zeros((0, 2)))

    @classmethod
    def concatenate(cls, blocks: Sequence["Frames"]) -> "Frames":
        blocks = [b for b in blocks if len(b)] or [cls.empty()]
        return cls(*(np.concatenate([getattr(b, f.name) for b in blocks])
                     for f in dataclasses.fields(cls)))

    def slice(self, start: int, stop: int) -> "Frames":
        return Frames(*(getattr(self, f.name)[start:stop] for f in dataclasses.fields(self)))

    @property
    def support_names(self) -> list[str]:
        return [SUPPORT_NAMES[c] for c in self.support.tolist()]

    @property
    def phase_names(self) -> list[str]:
        return [PHASE_NAMES[c - 1] for c in self.phase.tolist()]


def generate_frames(plan: WalkPlan, profile: GroundProfile, path: Path2D, body: Body, *,
                    params: GaitParams = GaitParams()) -> Frames:
    """Every frame of ``plan`` at ``params.fps``, from standing to standing."""
    table = gait_keys.build_table(plan.steps, profile=profile, path=path, body=body, params=params,
                                  initial_left_s_m=plan.initial_left_s_m,
                                  initial_right_s_m=plan.initial_right_s_m,
                                  initial_z_m=plan.initial_z_m, complete=True)
    n = int(math.floor(table.end_s * params.fps + 1e-9)) + 1
    return gait_eval.evaluate(table, np.arange(n), profile=profile, path=path, body=body, params=params)


def generate_frames_batch(plans: Sequence[WalkPlan], profiles: Sequence[GroundProfile],
                          paths: Sequence[Path2D], body: Body, *,
                          params: GaitParams = GaitParams(),
                          out: Sequence[np.ndarray] | None = None) -> list[Frames]:
    """``generate_frames`` for many agents (one list entry each, equal to it bit for bit).

    One phase table per agent, all built at once (gait_tables_many.build_tables: the array work
    over all agents' steps together, each table equal to its own build_table); the lowering pass
    and the frames of all agents are then computed in one compiled call that reads the tables'
    shared columns in place (gait_eval.evaluate_many).  The returned frames are views of arrays
    shared by the batch: new ones, or ``out`` (``gait_eval.frame_buffers(m)`` with m at least the
    batch's frame count, reused call after call: fresh arrays cost their page faults, 120-420 ns
    a frame here; the frames returned are valid until the next call that reuses them)."""
    from footfall.core.gait_tables_many import build_tables

    plans, profiles, paths = list(plans), list(profiles), list(paths)
    if not len(plans) == len(profiles) == len(paths):
        raise ValueError(f"generate_frames_batch: {len(plans)} plans, {len(profiles)} profiles, {len(paths)} paths")
    tables = build_tables([p.steps for p in plans], profiles=profiles, paths=paths,
                          initial_left_s_m=[p.initial_left_s_m for p in plans],
                          initial_right_s_m=[p.initial_right_s_m for p in plans],
                          initial_z_m=[p.initial_z_m for p in plans], body=body, params=params)
    counts = [int(math.floor(t.end_s * params.fps + 1e-9)) + 1 for t in tables]
    return gait_eval.evaluate_many(tables, [np.arange(n) for n in counts], profiles=profiles, paths=paths,
                                   body=body, params=params, out=out)


class GaitStream:
    """Incremental frames: feed footsteps as they arrive, pull frames as they become known.

    Frames up to the heel strike of the last known step are final (the double support after it
    depends on whether another step follows); ``add_steps(..., complete=True)`` marks the end of
    the walk so the stream can finish standing.  ``replace_future_steps`` swaps the steps from an
    index on (replanning) as long as that step's foot has not started to move.
    """

    def __init__(self, profile: GroundProfile, path: Path2D, body: Body, *, params: GaitParams = GaitParams(),
                 initial_left_s_m: float, initial_right_s_m: float, initial_z_m: float) -> None:
        self._profile, self._path, self._body, self._params = profile, path, body, params
        self._initial = (float(initial_left_s_m), float(initial_right_s_m), float(initial_z_m))
        self._steps: list[Footstep] = []
        self._complete = False
        self._next_frame = 0
        self._table: gait_keys.PhaseTable | None = None
        self._stale = True
        self._resume_from = 0          # first step whose rows must be built again
        self._buffer: tuple[int, Frames] = (0, Frames.empty())      # (first frame index, frames ahead)

    @property
    def steps(self) -> tuple[Footstep, ...]:
        return tuple(self._steps)

    @property
    def frames_emitted(self) -> int:
        return self._next_frame

    @property
    def complete(self) -> bool:
        return self._complete

    @property
    def finished(self) -> bool:
        """All steps are known and every frame has been pulled."""
        table = self._current_table()
        return self._complete and self._next_frame > int(math.floor(table.end_s * self._params.fps + 1e-9))

    def add_steps(self, steps: Sequence[Footstep], *, complete: bool = False) -> None:
        """Append steps (in order); ``complete`` marks the last one as the end of the walk."""
        if self._complete and steps:
            raise InfeasibleError("gait stream: the walk was marked complete; use replace_future_steps")
        if steps and self._table is not None:
            self._resume_from = min(self._resume_from, max(len(self._steps) - 1, 0))
        self._steps.extend(steps)
        self._complete = self._complete or complete
        self._stale = True

    def replace_future_steps(self, from_index: int, steps: Sequence[Footstep], *, complete: bool = False) -> None:
        """Replace steps ``from_index``.. with ``steps``; the motion already pulled stays as it was."""
        if not 0 <= from_index <= len(self._steps):
            raise InfeasibleError(f"gait stream: from_index {from_index} outside 0..{len(self._steps)}")
        table = self._current_table()
        emitted_until_s = (self._next_frame - 1) / self._params.fps if self._next_frame else -1.0
        limit_s = table.step_lift_off_s(from_index) if steps else table.step_last_safe_s(from_index - 1)
        if emitted_until_s > limit_s + 1e-12:
            raise InfeasibleError(f"gait stream: step {from_index} is already in motion "
                                  f"(frames pulled to t={emitted_until_s:.3f} s)")
        del self._steps[from_index:]
        self._steps.extend(steps)
        self._complete = complete
        self._buffer = (0, Frames.empty())          # frames ahead may belong to the replaced steps
        self._resume_from = min(self._resume_from, max(from_index - 1, 0))
        self._stale = True

    def next_frames(self, max_frames: int) -> Frames:
        """Up to ``max_frames`` frames that are known by now (possibly none)."""
        table = self._current_table()
        fps = self._params.fps
        if self._complete:
            last = int(math.floor(table.end_s * fps + 1e-9))
        else:
            last = int(math.ceil(table.horizon_s * fps - 1e-9)) - 1
        start = self._next_frame
        stop = min(last + 1, start + max(0, int(max_frames)))
        if stop <= start:
            return Frames.empty()
        # Frames are evaluated ahead in blocks of up to a second (one vectorised call instead of
        # many small ones) and served from the buffer: each frame depends only on the phase
        # table rows before the horizon, which new steps never change.
        first, buf = self._buffer
        if not (first <= start and stop <= first + len(buf)):
            ahead = min(last + 1, start + max(stop - start, int(round(self._params.fps))))
            buf = gait_eval.evaluate(table, np.arange(start, ahead), profile=self._profile, path=self._path,
                                     body=self._body, params=self._params)
            first = start
            self._buffer = (first, buf)
        self._next_frame = stop
        return buf.slice(start - first, stop - first)

    @property
    def params(self) -> GaitParams:
        return self._params

    def lift_off_s(self, index: int) -> float:
        """When step ``index``'s foot starts to move (s, walk time); for a step not known yet
        (``index >= len(steps)``) the horizon: frames before it are final whatever comes next.
        Steps ``index``.. can be replaced while no frame after this time has been pulled."""
        table = self._current_table()
        return table.step_lift_off_s(index) if index < len(self._steps) else table.horizon_s

    def _current_table(self) -> "gait_keys.PhaseTable":
        if self._table is None or self._stale:
            left, right, z = self._initial
            resume = (self._table, self._resume_from) if self._table is not None and self._resume_from > 0 else None
            self._table = gait_keys.build_table(self._steps, profile=self._profile, path=self._path,
                                                body=self._body, params=self._params, initial_left_s_m=left,
                                                initial_right_s_m=right, initial_z_m=z, complete=self._complete,
                                                resume=resume)
            self._stale = False
            self._resume_from = len(self._steps)
        return self._table
