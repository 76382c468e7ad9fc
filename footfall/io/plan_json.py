"""plan.json: a footstep plan as a file (issue 2's format, ``"format": "footfall.plan/1"``).

Exactly the keys of issue 2, plus a few more (never fewer, never renamed)::

    {"format": "footfall.plan/1", "terrain": NAME, "status": "complete" | "infeasible",
     "reason": TEXT, "reached_s_m": S, "goal_s_m": S,
     "planner": {"kind", "horizon", "levels", "min_step_m", "max_step_m", ...},
     "body": {"thigh_m", "shank_m", "ankle_height_m", "heel_m", "toe_m", "hip_width_m", ...},
     "initial": {"left_s_m", "right_s_m", "z_m"},
     "steps": [{"index", "foot", "s_m", "x_m", "y_m", "z_m", "yaw_rad", "length_m", "rise_m",
                "energy_j_per_kg", "swing_control_points_sz": [[s, z] x 4], "pitch_rad",
                "lift_off_s_m"}],
     "efficiency_m_kg_per_j": E, "planning_ms": [one per planning call]}

``horizon`` is the number of steps, or the string "all" for the whole-walk optimisation.
Non-finite numbers are written as null (JSON has no NaN).
"""

from __future__ import annotations

import json
import math
import os
import pathlib
from typing import Any

import numpy as np

from footfall.core.body import Body
from footfall.core.plan import WalkPlan
from footfall.errors import ConfigError

FORMAT = "footfall.plan/1"
BODY_KEYS = ("thigh_m", "shank_m", "ankle_height_m", "heel_m", "toe_m", "hip_width_m")


def _num(x: float) -> float | None:
    x = float(x)
    return x if math.isfinite(x) else None


def plan_to_dict(plan: WalkPlan, *, terrain: str, body: Body, description: str = "") -> dict[str, Any]:
    """The plan as plain JSON-ready data (issue 2's keys first)."""
    cfg = plan.planner
    steps = []
    for st in plan.steps:
        cps = np.asarray(st.swing_control_points_sz, dtype=np.float64).reshape(4, 2)
        steps.append({
            "index": st.index, "foot": st.foot, "s_m": _num(st.s_m), "x_m": _num(st.x_m),
            "y_m": _num(st.y_m), "z_m": _num(st.z_m), "yaw_rad": _num(st.yaw_rad),
            "length_m": _num(st.length_m), "rise_m": _num(st.rise_m),
            "energy_j_per_kg": _num(st.energy_j_per_kg),
            "swing_control_points_sz": [[_num(s), _num(z)] for s, z in cps],
            "pitch_rad": _num(st.pitch_rad), "lift_off_s_m": _num(st.lift_off_s_m),
        })
    return {
        "format": FORMAT,
        "terrain": terrain,
        "status": plan.status,
        "reason": plan.reason,
        "reached_s_m": _num(plan.reached_s_m),
        "goal_s_m": _num(plan.goal_s_m),
        "planner": {"kind": cfg.kind, "horizon": "all" if cfg.horizon == 0 else cfg.horizon,
                    "levels": cfg.levels, "min_step_m": cfg.min_step_m, "max_step_m": cfg.max_step_m,
                    "initial_step_m": cfg.initial_step_m, "terrain_candidates": cfg.terrain_candidates},
        "body": {**{k: float(getattr(body, k)) for k in BODY_KEYS}, "height_m": float(body.height_m)},
        "initial": {"left_s_m": _num(plan.initial_left_s_m), "right_s_m": _num(plan.initial_right_s_m),
                    "z_m": _num(plan.initial_z_m)},
        "steps": steps,
        "efficiency_m_kg_per_j": _num(plan.efficiency_m_kg_per_j),
        "planning_ms": [_num(ms) for ms in plan.planning_ms],
        "description": description,
    }


def write_plan_json(path: str | os.PathLike[str], plan: WalkPlan, *, terrain: str, body: Body,
                    description: str = "") -> pathlib.Path:
    """Write ``plan`` to ``path`` (parent folders created).  ConfigError if it cannot be written."""
    out = pathlib.Path(path)
    text = json.dumps(plan_to_dict(plan, terrain=terrain, body=body, description=description),
                      indent=1, allow_nan=False)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp = out.with_name(out.name + ".tmp")
        tmp.write_text(text + "\n")
        tmp.replace(out)          # never leave a half-written plan.json behind
    except OSError as exc:
        raise ConfigError(f"{out}: cannot write the plan: {exc.strerror or exc}") from None
    return out
