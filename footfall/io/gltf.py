"""glTF 2.0 binary (.glb) export: the skeleton as a node hierarchy with its animation, and the
terrain as a mesh, in one file that three.js, Blender and game engines open.

glTF is y-up; footfall's world (z up, x forward) maps by ``(x, y, z) -> (x, z, -y)``, the same
rotation as the BVH export.  Nodes follow footfall.core.skeleton.HIERARCHY (HumanoidRoot ->
sacroiliac -> hips -> knees -> ankles -> toe joints, plus a toe-tip node under each toe joint); each
joint node has
its rest offset as translation and an animated rotation (quaternion), the root also an animated
translation.  pygltflib writes the container; the buffers are packed here.
"""

from __future__ import annotations

import pathlib

import numpy as np
import pygltflib

from footfall.core.body import Body
from footfall.core.gait import Frames
from footfall.core.skeleton import HIERARCHY, local_rotations, rest_offsets_m, toe_tip_offset_m

TO_YUP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])


def quaternions_xyzw(r: np.ndarray) -> np.ndarray:
    """Unit quaternions (n, 4) xyzw of rotation matrices (n, 3, 3) (Shepperd's method)."""
    m = np.asarray(r, dtype=np.float64)
    tr = m[:, 0, 0] + m[:, 1, 1] + m[:, 2, 2]
    cand = np.stack([tr, m[:, 0, 0], m[:, 1, 1], m[:, 2, 2]], axis=1)
    k = np.argmax(cand, axis=1)
    q = np.empty((len(m), 4))
    for case in range(4):
        i = np.nonzero(k == case)[0]
        if not len(i):
            continue
        a = m[i]
        if case == 0:
            s = np.sqrt(1.0 + tr[i]) * 2
            q[i] = np.stack([(a[:, 2, 1] - a[:, 1, 2]) / s, (a[:, 0, 2] - a[:, 2, 0]) / s,
                             (a[:, 1, 0] - a[:, 0, 1]) / s, 0.25 * s], axis=1)
        elif case == 1:
            s = np.sqrt(1.0 + a[:, 0, 0] - a[:, 1, 1] - a[:, 2, 2]) * 2
            q[i] = np.stack([0.25 * s, (a[:, 0, 1] + a[:, 1, 0]) / s, (a[:, 0, 2] + a[:, 2, 0]) / s,
                             (a[:, 2, 1] - a[:, 1, 2]) / s], axis=1)
        elif case == 2:
            s = np.sqrt(1.0 + a[:, 1, 1] - a[:, 0, 0] - a[:, 2, 2]) * 2
            q[i] = np.stack([(a[:, 0, 1] + a[:, 1, 0]) / s, 0.25 * s, (a[:, 1, 2] + a[:, 2, 1]) / s,
                             (a[:, 0, 2] - a[:, 2, 0]) / s], axis=1)
        else:
            s = np.sqrt(1.0 + a[:, 2, 2] - a[:, 0, 0] - a[:, 1, 1]) * 2
            q[i] = np.stack([(a[:, 0, 2] + a[:, 2, 0]) / s, (a[:, 1, 2] + a[:, 2, 1]) / s, 0.25 * s,
                             (a[:, 1, 0] - a[:, 0, 1]) / s], axis=1)
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    # Keep consecutive quaternions on the same hemisphere so interpolation takes the short way.
    flip = np.concatenate([[1.0], np.sign(np.einsum("ij,ij->i", q[1:], q[:-1]) + 1e-300)])
    return q * np.cumprod(flip)[:, None]


class _Packer:
    """One binary buffer with a view and an accessor per array."""

    def __init__(self, gltf: pygltflib.GLTF2) -> None:
        self.gltf, self.blob = gltf, bytearray()

    def add(self, array: np.ndarray, kind: str, *, component=pygltflib.FLOAT, target=None,
            minmax: bool = False) -> int:
        data = np.ascontiguousarray(array, dtype=np.float32 if component == pygltflib.FLOAT else np.uint32)
        while len(self.blob) % 4:
            self.blob.append(0)
        offset = len(self.blob)
        self.blob += data.tobytes()
        self.gltf.bufferViews.append(pygltflib.BufferView(buffer=0, byteOffset=offset, byteLength=data.nbytes,
                                                          target=target))
        count = data.shape[0] if kind != "SCALAR" or data.ndim == 1 else data.size
        acc = pygltflib.Accessor(bufferView=len(self.gltf.bufferViews) - 1, componentType=component,
                                 count=int(count), type=kind)
        if minmax:
            flat = data.reshape(int(count), -1)
            acc.min = flat.min(axis=0).astype(float).tolist()
            acc.max = flat.max(axis=0).astype(float).tolist()
        self.gltf.accessors.append(acc)
        return len(self.gltf.accessors) - 1


def build_gltf(frames: Frames, *, body: Body, terrain_mesh=None) -> pygltflib.GLTF2:
    """The glTF document (binary blob attached) of a walk and, optionally, a trimesh terrain."""
    gltf = pygltflib.GLTF2(asset=pygltflib.Asset(version="2.0", generator="footfall"))
    gltf.scenes = [pygltflib.Scene(nodes=[])]
    gltf.scene = 0
    pack = _Packer(gltf)
    offsets = rest_offsets_m(body)
    rots = local_rotations(frames.pelvis_pose, frames.angles_rad, frames.hip_rotation_rad, frames.hip_adduction_rad,
                           toe_angles_rad=frames.toe_angles_rad)
    index: dict[str, int] = {}
    for joint, parent, _ in HIERARCHY:
        node = pygltflib.Node(name=joint, translation=(TO_YUP @ offsets[joint]).tolist(), children=[])
        gltf.nodes.append(node)
        index[joint] = len(gltf.nodes) - 1
        if parent is None:
            gltf.scenes[0].nodes.append(index[joint])
        else:
            gltf.nodes[index[parent]].children.append(index[joint])
    toe = (TO_YUP @ toe_tip_offset_m(body)).tolist()
    for side in ("l", "r"):
        gltf.nodes.append(pygltflib.Node(name=f"{side}_toe_tip", translation=toe))
        gltf.nodes[index[f"{side}_metatarsophalangeal"]].children.append(len(gltf.nodes) - 1)

    times = pack.add(np.asarray(frames.t_s, dtype=np.float64), "SCALAR", minmax=True)
    samplers, channels = [], []

    def animate(node: int, path: str, values: np.ndarray, kind: str) -> None:
        samplers.append(pygltflib.AnimationSampler(input=times, output=pack.add(values, kind), interpolation="LINEAR"))
        channels.append(pygltflib.AnimationChannel(sampler=len(samplers) - 1,
                                                   target=pygltflib.AnimationChannelTarget(node=node, path=path)))

    root = index["HumanoidRoot"]
    animate(root, "translation", (TO_YUP @ frames.pelvis_pose[:, :3].T).T, "VEC3")
    for joint, _, _ in HIERARCHY:
        animate(index[joint], "rotation", quaternions_xyzw(TO_YUP @ rots[joint] @ TO_YUP.T), "VEC4")
    gltf.animations = [pygltflib.Animation(name="walk", samplers=samplers, channels=channels)]

    if terrain_mesh is not None:
        vertices = (TO_YUP @ np.asarray(terrain_mesh.vertices, dtype=np.float64).T).T
        # No NORMAL attribute: viewers then compute flat normals (glTF 2.0 §3.7.2.1), which
        # suits a terrain of planar pieces and risers.
        faces = np.asarray(terrain_mesh.faces, dtype=np.uint32).reshape(-1)
        pos = pack.add(vertices, "VEC3", target=pygltflib.ARRAY_BUFFER, minmax=True)
        idx = pack.add(faces, "SCALAR", component=pygltflib.UNSIGNED_INT, target=pygltflib.ELEMENT_ARRAY_BUFFER)
        gltf.materials = [pygltflib.Material(name="ground", pbrMetallicRoughness=pygltflib.PbrMetallicRoughness(
            baseColorFactor=[0.55, 0.6, 0.5, 1.0], metallicFactor=0.0, roughnessFactor=0.9), doubleSided=True)]
        gltf.meshes = [pygltflib.Mesh(name="terrain", primitives=[pygltflib.Primitive(
            attributes=pygltflib.Attributes(POSITION=pos), indices=idx, material=0)])]
        gltf.nodes.append(pygltflib.Node(name="terrain", mesh=0))
        gltf.scenes[0].nodes.append(len(gltf.nodes) - 1)
    while len(pack.blob) % 4:
        pack.blob.append(0)
    gltf.buffers = [pygltflib.Buffer(byteLength=len(pack.blob))]
    gltf.set_binary_blob(bytes(pack.blob))
    return gltf


def write_glb(path: str | pathlib.Path, frames: Frames, *, body: Body, terrain_mesh=None) -> pathlib.Path:
    p = pathlib.Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    tmp = p.with_name(p.name + ".tmp")
    build_gltf(frames, body=body, terrain_mesh=terrain_mesh).save_binary(str(tmp))
    tmp.replace(p)
    return p
