"""Plain data the viewer draws: footstep markers, terrain, one whole walk (for static pages).

Built from the planner's ``Footstep`` objects, from plan.json/frames.json dictionaries (issue 2
and 3 formats) or from bus messages; the scene layer only ever sees these arrays.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from footfall.errors import ConfigError
from footfall.viz.geometry import POINTS
from footfall.viz.timeline import Pose


@dataclass(frozen=True, slots=True, kw_only=True)
class StepsView:
    """A plan's footsteps as arrays, one row per step (n steps).

    index (n,) int; left (n,) bool; xyz_m (n, 3) landing ankle ground point; yaw_rad, pitch_rad,
    energy_j_per_kg, planning_ms (n,); swing_sz (n, 4, 2) ankle Bezier control points (s, z).
    """

    index: np.ndarray
    left: np.ndarray
    xyz_m: np.ndarray
    yaw_rad: np.ndarray
    pitch_rad: np.ndarray
    energy_j_per_kg: np.ndarray
    planning_ms: np.ndarray
    swing_sz: np.ndarray
    status: str = "complete"

    def __len__(self) -> int:
        return len(self.index)

    @classmethod
    def empty(cls) -> "StepsView":
        z = np.zeros(0)
        return cls(index=np.zeros(0, dtype=np.int64), left=np.zeros(0, dtype=bool),
                   xyz_m=np.zeros((0, 3)), yaw_rad=z, pitch_rad=z, energy_j_per_kg=z,
                   planning_ms=z, swing_sz=np.zeros((0, 4, 2)))


def steps_from_rows(rows: Sequence[Mapping[str, object]], *, planning_ms: Sequence[float] = (),
                    status: str = "complete", source: str = "plan") -> StepsView:
    """Steps from plan.json-style dicts (keys of issue 2). Raises ConfigError naming the field."""
    n = len(rows)
    if n == 0:
        return StepsView.empty()
    try:
        index = np.array([int(r["index"]) for r in rows], dtype=np.int64)
        left = np.array([r["foot"] == "left" for r in rows], dtype=bool)
        xyz = np.array([[float(r.get("x_m", 0.0)), float(r.get("y_m", 0.0)), float(r["z_m"])]
                        for r in rows])
        yaw = np.array([float(r.get("yaw_rad", 0.0)) for r in rows])
        pitch = np.array([float(r.get("pitch_rad", 0.0)) for r in rows])
        energy = np.array([float(r["energy_j_per_kg"]) for r in rows])
        swing = np.array([np.asarray(r["swing_control_points_sz"], dtype=np.float64)
                          for r in rows])
    except KeyError as exc:
        raise ConfigError(f"{source}: steps[]: missing field {exc.args[0]!r}") from None
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{source}: steps[]: bad value ({exc})") from None
    if swing.shape != (n, 4, 2):
        raise ConfigError(f"{source}: steps[].swing_control_points_sz must be 4 [s, z] pairs")
    for name, arr in (("x_m/y_m/z_m", xyz), ("yaw_rad", yaw), ("energy_j_per_kg", energy),
                      ("swing_control_points_sz", swing)):
        if not np.isfinite(arr).all():
            raise ConfigError(f"{source}: steps[].{name} must be finite numbers")
    per_step = _per_step_ms(planning_ms, n)
    return StepsView(index=index, left=left, xyz_m=xyz, yaw_rad=yaw, pitch_rad=pitch,
                     energy_j_per_kg=energy, planning_ms=per_step, swing_sz=swing, status=status)


def steps_from_footsteps(steps: Iterable[object], *, planning_ms: Sequence[float] = (),
                         status: str = "complete") -> StepsView:
    """Steps from ``footfall.core.plan.Footstep`` objects (or anything with those attributes)."""
    rows = [{"index": s.index, "foot": s.foot, "x_m": s.x_m, "y_m": s.y_m, "z_m": s.z_m,
             "yaw_rad": s.yaw_rad, "pitch_rad": getattr(s, "pitch_rad", 0.0),
             "energy_j_per_kg": s.energy_j_per_kg,
             "swing_control_points_sz": s.swing_control_points_sz} for s in steps]
    return steps_from_rows(rows, planning_ms=planning_ms, status=status, source="footsteps")


def _per_step_ms(planning_ms: Sequence[float], n: int) -> np.ndarray:
    """Planning time attributed to each step: receding horizon commits one step per call, so
    call k is step k; a shorter list (whole-walk mode) spreads its total evenly."""
    ms = np.asarray(list(planning_ms), dtype=np.float64).reshape(-1)
    if len(ms) >= n:
        return ms[:n].copy()
    if len(ms) == 0:
        return np.full(n, np.nan)
    return np.full(n, float(ms.sum()) / n)


@dataclass(frozen=True, slots=True, kw_only=True)
class WalkData:
    """One whole walk of one agent: what a static page or a recording shows.

    terrain_vertices_m (v, 3), terrain_faces (f, 3); path_xyz_m (p, 3); poses in time order.
    """

    name: str
    terrain_vertices_m: np.ndarray
    terrain_faces: np.ndarray
    path_xyz_m: np.ndarray
    steps: StepsView
    poses: tuple[Pose, ...]
    fps: float = 60.0
    agent: str = "walker"
    extra: dict[str, object] = field(default_factory=dict)


def poses_from_frames(doc: Mapping[str, object], *, source: str = "frames") -> tuple[Pose, ...]:
    """Poses from a frames.json document (issue 3 format). Raises ConfigError naming the field."""
    if doc.get("format") != "footfall.frames/1":
        raise ConfigError(f"{source}: format must be 'footfall.frames/1', got {doc.get('format')!r}")
    if list(doc.get("points", POINTS)) != list(POINTS):
        raise ConfigError(f"{source}: points must be {list(POINTS)}")
    try:
        t = np.asarray(doc["t_s"], dtype=np.float64)
        pos = np.asarray(doc["positions_m"], dtype=np.float64)
        ang = np.asarray(doc["angles_rad"], dtype=np.float64)
    except KeyError as exc:
        raise ConfigError(f"{source}: missing field {exc.args[0]!r}") from None
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{source}: bad array ({exc})") from None
    n = len(t)
    if pos.shape != (n, len(POINTS), 3):
        raise ConfigError(f"{source}: positions_m must be [n][11][3] with n = len(t_s) = {n}")
    if ang.shape != (n, 7):
        raise ConfigError(f"{source}: angles_rad must be [n][7] with n = {n}")
    if not (np.isfinite(t).all() and np.isfinite(pos).all() and np.isfinite(ang).all()):
        raise ConfigError(f"{source}: t_s, positions_m and angles_rad must be finite")
    toes = _toe_angles(doc, n, source)
    step = list(doc.get("step_index", [0] * n))
    phase = list(doc.get("phase", ["T1"] * n))
    support = list(doc.get("support", ["double"] * n))
    if not len(step) == len(phase) == len(support) == n:
        raise ConfigError(f"{source}: step_index, phase and support must have {n} entries")
    return tuple(Pose(stamp_ns=int(round(t[i] * 1e9)), positions_m=pos[i], angles_rad=ang[i],
                      step_index=int(step[i]), phase=str(phase[i]), support=str(support[i]),
                      toe_angles_rad=toes[i])
                 for i in range(n))


def _toe_angles(doc: Mapping[str, object], n: int, source: str) -> np.ndarray:
    """(n, 2) toe angles [left, right] of a frames.json; a file written before the toe joint
    (no ``toe_angles_rad``) has straight toes."""
    from footfall.core.body import TOE_JOINT_NAMES
    if list(doc.get("toe_joints", TOE_JOINT_NAMES)) != list(TOE_JOINT_NAMES):
        raise ConfigError(f"{source}: toe_joints must be {list(TOE_JOINT_NAMES)}")
    if "toe_angles_rad" not in doc:
        return np.zeros((n, 2))
    try:
        toes = np.asarray(doc["toe_angles_rad"], dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{source}: toe_angles_rad: bad array ({exc})") from None
    if toes.shape != (n, 2):
        raise ConfigError(f"{source}: toe_angles_rad must be [n][2] with n = {n}")
    if not np.isfinite(toes).all():
        raise ConfigError(f"{source}: toe_angles_rad must be finite")
    return toes
