"""A real gait_generator process (through the real launcher) fed one plan chunked two ways, for
two agents: their frames are identical (frames depend on the plan, never on its batching)."""

import dataclasses

import numpy as np
import pytest

from footfall.bus.client import Bus
from footfall.bus.fake import NodeHarness
from footfall.msg import DiagnosticMsg, GroundProfileMsg, Header, JointFrameMsg
from footfall.nodes.footstep_planner import FootstepPlannerNode
from footfall.terrain.spec import load_terrain

pytestmark = pytest.mark.integration

GAIT_ONLY = """external: [planner/footsteps, terrain/profile]
nodes:
  - {name: gait_generator, node: gait_generator, params: {rate: 0}}
"""


def merged(msgs):
    return dataclasses.replace(msgs[0], steps=tuple(s for m in msgs for s in m.steps),
                               planning_ms=np.concatenate([m.planning_ms for m in msgs]))


def test_one_plan_chunked_two_ways_streams_identical_frames_from_a_gait_process(pipeline, tmp_path):
    spec = load_terrain("demo_course")
    profile = GroundProfileMsg(vertices_sz=np.ascontiguousarray(spec.profile.vertices_sz),
                               waypoints_xy=np.ascontiguousarray(spec.path.waypoints_xy),
                               start_s_m=spec.start_s_m, goal_s_m=spec.goal_s_m, terrain=spec.name, request_id=1)
    planner = NodeHarness(FootstepPlannerNode, params={"update_period_s": 0.0}).start()
    planner.feed("terrain/profile", profile, agent="x")
    msgs = planner.published("planner/footsteps")
    progressive, final = msgs[:-1], msgs[-1]
    assert len(progressive) > 8 and final.status == "complete"
    chunkings = {"one": progressive + [final],                                        # a step a message
                 "two": [merged(progressive[:2]), merged(progressive[2:7]), merged(progressive[7:]), final]}
    launch = tmp_path / "gait.yaml"
    launch.write_text(GAIT_ONLY)
    with pipeline(str(launch)) as (run, pub, sub):
        with Bus(pub_addr=pub, sub_addr=sub) as bus:
            bus.subscribe("gait/frames", JointFrameMsg)
            bus.subscribe("diagnostics", DiagnosticMsg)
            bus.wait_ready(10)
            for agent, chunks in chunkings.items():
                bus.publish("terrain/profile", profile, header=Header(agent=agent, latched=True))
                for m in chunks:
                    bus.publish("planner/footsteps", m, header=Header(agent=agent, latched=m.status != "planning"))
            frames: dict[str, list] = {a: [] for a in chunkings}
            done: set[str] = set()
            while done != set(chunkings):
                got = bus.recv(30.0)
                assert got is not None, f"the gait did not finish {set(chunkings) - done}"
                if isinstance(got.msg, JointFrameMsg) and got.msg.header.agent in frames:
                    frames[got.msg.header.agent].append(got.msg)
                elif isinstance(got.msg, DiagnosticMsg) and got.msg.field == "done":
                    done.add(got.msg.header.agent)
                    assert "0 violations" in got.msg.reason
        run.terminate()
        assert run.wait() == 0
    one, two = frames["one"], frames["two"]
    assert len(one) == len(two) > 300
    assert [f.step_index for f in one] == [f.step_index for f in two]
    for a, b in zip(one, two):
        assert a.t_s == b.t_s and a.phase == b.phase and a.support == b.support
        assert np.array_equal(a.joint_angles_rad, b.joint_angles_rad) and np.array_equal(a.points_m, b.points_m)
        assert np.array_equal(a.pelvis_position_m, b.pelvis_position_m)
