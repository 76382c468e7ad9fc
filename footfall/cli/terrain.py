"""``footfall terrain TERRAIN``: check a terrain, export its mesh, ray cast a profile along a path.

TERRAIN is a spec file or scenario name, a heightmap (``.npy``/``.png`` with ``--cell-m``) or a
mesh file.  Prints a short summary; ``--mesh-out`` writes the (extruded) mesh in any format
trimesh writes (GLB, OBJ, STL, PLY); ``--profile-out`` writes the ground profile as JSON.
Exit codes: 0 ok, 2 bad input, 3 the path leaves the terrain.
"""

from __future__ import annotations

import argparse
import json
import pathlib

import numpy as np

from footfall.core.path import Path2D
from footfall.errors import ConfigError, InfeasibleError

EXIT_OFF_TERRAIN = 3
PROFILE_FORMAT = "footfall.profile/1"


def _xy(text: str) -> tuple[float, float]:
    try:
        x, y = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected X,Y in metres, got {text!r}") from None
    if not (np.isfinite(x) and np.isfinite(y)):
        raise argparse.ArgumentTypeError(f"expected finite X,Y, got {text!r}")
    return x, y


def _positive(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (np.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"must be > 0, got {text!r}")
    return value


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("terrain", help="spec file or scenario name, heightmap (.npy/.png) or mesh file")
    parser.add_argument("--width-m", type=_positive, default=1.5, help="strip width of an extruded spec (m)")
    parser.add_argument("--cell-m", type=_positive, help="heightmap cell size (m), required for a heightmap")
    parser.add_argument("--height-scale-m", type=_positive, default=1.0,
                        help="heightmap metres per stored unit (default 1.0)")
    parser.add_argument("--path", type=_xy, nargs="+", metavar="X,Y",
                        help="waypoints to ray cast the profile along (default: a spec's own path)")
    parser.add_argument("--sample-m", type=_positive, default=0.01, help="ray spacing along the path (m)")
    parser.add_argument("--mesh-out", type=pathlib.Path, help="write the mesh (.glb, .obj, .stl, .ply)")
    parser.add_argument("--profile-out", type=pathlib.Path, help="write the profile as JSON")


def run(args: argparse.Namespace) -> int:
    from footfall.terrain.mesh import load_terrain_mesh
    from footfall.terrain.raycast import profile_from_mesh

    mesh, spec = load_terrain_mesh(args.terrain, width_m=args.width_m, cell_m=args.cell_m,
                                   height_scale_m=args.height_scale_m)
    if args.path is not None:
        try:
            path = Path2D(np.array(args.path, dtype=np.float64))
        except ValueError as exc:
            raise ConfigError(f"--path: {exc}") from None
        try:
            profile = profile_from_mesh(mesh, path, sample_m=args.sample_m)
        except InfeasibleError as exc:
            print(f"footfall terrain: {exc}")
            return EXIT_OFF_TERRAIN
        origin = "ray cast"
    elif spec is not None:
        path, profile, origin = spec.path, spec.profile, "spec"
    else:
        raise ConfigError(f"{args.terrain}: a heightmap or mesh needs --path X,Y X,Y ... to take a profile along")

    lo, hi = mesh.bounds
    if spec is not None:
        print(f"{spec.name}: {spec.description}" if spec.description else spec.name)
        print(f"  start {spec.start_s_m:.2f} m, goal {spec.goal_s_m:.2f} m")
    print(f"  mesh: {len(mesh.faces)} triangles, x {lo[0]:.2f}..{hi[0]:.2f}, y {lo[1]:.2f}..{hi[1]:.2f}, "
          f"z {lo[2]:.2f}..{hi[2]:.2f} m")
    print(_profile_summary(profile, path, origin))
    if args.mesh_out is not None:
        try:
            mesh.export(args.mesh_out)
        except (ValueError, OSError) as exc:
            raise ConfigError(f"{args.mesh_out}: cannot write mesh: {exc}") from None
        print(f"  wrote {args.mesh_out}")
    if args.profile_out is not None:
        doc = {"format": PROFILE_FORMAT, "terrain": str(args.terrain),
               "path_xy": path.waypoints_xy.tolist(), "vertices_sz": profile.vertices_sz.tolist()}
        try:
            args.profile_out.write_text(json.dumps(doc, indent=1) + "\n")
        except OSError as exc:
            raise ConfigError(f"{args.profile_out}: cannot write profile: {exc}") from None
        print(f"  wrote {args.profile_out}")
    return 0


def _profile_summary(profile, path: Path2D, origin: str) -> str:
    risers = profile.risers()
    heights = risers[:, 2] - risers[:, 1]
    z = profile.vertices_sz[:, 1]
    rise = f", largest {np.abs(heights).max() * 100:.1f} cm" if len(risers) else ""
    return (f"  profile ({origin}): {profile.s_max_m - profile.s_min_m:.2f} m along a {path.length_m:.2f} m path, "
            f"{len(profile.vertices_sz)} vertices, {len(risers)} risers{rise}, z {z.min():.2f}..{z.max():.2f} m")
