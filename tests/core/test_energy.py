"""Energy model, Eq. 1-5 (reconstruction.md §2), and Fig. 2 on flat ground."""

import dataclasses
import math

import numpy as np
import pytest

from footfall.core.body import Body
from footfall.core.energy import (
    EnergyParams,
    efficiency_curve,
    efficiency_m_kg_per_j,
    horizontal_energy_j_per_kg,
    internal_energy_j_per_kg,
    step_energy_j_per_kg,
    vertical_energy_j_per_kg,
)


def test_eq1_matches_ralston_per_step_table():
    # reconstruction.md §2.6: per-step E_h at n = 120 is 1.25, 1.97, 3.17 J/kg at 0.3, 0.6, 0.9 m
    e = horizontal_energy_j_per_kg([0.30, 0.60, 0.90], params=EnergyParams())
    np.testing.assert_allclose(e, [1.25, 1.97, 3.17], atol=0.006)


def test_eq1_alone_peaks_at_ralston_optimal_speed():
    params = EnergyParams()
    s = np.linspace(0.3, 0.9, 6001)
    eff = s / horizontal_energy_j_per_kg(s, params=params)
    s_star = math.sqrt(29.0 / 0.0053) / params.cadence_steps_per_min
    assert s[np.argmax(eff)] == pytest.approx(s_star, abs=2e-4)
    assert eff.max() == pytest.approx(0.305, abs=0.001)


def test_eq2_zero_downhill_parabola_uphill_and_clamped():
    params = EnergyParams()
    assert (vertical_energy_j_per_kg([-0.3, -0.01, 0.0], params=params) == 0.0).all()
    # E_v(17 cm) = 69.4 cal/kg/min, per step at n = 120
    assert vertical_energy_j_per_kg(0.17, params=params) == pytest.approx(69.4 * 4.184 / 120, rel=1e-3)
    h = np.linspace(0.0, 0.39, 400)
    ev = vertical_energy_j_per_kg(h, params=params)
    assert (np.diff(ev) >= -1e-12).all(), "a higher rise never costs less"
    assert params.peak_rise_m == pytest.approx(0.1983, abs=1e-3)
    free = dataclasses.replace(params, clamp_rise_at_peak=False)
    assert vertical_energy_j_per_kg(0.30, params=free) < vertical_energy_j_per_kg(0.30, params=params)


def test_eq3_and_eq4_are_linear_in_their_weights():
    rng = np.random.default_rng(3)
    s, h = rng.uniform(0.3, 0.9, 50), rng.uniform(-0.2, 0.35, 50)
    hip, knee = rng.uniform(0, 3, 50), rng.uniform(0, 5, 50)
    base = EnergyParams()
    parts = [horizontal_energy_j_per_kg(s, params=base), vertical_energy_j_per_kg(h, params=base),
             internal_energy_j_per_kg(hip, knee, params=base)]
    np.testing.assert_allclose(parts[2], 0.100 * hip + 0.0465 * knee)
    for alpha, beta, gamma in [(1, 1, 1), (0.75, 2.0, 0.0), (0.0, 0.0, 3.0)]:
        p = dataclasses.replace(base, alpha=alpha, beta=beta, gamma=gamma)
        expected = alpha * parts[0] + beta * parts[1] + gamma * parts[2]
        np.testing.assert_allclose(step_energy_j_per_kg(s, h, hip, knee, params=p), expected)


def test_eq5_plan_efficiency():
    assert efficiency_m_kg_per_j([0.6, 0.6], [2.0, 2.0]) == pytest.approx(0.3)
    assert efficiency_m_kg_per_j([], []) == 0.0


def test_fig2_peak_near_060_and_band():
    body = Body()
    params = EnergyParams()
    levels = np.linspace(0.30, 0.90, 13)
    eff = efficiency_curve(levels, body, params=params)
    assert np.isfinite(eff).all(), "every lattice step is legal on flat ground"
    assert (eff >= 0.2).all() and (eff <= 0.4).all()
    fine = np.linspace(0.30, 0.90, 61)
    eff_fine = efficiency_curve(fine, body, params=params)
    assert abs(fine[np.nanargmax(eff_fine)] - 0.60) <= 0.05
    # the internal energy of the key frames is in there: less efficient than Eq. 1 alone
    assert (eff_fine < fine / horizontal_energy_j_per_kg(fine, params=params)).all()


def test_fig2_holds_for_a_scaled_body():
    eff = efficiency_curve(np.linspace(0.30, 0.90, 13), Body.scaled(1.9), params=EnergyParams())
    assert np.isfinite(eff).all() and (eff >= 0.2).all() and (eff <= 0.4).all()


@pytest.mark.parametrize("field,value", [("alpha", float("nan")), ("cadence_steps_per_min", 0.0),
                                         ("c_calf_j_per_kg_rad", -1.0), ("beta", "1"),
                                         ("clamp_rise_at_peak", 1)])
def test_params_reject_bad_values_naming_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        EnergyParams(**{field: value})
