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
from footfall.io.jsonfile import load_json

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


def _field(doc: Any, key: str, kind: type | tuple[type, ...], where: str) -> Any:
    if not isinstance(doc, dict) or key not in doc:
        raise ConfigError(f"{where}: missing key {key!r}")
    value = doc[key]
    if kind is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ConfigError(f"{where}.{key}: expected a finite number, got {value!r}")
        return float(value)
    if not isinstance(value, kind) or isinstance(value, bool) and kind is int:
        raise ConfigError(f"{where}.{key}: expected {getattr(kind, '__name__', kind)}, got {value!r}")
    return value


def plan_from_dict(doc: Any, *, source: str = "plan.json") -> WalkPlan:
    """A ``WalkPlan`` back from plan.json data; ConfigError naming ``source`` and the field."""
    from footfall.core.plan import Footstep, PlannerConfig

    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        got = doc.get("format") if isinstance(doc, dict) else type(doc).__name__
        raise ConfigError(f"{source}: format must be {FORMAT!r}, got {got!r}")
    status = _field(doc, "status", str, source)
    if status not in ("complete", "infeasible", "planning"):
        raise ConfigError(f"{source}.status: expected 'complete' or 'infeasible', got {status!r}")
    p = _field(doc, "planner", dict, source)
    horizon = p.get("horizon")
    try:
        config = PlannerConfig(kind=_field(p, "kind", str, f"{source}.planner"),
                               horizon=0 if horizon == "all" else _field(p, "horizon", int, f"{source}.planner"),
                               levels=_field(p, "levels", int, f"{source}.planner"),
                               min_step_m=_field(p, "min_step_m", float, f"{source}.planner"),
                               max_step_m=_field(p, "max_step_m", float, f"{source}.planner"))
    except ValueError as exc:
        raise ConfigError(f"{source}.planner: {exc}") from None
    initial = _field(doc, "initial", dict, source)
    steps = []
    for i, st in enumerate(_field(doc, "steps", list, source)):
        w = f"{source}.steps[{i}]"
        foot = _field(st, "foot", str, w)
        if foot not in ("left", "right"):
            raise ConfigError(f"{w}.foot: expected 'left' or 'right', got {foot!r}")
        cps = np.asarray(_field(st, "swing_control_points_sz", list, w), dtype=object)
        try:
            cps = np.asarray(cps.tolist(), dtype=np.float64).reshape(4, 2)
        except (TypeError, ValueError):
            raise ConfigError(f"{w}.swing_control_points_sz: expected 4 [s, z] pairs") from None
        nums = {k: _field(st, k, float, w) for k in ("s_m", "x_m", "y_m", "z_m", "yaw_rad", "length_m",
                                                   "rise_m", "energy_j_per_kg")}
        extra = {k: float(st[k]) for k in ("pitch_rad", "lift_off_s_m") if isinstance(st.get(k), (int, float))}
        steps.append(Footstep(index=_field(st, "index", int, w), foot=foot, swing_control_points_sz=cps,
                              pitch_rad=extra.get("pitch_rad", 0.0),
                              lift_off_s_m=extra.get("lift_off_s_m", float(cps[0, 0])), **nums))
    z0 = initial.get("z_m")
    return WalkPlan(status=status, reason=_field(doc, "reason", str, source),
                    goal_s_m=_field(doc, "goal_s_m", float, source),
                    reached_s_m=_field(doc, "reached_s_m", float, source),
                    initial_left_s_m=_field(initial, "left_s_m", float, f"{source}.initial"),
                    initial_right_s_m=_field(initial, "right_s_m", float, f"{source}.initial"),
                    initial_z_m=float(z0) if isinstance(z0, (int, float)) else float("nan"),
                    steps=tuple(steps), planner=config,
                    planning_ms=tuple(float(x) for x in doc.get("planning_ms", []) if isinstance(x, (int, float))))


def read_plan_json(path: str | os.PathLike[str]) -> WalkPlan:
    """Read a plan.json written by ``write_plan_json`` (or any tool following the format)."""
    doc = load_json(path, what="plan file")
    return plan_from_dict(doc, source=str(path))
