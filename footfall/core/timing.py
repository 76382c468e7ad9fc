"""Phase timing of a step: the reconstructed Table 1 (paper §5.3; reconstruction.md §6).

A step runs K1 -> K2 (T1, terminal swing), K2 -> K3 (T2, double support) and K3 -> K1' (T3,
initial swing of the other leg).  Each phase is a fixed fraction of the step time (paper §5.3:
"assigning each phase an appropriate timing (percentage of the overall time in a cycle)"),
taken from the flat row and blended toward the stairs-up or stairs-down row by the step's height
change, ``w = min(1, |rise| / full_rise_m)`` (reconstruction §6, "Suggested use").  The step time
itself stretches on the way up and shrinks on the way down by the same weight.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, slots=True, kw_only=True)
class TimingRow:
    """Fractions of one step (sum 1) and the step-time factor of one ground condition."""

    t1: float
    t2: float
    t3: float
    step_time_factor: float = 1.0

    def __post_init__(self) -> None:
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f"timing.{field.name} must be a finite number, got {value!r}")
            if value <= 0:
                raise ValueError(f"timing.{field.name} must be > 0, got {value!r}")
        if abs(self.t1 + self.t2 + self.t3 - 1.0) > 1e-6:
            raise ValueError(f"timing row fractions must sum to 1, got {self.t1 + self.t2 + self.t3:.6f}")

    def as_array(self) -> np.ndarray:
        return np.array([self.t1, self.t2, self.t3])


FLAT = TimingRow(t1=0.54, t2=0.20, t3=0.26)
UP = TimingRow(t1=0.45, t2=0.32, t3=0.23, step_time_factor=1.15)
DOWN = TimingRow(t1=0.49, t2=0.27, t3=0.24, step_time_factor=0.95)


@dataclass(frozen=True, slots=True, kw_only=True)
class TimingTable:
    """The three rows of Table 1 and the rise at which the up/down rows apply in full (m)."""

    step_time_s: float = 0.5            # about 120 steps/min, the cadence of Eq. 1
    flat: TimingRow = FLAT
    up: TimingRow = UP
    down: TimingRow = DOWN
    full_rise_m: float = 0.17           # a typical stair riser

    def __post_init__(self) -> None:
        for name in ("step_time_s", "full_rise_m"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
                raise ValueError(f"timing.{name} must be a positive number, got {value!r}")

    def phase_durations_s(self, rise_m: object) -> np.ndarray:
        """Durations (s) of T1, T2, T3 for steps with height change ``rise_m`` (n,): (n, 3)."""
        rise = np.asarray(rise_m, dtype=np.float64)
        w = np.minimum(1.0, np.abs(rise) / self.full_rise_m)[..., None]
        flat = self.flat.as_array()
        other = np.where(rise[..., None] > 0, self.up.as_array(), self.down.as_array())
        factor = np.where(rise > 0, self.up.step_time_factor, self.down.step_time_factor)[..., None]
        fractions = flat + w * (other - flat)
        step_time = self.step_time_s * (1.0 + w * (factor - 1.0))
        return fractions * step_time
