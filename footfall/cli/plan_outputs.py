"""The animation outputs of ``footfall plan``: ``--frames frames.json [--fps 60] [--bvh walk.bvh]
[--gltf walk.glb] [--x3d walk.x3d] [--gait config/gait/default.yaml]``.

The frames are generated once (footfall.core.gait.generate_frames, the same code the gait node
streams with) and shared by every writer.  BVH/glTF/X3D may be asked for without --frames.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import pathlib


def _fps(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected frames per second, got {text!r}") from None
    if not (math.isfinite(value) and 1.0 <= value <= 1000.0):
        raise argparse.ArgumentTypeError(f"must be between 1 and 1000, got {text}")
    return value


def add_options(parser: argparse.ArgumentParser) -> None:
    group = parser.add_argument_group("animation outputs (the planned walk as frames and exports)")
    group.add_argument("--frames", type=pathlib.Path, default=None, help="frames.json to write (footfall.frames/1)")
    group.add_argument("--fps", type=_fps, default=None, help="frame rate (default: the gait file's, 60)")
    group.add_argument("--bvh", type=pathlib.Path, default=None, help="BVH animation to write (Blender)")
    group.add_argument("--gltf", type=pathlib.Path, default=None, help="glTF 2.0 binary (.glb) with the terrain")
    group.add_argument("--x3d", type=pathlib.Path, default=None, help="H-Anim X3D to write")
    group.add_argument("--gait", default=None, help="gait settings file (default config/gait/default.yaml)")


def write_animation(args: argparse.Namespace, run) -> list[pathlib.Path]:
    """Every animation file asked for; [] when none was."""
    wanted = [getattr(args, name, None) for name in ("frames", "bvh", "gltf", "x3d")]
    if not any(wanted):
        return []
    from footfall.core.gait import generate_frames
    from footfall.io.gait_config import load_gait

    params = load_gait(getattr(args, "gait", None))
    if args.fps is not None:
        params = dataclasses.replace(params, fps=args.fps)
    spec, body = run.spec, run.body
    frames = generate_frames(run.plan, spec.profile, spec.path, body, params=params)
    written: list[pathlib.Path] = []
    if args.frames:
        from footfall.io.frames_json import write_frames_json
        written.append(write_frames_json(args.frames, frames, fps=params.fps, body=body, terrain=spec.name))
    if args.bvh:
        from footfall.io.bvh import write_bvh
        written.append(write_bvh(args.bvh, frames, body=body, fps=params.fps))
    if args.gltf:
        from footfall.io.gltf import write_glb
        from footfall.terrain.mesh import extrude_profile
        written.append(write_glb(args.gltf, frames, body=body, terrain_mesh=extrude_profile(spec.profile, spec.path)))
    if args.x3d:
        from footfall.io.x3d import write_x3d
        written.append(write_x3d(args.x3d, frames, body=body))
    return written
