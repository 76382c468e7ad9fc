"""The numpy reference of the swing foot (paper §5.1, §5.2): its pose on the Bezier at a parameter,
and the reach limit that re-times it to stay within the hip's reach (a safeguarded secant from the
free parameter, the point beside the hip by regula falsi where needed).

Part of the reference of footfall/core/gait_ref.py (which re-exports these names); the kernels in
gait_jit_parts.py take the same steps and constants (REACH_*).
"""

from __future__ import annotations

import numpy as np

from footfall.core.body import Body
from footfall.core.gait_keys import EASE_OUT, EASE_SMOOTH, PhaseTable


def _smooth(x: np.ndarray) -> np.ndarray:
    x = np.minimum(np.maximum(x, 0.0), 1.0)     # = np.clip, without its per-call overhead
    return x * x * (3.0 - 2.0 * x)


def _ease(u: np.ndarray, kind: np.ndarray) -> np.ndarray:
    smooth = u * u * (3.0 - 2.0 * u)
    out = u + u * u - u * u * u          # leaves at the phase's speed, arrives at rest
    return np.where(kind == EASE_SMOOTH, smooth, np.where(kind == EASE_OUT, out, u))


def _knee_bump(b: np.ndarray, b_k1: np.ndarray, span: np.ndarray) -> np.ndarray:
    """The knee lift's shape over the swing: 0 at lift-off, 1 at K1 (Bezier t ``b_k1``), 0 again
    ``span`` after it (gait_table.swing_knee_lift_m)."""
    return _smooth(b / b_k1) * (1.0 - _smooth((b - b_k1) / span))


class _SwingRows:
    """The phase-table columns of the swing at rows ``r`` of one leg, gathered once (the reach
    limit's root finder evaluates the same rows many times)."""

    __slots__ = ("c", "unroll_b", "land_b", "land_den", "off0", "off1", "lift", "pl", "lift_s", "span", "ok",
                 "span_safe", "yl", "lift_xy", "dxy", "klift", "kb", "kspan")

    def __init__(self, table: PhaseTable | None = None, r: np.ndarray | None = None,
                 leg: "int | np.ndarray" = 0, params=None) -> None:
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
        self.klift, self.kb = table.knee_lift[r, leg, 0], table.knee_lift[r, leg, 1]
        self.kspan = params.knee_lift_end * (1.0 - self.kb)

    def take(self, idx: np.ndarray) -> "_SwingRows":
        out = _SwingRows()
        for name in self.__slots__:
            setattr(out, name, getattr(self, name)[idx])
        return out


def _swing_pose(table: PhaseTable, r: np.ndarray, leg: "int | np.ndarray", b: np.ndarray, params):
    """Swing ankle at Bezier parameters ``b`` of rows ``r``: world (k, 3), yaw, pitch, sagittal (k, 2)."""
    return _swing_pose_rows(_SwingRows(table, r, leg, params), b, params)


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
    a_sz[:, 1] += g.lift * np.sin(np.pi * b) + g.klift * _knee_bump(b, g.kb, g.kspan)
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
    a3[:, 2] = a_sz[:, 1] + (g.lift * np.sin(np.pi * b) + g.klift * _knee_bump(b, g.kb, g.kspan))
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
    rows_all = _SwingRows(table, r, leg, params)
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
