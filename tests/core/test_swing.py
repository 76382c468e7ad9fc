"""Swing ankle Bezier and its collision-driven adjustment (paper §5.2), and the clearance queries."""

import dataclasses

import numpy as np
import pytest

from footfall.core.body import Body
from footfall.core.clearance import GroundQuery
from footfall.core.legality import SWING_COLLISION, StepModel, StepParams
from footfall.core.profile import GroundProfile
from footfall.core.swing import SwingParams, bezier_sz, initial_control_points_sz, sole_points_sz

BODY = Body()


def dense_penetration_m(model, lift, stance, landing, control_points, *, samples=1500):
    """Deepest point of the swung sole (heel-to-toe) and shank inside the ground, checked densely."""
    t = np.linspace(0.0, 1.0, samples)
    (ankle, heel, toe, knee, _hip), _ = model.swing_poses(lift, stance, landing, control_points, t)
    w = np.linspace(0.0, 1.0, 25)[None, None, :, None]
    sole = heel[:, :, None] + w * (toe - heel)[:, :, None]
    shank = knee[:, :, None] + w * (ankle - knee)[:, :, None]
    return np.maximum(model.profile.penetration_m(sole).max(axis=(1, 2)),
                      model.profile.penetration_m(shank).max(axis=(1, 2)))


def random_polyline(rng, *, length_m=6.0):
    """A seeded random profile of flats, slopes, risers and bumps, as a polyline."""
    s, z = -1.0, 0.0
    pts = [[s - 1.0, z], [s, z]]
    while s < length_m:
        kind = rng.integers(4)
        run = rng.uniform(0.1, 0.8)
        if kind == 0:
            s += run
        elif kind == 1:
            s += run
            z += run * np.tan(np.radians(rng.uniform(-15, 15)))
        elif kind == 2:
            z += rng.uniform(-0.25, 0.25)
            pts.append([s, z])
            s += run
        else:
            s += 0.5 * run
            pts.append([s, z + rng.uniform(-0.05, 0.12)])
            s += 0.5 * run
        pts.append([s, z])
    pts.append([s + 1.0, z])
    return GroundProfile(np.array(pts))


def test_bezier_ends_and_initial_points_above_midpoint():
    p0, p3 = np.array([[0.0, 0.07]]), np.array([[1.2, 0.24]])
    cp = initial_control_points_sz(p0, p3, spread_fraction=0.1, lift_m=0.05)
    ends = bezier_sz(cp, np.array([0.0, 1.0]))
    np.testing.assert_allclose(ends[0], [p0[0], p3[0]])
    mid = 0.5 * (p0 + p3)
    assert (cp[0, 1:3, 1] > mid[0, 1]).all()
    assert cp[0, 1, 0] < mid[0, 0] < cp[0, 2, 0]


def test_sole_points_span_heel_to_toe_below_the_ankle():
    heel, toe = sole_points_sz(np.array([1.0, 0.5]), np.radians(10.0), body=BODY)
    assert heel[0] == pytest.approx(1.0 - BODY.heel_m) and toe[0] == pytest.approx(1.0 + BODY.toe_m)
    # the sole line passes ankle_height below the ankle, pitched toe up
    assert (toe[1] - heel[1]) / BODY.foot_m == pytest.approx(np.tan(np.radians(10.0)))
    assert heel[1] + BODY.heel_m * np.tan(np.radians(10.0)) == pytest.approx(0.5 - BODY.ankle_height_m)


def test_ground_query_bound_and_exact_clearance_against_dense_sampling():
    rng = np.random.default_rng(11)
    s_dense = np.linspace(-2.0, 8.0, 2500)          # a dense profile: vertex gathers of ~150, grouped
    z_dense = 0.05 * np.sin(3 * s_dense) + rng.normal(0, 0.002, 2500)
    dense_profile = GroundProfile(np.column_stack([s_dense, z_dense]))
    for profile in [random_polyline(rng) for _ in range(5)] + [dense_profile]:
        ground = GroundQuery(profile.vertices_sz)
        lo = rng.uniform(-4.0, 9.0, 300)   # beyond both ends too
        hi = lo + rng.uniform(0.0, 0.6, 300)
        dense = profile.height_max_at(lo[:, None] + (hi - lo)[:, None] * np.linspace(0, 1, 400))
        assert (ground.max_over(lo, hi) >= dense.max(axis=1) - 1e-12).all()
        a = np.stack([lo, rng.uniform(-0.3, 0.6, 300)], axis=-1)
        b = np.stack([hi, rng.uniform(-0.3, 0.6, 300)], axis=-1)
        exact = ground.clearance_m(a, b, np.zeros(300))
        w = np.linspace(0, 1, 2001)[None, :, None]
        pts = a[:, None] + w * (b - a)[:, None]
        sampled = (pts[..., 1] - profile.height_max_at(pts[..., 0])).min(axis=1)
        assert (exact <= sampled + 1e-9).all(), "exact clearance is never above the sampled one"
        assert np.allclose(exact, sampled, atol=2e-3)
        margin = rng.uniform(0.0, 0.05, 300)
        ok = ground.segments_clear(a, b, margin_m=margin, dilation_m=np.zeros(300))
        np.testing.assert_array_equal(ok, exact >= margin)


def test_flat_ground_needs_no_adjustment():
    model = StepModel(GroundProfile([[-3.0, 0.0], [3.0, 0.0]]), BODY)
    batch = model.evaluate_many([-0.6, 0.0], [0.0, 0.0], [0.6, 0.45])
    assert batch.legal.all() and (batch.swing_iterations == 0).all()


def test_obstacle_between_feet_lifts_the_curve_until_clear():
    box = GroundProfile([[-3, 0], [0.0, 0], [0.0, 0.12], [0.15, 0.12], [0.15, 0], [3, 0]])
    paper = dataclasses.replace(StepParams(), swing=SwingParams(start_above_ground=False))
    model = StepModel(box, BODY, step=paper)
    r = model.evaluate(-0.9, -0.3, 0.5)
    assert r.legal, r.reason_text
    assert r.swing_iterations > 0
    start = initial_control_points_sz(r.control_points_sz[None, 0], r.control_points_sz[None, 3],
                                      spread_fraction=0.1, lift_m=0.06)
    assert r.control_points_sz[1:3, 1].max() > start[0, 1:3, 1].max()
    pen = dense_penetration_m(model, [-0.9], [-0.3], [0.5], r.control_points_sz[None])
    assert pen.max() <= 1e-3


def test_stairs_swings_are_collision_free_densely():
    pts, z, s = [[-3.0, 0.0], [1.0, 0.0]], 0.0, 1.0
    for _ in range(5):
        z += 0.2
        pts += [[s, z], [s + 0.28, z]]
        s += 0.28
    pts.append([s + 3.0, z])
    model = StepModel(GroundProfile(pts), BODY)
    c = model.candidate_positions(0.0, s + 1.0)
    lift, stance, land = (x.ravel() for x in np.meshgrid(c, c, c, indexing="ij"))
    keep = (stance - lift >= 0) & (stance - lift <= 0.9) & (land - stance >= 0.2) & (land - stance <= 0.9)
    batch = model.evaluate_many(lift[keep], stance[keep], land[keep])
    legal = np.nonzero(batch.legal)[0]
    assert legal.size > 50
    assert (batch.swing_iterations[legal] > 0).any()
    rng = np.random.default_rng(5)
    pick = rng.choice(legal, size=min(legal.size, 150), replace=False)
    pen = dense_penetration_m(model, lift[keep][pick], stance[keep][pick], land[keep][pick],
                              batch.control_points_sz[pick], samples=600)
    assert pen.max() <= 1e-3


def test_wall_60cm_cannot_be_stepped_over():
    wall = GroundProfile([[-3, 0], [1.0, 0], [1.0, 0.6], [1.1, 0.6], [1.1, 0], [4, 0]])
    model = StepModel(wall, BODY)
    # stance right before the wall, landing right after it
    r = model.evaluate(0.2, 1.0 - BODY.toe_m - 0.01, 1.1 + BODY.heel_m + 0.01)
    assert not r.legal and r.reason == SWING_COLLISION


def test_adjustment_is_bounded():
    wall = GroundProfile([[-3, 0], [1.0, 0], [1.0, 0.6], [1.1, 0.6], [1.1, 0], [4, 0]])
    for max_iterations, move_m in [(0, 0.03), (3, 0.03), (40, 0.001)]:
        swing = SwingParams(max_iterations=max_iterations, move_m=move_m)
        model = StepModel(wall, BODY, step=StepParams(swing=swing))
        r = model.evaluate(0.2, 0.77, 1.16)
        # a riser between the feet gives two starts (above the ends, then above M)
        assert not r.legal and r.swing_iterations <= 2 * max_iterations


def test_random_terrains_swings_collision_free_when_legal():
    rng = np.random.default_rng(2026)
    total_legal = 0
    for _ in range(8):
        model = StepModel(random_polyline(rng), BODY)
        n = 1500
        stance = rng.uniform(-0.5, 5.0, n)
        lift = stance - rng.uniform(0.0, 0.9, n)
        land = stance + rng.uniform(0.15, 0.9, n)
        batch = model.evaluate_many(lift, stance, land)
        assert (batch.swing_iterations <= model.step.swing.max_iterations + 1).all()
        legal = np.nonzero(batch.legal)[0]
        total_legal += legal.size
        legal = rng.choice(legal, size=min(legal.size, 200), replace=False)
        if legal.size:
            assert np.isfinite(batch.energy_j_per_kg[legal]).all() and (batch.energy_j_per_kg[legal] > 0).all()
            pen = dense_penetration_m(model, lift[legal], stance[legal], land[legal],
                                      batch.control_points_sz[legal], samples=300)
            assert pen.max() <= 1e-3
    assert total_legal > 300


@pytest.mark.parametrize("field,value", [("move_m", 0.0), ("samples", 2), ("max_iterations", -1),
                                         ("lift_m", float("inf")), ("start_above_ground", "yes")])
def test_swing_params_reject_bad_values(field, value):
    with pytest.raises(ValueError, match=field):
        SwingParams(**{field: value})


def test_thin_spike_between_samples_is_caught_by_swept_paths():
    # a spike 3 mm wide, 6 cm high, under a low swing: samples alone could step over it
    spike = GroundProfile([[-3, 0], [0.0, 0], [0.0015, 0.06], [0.003, 0], [3, 0]])
    base = StepParams()
    coarse = dataclasses.replace(base, swing=dataclasses.replace(base.swing, samples=4, start_above_ground=False))
    model = StepModel(spike, BODY, step=coarse)
    r = model.evaluate(-0.5, -0.25, 0.3)
    assert r.legal, r.reason_text
    pen = dense_penetration_m(model, [-0.5], [-0.25], [0.3], r.control_points_sz[None])
    assert pen.max() <= 1e-3


def _random_triples(rng: np.random.Generator, s_end_m: float, n: int):
    stance = rng.uniform(0.3, s_end_m - 1.0, n)
    return stance - rng.uniform(0.0, 0.9, n), stance, stance + rng.uniform(0.25, 0.95, n)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_compiled_swing_matches_the_numpy_reference_on_random_steps(seed):
    """footfall/core/swing_jit.py against the numpy loop of swing.py, on seeded random terrains
    and the stair/slope scenarios: the same legality and reasons, the same numbers to rounding."""
    from footfall.terrain.pieces import random_terrain
    from footfall.terrain.spec import load_terrain

    rng = np.random.default_rng(seed)
    profiles = [GroundProfile(random_terrain(rng, length_m=6.0)) for _ in range(2)]
    profiles.append(load_terrain(["upstairs", "fig10a", "downstairs"][seed]).profile)
    swung = 0
    for profile in profiles:
        lift, stance, land = _random_triples(rng, float(profile.vertices_sz[-1, 0]), 300)
        fast = StepModel(profile, BODY, compiled=True).evaluate_many(lift, stance, land)
        ref = StepModel(profile, BODY, compiled=False).evaluate_many(lift, stance, land)
        np.testing.assert_array_equal(fast.legal, ref.legal)
        np.testing.assert_array_equal(fast.reason, ref.reason)
        np.testing.assert_array_equal(fast.swing_iterations, ref.swing_iterations)
        ok = ref.legal
        swung += int((ref.swing_iterations[ok] > 0).sum()) + int((ref.reason == SWING_COLLISION).sum())
        for name in ("energy_j_per_kg", "control_points_sz", "swing_knee_max_rad"):
            np.testing.assert_allclose(getattr(fast, name)[ok], getattr(ref, name)[ok], rtol=0, atol=1e-9)
        assert np.isnan(fast.control_points_sz[~ok]).all() and np.isinf(fast.energy_j_per_kg[~ok]).all()
    assert swung > 20          # the adjustment loop itself was exercised, not only the start


def test_compiled_swing_matches_the_reference_rows_directly():
    """adjust_swing itself, compiled against numpy, with hip/knee angles and reach per sample."""
    from footfall.core.keyframes import key_pelvis_sz
    from footfall.core.swing import adjust_swing

    profile = GroundProfile(np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 0.15], [1.3, 0.15], [1.3, 0.3], [3.0, 0.3]]))
    ground = GroundQuery(profile.vertices_sz)
    rng = np.random.default_rng(7)
    model = StepModel(profile, BODY)
    lift, stance, land = _random_triples(rng, 3.0, 200)
    batch = model.evaluate_many(lift, stance, land)
    go = np.nonzero(batch.legal | (batch.reason == SWING_COLLISION))[0]     # rows that reached the swing
    _, z, pitch = model.support(np.stack([lift, stance, land]))
    h = BODY.ankle_height_m
    p0 = np.stack([lift, z[0] + h], axis=-1)[go]
    p1 = np.stack([stance, z[1] + h], axis=-1)[go]
    p3 = np.stack([land, z[2] + h], axis=-1)[go]
    pelvis, _ = key_pelvis_sz(p0, p1, p3, body=BODY, reach_fraction=StepParams().reach_fraction,
                              heel_strike_fraction=StepParams().heel_strike_fraction,
                              toe_off_fraction=StepParams().toe_off_fraction)
    args = (p0, p3, pelvis[:, :3], np.stack([pitch[0, go], pitch[2, go]], axis=-1))
    # two adjustments at most: some swings run out of iterations, others finish (both paths)
    kw = dict(k1_s_m=p1[:, 0], ground=ground, body=BODY, params=SwingParams(max_iterations=2))
    a, b = adjust_swing(*args, compiled=True, **kw), adjust_swing(*args, compiled=False, **kw)
    assert go.size > 30 and 0 < b.collision_free.sum() < go.size and (b.iterations > 0).any()
    np.testing.assert_array_equal(a.collision_free, b.collision_free)
    np.testing.assert_array_equal(a.iterations, b.iterations)
    np.testing.assert_array_equal(a.reachable, b.reachable)
    np.testing.assert_allclose(a.control_points_sz, b.control_points_sz, rtol=0, atol=1e-9)
    np.testing.assert_allclose(a.hip_rad, b.hip_rad, rtol=0, atol=1e-9)     # NaN where not free, both
    np.testing.assert_allclose(a.knee_rad, b.knee_rad, rtol=0, atol=1e-9)
