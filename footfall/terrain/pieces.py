"""Terrain pieces (flat, stairs, slope, riser, box, gap) expanded into a ground polyline.

Pure: no I/O.  The spec loader (``footfall.terrain.spec``) decodes YAML into these pieces; tests
and benchmarks build terrains in code, and ``random_terrain`` makes seeded random courses for
everyone's property tests.  A polyline is the (n, 2) ``[s, z]`` array of
``footfall.core.profile.GroundProfile``: s non-decreasing, two equal consecutive s = a vertical
riser (paper §3: the profile is known by "the locations where height changes").
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence, Union

import numpy as np

# Slopes steeper than this are walls, not slopes; a spec should say `riser` instead.
MAX_SLOPE_DEG = 60.0


@dataclass(frozen=True, slots=True, kw_only=True)
class Flat:
    """Level ground, ``run_m`` > 0 long."""

    run_m: float


@dataclass(frozen=True, slots=True, kw_only=True)
class Stairs:
    """``count`` stairs, each a riser of ``rise_m`` (signed, < 0 goes down) then a tread of ``run_m``."""

    count: int
    rise_m: float
    run_m: float


@dataclass(frozen=True, slots=True, kw_only=True)
class Slope:
    """A straight incline of horizontal length ``run_m``; ``angle_deg`` < 0 goes down."""

    run_m: float
    angle_deg: float


@dataclass(frozen=True, slots=True, kw_only=True)
class Riser:
    """One vertical step of ``rise_m`` (signed, not 0)."""

    rise_m: float


@dataclass(frozen=True, slots=True, kw_only=True)
class Box:
    """An obstacle: up ``height_m`` (> 0), a top ``run_m`` long, back down."""

    run_m: float
    height_m: float


@dataclass(frozen=True, slots=True, kw_only=True)
class Gap:
    """A ditch: down ``depth_m`` (> 0), a bottom ``run_m`` wide, back up."""

    run_m: float
    depth_m: float


Piece = Union[Flat, Stairs, Slope, Riser, Box, Gap]
PIECE_KINDS: dict[str, type] = {
    "flat": Flat, "stairs": Stairs, "slope": Slope, "riser": Riser, "box": Box, "gap": Gap,
}


def check_piece(piece: Piece) -> None:
    """Raise ``ValueError("field: message")`` when a piece's numbers make no terrain.

    The field is relative to the piece (``run_m``, ``count``, ...), so the spec loader can
    prefix it with the piece's place in the file.
    """
    for name in piece.__slots__:  # type: ignore[attr-defined]
        value = getattr(piece, name)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ValueError(f"{name}: expected a finite number, got {value!r}")
    if hasattr(piece, "run_m") and piece.run_m <= 0.0:
        raise ValueError(f"run_m: must be > 0, got {piece.run_m!r}")
    if isinstance(piece, Stairs):
        if not isinstance(piece.count, int) or piece.count < 1:
            raise ValueError(f"count: must be a whole number >= 1, got {piece.count!r}")
        if piece.rise_m == 0.0:
            raise ValueError("rise_m: must not be 0 (use flat)")
    elif isinstance(piece, Slope):
        if not abs(piece.angle_deg) < MAX_SLOPE_DEG:
            raise ValueError(f"angle_deg: must be within +-{MAX_SLOPE_DEG:g}, got {piece.angle_deg!r}")
    elif isinstance(piece, Riser):
        if piece.rise_m == 0.0:
            raise ValueError("rise_m: must not be 0")
    elif isinstance(piece, Box):
        if piece.height_m <= 0.0:
            raise ValueError(f"height_m: must be > 0, got {piece.height_m!r}")
    elif isinstance(piece, Gap):
        if piece.depth_m <= 0.0:
            raise ValueError(f"depth_m: must be > 0, got {piece.depth_m!r}")


def _piece_points(piece: Piece, s: float, z: float) -> list[tuple[float, float]]:
    """The vertices a piece adds after the current point (s, z)."""
    if isinstance(piece, Flat):
        return [(s + piece.run_m, z)]
    if isinstance(piece, Stairs):
        pts = []
        for i in range(piece.count):
            z_i = z + (i + 1) * piece.rise_m   # multiply, not accumulate: exact heights per stair
            pts += [(s + i * piece.run_m, z_i), (s + (i + 1) * piece.run_m, z_i)]
        return pts
    if isinstance(piece, Slope):
        return [(s + piece.run_m, z + piece.run_m * math.tan(math.radians(piece.angle_deg)))]
    if isinstance(piece, Riser):
        return [(s, z + piece.rise_m)]
    if isinstance(piece, Box):
        top = z + piece.height_m
        return [(s, top), (s + piece.run_m, top), (s + piece.run_m, z)]
    if isinstance(piece, Gap):
        bottom = z - piece.depth_m
        return [(s, bottom), (s + piece.run_m, bottom), (s + piece.run_m, z)]
    raise TypeError(f"not a terrain piece: {piece!r}")


def simplify_polyline(vertices_sz: np.ndarray) -> np.ndarray:
    """Drop repeated points, merge consecutive risers and join collinear runs.

    ``vertices_sz``: (n, 2) float64.  Returns (m, 2), m <= n, describing the same ground.
    """
    out: list[list[float]] = []
    for s, z in np.asarray(vertices_sz, dtype=np.float64):
        if out and out[-1][0] == s and out[-1][1] == z:
            continue
        if len(out) >= 2:
            (s0, z0), (s1, z1) = out[-2], out[-1]
            riser_again = s0 == s1 == s
            # Collinear with the previous edge (cross product ~ 0, same direction): extend it.
            cross = (s1 - s0) * (z - z1) - (z1 - z0) * (s - s1)
            same_way = (s1 - s0) * (s - s1) + (z1 - z0) * (z - z1) > 0.0
            if riser_again or (abs(cross) <= 1e-12 and same_way and s1 > s0 and s > s1):
                out[-1] = [float(s), float(z)]
                if out[-1] == out[-2]:          # a riser up then down by as much: nothing left
                    out.pop()
                continue
        out.append([float(s), float(z)])
    return np.array(out, dtype=np.float64).reshape(-1, 2)


def pieces_to_polyline(pieces: Sequence[Piece], *, start_s_m: float = 0.0, start_z_m: float = 0.0) -> np.ndarray:
    """Expand pieces in walking order into the ground polyline.

    Returns (n, 2) float64 ``[s, z]`` metres, starting at ``(start_s_m, start_z_m)``, simplified
    (no repeated points, collinear runs joined).  Raises ``ValueError("pieces[i].field: ...")``
    for a bad piece, or when the ground starts or ends with a riser (nowhere to stand).
    """
    if not pieces:
        raise ValueError("pieces: at least one piece is needed")
    s, z = float(start_s_m), float(start_z_m)
    points: list[tuple[float, float]] = [(s, z)]
    for i, piece in enumerate(pieces):
        try:
            check_piece(piece)
        except ValueError as exc:
            raise ValueError(f"pieces[{i}].{_kind_name(piece)}.{exc}") from None
        points += _piece_points(piece, s, z)
        s, z = points[-1]
    poly = simplify_polyline(np.array(points))
    if len(poly) < 2 or poly[-1, 0] <= poly[0, 0]:
        raise ValueError("pieces: the ground has no horizontal extent")
    if poly[1, 0] == poly[0, 0]:
        raise ValueError("pieces[0]: the ground must not start with a riser (add a flat before it)")
    if poly[-1, 0] == poly[-2, 0]:
        raise ValueError(f"pieces[{len(pieces) - 1}]: the ground must not end with a riser (add a flat after it)")
    return poly


def _kind_name(piece: object) -> str:
    for name, cls in PIECE_KINDS.items():
        if isinstance(piece, cls):
            return name
    return type(piece).__name__


def random_pieces(
    rng: np.random.Generator,
    *,
    length_m: float = 8.0,
    lead_m: float = 1.5,
    tail_m: float = 1.5,
    rise_range_m: tuple[float, float] = (0.12, 0.20),
    tread_range_m: tuple[float, float] = (0.28, 0.40),
    slope_range_deg: tuple[float, float] = (5.0, 15.0),
    box_height_range_m: tuple[float, float] = (0.03, 0.10),
) -> list[Piece]:
    """A seeded random course: flat lead-in, a mix of flats, stairs, slopes and boxes, flat tail.

    The middle is filled until the course is about ``length_m`` long (the last middle piece may
    overshoot by less than one piece).  Heights and lengths stay in the ranges a walker can
    manage (risers below 0.40 m, treads longer than a foot), so most are feasible.
    """
    pieces: list[Piece] = [Flat(run_m=lead_m)]
    middle_m = max(0.0, length_m - lead_m - tail_m)
    done_m = 0.0
    while done_m < middle_m:
        kind = rng.choice(["flat", "stairs", "slope", "box"], p=[0.25, 0.3, 0.3, 0.15])
        if kind == "flat":
            piece: Piece = Flat(run_m=round(float(rng.uniform(0.4, 1.2)), 3))
        elif kind == "stairs":
            sign = 1.0 if rng.random() < 0.5 else -1.0
            piece = Stairs(count=int(rng.integers(1, 5)),
                           rise_m=round(sign * float(rng.uniform(*rise_range_m)), 3),
                           run_m=round(float(rng.uniform(*tread_range_m)), 3))
        elif kind == "slope":
            sign = 1.0 if rng.random() < 0.5 else -1.0
            piece = Slope(run_m=round(float(rng.uniform(0.8, 2.0)), 3),
                          angle_deg=round(sign * float(rng.uniform(*slope_range_deg)), 2))
        else:
            # A box sits between flats so there is room to stride over it.
            piece = Box(run_m=round(float(rng.uniform(0.1, 0.4)), 3),
                        height_m=round(float(rng.uniform(*box_height_range_m)), 3))
            pieces.append(Flat(run_m=0.6))
            done_m += 0.6
        pieces.append(piece)
        done_m += piece_run_m(piece)
    pieces.append(Flat(run_m=tail_m))
    return pieces


def random_terrain(rng: np.random.Generator, *, length_m: float = 8.0, **options: object) -> np.ndarray:
    """The polyline (n, 2) ``[s, z]`` of ``random_pieces(rng, length_m=..., **options)``.

    Deterministic per generator state; starts at (0, 0); s non-decreasing; starts and ends with
    at least 1.5 m of level ground (by default).
    """
    return pieces_to_polyline(random_pieces(rng, length_m=length_m, **options))  # type: ignore[arg-type]


def piece_run_m(piece: Piece) -> float:
    """Horizontal length a piece covers, m."""
    if isinstance(piece, Stairs):
        return piece.count * piece.run_m
    if isinstance(piece, Riser):
        return 0.0
    return float(piece.run_m)
