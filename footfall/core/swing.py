"""The swing ankle's cubic Bezier and its collision-driven adjustment (paper §5.2; reconstruction §5).

The ankle of the swing foot follows a cubic Bezier from lift-off ``P0`` to landing ``P3``.  The
control points start slightly above the midpoint M of the end points (above the ground in
between; above the end points when a riser lies between them).  While the swung sole or shank
hits the ground, the curve is split at its summit and each colliding half moves its control
point from M toward its intersection points (up and outward, at most ``max_tilt_rad`` from
vertical, by a distance sized to the deficit), the other half's point rising by the same height
when only one half collides.  This stops when the swing is clear or a control point leaves the
legal region.

Poses follow the law of footfall/core/swing_pose.py.  ``_collisions`` checks the sole and shank
at every sample and the swept heel/toe paths between samples (footfall/core/clearance.py does
the geometry).  The gait generator plays the ankle along exactly the returned control points;
``swing_pose_sz`` gives the poses this module checked so both sides agree.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass

import numpy as np

from footfall.core.body import Body
from footfall.core.clearance import GroundQuery
from footfall.core.swing_pose import _bernstein, _Poses, _poses, bezier_sz, sole_points_sz, swing_pose_sz

__all__ = ["SwingParams", "SwingResult", "adjust_swing", "bezier_sz", "initial_control_points_sz",
           "sole_points_sz", "swing_pose_sz"]


@dataclass(frozen=True, slots=True, kw_only=True)
class SwingParams:
    """Bezier adjustment settings (reconstruction §5).  Lengths in metres."""

    lift_m: float = 0.06             # start control points this far above the midpoint M
    start_above_ground: bool = True  # ... and at least this far (+ ankle height) above the ground between
    box_start_at_risers: bool = True  # ... and above the end points when a riser lies between them
    spread_fraction: float = 0.10    # ... and this fraction of |P3 - P0| either side of it
    move_m: float = 0.03             # distance a control point moves per adjustment, at least ...
    max_move_m: float = 0.06         # ... and at most (scaled by the deficit; = move_m: the paper's fixed step)
    clearance_m: float = 0.01        # vertical margin the sole and shank keep above the ground
    side_clearance_m: float = 0.005  # horizontal margin from a riser face: below the 7.5 mm a 28 cm
                                     # tread leaves either side of a centred 26.5 cm foot
    ramp_fraction: float = 0.12      # the margin ramps in over this much of t after lift-off/before landing
    samples: int = 16                # interior samples of t checked (between them: swept paths)
    region_s_m: float = 0.20         # legal region: P0.s - this .. P3.s + this ...
    region_height_m: float = 0.50    # ... and at most max(z0, z3) + this high
    max_tilt_rad: float = math.radians(60.0)   # a move leans at most this far from vertical
    max_iterations: int = 40         # hard bound on adjustments (the region bounds them anyway)

    def __post_init__(self) -> None:
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            if field.name in ("start_above_ground", "box_start_at_risers"):
                if not isinstance(value, bool):
                    raise ValueError(f"swing.{field.name} must be true or false, got {value!r}")
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f"swing.{field.name} must be a finite number, got {value!r}")
        for name in ("lift_m", "move_m", "ramp_fraction", "region_height_m"):
            if getattr(self, name) <= 0:
                raise ValueError(f"swing.{name} must be > 0, got {getattr(self, name)!r}")
        if not isinstance(self.samples, int) or self.samples < 4:
            raise ValueError(f"swing.samples must be an integer >= 4, got {self.samples!r}")
        if not isinstance(self.max_iterations, int) or self.max_iterations < 0:
            raise ValueError(f"swing.max_iterations must be an integer >= 0, got {self.max_iterations!r}")
        for name in ("clearance_m", "side_clearance_m", "spread_fraction", "region_s_m"):
            if getattr(self, name) < 0:
                raise ValueError(f"swing.{name} must be >= 0, got {getattr(self, name)!r}")

    def sample_t(self) -> np.ndarray:
        """(samples,) interior Bezier parameters, half uniform and half cosine spacing.

        The curve bends most near its ends, where the margins ramp to zero and the swept paths
        between samples must follow it closely: uniform spacing left 0.37 mm of penetration
        on random terrains, full cosine spacing cost extra adjustments.  The end points are
        the checked placements.
        """
        k = np.arange(1, self.samples + 1) / (self.samples + 1)
        return 0.5 * k + 0.25 * (1.0 - np.cos(np.pi * k))


@dataclass(frozen=True, slots=True)
class SwingResult:
    """Outcome of ``adjust_swing`` for n steps; angles at the ``SwingParams.sample_t`` samples."""

    control_points_sz: np.ndarray   # (n, 4, 2) metres
    collision_free: np.ndarray      # (n,) bool
    iterations: np.ndarray          # (n,) int, adjustments made
    hip_rad: np.ndarray             # (n, T) swing hip along the final curve (NaN when not free)
    knee_rad: np.ndarray            # (n, T) swing knee
    reachable: np.ndarray           # (n, T) bool


def initial_control_points_sz(p0_sz: np.ndarray, p3_sz: np.ndarray, *, spread_fraction: float,
                              lift_m: float) -> np.ndarray:
    """Start points (reconstruction §5): ``P1,2 = M + (-/+ spread |P3 - P0|, lift)``; (n, 4, 2)."""
    mid = 0.5 * (p0_sz + p3_sz)
    d = p3_sz - p0_sz
    span = np.sqrt(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1])      # = np.linalg.norm(d, axis=-1), bit for bit
    out = np.empty((len(p0_sz), 4, 2))
    out[:, 0], out[:, 3] = p0_sz, p3_sz
    out[:, 1, 0] = mid[:, 0] + -spread_fraction * span
    out[:, 2, 0] = mid[:, 0] + spread_fraction * span
    out[:, 1, 1] = out[:, 2, 1] = mid[:, 1] + lift_m
    return out


def _collisions(p: _Poses, ground: GroundQuery, margin: np.ndarray, side: np.ndarray) -> np.ndarray:
    """How far each of the T interior samples clears the ground, for poses at T + 2 parameters.

    Checked: every interior sole (heel-to-toe) and shank (knee-to-ankle), and the heel and toe
    paths between consecutive poses, lift-off and landing included: the paths close the swept
    sole between samples, since ground inside the swept quadrilateral would have to cross one
    of its four edges (the ground is solid below).  Cell j groups the paths j -> j + 1 with the
    sole at pose j + 1 and counts for interior sample min(j, T - 1).  First a conservative bound
    per cell and per shank (its lowest point against the highest ground under its whole span),
    then the exact segment tests only where the bound cannot clear.
    ``margin``, ``side``: (T + 2,) vertical margin and sideways dilation at each pose.
    Returns the slack (n, T): clearance minus margin, negative where a sample collides (a
    lower bound where the bound already cleared it).
    """
    n_t = p.ankle_s.shape[1] - 2
    hs, hz, ts, tz = p.heel_s, p.heel_z, p.toe_s, p.toe_z
    a, b = slice(0, -1), slice(1, None)
    m_cell = np.minimum(margin[a], margin[b])                              # (T + 1,)
    d_cell = np.maximum(side[a], side[b])
    sole_low = np.minimum(hz, tz)
    here = slice(1, -1)
    ks, kz, an_s, an_z = p.knee_s[:, here], p.knee_z[:, here], p.ankle_s[:, here], p.ankle_z[:, here]
    # both bounds in one range-maximum lookup (elementwise: the same numbers as two lookups)
    rows_n = len(hs)
    lo = np.concatenate([(np.minimum(hs[:, a], hs[:, b]) - d_cell).ravel(),
                         (np.minimum(ks, an_s) - side[here]).ravel()])
    hi = np.concatenate([(np.maximum(ts[:, a], ts[:, b]) + d_cell).ravel(),
                         (np.maximum(ks, an_s) + side[here]).ravel()])
    top = ground.max_over(lo, hi)
    split = rows_n * (n_t + 1)
    foot = (np.minimum(sole_low[:, a], sole_low[:, b]) - top[:split].reshape(rows_n, n_t + 1)
            - m_cell)                                                      # (n, T + 1)
    shank = np.minimum(kz, an_z) - top[split:].reshape(rows_n, n_t) - margin[here]
    rows, cells = np.nonzero(foot < 0)
    s_rows, s_cols = np.nonzero(shank < 0)
    if rows.size or s_rows.size:
        # the exact tests of the foot cells (sole + both paths) and of the shanks in one call
        j, k = cells, cells + 1
        m_path, d_path = np.minimum(margin[j], margin[k]), np.minimum(side[j], side[k])
        c1 = s_cols + 1
        a_s = np.concatenate([hs[rows, k], hs[rows, j], ts[rows, j], ks[s_rows, s_cols]])
        a_z = np.concatenate([hz[rows, k], hz[rows, j], tz[rows, j], kz[s_rows, s_cols]])
        b_s = np.concatenate([ts[rows, k], hs[rows, k], ts[rows, k], an_s[s_rows, s_cols]])
        b_z = np.concatenate([tz[rows, k], hz[rows, k], tz[rows, k], an_z[s_rows, s_cols]])
        m = np.concatenate([margin[k], m_path, m_path, margin[c1]])
        d = np.concatenate([side[k], d_path, d_path, side[c1]])
        exact = ground.clearance_split(a_s, a_z, b_s, b_z, d) - m
        f = 3 * rows.size
        if rows.size:
            foot[rows, cells] = exact[:f].reshape(3, rows.size).min(axis=0)
        if s_rows.size:
            shank[s_rows, s_cols] = exact[f:]
    slack = np.minimum(shank, foot[:, :n_t])
    slack[:, -1] = np.minimum(slack[:, -1], foot[:, -1])
    return slack


def adjust_swing(p0_sz: np.ndarray, p3_sz: np.ndarray, hip_knots_sz: np.ndarray, pitch_rad: np.ndarray, *,
                 k1_s_m: np.ndarray, ground: GroundQuery, body: Body, params: SwingParams,
                 compiled: bool = True) -> SwingResult:
    """Paper §5.2 for n swings at once: lift-off/landing ankles (n, 2), pelvis knots (n, 3, 2), pitches (n, 2).

    ``k1_s_m`` (n,): the stance ankle's s, where the swing ankle passes at K1.

    Bounded: at most ``max_iterations`` adjustments per start (two starts when a riser lies
    between the feet), and a start fails as soon as a control point leaves the legal region.
    ``compiled``: run the loop of footfall/core/swing_jit.py (numba); False runs the numpy
    reference below, which batches the still-colliding swings per iteration.  Both give the
    same results to rounding (tests/core/test_swing.py).
    """
    n = len(p0_sz)
    t, basis, margin, side, w_first, w_second = _schedule(params)
    n_t = len(t) - 2
    cp = initial_control_points_sz(p0_sz, p3_sz, spread_fraction=params.spread_fraction, lift_m=params.lift_m)
    if params.start_above_ground:
        # "slightly above" read relative to the ground in between: on stairs the midpoint lies
        # inside the flight, and starting there only costs iterations of the same moves
        top = ground.max_over(np.minimum(p0_sz[:, 0], p3_sz[:, 0]), np.maximum(p0_sz[:, 0], p3_sz[:, 0]))
        cp[:, 1:3, 1] = np.maximum(cp[:, 1:3, 1], (top + body.ankle_height_m + params.lift_m)[:, None])
    cs, cz = cp[..., 0].copy(), cp[..., 1].copy()
    box = np.zeros(n, dtype=bool)
    if params.box_start_at_risers:
        # a riser between the feet: start with P1 above P0 and P2 above P3, so the foot leaves
        # and enters its tread steeply (a toe 7.5 mm from a riser face cannot leave it along
        # a curve that heads for the midpoint); rows that fail from there retry from M
        box = ground.riser_between(np.minimum(p0_sz[:, 0], p3_sz[:, 0]) - body.heel_m,
                                   np.maximum(p0_sz[:, 0], p3_sz[:, 0]) + body.toe_m)
        cs[box, 1] = p0_sz[box, 0]
        cs[box, 2] = p3_sz[box, 0]
    if compiled:
        return _adjust_compiled(cp, cs, cz, box, p0_sz, p3_sz, hip_knots_sz, pitch_rad, k1_s_m,
                                ground=ground, body=body, params=params)
    mid_s = 0.5 * (p0_sz[:, 0] + p3_sz[:, 0])
    mid_z = 0.5 * (p0_sz[:, 1] + p3_sz[:, 1])
    s_lo = np.minimum(p0_sz[:, 0], p3_sz[:, 0]) - params.region_s_m
    s_hi = np.maximum(p0_sz[:, 0], p3_sz[:, 0]) + params.region_s_m
    z_top = np.maximum(p0_sz[:, 1], p3_sz[:, 1]) + params.region_height_m
    free = np.zeros(n, dtype=bool)
    iterations = np.zeros(n, dtype=np.int64)
    hip_rad = np.full((n, n_t), np.nan)
    knee_rad = np.full((n, n_t), np.nan)
    reachable = np.zeros((n, n_t), dtype=bool)
    sample = np.arange(n_t)[None, :]
    sin_tilt, cos_tilt = math.sin(params.max_tilt_rad), math.cos(params.max_tilt_rad)
    max_move = max(params.max_move_m, params.move_m)
    weights = np.stack([w_first, w_second])                               # (2, T)
    half_index = np.arange(2)[:, None]

    def run(active: np.ndarray) -> None:
        """The adjustment loop over rows ``active``, updating the arrays above in place."""
        for it in range(params.max_iterations + 1):
            if active.size == 0:
                break
            p = _poses(cs[active], cz[active], basis, t, pitch_rad[active], hip_knots_sz[active],
                       k1_s_m[active], body)
            slack = _collisions(p, ground, margin, side)
            clean = (slack >= 0).all(axis=1)
            done = active[clean]
            free[done] = True
            iterations[done] = it
            hip_rad[done] = p.hip_rad[clean, 1:-1]
            knee_rad[done] = p.knee_rad[clean, 1:-1]
            reachable[done] = p.reachable[clean, 1:-1]
            keep = ~clean
            active, slack = active[keep], slack[keep]
            if active.size == 0 or it == params.max_iterations:
                iterations[active] = it
                break
            bad = slack < 0
            a_s, a_z = p.ankle_s[keep, 1:-1], p.ankle_z[keep, 1:-1]
            # split at the summit; each colliding half heads from M toward its intersections (§5.2)
            left = sample <= np.argmax(a_z, axis=1)[:, None]
            # both halves at once, stacked on a leading axis of 2 (first, second)
            halves = np.stack([bad & left, bad & ~left])                    # (2, m, T)
            hits = halves.sum(axis=2)
            inv = 1.0 / np.maximum(hits, 1)
            ds = (a_s * halves).sum(axis=2) * inv - mid_s[active]
            dz = (a_z * halves).sum(axis=2) * inv - mid_z[active]
            # lean at most max_tilt from straight up, keeping the side: an intersection below M
            # (a toe by a riser face just after lift-off) must still lift the curve (§5.2)
            norm = np.maximum(np.hypot(ds, dz), 1e-12)
            steep = dz / norm >= cos_tilt
            unit_s = np.where(steep, ds / norm, np.where(ds < 0, -sin_tilt, sin_tilt))
            unit_z = np.where(steep, dz / norm, cos_tilt)
            # "for some distance": enough to lift the worst sample by its deficit through this
            # control point's Bernstein weight there, within [move_m, max_move_m]
            worst = np.argmin(np.where(halves, slack, np.inf), axis=2)      # (2, m)
            deficit = -slack[np.arange(active.size), worst]
            distance = _clip(deficit / np.maximum(weights[half_index, worst] * unit_z, 0.05),
                             params.move_m, max_move)
            hit = hits > 0
            move_s, move_z = distance * unit_s, distance * unit_z
            (hit_l, hit_r), (sl, sr), (zl, zr) = hit, move_s, move_z
            # a half that does not collide rises with the other (§5.2)
            cs[active, 1] += np.where(hit_l, sl, 0.0)
            cz[active, 1] += np.where(hit_l, zl, zr)
            cs[active, 2] += np.where(hit_r, sr, 0.0)
            cz[active, 2] += np.where(hit_r, zr, zl)
            inside = ((cs[active, 1] >= s_lo[active]) & (cs[active, 2] <= s_hi[active])
                      & (cs[active, 2] >= s_lo[active]) & (cs[active, 1] <= s_hi[active])
                      & (cz[active, 1] <= z_top[active]) & (cz[active, 2] <= z_top[active]))
            iterations[active[~inside]] = it + 1
            active = active[inside]

    run(np.arange(n))
    retry = np.nonzero(box & ~free)[0]
    if retry.size:
        spent = iterations[retry]                                        # moves made from the first start
        cs[retry], cz[retry] = cp[retry, :, 0], cp[retry, :, 1]
        run(retry)
        iterations[retry] += spent
    cp = _pair(cs, cz)
    return SwingResult(control_points_sz=cp, collision_free=free, iterations=iterations,
                       hip_rad=hip_rad, knee_rad=knee_rad, reachable=reachable)


def _adjust_compiled(cp, cs, cz, box, p0_sz, p3_sz, hip_knots_sz, pitch_rad, k1_s_m, *,
                     ground: GroundQuery, body: Body, params: SwingParams) -> SwingResult:
    """adjust_swing through footfall/core/swing_jit.py: one compiled loop over the rows."""
    from footfall.core.swing_jit import adjust_rows   # numba compiles (or loads its cache) on first use

    t, basis, margin, side, w_first, w_second = _schedule(params)
    n, n_t = len(cs), len(t) - 2
    hip_rad = np.full((n, n_t), np.nan)
    knee_rad = np.full((n, n_t), np.nan)
    reachable = np.zeros((n, n_t), dtype=bool)
    free = np.zeros(n, dtype=bool)
    iterations = np.zeros(n, dtype=np.int64)
    geo = (float(body.heel_m), float(body.toe_m), float(body.ankle_height_m), float(body.thigh_m),
           float(body.shank_m))
    consts = (float(params.move_m), float(max(params.max_move_m, params.move_m)),
              math.sin(params.max_tilt_rad), math.cos(params.max_tilt_rad))
    gq = (ground.s0, ground._inv_bin, int(ground.n_bins))
    f64 = np.ascontiguousarray
    adjust_rows(f64(cp, dtype=np.float64), cs, cz, box, f64(p0_sz, dtype=np.float64),
                f64(p3_sz, dtype=np.float64), f64(hip_knots_sz, dtype=np.float64),
                f64(pitch_rad, dtype=np.float64), f64(k1_s_m, dtype=np.float64), geo, ground.sv,
                ground.zv, ground._table, ground._offsets, ground._level, gq,
                (basis, t, margin, side, w_first, w_second), consts, int(params.max_iterations),
                float(params.region_s_m), float(params.region_height_m), hip_rad, knee_rad,
                reachable, free, iterations)
    return SwingResult(control_points_sz=_pair(cs, cz), collision_free=free, iterations=iterations,
                       hip_rad=hip_rad, knee_rad=knee_rad, reachable=reachable)


@functools.lru_cache(maxsize=16)
def _schedule(params: SwingParams):
    """Per-settings constants: t (T + 2,) with both ends, its Bernstein basis (T + 2, 4), the
    margin and sideways dilation at each t, and P1's and P2's weights at the T interior samples."""
    t = np.concatenate([[0.0], params.sample_t(), [1.0]])
    ramp = _clip(np.minimum(t, 1.0 - t) / params.ramp_fraction, 0.0, 1.0)
    margin = params.clearance_m * ramp
    margin[[0, -1]] = -_TOUCH_M                                          # the planted feet touch
    side = params.side_clearance_m * ramp
    t_in = t[1:-1]
    w_first = 3.0 * (1.0 - t_in) ** 2 * t_in
    w_second = 3.0 * (1.0 - t_in) * t_in**2
    out = (t, _bernstein(t), margin, side, w_first, w_second)
    for a in out:
        a.setflags(write=False)
    return out


_TOUCH_M = 1e-6   # slack for a planted sole lying on the ground (support reads it 1 um in from a riser)


def _clip(x, lo, hi):
    """``np.clip`` without its Python-level dispatch (a measurable share of a small batch)."""
    return np.minimum(np.maximum(x, lo), hi)


def _pair(s: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Stack s and z into (..., 2) (cheaper than ``np.stack`` for small arrays)."""
    out = np.empty(np.shape(s) + (2,))
    out[..., 0] = s
    out[..., 1] = z
    return out
