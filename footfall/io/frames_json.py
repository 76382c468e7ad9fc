"""frames.json: a walk's frames as a file (issue 3's format, ``"format": "footfall.frames/1"``).

Exactly the keys of issue 3, plus a few more (never fewer, never renamed)::

    {"format": "footfall.frames/1", "fps": F, "t_s": [n],
     "points": ["pelvis", "l_hip", ..., "r_toe"],          # footfall.core.skeleton.POINTS
     "positions_m": [n][11][3],                            # world frame, z up
     "joints": ["sacroiliac", "l_hip", ..., "r_ankle"],    # footfall.core.body.JOINT_NAMES
     "angles_rad": [n][7],
     "support": [n] of "left" | "right" | "double",
     "step_index": [n], "phase": [n] of "T1" | "T2" | "T3",
     # more: the pose the skeleton needs for forward kinematics
     "pelvis_pose": [n][7] (xyz + quaternion wxyz), "hip_rotation_rad": [n][2],
     "hip_adduction_rad": [n][2],
     "toe_joints": ["l_metatarsophalangeal", "r_metatarsophalangeal"],   # body.TOE_JOINT_NAMES
     "toe_angles_rad": [n][2],                             # + toes bent up (push-off)
     "body": {...}, "terrain": NAME}

Numbers are written with 9 significant decimals (well under the checker's 1 mm / 1e-6 rad).
``read_frames_json`` validates every key and shape and names the file and the key on error.  A
file written before the toe joint (no ``toe_joints``/``toe_angles_rad``) reads as straight toes.
"""

from __future__ import annotations

import json
import os
import pathlib
from typing import Any

import numpy as np

from footfall.core.body import JOINT_NAMES, TOE_JOINT_NAMES, Body
from footfall.core.gait import PHASE_NAMES, SUPPORT_NAMES, Frames
from footfall.core.skeleton import POINTS
from footfall.errors import ConfigError
from footfall.io.jsonfile import load_json

FORMAT = "footfall.frames/1"


def _rounded(a: np.ndarray) -> list:
    return np.round(np.asarray(a, dtype=np.float64), 9).tolist()


def frames_to_mapping(frames: Frames, *, fps: float, body: Body | None = None, terrain: str | None = None) -> dict:
    out: dict[str, Any] = {
        "format": FORMAT, "fps": float(fps), "t_s": _rounded(frames.t_s),
        "points": list(POINTS), "positions_m": _rounded(frames.positions_m),
        "joints": list(JOINT_NAMES), "angles_rad": _rounded(frames.angles_rad),
        "support": frames.support_names, "step_index": [int(i) for i in frames.step_index],
        "phase": frames.phase_names,
        "pelvis_pose": _rounded(frames.pelvis_pose),
        "hip_rotation_rad": _rounded(frames.hip_rotation_rad),
        "hip_adduction_rad": _rounded(frames.hip_adduction_rad),
        "toe_joints": list(TOE_JOINT_NAMES), "toe_angles_rad": _rounded(frames.toe_angles_rad),
    }
    if body is not None:
        out["body"] = body.as_dict()
    if terrain is not None:
        out["terrain"] = terrain
    return out


def write_frames_json(path: str | pathlib.Path, frames: Frames, *, fps: float, body: Body | None = None,
                      terrain: str | None = None) -> pathlib.Path:
    """Write atomically (a temporary file renamed over ``path``)."""
    p = pathlib.Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    tmp = p.with_name(p.name + ".tmp")
    with open(tmp, "w", encoding="utf-8") as fh:
        json.dump(frames_to_mapping(frames, fps=fps, body=body, terrain=terrain), fh, separators=(",", ":"))
    os.replace(tmp, p)
    return p


def _array(doc: dict, key: str, shape: tuple, where: str) -> np.ndarray:
    if key not in doc:
        raise ConfigError(f"{where}: missing key {key!r}")
    want = tuple(len(doc["t_s"]) if d == "n" else d for d in shape)
    try:
        arr = np.asarray(doc[key], dtype=np.float64)
    except (TypeError, ValueError):
        raise ConfigError(f"{where}: {key}: expected numbers in shape {list(want)}") from None
    if arr.shape != want and not (arr.size == 0 and want[0] == 0):
        raise ConfigError(f"{where}: {key}: expected shape {list(want)}, got {list(arr.shape)}")
    if not np.isfinite(arr).all():
        raise ConfigError(f"{where}: {key}: non-finite value")
    return arr.reshape(want)


def frames_from_mapping(doc: Any, *, where: str = "frames.json") -> tuple[Frames, float]:
    """``(Frames, fps)`` from a parsed frames.json; ``ConfigError`` naming the key when wrong."""
    if not isinstance(doc, dict):
        raise ConfigError(f"{where}: expected a JSON object")
    if doc.get("format") != FORMAT:
        raise ConfigError(f"{where}: format: expected {FORMAT!r}, got {doc.get('format')!r}")
    fps = doc.get("fps")
    if isinstance(fps, bool) or not isinstance(fps, (int, float)) or not fps > 0:
        raise ConfigError(f"{where}: fps: expected a positive number, got {fps!r}")
    if not isinstance(doc.get("t_s"), list):
        raise ConfigError(f"{where}: t_s: expected a list of times")
    if doc.get("points") != list(POINTS):
        raise ConfigError(f"{where}: points: expected {list(POINTS)}")
    if doc.get("joints") != list(JOINT_NAMES):
        raise ConfigError(f"{where}: joints: expected {list(JOINT_NAMES)}")
    if doc.get("toe_joints", list(TOE_JOINT_NAMES)) != list(TOE_JOINT_NAMES):
        raise ConfigError(f"{where}: toe_joints: expected {list(TOE_JOINT_NAMES)}")
    t = _array(doc, "t_s", ("n",), where)
    n = len(t)
    positions = _array(doc, "positions_m", ("n", len(POINTS), 3), where)
    angles = _array(doc, "angles_rad", ("n", len(JOINT_NAMES)), where)
    pose = _array(doc, "pelvis_pose", ("n", 7), where) if "pelvis_pose" in doc else np.zeros((n, 7))
    rot = _array(doc, "hip_rotation_rad", ("n", 2), where) if "hip_rotation_rad" in doc else np.zeros((n, 2))
    add = _array(doc, "hip_adduction_rad", ("n", 2), where) if "hip_adduction_rad" in doc else np.zeros((n, 2))
    toes = _array(doc, "toe_angles_rad", ("n", 2), where) if "toe_angles_rad" in doc else np.zeros((n, 2))
    codes = {}
    for key, names in (("support", SUPPORT_NAMES[:3]), ("phase", PHASE_NAMES)):
        values = doc.get(key)
        if not isinstance(values, list) or len(values) != n:
            raise ConfigError(f"{where}: {key}: expected a list of {n} names")
        bad = [v for v in values if v not in names]
        if bad:
            raise ConfigError(f"{where}: {key}: unknown value {bad[0]!r} (expected one of {', '.join(names)})")
        codes[key] = np.array([names.index(v) for v in values], dtype=np.int8)
    steps = doc.get("step_index")
    if not isinstance(steps, list) or len(steps) != n or not all(isinstance(i, int) and not isinstance(i, bool)
                                                                 for i in steps):
        raise ConfigError(f"{where}: step_index: expected a list of {n} integers")
    frames = Frames(t, positions, angles, pose, rot, add, codes["support"], np.array(steps, dtype=np.int64),
                    (codes["phase"] + 1).astype(np.int8), toes)
    return frames, float(fps)


def read_frames_json(path: str | pathlib.Path) -> tuple[Frames, float]:
    doc = load_json(path, what="frames file")
    return frames_from_mapping(doc, where=str(path))
