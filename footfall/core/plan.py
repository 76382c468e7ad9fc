"""What a footstep plan is: the contract between the planner (core/walk.py) and the gait (core/gait.py).

A walk starts in double support with both ankles side by side at ``initial_left_s_m`` and
``initial_right_s_m``; then every step moves one foot (alternating) from its last placement to
``Footstep.s_m``.  Positions are the ankle joint's arc length along the path; ``z_m`` is the
height of the ground under the ankle (the sole rests there); ``swing_control_points_sz`` are the
four control points of the ankle joint's cubic Bezier from lift-off to landing (paper §5.2).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

Foot = Literal["left", "right"]
PlanStatus = Literal["planning", "complete", "infeasible"]
PlannerKind = Literal["bfp", "exact"]


def other_foot(foot: Foot) -> Foot:
    return "right" if foot == "left" else "left"


@dataclass(frozen=True, slots=True, kw_only=True)
class PlannerConfig:
    """Search settings (paper §4.2; reconstruction.md §3). ``horizon = 0`` means the whole walk."""

    kind: PlannerKind = "bfp"
    horizon: int = 4
    levels: int = 13
    min_step_m: float = 0.30
    max_step_m: float = 0.90
    initial_step_m: float = 0.60
    terrain_candidates: bool = True
    # Terrain-aware candidates may be shorter than the lattice (stair treads 28 cm apart); the
    # step model still rejects anything below its own minimum step.
    candidate_min_step_m: float = 0.15

    def __post_init__(self) -> None:
        if self.kind not in ("bfp", "exact"):
            raise ValueError(f"planner.kind must be 'bfp' or 'exact', got {self.kind!r}")
        if self.horizon < 0 or (self.kind == "bfp" and self.horizon == 0):
            raise ValueError("planner.horizon must be >= 1 (or 0 = whole walk, exact only)")
        if self.levels < 2:
            raise ValueError("planner.levels must be >= 2")
        if not 0.0 < self.min_step_m < self.max_step_m:
            raise ValueError("planner step range must satisfy 0 < min_step_m < max_step_m")
        if not 0.0 < self.candidate_min_step_m <= self.max_step_m:
            raise ValueError("planner.candidate_min_step_m must be in (0, max_step_m]")

    def step_levels_m(self) -> np.ndarray:
        """The K step lengths of the lattice, (levels,) float64, metres."""
        return np.linspace(self.min_step_m, self.max_step_m, self.levels)


@dataclass(frozen=True, slots=True, kw_only=True)
class Footstep:
    index: int
    foot: Foot
    s_m: float
    z_m: float
    pitch_rad: float                     # sole pitch (ground slope under the foot), + toe up
    length_m: float                      # from the other foot's last placement
    rise_m: float                        # ground height change from the lift-off placement
    energy_j_per_kg: float
    lift_off_s_m: float                  # where this foot left from (its previous placement)
    swing_control_points_sz: np.ndarray  # (4, 2) ankle Bezier, metres
    x_m: float = 0.0                     # world position and heading of the ankle, filled from the path
    y_m: float = 0.0
    yaw_rad: float = 0.0


@dataclass(frozen=True, slots=True, kw_only=True)
class WalkPlan:
    status: PlanStatus
    reason: str
    goal_s_m: float
    reached_s_m: float
    initial_left_s_m: float
    initial_right_s_m: float
    initial_z_m: float
    steps: tuple[Footstep, ...]
    planner: PlannerConfig
    planning_ms: tuple[float, ...] = field(default=())

    @property
    def efficiency_m_kg_per_j(self) -> float:
        """Sum of step lengths over sum of step energies (Eq. 5 over the whole plan)."""
        energy = sum(step.energy_j_per_kg for step in self.steps)
        return sum(step.length_m for step in self.steps) / energy if energy > 0 else 0.0
