"""BVH export: the lower-body H-Anim skeleton (footfall.core.skeleton.HIERARCHY) and its motion.

BVH is y-up; footfall's world is z-up with x forward, so every vector is mapped by
``BVH = (x, z, -y)`` (a rotation, handedness kept) and every joint rotation R by M R M^T.
Units are metres.  The root (HumanoidRoot, at the hip joints' midpoint) carries position and
rotation channels, every other joint ``Zrotation Xrotation Yrotation`` in degrees (R = Rz Rx Ry);
each toe joint (l/r_metatarsophalangeal, at the ball of the foot under its ankle) ends in an End
Site at the toe tip.  Blender imports it (File > Import > BVH, with "Forward: -Z, Up: Y" defaults)
as an armature of 10 bones.
"""

from __future__ import annotations

import os
import pathlib

import numpy as np

from footfall.core.body import Body
from footfall.core.gait import Frames
from footfall.core.skeleton import HIERARCHY, local_rotations, rest_offsets_m, toe_tip_offset_m

TO_BVH = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])


def zxy_degrees(r: np.ndarray) -> np.ndarray:
    """Euler angles (n, 3) [z, x, y] in degrees with R = Rz(z) Rx(x) Ry(y), from (n, 3, 3)."""
    x = np.arcsin(np.clip(r[:, 2, 1], -1.0, 1.0))
    z = np.arctan2(-r[:, 0, 1], r[:, 1, 1])
    y = np.arctan2(-r[:, 2, 0], r[:, 2, 2])
    return np.degrees(np.stack([z, x, y], axis=1))


def bvh_text(frames: Frames, *, body: Body, fps: float) -> str:
    """The whole BVH file as text."""
    offsets = rest_offsets_m(body)
    children: dict[str | None, list[str]] = {}
    for joint, parent, _ in HIERARCHY:
        children.setdefault(parent, []).append(joint)
    toe = TO_BVH @ toe_tip_offset_m(body)
    lines: list[str] = ["HIERARCHY"]
    order: list[str] = []

    def emit(joint: str, depth: int) -> None:
        pad = "  " * depth
        off = TO_BVH @ offsets[joint]
        head = "ROOT" if depth == 0 else "JOINT"
        lines.append(f"{pad}{head} {joint}")
        lines.append(f"{pad}{{")
        lines.append(f"{pad}  OFFSET {off[0]:.6f} {off[1]:.6f} {off[2]:.6f}")
        if depth == 0:
            lines.append(f"{pad}  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation")
        else:
            lines.append(f"{pad}  CHANNELS 3 Zrotation Xrotation Yrotation")
        order.append(joint)
        kids = children.get(joint, [])
        for kid in kids:
            emit(kid, depth + 1)
        if not kids:
            lines.append(f"{pad}  End Site")
            lines.append(f"{pad}  {{")
            lines.append(f"{pad}    OFFSET {toe[0]:.6f} {toe[1]:.6f} {toe[2]:.6f}")
            lines.append(f"{pad}  }}")
        lines.append(f"{pad}}}")

    emit(children[None][0], 0)
    rots = local_rotations(frames.pelvis_pose, frames.angles_rad, frames.hip_rotation_rad, frames.hip_adduction_rad,
                           toe_angles_rad=frames.toe_angles_rad)
    columns = [(TO_BVH @ frames.pelvis_pose[:, :3].T).T]
    for joint in order:
        columns.append(zxy_degrees(TO_BVH @ rots[joint] @ TO_BVH.T))
    motion = np.concatenate(columns, axis=1)
    lines += ["MOTION", f"Frames: {len(frames)}", f"Frame Time: {1.0 / fps:.6f}"]
    lines += [" ".join(f"{v:.6f}" for v in row) for row in motion]
    return "\n".join(lines) + "\n"


def write_bvh(path: str | pathlib.Path, frames: Frames, *, body: Body, fps: float) -> pathlib.Path:
    p = pathlib.Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    tmp = p.with_name(p.name + ".tmp")
    tmp.write_text(bvh_text(frames, body=body, fps=fps), encoding="ascii")
    os.replace(tmp, p)
    return p
