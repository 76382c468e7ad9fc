"""Terrain meshes: a spec extruded along its path, heightmaps, and mesh files read by trimesh.

World frame (docs/conventions.md): x forward at the start of the path, z up, metres.  Every
function returns a ``trimesh.Trimesh`` whose top surface is the ground; ``raycast`` finds the
profile along any path on it by casting rays down.
"""

from __future__ import annotations

import logging
import pathlib

import numpy as np
import trimesh

from footfall.core.path import Path2D
from footfall.core.profile import GroundProfile
from footfall.errors import ConfigError

log = logging.getLogger(__name__)

MESH_SUFFIXES = (".obj", ".stl", ".ply", ".glb", ".gltf", ".off")
HEIGHTMAP_SUFFIXES = (".npy", ".png")
# Sharper path corners than this are mitred as if they were this sharp, so the extruded
# cross-sections stay finite (a 180 degree hairpin in one waypoint would need an infinite mitre).
_MAX_MITRE_DEG = 150.0


def _corner_turns(path: Path2D) -> np.ndarray:
    """Signed heading change (rad, + = left) at each interior waypoint, sharp ones clamped."""
    lim = np.radians(_MAX_MITRE_DEG)
    return np.clip(path.heading_changes_rad(), -lim, lim)


def _stations(profile: GroundProfile, path: Path2D, half_m: float) -> tuple[np.ndarray, ...]:
    """The cross-sections' arc lengths ``s``, heights ``z``, legs and corners, in walking order.

    Stations: every profile vertex; where the inside of a corner's clipping starts or two
    clippings meet (``_sections``); and at each path corner four sections at one s: the end of
    the incoming leg (before and after a riser standing on the corner), the bisector, and the
    start of the outgoing leg, so the outside of the corner is a level wedge at the corner's
    height.  Returns (k,) arrays ``s``, ``z``, ``leg`` (index of the leg a section is
    perpendicular to) and ``corner`` (index of the corner whose bisector it lies on, else -1).
    """
    v = profile.vertices_sz
    # The strip covers the profile and the whole path: a path longer than its profile (a curve
    # whose legs add up to a little more) continues at the end height, so any path along the
    # strip can be ray cast to its end.
    lo, hi = min(v[0, 0], 0.0), max(v[-1, 0], path.length_m)
    corners, turns = path.corner_s_m(), _corner_turns(path)
    reach = half_m * np.tan(np.abs(turns) / 2.0)          # along the leg, to the inner mitre point
    extra = [s_ for s_ in (0.0, path.length_m) if not v[0, 0] <= s_ <= v[-1, 0]]
    extra += [*(corners - reach), *(corners + reach)]
    for i in range(len(corners) - 1):                       # where two same-side clippings meet
        if turns[i] * turns[i + 1] > 0.0:
            t0, t1 = np.tan(abs(turns[i]) / 2), np.tan(abs(turns[i + 1]) / 2)
            extra.append((corners[i] * t1 + corners[i + 1] * t0) / (t0 + t1))
    extra = np.unique(np.asarray(extra, dtype=np.float64))
    extra = extra[(extra >= lo) & (extra <= hi) & ~np.isin(extra, v[:, 0]) & ~np.isin(extra, corners)]
    plain = ~np.isin(v[:, 0], corners)
    s = [v[plain, 0], extra]
    z = [v[plain, 1], profile.height_at(extra)]
    cum = path.cumulative_s_m
    leg_of = lambda q: np.clip(np.searchsorted(cum, q, side="right") - 1, 0, len(cum) - 2)  # noqa: E731
    leg = [leg_of(s[0]), leg_of(s[1])]
    corner = [np.full(len(s[0]), -1), np.full(len(s[1]), -1)]
    for c, s_c in enumerate(corners):
        if not lo < s_c < hi:
            continue
        z_in = float(profile.height_at(np.nextafter(s_c, -np.inf)))
        z_out = float(profile.height_at(s_c))
        rows = [(z_in, c, -1)] + ([(z_out, c, -1)] if z_out != z_in else []) + [(z_out, c, c), (z_out, c + 1, -1)]
        s.append(np.full(len(rows), s_c))
        z.append(np.array([r[0] for r in rows]))
        leg.append(np.array([r[1] for r in rows]))
        corner.append(np.array([r[2] for r in rows]))
    s, z, leg, corner = (np.concatenate(x) for x in (s, z, leg, corner))
    # Stable sort keeps the two vertices of a riser, and a corner's sections, in walking order.
    order = np.argsort(s, kind="stable")
    return s[order], z[order], leg[order], corner[order]


def _sections(path: Path2D, s: np.ndarray, leg: np.ndarray, corner: np.ndarray,
              half_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Offsets (k, 2) from the centre line to the left and right ends of each cross-section.

    The ground anywhere on the strip is the profile at the nearest point of the path.  So on a
    leg a section is perpendicular to it, ``half_m`` each side, except on the inside of a
    corner, where it stops on the corner's bisector (the inside never folds over itself); a
    bisector section runs from the corner out to the outer mitre point ``half_m / cos(turn/2)``
    away, where both legs' outer edges meet.
    """
    corners, turns = path.corner_s_m(), _corner_turns(path)
    headings = np.arctan2(*np.diff(path.waypoints_xy, axis=0)[:, ::-1].T)
    h = headings[leg]
    normal = np.stack([-np.sin(h), np.cos(h)], axis=-1)                  # unit, to the left
    left_ext = np.full(len(s), half_m)
    right_ext = np.full(len(s), half_m)
    for c, (s_c, turn) in enumerate(zip(corners, turns)):
        if turn == 0.0:
            continue
        # Corner c ends leg c and starts leg c + 1.
        near = (leg == c) | (leg == c + 1)
        clip = np.abs(s - s_c) / np.tan(abs(turn) / 2.0)
        side = left_ext if turn > 0.0 else right_ext                       # the inside of the turn
        side[near] = np.minimum(side[near], clip[near])
    left, right = normal * left_ext[:, None], -normal * right_ext[:, None]
    for c in np.unique(corner[corner >= 0]):
        turn = turns[c]
        h_mid = headings[c] + turn / 2.0
        mitre = np.array([-np.sin(h_mid), np.cos(h_mid)]) * (half_m / np.cos(turn / 2.0))
        at = corner == c
        # Inside: the corner itself; outside: the mitre point.
        left[at], right[at] = (np.zeros(2), -mitre) if turn >= 0.0 else (mitre, np.zeros(2))
    return left, right


def extrude_profile(profile: GroundProfile, path: Path2D, *, width_m: float = 1.5,
                    base_depth_m: float = 0.5) -> trimesh.Trimesh:
    """A solid strip ``width_m`` wide whose top is ``profile`` laid along ``path``.

    Cross-sections stand at every profile vertex and path corner, so risers are exactly
    vertical faces and the ground along the path's centre line is exactly the profile; anywhere
    on the strip the ground is the profile at the nearest point of the path (``_sections``).
    The strip has side walls and end caps down to ``base_depth_m`` below the lowest ground.
    It spans the profile and the whole path (the end heights continue where one is longer).
    Returns a ``trimesh.Trimesh`` (metres, world frame, top faces' normals up).
    """
    if not (np.isfinite(width_m) and width_m > 0.0):
        raise ValueError(f"width_m must be > 0, got {width_m!r}")
    half = width_m / 2.0
    s, z, leg, corner = _stations(profile, path, half)
    centre = path.point_at(s)                                   # (k, 2)
    left, right = _sections(path, s, leg, corner, half)
    k = len(s)
    z_base = float(z.min()) - base_depth_m
    xy_l, xy_r = centre + left, centre + right
    top_l, top_r = np.column_stack([xy_l, z]), np.column_stack([xy_r, z])
    bot_l, bot_r = np.column_stack([xy_l, np.full(k, z_base)]), np.column_stack([xy_r, np.full(k, z_base)])
    vertices = np.concatenate([top_l, top_r, bot_l, bot_r])
    TL, TR, BL, BR = 0, k, 2 * k, 3 * k
    i = np.arange(k - 1)
    j = i + 1
    # Top: ground and risers alike (a riser is a quad between two sections at one s).
    faces = [np.column_stack([TL + i, TR + i, TR + j]), np.column_stack([TL + i, TR + j, TL + j])]
    # Walls and bottom only where a side moves in xy (not at risers, not on a corner's inside).
    moves_l = np.any(xy_l[j] != xy_l[i], axis=1)
    moves_r = np.any(xy_r[j] != xy_r[i], axis=1)
    li, lj = i[moves_l], j[moves_l]
    ri, rj = i[moves_r], j[moves_r]
    bi, bj = i[moves_l | moves_r], j[moves_l | moves_r]
    faces += [
        np.column_stack([BL + bi, BR + bj, BR + bi]), np.column_stack([BL + bi, BL + bj, BR + bj]),   # bottom
        np.column_stack([TL + li, TL + lj, BL + lj]), np.column_stack([TL + li, BL + lj, BL + li]),   # left wall
        np.column_stack([TR + ri, BR + rj, TR + rj]), np.column_stack([TR + ri, BR + ri, BR + rj]),   # right wall
        np.array([[TL, BL, BR], [TL, BR, TR]]),                                                       # start cap
        np.array([[TL + k - 1, TR + k - 1, BR + k - 1], [TL + k - 1, BR + k - 1, BL + k - 1]]),      # end cap
    ]
    faces = np.concatenate(faces)
    tri = vertices[faces]
    area2 = np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    faces = faces[area2 > 1e-12]                                # drop the slivers corners leave
    mesh = trimesh.Trimesh(vertices=vertices, faces=faces, process=False)
    log.debug("extruded %d stations into %d faces", k, len(mesh.faces))
    return mesh


def heightmap_to_mesh(heights_m: np.ndarray, *, cell_m: float,
                      origin_xy_m: tuple[float, float] = (0.0, 0.0)) -> trimesh.Trimesh:
    """A ground surface from a grid of heights.

    ``heights_m``: (rows, cols) float, metres; row i lies at y = origin_y + i * cell_m and
    column j at x = origin_x + j * cell_m (x forward, as the default path).  Each grid point is
    a vertex; each cell two triangles, normals up.
    """
    h = np.asarray(heights_m, dtype=np.float64)
    if h.ndim != 2 or h.shape[0] < 2 or h.shape[1] < 2:
        raise ValueError(f"a heightmap must be a 2-D grid of at least 2 x 2, got shape {h.shape}")
    if not np.isfinite(h).all():
        raise ValueError("a heightmap must be finite everywhere")
    if not (np.isfinite(cell_m) and cell_m > 0.0):
        raise ValueError(f"cell_m must be > 0, got {cell_m!r}")
    rows, cols = h.shape
    yy, xx = np.meshgrid(np.arange(rows) * cell_m + origin_xy_m[1], np.arange(cols) * cell_m + origin_xy_m[0],
                         indexing="ij")
    vertices = np.column_stack([xx.ravel(), yy.ravel(), h.ravel()])
    idx = np.arange(rows * cols).reshape(rows, cols)
    a, b = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel()      # (i, j), (i, j+1)
    c, d = idx[1:, :-1].ravel(), idx[1:, 1:].ravel()        # (i+1, j), (i+1, j+1)
    faces = np.concatenate([np.column_stack([a, b, d]), np.column_stack([a, d, c])])
    return trimesh.Trimesh(vertices=vertices, faces=faces, process=False)


def load_heightmap(path: str | pathlib.Path, *, cell_m: float, height_scale_m: float,
                   origin_xy_m: tuple[float, float] = (0.0, 0.0)) -> trimesh.Trimesh:
    """A heightmap file as a mesh: ``.npy`` (2-D numbers) or a 16-bit grayscale ``.png``.

    Height = stored value * ``height_scale_m`` (for a PNG, metres per grey level; for a float
    ``.npy`` of metres use 1.0).  Grid layout as in ``heightmap_to_mesh``.  A missing or bad
    file is a one-line ``ConfigError`` naming it.
    """
    p = pathlib.Path(path)
    if not p.exists():
        raise ConfigError(f"{p}: no such heightmap file")
    for name, value in (("cell_m", cell_m), ("height_scale_m", height_scale_m)):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value) or value <= 0:
            raise ConfigError(f"{p}: {name}: must be a positive number, got {value!r}")
    suffix = p.suffix.lower()
    try:
        if suffix == ".npy":
            grid = np.load(p, allow_pickle=False)
            if grid.dtype.kind not in "iuf":
                raise ValueError(f"expected numbers, got dtype {grid.dtype}")
        elif suffix == ".png":
            grid = _read_png16(p)
        else:
            raise ValueError(f"unknown heightmap format {suffix!r} (use {', '.join(HEIGHTMAP_SUFFIXES)})")
        return heightmap_to_mesh(grid.astype(np.float64) * height_scale_m, cell_m=float(cell_m),
                                 origin_xy_m=origin_xy_m)
    except (ValueError, OSError) as exc:
        raise ConfigError(f"{p}: cannot read heightmap: {exc}") from None


def _read_png16(p: pathlib.Path) -> np.ndarray:
    """A grayscale PNG as a (rows, cols) integer array (16-bit kept as is; 8-bit allowed)."""
    from PIL import Image, UnidentifiedImageError   # Pillow comes with matplotlib

    try:
        with Image.open(p) as img:
            if img.mode not in ("I;16", "I;16B", "I", "L"):
                raise ValueError(f"expected a grayscale 16-bit PNG, got mode {img.mode}")
            return np.array(img)
    except UnidentifiedImageError:
        raise ValueError("not a PNG image") from None


def load_mesh(path: str | pathlib.Path) -> trimesh.Trimesh:
    """A mesh file trimesh reads (OBJ, STL, PLY, GLB/glTF, OFF), scenes flattened to one mesh.

    A missing, unreadable or empty file is a one-line ``ConfigError`` naming it.
    """
    p = pathlib.Path(path)
    if not p.exists():
        raise ConfigError(f"{p}: no such mesh file")
    if p.suffix.lower() not in MESH_SUFFIXES:
        raise ConfigError(f"{p}: unknown mesh format {p.suffix!r} (use {', '.join(MESH_SUFFIXES)})")
    try:
        loaded = trimesh.load(str(p), force="mesh")
    except Exception as exc:   # trimesh raises many kinds for a bad file; all mean "cannot load"
        raise ConfigError(f"{p}: cannot load mesh: {type(exc).__name__}: {exc}".splitlines()[0]) from None
    if not isinstance(loaded, trimesh.Trimesh) or len(loaded.faces) == 0:
        raise ConfigError(f"{p}: cannot load mesh: no triangles in the file")
    return loaded


def load_terrain_mesh(path: str | pathlib.Path, *, width_m: float = 1.5, cell_m: float | None = None,
                      height_scale_m: float = 1.0):
    """Any terrain file as ``(mesh, spec)``: a spec YAML (extruded; spec returned), a heightmap
    (needs ``cell_m``) or a mesh file (spec None).  For the terrain node and the CLI."""
    from footfall.terrain.spec import load_terrain, resolve_terrain_path

    p = pathlib.Path(path)
    suffix = p.suffix.lower()
    if suffix in (".yaml", ".yml") or (suffix == "" and not p.exists()):
        spec = load_terrain(resolve_terrain_path(p))
        return extrude_profile(spec.profile, spec.path, width_m=width_m), spec
    if suffix in HEIGHTMAP_SUFFIXES:
        if cell_m is None:
            raise ConfigError(f"{p}: a heightmap needs cell_m (metres per grid cell)")
        return load_heightmap(p, cell_m=cell_m, height_scale_m=height_scale_m), None
    return load_mesh(p), None
