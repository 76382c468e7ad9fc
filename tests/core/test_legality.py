"""Step legality and the per-step model (issue 2 "The model"): support, reach, Fig. 11, stairs."""

import math

import numpy as np
import pytest

from footfall.core.body import Body
from footfall.core.energy import EnergyParams, efficiency_m_kg_per_j
from footfall.core.legality import (
    DROP_TOO_DEEP,
    LANDING_UNSUPPORTED,
    NOT_FINITE,
    REASONS,
    RISE_TOO_HIGH,
    SHANK_COLLISION,
    STANCE_UNSUPPORTED,
    TOO_SHORT,
    StepModel,
    StepParams,
)
from footfall.core.profile import GroundProfile

BODY = Body()
FLAT = GroundProfile([[-5.0, 0.0], [10.0, 0.0]])


def stairs(rise_m, run_m, *, count=6, start_m=1.0):
    pts, z, s = [[-3.0, 0.0], [start_m, 0.0]], 0.0, start_m
    for _ in range(count):
        z += rise_m
        pts += [[s, z], [s + run_m, z]]
        s += run_m
    pts.append([s + 3.0, z])
    return GroundProfile(pts)


def dense_penetration_m(model, lift, stance, landing, control_points, *, samples=800):
    t = np.linspace(0.0, 1.0, samples)
    (ankle, heel, toe, knee, _hip), _ = model.swing_poses(lift, stance, landing, control_points, t)
    w = np.linspace(0.0, 1.0, 20)[None, None, :, None]
    pts = np.concatenate([heel[:, :, None] + w * (toe - heel)[:, :, None],
                          knee[:, :, None] + w * (ankle - knee)[:, :, None]], axis=2)
    return model.profile.penetration_m(pts).max(axis=(1, 2))


# -- support ----------------------------------------------------------------------------------

def test_support_on_flat_and_slope_within_tolerance():
    model = StepModel(FLAT, BODY)
    ok, z, pitch = model.support(np.array([0.0, 1.0, 2.5]))
    assert ok.all() and (z == 0).all() and (pitch == 0).all()
    grade = math.tan(math.radians(10))
    slope = GroundProfile([[-3, 0], [0, 0], [3, 3 * grade], [6, 3 * grade]])
    ok, z, pitch = StepModel(slope, BODY).support(np.array([1.5]))
    assert ok[0] and pitch[0] == pytest.approx(math.radians(10)) and z[0] == pytest.approx(1.5 * grade)


def test_straddling_a_riser_is_unsupported_touching_its_face_is_fine():
    step = GroundProfile([[-3, 0], [1.0, 0], [1.0, 0.17], [4, 0.17]])
    model = StepModel(step, BODY)
    heel_on_face = 1.0 + BODY.heel_m          # on the upper tread, heel against the riser's top edge
    toe_on_face = 1.0 - BODY.toe_m            # on the lower floor, toe against the riser face
    ok, z, _ = model.support(np.array([1.0, 1.0 + 0.5 * BODY.heel_m, 1.0 - 0.5 * BODY.toe_m,
                                       heel_on_face, toe_on_face]))
    np.testing.assert_array_equal(ok, [False, False, False, True, True])
    assert z[3] == pytest.approx(0.17) and z[4] == pytest.approx(0.0)
    # the same from the other side: walking down, heel against the face of the riser behind
    down = StepModel(GroundProfile([[-3, 0.17], [1.0, 0.17], [1.0, 0.0], [4, 0.0]]), BODY)
    ok, z, _ = down.support(np.array([1.0 + BODY.heel_m, 1.0 - BODY.toe_m]))
    assert ok.all() and z == pytest.approx([0.0, 0.17])


@pytest.mark.parametrize("compiled", [True, False])
def test_a_foot_pitched_along_a_slope_keeps_its_sole_off_the_riser(compiled):
    """The foot stands pitched along the ground about its ankle, which stands ankle_height_m above
    the sole square to it: up a slope the whole sole moves forward by about ankle_height * sin(pitch).
    A foot whose flat footprint is flush with the riser at the top of a slope would push its toe
    into the step above (6.5 mm on a seeded random terrain); one a little further back does not.
    Down a slope from a riser the heel moves back into the riser behind the same way."""
    grade = 0.1                                                    # 5.7 degrees
    up = StepModel(GroundProfile([[-3, 0], [0, 0], [2.0, 2 * grade], [2.0, 0.4], [4, 0.4]]), BODY, compiled=compiled)
    p = math.atan(grade)
    forward = BODY.toe_m * math.cos(p) + BODY.ankle_height_m * math.sin(p)      # ankle to pitched toe tip
    flush, back = 2.0 - BODY.toe_m, 2.0 - forward - 1e-3
    ok, z, pitch = up.support(np.array([flush, back]))
    np.testing.assert_array_equal(ok, [False, True])
    assert pitch[1] == pytest.approx(p) and z[1] == pytest.approx(back * grade)
    down = StepModel(GroundProfile([[-3, 0.6], [1.0, 0.6], [1.0, 0.3], [4, 0.3 - 3 * grade]]), BODY, compiled=compiled)
    behind = BODY.heel_m * math.cos(p) + BODY.ankle_height_m * math.sin(p)      # pitched heel behind the ankle
    ok, _, pitch = down.support(np.array([1.0 + BODY.heel_m, 1.0 + behind + 1e-3]))
    np.testing.assert_array_equal(ok, [False, True])
    assert pitch[1] == pytest.approx(-p)


def test_flatness_tolerance_one_centimetre():
    def bump(height_m):
        return GroundProfile([[-3, 0], [0.0, 0], [0.05, height_m], [0.10, 0], [3, 0]])

    for height_m, expected in [(0.008, True), (0.015, False), (-0.008, True), (-0.015, False)]:
        ok, _, _ = StepModel(bump(height_m), BODY).support(np.array([0.05]))
        assert ok[0] == expected, height_m
    # a sole centred on a valley between flat and a 15 deg slope sags 1.8 cm: not flat enough
    valley = GroundProfile([[-3, 0], [0.0, 0], [2.0, 2 * math.tan(math.radians(15))], [3, 0.6]])
    centred = 0.5 * BODY.foot_m - BODY.heel_m
    ok, _, _ = StepModel(valley, BODY).support(np.array([-centred, -0.5, 0.5]))
    np.testing.assert_array_equal(ok, [False, True, True])


def test_support_rejects_nan_without_raising():
    ok, z, pitch = StepModel(FLAT, BODY).support(np.array([np.nan, 0.0]))
    assert ok.tolist() == [False, True] and np.isnan(z[0]) and np.isnan(pitch[0])


# -- the whole step ---------------------------------------------------------------------------

def test_reasons_cover_the_rules():
    model = StepModel(stairs(0.17, 0.30), BODY)
    cases = [
        ((np.nan, 0.0, 0.6), NOT_FINITE),
        ((-0.6, 0.0, 1.0), LANDING_UNSUPPORTED),      # sole across the first riser
        ((-0.6, 1.0, 1.6), STANCE_UNSUPPORTED),
        ((-0.6, 0.0, 0.1), TOO_SHORT),
        ((0.5, 0.0, 0.6), TOO_SHORT),                 # the swing foot starts ahead of the stance
    ]
    for (a, b, c), code in cases:
        r = model.evaluate(a, b, c)
        assert r.reason == code, (a, b, c, r.reason_text)
        assert not r.legal and r.reason_text == REASONS[code] and math.isinf(r.energy_j_per_kg)


def test_rise_and_drop_limits():
    wall = GroundProfile([[-3, 0], [1.0, 0], [1.0, 0.6], [4, 0.6]])
    r = StepModel(wall, BODY).evaluate(0.2, 0.7, 1.3)
    assert r.reason == RISE_TOO_HIGH
    gap = GroundProfile([[-3, 0], [1.0, 0], [1.0, -1.0], [2.2, -1.0], [2.2, 0], [6, 0]])
    model = StepModel(gap, BODY)
    assert model.evaluate(0.2, 0.7, 1.3).reason == DROP_TOO_DEEP          # a landing in the gap
    # wider than the longest step: no landing beyond it is legal from before it
    stance = np.linspace(0.0, 1.0 - BODY.toe_m, 20)
    land = np.linspace(2.2 + BODY.heel_m, 3.5, 30)
    s, l = np.meshgrid(stance, land, indexing="ij")
    batch = model.evaluate_many(s.ravel() - 0.6, s.ravel(), l.ravel())
    assert not batch.legal[(l - s).ravel() <= 0.9].any()


def test_first_step_from_side_by_side_feet():
    r = StepModel(FLAT, BODY).evaluate(0.3, 0.3, 0.9)
    assert r.legal and r.length_m == pytest.approx(0.6) and r.energy_j_per_kg > 0


def test_vectorised_equals_scalar_on_random_triples():
    rng = np.random.default_rng(7)
    model = StepModel(stairs(0.17, 0.30), BODY)
    cand = model.candidate_positions(0.0, 3.5)
    stance = rng.choice(np.concatenate([cand, rng.uniform(0, 3, 40)]), 60)
    lift = stance - rng.choice([0.0, 0.3, 0.45, 0.6, 0.9], 60) * rng.uniform(0.9, 1.1, 60)
    land = stance + rng.uniform(0.2, 0.9, 60)
    land[::3] = rng.choice(cand, 20)
    batch = model.evaluate_many(lift, stance, land)
    assert batch.legal.any() and not batch.legal.all()
    for i in range(60):
        r = model.evaluate(lift[i], stance[i], land[i])
        assert r.legal == batch.legal[i] and r.reason == batch.reason[i]
        assert r.energy_j_per_kg == batch.energy_j_per_kg[i]
        np.testing.assert_array_equal(r.control_points_sz, batch.control_points_sz[i])
        assert r.rise_m == batch.rise_m[i] or (math.isnan(r.rise_m) and math.isnan(batch.rise_m[i]))


def walk(model, start_m, lengths):
    """Lift-off, stance and landing of each step of a walk from side-by-side feet at ``start_m``."""
    feet = [start_m, start_m]
    lift, stance, land = [], [], []
    for length in lengths:
        lift.append(feet[-2])
        stance.append(feet[-1])
        feet.append(feet[-1] + length)
        land.append(feet[-1])
    batch = model.evaluate_many(np.array(lift), np.array(stance), np.array(land))
    assert batch.legal.all(), [REASONS[c] for c in batch.reason]
    return batch, efficiency_m_kg_per_j(lengths, batch.energy_j_per_kg)


@pytest.mark.parametrize("beta", [1.0, 0.0])
def test_fig11_striding_over_the_box_beats_stepping_onto_it(beta):
    # the box: 5 cm high, 40 cm long, on flat ground (paper Fig. 11)
    box = GroundProfile([[-3, 0], [1.0, 0], [1.0, 0.05], [1.4, 0.05], [1.4, 0], [6, 0]])
    model = StepModel(box, BODY, energy=EnergyParams(beta=beta))
    onto, eff_onto = walk(model, -0.1, [0.6, 0.6, 0.6])       # second landing on the box top
    over, eff_over = walk(model, 0.3, [0.45, 0.75, 0.6])      # the 0.75 m step strides over it
    assert onto.landing_z_m[1] == pytest.approx(0.05) and onto.rise_m[1] == pytest.approx(0.05)
    assert (over.landing_z_m == 0).all()
    if beta > 0:
        assert eff_over > eff_onto
    else:
        # E_v makes the difference: without it the steady 0.6 m stride (Fig. 2's optimum) wins
        assert eff_onto > eff_over


@pytest.mark.parametrize("rise_m,run_m", [(0.20, 0.28), (0.15, 0.35), (0.17, 0.30), (-0.20, 0.28), (-0.15, 0.35)])
def test_stairs_are_climbable_and_descendable_one_tread_per_step(rise_m, run_m):
    model = StepModel(stairs(rise_m, run_m, count=6), BODY)
    cand = model.candidate_positions(-1.0, 1.0 + 6 * run_m + 1.0)
    treads = [cand[(cand > 1.0 + k * run_m) & (cand < 1.0 + (k + 1) * run_m)] for k in range(6)]
    assert all(t.size for t in treads), "every tread gets a terrain-aware candidate"
    placements = [0.4, 0.4, 1.0 - BODY.toe_m - 0.02] + [float(np.median(t)) for t in treads]
    lift, stance, land = placements[:-2], placements[1:-1], placements[2:]
    batch = model.evaluate_many(np.array(lift), np.array(stance), np.array(land))
    assert batch.legal.all(), [REASONS[c] for c in batch.reason]
    pen = dense_penetration_m(model, lift, stance, land, batch.control_points_sz)
    assert pen.max() <= 1e-3
    on_flight = slice(3, None)
    if rise_m > 0:
        # climbing needs a deeply flexed swing knee (about 90-100 deg), within the Body's limits
        assert np.degrees(batch.swing_knee_max_rad[on_flight]).max() > 80
        flat = StepModel(FLAT, BODY).evaluate_many(np.array(lift) - 2, np.array(stance) - 2, np.array(land) - 2)
        assert (batch.energy_j_per_kg[on_flight] > flat.energy_j_per_kg[on_flight] + 1.0).all()
    assert (batch.swing_knee_max_rad <= BODY.knee_max_rad + 1e-9).all()


def test_lattice_alone_misses_narrow_treads_candidates_do_not():
    model = StepModel(stairs(0.17, 0.28), BODY)
    lattice = 0.42 + np.arange(1, 40) * 0.05
    ok, _, _ = model.support(lattice)
    first_tread = (lattice > 1.0) & (lattice < 1.28)
    cand = model.candidate_positions(1.0, 1.28)
    assert not ok[first_tread].any(), "a 5 cm lattice misses the 1.5 cm window of a 28 cm tread"
    assert cand.size >= 1 and model.support(cand)[0].all()


def test_candidates_are_supported_sorted_and_in_range():
    rng = np.random.default_rng(4)
    for _ in range(5):
        s, z, pts = 0.0, 0.0, [[-2.0, 0.0], [0.0, 0.0]]
        for _ in range(12):
            z += rng.uniform(-0.2, 0.2) if rng.random() < 0.6 else 0.0
            pts += [[s, z]] if pts[-1][1] != z else []
            s += rng.uniform(0.2, 0.6)
            z += rng.uniform(-0.05, 0.05)
            pts.append([s, z])
        pts.append([s + 2.0, z])
        model = StepModel(GroundProfile(pts), BODY)
        cand = model.candidate_positions(0.5, s)
        assert (np.diff(cand) > 0).all() and (cand >= 0.5).all() and (cand <= s).all()
        assert model.support(cand)[0].all()
    assert StepModel(FLAT, BODY).candidate_positions(2.0, 1.0).size == 0


def test_joint_limits_come_from_the_body():
    stiff = Body(knee_max_rad=math.radians(60))
    model = StepModel(stairs(0.2, 0.28), stiff)
    centre = 1.0 + BODY.heel_m + (0.28 - BODY.foot_m) / 2
    r_body = StepModel(stairs(0.2, 0.28), BODY).evaluate(centre, centre + 0.28, centre + 0.56)
    r_stiff = model.evaluate(centre, centre + 0.28, centre + 0.56)
    assert r_body.legal and not r_stiff.legal


@pytest.mark.parametrize("field,value", [("flatness_tolerance_m", -0.01), ("reach_fraction", 1.5),
                                         ("max_rise_m", float("nan")), ("candidate_grid_m", 0.0),
                                         ("swing", {"lift_m": 0.1})])
def test_step_params_reject_bad_values(field, value):
    with pytest.raises(ValueError, match=field.split("_")[0]):
        StepParams(**{field: value})


def test_batches_of_any_size_and_broadcast_scalars():
    model = StepModel(FLAT, BODY)
    empty = model.evaluate_many([], [], [])
    assert len(empty) == 0 and empty.control_points_sz.shape == (0, 4, 2)
    batch = model.evaluate_many(0.0, 0.0, [0.5, 0.6, 0.7])
    assert batch.legal.all() and batch.control_points_sz.shape == (3, 4, 2)
    with pytest.raises(ValueError, match="broadcast"):
        model.evaluate_many([0.0, 1.0], [0.0, 1.0, 2.0], [1.0])
    assert model.candidate_positions(float("nan"), 3.0).size == 0


def test_a_key_frame_shank_through_a_riser_edge_is_illegal():
    # stepping down 24 cm: the landing heel 1.6 cm past the riser, the pelvis far behind at heel
    # strike, so the front shank leans back through the riser's edge (found on a random terrain)
    model = StepModel(GroundProfile([[-3, 0.244], [1.0, 0.244], [1.0, 0.0], [4, 0.0]]), BODY)
    landing = 1.0 + BODY.heel_m + 0.016
    long_step = model.evaluate(landing - 0.9, landing - 0.86, landing)
    assert long_step.reason == SHANK_COLLISION
    short_step = model.evaluate(landing - 0.64, landing - 0.6, landing)
    assert short_step.legal
    pen = dense_penetration_m(model, [landing - 0.64], [landing - 0.6], [landing],
                              short_step.control_points_sz[None])
    assert pen.max() <= 1e-3


def test_compiled_model_matches_the_numpy_reference():
    """footfall/core/step_jit.py (key frames, IK, limits, shanks, swing, Eq. 3 rotations) against
    the numpy path of StepModel on random steps over seeded random terrains, stairs and long
    strides on flat ground: every reason identical, every number equal to rounding."""
    from footfall.core.legality import JOINT_LIMIT, OUT_OF_REACH, SWING_COLLISION
    from footfall.terrain.pieces import random_terrain

    rng = np.random.default_rng(11)
    cases = [(FLAT, 1.7)]
    for seed in range(4):
        cases += [(GroundProfile(random_terrain(rng, length_m=6.0)), 1.0) for _ in range(2)]
        cases.append((stairs(0.16 + 0.04 * seed, 0.28 + 0.01 * seed), 1.0))
    # a 24 cm drop, landing just past it: key-frame shanks through the riser's edge (see above)
    cases.append((GroundProfile([[-3, 0.244], [1.0, 0.244], [1.0, 0.0], [4, 0.0]]), None))
    seen = set()
    for profile, longest_m in cases:
        if longest_m is None:
            land = 1.0 + BODY.heel_m + rng.uniform(0.0, 0.06, 400)
            stance = land - rng.uniform(0.55, 0.95, 400)
        else:
            s_end = min(float(profile.vertices_sz[-1, 0]), 8.0)
            stance = rng.uniform(0.3, s_end - longest_m, 400)
            land = stance + rng.uniform(0.2, longest_m, 400)
        lift = stance - rng.uniform(0.0, 0.95, 400)
        fast = StepModel(profile, BODY, compiled=True).evaluate_many(lift, stance, land)
        ref = StepModel(profile, BODY, compiled=False).evaluate_many(lift, stance, land)
        np.testing.assert_array_equal(fast.reason, ref.reason)
        np.testing.assert_array_equal(fast.legal, ref.legal)
        np.testing.assert_array_equal(fast.swing_iterations, ref.swing_iterations)
        for name in ("energy_j_per_kg", "control_points_sz", "swing_knee_max_rad", "rise_m",
                     "landing_z_m", "landing_pitch_rad", "stance_z_m", "length_m"):
            np.testing.assert_allclose(getattr(fast, name), getattr(ref, name), rtol=0, atol=1e-9,
                                       equal_nan=True, err_msg=name)
        seen.update(int(r) for r in ref.reason)
    # the compiled path's own verdicts were all met, not only the cheap tests before it
    assert {0, OUT_OF_REACH, JOINT_LIMIT, SHANK_COLLISION, SWING_COLLISION} <= seen
