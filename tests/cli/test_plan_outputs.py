"""``footfall plan --frames/--fps/--bvh/--gltf/--x3d/--gait``: real processes, real files."""

from __future__ import annotations

import json
import pathlib
import subprocess
import sys

import numpy as np
import pygltflib
import trimesh

from footfall.core.body import Body
from footfall.core.gait import generate_frames
from footfall.core.plan import PlannerConfig
from footfall.core.walk import place_on_path, plan_walk
from footfall.io.frames_json import read_frames_json
from footfall.terrain.spec import load_terrain

ROOT = pathlib.Path(__file__).resolve().parents[2]
ISSUE_KEYS = {"format", "fps", "t_s", "points", "positions_m", "joints", "angles_rad", "support", "step_index", "phase"}


def _footfall(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "footfall.cli.main", *args], capture_output=True, text=True,
                          timeout=120, cwd=ROOT)


def test_plan_writes_frames_and_every_export(tmp_path):
    files = {k: tmp_path / f"walk.{k}" for k in ("json", "bvh", "glb", "x3d")}
    proc = _footfall("plan", "upstairs", "--out", str(tmp_path / "plan.json"), "--frames", str(files["json"]),
                     "--bvh", str(files["bvh"]), "--gltf", str(files["glb"]), "--x3d", str(files["x3d"]))
    assert proc.returncode == 0, proc.stderr
    for path in files.values():
        assert path.stat().st_size > 1000 and f"wrote {path}" in proc.stdout
    doc = json.loads(files["json"].read_text())
    assert ISSUE_KEYS <= set(doc) and doc["fps"] == 60.0 and doc["terrain"] == "upstairs"
    # The file holds what the library (and so the gait node) generates for the same plan, to 1e-9.
    spec, body = load_terrain("upstairs"), Body()
    plan = plan_walk(spec.profile, body, PlannerConfig(), start_s_m=spec.start_s_m, goal_s_m=spec.goal_s_m)
    frames = generate_frames(place_on_path(plan, spec.path, hip_width_m=body.hip_width_m), spec.profile,
                             spec.path, body)
    back, _ = read_frames_json(files["json"])
    assert len(back) == len(frames) and np.abs(back.positions_m - frames.positions_m).max() < 1e-9
    assert "MOTION" in files["bvh"].read_text()
    assert len(pygltflib.GLTF2().load(str(files["glb"])).animations[0].channels) == 11   # root move + 10 joints
    assert len(trimesh.load(files["glb"]).geometry) == 1
    assert b"HAnimHumanoid" in files["x3d"].read_bytes()


def test_fps_changes_the_frame_rate(tmp_path):
    out60, out30 = tmp_path / "f60.json", tmp_path / "f30.json"
    for out, fps in ((out60, "60"), (out30, "30")):
        proc = _footfall("plan", "flat", "--out", str(tmp_path / "plan.json"), "--frames", str(out), "--fps", fps,
                         "--quiet")
        assert proc.returncode == 0 and proc.stdout == "", proc.stderr
    a, b = json.loads(out60.read_text()), json.loads(out30.read_text())
    assert b["fps"] == 30.0 and abs(len(a["t_s"]) - 2 * len(b["t_s"])) <= 2
    assert a["t_s"][-1] == b["t_s"][-1]


def test_bad_animation_options_are_one_line_errors(tmp_path):
    proc = _footfall("plan", "flat", "--out", str(tmp_path / "p.json"), "--frames", str(tmp_path / "f.json"),
                     "--fps", "0")
    assert proc.returncode == 2 and "--fps" in proc.stderr and "Traceback" not in proc.stderr
    bad = tmp_path / "gait.yaml"
    bad.write_text("fps: 60\nflat: {t1: 0.5, t2: 0.2, t3: 0.2}\n")
    proc = _footfall("plan", "flat", "--out", str(tmp_path / "p.json"), "--frames", str(tmp_path / "f.json"),
                     "--gait", str(bad))
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    line = proc.stderr.strip().splitlines()[-1]
    assert "gait.yaml:2" in line and "sum to 1" in line
    proc = _footfall("plan", "flat", "--out", str(tmp_path / "p.json"), "--bvh", str(tmp_path / "w.bvh"),
                     "--gait", str(tmp_path / "missing.yaml"))
    assert proc.returncode == 2 and "missing.yaml: gait file not found" in proc.stderr
