"""frames.json, BVH, glTF and X3D exports parse back with real loaders and keep the motion."""

from __future__ import annotations

import json
import re
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pygltflib
import pytest
import trimesh

from footfall.core.body import JOINT_NAMES, TOE_JOINT_NAMES
from footfall.core.skeleton import HIERARCHY, POINTS
from footfall.errors import ConfigError
from footfall.io.bvh import write_bvh
from footfall.io.frames_json import FORMAT, frames_from_mapping, read_frames_json, write_frames_json
from footfall.io.gltf import write_glb
from footfall.io.x3d import write_x3d

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "core"))
from test_gait_support import BODY, scenario  # noqa: E402
from toe_frames import random_pose  # noqa: E402

ISSUE_KEYS = {"format", "fps", "t_s", "points", "positions_m", "joints", "angles_rad", "support", "step_index", "phase"}


@pytest.fixture(scope="module")
def walk():
    return scenario("upstairs")


def test_frames_json_has_exactly_the_issue_keys_and_round_trips(walk, tmp_path):
    spec, plan, frames = walk
    path = write_frames_json(tmp_path / "frames.json", frames, fps=60.0, body=BODY, terrain=spec.name)
    doc = json.loads(path.read_text())
    assert ISSUE_KEYS <= set(doc) and doc["format"] == FORMAT
    assert doc["points"] == list(POINTS) and doc["joints"] == list(JOINT_NAMES)
    n = len(frames)
    assert len(doc["t_s"]) == n and np.array(doc["positions_m"]).shape == (n, 11, 3)
    assert np.array(doc["angles_rad"]).shape == (n, 7)
    assert set(doc["support"]) <= {"left", "right", "double"} and set(doc["phase"]) == {"T1", "T2", "T3"}
    back, fps = read_frames_json(path)
    assert fps == 60.0
    assert np.abs(back.positions_m - frames.positions_m).max() < 1e-8
    assert np.array_equal(back.support, frames.support) and np.array_equal(back.phase, frames.phase)
    assert np.array_equal(back.step_index, frames.step_index)


@pytest.mark.parametrize("change, message", [
    (lambda d: d.pop("angles_rad"), "missing key 'angles_rad'"),
    (lambda d: d.update(format="footfall.frames/0"), "format"),
    (lambda d: d["positions_m"][3].pop(), r"positions_m: expected numbers in shape \[\d+, 11, 3\]"),
    (lambda d: d.update(angles_rad=d["angles_rad"][:-1]), r"angles_rad: expected shape"),
    (lambda d: d["support"].__setitem__(2, "both"), "support: unknown value 'both'"),
    (lambda d: d["angles_rad"][1].__setitem__(0, "x"), "angles_rad: expected numbers"),
    (lambda d: d["angles_rad"][1].__setitem__(0, None), "angles_rad: non-finite"),
    (lambda d: d.update(fps=-1), "fps"),
])
def test_bad_frames_json_names_the_key(walk, tmp_path, change, message):
    spec, plan, frames = walk
    path = write_frames_json(tmp_path / "frames.json", frames, fps=60.0)
    doc = json.loads(path.read_text())
    change(doc)
    with pytest.raises(ConfigError, match=message):
        frames_from_mapping(doc, where="frames.json")
    bad = tmp_path / "broken.json"
    bad.write_text("{\n  \"format\": ")
    with pytest.raises(ConfigError, match=r"broken.json:2: not valid JSON"):
        read_frames_json(bad)


def test_frames_json_carries_the_toe_joints(tmp_path):
    frames = random_pose(12, seed=3)
    path = write_frames_json(tmp_path / "frames.json", frames, fps=60.0, body=BODY)
    doc = json.loads(path.read_text())
    assert doc["toe_joints"] == list(TOE_JOINT_NAMES) and np.array(doc["toe_angles_rad"]).shape == (12, 2)
    back, _ = read_frames_json(path)
    assert np.abs(back.toe_angles_rad - frames.toe_angles_rad).max() < 1e-8 and np.abs(back.toe_angles_rad).max() > 0.1
    # A file written before the toe joint reads as straight toes.
    for key in ("toe_joints", "toe_angles_rad"):
        doc.pop(key)
    old, _ = frames_from_mapping(doc, where="old.json")
    assert old.toe_angles_rad.shape == (12, 2) and not old.toe_angles_rad.any()


@pytest.mark.parametrize("change, message", [
    (lambda d: d.update(toe_angles_rad=d["toe_angles_rad"][:-1]), r"^f.json: toe_angles_rad: expected shape \[12, 2\]"),
    (lambda d: d["toe_angles_rad"][4].pop(), r"^f.json: toe_angles_rad: expected numbers in shape \[12, 2\]"),
    (lambda d: d["toe_angles_rad"][4].__setitem__(1, None), r"^f.json: toe_angles_rad: non-finite"),
    (lambda d: d.update(toe_angles_rad="straight"), r"^f.json: toe_angles_rad: expected"),
    (lambda d: d.update(toe_joints=["l_toe", "r_toe"]), r"^f.json: toe_joints: expected \['l_metatarsophalangeal'"),
])
def test_bad_toe_keys_in_frames_json_are_named(tmp_path, change, message):
    doc = json.loads(write_frames_json(tmp_path / "f.json", random_pose(12, seed=4), fps=60.0).read_text())
    change(doc)
    with pytest.raises(ConfigError, match=message) as err:
        frames_from_mapping(doc, where="f.json")
    assert "\n" not in str(err.value)


def _parse_bvh(text: str):
    """A small independent BVH reader: joints (name, parent, offset), end sites, motion rows."""
    head, motion = text.split("MOTION")
    joints, stack, last, ends = [], [], None, {}
    for line in head.splitlines():
        words = line.split()
        if not words:
            continue
        if words[0] in ("ROOT", "JOINT"):
            last = [words[1], stack[-1] if stack else None, None]
            joints.append(last)
        elif words[0] == "End":
            last = ["End", stack[-1], None]
        elif words[0] == "{":
            stack.append(last[0] if last[0] != "End" else "End")
        elif words[0] == "}":
            stack.pop()
        elif words[0] == "OFFSET" and last[0] != "End":
            last[2] = np.array([float(w) for w in words[1:]])
        elif words[0] == "OFFSET":
            ends[stack[-2]] = np.array([float(w) for w in words[1:]])
    lines = motion.strip().splitlines()
    n = int(re.match(r"Frames:\s*(\d+)", lines[0]).group(1))
    dt = float(lines[1].split(":")[1])
    rows = np.array([[float(w) for w in line.split()] for line in lines[2:]])
    return joints, n, dt, rows, ends


def _rot(axis: str, deg: np.ndarray) -> np.ndarray:
    a = np.radians(deg)
    c, s, o, i = np.cos(a), np.sin(a), np.zeros_like(a), np.ones_like(a)
    m = {"X": [[i, o, o], [o, c, -s], [o, s, c]], "Y": [[c, o, s], [o, i, o], [-s, o, c]],
         "Z": [[c, -s, o], [s, c, o], [o, o, i]]}[axis]
    return np.moveaxis(np.array(m), (0, 1), (-2, -1))


def test_bvh_round_trip_joint_count_frame_count_and_positions(walk, tmp_path):
    spec, plan, frames = walk
    text = write_bvh(tmp_path / "walk.bvh", frames, body=BODY, fps=60.0).read_text()
    joints, n, dt, rows, ends = _parse_bvh(text)
    assert [j[0] for j in joints] == [name for name, _, _ in HIERARCHY]
    assert n == len(frames) == len(rows) and dt == pytest.approx(1 / 60.0, abs=1e-6)
    assert rows.shape[1] == 6 + 3 * (len(joints) - 1)
    assert set(ends) == {"l_metatarsophalangeal", "r_metatarsophalangeal"}
    world = _bvh_world(joints, rows)
    for name, point in (("l_ankle", 3), ("r_ankle", 8), ("l_knee", 2), ("r_hip", 6)):
        got = world[name][1] @ TO_WORLD.T
        assert np.abs(got - frames.positions_m[:, point]).max() < 1e-4, name


TO_WORLD = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])   # y-up -> z-up


def _bvh_world(joints, rows) -> dict:
    """Forward kinematics of the BVH channels: each joint's world rotation and position (y-up)."""
    world, col = {}, 3
    for name, parent, offset in joints:
        r = _rot("Z", rows[:, col]) @ _rot("X", rows[:, col + 1]) @ _rot("Y", rows[:, col + 2])
        col += 3
        if parent is None:
            world[name] = (r, rows[:, :3])
        else:
            pr, pp = world[parent]
            world[name] = (pr @ r, pp + np.einsum("nij,j->ni", pr, offset))
    return world


def test_bvh_toe_joints_and_end_sites_follow_forward_kinematics_with_bent_toes(tmp_path):
    frames = random_pose(40, seed=11)
    joints, n, dt, rows, ends = _parse_bvh(write_bvh(tmp_path / "toes.bvh", frames, body=BODY, fps=60.0).read_text())
    world = _bvh_world(joints, rows)
    for side, ankle, heel, toe in (("l", 3, 4, 5), ("r", 8, 9, 10)):
        rot, ball = world[f"{side}_metatarsophalangeal"]
        tip = (ball + np.einsum("nij,j->ni", rot, ends[f"{side}_metatarsophalangeal"])) @ TO_WORLD.T
        assert np.abs(tip - frames.positions_m[:, toe]).max() < 1e-4, side
        assert np.abs(world[f"{side}_ankle"][1] @ TO_WORLD.T - frames.positions_m[:, ankle]).max() < 1e-4
        # The ball is on the sole, ball_m ahead of the ankle: toe tip - ball is the toes' length.
        assert np.allclose(np.linalg.norm(tip - ball @ TO_WORLD.T, axis=1), BODY.toe_m - BODY.ball_m, atol=1e-5)


def _gltf_array(gltf, accessor: int) -> np.ndarray:
    acc = gltf.accessors[accessor]
    view = gltf.bufferViews[acc.bufferView]
    width = {"SCALAR": 1, "VEC3": 3, "VEC4": 4}[acc.type]
    data = gltf.binary_blob()[view.byteOffset: view.byteOffset + view.byteLength]
    return np.frombuffer(data, dtype=np.float32).reshape(acc.count, width).astype(np.float64)


def _quat_matrix(q: np.ndarray) -> np.ndarray:
    x, y, z, w = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    return np.stack([np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
                     np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
                     np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1)], -2)


def test_gltf_toe_tips_follow_forward_kinematics_with_bent_toes(tmp_path):
    frames = random_pose(40, seed=12)
    gltf = pygltflib.GLTF2().load(str(write_glb(tmp_path / "toes.glb", frames, body=BODY)))
    anim = gltf.animations[0]
    animated = {(c.target.node, c.target.path): _gltf_array(gltf, anim.samplers[c.sampler].output)
                for c in anim.channels}
    n = len(frames)
    parents = {child: i for i, node in enumerate(gltf.nodes) for child in (node.children or [])}

    def world(i: int):
        node = gltf.nodes[i]
        t = animated.get((i, "translation"), np.tile(node.translation or [0, 0, 0], (n, 1)))
        r = _quat_matrix(animated[(i, "rotation")]) if (i, "rotation") in animated else np.tile(np.eye(3), (n, 1, 1))
        if i not in parents:
            return r, t
        pr, pt = world(parents[i])
        return pr @ r, pt + np.einsum("nij,nj->ni", pr, t)

    names = [node.name for node in gltf.nodes]
    for side, toe in (("l", 5), ("r", 10)):
        tip_node = names.index(f"{side}_toe_tip")
        assert names[parents[tip_node]] == f"{side}_metatarsophalangeal"
        tip = world(tip_node)[1] @ TO_WORLD.T
        assert np.abs(tip - frames.positions_m[:, toe]).max() < 1e-4, side


def test_x3d_toe_sites_follow_forward_kinematics_with_bent_toes(tmp_path):
    frames = random_pose(30, seed=13)
    root = ET.parse(write_x3d(tmp_path / "toes.x3d", frames, body=BODY)).getroot()
    scene = root.find("Scene")
    humanoid = scene.find("HAnimHumanoid")
    turn = {el.get("DEF")[len("walker_"):-len("_turn")]: np.array(el.get("keyValue").split(), float).reshape(-1, 4)
            for el in scene.findall("OrientationInterpolator")}
    move = np.array(scene.find("PositionInterpolator").get("keyValue").split(), float).reshape(-1, 3)

    def axis_angle_matrix(aa: np.ndarray) -> np.ndarray:
        half = 0.5 * aa[:, 3:4]
        return _quat_matrix(np.concatenate([aa[:, :3] * np.sin(half), np.cos(half)], axis=1))

    def walk(el, rot, trans, out):
        # X3D/H-Anim: a joint turns its children about its (rest, absolute) centre.
        c = np.array(el.get("center").split(), float)
        r = axis_angle_matrix(turn[el.get("name")])
        rot2 = rot @ r
        trans2 = trans + np.einsum("nij,j->ni", rot, c) - np.einsum("nij,j->ni", rot2, c)
        for seg in el.findall("HAnimSegment"):
            for site in seg.findall("HAnimSite"):
                p = np.array(site.get("translation").split(), float)
                out[site.get("name")] = trans2 + np.einsum("nij,j->ni", rot2, p)
        for kid in el.findall("HAnimJoint"):
            walk(kid, rot2, trans2, out)

    n = len(frames)
    sites: dict = {}
    top = humanoid.find("HAnimJoint")
    walk(top, np.tile(np.eye(3), (n, 1, 1)), move, sites)
    assert set(sites) == {"l_forefoot_tip", "r_forefoot_tip"}
    assert {s.get("USE") for s in humanoid.findall("HAnimSite")} == {"walker_l_forefoot_tip", "walker_r_forefoot_tip"}
    for side, toe in (("l", 5), ("r", 10)):
        assert np.abs(sites[f"{side}_forefoot_tip"] @ TO_WORLD.T - frames.positions_m[:, toe]).max() < 1e-4, side


def test_gltf_loads_with_its_animation_channels_and_terrain(walk, tmp_path):
    spec, plan, frames = walk
    from footfall.terrain.mesh import extrude_profile

    path = write_glb(tmp_path / "walk.glb", frames, body=BODY, terrain_mesh=extrude_profile(spec.profile, spec.path))
    scene = trimesh.load(path)
    assert isinstance(scene, trimesh.Scene) and len(scene.geometry) == 1
    mesh = next(iter(scene.geometry.values()))
    assert len(mesh.faces) > 10 and mesh.bounds[1][1] > 0.9          # stairs climb in y-up
    gltf = pygltflib.GLTF2().load(str(path))
    anim = gltf.animations[0]
    names = [gltf.nodes[c.target.node].name for c in anim.channels]
    assert names.count("HumanoidRoot") == 2 and len(anim.channels) == len(HIERARCHY) + 1
    assert {c.target.path for c in anim.channels} == {"translation", "rotation"}
    times = gltf.accessors[anim.samplers[0].input]
    assert times.count == len(frames) and times.max[0] == pytest.approx(frames.t_s[-1], abs=1e-4)
    for sampler in anim.samplers:
        assert gltf.accessors[sampler.output].count == len(frames)


def test_x3d_is_h_anim_xml(walk, tmp_path):
    spec, plan, frames = walk
    root = ET.parse(write_x3d(tmp_path / "walk.x3d", frames, body=BODY)).getroot()
    humanoid = root.find("Scene/HAnimHumanoid")
    assert humanoid is not None and humanoid.get("loa") == "1"
    joints = [j.get("name") for j in humanoid.iter("HAnimJoint") if j.get("name")]
    assert joints == [name for name, _, _ in HIERARCHY]
    interps = root.findall("Scene/OrientationInterpolator")
    assert len(interps) == len(HIERARCHY)
    assert len(interps[0].get("key").split()) == len(frames)
    assert len(interps[0].get("keyValue").split()) == 4 * len(frames)
    defs = {el.get("DEF") for el in root.iter() if el.get("DEF")}
    for route in root.findall("Scene/ROUTE"):
        assert route.get("fromNode") in defs and route.get("toNode") in defs
