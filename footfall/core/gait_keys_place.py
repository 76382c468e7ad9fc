"""Placements of the phase table laid on the ground: tipped over breaks, seated when yawed.

A planned foot lies at its ankle s with its sole on the profile; where that is not quite so (a
convex or concave break under the foot, a foot yawed against the path on a slope) it is tipped
or raised here, once per placement, so that the push-off can pivot on its toe and no sole point
sinks into the ground (SPEC §3; docs/gait.md "Placements").
"""

from __future__ import annotations

import numpy as np

from footfall.core import turning
from footfall.core.body import Body
from footfall.core.gait_table import Placement, rotate_sz
from footfall.core.path import Path2D
from footfall.core.profile import GroundProfile


# The ground under a toe tip is read this far behind it (m; gait_jit_ground.SOLE_END_M): a toe that
# ends less than that past a riser's top edge touches the edge and pushes off there, it is not in
# the air over the step below. (A float hair past the edge had a foot planned flush with a nosing
# taken for one over a convex break: no push-off, the flat back ankle at 54 degrees of
# dorsiflexion, seeded random terrain 42/1.)
TOE_GROUND_INSIDE_M = 1e-3


def _toe_ground(profile: GroundProfile, toe_s) -> np.ndarray:
    """The ground height (the higher side at a riser) ``TOE_GROUND_INSIDE_M`` behind toe tips at
    ``toe_s`` (any shape)."""
    return profile.height_max_at(np.asarray(toe_s, dtype=np.float64) - TOE_GROUND_INSIDE_M)


def _settle(place: Placement, profile: GroundProfile, body: Body, toe_ground_z: float | None = None) -> Placement:
    """A foot laid over a convex break of the ground rests on that vertex with its toe in the
    air; tip it forward about the vertex until the toe touches too, so that the push-off can
    pivot on the toe (the heel then clears the ground a little)."""
    toe = place.toe_sz(body)
    ground = float(_toe_ground(profile, toe[0])) if toe_ground_z is None else toe_ground_z
    if toe[1] - ground <= 5e-4:
        return place
    ankle = place.ankle_sz(body)
    hx, hz = rotate_sz(-body.heel_m, -body.ankle_height_m, place.pitch)
    sv, zv = profile.vertices_sz[:, 0], profile.vertices_sz[:, 1]
    inside = (sv > ankle[0] + hx) & (sv < toe[0])
    if not inside.any():
        return place
    j = np.nonzero(inside)[0][-1]
    vertex = np.array([sv[j], zv[j]])
    if 0 < j < len(sv) - 1:
        before = (zv[j] - zv[j - 1]) / max(sv[j] - sv[j - 1], 1e-12)
        after = (zv[j + 1] - zv[j]) / max(sv[j + 1] - sv[j], 1e-12)
        if after >= before - 1e-9:
            # A concave break (a slope running onto flatter ground): the foot rests on its heel,
            # not on the vertex; tip it about the heel until the toe touches.
            vertex = ankle + np.array([hx, hz])
    lo, hi = place.pitch - np.radians(30.0), place.pitch
    for _ in range(30):                      # bisection: the toe height above ground vs tip angle
        mid = 0.5 * (lo + hi)
        c, s_ = np.cos(mid - place.pitch), np.sin(mid - place.pitch)
        rel = ankle - vertex
        a = vertex + np.array([rel[0] * c - rel[1] * s_, rel[0] * s_ + rel[1] * c])
        tx, tz = rotate_sz(body.toe_m, -body.ankle_height_m, mid)
        gap = a[1] + tz - float(profile.height_max_at(a[0] + tx))
        lo, hi = (mid, hi) if gap < 0 else (lo, mid)
    if hi <= place.pitch - np.radians(29.0):
        return place
    c, s_ = np.cos(hi - place.pitch), np.sin(hi - place.pitch)
    rel = ankle - vertex
    a = vertex + np.array([rel[0] * c - rel[1] * s_, rel[0] * s_ + rel[1] * c])
    xy = place.xy + (a[0] - place.s) * np.array([np.cos(place.yaw), np.sin(place.yaw)])
    return Placement(place.side, float(a[0]), place.ground_z, float(hi), xy, place.yaw, ankle=a)


def _seat(place: Placement, profile: GroundProfile, path: Path2D, body: Body) -> Placement:
    """Raise a placed foot whose heel or toe would sink into the ground where the foot is not
    aligned with the path (a heading still turning, paper §5.4) on a slope: the ground under a
    point is the profile at its nearest path point, so a yawed foot meets a different height."""
    from footfall.core.motion_check import path_s_m

    heading = float(path.heading_at(place.s))
    if abs(float(turning.wrap_rad(place.yaw - heading))) < 1e-9:
        return place                         # aligned with the path: its profile is the foot's ground
    ankle = place.ankle_sz(body)
    f = np.array([np.cos(place.yaw), np.sin(place.yaw)])
    ankle_xy = place.xy + (ankle[0] - place.s) * f
    pts = []
    for x in (-body.heel_m, 0.0, body.toe_m):
        dx, dz = rotate_sz(x, -body.ankle_height_m, place.pitch)
        pts.append((ankle_xy + dx * f, ankle[1] + dz))
    s = path_s_m(path, np.array([p[0] for p in pts]))
    lift = max(float(profile.height_max_at(si)) - z for si, (_, z) in zip(s, pts))
    if lift <= 2e-4:
        return place
    return Placement(place.side, place.s, place.ground_z, place.pitch, place.xy, place.yaw,
                     ankle=ankle + np.array([0.0, lift]), seat_lift=lift)


def _slope(profile: GroundProfile, s: float) -> float:
    h = profile.height_at(np.array([s - 0.01, s + 0.01]))
    return float(np.arctan2(h[1] - h[0], 0.02))


def place_feet(steps, s_all: list, side_all: list, known: list, *, profile: GroundProfile, path: Path2D, body: Body,
               params, initial_z_m: float) -> list[Placement]:
    """The placements after ``known`` (the first ones, already made) of a walk whose feet are at
    ``s_all`` (m,) on sides ``side_all`` (m,) (the two initial feet, then ``steps``): on the
    path (footfall/core/turning.py), settled (``_settle``) and seated (``_seat``), with their
    toe tips and the ground under them cached.  Headings continue from the known ones (each
    depends only on those before it)."""
    keep = len(known)
    yaws = turning.placement_yaws_rad(path, s_all, side_all, threshold_rad=params.turn_threshold_rad,
                                      known_rad=[p.yaw for p in known])
    xy = turning.placement_xy(path, s_all[keep:], np.asarray(side_all[keep:], dtype=np.float64)
                              * (0.5 * body.hip_width_m))
    init_pitch = [_slope(profile, s) for s in s_all[:2]] if keep < 2 else [0.0, 0.0]
    new = [Placement(side_all[k], s_all[k], initial_z_m if k < 2 else float(steps[k - 2].z_m),
                     init_pitch[k] if k < 2 else float(steps[k - 2].pitch_rad), xy[k - keep], float(yaws[k]))
           for k in range(keep, len(s_all))]
    if not new:
        return new
    # The ground under every new toe in one vectorised call (the settle test), then again under
    # the settled toes (the push-off test): profile look-ups dominate otherwise.
    # (Placement.toe_sz of flat placements, all at once.)
    pitch = np.array([p.pitch for p in new])
    dx, dz = rotate_sz(body.toe_m, -body.ankle_height_m, pitch)
    toes = np.stack([np.array([p.s for p in new]) + dx,
                     np.array([p.ground_z for p in new]) + body.ankle_height_m / np.cos(pitch) + dz], axis=-1)
    ground = _toe_ground(profile, toes[:, 0])
    for p, toe in zip(new, toes):
        p.toe = toe                       # (a tipped or seated copy computes its own)
    placed = [_settle(p, profile, body, float(g)) for p, g in zip(new, ground)]
    # Only a foot yawed against the path may need seating (_seat; headings in one look-up).
    heading = path.heading_at(np.array([p.s for p in placed]))
    yawed = np.abs(turning.wrap_rad(np.array([p.yaw for p in placed]) - heading)) >= 1e-9
    placed = [_seat(p, profile, path, body) if y else p for p, y in zip(placed, yawed.tolist())]
    moved = [q is not p for p, q in zip(new, placed)]
    if any(moved):
        toes = toes.copy()
        for k, (q, m) in enumerate(zip(placed, moved)):
            if m:
                toes[k] = q.toe_sz(body)
        ground = _toe_ground(profile, toes[:, 0])
    for p, toe, g in zip(placed, toes, ground.tolist()):
        p.toe, p.toe_ground_z = toe, g
    for p, down in zip(placed, _heels_down(placed, lambda x: profile.height_max_at(x), body).tolist()):
        p.heel_down = down
    return placed


def _heels_down(placed: list, ground_at, body: Body) -> np.ndarray:
    """Which placements' heels rest on the ground (within 0.5 mm), untipped and unseated: the
    feet that may strike heel first (gait_table.heel_strike_weight)."""
    ankle = np.array([p.ankle_sz(body) for p in placed], dtype=np.float64).reshape(-1, 2)
    plain = np.array([p.ankle is None and p.seat_lift == 0.0 for p in placed], dtype=bool)
    return plain & _heel_on_ground(ankle, np.array([p.pitch for p in placed]), ground_at, body)


def _heel_on_ground(ankle: np.ndarray, pitch: np.ndarray, ground_at, body: Body) -> np.ndarray:
    """Whether each foot's heel (ankle (m, 2), pitch (m,)) lies within 0.5 mm of ``ground_at``."""
    hx, hz = rotate_sz(-body.heel_m, -body.ankle_height_m, pitch)
    return np.abs(ankle[:, 1] + hz - ground_at(ankle[:, 0] + hx)) <= 5e-4


def _grouped(objects: list, walk_of: np.ndarray, fn, *values: np.ndarray) -> np.ndarray:
    """``fn(obj, *values[items of its walks])`` per distinct object (a path or profile shared by
    many walks: one call), put back in item order; ``walk_of`` (m,) each item's walk."""
    groups: dict = {}
    for w, obj in enumerate(objects):
        groups.setdefault(id(obj), (obj, []))[1].append(w)
    if len(groups) == 1:
        return fn(objects[0], *values)
    out = None
    for obj, walks in groups.values():
        sel = np.nonzero(np.isin(walk_of, walks))[0]
        part = fn(obj, *(v[sel] for v in values))
        if out is None:
            out = np.empty((len(walk_of),) + part.shape[1:], dtype=part.dtype)
        out[sel] = part
    return out


class PlacedFeet:
    """The placements of many walks (``place_feet`` of each, in one pass over all of them) as
    arrays over placement index k (m,): s, ground_z, pitch, xy (m, 2), yaw, ankle (m, 2) (as
    Placement.ankle_sz), seat_lift, toe (m, 2), toe_ground (m,); ``moved``: {k: the Placement
    that _settle or _seat made}; ``at(k)`` the Placement itself (equal to place_feet's)."""

    def __init__(self, fields: np.ndarray, initial: np.ndarray, side: np.ndarray, seg: np.ndarray, profiles: list,
                 paths: list, left: list, right: list, z0: list, body: Body, params) -> None:
        """``fields`` (steps, 3): each step's s, z, pitch (Footstep.s_m, z_m, pitch_rad) in walking
        order; ``initial`` (m,): the placements that are a walk's two initial feet; ``side`` (m,);
        walk w's placements are ``seg[w]:seg[w + 1]``."""
        from footfall.core.gait_table_jit import placement_yaws

        walks = len(seg) - 1
        walk_of = np.repeat(np.arange(walks), np.diff(seg))
        first = initial
        s = np.empty(len(walk_of))
        s[seg[:-1]], s[seg[:-1] + 1] = left, right
        s[~first] = fields[:, 0]
        ground_z = np.empty(len(s))
        ground_z[first] = np.repeat(np.asarray(z0, dtype=np.float64), 2)
        ground_z[~first] = fields[:, 1]
        # The initial feet's pitch (gait_keys_place._slope, all at once).
        s0 = s[first]
        h = _grouped(profiles, np.repeat(np.arange(walks), 2),
                     lambda g, x: g.height_at(np.stack([x - 0.01, x + 0.01], axis=-1)), s0)
        pitch = np.empty(len(s))
        pitch[first] = np.arctan2(h[:, 1] - h[:, 0], 0.02)
        pitch[~first] = fields[:, 2]
        target = _grouped(paths, walk_of, lambda q, x: q.heading_at(x), s)
        yaw = np.empty(len(s))
        placement_yaws(target, np.ascontiguousarray(side, dtype=np.int64), np.asarray(seg, dtype=np.int64),
                       float(params.turn_threshold_rad), yaw)
        xy = _grouped(paths, walk_of, lambda q, x, y: turning.placement_xy(q, x, y), s,
                      side.astype(np.float64) * (0.5 * body.hip_width_m))
        dx, dz = rotate_sz(body.toe_m, -body.ankle_height_m, pitch)
        toe = np.stack([s + dx, ground_z + body.ankle_height_m / np.cos(pitch) + dz], axis=-1)
        ground = _grouped(profiles, walk_of, _toe_ground, toe[:, 0])
        self.side, self.s, self.ground_z, self.pitch, self.xy, self.yaw = side, s, ground_z, pitch, xy, yaw
        self.toe, self.toe_ground, self.walk_of = toe, ground, walk_of
        self.ankle = np.stack([s, ground_z + body.ankle_height_m / np.cos(pitch)], axis=-1)
        self.seat_lift = np.zeros(len(s))
        self.heel_down = np.zeros(len(s), dtype=bool)     # (set below, once the feet are settled and seated)
        self.moved: dict = {}
        # Settling (a toe in the air) and seating (a foot yawed against the path) are rare: one
        # Placement each, by place_feet's own functions.
        for k in np.nonzero(~(toe[:, 1] - ground <= 5e-4))[0].tolist():
            p = self._flat(k)
            q = _settle(p, profiles[walk_of[k]], body, float(ground[k]))
            if q is not p:
                self.moved[k] = q
                self.s[k], self.pitch[k], self.xy[k], self.ankle[k] = q.s, q.pitch, q.xy, q.ankle
        heading = _grouped(paths, walk_of, lambda q, x: q.heading_at(x), self.s)
        for k in np.nonzero(np.abs(turning.wrap_rad(yaw - heading)) >= 1e-9)[0].tolist():
            p = self.at(k)
            q = _seat(p, profiles[walk_of[k]], paths[walk_of[k]], body)
            if q is not p:
                self.moved[k] = q
                self.ankle[k], self.seat_lift[k] = q.ankle, q.seat_lift
        if self.moved:
            ks = np.array(sorted(self.moved))
            self.toe[ks] = [self.moved[k].toe_sz(body) for k in ks.tolist()]
            self.toe_ground[ks] = _grouped([profiles[w] for w in walk_of[ks].tolist()], np.arange(len(ks)),
                                           _toe_ground, self.toe[ks, 0])
        for k, q in self.moved.items():
            q.toe, q.toe_ground_z = self.toe[k], float(self.toe_ground[k])
        # Heels on the ground (_heels_down, all at once; a moved foot is tipped or seated: no).
        self.heel_down = _heel_on_ground(self.ankle, self.pitch,
                                         lambda x: _grouped(profiles, walk_of, lambda g, y: g.height_max_at(y), x), body)
        if self.moved:
            self.heel_down[np.array(sorted(self.moved))] = False

    def _flat(self, k: int) -> Placement:
        p = Placement(int(self.side[k]), float(self.s[k]), float(self.ground_z[k]), float(self.pitch[k]), self.xy[k],
                      float(self.yaw[k]))
        p.toe = self.toe[k]
        p.heel_down = bool(self.heel_down[k])
        return p

    def at(self, k: int) -> Placement:
        q = self.moved.get(k)
        if q is not None:
            return q
        p = self._flat(k)
        p.toe_ground_z = float(self.toe_ground[k])
        return p
