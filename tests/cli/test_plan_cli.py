"""``footfall plan``: exit codes, the plan.json format of issue 2, one-line errors for bad input."""

from __future__ import annotations

import json
import pathlib
import subprocess
import sys

import pytest

from footfall.cli.main import main

ROOT = pathlib.Path(__file__).resolve().parents[2]
TERRAINS = ROOT / "config" / "terrains"
TOP_KEYS = {"format", "terrain", "status", "reason", "reached_s_m", "goal_s_m", "planner", "body", "initial",
            "steps", "efficiency_m_kg_per_j", "planning_ms"}
PLANNER_KEYS = {"kind", "horizon", "levels", "min_step_m", "max_step_m"}
BODY_KEYS = {"thigh_m", "shank_m", "ankle_height_m", "heel_m", "toe_m", "hip_width_m"}
STEP_KEYS = {"index", "foot", "s_m", "x_m", "y_m", "z_m", "yaw_rad", "length_m", "rise_m", "energy_j_per_kg",
             "swing_control_points_sz"}


def _footfall(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "footfall.cli.main", *args], capture_output=True, text=True,
                          timeout=120, cwd=ROOT)


def test_plan_writes_issue_2_json_and_exits_0(tmp_path):
    out = tmp_path / "sub" / "plan.json"
    proc = _footfall("plan", str(TERRAINS / "flat.yaml"), "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    assert "flat: complete" in proc.stdout and "ms per step" in proc.stdout
    doc = json.loads(out.read_text())
    assert TOP_KEYS <= set(doc)
    assert doc["format"] == "footfall.plan/1" and doc["terrain"] == "flat" and doc["status"] == "complete"
    assert PLANNER_KEYS <= set(doc["planner"]) and doc["planner"]["kind"] == "bfp"
    assert doc["planner"]["horizon"] == 4 and doc["planner"]["levels"] == 13
    assert BODY_KEYS <= set(doc["body"])
    assert set(doc["initial"]) >= {"left_s_m", "right_s_m"}
    assert doc["steps"] and len(doc["planning_ms"]) == len(doc["steps"])
    pos = {"left": doc["initial"]["left_s_m"], "right": doc["initial"]["right_s_m"]}
    total_s = total_e = 0.0
    for i, st in enumerate(doc["steps"]):
        assert STEP_KEYS <= set(st) and st["index"] == i and st["foot"] in ("left", "right")
        other = "right" if st["foot"] == "left" else "left"
        assert st["length_m"] == pytest.approx(st["s_m"] - pos[other])
        cps = st["swing_control_points_sz"]
        assert len(cps) == 4 and all(len(p) == 2 for p in cps)
        assert cps[0][0] == pytest.approx(pos[st["foot"]]) and cps[3][0] == pytest.approx(st["s_m"])
        # a straight path along +x: x = s, the left foot at +y
        assert st["x_m"] == pytest.approx(st["s_m"]) and (st["y_m"] > 0) == (st["foot"] == "left")
        pos[st["foot"]] = st["s_m"]
        total_s += st["length_m"]
        total_e += st["energy_j_per_kg"]
    assert doc["efficiency_m_kg_per_j"] == pytest.approx(total_s / total_e)
    assert doc["reached_s_m"] >= doc["goal_s_m"]


def test_infeasible_exits_3_and_still_writes_the_plan(tmp_path):
    out = tmp_path / "wall.json"
    proc = _footfall("plan", str(TERRAINS / "wall_60cm.yaml"), "--out", str(out), "--quiet")
    assert proc.returncode == 3, proc.stderr
    assert proc.stdout == ""
    doc = json.loads(out.read_text())
    assert doc["status"] == "infeasible" and "rise too high" in doc["reason"]
    assert doc["reached_s_m"] < doc["goal_s_m"]


@pytest.mark.parametrize("argv,needle", [
    (["plan", "no_such_terrain.yaml", "--out", "{tmp}/x.json"], "no_such_terrain.yaml"),
    (["plan", "flat", "--out", "{tmp}/x.json", "--horizon", "all"], "--horizon all"),
    (["plan", "flat", "--out", "{tmp}/x.json", "--body", "{tmp}/missing_body.yaml"], "missing_body.yaml"),
    (["plan", "{tmp}/bad.yaml", "--out", "{tmp}/x.json"], "bad.yaml:3"),
    (["plan", "flat", "--out", "{tmp}/blocker/x.json"], "cannot write"),
])
def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys, argv, needle):
    (tmp_path / "bad.yaml").write_text("name: bad\nprofile:\n  pieces: [{flat: 1.0}, {stairs: {count: two}}]\n")
    (tmp_path / "blocker").write_text("a file where a folder should be")
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    code = main(argv)
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1 and needle in err[0] and "Traceback" not in err[0]
    assert not (tmp_path / "x.json").exists()


@pytest.mark.parametrize("argv", [["--horizon", "0"], ["--levels", "x"], ["--planner", "astar"]])
def test_bad_options_exit_2_with_usage(tmp_path, argv):
    proc = _footfall("plan", "flat", "--out", str(tmp_path / "x.json"), *argv)
    assert proc.returncode == 2
    assert "error:" in proc.stderr and "Traceback" not in proc.stderr


def test_exact_whole_walk_and_levels(tmp_path, capsys):
    out = tmp_path / "fig11.json"
    code = main(["plan", "fig11_obstacle", "--out", str(out), "--planner", "exact", "--horizon", "all",
                 "--levels", "7", "--quiet"])
    assert code == 0
    doc = json.loads(out.read_text())
    assert doc["planner"]["kind"] == "exact" and doc["planner"]["horizon"] == "all"
    assert doc["planner"]["levels"] == 7 and len(doc["planning_ms"]) == 1
    assert capsys.readouterr().out == ""


def test_plan_json_reads_back_as_the_same_plan(tmp_path):
    from footfall.io.plan_json import read_plan_json

    out = tmp_path / "plan.json"
    assert main(["plan", "curved_180", "--out", str(out), "--quiet", "--levels", "7"]) == 0
    doc = json.loads(out.read_text())
    plan = read_plan_json(out)
    assert plan.status == doc["status"] and len(plan.steps) == len(doc["steps"])
    assert plan.efficiency_m_kg_per_j == pytest.approx(doc["efficiency_m_kg_per_j"])
    for st, raw in zip(plan.steps, doc["steps"]):
        assert (st.foot, st.s_m, st.x_m, st.y_m, st.yaw_rad) == (raw["foot"], raw["s_m"], raw["x_m"], raw["y_m"],
                                                                 raw["yaw_rad"])
        assert st.swing_control_points_sz.tolist() == raw["swing_control_points_sz"]


@pytest.mark.parametrize("mutate,needle", [
    (lambda d: d.pop("steps"), "missing key 'steps'"),
    (lambda d: d["steps"][1].update(s_m="far"), "steps[1].s_m: expected a finite number"),
    (lambda d: d["steps"][0].update(foot="middle"), "steps[0].foot"),
    (lambda d: d.update(format="other/9"), "format must be"),
])
def test_reading_a_bad_plan_json_names_the_field(tmp_path, mutate, needle):
    from footfall.errors import ConfigError
    from footfall.io.plan_json import read_plan_json

    out = tmp_path / "plan.json"
    assert main(["plan", "flat", "--out", str(out), "--quiet", "--levels", "7"]) == 0
    doc = json.loads(out.read_text())
    mutate(doc)
    out.write_text(json.dumps(doc))
    with pytest.raises(ConfigError, match=".*") as info:
        read_plan_json(out)
    assert needle in str(info.value) and str(out) in str(info.value)
    (tmp_path / "broken.json").write_text('{"format":\n')
    with pytest.raises(ConfigError, match="broken.json:2: not valid JSON"):
        read_plan_json(tmp_path / "broken.json")


def test_summary_names_a_first_call_that_loaded_the_kernels():
    import dataclasses

    from footfall.cli.plan import PlanRun, summary
    from footfall.core.body import Body
    from footfall.core.plan import PlannerConfig
    from footfall.core.profile import GroundProfile
    from footfall.core.walk import plan_walk
    from footfall.terrain.spec import load_terrain

    body = Body()
    plan = plan_walk(GroundProfile([[0.0, 0.0], [4.0, 0.0]]), body, PlannerConfig(), start_s_m=0.3, goal_s_m=2.5)
    n = len(plan.planning_ms)
    assert n >= 3
    spec = load_terrain(TERRAINS / "flat.yaml")
    slow_first = dataclasses.replace(plan, planning_ms=(40.0,) + (1.0,) * (n - 1))
    text = summary(PlanRun(spec=spec, body=body, plan=slow_first), [])
    per_step = (n - 1) / (len(plan.steps) - 1)
    assert f"(the first call, 40.0 ms, includes loading the compiled kernels; without it {per_step:.2f} ms" in text
    even = dataclasses.replace(plan, planning_ms=(1.0,) * n)
    assert "first call" not in summary(PlanRun(spec=spec, body=body, plan=even), [])
