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

from footfall.core.body import JOINT_NAMES
from footfall.core.skeleton import HIERARCHY, POINTS
from footfall.errors import ConfigError
from footfall.io.bvh import write_bvh
from footfall.io.frames_json import FORMAT, frames_from_mapping, read_frames_json, write_frames_json
from footfall.io.gltf import write_glb
from footfall.io.x3d import write_x3d

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "core"))
from test_gait_support import BODY, scenario  # noqa: E402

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


def _parse_bvh(text: str):
    """A small independent BVH reader: joints (name, parent, offset), end sites, motion rows."""
    head, motion = text.split("MOTION")
    joints, stack, last = [], [], None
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
    lines = motion.strip().splitlines()
    n = int(re.match(r"Frames:\s*(\d+)", lines[0]).group(1))
    dt = float(lines[1].split(":")[1])
    rows = np.array([[float(w) for w in line.split()] for line in lines[2:]])
    return joints, n, dt, rows


def _rot(axis: str, deg: np.ndarray) -> np.ndarray:
    a = np.radians(deg)
    c, s, o, i = np.cos(a), np.sin(a), np.zeros_like(a), np.ones_like(a)
    m = {"X": [[i, o, o], [o, c, -s], [o, s, c]], "Y": [[c, o, s], [o, i, o], [-s, o, c]],
         "Z": [[c, -s, o], [s, c, o], [o, o, i]]}[axis]
    return np.moveaxis(np.array(m), (0, 1), (-2, -1))


def test_bvh_round_trip_joint_count_frame_count_and_positions(walk, tmp_path):
    spec, plan, frames = walk
    text = write_bvh(tmp_path / "walk.bvh", frames, body=BODY, fps=60.0).read_text()
    joints, n, dt, rows = _parse_bvh(text)
    assert [j[0] for j in joints] == [name for name, _, _ in HIERARCHY]
    assert n == len(frames) == len(rows) and dt == pytest.approx(1 / 60.0, abs=1e-6)
    assert rows.shape[1] == 6 + 3 * (len(joints) - 1)
    # Forward kinematics of the BVH channels gives back the published ankle positions.
    world, col = {}, 3
    to_world = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])   # BVH y-up -> z-up
    for name, parent, offset in joints:
        r = _rot("Z", rows[:, col]) @ _rot("X", rows[:, col + 1]) @ _rot("Y", rows[:, col + 2])
        col += 3
        if parent is None:
            world[name] = (r, rows[:, :3])
        else:
            pr, pp = world[parent]
            world[name] = (pr @ r, pp + np.einsum("nij,j->ni", pr, offset))
    for name, point in (("l_ankle", 3), ("r_ankle", 8), ("l_knee", 2), ("r_hip", 6)):
        got = world[name][1] @ to_world.T
        assert np.abs(got - frames.positions_m[:, point]).max() < 1e-4, name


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
