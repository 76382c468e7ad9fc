"""The message types of footfall's bus (SPEC §2): one frozen, keyword-only dataclass per type.

Each field carries its wire spec (footfall.msg.spec); ``messages/<Type>.json`` is the
language-neutral copy that a test checks against these classes.  Instances built in Python are
not validated (construction is trusted to be cheap); every *received* message is validated by the
decoder, field by field, and by the class's ``check()`` for relations between fields.

Schema evolution: add fields with defaults at the end of a class and bump its ``REVISION``; never
change the meaning or type of an existing field.

Here: the body, the path, the terrain and the footstep plan.  ``Header`` is in
footfall.msg.header, the skeleton and joint frames in footfall.msg.gait; both are re-exported.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import ClassVar

import numpy as np

from footfall.msg.fields import array, f64, frozen_array, i64, items, text, u64
from footfall.msg.spec import cross_check, register_struct

# Re-exported: the header and the gait's types live in their own modules, and
# ``from footfall.msg.types import X`` keeps working for every one of them.
from footfall.msg.gait import (
    JOINT_COUNT, PHASES, POINT_COUNT, POINT_NAMES, SUPPORTS, TOE_COUNT, JointFrameMsg,
    JointFramesMsg, SkeletonMsg,
)
from footfall.msg.header import AGENT_MAX_LEN, DEFAULT_HEADER, WIRE_VERSION, Header

FEET: tuple[str, ...] = ("left", "right")
PLAN_STATUSES: tuple[str, ...] = ("planning", "complete", "infeasible")
PLANNER_KINDS: tuple[str, ...] = ("bfp", "exact")

# The default ankle-to-ball distance as a share of ankle-to-toe (0.15 / 0.22 m at 1.75 m): a
# HumanoidModel of revision 1 has no ball_m.
_BALL_SHARE_OF_TOE = 0.15 / 0.22


@register_struct
@dataclass(frozen=True, slots=True, kw_only=True)
class HumanoidModelMsg:
    """The body (footfall.core.body.Body): segment lengths (m), mass fractions, joint limits (rad)."""

    WIRE_NAME: ClassVar[str] = "HumanoidModel"
    REVISION: ClassVar[int] = 2
    header: Header = DEFAULT_HEADER

    name: str = text("body name (config file stem)", default="")
    height_m: float = f64(unit="m", gt=0.0)
    thigh_m: float = f64(unit="m", gt=0.0)
    shank_m: float = f64(unit="m", gt=0.0)
    ankle_height_m: float = f64(unit="m", gt=0.0)
    heel_m: float = f64("ankle to heel along the sole", unit="m", gt=0.0)
    toe_m: float = f64("ankle to toe tip along the sole", unit="m", gt=0.0)
    hip_width_m: float = f64("between the hip joint centres", unit="m", gt=0.0)
    thigh_mass_fraction: float = f64(ge=0.0, le=1.0)
    shank_mass_fraction: float = f64(ge=0.0, le=1.0)
    foot_mass_fraction: float = f64(ge=0.0, le=1.0)
    hip_min_rad: float = f64(unit="rad")
    hip_max_rad: float = f64(unit="rad")
    knee_min_rad: float = f64(unit="rad")
    knee_max_rad: float = f64(unit="rad")
    ankle_min_rad: float = f64(unit="rad")
    ankle_max_rad: float = f64(unit="rad")
    joint_speed_max_rad_s: float = f64(unit="rad/s", gt=0.0)
    # Revision 2: the toe joint (footfall.core.body.TOE_JOINT_NAMES).
    ball_m: float | None = f64("ankle to the ball of the foot (the toe joint) along the sole; "
                               "nil = 0.15/0.22 of toe_m", unit="m", gt=0.0, nullable=True, default=None)
    toe_min_rad: float = f64(unit="rad", default=math.radians(-30.0))
    toe_max_rad: float = f64(unit="rad", default=math.radians(70.0))

    def check(self) -> None:
        for joint in ("hip", "knee", "ankle", "toe"):
            lo, hi = getattr(self, f"{joint}_min_rad"), getattr(self, f"{joint}_max_rad")
            cross_check(lo < hi, f"{joint}_min_rad", "range", f"must be < {joint}_max_rad")
        cross_check(self.ball_m is None or self.ball_m < self.toe_m, "ball_m", "range", "must be < toe_m")

    @classmethod
    def from_body(cls, body: object, *, name: str = "") -> "HumanoidModelMsg":
        """From a ``footfall.core.body.Body`` (any object with the same attributes)."""
        fields = {k: float(getattr(body, k)) for k in _BODY_FIELDS}
        return cls(name=name, **fields)

    def to_body(self) -> object:
        """As a ``footfall.core.body.Body`` (a revision 1 model: ball_m from toe_m)."""
        from footfall.core.body import Body
        fields = {k: getattr(self, k) for k in _BODY_FIELDS}
        if fields["ball_m"] is None:
            fields["ball_m"] = _BALL_SHARE_OF_TOE * self.toe_m
        return Body(**fields)


_BODY_FIELDS = (
    "height_m", "thigh_m", "shank_m", "ankle_height_m", "heel_m", "toe_m", "hip_width_m",
    "thigh_mass_fraction", "shank_mass_fraction", "foot_mass_fraction", "hip_min_rad",
    "hip_max_rad", "knee_min_rad", "knee_max_rad", "ankle_min_rad", "ankle_max_rad",
    "joint_speed_max_rad_s", "ball_m", "toe_min_rad", "toe_max_rad",
)


@register_struct
@dataclass(frozen=True, slots=True, kw_only=True)
class PathRequestMsg:
    """'Walk there': a path for the agent named in the header (nav/path)."""

    WIRE_NAME: ClassVar[str] = "PathRequest"
    REVISION: ClassVar[int] = 1
    header: Header = DEFAULT_HEADER

    waypoints_xy: np.ndarray = array("path polyline in the world xy plane", shape=(None, 2),
                                     unit="m", min_rows=2)
    terrain: str = text("terrain name; '' = the terrain node's current one", default="")
    start_s_m: float = f64("where the walk starts along the path", unit="m", ge=0.0, default=0.0)
    goal_s_m: float | None = f64("where it ends; nil = end of the path", unit="m", ge=0.0,
                                 nullable=True, default=None)
    request_id: int = u64("caller's id, echoed in the plan's plan_id", default=0)

    def check(self) -> None:
        legs = np.diff(self.waypoints_xy, axis=0)
        cross_check(bool((np.hypot(legs[:, 0], legs[:, 1]) > 1e-9).all()), "waypoints_xy", "range",
                    "two consecutive waypoints coincide")
        if self.goal_s_m is not None:
            cross_check(self.goal_s_m > self.start_s_m, "goal_s_m", "range", "must be > start_s_m")


@register_struct
@dataclass(frozen=True, slots=True, kw_only=True)
class TerrainMeshMsg:
    """The terrain surface for viewers (terrain/mesh, latched)."""

    WIRE_NAME: ClassVar[str] = "TerrainMesh"
    REVISION: ClassVar[int] = 1
    header: Header = DEFAULT_HEADER

    name: str = text("terrain name", default="")
    vertices: np.ndarray = array("world positions", dtypes=("<f4", "<f8"), shape=(None, 3),
                                 unit="m")
    faces: np.ndarray = array("triangles, counter-clockwise seen from above", dtypes=("<u4",),
                              shape=(None, 3))

    def check(self) -> None:
        if len(self.faces):
            cross_check(int(self.faces.max()) < len(self.vertices), "faces", "range",
                        "a face refers to a vertex beyond the vertex count")


@register_struct
@dataclass(frozen=True, slots=True, kw_only=True)
class GroundProfileMsg:
    """The ground along a path: (s, z) polyline with vertical risers (terrain/profile, latched)."""

    WIRE_NAME: ClassVar[str] = "GroundProfile"
    REVISION: ClassVar[int] = 1
    header: Header = DEFAULT_HEADER

    vertices_sz: np.ndarray = array("(s, z) polyline; equal consecutive s = a riser",
                                    shape=(None, 2), unit="m", min_rows=2)
    waypoints_xy: np.ndarray = array("the path it was cut along", shape=(None, 2), unit="m",
                                     min_rows=2)
    start_s_m: float = f64(unit="m", default=0.0)
    goal_s_m: float = f64(unit="m", default=0.0)
    terrain: str = text("terrain name", default="")
    request_id: int = u64("the PathRequest's request_id", default=0)

    def check(self) -> None:
        ds = np.diff(self.vertices_sz[:, 0])
        cross_check(bool((ds >= 0).all()), "vertices_sz", "range", "s decreases along the profile")
        cross_check(self.goal_s_m >= self.start_s_m, "goal_s_m", "range", "must be >= start_s_m")


@register_struct
@dataclass(frozen=True, slots=True, kw_only=True)
class FootstepMsg:
    """One step (footfall.core.plan.Footstep); a struct inside FootstepPlan."""

    WIRE_NAME: ClassVar[str] = "Footstep"
    REVISION: ClassVar[int] = 1

    index: int = i64("step number in the walk, from 0", ge=0, le=10_000_000)
    foot: str = text("the foot that moves", enum=FEET)
    s_m: float = f64("ankle arc length after the step", unit="m")
    z_m: float = f64("ground height under the ankle", unit="m")
    pitch_rad: float = f64("sole pitch, + toe up", unit="rad", ge=-1.6, le=1.6)
    length_m: float = f64("from the other foot's last placement", unit="m")
    rise_m: float = f64("ground height change from lift-off", unit="m")
    energy_j_per_kg: float = f64("Eq. 4 energy of the step", unit="J/kg", ge=0.0)
    lift_off_s_m: float = f64("where this foot left from", unit="m")
    swing_control_points_sz: np.ndarray = array("cubic Bezier of the ankle (paper §5.2)",
                                                shape=(4, 2), unit="m")
    x_m: float = f64("world ankle position", unit="m", default=0.0)
    y_m: float = f64(unit="m", default=0.0)
    yaw_rad: float = f64("heading, counter-clockwise from +x", unit="rad", default=0.0)

    @classmethod
    def from_core(cls, step: object) -> "FootstepMsg":
        return cls(**{name: getattr(step, name) for name in _FOOTSTEP_FIELDS})

    def to_core(self) -> object:
        from footfall.core.plan import Footstep
        return Footstep(**{name: getattr(self, name) for name in _FOOTSTEP_FIELDS})


_FOOTSTEP_FIELDS = (
    "index", "foot", "s_m", "z_m", "pitch_rad", "length_m", "rise_m", "energy_j_per_kg",
    "lift_off_s_m", "swing_control_points_sz", "x_m", "y_m", "yaw_rad",
)


@register_struct
@dataclass(frozen=True, slots=True, kw_only=True)
class FootstepPlanMsg:
    """A (partial) footstep plan for one agent (planner/footsteps, latched).

    Published progressively: ``status = planning`` while steps are still coming, with
    ``first_index`` = the index of ``steps[0]``; a receiver replaces its steps from that index on.
    ``plan_id`` names one request, ``revision`` counts its replans.
    """

    WIRE_NAME: ClassVar[str] = "FootstepPlan"
    REVISION: ClassVar[int] = 1
    header: Header = DEFAULT_HEADER

    status: str = text(enum=PLAN_STATUSES)
    reason: str = text("why infeasible (or a note)", max_len=1024, default="")
    goal_s_m: float = f64(unit="m")
    reached_s_m: float = f64("furthest point the plan reaches", unit="m")
    initial_left_s_m: float = f64(unit="m")
    initial_right_s_m: float = f64(unit="m")
    initial_z_m: float = f64(unit="m", default=0.0)
    steps: tuple[FootstepMsg, ...] = items("Footstep", "steps from first_index on")
    planning_ms: np.ndarray = array("planning time of each step (empty = not measured)",
                                    shape=(None,), unit="ms", default=frozen_array([]))
    efficiency_m_kg_per_j: float = f64("Eq. 5 over the whole plan so far", unit="m*kg/J", ge=0.0,
                                       default=0.0)
    planner_kind: str = text(enum=PLANNER_KINDS, default="bfp")
    planner_horizon: int = i64("steps per search (0 = whole walk)", ge=0, le=1000, default=4)
    planner_levels: int = i64("step-length levels K", ge=2, le=1000, default=13)
    plan_id: int = u64(default=0)
    revision: int = u64("replan count for this plan_id", default=0)
    first_index: int = i64("index of steps[0] in the walk", ge=0, le=10_000_000, default=0)

    def check(self) -> None:
        for i, step in enumerate(self.steps):
            cross_check(step.index == self.first_index + i, f"steps[{i}].index", "range",
                        f"expected {self.first_index + i}, got {step.index}")
        cross_check(len(self.planning_ms) in (0, len(self.steps)), "planning_ms", "shape",
                    "must be empty or have one entry per step")

    @classmethod
    def from_core(cls, plan: object, *, plan_id: int = 0, revision: int = 0,
                  first_index: int = 0) -> "FootstepPlanMsg":
        """From a ``footfall.core.plan.WalkPlan``; ``first_index`` drops the steps before it."""
        steps = tuple(FootstepMsg.from_core(s) for s in plan.steps[first_index:])
        planning = np.asarray(plan.planning_ms, dtype=np.float64)
        if len(planning) == len(plan.steps):
            planning = planning[first_index:]
        elif len(planning) != len(steps):
            planning = np.zeros(0)
        cfg = plan.planner
        return cls(
            status=plan.status, reason=plan.reason, goal_s_m=plan.goal_s_m,
            reached_s_m=plan.reached_s_m, initial_left_s_m=plan.initial_left_s_m,
            initial_right_s_m=plan.initial_right_s_m, initial_z_m=plan.initial_z_m,
            steps=steps, planning_ms=planning,
            efficiency_m_kg_per_j=float(plan.efficiency_m_kg_per_j),
            planner_kind=cfg.kind, planner_horizon=cfg.horizon, planner_levels=cfg.levels,
            plan_id=plan_id, revision=revision, first_index=first_index,
        )

    def to_core(self) -> object:
        """As a ``footfall.core.plan.WalkPlan`` (only the steps this message carries)."""
        from footfall.core.plan import PlannerConfig, WalkPlan
        return WalkPlan(
            status=self.status, reason=self.reason, goal_s_m=self.goal_s_m,
            reached_s_m=self.reached_s_m, initial_left_s_m=self.initial_left_s_m,
            initial_right_s_m=self.initial_right_s_m, initial_z_m=self.initial_z_m,
            steps=tuple(s.to_core() for s in self.steps),
            planner=PlannerConfig(kind=self.planner_kind, horizon=self.planner_horizon,
                                  levels=self.planner_levels),
            planning_ms=tuple(float(x) for x in self.planning_ms),
        )
