"""H-Anim X3D export (continuity with the paper's VRML front end): an ``HAnimHumanoid`` of the
LOA 1 lower body (footfall.core.skeleton.HIERARCHY) animated by one ``TimeSensor`` driving an
``OrientationInterpolator`` per joint and a ``PositionInterpolator`` for HumanoidRoot.

X3D is y-up; the world maps by ``(x, y, z) -> (x, z, -y)`` as in the BVH and glTF exports.
Joint centres are absolute rest positions (H-Anim ``center``); rotations are axis-angle.  Each
toe joint's segment (l/r_forefoot) holds an ``HAnimSite`` at the toe tip (l/r_forefoot_tip, the
H-Anim feature point), placed at rest in the humanoid's coordinates like the centres.
Written with xml.etree (no X3D library is needed for this much).
"""

from __future__ import annotations

import pathlib
import xml.etree.ElementTree as ET

import numpy as np

from footfall.core.body import Body
from footfall.core.gait import Frames
from footfall.core.skeleton import HIERARCHY, local_rotations, rest_offsets_m, toe_tip_offset_m
from footfall.io.gltf import TO_YUP, quaternions_xyzw


def _axis_angle(q_xyzw: np.ndarray) -> np.ndarray:
    """(n, 4) x y z angle from unit quaternions."""
    w = np.clip(q_xyzw[:, 3], -1.0, 1.0)
    angle = 2.0 * np.arccos(w)
    s = np.sqrt(np.maximum(1.0 - w * w, 0.0))
    axis = np.where(s[:, None] > 1e-9, q_xyzw[:, :3] / np.maximum(s, 1e-12)[:, None], np.array([0.0, 1.0, 0.0]))
    return np.column_stack([axis, angle])


def _fmt(values: np.ndarray) -> str:
    return " ".join(f"{v:.5f}" for v in np.asarray(values).ravel())


def x3d_tree(frames: Frames, *, body: Body, name: str = "walker") -> ET.ElementTree:
    root = ET.Element("X3D", profile="Immersive", version="3.3")
    head = ET.SubElement(root, "head")
    ET.SubElement(head, "component", name="H-Anim", level="1")
    ET.SubElement(head, "meta", name="generator", content="footfall")
    scene = ET.SubElement(root, "Scene")
    humanoid = ET.SubElement(scene, "HAnimHumanoid", DEF=f"{name}_humanoid", name=name, version="2.0",
                             loa="1", info='"lower body of H-Anim LOA 1"')
    offsets = rest_offsets_m(body)
    centres: dict[str, np.ndarray] = {}
    elements: dict[str, ET.Element] = {}
    sites: list[str] = []
    for joint, parent, segment in HIERARCHY:
        centre = offsets[joint] + (centres[parent] if parent else np.zeros(3))
        centres[joint] = centre
        holder = elements[parent] if parent else humanoid
        el = ET.SubElement(holder, "HAnimJoint", DEF=f"{name}_{joint}", name=joint,
                           center=_fmt(TO_YUP @ centre), containerField="skeleton" if parent is None else "children")
        seg = ET.SubElement(el, "HAnimSegment", DEF=f"{name}_{segment}", name=segment)
        if joint.endswith("_metatarsophalangeal"):
            ET.SubElement(seg, "HAnimSite", DEF=f"{name}_{segment}_tip", name=f"{segment}_tip",
                          translation=_fmt(TO_YUP @ (centre + toe_tip_offset_m(body))))
            sites.append(f"{name}_{segment}_tip")
        elements[joint] = el
    for joint, _, _ in HIERARCHY:
        ET.SubElement(humanoid, "HAnimJoint", USE=f"{name}_{joint}", containerField="joints")
    for site in sites:
        ET.SubElement(humanoid, "HAnimSite", USE=site, containerField="sites")
    duration = float(frames.t_s[-1] - frames.t_s[0]) if len(frames) > 1 else 1.0
    keys = (np.asarray(frames.t_s) - frames.t_s[0]) / max(duration, 1e-9)
    ET.SubElement(scene, "TimeSensor", DEF=f"{name}_clock", cycleInterval=f"{max(duration, 1e-3):.5f}", loop="true")
    rots = local_rotations(frames.pelvis_pose, frames.angles_rad, frames.hip_rotation_rad, frames.hip_adduction_rad,
                           toe_angles_rad=frames.toe_angles_rad)
    root_pos = (TO_YUP @ frames.pelvis_pose[:, :3].T).T
    ET.SubElement(scene, "PositionInterpolator", DEF=f"{name}_HumanoidRoot_move", key=_fmt(keys),
                  keyValue=_fmt(root_pos - TO_YUP @ centres["HumanoidRoot"]))
    routes = [(f"{name}_clock", "fraction_changed", f"{name}_HumanoidRoot_move", "set_fraction"),
              (f"{name}_HumanoidRoot_move", "value_changed", f"{name}_HumanoidRoot", "set_translation")]
    for joint, _, _ in HIERARCHY:
        aa = _axis_angle(quaternions_xyzw(TO_YUP @ rots[joint] @ TO_YUP.T))
        ET.SubElement(scene, "OrientationInterpolator", DEF=f"{name}_{joint}_turn", key=_fmt(keys), keyValue=_fmt(aa))
        routes += [(f"{name}_clock", "fraction_changed", f"{name}_{joint}_turn", "set_fraction"),
                   (f"{name}_{joint}_turn", "value_changed", f"{name}_{joint}", "set_rotation")]
    for src, field, dst, dfield in routes:
        ET.SubElement(scene, "ROUTE", fromNode=src, fromField=field, toNode=dst, toField=dfield)
    ET.indent(root)
    return ET.ElementTree(root)


def write_x3d(path: str | pathlib.Path, frames: Frames, *, body: Body) -> pathlib.Path:
    p = pathlib.Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    tmp = p.with_name(p.name + ".tmp")
    x3d_tree(frames, body=body).write(tmp, encoding="UTF-8", xml_declaration=True)
    tmp.replace(p)
    return p
