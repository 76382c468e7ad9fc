"""The numpy reference of the phase-table evaluation: pelvis arcs, feet, 3-D two-link IK (paper §5.1).

footfall/core/gait_eval.py runs the same arithmetic compiled (gait_jit.py) and is what the library
uses; this module is the readable statement of it, and tests compare the two on every scenario.

Everything is vectorised over frames.  Per frame: the phase row and its local time ``u`` in
[0, 1]; the pelvis on its arc about the stance ankle, lowered where the interpolation would
overstretch a leg (reconstruction §4: "lower the pelvis or reject"; here a smooth per-phase
correction computed once per table from ``lowering_samples`` samples); each foot planted,
rolling about its toe, or on its swing Bezier; then each leg by two-link IK in the plane that
contains the hip, the ankle and the foot's forward axis (footfall/core/skeleton.py).
"""

from __future__ import annotations

import numpy as np

from footfall.core.body import Body
from footfall.core.gait_keys import EASE_OUT, EASE_SMOOTH, FIXED, SWING, PhaseTable, rotate_sz
from footfall.core.ik import leg_ik
from footfall.core.path import Path2D
from footfall.core.profile import GroundProfile
from footfall.core.skeleton import foot_points, leg_axes, yaw_quaternion_wxyz


def _smooth(x: np.ndarray) -> np.ndarray:
    x = np.minimum(np.maximum(x, 0.0), 1.0)     # = np.clip, without its per-call overhead
    return x * x * (3.0 - 2.0 * x)


def _ease(u: np.ndarray, kind: np.ndarray) -> np.ndarray:
    smooth = u * u * (3.0 - 2.0 * u)
    out = u + u * u - u * u * u          # leaves at the phase's speed, arrives at rest
    return np.where(kind == EASE_SMOOTH, smooth, np.where(kind == EASE_OUT, out, u))


def _sole_lift_m(profile: GroundProfile, heel_sz: np.ndarray, toe_sz: np.ndarray) -> np.ndarray:
    """How far a sole segment (heel, toe: (k, 2)) must rise to clear the polyline ground."""
    sv, zv = profile.vertices_sz[:, 0], profile.vertices_sz[:, 1]
    lo, hi = np.minimum(heel_sz[:, 0], toe_sz[:, 0]), np.maximum(heel_sz[:, 0], toe_sz[:, 0])
    ds = toe_sz[:, 0] - heel_sz[:, 0]
    slope = (toe_sz[:, 1] - heel_sz[:, 1]) / np.where(np.abs(ds) > 1e-12, ds, 1.0)
    lift = np.maximum(profile.height_max_at(heel_sz[:, 0]) - heel_sz[:, 1],
                      profile.height_max_at(toe_sz[:, 0]) - toe_sz[:, 1])
    i0 = np.searchsorted(sv, lo, side="left")
    i1 = np.searchsorted(sv, hi, side="right")
    k = int((i1 - i0).max()) if len(lo) else 0
    if k > 0:
        idx = i0[:, None] + np.arange(k)
        inside = idx < i1[:, None]
        idx = np.minimum(idx, len(sv) - 1)
        line = heel_sz[:, 1, None] + (sv[idx] - heel_sz[:, 0, None]) * slope[:, None]
        lift = np.maximum(lift, np.where(inside, zv[idx] - line, -np.inf).max(axis=1))
    return np.maximum(lift, 0.0)


class _SwingRows:
    """The phase-table columns of the swing at rows ``r`` of one leg, gathered once (the reach
    limit's root finder evaluates the same rows many times)."""

    __slots__ = ("c", "unroll_b", "land_b", "land_den", "off0", "off1", "lift", "pl", "lift_s", "span", "ok",
                 "span_safe", "yl", "lift_xy", "dxy")

    def __init__(self, table: PhaseTable | None = None, r: np.ndarray | None = None,
                 leg: "int | np.ndarray" = 0) -> None:
        if table is None:
            return
        self.c = table.ctrl[r, leg]
        self.unroll_b = table.unroll_b[r, leg]
        self.land_b = table.land_b[r, leg]
        self.land_den = np.maximum(1.0 - self.land_b, 1e-9)
        self.off0, self.off1 = table.off0[r, leg], table.off1[r, leg]
        self.lift = table.swing_lift[r, leg]
        self.pl = table.pitch_ll[r, leg]
        self.lift_s = table.lift_s[r, leg]
        self.span = table.land_s[r, leg] - self.lift_s
        self.ok = np.abs(self.span) > 1e-9
        self.span_safe = np.where(self.ok, self.span, 1.0)
        self.yl = table.yaw_ll[r, leg]
        self.lift_xy = table.lift_xy[r, leg]
        self.dxy = table.land_xy[r, leg] - self.lift_xy

    def take(self, idx: np.ndarray) -> "_SwingRows":
        out = _SwingRows()
        for name in self.__slots__:
            setattr(out, name, getattr(self, name)[idx])
        return out


def _swing_pose(table: PhaseTable, r: np.ndarray, leg: "int | np.ndarray", b: np.ndarray, params):
    """Swing ankle at Bezier parameters ``b`` of rows ``r``: world (k, 3), yaw, pitch, sagittal (k, 2)."""
    return _swing_pose_rows(_SwingRows(table, r, leg), b, params)


def _swing_pose_rows(g: _SwingRows, b: np.ndarray, params):
    c = g.c
    v = 1.0 - b
    bez = ((v**3)[:, None] * c[:, 0] + (3 * v * v * b)[:, None] * c[:, 1]
           + (3 * v * b * b)[:, None] * c[:, 2] + (b**3)[:, None] * c[:, 3])
    g0 = _smooth(b / g.unroll_b)
    g1 = _smooth((b - g.land_b) / g.land_den)
    # The push-off offset (rolled ankle - Bezier start) fades over the first part of the
    # swing: the foot keeps rising after toe-off instead of dropping back to the curve.
    g_off = _smooth(b / params.offset_fade_b)
    a_sz = bez + g.off0 * (1.0 - g_off)[:, None] + g.off1 * g1[:, None]
    # A smooth rise over the whole swing where the sole would graze the ground (set by prepare).
    a_sz[:, 1] += g.lift * np.sin(np.pi * b)
    pl = g.pl
    p = pl[:, 1] + (pl[:, 0] - pl[:, 1]) * (1.0 - g0)      # provisional; evaluate() sets the final pitch
    lift_s, span = g.lift_s, g.span
    lam = np.where(g.ok, np.minimum(np.maximum((bez[:, 0] - lift_s) / g.span_safe, 0.0), 1.0), b)
    yl = g.yl
    fy = yl[:, 0] + _smooth(lam) * (yl[:, 1] - yl[:, 0])
    base = g.lift_xy + lam[:, None] * g.dxy
    a3 = np.empty((len(b), 3))
    shift = a_sz[:, 0] - (lift_s + lam * span)
    a3[:, 0] = base[:, 0] + shift * np.cos(fy)
    a3[:, 1] = base[:, 1] + shift * np.sin(fy)
    a3[:, 2] = a_sz[:, 1]
    return a3, fy, p, a_sz


def _swing_ankle_rows(g: _SwingRows, b: np.ndarray, params):
    """``_swing_pose_rows``' world ankle (k, 3) and foot yaw (k,) only, by the same operations
    (bit for bit): the reach limit's root finder evaluates it several times per call."""
    c = g.c
    v = 1.0 - b
    bez = ((v**3)[:, None] * c[:, 0] + (3 * v * v * b)[:, None] * c[:, 1]
           + (3 * v * b * b)[:, None] * c[:, 2] + (b**3)[:, None] * c[:, 3])
    g1 = _smooth((b - g.land_b) / g.land_den)
    g_off = _smooth(b / params.offset_fade_b)
    a_sz = bez + g.off0 * (1.0 - g_off)[:, None] + g.off1 * g1[:, None]
    lam = np.where(g.ok, np.minimum(np.maximum((bez[:, 0] - g.lift_s) / g.span_safe, 0.0), 1.0), b)
    yl = g.yl
    fy = yl[:, 0] + _smooth(lam) * (yl[:, 1] - yl[:, 0])
    base = g.lift_xy + lam[:, None] * g.dxy
    a3 = np.empty((len(b), 3))
    shift = a_sz[:, 0] - (g.lift_s + lam * g.span)
    a3[:, 0] = base[:, 0] + shift * np.cos(fy)
    a3[:, 1] = base[:, 1] + shift * np.sin(fy)
    a3[:, 2] = a_sz[:, 1] + g.lift * np.sin(np.pi * b)
    return a3, fy


def _reach_limited(table: PhaseTable, r: np.ndarray, leg: "int | np.ndarray", b: np.ndarray, b01: np.ndarray,
                   hips: np.ndarray, body: Body, params, tau: np.ndarray) -> np.ndarray:
    """Keep the swing ankle within the leg's reach by re-timing it along its Bezier (its
    collision-free path is kept): in terminal swing (T1) it waits until the hip comes near
    enough, in initial swing (T3) it hurries ahead of a hip that would leave it behind; so the
    pelvis is not pulled down for the swing leg's sake."""
    # T1 may arrive straight (heel strike); a leg lifting off in T3 keeps its knee bent.
    def reach_for(knee_rad: float) -> float:
        return float(np.sqrt(body.thigh_m**2 + body.shank_m**2 + 2 * body.thigh_m * body.shank_m * np.cos(knee_rad)))

    legs = np.broadcast_to(np.asarray(leg), r.shape)        # a leg per row (or one for all)
    reach_t1 = reach_for(params.knee_swing_min_rad)       # the swing knee stays this bent until it lands
    reach_t3 = reach_for(params.knee_lift_min_rad)
    reach_land = reach_for(params.knee_heel_strike_rad)
    rows_all = _SwingRows(table, r, leg)
    a3, fy, _, _ = _swing_pose_rows(rows_all, b, params)
    dist = np.linalg.norm(a3 - hips, axis=1)
    # Only where the foot is ahead of the hip in T1 (behind it in T3): there the distance grows
    # monotonically along the curve past the point beside the hip (see _reach_root).
    ahead = (a3[:, 0] - hips[:, 0]) * np.cos(fy) + (a3[:, 1] - hips[:, 1]) * np.sin(fy)
    out = b.copy()
    soft = params.reach_soft_m
    # The T1 and T3 rows are disjoint and every step below is per row, so both are searched in
    # one search (``late`` per row): half the passes of searching them one after the other.
    picked, targets, edges, lates = [], [], [], []
    for phase, late, reach in ((1, True, reach_t1), (3, False, reach_t3)):
        # The limit engages softly: the distance kept is R - w log(1 + exp((R - d) / w)), a smooth
        # minimum of the free distance d and the reach R, so the foot slows into the limit
        # instead of stopping at it.  (The landing itself, b = 1, is never re-timed.)
        side = ahead > 0.0 if late else ahead < 0.0
        near = dist > reach - 4.0 * soft
        rows = np.nonzero(near & (table.phase[r] == phase) & (tau < 1.0) & side)[0]
        if not len(rows):
            continue
        limit = np.full(len(rows), reach)
        if not late:
            # From lift-off the allowed reach closes smoothly from the distance the leg had then.
            u = (tau[rows] - b01[rows, 0]) / np.maximum(b01[rows, 1] - b01[rows, 0], 1e-9)
            start = np.maximum(table.reach_start[r[rows], legs[rows]], reach)
            limit = reach + (start - reach) * (1.0 - _smooth(u / 0.6))
        if late:
            # Toward heel strike the allowed reach opens smoothly to the straight-leg landing.
            u = (tau[rows] - b01[rows, 0]) / np.maximum(b01[rows, 1] - b01[rows, 0], 1e-9)
            limit = reach + (reach_land - reach) * _smooth((u - 0.5) / 0.5)
        target = limit - soft * np.logaddexp(0.0, (limit - dist[rows]) / soft)
        if not late:
            # A leg lifting from standing starts at the limit: shifted so that it is not hurried.
            shift = table.reach_shift[r[rows], legs[rows]] * soft * np.log(2.0)
            target = np.where(shift > 0.0, np.minimum(limit, target + shift), target)
        edge = b01[rows, 0] if late else b01[rows, 1]
        picked.append(rows)
        targets.append(target)
        edges.append(edge * edge * (3.0 - 2.0 * edge))
        lates.append(np.full(len(rows), late))
    if not picked:
        return out
    rows, target, edge, late = (np.concatenate(x) for x in (picked, targets, edges, lates))
    out[rows] = _reach_root(rows_all.take(rows), b[rows], hips[rows], target, edge, late, dist[rows], ahead[rows],
                            params)
    return out


# The reach limit's root finder (gait_jit_parts.REACH_*, the same values): at most this many
# points per search; done within this distance under the target, or at this bracket width in b;
# the first point after b this share of the way back to the within-reach end.
REACH_ITERATIONS = 40
REACH_TOL_M = 1e-11
REACH_TOL_B = 1e-13
REACH_PROBE = 0.1


def _false_position(a: np.ndarray, fa: np.ndarray, c: np.ndarray, fc: np.ndarray) -> np.ndarray:
    """The root of the line through (a, fa), (c, fc) (signs opposite), or the midpoint where
    rounding puts it outside the open bracket."""
    with np.errstate(divide="ignore", invalid="ignore"):
        x = (a * fc - c * fa) / (fc - fa)
    inside = (np.minimum(a, c) < x) & (x < np.maximum(a, c))
    return np.where(inside, x, 0.5 * (a + c))


def _reach_root(sub: _SwingRows, b: np.ndarray, hips: np.ndarray, target: np.ndarray, edge: np.ndarray,
                late: np.ndarray, dist_b: np.ndarray, ahead_b: np.ndarray, params) -> np.ndarray:
    """The re-timed Bezier parameter of each row: the crossing of the target distance from the
    hip nearest ``b`` (beyond reach) on the stretch of the curve past the point beside the hip,
    approached from within reach; the point beside the hip where nothing past it is within
    reach (the foot waits there), or the edge where the foot is past the hip already there.
    ``edge``: the swing's parameter at the phase boundary on the hip's side.

    A safeguarded secant from b (the crossing is near it: the limit engages softly) lands within
    ``REACH_TOL_M`` under the target in ~5 points, where the 7 + 9-step bisection this replaces
    needed 16 and was quantised to 1/512 of its bracket.  Only where the crossing it finds is
    behind the hip (or there is none) is the point beside the hip found (regula falsi, Illinois
    rule, on the foot's forward offset, which changes sign there) and searched from."""
    sign = np.where(late, 1.0, -1.0)            # forward offset times this > 0: past the hip

    def at(idx: np.ndarray, x: np.ndarray):
        a, fy = _swing_ankle_rows(sub.take(idx), x, params)
        d = a - hips[idx]
        return np.linalg.norm(d, axis=1) - target[idx], sign[idx] * (d[:, 0] * np.cos(fy) + d[:, 1] * np.sin(fy))

    n = len(b)
    f_b = dist_b - target
    out = b.copy()                              # within the target at b already (a T3 shift): not re-timed
    todo = np.nonzero(f_b > 0.0)[0]
    x, f_x, g_x, found = _reach_secant(at, todo, edge[todo], np.full(len(todo), np.inf), np.zeros(len(todo)),
                                       np.zeros(len(todo), dtype=bool), b[todo], f_b[todo])
    done = found & (g_x > 0.0)
    out[todo[done]] = x[done]
    # Nothing within reach from b back to the edge: the edge, if past the hip already.
    lost = np.nonzero(~found)[0]
    x[lost] = edge[todo[lost]]
    f_x[lost], g_x[lost] = at(todo[lost], x[lost])
    past = lost[g_x[lost] > 0.0]
    out[todo[past]] = x[past]
    again = past[f_x[past] <= 0.0]
    out[todo[again]] = _reach_secant(at, todo[again], x[again], f_x[again], g_x[again],
                                     np.ones(len(again), dtype=bool), b[todo[again]], f_b[todo[again]])[0]
    # The crossing is behind the hip (or none): from the point of the curve beside the hip, where
    # the foot waits if it is out of reach there.
    rest = np.nonzero(~done & ~np.isin(np.arange(len(todo)), past))[0]
    rows = todo[rest]
    x_r, f_r, g_r = _reach_beside(at, rows, x[rest], g_x[rest], b[rows], sign[rows] * ahead_b[rows])
    out[rows] = x_r
    within = f_r <= 0.0
    w = rows[within]
    out[w] = _reach_secant(at, w, x_r[within], f_r[within], g_r[within], np.ones(len(w), dtype=bool), b[w],
                           f_b[w])[0]
    return out


def _reach_secant(at, rows: np.ndarray, ok: np.ndarray, f_ok: np.ndarray, g_ok: np.ndarray, found: np.ndarray,
                  b: np.ndarray, f_b: np.ndarray):
    """From ``b`` (f > 0) toward ``ok`` (within reach, f <= 0, where ``found``; else not evaluated):
    the secant through the last two points, aimed a little inside (at f = -REACH_TOL_M / 2),
    from b and a probe a share of the way back; bisection of the bracket [ok, bad] where the
    secant leaves it.  (ok, f, g, found) after."""
    ok, f_ok, g_ok, found = ok.copy(), f_ok.copy(), g_ok.copy(), found.copy()
    aim = 0.5 * REACH_TOL_M
    bad, x_prev, f_prev = b.copy(), b.copy(), f_b.copy()
    x = b + REACH_PROBE * (ok - b)
    searching = ~found | (f_ok < -REACH_TOL_M)
    for _ in range(REACH_ITERATIONS):
        idx = np.nonzero(searching)[0]
        if not len(idx):
            break
        xi = x[idx]
        f_x, g_x = at(rows[idx], xi)
        within = f_x <= 0.0
        w, o = idx[within], idx[~within]
        ok[w], f_ok[w], g_ok[w], found[w] = xi[within], f_x[within], g_x[within], True
        bad[o] = xi[~within]
        done = (within & (f_x >= -REACH_TOL_M)) | (np.abs(bad[idx] - ok[idx]) <= REACH_TOL_B)
        searching[idx[done]] = False
        with np.errstate(divide="ignore", invalid="ignore"):
            s = xi - (f_x + aim) * (xi - x_prev[idx]) / (f_x - f_prev[idx])
        lo, hi = np.minimum(ok[idx], bad[idx]), np.maximum(ok[idx], bad[idx])
        s = np.where((lo < s) & (s < hi), s, 0.5 * (ok[idx] + bad[idx]))
        x_prev[idx], f_prev[idx] = xi, f_x
        x[idx] = s
    return ok, f_ok, g_ok, found


def _reach_beside(at, rows: np.ndarray, lo: np.ndarray, g_lo: np.ndarray, hi: np.ndarray, g_hi: np.ndarray):
    """The point beside the hip on [lo (forward offset g <= 0), hi (g > 0)], from the side behind
    the hip: regula falsi with the Illinois rule (a side kept twice has its value halved, w_*).
    (x, f, g) there."""
    lo, g_lo, hi = lo.copy(), g_lo.copy(), hi.copy()
    w_lo, w_hi, kept = g_lo.copy(), g_hi.copy(), np.zeros(len(lo), dtype=np.int8)
    for _ in range(REACH_ITERATIONS):
        idx = np.nonzero(~((np.abs(hi - lo) <= REACH_TOL_B) | (g_lo >= -REACH_TOL_M)))[0]
        if not len(idx):
            break
        x = _false_position(lo[idx], w_lo[idx], hi[idx], w_hi[idx])
        _, g_x = at(rows[idx], x)
        past = g_x > 0.0
        p_, q_ = idx[past], idx[~past]
        hi[p_], w_hi[p_] = x[past], g_x[past]
        w_lo[p_] = np.where(kept[p_] == 1, 0.5 * w_lo[p_], w_lo[p_])
        kept[p_] = 1
        lo[q_], g_lo[q_], w_lo[q_] = x[~past], g_x[~past], g_x[~past]
        w_hi[q_] = np.where(kept[q_] == -1, 0.5 * w_hi[q_], w_hi[q_])
        kept[q_] = -1
    f_lo, g_lo = at(rows, lo)
    return lo, f_lo, g_lo


def _feet(table: PhaseTable, seg: np.ndarray, ue: np.ndarray, u: np.ndarray, *, profile: GroundProfile,
          body: Body, params, hips: np.ndarray | None = None):
    """Per leg (n, 2): ankle xyz (n, 2, 3), foot yaw, foot pitch, planted flag."""
    n = len(seg)
    ankle = np.empty((n, 2, 3))
    yaw = np.empty((n, 2))
    pitch = np.empty((n, 2))
    planted = np.zeros((n, 2), dtype=bool)
    swinging = np.zeros((n, 2), dtype=bool)
    sagittal = np.zeros((n, 2, 2))
    swing_b = np.zeros((n, 2))
    h, toe_m = body.ankle_height_m, body.toe_m
    swings = []
    for leg in (0, 1):
        mode = table.mode[seg, leg]
        fixed = np.nonzero(mode == FIXED)[0]
        if len(fixed):
            r = seg[fixed]
            p0, p1, u0 = table.pitch0[r, leg], table.pitch1[r, leg], table.roll_u0[r, leg]
            # Push-off roll: pitch ~ progress ** roll_exponent, so the nearly straight back knee
            # (whose flexion goes as the square root of the leg's shortening) bends steadily.
            local = np.clip((u[fixed] - u0) / np.maximum(1.0 - u0, 1e-9), 0.0, 1.0)
            progress = local ** table.roll_exp[r, leg]
            p = p0 + progress * (p1 - p0)
            dx, dz = rotate_sz(toe_m, -h, p)
            a_s = table.toe_sz[r, leg, 0] - dx
            fy = table.foot_yaw[r, leg]
            f = np.stack([np.cos(fy), np.sin(fy)], axis=-1)
            ankle[fixed, leg, :2] = table.place_xy[r, leg] + (a_s - table.place_s[r, leg])[:, None] * f
            ankle[fixed, leg, 2] = table.toe_sz[r, leg, 1] - dz
            yaw[fixed, leg], pitch[fixed, leg] = fy, p
            planted[fixed, leg] = True          # flat, or pivoting on its fixed toe: never sliding
        swing = np.nonzero(mode == SWING)[0]
        if len(swing):
            swings.append((swing, np.full(len(swing), leg)))
    if swings:
        # Both legs' swings in one pass (every step is per frame and leg; the reach search's
        # many small passes cost per call, not per frame).
        swing, legs = (np.concatenate(x) for x in zip(*swings))
        r = seg[swing]
        b01 = table.b01[r, legs]
        # Swing time tau in [0, 1] over T3 + T1; the Bezier parameter eases out of lift-off
        # and into the landing (smoothstep), so a nearly straight leg never has to fold or
        # unfold at once (knee flexion changes as 1/sin(knee/2) times the leg's shortening).
        tau = b01[:, 0] + ue[swing] * (b01[:, 1] - b01[:, 0])
        b = tau * tau * (3.0 - 2.0 * tau)
        if hips is not None:
            b = _reach_limited(table, r, legs, b, b01, hips[swing, legs], body, params, tau)
        a3, fy, p, a_sz = _swing_pose(table, r, legs, b, params)
        ankle[swing, legs] = a3
        yaw[swing, legs], pitch[swing, legs] = fy, p
        swinging[swing, legs] = True
        sagittal[swing, legs] = a_sz
        swing_b[swing, legs] = b
    return ankle, yaw, pitch, planted, swinging, sagittal, swing_b


def _pelvis(table: PhaseTable, seg: np.ndarray, ue: np.ndarray, *, path: Path2D, body: Body, lowered: bool):
    th = table.th[seg, 0] + ue * (table.th[seg, 1] - table.th[seg, 0])
    knee = table.r[seg, 0] + ue * (table.r[seg, 1] - table.r[seg, 0])     # pivot leg's knee (rad)
    r = np.sqrt(body.thigh_m**2 + body.shank_m**2 + 2 * body.thigh_m * body.shank_m * np.cos(knee))
    s = table.pivot[seg, 0] + r * np.sin(th)
    z = table.pivot[seg, 1] + r * np.cos(th)
    if lowered:
        k = table.lower[seg]
        z = z - (k[:, 0] * (1.0 - ue) + k[:, 1] * ue + k[:, 2] * np.sin(np.pi * ue))
    yaw = table.yaw[seg, 0] + ue * (table.yaw[seg, 1] - table.yaw[seg, 0])
    xy = path.point_at(s)
    return np.column_stack([xy, z]), yaw


def _hips(pelvis: np.ndarray, yaw: np.ndarray, half: float) -> np.ndarray:
    left = np.stack([-np.sin(yaw), np.cos(yaw), np.zeros_like(yaw)], axis=-1)
    return np.stack([pelvis + half * left, pelvis - half * left], axis=1)      # (n, 2, 3)


def _deficit_m(hips: np.ndarray, ankle: np.ndarray, reach: float) -> np.ndarray:
    """How much lower each hip must be for its ankle to be within ``reach``: (n, 2)."""
    d = ankle - hips
    horiz2 = d[..., 0] ** 2 + d[..., 1] ** 2
    drop = -d[..., 2]
    return drop - np.sqrt(np.maximum(reach * reach - horiz2, 0.0))


def prepare(table: PhaseTable, *, profile: GroundProfile, path: Path2D, body: Body, params) -> None:
    """Fill ``table.lower``: per phase, key-frame lowering at both ends and a mid-phase bump.

    Incremental: rows prepared before (a stream's table extended by a step) are kept; a row's
    start lowering is the previous row's end lowering, so rows depend only on rows before them.
    """
    m0, m, k = table.prepared_rows, len(table), params.lowering_samples
    if m0 >= m:
        return
    rows = np.arange(m0, m)
    u = np.tile(np.linspace(0.0, 1.0, k), len(rows))
    seg = np.repeat(rows, k)
    ue = _ease(u, table.ease[seg])
    pelvis, yaw = _pelvis(table, seg, ue, path=path, body=body, lowered=False)
    hips = _hips(pelvis, yaw, 0.5 * body.hip_width_m)
    ankle, foot_yaw, _, _, _, sagittal, swing_b = _feet(table, seg, ue, u, profile=profile, body=body,
                                                         params=params, hips=hips)
    deficit = _deficit_m(hips, ankle, body.leg_m - params.reach_margin_m).max(axis=1).reshape(len(rows), k)
    deficit = np.where(deficit > 0.0, deficit + 1e-4, 0.0)
    ue = ue.reshape(len(rows), k)
    lower = np.zeros((len(rows), 3))
    lower[:, 1] = deficit[:, -1]
    lower[1:, 0] = deficit[:-1, -1]
    lower[0, 0] = table.end_deficit[m0 - 1] if m0 > 0 else deficit[0, 0]
    lin = lower[:, 0, None] * (1.0 - ue) + lower[:, 1, None] * ue
    bump = np.sin(np.pi * ue[:, 1:-1])
    lower[:, 2] = np.maximum(((deficit[:, 1:-1] - lin[:, 1:-1]) / np.maximum(bump, 1e-3)).max(axis=1), 0.0)
    table.lower[m0:] = lower
    _swing_lifts(table, seg, u, hips, (ankle, foot_yaw, sagittal, swing_b), profile=profile, body=body,
                 params=params)
    table.end_deficit[m0:] = deficit[:, -1]
    table.prepared_rows = m


def _swing_pitch(table: PhaseTable, r: np.ndarray, leg: int, b: np.ndarray, shank: np.ndarray, body: Body, params):
    """The swing foot's pitch: from its toe-off pitch to a neutral ankle, then onto its landing
    pitch, always inside the ankle's range (1 degree margin)."""
    g0 = _smooth(b / table.unroll_b[r, leg])
    lb = table.land_b[r, leg]
    g1 = _smooth((b - lb) / np.maximum(1.0 - lb, 1e-9))
    # Neutral ankle, but the toe hangs at most ``swing_toe_down_rad`` below the landing pitch: a
    # folded leg over a riser would otherwise point the toe into the step above (the planner's
    # curve assumed a level foot), and lifting the ankle there jumps.
    # Half of the excess is taken out (smoothly), so the ankle turns at most half as fast as the shank.
    excess = table.pitch_ll[r, leg, 1] - params.swing_toe_down_rad - shank
    w = np.radians(10.0)
    neutral = shank + 0.5 * w * np.logaddexp(0.0, excess / w)
    want = (1.0 - g0) * table.pitch_ll[r, leg, 0] + g0 * neutral
    p = (1.0 - g1) * want + g1 * table.pitch_ll[r, leg, 1]
    margin = np.radians(1.0)
    return np.clip(p, shank + body.ankle_min_rad + margin, shank + body.ankle_max_rad - margin)


# The swing lift's rule (``_swing_lifts``; the kernels take the same values): an edge's two
# sides are the sole's passing point this far before and after the vertex (m), and the rule's
# ramps (need in m, sin(pi b)).
LIFT_EDGE_M = 1e-9
LIFT_B_JUMP_LO, LIFT_B_JUMP_HI = 0.06, 0.09
LIFT_NEED_LO_M, LIFT_NEED_HI_M = 0.005, 0.01
LIFT_SIN_LO, LIFT_SIN_HI = 0.2, 0.3


def _timing_jumps(need: np.ndarray, b: np.ndarray, t: np.ndarray, key: np.ndarray, rows: int) -> np.ndarray:
    """Per swing (``key``: its T3 row; samples in order at times ``t``, s) the need's step where
    the swing parameter b jumps (the reach limit letting a waiting foot go): between samples i,
    i + 1 the change of b less what its rate in the neighbouring intervals predicts (smooth b:
    -> 0 as the samples get closer; a jump: its size), ramped from LIFT_B_JUMP_LO to _HI, times
    the need's change there.  Returns (rows,) in m."""
    jump = np.zeros(rows)
    n = len(need)
    for i in range(n - 1):
        if key[i + 1] != key[i] or not t[i + 1] > t[i]:
            continue
        dt, db = t[i + 1] - t[i], b[i + 1] - b[i]
        left = i >= 1 and key[i - 1] == key[i] and t[i] > t[i - 1]
        right = i + 2 < n and key[i + 2] == key[i] and t[i + 2] > t[i + 1]
        if left and right:
            pred = dt * (0.5 * ((b[i] - b[i - 1]) / (t[i] - t[i - 1]) + (b[i + 2] - b[i + 1]) / (t[i + 2] - t[i + 1])))
        elif left or right:
            rate = (b[i] - b[i - 1]) / (t[i] - t[i - 1]) if left else (b[i + 2] - b[i + 1]) / (t[i + 2] - t[i + 1])
            pred = dt * rate
        else:
            continue
        w = _smooth(np.float64((abs(db - pred) - LIFT_B_JUMP_LO) / (LIFT_B_JUMP_HI - LIFT_B_JUMP_LO)))
        jump[key[i]] = max(jump[key[i]], float(w * abs(need[i + 1] - need[i])))
    return jump


def _crossings(heel: np.ndarray, toe: np.ndarray, b: np.ndarray, key: np.ndarray, sv: np.ndarray) -> tuple:
    """Virtual samples where the heel or toe passes a profile vertex between consecutive samples
    i, i + 1 of one swing (the need is discontinuous at a riser's edge and kinked at a corner,
    so its peak is there; the samples alone would miss it by their spacing times its slope):
    heel and toe linearly interpolated, the passing point at the vertex's s exactly.
    ``heel``, ``toe``: (n, 2) s, z; ``sv``: the profile's vertex s.  Returns (i, heel, toe, b)
    of each and the offsets (LIFT_EDGE_M along s on the passing point) to its edge's two sides,
    shapes (p,), (p, 2), (p, 2), (p,), (p, 2), (p, 2)."""
    same = np.nonzero(key[1:] == key[:-1])[0]
    out = []
    for which in (0, 1):
        pt = heel if which == 0 else toe
        s0, s1 = pt[same, 0], pt[same + 1, 0]
        i0 = np.searchsorted(sv, np.minimum(s0, s1), side="right")
        i1 = np.searchsorted(sv, np.maximum(s0, s1), side="right")
        count = i1 - i0
        i = np.repeat(same, count)
        v = np.repeat(i0, count) + (np.arange(count.sum()) - np.repeat(np.cumsum(count) - count, count))
        f = (sv[v] - pt[i, 0]) / (pt[i + 1, 0] - pt[i, 0])
        h = heel[i] + f[:, None] * (heel[i + 1] - heel[i])
        t = toe[i] + f[:, None] * (toe[i + 1] - toe[i])
        (h if which == 0 else t)[:, 0] = sv[v]
        side = np.zeros_like(h)
        side[:, 0] = LIFT_EDGE_M
        out.append((i, h, t, b[i] + f * (b[i + 1] - b[i]), side if which == 0 else np.zeros_like(h),
                    side if which == 1 else np.zeros_like(t)))
    return tuple(np.concatenate([o[c] for o in out]) for c in range(6))


def _lift_ratio(need, level, b, jump, lift_jump_m):
    """Per sample the rise ``sin(pi b)`` needs (m), with the rule's smooth ramps (LIFT_*)."""
    half = 0.5 * lift_jump_m
    need = need - level * (1.0 - _smooth((jump - half) / half))
    bump = np.sin(np.pi * b)
    weight = _smooth((need - LIFT_NEED_LO_M) / (LIFT_NEED_HI_M - LIFT_NEED_LO_M)) * \
        _smooth((bump - LIFT_SIN_LO) / (LIFT_SIN_HI - LIFT_SIN_LO))
    return weight * (need + 0.002) / np.maximum(bump, LIFT_SIN_HI)


def _swing_lifts(table: PhaseTable, seg: np.ndarray, u: np.ndarray, hips: np.ndarray, feet: tuple, *,
                 profile: GroundProfile, body: Body, params) -> None:
    """Per swing (its T3 and T1 rows together) the height of a ``sin(pi t)`` rise of the ankle
    that keeps the sole (at its provisional pitch) off the ground at every sample, so that the
    per-frame clearance lift rarely has anything left to do (it would jump at a riser).

    ``feet`` = (ankle, yaw, sagittal, swing b) of ``_feet`` at these samples: a leg's swing there
    was re-timed with its ``swing_lift`` as it is before this call changes it (leg by leg)."""
    ankle, foot_yaw, sagittal, swing_b = feet
    for leg in (0, 1):
        sw = np.nonzero(table.mode[seg, leg] == SWING)[0]
        if not len(sw):
            continue
        r = seg[sw]
        b, a3, fy, a_sz = swing_b[sw, leg], ankle[sw, leg], foot_yaw[sw, leg], sagittal[sw, leg]
        d = a3 - hips[sw, leg]
        c, s_ = np.cos(fy), np.sin(fy)
        d_u, d_l = d[:, 0] * c + d[:, 1] * s_, -d[:, 0] * s_ + d[:, 1] * c
        hip_rad, knee_rad, _ = leg_ik(np.zeros((len(sw), 2)), np.stack([d_u, -np.hypot(d_l, d[:, 2])], axis=-1),
                                      thigh_m=body.thigh_m, shank_m=body.shank_m)
        p = _swing_pitch(table, r, leg, b, hip_rad - knee_rad, body, params)
        hx, hz = rotate_sz(-body.heel_m, -body.ankle_height_m, p)
        tx, tz = rotate_sz(body.toe_m, -body.ankle_height_m, p)
        heel = np.stack([a_sz[:, 0] + hx, a_sz[:, 1] + hz], axis=-1)
        toe = np.stack([a_sz[:, 0] + tx, a_sz[:, 1] + tz], axis=-1)
        need = _sole_lift_m(profile, heel, toe)
        # What the terrain adds over level ground at the higher end of the swing: a toe that
        # merely brushes a level floor is left to the per-frame lift (continuous there); a riser
        # or a bump in the way is not.
        ends = table.ctrl[r, leg][:, [0, 3], 1] - body.ankle_height_m
        level = np.maximum(ends.max(axis=1) - np.minimum(a_sz[:, 1] + hz, a_sz[:, 1] + tz), 0.0)
        # ... unless the per-frame lift would jump (the sole passing a riser's edge, or the reach
        # limit letting a waiting foot go): then the whole need is covered by the smooth rise.
        # The jump is the need's step where the heel or toe passes a vertex (its two sides
        # evaluated at virtual samples there) or where b jumps, not a difference between samples,
        # which grows with their spacing; and every threshold is a smooth ramp, so that the rise
        # converges as samples are added (docs/gait.md, "Swing lift and sampling").  The virtual
        # samples' need (at the vertex: a riser's top) is where a need's peak is: a sample would
        # miss it by its spacing times its slope.
        key = np.where(table.phase[r] == 1, r - 1, r)
        i, v_heel, v_toe, v_b, d_heel, d_toe = _crossings(heel, toe, b, key, profile.vertices_sz[:, 0])
        v_need = _sole_lift_m(profile, v_heel, v_toe)
        v_level = np.maximum(ends[i].max(axis=1) - np.minimum(v_heel[:, 1], v_toe[:, 1]), 0.0)
        jump = _timing_jumps(need, b, table.t0[r] + u[sw] * table.dur[r], key, len(table))
        np.maximum.at(jump, key[i], np.abs(_sole_lift_m(profile, v_heel + d_heel, v_toe + d_toe)
                                           - _sole_lift_m(profile, v_heel - d_heel, v_toe - d_toe)))
        ratio = np.concatenate([_lift_ratio(need, level, b, jump[key], params.lift_jump_m),
                                _lift_ratio(v_need, v_level, v_b, jump[key[i]], params.lift_jump_m)])
        per_row = np.zeros(len(table))
        np.maximum.at(per_row, np.concatenate([r, r[i]]), ratio)
        # One value per swing: the T3 row and the T1 row that follows it share it.
        # (``r`` is sorted: the samples come in row order; this is np.unique without its sort.)
        swing_rows = r[np.concatenate([[True], r[1:] != r[:-1]])]
        for row in swing_rows:
            partner = row + 1 if table.phase[row] == 3 else row - 1
            if 0 <= partner < len(table) and table.mode[partner, leg] == SWING:
                value = max(per_row[row], per_row[partner], table.swing_lift[partner, leg])
                table.swing_lift[row, leg] = table.swing_lift[partner, leg] = value
            else:
                table.swing_lift[row, leg] = max(per_row[row], table.swing_lift[row, leg])


def evaluate(table: PhaseTable, frame_index: np.ndarray, *, profile: GroundProfile, path: Path2D, body: Body,
             params):
    """Frames (footfall.core.gait.Frames) at ``t = frame_index / fps``."""
    from footfall.core.gait import Frames          # the data type lives with the public API

    prepare(table, profile=profile, path=path, body=body, params=params)
    t = np.asarray(frame_index, dtype=np.float64) / params.fps
    seg = np.clip(np.searchsorted(table.t0, t, side="right") - 1, 0, len(table) - 1)
    u = np.clip((t - table.t0[seg]) / table.dur[seg], 0.0, 1.0)
    ue = _ease(u, table.ease[seg])
    pelvis, pelvis_yaw = _pelvis(table, seg, ue, path=path, body=body, lowered=True)
    hips = _hips(pelvis, pelvis_yaw, 0.5 * body.hip_width_m)
    ankle, foot_yaw, pitch, planted, swinging, sagittal, swing_b = _feet(table, seg, ue, u, profile=profile, body=body,
                                                                params=params, hips=hips)
    n = len(t)
    positions = np.empty((n, 11, 3))
    positions[:, 0] = pelvis
    angles = np.zeros((n, 7))
    rotation, adduction = np.empty((n, 2)), np.empty((n, 2))
    for leg in (0, 1):
        fy = foot_yaw[:, leg]
        d = ankle[:, leg] - hips[:, leg]
        c, s = np.cos(fy), np.sin(fy)
        d_u = d[:, 0] * c + d[:, 1] * s
        d_l = -d[:, 0] * s + d[:, 1] * c
        alpha = np.arctan2(d_l, -d[:, 2])
        d_n = np.hypot(d_l, d[:, 2])
        hip_rad, knee_rad, _ = leg_ik(np.zeros((n, 2)), np.stack([d_u, -d_n], axis=-1),
                                      thigh_m=body.thigh_m, shank_m=body.shank_m)
        sw = np.nonzero(swinging[:, leg])[0]
        if len(sw):
            # The swing foot goes from its toe-off pitch to a neutral ankle over the first part of
            # the swing, then levels onto its landing pitch; always inside the joint
            # range.  It need not follow the planner's foot pose exactly (push-off roll, landing
            # blend), so the ankle is lifted where the sole would touch the ground.
            r, b = seg[sw], swing_b[sw, leg]
            for _ in range(2):
                p = _swing_pitch(table, r, leg, b, hip_rad[sw] - knee_rad[sw], body, params)
                pitch[sw, leg] = p
                a_sz = sagittal[sw, leg]
                hx, hz = rotate_sz(-body.heel_m, -body.ankle_height_m, p)
                tx, tz = rotate_sz(body.toe_m, -body.ankle_height_m, p)
                # Lifted to a clearance of ``swing_clearance_m`` (the ground under a point off a
                # curved path's tangent line differs a little from the sagittal profile).
                m = params.swing_clearance_m
                lift = _sole_lift_m(profile, np.stack([a_sz[:, 0] + hx, a_sz[:, 1] + hz - m], axis=-1),
                                    np.stack([a_sz[:, 0] + tx, a_sz[:, 1] + tz - m], axis=-1))
                if not (lift > 0).any():
                    break
                ankle[sw, leg, 2] += lift
                sagittal[sw, leg, 1] += lift
                d = ankle[:, leg] - hips[:, leg]
                alpha = np.arctan2(d_l, -d[:, 2])
                d_n = np.hypot(d_l, d[:, 2])
                hip_rad, knee_rad, _ = leg_ik(np.zeros((n, 2)), np.stack([d_u, -d_n], axis=-1),
                                              thigh_m=body.thigh_m, shank_m=body.shank_m)
        f, w = leg_axes(fy, alpha)
        knee = hips[:, leg] + body.thigh_m * (np.sin(hip_rad)[:, None] * f - np.cos(hip_rad)[:, None] * w)
        heel, toe = foot_points(ankle[:, leg], fy, pitch[:, leg], body=body)
        base = 1 + 5 * leg
        positions[:, base], positions[:, base + 1], positions[:, base + 2] = hips[:, leg], knee, ankle[:, leg]
        positions[:, base + 3], positions[:, base + 4] = heel, toe
        angles[:, 1 + 3 * leg] = hip_rad
        angles[:, 2 + 3 * leg] = knee_rad
        angles[:, 3 + 3 * leg] = pitch[:, leg] - (hip_rad - knee_rad)
        rotation[:, leg] = fy - pelvis_yaw
        adduction[:, leg] = alpha
    support = np.where(planted[:, 0] & planted[:, 1], 0,
                       np.where(planted[:, 0], 1, np.where(planted[:, 1], 2, 3))).astype(np.int8)
    pose = np.concatenate([pelvis, yaw_quaternion_wxyz(pelvis_yaw)], axis=1)
    return Frames(t, positions, angles, pose, rotation, adduction, support,
                  table.step[seg].astype(np.int64), table.phase[seg].astype(np.int8))
