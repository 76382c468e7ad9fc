"""The walking energy model, Eq. 1-5 of the paper (reconstruction.md §2), in J/kg per step.

* Eq. 1 (horizontal): Ralston's energy-speed relation taken per step at a fixed cadence n,
  ``E_h = (29 + 0.0053 v^2) / n`` cal/kg with v = s.n in m/min.
* Eq. 2 (vertical): ``E_v = -0.18 h^2 + 7.14 h`` for a rise h in cm (0 when level or down),
  read as a rate in cal/kg/min and converted per step like Eq. 1.
* Eq. 3 (internal): ``E_i = c_thigh (hip rotation) + c_calf (knee rotation)``, rotation amounts
  in rad summed over both legs and the step's key frames (footfall/core/keyframes.py).
* Eq. 4: ``E = alpha E_h + beta E_v + gamma E_i``;  Eq. 5: ``eff = sum(s) / sum(E)``.

Every constant is an ``EnergyParams`` field so a config file can change it.  The paper's cm and
cal appear only inside these formulas.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from footfall.core.body import Body

J_PER_CAL = 4.184


@dataclass(frozen=True, slots=True, kw_only=True)
class EnergyParams:
    """Constants of Eq. 1-5.  Defaults: reconstruction.md §2 (n = 120 steps/min, k = 1, weights 1).

    ``alpha = 1`` keeps Ralston's physiology unscaled; Fig. 2's band (0.2-0.4 m.kg/J) then holds
    with the peak at 0.60 m (see docs/model.md for the calibration).
    """

    cadence_steps_per_min: float = 120.0      # n in Eq. 1, fixed (reconstruction §2.1)
    alpha: float = 1.0                        # Eq. 4 weight of E_h
    beta: float = 1.0                         # Eq. 4 weight of E_v
    gamma: float = 1.0                        # Eq. 4 weight of E_i
    ralston_rest_cal_per_kg_min: float = 29.0   # Eq. 1 constant term
    ralston_speed_cal_min_per_kg_m2: float = 0.0053   # Eq. 1 v^2 coefficient (v in m/min)
    rise_quadratic_per_cm2: float = -0.18     # Eq. 2, h in cm
    rise_linear_per_cm: float = 7.14          # Eq. 2, h in cm
    clamp_rise_at_peak: bool = True           # hold E_v at its maximum (19.8 cm) so it never falls
    c_thigh_j_per_kg_rad: float = 0.100       # Eq. 3, k * Winter's thigh mass fraction
    c_calf_j_per_kg_rad: float = 0.0465       # Eq. 3, k * Winter's shank mass fraction
    max_rise_m: float = 0.40                  # Eq. 2 domain: a rise at or above this is illegal

    def __post_init__(self) -> None:
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            if field.name == "clamp_rise_at_peak":
                if not isinstance(value, bool):
                    raise ValueError(f"energy.{field.name} must be true or false, got {value!r}")
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f"energy.{field.name} must be a finite number, got {value!r}")
        for name in ("cadence_steps_per_min", "max_rise_m"):
            if getattr(self, name) <= 0:
                raise ValueError(f"energy.{name} must be > 0, got {getattr(self, name)!r}")
        for name in ("alpha", "beta", "gamma", "c_thigh_j_per_kg_rad", "c_calf_j_per_kg_rad"):
            if getattr(self, name) < 0:
                raise ValueError(f"energy.{name} must be >= 0, got {getattr(self, name)!r}")

    @property
    def peak_rise_m(self) -> float:
        """Rise where the Eq. 2 parabola peaks (0.198 m for the defaults)."""
        if self.rise_quadratic_per_cm2 >= 0:
            return math.inf
        return -self.rise_linear_per_cm / (2.0 * self.rise_quadratic_per_cm2) / 100.0


def horizontal_energy_j_per_kg(step_length_m: object, *, params: EnergyParams) -> np.ndarray:
    """Eq. 1 per step: ``4.184 (29 + 0.0053 v^2) / n`` J/kg, v = s.n m/min.  Any shape -> same shape."""
    n = params.cadence_steps_per_min
    v = np.abs(np.asarray(step_length_m, dtype=np.float64)) * n
    rate = params.ralston_rest_cal_per_kg_min + params.ralston_speed_cal_min_per_kg_m2 * v * v
    return J_PER_CAL * rate / n


def vertical_energy_j_per_kg(rise_m: object, *, params: EnergyParams) -> np.ndarray:
    """Eq. 2 per step: ``4.184 (-0.18 h^2 + 7.14 h) / n`` J/kg for h = rise in cm; 0 for h <= 0.

    With ``clamp_rise_at_peak`` the rise is held at the parabola's peak so a higher rise never
    costs less; rises at or above ``max_rise_m`` are the legality test's business (still finite here).
    """
    h = np.asarray(rise_m, dtype=np.float64)
    if params.clamp_rise_at_peak:
        h = np.minimum(h, params.peak_rise_m)
    h_cm = np.maximum(h, 0.0) * 100.0
    rate = params.rise_quadratic_per_cm2 * h_cm * h_cm + params.rise_linear_per_cm * h_cm
    return J_PER_CAL * np.maximum(rate, 0.0) / params.cadence_steps_per_min


def internal_energy_j_per_kg(hip_rotation_rad: object, knee_rotation_rad: object, *,
                             params: EnergyParams) -> np.ndarray:
    """Eq. 3: ``c_thigh * hip rotation + c_calf * knee rotation`` (both legs summed, rad) in J/kg."""
    return (params.c_thigh_j_per_kg_rad * np.asarray(hip_rotation_rad, dtype=np.float64)
            + params.c_calf_j_per_kg_rad * np.asarray(knee_rotation_rad, dtype=np.float64))


def step_energy_j_per_kg(step_length_m: object, rise_m: object, hip_rotation_rad: object,
                         knee_rotation_rad: object, *, params: EnergyParams) -> np.ndarray:
    """Eq. 4: ``alpha E_h + beta E_v + gamma E_i`` per step, J/kg; broadcasts its inputs."""
    return (params.alpha * horizontal_energy_j_per_kg(step_length_m, params=params)
            + params.beta * vertical_energy_j_per_kg(rise_m, params=params)
            + params.gamma * internal_energy_j_per_kg(hip_rotation_rad, knee_rotation_rad, params=params))


def efficiency_m_kg_per_j(step_lengths_m: object, energies_j_per_kg: object) -> float:
    """Eq. 5 over a plan: ``sum(s) / sum(E)`` in m/(J/kg); 0 for an empty or zero-energy plan."""
    total = float(np.sum(energies_j_per_kg))
    return float(np.sum(step_lengths_m)) / total if total > 0 else 0.0


def efficiency_curve(step_lengths_m: object, body: Body, *, params: EnergyParams) -> np.ndarray:
    """Fig. 2: efficiency s/E (m.kg/J) of a steady step of each length on flat ground.

    ``step_lengths_m``: (k,) metres.  The step is the steady-state one (the swing foot leaves
    from one step length behind the stance foot), with the internal energy of the real key
    frames and swing of ``footfall.core.legality.StepModel``.  Returns (k,) float64; NaN where
    the step is illegal for this body.
    """
    # Imported here: legality builds on this module (energy is its leaf).
    from footfall.core.legality import StepModel
    from footfall.core.profile import GroundProfile

    s = np.atleast_1d(np.asarray(step_lengths_m, dtype=np.float64))
    span = 2.0 * float(np.max(np.abs(s))) + 4.0
    model = StepModel(GroundProfile([[-span, 0.0], [span, 0.0]]), body, energy=params)
    batch = model.evaluate_many(-s, np.zeros_like(s), s)
    eff = s / batch.energy_j_per_kg
    return np.where(batch.legal, eff, np.nan)
