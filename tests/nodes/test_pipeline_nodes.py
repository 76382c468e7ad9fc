"""The terrain, footstep_planner and gait_generator handlers on a fake bus (footfall.bus.fake):
real runner, real codec, no sockets.  Results are compared with the cores called directly."""

import dataclasses

import numpy as np
import pytest

from footfall.bus.fake import NodeHarness
from footfall.core.body import JOINT_NAMES, TOE_JOINT_NAMES
from footfall.core.gait import GaitParams, generate_frames
from footfall.core.path import Path2D
from footfall.core.profile import GroundProfile
from footfall.core.plan import PlannerConfig
from footfall.core.walk import place_on_path, plan_walk
from footfall.io.body import load_body
from footfall.msg import POINT_NAMES, GroundProfileMsg, JointFrameMsg, PathRequestMsg
from footfall.nodes.footstep_planner import FootstepPlannerNode, in_shard, shard_of
from footfall.nodes.gait_generator import GaitGeneratorNode
from footfall.nodes.terrain import TerrainNode, offset_path
from footfall.terrain.spec import load_terrain
from footfall.core.skeleton import POINTS


def offline(name: str):
    spec = load_terrain(name)
    body = load_body(None)
    plan = plan_walk(spec.profile, body, PlannerConfig(), start_s_m=spec.start_s_m, goal_s_m=spec.goal_s_m)
    return spec, body, place_on_path(plan, spec.path, hip_width_m=body.hip_width_m)


def profile_msg(spec, request_id=0):
    return GroundProfileMsg(vertices_sz=np.ascontiguousarray(spec.profile.vertices_sz),
                            waypoints_xy=np.ascontiguousarray(spec.path.waypoints_xy),
                            start_s_m=spec.start_s_m, goal_s_m=spec.goal_s_m, terrain=spec.name,
                            request_id=request_id)


# ----------------------------------------------------------------------------------- terrain
def test_terrain_publishes_mesh_and_the_exact_scenario_profile():
    h = NodeHarness(TerrainNode, params={"terrain": "upstairs", "agents": 2}).start()
    (mesh,) = h.published("terrain/mesh")
    assert mesh.header.latched and len(mesh.faces) > 0 and mesh.name == "upstairs"
    profiles = h.published("terrain/profile")
    assert [p.header.agent for p in profiles] == ["a0", "a1"]
    spec = load_terrain("upstairs")
    assert np.array_equal(profiles[0].vertices_sz, spec.profile.vertices_sz)
    assert profiles[0].header.latched and profiles[0].goal_s_m == spec.goal_s_m


def test_terrain_answers_path_requests_by_ray_casting_and_reports_paths_off_the_terrain():
    h = NodeHarness(TerrainNode, params={"terrain": "upstairs", "agents": 0}).start()
    h.feed("nav/path", PathRequestMsg(waypoints_xy=np.array([[0.0, 0.2], [3.0, 0.2]]), request_id=5), agent="b")
    (prof,) = h.published("terrain/profile")
    spec = load_terrain("upstairs")
    s = np.arange(0.125, 2.9, 0.05)       # between the risers (they are recovered within 1 cm)
    # a path 20 cm beside the spec's path crosses the same stairs (extruded straight)
    assert np.abs(GroundProfile(prof.vertices_sz).height_at(s) - spec.profile.height_at(s)).max() < 5e-3
    assert prof.request_id == 5 and prof.header.agent == "b" and prof.goal_s_m == pytest.approx(2.7)
    h.feed("nav/path", PathRequestMsg(waypoints_xy=np.array([[0.0, 0.0], [0.0, 40.0]])), agent="lost")
    diag = [d for d in h.diagnostics() if d.header.agent == "lost"]
    assert len(diag) == 1 and diag[0].level == "error" and "leaves the terrain" in diag[0].reason
    assert len(h.published("terrain/profile")) == 1   # nothing published for the bad request, still alive


def test_terrain_that_fails_to_load_is_a_diagnostic_not_a_crash(tmp_path):
    bad = tmp_path / "broken.obj"
    bad.write_text("this is not a mesh\n")
    h = NodeHarness(TerrainNode, params={"terrain": str(bad)}).start()
    assert h.published("terrain/mesh") == []
    assert any("cannot load terrain" in d.reason for d in h.diagnostics())
    h.feed("nav/path", PathRequestMsg(waypoints_xy=np.array([[0.0, 0.0], [3.0, 0.0]])), agent="x")
    assert any(d.header.agent == "x" and "no terrain" in d.reason for d in h.diagnostics())


def test_offset_path_is_parallel():
    p = Path2D(np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0]]))
    q = offset_path(p, 0.5)
    assert np.allclose(q.waypoints_xy, [[0.0, 0.5], [1.5, 0.5], [1.5, 2.0]])


# ----------------------------------------------------------------------------------- planner
def test_planner_publishes_progressively_then_the_whole_plan_equal_to_plan_walk():
    spec, body, plan = offline("flat")
    h = NodeHarness(FootstepPlannerNode, params={"update_period_s": 0.0}).start()
    h.feed("terrain/profile", profile_msg(spec), agent="a0")
    msgs = h.published("planner/footsteps")
    assert [m.status for m in msgs[:-1]] == ["planning"] * len(plan.steps)
    assert [m.first_index for m in msgs[:-1]] == list(range(len(plan.steps)))
    final = msgs[-1]
    assert final.status == "complete" and final.first_index == 0 and final.header.latched
    assert len(final.steps) == len(plan.steps) and len(final.planning_ms) == len(plan.steps)
    for got, want in zip(final.steps, plan.steps):
        assert np.array_equal(got.swing_control_points_sz, want.swing_control_points_sz)
        assert (got.energy_j_per_kg, got.length_m, got.yaw_rad) == (want.energy_j_per_kg, want.length_m, want.yaw_rad)
        assert (got.s_m, got.foot, got.z_m, got.x_m, got.y_m) == (want.s_m, want.foot, want.z_m, want.x_m, want.y_m)
    assert final.initial_z_m == plan.initial_z_m and final.efficiency_m_kg_per_j == pytest.approx(plan.efficiency_m_kg_per_j)


def test_planner_shards_split_agents_between_instances():
    assert shard_of("1/3") == (1, 3)
    for bad in ("3/3", "x/2", "1", "0/0"):
        with pytest.raises(ValueError):
            shard_of(bad)
    agents = [f"a{i}" for i in range(20)]
    counts = [sum(in_shard(a, (k, 2)) for a in agents) for k in (0, 1)]
    assert sum(counts) == 20 and min(counts) > 0
    spec, _, _ = offline("flat")
    h = NodeHarness(FootstepPlannerNode, params={"shard": "1/2"}).start()
    for a in agents[:4]:
        h.feed("terrain/profile", profile_msg(spec), agent=a)
    planned = {m.header.agent for m in h.published("planner/footsteps")}
    assert planned == {a for a in agents[:4] if in_shard(a, (1, 2))}


def test_replan_keeps_the_steps_in_motion_and_continues_from_their_stance():
    spec, body, plan = offline("flat")
    h = NodeHarness(FootstepPlannerNode).start()
    h.feed("terrain/profile", profile_msg(spec), agent="a0")
    first = h.published("planner/footsteps")[-1]
    frame = JointFrameMsg(t_s=1.0, step_index=2, phase="T1", support="left", pelvis_position_m=np.zeros(3),
                          pelvis_rpy_rad=np.zeros(3), joint_angles_rad=np.zeros(7), points_m=np.zeros((11, 3)))
    h.feed("gait/progress", frame, agent="a0")
    shorter = dataclasses.replace(profile_msg(spec, request_id=9), goal_s_m=spec.goal_s_m - 1.0)
    n_before = len(h.published("planner/footsteps"))
    h.feed("terrain/profile", shorter, agent="a0")
    new = h.published("planner/footsteps")[n_before:]
    assert new[0].first_index == 4 and new[0].plan_id == 9 and new[0].revision == 1
    final = new[-1]
    assert final.status == "complete" and final.first_index == 0
    assert [s.s_m for s in final.steps[:4]] == [s.s_m for s in first.steps[:4]]
    assert final.steps[-1].s_m <= spec.goal_s_m - 1.0 + 0.05 < first.steps[-1].s_m
    assert [s.index for s in final.steps] == list(range(len(final.steps)))
    feet = [s.foot for s in final.steps]
    assert all(a != b for a, b in zip(feet, feet[1:]))    # still alternating across the junction


def test_a_path_that_does_not_continue_the_walk_starts_a_new_one_with_a_warning():
    spec, _, _ = offline("flat")
    h = NodeHarness(FootstepPlannerNode).start()
    h.feed("terrain/profile", profile_msg(spec), agent="a0")
    other = dataclasses.replace(profile_msg(spec, request_id=3),
                                waypoints_xy=np.array([[0.0, 0.0], [0.0, float(spec.path.length_m)]]))
    n = len(h.published("planner/footsteps"))
    h.feed("terrain/profile", other, agent="a0")
    assert h.published("planner/footsteps")[n].first_index == 0
    assert any("does not begin like the walked one" in d.reason for d in h.diagnostics())


# ----------------------------------------------------------------------------------- gait
def frames_of(h, agent="a0"):
    return [f for f in h.published("gait/frames") if f.header.agent == agent]


def gait_walking_flat(*, rate: float):
    """A gait node at ``rate`` fed the flat scenario's profile and its complete plan:
    ``(spec, plan, planner, gait)``, the planner a harness that planned it."""
    spec, _, plan = offline("flat")
    planner = NodeHarness(FootstepPlannerNode).start()
    planner.feed("terrain/profile", profile_msg(spec), agent="a0")
    h = NodeHarness(GaitGeneratorNode, params={"rate": rate, "check_motion": False}).start()
    h.feed("terrain/profile", profile_msg(spec), agent="a0")
    h.feed("planner/footsteps", planner.published("planner/footsteps")[-1], agent="a0")
    return spec, plan, planner, h


def test_gait_at_rate_0_streams_exactly_the_offline_frames_and_announces_the_end():
    spec, body, plan = offline("flat")
    planner = NodeHarness(FootstepPlannerNode, params={"update_period_s": 0.0}).start()
    planner.feed("terrain/profile", profile_msg(spec), agent="a0")
    h = NodeHarness(GaitGeneratorNode, params={"rate": 0.0}).start()
    h.feed("terrain/profile", profile_msg(spec), agent="a0", latched=True)
    for m in planner.published("planner/footsteps"):      # progressive, then final
        h.feed("planner/footsteps", m, agent="a0")
    got = frames_of(h)
    want = generate_frames(plan, spec.profile, spec.path, body, params=GaitParams())
    assert len(got) == len(want)
    angles = np.array([f.joint_angles_rad for f in got])
    assert np.abs(angles - want.angles_rad).max() <= 1e-9
    order = [POINTS.index(n) for n in POINT_NAMES]
    assert np.abs(np.array([f.points_m for f in got]) - want.positions_m[:, order]).max() <= 1e-9
    assert [f.step_index for f in got] == want.step_index.tolist()
    toes = np.array([f.toe_angles_rad for f in got])
    assert np.abs(toes - want.toe_angles_rad).max() <= 1e-9
    skeleton = h.published("gait/skeleton")[0]
    assert skeleton.joint_names == (*JOINT_NAMES, *TOE_JOINT_NAMES)      # the frames' angle order
    names = skeleton.joint_names
    assert [names[p] for p in skeleton.parents[-2:]] == ["l_ankle", "r_ankle"]
    assert np.allclose(skeleton.offsets_m[-1], [body.ball_m, 0.0, -body.ankle_height_m])
    model = h.published("humanoid/model")[0]
    assert model.thigh_m == body.thigh_m and model.to_body() == body
    done = [d for d in h.diagnostics() if d.field == "done"]
    assert len(done) == 1 and done[0].header.agent == "a0"
    progress = h.published("gait/progress")
    assert [p.step_index for p in progress[:-1]] == sorted(set(want.step_index.tolist()))
    assert progress[-1].phase == "stand"


def test_gait_paces_frames_on_a_deadline_schedule():
    spec, plan, planner, h = gait_walking_flat(rate=2.0)
    assert len(frames_of(h)) == 1                     # frame 0 at once, the rest on schedule
    h.advance(0.5, step_s=1 / 240)
    # 0.5 s at rate 2 = 1 s of walk = 60 frames after frame 0 (within one tick)
    assert 60 <= len(frames_of(h)) <= 62
    stamps = np.array([f.header.stamp_ns for f in frames_of(h)])
    assert np.allclose(np.diff(stamps), 1e9 / 60, atol=2)


def test_gait_continues_a_replanned_walk_without_repeating_or_skipping_a_step():
    spec, plan, planner, h = gait_walking_flat(rate=1.0)
    h.advance(1.2, step_s=1 / 240)
    for p in h.published("gait/progress"):
        planner.feed("gait/progress", p, agent="a0")
    shorter = dataclasses.replace(profile_msg(spec, request_id=7), goal_s_m=spec.goal_s_m - 1.2)
    n = len(planner.published("planner/footsteps"))
    planner.feed("terrain/profile", shorter, agent="a0")
    h.feed("terrain/profile", shorter, agent="a0")
    for m in planner.published("planner/footsteps")[n:]:
        h.feed("planner/footsteps", m, agent="a0")
    h.advance(12.0, step_s=1 / 60)
    frames = frames_of(h)
    idx = [f.step_index for f in frames]
    runs = [k for i, k in enumerate(idx) if i == 0 or k != idx[i - 1]]
    assert runs == sorted(set(runs)) and runs[-1] == len(planner.published("planner/footsteps")[-1].steps) - 1
    t = np.array([f.t_s for f in frames])
    assert np.allclose(np.diff(t), 1 / 60)
    pos = np.array([f.points_m for f in frames])
    assert np.abs(np.diff(pos, axis=0)).max() < 0.1   # no jump at the junction
    assert any(d.field == "done" for d in h.diagnostics())


def test_a_plan_that_arrives_before_its_profile_waits_for_it():
    spec, body, plan = offline("flat")
    planner = NodeHarness(FootstepPlannerNode, params={"update_period_s": 0.0}).start()
    planner.feed("terrain/profile", profile_msg(spec), agent="a0")
    h = NodeHarness(GaitGeneratorNode, params={"rate": 0.0, "check_motion": False}).start()
    for m in planner.published("planner/footsteps"):
        h.feed("planner/footsteps", m, agent="a0")
    assert frames_of(h) == []
    h.feed("terrain/profile", profile_msg(spec), agent="a0")
    want = generate_frames(plan, spec.profile, spec.path, body, params=GaitParams())
    assert len(frames_of(h)) == len(want)
    assert [f.step_index for f in frames_of(h)] == want.step_index.tolist()


def test_terrain_from_a_mesh_file_finds_the_stairs_by_ray_casting(tmp_path):
    import trimesh
    rng = np.random.default_rng(5)
    rises = rng.uniform(0.12, 0.19, size=3)
    parts, z = [trimesh.creation.box(extents=(1.0, 2.0, 0.1), transform=trimesh.transformations.translation_matrix((0.5, 0, -0.05)))], 0.0
    for i, rise in enumerate(rises):
        z += rise
        x0 = 1.0 + 0.3 * i
        parts.append(trimesh.creation.box(extents=(4.0 - x0, 2.0, z),
                                          transform=trimesh.transformations.translation_matrix(((x0 + 4.0) / 2, 0, z / 2))))
    path = tmp_path / "stairs.stl"
    trimesh.util.concatenate(parts).export(path)
    h = NodeHarness(TerrainNode, params={"terrain": str(path), "agents": 0}).start()
    assert len(h.published("terrain/mesh")) == 1
    h.feed("nav/path", PathRequestMsg(waypoints_xy=np.array([[0.1, 0.0], [3.9, 0.0]])), agent="m")
    (prof,) = h.published("terrain/profile")
    risers = GroundProfile(prof.vertices_sz).risers()
    assert len(risers) == 3
    assert np.allclose(risers[:, 0], [0.9, 1.2, 1.5], atol=0.01)          # s along the path (starts at x = 0.1)
    assert np.allclose(risers[:, 2] - risers[:, 1], rises, atol=0.005)


def test_a_replan_that_comes_too_late_is_reported_and_does_not_restart_the_walk():
    spec, plan, planner, h = gait_walking_flat(rate=1.0)
    h.advance(2.0, step_s=1 / 60)                      # the gait is well into step 3 by now
    # a replan computed from old progress (step 0 in motion): keeps steps 0..1 only
    stale = NodeHarness(FootstepPlannerNode).start()
    stale.feed("terrain/profile", profile_msg(spec), agent="a0")
    frame = JointFrameMsg(t_s=0.4, step_index=0, phase="T3", support="right", pelvis_position_m=np.zeros(3),
                          pelvis_rpy_rad=np.zeros(3), joint_angles_rad=np.zeros(7), points_m=np.zeros((11, 3)))
    stale.feed("gait/progress", frame, agent="a0")
    shorter = dataclasses.replace(profile_msg(spec, request_id=4), goal_s_m=spec.goal_s_m - 2.0)
    n = len(stale.published("planner/footsteps"))
    stale.feed("terrain/profile", shorter, agent="a0")
    h.feed("terrain/profile", shorter, agent="a0")
    replan = stale.published("planner/footsteps")[n:]
    assert replan[0].first_index == 2
    for m in replan:
        h.feed("planner/footsteps", m, agent="a0")
    assert any("came too late" in d.reason for d in h.diagnostics())
    h.advance(10.0, step_s=1 / 60)
    idx = [f.step_index for f in frames_of(h)]
    assert step_runs_of(idx) == sorted(set(idx)) and idx[-1] == len(plan.steps) - 1   # the old walk, to its end


def step_runs_of(indices):
    return [k for i, k in enumerate(indices) if i == 0 or k != indices[i - 1]]


def test_terrain_from_a_heightmap_gives_the_slope_along_a_request(tmp_path):
    rng = np.random.default_rng(11)
    slope = rng.uniform(0.05, 0.15)                    # rise per metre along x
    x = np.arange(61) * 0.1                            # 6 m, 10 cm cells
    heights = np.tile(slope * x, (21, 1))              # 21 rows: y from 0 to 2 m
    np.save(tmp_path / "ramp.npy", heights)
    h = NodeHarness(TerrainNode, params={"terrain": str(tmp_path / "ramp.npy"), "cell_m": 0.1, "agents": 0}).start()
    assert len(h.published("terrain/mesh")) == 1
    h.feed("nav/path", PathRequestMsg(waypoints_xy=np.array([[0.5, 1.0], [5.5, 1.0]])), agent="r")
    (prof,) = h.published("terrain/profile")
    s = np.linspace(0.0, 5.0, 26)
    assert np.abs(GroundProfile(prof.vertices_sz).height_at(s) - slope * (0.5 + s)).max() < 2e-3
    # without cell_m a heightmap cannot be placed: a diagnostic, no crash
    bad = NodeHarness(TerrainNode, params={"terrain": str(tmp_path / "ramp.npy")}).start()
    assert any("cell_m" in d.reason for d in bad.diagnostics())


def test_terrain_switches_the_world_when_a_request_names_another_scenario():
    h = NodeHarness(TerrainNode, params={"terrain": "flat", "agents": 0}).start()
    spec = load_terrain("upstairs")
    h.feed("nav/path", PathRequestMsg(waypoints_xy=np.ascontiguousarray(spec.path.waypoints_xy),
                                      terrain="upstairs", start_s_m=spec.start_s_m, goal_s_m=spec.goal_s_m),
           agent="v")
    meshes = h.published("terrain/mesh")
    assert [m.name for m in meshes] == ["flat", "upstairs"]
    (prof,) = h.published("terrain/profile")
    assert prof.terrain == "upstairs" and np.array_equal(prof.vertices_sz, spec.profile.vertices_sz)
    # an unknown name, or switching turned off: answered on the loaded terrain, nothing reloaded
    h.feed("nav/path", PathRequestMsg(waypoints_xy=np.array([[0.0, 0.0], [3.0, 0.0]]), terrain="atlantis"),
           agent="v")
    assert len(h.published("terrain/mesh")) == 2 and h.published("terrain/profile")[-1].terrain == "upstairs"
    fixed = NodeHarness(TerrainNode, params={"terrain": "flat", "agents": 0, "switch_terrain": False}).start()
    fixed.feed("nav/path", PathRequestMsg(waypoints_xy=np.array([[0.0, 0.0], [3.0, 0.0]]), terrain="upstairs"),
               agent="v")
    assert [m.name for m in fixed.published("terrain/mesh")] == ["flat"]
    assert fixed.published("terrain/profile")[-1].terrain == "flat"
