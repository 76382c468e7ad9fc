"""The humanoid body: H-Anim LOA 1 lower body, segment lengths, mass fractions, joint limits.

Defaults are the H-Anim default figure / Winter's anthropometry for a 1.75 m adult
(reconstruction.md §8, §9): thigh 0.43 m, shank 0.43 m, ankle height 0.07 m, foot 0.265 m with
the ankle 0.045 m from the heel, hip joints 0.19 m apart.

Angle conventions (sagittal plane, s forward along the path, z up; see docs/conventions.md):
hip flexion is the thigh's angle from the downward vertical, + forward; knee flexion >= 0,
0 = straight; ankle angle = foot pitch - shank angle, + dorsiflexion (toe up); toe angle = the
toes' pitch - the foot's pitch, + toes bent up (the push-off rolls the foot about its ball).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

REFERENCE_HEIGHT_M = 1.75

# H-Anim LOA 1 lower-body joints in skeleton order (HumanoidRoot is the pelvis pose itself).
JOINT_NAMES: tuple[str, ...] = (
    "sacroiliac", "l_hip", "l_knee", "l_ankle", "r_hip", "r_knee", "r_ankle",
)

_LENGTH_FIELDS = ("thigh_m", "shank_m", "ankle_height_m", "heel_m", "ball_m", "toe_m", "hip_width_m")

# The toe joint of each foot (H-Anim 2.0 adds it to LOA 1; the gait publishes it beside JOINT_NAMES).
TOE_JOINT_NAMES: tuple[str, ...] = ("l_metatarsophalangeal", "r_metatarsophalangeal")


@dataclass(frozen=True, slots=True, kw_only=True)
class Body:
    """Segment lengths (m), mass fractions (of body mass) and joint limits (rad, rad/s)."""

    height_m: float = REFERENCE_HEIGHT_M
    thigh_m: float = 0.43
    shank_m: float = 0.43
    ankle_height_m: float = 0.07
    heel_m: float = 0.045          # ankle to heel, horizontal, along the sole
    ball_m: float = 0.15           # ankle to the ball of the foot (the toe joint), along the sole
    toe_m: float = 0.22            # ankle to toe tip, horizontal, along the sole
    hip_width_m: float = 0.19      # distance between the two hip joint centres
    thigh_mass_fraction: float = 0.100
    shank_mass_fraction: float = 0.0465
    foot_mass_fraction: float = 0.0145
    hip_min_rad: float = math.radians(-30.0)
    hip_max_rad: float = math.radians(100.0)
    knee_min_rad: float = 0.0
    knee_max_rad: float = math.radians(120.0)
    ankle_min_rad: float = math.radians(-40.0)
    ankle_max_rad: float = math.radians(25.0)
    toe_min_rad: float = math.radians(-30.0)
    toe_max_rad: float = math.radians(70.0)   # toes bent up (extension) as the heel rises
    joint_speed_max_rad_s: float = 15.0

    def __post_init__(self) -> None:
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            if not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f"body.{field.name} must be a finite number, got {value!r}")
        for name in (*_LENGTH_FIELDS, "height_m", "joint_speed_max_rad_s"):
            if getattr(self, name) <= 0.0:
                raise ValueError(f"body.{name} must be > 0, got {getattr(self, name)!r}")
        if not self.ball_m < self.toe_m:
            raise ValueError(f"body.ball_m ({self.ball_m!r}) must be < body.toe_m ({self.toe_m!r})")
        for joint in ("hip", "knee", "ankle", "toe"):
            lo, hi = getattr(self, f"{joint}_min_rad"), getattr(self, f"{joint}_max_rad")
            if not lo < hi:
                raise ValueError(f"body.{joint}_min_rad must be < {joint}_max_rad")

    @property
    def leg_m(self) -> float:
        """Hip joint to ankle joint with the knee straight."""
        return self.thigh_m + self.shank_m

    @property
    def foot_m(self) -> float:
        """Sole length, heel to toe."""
        return self.heel_m + self.toe_m

    @classmethod
    def scaled(cls, height_m: float, **overrides: float) -> "Body":
        """The default body scaled to ``height_m``; ``overrides`` replace single fields after."""
        if not (isinstance(height_m, (int, float)) and math.isfinite(height_m) and height_m > 0):
            raise ValueError(f"body.height_m must be a positive number, got {height_m!r}")
        k = height_m / REFERENCE_HEIGHT_M
        base = cls()
        lengths = {name: getattr(base, name) * k for name in _LENGTH_FIELDS}
        return dataclasses.replace(base, height_m=float(height_m), **{**lengths, **overrides})

    def as_dict(self) -> dict[str, float]:
        return {f.name: float(getattr(self, f.name)) for f in dataclasses.fields(self)}
