"""Is a step legal, and what does it cost?  The per-step model of the footstep planner (paper §4-5).

A step moves the swing foot from its previous placement ``lift_off_s_m`` past the stance foot
at ``stance_s_m`` to ``landing_s_m`` (ankle positions along the path; the first step of a walk
has lift_off == stance).  It is legal when (issue 2, "The model"):

1. all three placements are supported: the whole sole on one flat-enough part of the profile
   (``support``);
2. the landing is ahead of the stance foot by at least ``min_step_m``, the lift-off not ahead of it;
3. the rise is below 0.40 m (Eq. 2's domain) and ``max_rise_m``, the drop below ``max_drop_m``;
4. both legs reach their ankles within the Body's joint limits at the key frames
   (footfall/core/keyframes.py), the flat stance foot within the ankle limits;
5. neither shank enters the ground at a key frame;
6. a collision-free swing exists (footfall/core/swing.py) and stays within the swing leg's reach
   and joint limits.

Everything is vectorised over steps (``evaluate_many``); the swing, the costly part, runs only
for the steps that pass 1-5.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from footfall.core import keyframes as kf
from footfall.core.body import Body
from footfall.core.clearance import GroundQuery
from footfall.core.energy import EnergyParams, step_energy_j_per_kg
from footfall.core.ik import leg_ik
from footfall.core.profile import GroundProfile
from footfall.core.swing import SwingParams, adjust_swing, swing_pose_sz

_TOUCH_M = 1e-6   # a planted shank may touch a riser's edge (rounding), never enter it

REASONS: tuple[str, ...] = (
    "legal",
    "not a finite position",
    "lift-off foot not supported",
    "stance foot not supported",
    "landing foot not supported",
    "step too short or backward",
    "rise too high",
    "drop too deep",
    "out of reach at a key frame",
    "joint limit at a key frame",
    "no collision-free swing",
    "swing out of reach or joint limits",
    "a shank hits the ground at a key frame",
)
# codes are stable: new reasons are only ever appended
LEGAL, NOT_FINITE, LIFT_OFF_UNSUPPORTED, STANCE_UNSUPPORTED, LANDING_UNSUPPORTED, TOO_SHORT, \
    RISE_TOO_HIGH, DROP_TOO_DEEP, OUT_OF_REACH, JOINT_LIMIT, SWING_COLLISION, SWING_LIMIT, \
    SHANK_COLLISION = range(len(REASONS))
# the legality codes the compiled path (footfall/core/step_jit.py) sets, in its order
_CODES = np.array([LEGAL, OUT_OF_REACH, JOINT_LIMIT, SHANK_COLLISION, SWING_COLLISION, SWING_LIMIT], dtype=np.int64)


@dataclass(frozen=True, slots=True, kw_only=True)
class StepParams:
    """Legality settings.  Lengths m, angles rad."""

    flatness_tolerance_m: float = 0.01     # ground under the sole within 1 cm of its line (issue 2)
    max_sole_pitch_rad: float = math.radians(20.0)
    riser_touch_m: float = 1e-6            # a riser this close to the heel or toe only touches the face
    min_step_m: float = 0.15               # landing at least this far ahead of the stance ankle
    max_rise_m: float = 0.30               # what the legs reach (reconstruction §3), below Eq. 2's 0.40
    max_drop_m: float = 0.30
    reach_fraction: float = 0.98           # pelvis keeps both legs within this of full reach (§4)
    heel_strike_fraction: float = 0.45     # K2 pelvis from the back to the front ankle
    toe_off_fraction: float = 0.55         # K3 (and K0) pelvis
    candidate_inset_m: float = 1e-4        # terrain candidates: heel/toe this far from a riser face
    candidate_spacing_m: float = 0.25      # terrain candidates along long supporting runs
    candidate_grid_m: float = 0.005        # support scan resolution for candidates
    swing: SwingParams = field(default_factory=SwingParams)

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if f.name == "swing":
                if not isinstance(value, SwingParams):
                    raise ValueError(f"step.swing must be SwingParams, got {type(value).__name__}")
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f"step.{f.name} must be a finite number, got {value!r}")
            if value < 0:
                raise ValueError(f"step.{f.name} must be >= 0, got {value!r}")
        if not 0.5 < self.reach_fraction <= 1.0:
            raise ValueError(f"step.reach_fraction must be in (0.5, 1], got {self.reach_fraction!r}")
        for name in ("heel_strike_fraction", "toe_off_fraction"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"step.{name} must be in [0, 1], got {getattr(self, name)!r}")
        for name in ("candidate_spacing_m", "candidate_grid_m"):
            if getattr(self, name) <= 0:
                raise ValueError(f"step.{name} must be > 0, got {getattr(self, name)!r}")


@dataclass(frozen=True, slots=True)
class StepBatch:
    """Results of ``StepModel.evaluate_many`` for n steps; every array has leading shape (n,).

    Energies are +inf and control points NaN for illegal steps.  z are ground heights under
    the ankle (the sole rests there); control points are the ankle joint's (s, z), metres.
    """

    legal: np.ndarray               # bool
    reason: np.ndarray              # int, index into REASONS
    energy_j_per_kg: np.ndarray     # Eq. 4, J/kg per step
    rise_m: np.ndarray              # landing ground z - stance ground z
    landing_z_m: np.ndarray
    landing_pitch_rad: np.ndarray   # sole pitch at the landing, + toe up
    control_points_sz: np.ndarray   # (n, 4, 2) the swing ankle's Bezier
    length_m: np.ndarray            # landing - stance
    stance_z_m: np.ndarray
    swing_iterations: np.ndarray    # int, Bezier adjustments made
    swing_knee_max_rad: np.ndarray  # the swing knee's largest flexion along the curve (NaN if illegal)

    def __len__(self) -> int:
        return len(self.legal)


@dataclass(frozen=True, slots=True, kw_only=True)
class StepResult:
    """One step's result: the fields of ``StepBatch`` as scalars, plus the reason's text."""

    legal: bool
    reason: int
    reason_text: str
    energy_j_per_kg: float
    rise_m: float
    landing_z_m: float
    landing_pitch_rad: float
    control_points_sz: np.ndarray   # (4, 2)
    length_m: float
    stance_z_m: float
    swing_iterations: int
    swing_knee_max_rad: float


class StepModel:
    """Support, legality and energy of steps on one profile for one body (pure, immutable)."""

    __slots__ = ("profile", "body", "energy", "step", "compiled", "_sv", "_zv", "_risers_s", "_ground", "_kernel_args")

    def __init__(self, profile: GroundProfile, body: Body, *, energy: EnergyParams = EnergyParams(),
                 step: StepParams = StepParams(), compiled: bool = True) -> None:
        # compiled: the swing adjustment runs in footfall/core/swing_jit.py (numba); False runs
        # the numpy reference of footfall/core/swing.py (the tests compare the two)
        self.compiled = bool(compiled)
        self.profile = profile
        self.body = body
        self.energy = energy
        self.step = step
        self._sv = np.ascontiguousarray(profile.vertices_sz[:, 0])
        self._zv = np.ascontiguousarray(profile.vertices_sz[:, 1])
        self._risers_s = profile.risers()[:, 0].copy()
        self._ground = GroundQuery(profile.vertices_sz)
        self._kernel_args: tuple | None = None     # step_jit's constant arguments, made on first use

    # -- support -----------------------------------------------------------------------------
    def support(self, s_m: object) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Can a foot stand with its ankle at ``s_m`` (any shape)?  Returns ``(ok, z_m, pitch_rad)``.

        The sole spans ``s - heel_m .. s + toe_m``.  It must not straddle a riser (a riser at the
        very heel or toe only touches its face: fine), and the ground under it must lie within
        ``flatness_tolerance_m`` below the sole line, which rests on the ground's highest points
        (chord heel-to-toe, lifted over any bump).  The foot then stands pitched along that line
        about its ankle (the ankle ``ankle_height_m`` above the sole, square to it), which moves its
        sole ends by ``ankle_height_m * sin(pitch)`` and more: the pitched sole must not straddle a
        riser either (up a slope that ends at a riser, a toe planned flush with it went 6.5 mm
        into the step above).  ``z_m`` is the sole line's height under the
        ankle, ``pitch_rad`` its slope (+ toe up); both NaN where not ok.  With ``compiled`` the
        loop runs in footfall/core/swing_jit.py (``support_rows``), bit for bit the numpy below.
        """
        s = np.asarray(s_m, dtype=np.float64)
        if self.compiled:
            from footfall.core.swing_jit import support_rows

            # the same arithmetic compiled (footfall/core/swing_jit.py), the pitch by numpy's arctan
            flat = np.ascontiguousarray(s.reshape(-1))
            ok, z, slope = np.empty(flat.size, dtype=bool), np.empty(flat.size), np.empty(flat.size)
            sp = self.step
            support_rows(flat, float(self.body.heel_m), float(self.body.toe_m), float(self.body.ankle_height_m),
                         float(sp.riser_touch_m), self._risers_s, self._sv, self._zv, float(sp.flatness_tolerance_m),
                         ok, z, slope)
            pitch = np.arctan(slope)
            ok &= np.abs(pitch) <= sp.max_sole_pitch_rad
            return (ok.reshape(s.shape), np.where(ok, z, np.nan).reshape(s.shape),
                    np.where(ok, pitch, np.nan).reshape(s.shape))
        flat = s.reshape(-1)
        finite = np.isfinite(flat)
        flat = np.where(finite, flat, 0.0)
        heel = flat - self.body.heel_m
        toe = flat + self.body.toe_m
        eps = self.step.riser_touch_m
        r = self._risers_s
        straddle = (np.searchsorted(r, toe - eps, side="left") - np.searchsorted(r, heel + eps, side="right")) > 0
        # a riser within eps of the heel or toe only touches the face: take the foot's side
        z_heel = self._height(heel + eps, right=True)
        z_toe = self._height(toe - eps, right=False)
        slope = (z_toe - z_heel) / (toe - heel - 2 * eps)
        # vertices strictly under the sole
        sv, zv = self._sv, self._zv
        i0 = np.searchsorted(sv, heel + eps, side="right")
        i1 = np.searchsorted(sv, toe - eps, side="left")
        count = i1 - i0
        k = int(count.max()) if count.size else 0
        lift = np.zeros_like(flat)
        dip = np.zeros_like(flat)
        if k > 0:
            idx = i0[:, None] + np.arange(k)
            inside = idx < i1[:, None]
            idx = np.minimum(idx, len(sv) - 1)
            excess = zv[idx] - (z_heel[:, None] + (sv[idx] - heel[:, None] - eps) * slope[:, None])
            lift = np.maximum(np.where(inside, excess, -np.inf).max(axis=1), 0.0)
            dip = np.maximum(-np.where(inside, excess, np.inf).min(axis=1), 0.0)
        deviation = lift + dip           # the lifted line over the ends, and over any dip below the chord
        # The pitched sole's ends (cos and sin of the pitch from the slope, as support_rows does).
        norm = np.sqrt(1.0 + slope * slope)
        cos_p, sin_p = 1.0 / norm, slope / norm
        h = self.body.ankle_height_m
        heel_p = flat - self.body.heel_m * cos_p + h * sin_p
        toe_p = flat + self.body.toe_m * cos_p + h * sin_p
        straddle |= (np.searchsorted(r, toe_p - eps, side="left") - np.searchsorted(r, heel_p + eps, side="right")) > 0
        pitch = np.arctan(slope)
        ok = (finite & ~straddle & (deviation <= self.step.flatness_tolerance_m + 1e-12)
              & (np.abs(pitch) <= self.step.max_sole_pitch_rad))
        z = z_heel + (flat - heel - eps) * slope + lift
        shape = s.shape
        return (ok.reshape(shape), np.where(ok, z, np.nan).reshape(shape),
                np.where(ok, pitch, np.nan).reshape(shape))

    def _height(self, s: np.ndarray, *, right: bool) -> np.ndarray:
        """Ground height, the right (or left) limit at a riser; flat beyond the ends."""
        sv, zv = self._sv, self._zv
        i = np.searchsorted(sv, s, side="right" if right else "left") - 1
        i = _clip(i, 0, len(sv) - 2)
        s0, s1, z0, z1 = sv[i], sv[i + 1], zv[i], zv[i + 1]
        width = s1 - s0
        t = _clip((s - s0) / np.where(width > 0.0, width, 1.0), 0.0, 1.0)
        z = np.where(width > 0.0, z0 + t * (z1 - z0), z1 if right else z0)
        z = np.where(s <= sv[0], zv[0], z)
        return np.where(s >= sv[-1], zv[-1], z)

    # -- evaluation --------------------------------------------------------------------------
    def evaluate_many(self, lift_off_s_m: object, stance_s_m: object, landing_s_m: object) -> StepBatch:
        """Legality and energy of n steps at once: three (n,) arrays of ankle positions (m)."""
        a_lift, a_stance, a_land = np.broadcast_arrays(*(np.atleast_1d(np.asarray(x, dtype=np.float64))
                                                         for x in (lift_off_s_m, stance_s_m, landing_s_m)))
        if a_lift.ndim != 1:
            raise ValueError(f"evaluate_many expects (n,) arrays, got shape {a_lift.shape}")
        n = a_lift.size
        body, sp = self.body, self.step
        three = np.empty((3, n))
        three[0], three[1], three[2] = a_lift, a_stance, a_land
        ok3, z3, pitch3 = self.support(three)
        length = a_land - a_stance
        rise = z3[2] - z3[1]
        # the cheap tests, in code order: the first one that fails gives the reason
        failed = np.empty((7, n), dtype=bool)
        failed[0] = ~np.isfinite(three).all(axis=0)                       # NOT_FINITE
        np.logical_not(ok3, out=failed[1:4])                              # LIFT_OFF/STANCE/LANDING_UNSUPPORTED
        failed[4] = ~((length >= sp.min_step_m) & (a_lift <= a_stance + 1e-9))    # TOO_SHORT
        failed[5] = rise >= min(sp.max_rise_m, self.energy.max_rise_m)        # RISE_TOO_HIGH
        failed[6] = -rise > sp.max_drop_m                                     # DROP_TOO_DEEP
        reason = np.where(failed.any(axis=0), failed.argmax(axis=0) + NOT_FINITE, LEGAL).astype(np.int64)

        energy = np.full(n, np.inf)
        cps = np.full((n, 4, 2), np.nan)
        iterations = np.zeros(n, dtype=np.int64)
        knee_max = np.full(n, np.nan)
        todo = np.nonzero(reason == LEGAL)[0]
        if todo.size:
            self._evaluate_kinematics(todo, a_lift, a_stance, a_land, z3, pitch3, length, rise,
                                      reason, energy, cps, iterations, knee_max)
        legal = reason == LEGAL
        return StepBatch(legal=legal, reason=reason, energy_j_per_kg=energy, rise_m=rise,
                         landing_z_m=z3[2], landing_pitch_rad=pitch3[2], control_points_sz=cps,
                         length_m=length, stance_z_m=z3[1], swing_iterations=iterations,
                         swing_knee_max_rad=knee_max)

    def _ankles_sz(self, lift_off_s_m, stance_s_m, landing_s_m):
        """Ankle joints (n, 2) of the three placements, their support and pitches (3, n)."""
        a = [np.atleast_1d(np.asarray(x, dtype=np.float64)) for x in (lift_off_s_m, stance_s_m, landing_s_m)]
        ok, z, pitch = self.support(np.stack(np.broadcast_arrays(*a)))
        h = self.body.ankle_height_m
        return [np.stack([a[i], z[i] + h], axis=-1) for i in range(3)], ok, pitch

    def key_pelvis_sz(self, lift_off_s_m: object, stance_s_m: object, landing_s_m: object):
        """Pelvis at K0 (toe-off), K1 (mid-swing), K2 (heel strike), K3 (toe-off): (n, 4, 2), and ok (n,).

        The poses ``evaluate_many`` checks (footfall/core/keyframes.py); NaN for unsupported feet.
        """
        (p0, p1, p3), _, _ = self._ankles_sz(lift_off_s_m, stance_s_m, landing_s_m)
        sp = self.step
        return kf.key_pelvis_sz(p0, p1, p3, body=self.body, reach_fraction=sp.reach_fraction,
                                heel_strike_fraction=sp.heel_strike_fraction, toe_off_fraction=sp.toe_off_fraction)

    def swing_poses(self, lift_off_s_m: object, stance_s_m: object, landing_s_m: object,
                    control_points_sz: np.ndarray, t: object):
        """The swing poses the collision check assumed, at Bezier parameters ``t`` (T,).

        ``control_points_sz``: (n, 4, 2) from ``evaluate_many``.  Returns ``(ankle, heel, toe,
        knee, hip)`` each (n, T, 2) metres, and ``(hip_rad, knee_rad, reachable)`` each (n, T):
        what a gait generator (or a test) replays to check the swing densely.
        """
        (p0, p1, p3), _, pitch = self._ankles_sz(lift_off_s_m, stance_s_m, landing_s_m)
        pelvis, _ = self.key_pelvis_sz(lift_off_s_m, stance_s_m, landing_s_m)
        return swing_pose_sz(np.asarray(control_points_sz, dtype=np.float64), pelvis[:, :3],
                             np.stack([pitch[0], pitch[2]], axis=-1), p1[:, 0],
                             np.asarray(t, dtype=np.float64), body=self.body)

    def _evaluate_kinematics(self, todo, a_lift, a_stance, a_land, z3, pitch3, length, rise,
                             reason, energy, cps, iterations, knee_max) -> None:
        """Key frames, swing and energy for the steps ``todo`` that passed the cheap tests."""
        if self.compiled:
            self._evaluate_compiled(todo, a_lift, a_stance, a_land, z3, pitch3, length, rise,
                                    reason, energy, cps, iterations, knee_max)
            return
        body, sp = self.body, self.step
        h = body.ankle_height_m
        p0 = _pair(a_lift[todo], z3[0, todo] + h)
        p1 = _pair(a_stance[todo], z3[1, todo] + h)
        p3 = _pair(a_land[todo], z3[2, todo] + h)
        pelvis, reach_ok = kf.key_pelvis_sz(p0, p1, p3, body=body, reach_fraction=sp.reach_fraction,
                                            heel_strike_fraction=sp.heel_strike_fraction,
                                            toe_off_fraction=sp.toe_off_fraction)
        code = np.zeros(todo.size, dtype=np.int64)
        code[~reach_ok] = OUT_OF_REACH
        # one IK call: stance leg at K0..K3, swing leg at K0 (back), K2 and K3 (front)
        hips = pelvis[:, [0, 1, 2, 3, 0, 2, 3]]
        ankles = np.stack([p1, p1, p1, p1, p0, p3, p3], axis=1)
        hip_rad, knee_rad, reach = leg_ik(hips, ankles, thigh_m=body.thigh_m, shank_m=body.shank_m)
        limits = kf.legs_within_limits(hip_rad, knee_rad, reach, body=body).all(axis=1)
        st_hip, st_knee = hip_rad[:, :4], knee_rad[:, :4]
        sw_hip, sw_knee = hip_rad[:, 4:], knee_rad[:, 4:]
        # the flat stance foot at K1 (mid-stance) must be within the ankle limits; in double
        # support a back foot may lift its heel and a front foot its toe, so those are free
        ankle_k1 = pitch3[1, todo] - (st_hip[:, 1] - st_knee[:, 1])
        within = (ankle_k1 >= body.ankle_min_rad) & (ankle_k1 <= body.ankle_max_rad)
        code[(code == LEGAL) & ~(limits & within)] = JOINT_LIMIT
        # both shanks at every key frame stay out of the ground (a front leg landing just past
        # a riser, its pelvis far behind, would lean its shank through the riser's edge)
        knee = hips + body.thigh_m * np.stack([np.sin(hip_rad), -np.cos(hip_rad)], axis=-1)
        shanks_clear = self._ground.segments_clear(knee, ankles, margin_m=-_TOUCH_M, dilation_m=0.0).all(axis=1)
        code[(code == LEGAL) & ~shanks_clear] = SHANK_COLLISION
        go = np.nonzero(code == LEGAL)[0]
        if go.size:
            pitches = np.stack([pitch3[0, todo[go]], pitch3[2, todo[go]]], axis=-1)
            swing = adjust_swing(p0[go], p3[go], pelvis[go][:, :3], pitches, k1_s_m=p1[go, 0],
                                 ground=self._ground,
                                 body=body, params=sp.swing, compiled=self.compiled)
            free = swing.collision_free
            sub = code[go]
            sub[~free] = SWING_COLLISION
            swing_ok = kf.legs_within_limits(swing.hip_rad, swing.knee_rad, swing.reachable, body=body).all(axis=1)
            sub[free & ~swing_ok] = SWING_LIMIT
            code[go] = sub
            good = sub == LEGAL
            rows = todo[go[good]]
            # Eq. 3 rotation amounts: stance leg K0..K3, swing leg K0 -> swing samples -> K2 -> K3
            g = go[good]
            swing_hip = np.concatenate([sw_hip[g, :1], swing.hip_rad[good], sw_hip[g, 1:]], axis=1)
            swing_knee = np.concatenate([sw_knee[g, :1], swing.knee_rad[good], sw_knee[g, 1:]], axis=1)
            hip_rot = kf.rotation_amount_rad(st_hip[g]) + kf.rotation_amount_rad(swing_hip)
            knee_rot = kf.rotation_amount_rad(st_knee[g]) + kf.rotation_amount_rad(swing_knee)
            energy[rows] = step_energy_j_per_kg(length[rows], rise[rows], hip_rot, knee_rot, params=self.energy)
            cps[rows] = swing.control_points_sz[good]
            knee_max[rows] = swing.knee_rad[good].max(axis=1)
            iterations[todo[go]] = swing.iterations
        reason[todo] = code

    def _evaluate_compiled(self, todo, a_lift, a_stance, a_land, z3, pitch3, length, rise,
                           reason, energy, cps, iterations, knee_max) -> None:
        """``_evaluate_kinematics`` through footfall/core/step_jit.py: one compiled loop over the
        steps (the numpy code above is its reference), energies by Eq. 4 from its rotations."""
        from footfall.core.step_jit import kinematics_rows
        from footfall.core.swing import _schedule

        h = self.body.ankle_height_m
        m = todo.size
        code = np.empty(m, dtype=np.int64)
        hip_rot, knee_rot = np.zeros(m), np.zeros(m)
        cp = np.full((m, 4, 2), np.nan)
        its, kmax = np.zeros(m, dtype=np.int64), np.full(m, np.nan)
        if self._kernel_args is None:
            g, sp = self._ground, self.step
            t, basis, margin, side, w_first, w_second = _schedule(sp.swing)
            self._kernel_args = (self._geo(), self._swing_consts(), _CODES, g.sv, g.zv, g._table, g._offsets,
                                 g._level, g.risers_s, (g.s0, g._inv_bin, int(g.n_bins)),
                                 (basis, t, margin, side, w_first, w_second), self._move_consts(),
                                 int(sp.swing.max_iterations), -_TOUCH_M)
        if m == len(a_lift):          # every step passed the cheap tests: no gathers
            a_s, b_s, c_s, z_a, z_b, z_c, p_a, p_b, p_c = (a_lift, a_stance, a_land, z3[0], z3[1], z3[2],
                                                           pitch3[0], pitch3[1], pitch3[2])
        else:
            a_s, b_s, c_s = a_lift[todo], a_stance[todo], a_land[todo]
            z_a, z_b, z_c, p_a, p_b, p_c = z3[0, todo], z3[1, todo], z3[2, todo], pitch3[0, todo], \
                pitch3[1, todo], pitch3[2, todo]
        kinematics_rows(np.ascontiguousarray(a_s), z_a + h, np.ascontiguousarray(b_s), z_b + h,
                        np.ascontiguousarray(c_s), z_c + h, np.ascontiguousarray(p_a),
                        np.ascontiguousarray(p_b), np.ascontiguousarray(p_c), *self._kernel_args,
                        code, hip_rot, knee_rot, cp, its, kmax)
        good = code == LEGAL
        rows = todo[good]
        energy[rows] = step_energy_j_per_kg(length[rows], rise[rows], hip_rot[good], knee_rot[good],
                                            params=self.energy)
        cps[rows] = cp[good]
        knee_max[rows] = kmax[good]
        iterations[todo] = its
        reason[todo] = code

    def _geo(self) -> np.ndarray:
        """Body and key-frame constants in step_jit's order."""
        return step_geo(self.body, self.step)

    def _swing_consts(self) -> np.ndarray:
        """Swing start settings in step_jit's order."""
        w = self.step.swing
        return np.array([w.lift_m, w.spread_fraction, w.region_s_m, w.region_height_m,
                         float(w.start_above_ground), float(w.box_start_at_risers)], dtype=np.float64)

    def _move_consts(self) -> tuple[float, float, float, float]:
        w = self.step.swing
        return (float(w.move_m), float(max(w.max_move_m, w.move_m)), math.sin(w.max_tilt_rad),
                math.cos(w.max_tilt_rad))

    def evaluate(self, lift_off_s_m: float, stance_s_m: float, landing_s_m: float) -> StepResult:
        """One step; the same model as ``evaluate_many`` (it is called with n = 1)."""
        b = self.evaluate_many([lift_off_s_m], [stance_s_m], [landing_s_m])
        code = int(b.reason[0])
        return StepResult(legal=bool(b.legal[0]), reason=code, reason_text=REASONS[code],
                          energy_j_per_kg=float(b.energy_j_per_kg[0]), rise_m=float(b.rise_m[0]),
                          landing_z_m=float(b.landing_z_m[0]), landing_pitch_rad=float(b.landing_pitch_rad[0]),
                          control_points_sz=b.control_points_sz[0].copy(), length_m=float(b.length_m[0]),
                          stance_z_m=float(b.stance_z_m[0]), swing_iterations=int(b.swing_iterations[0]),
                          swing_knee_max_rad=float(b.swing_knee_max_rad[0]))

    # -- terrain-aware landing candidates ------------------------------------------------------
    def candidate_positions(self, s_from_m: float, s_to_m: float) -> np.ndarray:
        """Supported landing positions in ``[s_from_m, s_to_m]`` that a step-length lattice can miss.

        For every riser-free stretch of the profile: the ankle positions with the heel, or the
        toe, just off its riser faces and the middle between them (the centre of a tread); for
        every run of supported positions (scanned every ``candidate_grid_m``): its centre, its
        ends, and points every ``candidate_spacing_m`` along it.  Sorted, unique, all supported.
        Returns (k,) float64 metres.
        """
        lo, hi = float(s_from_m), float(s_to_m)
        if not (math.isfinite(lo) and math.isfinite(hi)) or hi < lo:
            return np.zeros(0)
        body, sp = self.body, self.step
        edges = np.concatenate([[min(lo, self.profile.s_min_m) - body.toe_m - 1.0], self._risers_s,
                                [max(hi, self.profile.s_max_m) + body.heel_m + 1.0]])
        first = edges[:-1] + body.heel_m + sp.candidate_inset_m
        last = edges[1:] - body.toe_m - sp.candidate_inset_m
        fits = last >= first
        picks = [first[fits], last[fits], 0.5 * (first[fits] + last[fits])]
        grid = np.arange(lo, hi + 0.5 * sp.candidate_grid_m, sp.candidate_grid_m)
        if grid.size:
            ok, _, _ = self.support(grid)
            d = np.diff(np.concatenate([[0], ok.astype(np.int8), [0]]))
            starts, ends = np.nonzero(d == 1)[0], np.nonzero(d == -1)[0] - 1
            for a, b in zip(grid[starts], grid[ends]):
                picks.append(np.array([a, b, 0.5 * (a + b)]))
                if b - a > 2 * sp.candidate_spacing_m:
                    picks.append(np.arange(a + sp.candidate_spacing_m, b, sp.candidate_spacing_m))
        cand = np.concatenate(picks)
        cand = cand[(cand >= lo) & (cand <= hi)]
        cand = np.unique(np.round(cand, 9))
        ok, _, _ = self.support(cand)
        return cand[ok]


def step_geo(body: Body, step: StepParams) -> np.ndarray:
    """Body and key-frame constants in footfall/core/step_jit.py's order, (14,)."""
    b, sp = body, step
    return np.array([b.heel_m, b.toe_m, b.ankle_height_m, b.thigh_m, b.shank_m, sp.reach_fraction * b.leg_m,
                     sp.heel_strike_fraction, sp.toe_off_fraction, b.hip_min_rad, b.hip_max_rad,
                     b.knee_min_rad, b.knee_max_rad, b.ankle_min_rad, b.ankle_max_rad], dtype=np.float64)


def _pair(s: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Stack s and z into (..., 2) (cheaper than ``np.stack`` for small arrays)."""
    out = np.empty(np.shape(s) + (2,))
    out[..., 0] = s
    out[..., 1] = z
    return out


def _clip(x, lo, hi):
    """``np.clip`` without its Python-level dispatch (a measurable share of a small batch)."""
    return np.minimum(np.maximum(x, lo), hi)
