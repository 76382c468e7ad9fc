"""The step model's and the exact search's fast paths against their references.

- support(): the compiled loop (swing_jit.support_rows) against the numpy code, bit for bit;
- the swing leg's Eq. 3 rotations and limits from its turning points (step_jit._swing_leg)
  against every sample's angles summed one by one (_swing_leg_direct);
- the compiled DP pass (search_exact_jit.best_path_flat) against the numpy pass it replaced;
- the exact search's flat state store against the per-entry cache of search_space, and its
  compiled options of many stances against StepTable.options;
- the lazy exact search against the eager one and enumeration on seeded random terrains, and
  its key-frame bound below the model's energy.
"""

import math
import pathlib

import numpy as np
import pytest

from footfall.core.body import Body
from footfall.core.legality import DROP_TOO_DEEP, RISE_TOO_HIGH, TOO_SHORT, StepModel, StepParams, step_geo
from footfall.core.plan import PlannerConfig
from footfall.core.profile import GroundProfile
from footfall.core.search import StepTable, enumerate_horizon, plan_horizon, to_um
from footfall.core.search_exact import Graph, Layer, build_graph, dinkelbach
from footfall.core.search_exact_jit import best_path_flat
from footfall.core.search_exact_store import options_many, store_of
from footfall.core.search_lazy import keyframe_energy_bound
from footfall.core.search_space import legal_options
from footfall.terrain.pieces import random_terrain
from footfall.terrain.spec import load_terrain

BODY = Body()
TERRAINS = pathlib.Path(__file__).resolve().parents[2] / "config" / "terrains"
SCENARIOS = ("flat", "upstairs", "uphill", "downstairs", "downhill", "fig10a", "fig10b", "fig11_obstacle",
             "wall_60cm", "gap_wide")


def _profiles(rng, count):
    out = [load_terrain(TERRAINS / f"{name}.yaml").profile for name in SCENARIOS]
    return out + [GroundProfile(random_terrain(rng, length_m=6.0)) for _ in range(count)]


def test_compiled_support_is_the_numpy_support_bit_for_bit():
    rng = np.random.default_rng(5)
    for profile in _profiles(rng, 8):
        lo, hi = profile.s_min_m - 1.0, profile.s_max_m + 1.0
        s = np.concatenate([rng.uniform(lo, hi, 4000), np.round(rng.uniform(lo, hi, 2000), 6),
                            [np.nan, np.inf, -np.inf, lo - 5.0, hi + 5.0]])
        fast = StepModel(profile, BODY).support(s.reshape(2, -1) if s.size % 2 == 0 else s)
        ref = StepModel(profile, BODY, compiled=False).support(s.reshape(2, -1) if s.size % 2 == 0 else s)
        np.testing.assert_array_equal(fast[0], ref[0])
        np.testing.assert_array_equal(fast[1], ref[1])       # NaN where unsupported, in both
        np.testing.assert_array_equal(fast[2], ref[2])
        assert fast[0].any() and not fast[0].all()


def _random_swing(rng, n_t, jumpy):
    """Poses (16, T + 2) as swing_jit._poses leaves them and key-frame angles for the swing leg."""
    from footfall.core.swing_jit import _leg_angles

    l1, l2 = BODY.thigh_m, BODY.shank_m
    p = np.zeros((16, n_t + 2))
    hip_s = np.cumsum(rng.uniform(0.0, 0.06, n_t + 2))
    hip_z = 0.9 + rng.normal(0.0, 0.01, n_t + 2)
    # the ankle swings forward under the hip and lifts, or (jumpy) wanders far from it
    ankle_s = hip_s + np.linspace(-0.35, 0.35, n_t + 2) + (rng.normal(0.0, 0.3, n_t + 2) if jumpy else 0.0)
    ankle_z = 0.1 + 0.15 * np.sin(np.linspace(0.0, math.pi, n_t + 2)) + rng.normal(0.0, 0.02, n_t + 2)
    if jumpy:
        ankle_z[rng.integers(1, n_t + 1)] = hip_z.max() + 0.2    # above the hip: past 90 degrees
    p[0], p[1], p[8], p[9] = ankle_s, ankle_z, hip_s, hip_z
    for j in range(n_t + 2):
        ds, dz = ankle_s[j] - hip_s[j], hip_z[j] - ankle_z[j]
        _, _, d_raw, sin_h, cos_h, q = _leg_angles(ds, dz, l1, l2)
        p[12, j] = 1.0 if d_raw <= l1 + l2 + 1e-9 else 0.0
        p[13, j], p[14, j], p[15, j] = sin_h, cos_h, q
    hip, knee, sin_k, cos_k, q_k = (np.zeros(7) for _ in range(5))
    for k, j in ((4, 0), (5, n_t + 1), (6, n_t + 1)):
        ds, dz = ankle_s[j] - hip_s[j] + (0.01 if k == 6 else 0.0), hip_z[j] - ankle_z[j]
        hip[k], knee[k], _, sin_k[k], cos_k[k], q_k[k] = _leg_angles(ds, dz, l1, l2)
    return p, hip, knee, sin_k, cos_k, q_k


@pytest.mark.parametrize("jumpy", [False, True])
def test_swing_leg_from_turning_points_equals_every_sample_summed(jumpy):
    from footfall.core.step_jit import _swing_leg, _swing_leg_direct

    rng = np.random.default_rng(17 + jumpy)
    geo = step_geo(BODY, StepParams())
    wide = geo.copy()
    wide[8:12] = [-4.0, 4.0, -1.0, 4.0]        # joint limits that never bind: compare the sums
    n_t = 16
    for trial in range(300):
        p, hip, knee, sin_k, cos_k, q_k = _random_swing(rng, n_t, jumpy)
        for g in (geo, wide):
            fast = _swing_leg(p.copy(), n_t, hip, knee, sin_k, cos_k, q_k, g, BODY.thigh_m, BODY.shank_m)
            ref = _swing_leg_direct(p.copy(), n_t, hip, knee, g, BODY.thigh_m, BODY.shank_m)
            assert fast[0] == ref[0], trial
            np.testing.assert_allclose(fast[1:], ref[1:], rtol=0, atol=1e-12, err_msg=str(trial))


def _numpy_best_path(graph, weights):
    """The numpy pass that search_exact.best_path ran before search_exact_jit (the reference)."""
    value = np.zeros(1)
    back = []
    best_v, best_at = -np.inf, None
    last = graph.horizon - 1
    for i, layer in enumerate(graph.layers):
        ev = value[layer.src] + weights[i]
        final = layer.terminal if i < last else np.ones(len(ev), dtype=bool)
        if final.any():
            j = int(np.flatnonzero(final)[np.argmax(ev[final])])
            if ev[j] > best_v:
                best_v, best_at = float(ev[j]), (i, j)
        if i == last or len(layer.starts) == 0:
            break
        grouped = ev[layer.order]
        seg_max = np.maximum.reduceat(grouped, layer.starts)
        counts = np.diff(np.append(layer.starts, len(grouped)))
        hit = np.flatnonzero(grouped == np.repeat(seg_max, counts))
        group = np.searchsorted(layer.starts, hit, side="right") - 1
        firsts = hit[np.concatenate([[True], group[1:] != group[:-1]])]
        back.append(layer.order[firsts])
        value = seg_max
    if best_at is None:
        return None
    i, j = best_at
    rows = [j]
    for k in range(i, 0, -1):
        j = int(back[k - 1][graph.layers[k].src[j]])
        rows.append(j)
    return best_v, rows[::-1]


def _random_graph(rng, horizon):
    layers, states = [], 1
    for depth in range(horizon):
        n = int(rng.integers(1, 40))
        src = np.sort(rng.integers(0, states, n))
        terminal = rng.random(n) < 0.15
        nxt = int(rng.integers(1, 12))
        dest = np.where(terminal, -1, rng.integers(0, nxt, n))
        live = np.flatnonzero(dest >= 0)
        order = live[np.argsort(dest[live], kind="stable")]
        used = np.unique(dest[live])
        remap = np.full(nxt, -1)
        remap[used] = np.arange(len(used))
        dest = np.where(dest >= 0, remap[np.maximum(dest, 0)], -1)
        starts = np.searchsorted(dest[order], np.arange(len(used)))
        layers.append(Layer(src=src, land_um=rng.integers(0, 10**6, n), gain_m=rng.uniform(0.3, 0.9, n),
                            energy=rng.uniform(1.0, 3.0, n), terminal=terminal, dest=dest, order=order,
                            starts=starts, next_a_um=np.zeros(len(used), np.int64),
                            next_b_um=np.zeros(len(used), np.int64)))
        states = len(used)
        if states == 0:
            break
    return Graph(layers=tuple(layers), horizon=horizon, depth=len(layers), has_final=True, first_reasons=())


def test_compiled_dp_pass_equals_the_numpy_pass_ties_included():
    from footfall.core.search_exact import best_path

    rng = np.random.default_rng(23)
    for trial in range(400):
        graph = _random_graph(rng, int(rng.integers(1, 5)))
        # small integer weights make ties common; -inf marks illegal steps
        weights = [np.where(rng.random(len(l.src)) < 0.1, -np.inf, rng.integers(-3, 4, len(l.src)).astype(float))
                   for l in graph.layers]
        assert best_path(graph, weights) == _numpy_best_path(graph, weights), trial
    # the kernel reports "nothing final" as row -1
    one = np.zeros(1, dtype=np.int64)
    assert best_path_flat(one, np.zeros(1), np.zeros(1, dtype=bool), np.full(1, -1), np.array([0, 1]),
                          np.array([0, 1, 1]), np.zeros(1), one.copy())[1] == -1



def test_compiled_dinkelbach_equals_the_python_iterations():
    """search_exact_jit.dinkelbach_loop against the Python loop it replaced: the same
    (efficiency, landings, iterations) bit for bit, from any start, with illegal (inf/NaN)
    steps, exact ties (energies on a coarse grid) and graphs where nothing is final."""
    from footfall.core.search_exact import _dinkelbach_flat_py, _Flat, dinkelbach_flat

    rng = np.random.default_rng(31)
    nones = 0
    for trial in range(400):
        flat = _Flat(_random_graph(rng, int(rng.integers(1, 5))))
        n = len(flat.src)
        energy = rng.integers(2, 7, n) / 2.0 if trial % 2 else rng.uniform(1.0, 3.0, n)
        energy = np.where(rng.random(n) < 0.15, np.inf, energy)
        energy = np.where(rng.random(n) < 0.05, np.nan, energy)
        if trial % 7 == 0:
            flat.final[:] = False
        for lam0 in (0.0, float(rng.uniform(0.0, 1.0)), 5.0):
            got = dinkelbach_flat(flat, energy, lam0=lam0)
            assert got == _dinkelbach_flat_py(flat, energy, lam0=lam0), (trial, lam0)
            nones += got is None
    assert 0 < nones < 400

def test_store_rows_equal_the_per_entry_cache():
    rng = np.random.default_rng(29)
    profile = GroundProfile(random_terrain(rng, length_m=6.0))
    model = StepModel(profile, BODY)
    config = PlannerConfig(kind="exact", horizon=3)
    table = StepTable(model, config, goal_s_m=5.0, span_s_m=(0.0, 6.0))
    start = int(to_um(0.5))
    graph = build_graph(table, start, start, 3)
    a = np.array([start], dtype=np.int64)
    b = a.copy()
    for layer in graph.layers:
        src, land, energy = legal_options(table.complete_entries(a, b))
        np.testing.assert_array_equal(layer.src, src)
        np.testing.assert_array_equal(layer.land_um, land)
        np.testing.assert_array_equal(layer.energy, energy)
        a, b = layer.next_a_um, layer.next_b_um
    assert store_of(table).rows > 0


@pytest.mark.parametrize("levels", [13, 7])
def test_compiled_options_of_many_stances_equal_the_table_options(levels):
    rng = np.random.default_rng(41 + levels)
    with_candidates = 0
    for profile in _profiles(rng, 3):
        model = StepModel(profile, BODY)
        config = PlannerConfig(kind="exact", horizon=4, levels=levels)
        lo, hi = profile.s_min_m, profile.s_max_m
        table = StepTable(model, config, goal_s_m=hi - 0.5, span_s_m=(lo, hi))
        stances = np.unique(rng.integers(int(to_um(lo)), int(to_um(hi)), 300))
        flat, counts = options_many(table, stances)
        expected = [table.options(int(b)) for b in stances]
        np.testing.assert_array_equal(counts, [len(e) for e in expected])
        np.testing.assert_array_equal(flat, np.concatenate(expected))
        with_candidates += len(table.candidates_um) > 0
    assert with_candidates >= 5        # the terrain-aware candidates are exercised


@pytest.mark.parametrize("seed", [0, 1])
def test_lazy_exact_equals_eager_and_enumeration_on_random_terrains(seed):
    rng = np.random.default_rng(100 + seed)
    profile = GroundProfile(random_terrain(rng, length_m=7.0))
    model = StepModel(profile, BODY)
    config = PlannerConfig(kind="exact", horizon=3)
    goal = float(profile.s_max_m) - 0.5
    span = (-0.5, goal + 1.0)
    lazy = StepTable(model, config, goal_s_m=goal, span_s_m=span, lazy_exact=True)
    eager = StepTable(model, config, goal_s_m=goal, span_s_m=span, lazy_exact=False)
    lift = stance = int(to_um(0.3))
    calls = 0
    while stance < lazy.goal_um and calls < 12:
        a = plan_horizon(lazy, lift_off_um=lift, stance_um=stance, horizon=3, kind="exact")
        b = plan_horizon(eager, lift_off_um=lift, stance_um=stance, horizon=3, kind="exact")
        assert a.feasible == b.feasible
        if not a.feasible:
            break
        assert "lazy_rounds" in a.work
        assert a.efficiency_m_kg_per_j == pytest.approx(b.efficiency_m_kg_per_j, abs=1e-9)
        if calls % 4 == 0:
            best = enumerate_horizon(eager, lift_off_um=lift, stance_um=stance, horizon=3)
            assert a.efficiency_m_kg_per_j == pytest.approx(best[0], abs=1e-9)
        lift, stance = stance, a.landings_um[0]
        calls += 1
    assert calls >= 3
    assert lazy.triples_evaluated < eager.triples_evaluated
    assert lazy.lazy_exact             # the bound held on every evaluated step


def test_keyframe_bound_is_below_the_model_energy_on_random_steps():
    rng = np.random.default_rng(31)
    cheap_total = cheap_inf = 0
    for profile in _profiles(rng, 4):
        model = StepModel(profile, BODY)
        lo = float(profile.s_min_m) + 1.0
        stance = np.round(rng.uniform(lo, float(profile.s_max_m) - 1.0, 3000), 6)
        land = np.round(stance + rng.uniform(0.15, 0.95, 3000), 6)
        lift = np.round(stance - rng.uniform(0.0, 0.95, 3000), 6)
        a, b, c = to_um(lift), to_um(stance), to_um(land)
        batch = model.evaluate_many(a / 1e6, b / 1e6, c / 1e6)
        bound = keyframe_energy_bound(model, a, b, c)
        ok = batch.legal
        assert (bound[ok] <= batch.energy_j_per_kg[ok] * (1 + 1e-12)).all()
        assert np.isinf(bound[batch.reason == 2]).all()      # lift-off unsupported: certainly illegal
        # the cheap tests' clear failures (too short, rise too high, drop too deep) are +inf too
        cheap = np.isin(batch.reason, [TOO_SHORT, RISE_TOO_HIGH, DROP_TOO_DEEP])
        cheap_total += int(cheap.sum())
        cheap_inf += int(np.isinf(bound[cheap]).sum())
    assert cheap_total > 100 and cheap_inf >= 0.99 * cheap_total


def test_dinkelbach_on_the_store_graph_matches_a_fresh_table():
    """Whatever order the store was filled in (a walk's calls), the graph and its optimum are the same."""
    spec = load_terrain(TERRAINS / "fig10a.yaml")
    model = StepModel(spec.profile, BODY)
    config = PlannerConfig(kind="exact", horizon=3)
    span = (spec.start_s_m - 1.0, spec.goal_s_m + 1.0)
    warm = StepTable(model, config, goal_s_m=spec.goal_s_m, span_s_m=span)
    start = int(to_um(spec.start_s_m))
    first = plan_horizon(warm, lift_off_um=start, stance_um=start, horizon=3, kind="exact")
    lift, stance = start, first.landings_um[0]
    again = dinkelbach(build_graph(warm, lift, stance, 3))
    fresh = dinkelbach(build_graph(StepTable(model, config, goal_s_m=spec.goal_s_m, span_s_m=span), lift, stance, 3))
    assert again == fresh


@pytest.mark.parametrize("name", SCENARIOS)
def test_compiled_step_model_equals_the_numpy_reference_on_every_scenario(name):
    """Lattice steps (what the searches ask) from stances all along each scenario: every reason
    and iteration count identical, every number equal to rounding."""
    spec = load_terrain(TERRAINS / f"{name}.yaml")
    levels = PlannerConfig().step_levels_m()
    rng = np.random.default_rng(41)
    stance = np.round(rng.uniform(spec.start_s_m, spec.goal_s_m, 40), 6)
    lift = np.round(stance - rng.choice(np.concatenate([[0.0], levels]), 40), 6)
    b = np.repeat(stance, len(levels))
    a = np.repeat(lift, len(levels))
    c = np.round(b + np.tile(levels, len(stance)), 6)
    fast = StepModel(spec.profile, BODY).evaluate_many(a, b, c)
    ref = StepModel(spec.profile, BODY, compiled=False).evaluate_many(a, b, c)
    np.testing.assert_array_equal(fast.reason, ref.reason)
    np.testing.assert_array_equal(fast.swing_iterations, ref.swing_iterations)
    for field in ("energy_j_per_kg", "control_points_sz", "swing_knee_max_rad", "rise_m", "landing_z_m",
                  "landing_pitch_rad", "stance_z_m"):
        np.testing.assert_allclose(getattr(fast, field), getattr(ref, field), rtol=0, atol=1e-9,
                                   equal_nan=True, err_msg=field)
    if name not in ("wall_60cm", "gap_wide"):
        assert fast.legal.any()
