"""``footfall terrain``: summary, mesh and profile export, exit codes 0 / 2 / 3."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np

from footfall.cli.main import main
from footfall.terrain.mesh import load_mesh
from footfall.terrain.spec import load_terrain


def test_spec_summary_and_exports(tmp_path, capsys):
    mesh_out, prof_out = tmp_path / "m.glb", tmp_path / "p.json"
    assert main(["terrain", "fig10a", "--mesh-out", str(mesh_out), "--profile-out", str(prof_out)]) == 0
    out = capsys.readouterr().out
    assert "fig10a" in out and "4 risers" in out
    doc = json.loads(prof_out.read_text())
    assert doc["format"] == "footfall.profile/1"
    np.testing.assert_array_equal(doc["vertices_sz"], load_terrain("fig10a").profile.vertices_sz)
    assert len(load_mesh(mesh_out).faces) > 0


def test_mesh_file_ray_cast_and_off_terrain(tmp_path, capsys):
    mesh_out = tmp_path / "m.stl"
    assert main(["terrain", "upstairs", "--mesh-out", str(mesh_out)]) == 0
    capsys.readouterr()
    prof_out = tmp_path / "p.json"
    assert main(["terrain", str(mesh_out), "--path", "0.1,0", "5.2,0", "--profile-out", str(prof_out)]) == 0
    risers = np.array(json.loads(prof_out.read_text())["vertices_sz"])
    assert (np.diff(risers[:, 0]) == 0).sum() == 6
    assert main(["terrain", str(mesh_out), "--path", "0.1,0", "0.1,4"]) == 3
    assert "leaves the terrain" in capsys.readouterr().out


def test_bad_input_exits_2_with_one_line(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\nprofile:\n  pieces:\n    - flat: -1\n")
    proc = subprocess.run([sys.executable, "-m", "footfall.cli.main", "terrain", str(bad)],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert proc.stderr.strip() == f"footfall terrain: error: {bad}:4: profile.pieces[0].flat: must be > 0, got -1.0"
