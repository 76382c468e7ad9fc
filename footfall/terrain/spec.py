"""Terrain spec files (``config/terrains/*.yaml``, issue 2's format) -> ``TerrainSpec``.

The format, exactly::

    name: upstairs                 # required, [a-z0-9_]+
    description: Five 17 cm steps. # optional
    profile:                       # either `pieces` or `polyline`
      start_z_m: 0.0               # optional, default 0 (pieces only)
      pieces:                      # in walking order, one key each
        - flat: 1.5
        - stairs: {count: 5, rise_m: 0.17, run_m: 0.30}
        - slope: {run_m: 2.0, angle_deg: 10}
        - riser: 0.10
        - box: {run_m: 0.10, height_m: 0.05}
        - gap: {run_m: 1.2, depth_m: 1.0}
      # or: polyline: [[s_m, z_m], ...]   s non-decreasing; equal s = vertical riser
    path: {waypoints: [[0, 0], [4, 0], [4, 2]]}   # optional; default straight along +x
    start_s_m: 0.3                 # optional, default profile start + 0.3
    goal_s_m: 7.0                  # optional, default profile end - 0.3

Every mistake is one ``ConfigError`` line ``file:line: field: message``.
"""

from __future__ import annotations

import logging
import pathlib
import re
from dataclasses import dataclass
from typing import Any

import numpy as np

from footfall.core.path import Path2D
from footfall.core.profile import GroundProfile
from footfall.errors import ConfigError
from footfall.io.yamlfile import check_keys, decode_dataclass, decode_value, fail, load_yaml, where
from footfall.terrain.pieces import PIECE_KINDS, Flat, Piece, Riser, check_piece, pieces_to_polyline, simplify_polyline

log = logging.getLogger(__name__)

CONFIG_DIR = pathlib.Path(__file__).resolve().parents[2] / "config"
TERRAIN_DIR = CONFIG_DIR / "terrains"
DEFAULT_MARGIN_M = 0.3          # default start/goal distance from the profile's ends
_NAME_RE = re.compile(r"[a-z0-9_]+")
_TOP_KEYS = ("name", "description", "profile", "path", "start_s_m", "goal_s_m")


@dataclass(frozen=True, slots=True, kw_only=True)
class TerrainSpec:
    """A loaded terrain: the ground along the path, where it lies in the world, start and goal.

    ``profile`` s is arc length along ``path`` (m); ``start_s_m`` is where both ankles stand side
    by side at the start, ``goal_s_m`` where the walk should end.  ``source`` is the file (or the
    name hint of a mapping).  ``pieces`` are the decoded pieces when the spec used them, else ().
    """

    name: str
    description: str
    profile: GroundProfile
    path: Path2D
    start_s_m: float
    goal_s_m: float
    source: str
    pieces: tuple[Piece, ...] = ()


def resolve_terrain_path(path: str | pathlib.Path) -> pathlib.Path:
    """A file path as given, or a bare scenario name (``upstairs``) from ``config/terrains/``."""
    p = pathlib.Path(path)
    if not p.exists() and p.suffix == "" and len(p.parts) == 1:
        candidate = TERRAIN_DIR / f"{p}.yaml"
        if candidate.exists():
            return candidate
        known = ", ".join(scenario_names())
        raise ConfigError(f"{p}: no such terrain file or scenario (scenarios: {known})")
    return p


def scenario_names() -> list[str]:
    """Names of the scenarios in ``config/terrains/``, sorted."""
    return sorted(f.stem for f in TERRAIN_DIR.glob("*.yaml"))


def load_terrain(path: str | pathlib.Path) -> TerrainSpec:
    """Load a terrain spec file (or a scenario name); raises ``ConfigError`` with file:line: field."""
    p = resolve_terrain_path(path)
    doc = load_yaml(p, what="terrain file")
    spec = terrain_from_mapping(doc, name_hint=str(p))
    log.debug("terrain %s from %s: %d profile vertices, %d risers", spec.name, p,
              len(spec.profile.vertices_sz), len(spec.profile.risers()))
    return spec


def terrain_from_mapping(doc: Any, *, name_hint: str = "<string>") -> TerrainSpec:
    """Decode a spec already parsed into a mapping (from a file, the bus or code).

    Mappings from ``load_yaml`` carry line numbers; plain dicts are reported as ``name_hint``.
    """
    try:
        return _decode(doc, name_hint)
    except ConfigError as exc:
        text = str(exc)
        if text.startswith("<input>"):
            text = name_hint + text[len("<input>"):]
            raise ConfigError(text) from None
        raise


def _decode(doc: Any, source: str) -> TerrainSpec:
    check_keys(doc, "", allowed=_TOP_KEYS, required=("name", "profile"))
    name = decode_value(str, doc["name"], field="name", parent=doc, key="name")
    if not _NAME_RE.fullmatch(name):
        fail(doc, "name", f"must be lower-case letters, digits and _ only ([a-z0-9_]+), got {name!r}", key="name")
    description = ""
    if "description" in doc:
        description = decode_value(str, doc["description"], field="description", parent=doc, key="description")
    vertices, pieces = _decode_profile(doc["profile"], doc)
    profile = GroundProfile(vertices)

    if "path" in doc:
        path = _decode_path(doc["path"], doc)
    else:
        path = Path2D.straight(profile.s_max_m)

    start = profile.s_min_m + DEFAULT_MARGIN_M
    goal = profile.s_max_m - DEFAULT_MARGIN_M
    if "start_s_m" in doc:
        start = decode_value(float, doc["start_s_m"], field="start_s_m", parent=doc, key="start_s_m")
    if "goal_s_m" in doc:
        goal = decode_value(float, doc["goal_s_m"], field="goal_s_m", parent=doc, key="goal_s_m")
    lo, hi = profile.s_min_m, profile.s_max_m
    if not lo <= start <= hi:
        fail(doc, "start_s_m", f"must lie on the profile [{lo:g}, {hi:g}] m, got {start:g}", key="start_s_m")
    if not lo <= goal <= hi:
        fail(doc, "goal_s_m", f"must lie on the profile [{lo:g}, {hi:g}] m, got {goal:g}",
             key="goal_s_m" if "goal_s_m" in doc else "profile")
    if not goal > start:
        fail(doc, "goal_s_m", f"must be beyond start_s_m = {start:g} m, got {goal:g}",
             key="goal_s_m" if "goal_s_m" in doc else "start_s_m")
    if path.length_m < goal - 1e-9:
        fail(doc["path"], "path.waypoints", f"the path is {path.length_m:.3f} m long, shorter than "
             f"goal_s_m = {goal:g} m", key="waypoints")
    return TerrainSpec(name=name, description=description, profile=profile, path=path,
                       start_s_m=float(start), goal_s_m=float(goal), source=source, pieces=pieces)


def _decode_profile(node: Any, doc: Any) -> tuple[np.ndarray, tuple[Piece, ...]]:
    if not isinstance(node, dict):
        fail(doc, "profile", "expected a mapping with `pieces` or `polyline`", key="profile")
    check_keys(node, "profile", allowed=("start_z_m", "pieces", "polyline"))
    if ("pieces" in node) == ("polyline" in node):
        fail(node, "profile", "give exactly one of `pieces` or `polyline`")
    if "polyline" in node:
        if "start_z_m" in node:
            fail(node, "profile.start_z_m", "only with `pieces` (polyline points are absolute)", key="start_z_m")
        return _decode_polyline(node["polyline"], node), ()
    start_z = 0.0
    if "start_z_m" in node:
        start_z = decode_value(float, node["start_z_m"], field="profile.start_z_m", parent=node, key="start_z_m")
    pieces = _decode_pieces(node["pieces"], node)
    try:
        vertices = pieces_to_polyline(pieces, start_z_m=start_z)
    except ValueError as exc:
        # Only the whole-course checks remain here (starts or ends with a riser); name the piece.
        msg = str(exc)
        index = int(msg.split("[", 1)[1].split("]", 1)[0]) if msg.startswith("pieces[") else None
        seq = node["pieces"]
        line = where(seq, index) if index is not None else where(node, "pieces")
        field, _, rest = msg.partition(": ")
        raise ConfigError(f"{line}: profile.{field}: {rest}") from None
    return vertices, tuple(pieces)


def _decode_pieces(seq: Any, node: Any) -> list[Piece]:
    if not isinstance(seq, list) or not seq:
        fail(node, "profile.pieces", "expected a non-empty list of pieces", key="pieces")
    kinds = list(PIECE_KINDS)
    out: list[Piece] = []
    for i, item in enumerate(seq):
        field = f"profile.pieces[{i}]"
        if not isinstance(item, dict) or len(item) != 1:
            fail(seq, field, f"expected one of {', '.join(kinds)} with its value, e.g. `- flat: 1.5`", key=i)
        check_keys(item, field, allowed=kinds)
        (kind, value), = item.items()
        cls = PIECE_KINDS[kind]
        field = f"{field}.{kind}"
        if cls is Flat:
            piece: Piece = Flat(run_m=decode_value(float, value, field=field, parent=item, key=kind))
        elif cls is Riser:
            piece = Riser(rise_m=decode_value(float, value, field=field, parent=item, key=kind))
        else:
            if not isinstance(value, dict):
                names = ", ".join(cls.__slots__)
                fail(item, field, f"expected a mapping with {names}", key=kind)
            piece = decode_dataclass(cls, value, field=field)
        try:
            check_piece(piece)
        except ValueError as exc:
            sub, _, message = str(exc).partition(": ")
            if isinstance(value, dict):
                fail(value, f"{field}.{sub}", message, key=sub)
            fail(item, field, message, key=kind)
        out.append(piece)
    return out


def _decode_polyline(seq: Any, node: Any) -> np.ndarray:
    field = "profile.polyline"
    if not isinstance(seq, list) or len(seq) < 2:
        fail(node, field, "expected a list of at least 2 [s_m, z_m] points", key="polyline")
    pts = np.array([decode_value(tuple[float, float], p, field=f"{field}[{i}]", parent=seq, key=i)
                    for i, p in enumerate(seq)], dtype=np.float64)
    ds = np.diff(pts[:, 0])
    for i in range(1, len(pts)):
        if ds[i - 1] < 0.0:
            fail(seq, f"{field}[{i}]", f"s must not decrease: {pts[i - 1, 0]:g} then {pts[i, 0]:g}", key=i)
        if i >= 2 and ds[i - 1] == 0.0 and ds[i - 2] == 0.0:
            fail(seq, f"{field}[{i}]", f"three points share s = {pts[i, 0]:g} (one riser needs two)", key=i)
    if ds[0] == 0.0:
        fail(seq, f"{field}[1]", "the ground must not start with a vertical riser", key=1)
    if ds[-1] == 0.0:
        fail(seq, f"{field}[{len(pts) - 1}]", "the ground must not end with a vertical riser", key=len(pts) - 1)
    if pts[-1, 0] <= pts[0, 0]:
        fail(node, field, "the profile has no horizontal extent", key="polyline")
    return simplify_polyline(pts)


def _decode_path(node: Any, doc: Any) -> Path2D:
    check_keys(node, "path", allowed=("waypoints",), required=("waypoints",), parent=doc, key="path")
    seq = node["waypoints"]
    if not isinstance(seq, list) or len(seq) < 2:
        fail(node, "path.waypoints", "expected a list of at least 2 [x_m, y_m] points", key="waypoints")
    pts = [decode_value(tuple[float, float], p, field=f"path.waypoints[{i}]", parent=seq, key=i)
           for i, p in enumerate(seq)]
    for i in range(1, len(pts)):
        if np.hypot(pts[i][0] - pts[i - 1][0], pts[i][1] - pts[i - 1][1]) <= 1e-9:
            fail(seq, f"path.waypoints[{i}]", f"coincides with waypoint {i - 1}", key=i)
    return Path2D(np.array(pts, dtype=np.float64))


def terrain_to_mapping(spec: TerrainSpec) -> dict[str, Any]:
    """A plain mapping (polyline form) that ``terrain_from_mapping`` reads back to the same spec.

    For sending a spec over the bus or writing it out; pieces are not kept, the profile is.
    """
    return {
        "name": spec.name,
        "description": spec.description,
        "profile": {"polyline": spec.profile.vertices_sz.tolist()},
        "path": {"waypoints": spec.path.waypoints_xy.tolist()},
        "start_s_m": spec.start_s_m,
        "goal_s_m": spec.goal_s_m,
    }

