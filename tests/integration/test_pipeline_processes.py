"""The pipeline as real processes through the real launcher (issue 5's acceptance tests).

Each test starts ``footfall launch`` on fresh loopback ports, talks to it over the bus with
footfall.client / footfall.bus, and stops it with SIGTERM (exit code 0 asserted).  The gait runs
at rate 0 (as fast as possible) except where pacing is what is tested.
"""

import os
import signal

import numpy as np
import pytest

from footfall.bus.client import Bus
from footfall.client import Client, WalkError
from footfall.launch.testing import LaunchRun
from footfall.msg import (POINT_NAMES, FootstepPlanMsg, GroundProfileMsg, HeartbeatMsg, HumanoidModelMsg, SkeletonMsg,
                          TerrainMeshMsg)
from footfall.terrain.spec import load_terrain, scenario_names

pytestmark = pytest.mark.integration

FEASIBLE = [n for n in scenario_names() if n not in ("wall_60cm", "gap_wide")]


def step_runs(indices):
    return [k for i, k in enumerate(indices) if i == 0 or k != indices[i - 1]]


def footfall_plan(scenario: str, tmp_path) -> tuple[dict, dict]:
    """``footfall plan SCENARIO --out plan.json --frames frames.json``: the offline answer."""
    import json
    import subprocess
    import sys
    plan_file, frames_file = tmp_path / "plan.json", tmp_path / "frames.json"
    done = subprocess.run([sys.executable, "-m", "footfall.cli.main", "plan", scenario, "--out", str(plan_file),
                           "--frames", str(frames_file), "--quiet"], capture_output=True, text=True, timeout=120)
    assert done.returncode in (0, 3), done.stderr
    return json.loads(plan_file.read_text()), json.loads(frames_file.read_text())


@pytest.mark.parametrize("scenario", FEASIBLE)
def test_headless_frames_equal_footfall_plan_frames(pipeline, scenario, tmp_path):
    spec = load_terrain(scenario)
    want_plan, want = footfall_plan(scenario, tmp_path)
    with pipeline("launch/headless.yaml", f"terrain:={scenario}", "agents:=0", "rate:=0") as (run, pub, sub):
        with Client(broker_pub=pub, broker_sub=sub) as client:
            walk = client.walk("w", spec.path.waypoints_xy, start_s_m=spec.start_s_m, goal_s_m=spec.goal_s_m)
            got_plan = walk.plan(timeout_s=60)
            frames = list(walk.frames(timeout_s=30))
            violations = walk.violations
        run.terminate()
        assert run.wait() == 0
    assert got_plan.status == want_plan["status"] == "complete"
    assert [(s.foot, s.s_m, s.z_m) for s in got_plan.steps] == \
        [(s["foot"], s["s_m"], s["z_m"]) for s in want_plan["steps"]]
    assert len(frames) == len(want["t_s"])
    assert [f.step_index for f in frames] == want["step_index"]
    assert np.abs(np.array([f.joint_angles_rad for f in frames]) - np.array(want["angles_rad"])).max() <= 1e-9
    order = [want["points"].index(name) for name in POINT_NAMES]
    assert np.abs(np.array([f.points_m for f in frames]) - np.array(want["positions_m"])[:, order]).max() <= 1e-9
    # the gait node's motion checker ran on every block it sent: nothing to report
    assert violations == [], f"{scenario}: {violations[0]}"


@pytest.mark.parametrize("scenario", ["wall_60cm", "gap_wide"])
def test_infeasible_scenarios_end_with_a_clear_status(pipeline, scenario):
    spec = load_terrain(scenario)
    with pipeline("launch/headless.yaml", f"terrain:={scenario}", "agents:=0", "rate:=0") as (run, pub, sub):
        with Client(broker_pub=pub, broker_sub=sub) as client:
            walk = client.walk("w", spec.path.waypoints_xy, start_s_m=spec.start_s_m, goal_s_m=spec.goal_s_m)
            plan = walk.plan(timeout_s=60)
            frames = list(walk.frames(timeout_s=30))
    assert plan.status == "infeasible" and plan.reason and plan.reached_s_m < spec.goal_s_m
    assert frames and frames[-1].step_index == len(plan.steps) - 1


def test_a_late_joiner_gets_terrain_profile_plan_model_and_skeleton(pipeline):
    with pipeline("launch/headless.yaml", "terrain:=flat", "rate:=0") as (run, pub, sub):
        run.wait_for(r"walk streamed", timeout_s=60)
        with Bus(pub_addr=pub, sub_addr=sub) as bus:
            want = {"terrain/mesh": TerrainMeshMsg, "terrain/profile": GroundProfileMsg,
                    "planner/footsteps": FootstepPlanMsg, "gait/skeleton": SkeletonMsg,
                    "humanoid/model": HumanoidModelMsg}
            for topic, cls in want.items():
                bus.subscribe(topic, cls)
            bus.wait_ready(10)
            got = {}
            while len(got) < len(want):
                m = bus.recv(timeout_s=10)
                assert m is not None, f"late joiner got only {sorted(got)}"
                got[m.topic] = m
        run.terminate()
        assert run.wait() == 0
    assert got["planner/footsteps"].msg.status == "complete" and got["planner/footsteps"].raw.replay
    assert got["terrain/profile"].msg.header.agent == "a0"
    assert len(got["gait/skeleton"].msg.joint_names) == 9          # 7 joints and 2 toe joints


def test_replanning_mid_walk_keeps_the_stream_continuous(pipeline):
    # rate 1.5: a step takes 1/3 s, the margin the replan has to arrive (the planner keeps the
    # step in motion and the next one) on a loaded machine
    with pipeline("launch/headless.yaml", "terrain:=flat", "agents:=0", "rate:=1.5") as (run, pub, sub):
        with Client(broker_pub=pub, broker_sub=sub) as client:
            walk = client.walk("r", [[0.0, 0.0], [7.5, 0.0]])
            first_plan = walk.plan(timeout_s=60)
            frames = []
            it = walk.frames(timeout_s=30)
            for f in it:
                frames.append(f)
                if f.step_index >= 2:
                    break
            new = walk.reroute([[5.5, 0.3]])         # the walked part, then a bend to a nearer goal
            new_plan = new.plan(timeout_s=60)
            frames += list(it)
    assert new_plan.revision == 1 and new_plan.status == "complete"
    assert new_plan.steps[-1].s_m < first_plan.steps[-1].s_m
    assert new_plan.steps[-1].y_m != first_plan.steps[-1].y_m                 # it did turn
    assert [s.s_m for s in new_plan.steps[:3]] == [s.s_m for s in first_plan.steps[:3]]
    assert walk.violations == [], walk.violations
    t = np.array([f.t_s for f in frames])
    assert np.allclose(np.diff(t), 1 / 60)
    runs = step_runs([f.step_index for f in frames])
    assert runs == list(range(-1, len(new_plan.steps))) or runs == list(range(len(new_plan.steps)))
    pos = np.array([f.points_m for f in frames])
    # no jump: no point moves more than 15 cm in a 1/60 s frame (9 m/s; a swinging toe peaks near 5)
    jump = np.linalg.norm(np.diff(pos, axis=0), axis=-1).max(axis=1)
    i = int(np.argmax(jump))
    assert jump[i] < 0.15, (f"{jump[i]:.3f} m between frames {i} and {i + 1} (steps {frames[i].step_index} -> "
                            f"{frames[i + 1].step_index}, t {frames[i].t_s:.3f} s); replanned from step "
                            f"{new_plan.first_index}, kept {len(first_plan.steps)} -> {len(new_plan.steps)} steps")


def test_kill_9_of_the_planner_mid_walk_with_respawn_the_walk_completes(pipeline):
    with pipeline("launch/headless.yaml", "terrain:=flat", "agents:=0", "rate:=3") as (run, pub, sub):
        with Bus(pub_addr=pub, sub_addr=sub) as hb, Client(broker_pub=pub, broker_sub=sub) as client:
            hb.subscribe("heartbeat", HeartbeatMsg)
            hb.wait_ready(10)
            walk = client.walk("k", [[0.0, 0.0], [8.0, 0.0]])
            plan = walk.plan(timeout_s=60)
            pid = None
            while pid is None:
                m = hb.recv(timeout_s=5)
                assert m is not None, "no heartbeat from the planner"
                if m.msg.node == "footstep_planner":
                    pid = m.msg.pid
            frames = []
            for f in walk.frames(timeout_s=30):
                frames.append(f)
                if len(frames) == 30:
                    os.kill(pid, signal.SIGKILL)
            run.wait_for(r"footstep_planner exited \(signal 9\); respawning")
            run.wait_for(r"respawning footstep_planner")
        run.terminate()
        assert run.wait() == 0
    runs = step_runs([f.step_index for f in frames])
    assert sorted(set(runs)) == runs and runs[-1] == len(plan.steps) - 1
    assert set(range(len(plan.steps))) <= set(runs)


def test_a_path_off_the_terrain_is_an_error_of_that_walk_only(pipeline):
    with pipeline("launch/headless.yaml", "terrain:=flat", "agents:=0", "rate:=0") as (run, pub, sub):
        with Client(broker_pub=pub, broker_sub=sub) as client:
            bad = client.walk("lost", [[0.0, 0.0], [0.0, 50.0]])
            with pytest.raises(WalkError, match="leaves the terrain"):
                bad.plan(timeout_s=30)
            good = client.walk("fine", [[0.0, 0.0], [4.0, 0.0]])
            assert good.plan(timeout_s=60).status == "complete"


def test_crowd_of_20_agents_two_planner_shards_every_walk_complete_and_valid():
    from footfall.launch.testing import free_broker
    pub, sub = free_broker()
    with LaunchRun("launch/crowd.yaml", "terrain:=flat", "rate:=0", "--exit-when-done", "--summary",
                   "--timeout-s", "150", "--broker-pub", pub, "--broker-sub", sub) as run:
        assert run.wait(180) == 0
        out = run.output()
    assert "total: 20 agents" in out and "invariant violations: 0" in out
    lines = [line for line in out.splitlines() if line.startswith("  agent a")]
    assert len(lines) == 20 and all(": complete," in line and "walk streamed" in line for line in lines)
    # both shards planned some of the agents
    assert "[planner_0]" in out and "[planner_1]" in out
    assert out.count("complete, ") >= 20


@pytest.mark.parametrize("text, message", [
    ("nodes:\n  - name: t\n    node: terrain\n    parms: {}\n", r"t.yaml:4: nodes\[0\].parms: unknown key \(did you mean 'params'\?\)"),
    ("nodes:\n  - name: t\n    node: terain\n", r"t.yaml:2: t.node: unknown node 'terain'"),
    ("nodes:\n  - name: g\n    node: gait_generator\n  - name: fake\n    exec: [x]\n"
     "    publishes: {planner/footsteps: JointFrame, terrain/profile: GroundProfile}\n",
     r"t.yaml:2: g subscribes to planner/footsteps as FootstepPlan, but fake \(.*t.yaml:6\) publishes JointFrame"),
    ("nodes:\n  - name: g\n    node: gait_generator\n    params: {rate: fast}\n", r"t.yaml:4: g.params.rate: expected a number"),
])
def test_a_bad_launch_file_fails_before_any_process_starts(tmp_path, text, message):
    import re
    f = tmp_path / "t.yaml"
    f.write_text(text)
    with LaunchRun(f) as run:
        assert run.wait(30) == 2
        out = run.output()
    assert re.search(message, out), out
    assert "[broker]" not in out and "[launch]" not in out and "Traceback" not in out


def test_examples_join_the_pipeline_raw_agent_as_a_required_exec_node(tmp_path):
    import sys
    from footfall.launch.testing import free_broker
    f = tmp_path / "agents.yaml"
    f.write_text(f"""\
include:
  - file: launch/headless.yaml
    args: {{terrain: flat, agents: 0, rate: 0}}
nodes:
  - name: raw_agent
    exec: ["{sys.executable}", examples/raw_agent.py, --agent, raw0, --to, "4", "0"]
    publishes: {{nav/path: PathRequest}}
    subscribes: {{gait/frames: JointFrame, diagnostics: Diagnostic}}
    ready: fd
    required: true
""")
    pub, sub = free_broker()
    with LaunchRun(f, "--broker-pub", pub, "--broker-sub", sub) as run:
        assert run.wait(120) == 0
        out = run.output()
    assert "stopping: required raw_agent exited (code 0)" in out
    assert "[raw_agent] raw_agent raw0: plan complete" in out


def test_walk_agents_example_uses_only_the_client(pipeline):
    import subprocess
    import sys
    with pipeline("launch/headless.yaml", "terrain:=flat", "agents:=0", "rate:=0") as (run, pub, sub):
        done = subprocess.run([sys.executable, "examples/walk_agents.py", "--agents", "2", "--length-m", "4",
                               "--broker-pub", pub, "--broker-sub", sub], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.count(": complete,") == 2 and done.stdout.count(" frames, ") == 2


def test_a_scripted_experiment_is_one_launch_file_with_a_replay(tmp_path):
    """A recorded nav/path replayed into a fresh pipeline drives a whole walk (issue 7's
    `replay:` entry): the launch ends by itself with --exit-when-done."""
    from footfall.bus.codec import encode
    from footfall.launch.testing import free_broker
    from footfall.msg import ClockMsg, Header, PathRequestMsg
    from footfall.recording.writer import BagWriter

    bag = tmp_path / "script.mcap"
    t0 = 1_000_000_000
    with BagWriter(bag) as w:
        # a clock first, the request 1.5 s later: the pipeline is up by then (nav/path is a stream)
        w.write("clock", encode(ClockMsg(stamp_ns=t0), header=Header(stamp_ns=t0)), log_time_ns=t0,
                publish_time_ns=t0, type_name="Clock")
        req = PathRequestMsg(waypoints_xy=np.array([[0.0, 0.0], [4.0, 0.0]]), request_id=77)
        t1 = t0 + 1_500_000_000
        w.write("nav/path", encode(req, header=Header(agent="scripted", stamp_ns=t1)), log_time_ns=t1,
                publish_time_ns=t1, type_name="PathRequest")
    f = tmp_path / "experiment.yaml"
    f.write_text(f"""\
include:
  - file: launch/headless.yaml
    args: {{terrain: flat, agents: 0, rate: 0}}
nodes:
  - name: script
    replay: {{file: {bag}, rate: 1.0}}
""")
    pub, sub = free_broker()
    with LaunchRun(f, "--exit-when-done", "--summary", "--timeout-s", "60", "--broker-pub", pub,
                   "--broker-sub", sub) as run:
        assert run.wait(90) == 0
        out = run.output()
    assert "agent scripted: complete" in out and "walk streamed" in out


def test_two_namespaced_pipelines_share_one_broker(tmp_path, pipeline):
    f = tmp_path / "two.yaml"
    f.write_text("""\
external: [left/nav/path, right/nav/path]
include:
  - {file: launch/headless.yaml, namespace: left, args: {terrain: flat, rate: 0}}
  - {file: launch/headless.yaml, namespace: right, args: {terrain: flat, rate: 0, agents: 0}}
""")
    with pipeline(str(f), "--summary") as (run, pub, sub):
        with Client(broker_pub=pub, broker_sub=sub, namespace="right") as client:
            walk = client.walk("a0", [[0.0, 0.0], [4.0, 0.0]])
            plan = walk.plan(timeout_s=60)
            frames = list(walk.frames(timeout_s=30))
        run.wait_for(r"\[left/gait_generator\] .*agent a0: walk streamed", timeout_s=60)
        run.terminate()
        assert run.wait() == 0
        out = run.output()
    assert plan.status == "complete" and frames
    # same agent id, two pipelines: right/a0 walked the client's 4 m, left/a0 the scenario's 7.7 m
    assert plan.steps[-1].s_m <= 3.75 and frames[-1].pelvis_position_m[0] < 4.0
    assert "agent left/a0: complete" in out and "agent right/a0: complete" in out


def test_a_remapped_topic_carries_the_frames(tmp_path, pipeline):
    from footfall.msg import JointFrameMsg
    f = tmp_path / "remap.yaml"
    f.write_text("""\
external: [nav/path]
nodes:
  - {name: terrain, node: terrain, params: {terrain: flat, agents: 0}}
  - {name: footstep_planner, node: footstep_planner}
  - name: gait_generator
    node: gait_generator
    params: {rate: 0}
    remap: {gait/frames: /anim/frames}
""")
    with pipeline(str(f)) as (run, pub, sub):
        with Bus(pub_addr=pub, sub_addr=sub) as bus, Client(broker_pub=pub, broker_sub=sub) as client:
            bus.subscribe("anim/frames", JointFrameMsg)
            bus.subscribe("gait/frames", JointFrameMsg)
            bus.wait_ready(10)
            client.walk("m", [[0.0, 0.0], [3.0, 0.0]]).plan(timeout_s=60)
            got = bus.recv(timeout_s=30)
        run.terminate()
        assert run.wait() == 0
    assert got is not None and got.topic == "anim/frames" and got.msg.header.agent == "m"
