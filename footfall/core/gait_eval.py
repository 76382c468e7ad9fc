"""Evaluate phase tables at frame times: pelvis arcs, feet, 3-D two-link IK (paper §5.1).

The public entry of the lowering pass (``prepare``) and the frame evaluation (``evaluate``,
``evaluate_many`` for many agents at once).  The work runs in one compiled loop per call
(footfall/core/gait_jit.py) over the samples or frames of every agent; the numpy reference it
reproduces, and the description of the motion between key frames (the pelvis on its arc about
the stance ankle, lowered where a leg would overstretch; the swing ankle on its Bezier, re-timed
to stay within reach; the sole lifted off the ground; each leg by IK in its own plane), is
footfall/core/gait_ref.py.  ``compiled=False`` runs the reference instead (tests compare both).

Many agents: their tables' columns are concatenated row-wise, their profiles' vertices and
paths' legs likewise, and one kernel call evaluates everything (a Python loop per agent would
pay numba's dispatch and numpy's small-call costs 100 times).
"""

from __future__ import annotations

import functools
from collections.abc import Sequence

import numpy as np

from footfall.core import gait_ref
from footfall.core.body import Body
from footfall.core.gait_jit import evaluate_agents, prepare_agents
from footfall.core.gait_jit_parts import N_CONSTANTS
from footfall.core.gait_keys import PhaseTable
from footfall.core.path import Path2D
from footfall.core.profile import GroundProfile

__all__ = ["prepare", "prepare_many", "evaluate", "evaluate_many", "frame_buffers", "constants"]

# Column groups passed to the kernels (names of PhaseTable columns), see gait_jit_parts.
_PV = ("t0", "dur", "ease", "phase", "step", "pivot", "r", "th", "yaw", "lower")
_FX = ("mode", "place_s", "place_xy", "foot_yaw", "toe_sz", "pitch0", "pitch1", "roll_u0", "roll_exp", "toe_pitch",
       "heel_pivot")
_SW = ("ctrl", "unroll_b", "land_b", "off0", "off1", "swing_lift", "pitch_ll", "lift_s", "land_s", "yaw_ll",
       "lift_xy", "land_xy", "b01", "reach_start", "reach_shift", "knee_lift")
_INT = {"ease": np.int64, "mode": np.int64, "phase": np.int8, "step": np.int64}
_WRITTEN = ("lower", "swing_lift", "end_deficit")       # what prepare fills
_COLUMNS = _PV + _FX + _SW + ("end_deficit",)


_BY_ID: dict = {}       # id -> (object, arrays derived from it): per-call inputs reused (a stream
                        # evaluates the same profile, path, body and params at every step)


def _by_id(key: tuple, objects: tuple, make):
    hit = _BY_ID.get(key)
    if hit is not None and all(a is b for a, b in zip(hit[0], objects)):
        return hit[1]
    if len(_BY_ID) > 512:
        _BY_ID.clear()
    value = make()
    _BY_ID[key] = (objects, value)
    return value


def constants(body: Body, params) -> np.ndarray:
    """The kernels' constants (gait_jit_parts.K_*), computed by the reference's expressions."""
    return _by_id(("kc", id(body), id(params)), (body, params), lambda: _constants(body, params))


def _constants(body: Body, params) -> np.ndarray:
    l1, l2 = body.thigh_m, body.shank_m

    def reach_for(knee_rad: float) -> float:        # gait_ref._reach_limited.reach_for
        return float(np.sqrt(l1**2 + l2**2 + 2 * l1 * l2 * np.cos(knee_rad)))

    soft = params.reach_soft_m
    reach_t1, reach_t3 = reach_for(params.knee_swing_min_rad), reach_for(params.knee_lift_min_rad)
    w = float(np.radians(10.0))
    kc = np.array([
        l1, l2, l1**2 + l2**2, 2 * l1 * l2, 0.5 * body.hip_width_m, body.ankle_height_m, body.heel_m, body.toe_m,
        body.ankle_min_rad, body.ankle_max_rad, reach_t1, reach_t3, reach_for(params.knee_heel_strike_rad), soft,
        params.offset_fade_b, params.swing_toe_down_rad, body.leg_m - params.reach_margin_m,
        params.swing_clearance_m, params.lift_jump_m, params.fps, reach_t1 - 4.0 * soft, reach_t3 - 4.0 * soft,
        float(np.log(2.0)), w, 0.5 * w, float(np.radians(1.0)), l1**2, l2**2, 2.0 * l1, 2.0 * l2, body.ball_m,
        body.toe_m - body.ball_m, params.toe_straight_b, params.knee_lift_end, params.pelvic_tilt_rad],
        dtype=np.float64)
    assert len(kc) == N_CONSTANTS
    kc.setflags(write=False)
    return kc


def _normalised(table: PhaseTable) -> PhaseTable:
    """The table's columns as the kernels take them (C-contiguous, float64 or the integer
    types); converted in place on the table, so that prepare's writes land in its own arrays."""
    for name in _COLUMNS:
        arr = getattr(table, name)
        dtype = _INT.get(name, np.float64)
        if arr.dtype != dtype or not arr.flags.c_contiguous:
            setattr(table, name, np.ascontiguousarray(arr, dtype=dtype))
    return table


def _groups(src) -> tuple[tuple, tuple, tuple]:
    return (tuple(src[n] for n in _PV), tuple(src[n] for n in _FX), tuple(src[n] for n in _SW))


def _world(profiles: Sequence[GroundProfile], paths: Sequence[Path2D]):
    """The profiles' vertices (n, 2) and the paths' rows (n, 5) concatenated (each distinct object
    once), with per agent: profile vertices lo, hi; path rows lo and leg count."""
    prof, prof_lo, prof_hi = _stacked(profiles, _profile_rows)
    pth, path_lo, path_hi = _stacked(paths, _path_rows)
    return prof, prof_lo, prof_hi, pth, path_lo, path_hi - path_lo - 1


def _stacked(objects, rows_of):
    distinct: dict[int, int] = {}
    blocks = []
    for obj in objects:
        if id(obj) not in distinct:
            distinct[id(obj)] = len(blocks)
            blocks.append(_by_id(("rows", id(obj)), (obj,), lambda o=obj: rows_of(o)))
    counts = np.array([len(b) for b in blocks], dtype=np.int64)
    hi = np.cumsum(counts)
    which = np.array([distinct[id(o)] for o in objects], dtype=np.int64)
    allrows = blocks[0] if len(blocks) == 1 else np.concatenate(blocks)
    return allrows, (hi - counts)[which], hi[which]


def _profile_rows(profile: GroundProfile) -> np.ndarray:
    return np.ascontiguousarray(profile.vertices_sz)


def _path_rows(path: Path2D) -> np.ndarray:
    # n_legs + 1 rows [cum s, cos, sin of the leg's heading (0 on the last row), waypoint x, y];
    # cos and sin by numpy, as Path2D.point_at computes them.
    cum = path.cumulative_s_m
    head = np.append(path.heading_at(cum[:-1]), 0.0)
    return np.column_stack([cum, np.cos(head), np.sin(head), path.waypoints_xy])


@functools.lru_cache(maxsize=8)
def _samples_u(k: int) -> np.ndarray:
    u = np.linspace(0.0, 1.0, k)
    u.setflags(write=False)
    return u


def prepare(table: PhaseTable, *, profile: GroundProfile, path: Path2D, body: Body, params,
            compiled: bool = True) -> None:
    """Fill ``table.lower`` (per phase: key-frame lowering at both ends and a mid-phase bump) and
    ``table.swing_lift``; incremental (rows prepared before are kept), see gait_ref.prepare."""
    if not compiled:
        gait_ref.prepare(table, profile=profile, path=path, body=body, params=params)
        return
    _prepare_many([table], [profile], [path], body, params)


def prepare_many(tables: Sequence[PhaseTable], profiles: Sequence[GroundProfile], paths: Sequence[Path2D],
                 body: Body, params) -> None:
    """``prepare`` for many agents in one kernel call."""
    if len(tables):
        _prepare_many(tables, profiles, paths, body, params, _layout(tables))


def _layout(tables: Sequence[PhaseTable]) -> tuple[dict, np.ndarray, bool]:
    """The kernels' view of the tables: the columns, each table's first row in them, and whether
    they are a copy (then what prepare writes must be copied back into the tables).

    One table: its own columns.  Tables whose columns are row ranges of the same arrays (as
    gait_tables_many.build_tables makes them): those arrays, read and written in place; copying
    100 agents' columns together was ~50 MB and a quarter of a batch's time.  Otherwise the
    columns concatenated."""
    if len(tables) == 1:
        one = _normalised(tables[0])
        return {n: getattr(one, n) for n in _COLUMNS}, np.zeros(1, dtype=np.int64), False
    shared = _blocked(tables)
    if shared is not None:
        return shared[0], shared[1], False
    for t in tables:
        _normalised(t)
    lengths = np.array([len(t) for t in tables], dtype=np.int64)
    return ({n: np.concatenate([getattr(t, n) for t in tables]) for n in _COLUMNS}, np.cumsum(lengths) - lengths,
            True)


def _blocked(tables: Sequence[PhaseTable]) -> tuple[dict, np.ndarray] | None:
    """The block every table says its columns are rows of (PhaseTable.from_columns ``block``),
    checked cheaply (each column still a view of that block's storage, each table's first
    row where it says); None for tables built one at a time."""
    block = getattr(tables[0], "block", None)
    if block is None:
        return None
    big = block[0]
    owners = {}
    for name in _COLUMNS:
        arr = big.get(name)
        if not isinstance(arr, np.ndarray) or arr.dtype != _INT.get(name, np.float64) or not arr.flags.c_contiguous:
            return None
        owners[name] = arr if arr.base is None else arr.base
    starts = np.empty(len(tables), dtype=np.int64)
    t0 = big["t0"]
    for i, t in enumerate(tables):
        b = getattr(t, "block", None)
        if b is None or b[0] is not big or not 0 <= b[1] <= len(t0) - len(t):
            return None
        for name in _COLUMNS:
            if getattr(t, name).base is not owners[name]:
                return None
        if len(t) and not np.shares_memory(t.t0[:1], t0[b[1]:b[1] + 1]):
            return None
        starts[i] = b[1]
    return big, starts


def _prepare_many(tables: Sequence[PhaseTable], profiles, paths, body: Body, params, layout: tuple | None = None,
                  world: tuple | None = None) -> None:
    if all(t.prepared_rows >= len(t) for t in tables):
        return
    cat, row_lo, copied = _layout(tables) if layout is None else layout
    lengths = np.array([len(t) for t in tables], dtype=np.int64)
    row_hi = row_lo + lengths
    row_m0 = row_lo + np.array([t.prepared_rows for t in tables], dtype=np.int64)
    prof, prof_lo, prof_hi, pth, path_lo, path_n = _world(profiles, paths) if world is None else world
    pv, fx, sw = _groups(cat)
    prepare_agents(pv, fx, sw, prof, pth, constants(body, params), _samples_u(params.lowering_samples), row_lo,
                   row_m0, row_hi, prof_lo, prof_hi, path_lo, path_n, cat["end_deficit"])
    for i, t in enumerate(tables):
        if copied:
            for name in _WRITTEN:
                getattr(t, name)[:] = cat[name][row_lo[i]:row_hi[i]]
        t.prepared_rows = len(t)


def evaluate(table: PhaseTable, frame_index: np.ndarray, *, profile: GroundProfile, path: Path2D, body: Body,
             params, compiled: bool = True):
    """Frames (footfall.core.gait.Frames) at ``t = frame_index / fps``."""
    if not compiled:
        return gait_ref.evaluate(table, frame_index, profile=profile, path=path, body=body, params=params)
    return evaluate_many([table], [frame_index], profiles=[profile], paths=[path], body=body, params=params)[0]


# The output arrays of the frame evaluation: (trailing shape, dtype) of positions_m, angles_rad,
# pelvis_pose, rotation, adduction, support, step_index, phase, toe_angles_rad (footfall.core.gait.Frames).
_OUT = (((11, 3), np.float64), ((7,), np.float64), ((7,), np.float64), ((2,), np.float64), ((2,), np.float64),
        ((), np.int8), ((), np.int64), ((), np.int8), ((2,), np.float64))


def frame_buffers(n: int) -> tuple[np.ndarray, ...]:
    """Output arrays for ``n`` frames (442 bytes a frame) to pass to ``evaluate_many(out=...)``
    call after call.  Fresh arrays cost their page faults on first write (here about 120 ns a
    frame with 4 KiB pages, and the first large allocation with transparent huge pages
    (numpy madvises arrays >= 4 MiB) stalled up to 0.7 s compacting memory); reused ones do not."""
    return tuple(np.empty((n, *shape), dtype) for shape, dtype in _OUT)


def evaluate_many(tables: Sequence[PhaseTable], frame_indices: Sequence[np.ndarray], *,
                  profiles: Sequence[GroundProfile], paths: Sequence[Path2D], body: Body, params,
                  out: Sequence[np.ndarray] | None = None) -> list:
    """``evaluate`` for many agents in one kernel call: a Frames per agent (views of shared arrays).

    ``out``: arrays from ``frame_buffers(m)`` with m >= the total frame count, written instead of
    new ones; the Frames returned are views of them (valid until the next call that reuses them)."""
    from footfall.core.gait import Frames          # the data type lives with the public API

    if not len(tables):
        return []
    layout = _layout(tables)
    cat, row_lo, _ = layout
    world = _world(profiles, paths)
    _prepare_many(tables, profiles, paths, body, params, layout, world)
    ts = [np.asarray(f, dtype=np.float64) / params.fps for f in frame_indices]
    counts = np.array([len(t) for t in ts], dtype=np.int64)
    frame_hi = np.cumsum(counts)
    frame_lo = frame_hi - counts
    t = ts[0] if len(ts) == 1 else np.concatenate(ts)
    n = len(t)
    row_hi = row_lo + np.array([len(x) for x in tables], dtype=np.int64)
    prof, prof_lo, prof_hi, pth, path_lo, path_n = world
    out = frame_buffers(n) if out is None else _checked_out(out, n)
    pv, fx, sw = _groups(cat)
    evaluate_agents(pv, fx, sw, prof, pth, constants(body, params), t, frame_lo, frame_hi, row_lo, row_hi,
                    prof_lo, prof_hi, path_lo, path_n, *out)
    return [Frames(t[a:b], *(x[a:b] for x in out)) for a, b in zip(frame_lo.tolist(), frame_hi.tolist())]


def _checked_out(out: Sequence[np.ndarray], n: int) -> tuple[np.ndarray, ...]:
    """The first ``n`` rows of caller-supplied output arrays, checked against frame_buffers' layout."""
    if len(out) != len(_OUT):
        raise ValueError(f"evaluate_many out: expected the {len(_OUT)} arrays of frame_buffers, got {len(out)}")
    views = []
    for i, (arr, (shape, dtype)) in enumerate(zip(out, _OUT)):
        if (not isinstance(arr, np.ndarray) or arr.dtype != dtype or arr.shape[1:] != shape or len(arr) < n
                or not arr.flags.c_contiguous or not arr.flags.writeable):
            raise ValueError(f"evaluate_many out[{i}]: expected a writeable C-contiguous {np.dtype(dtype).name} "
                             f"array of shape (>= {n}, {', '.join(map(str, shape))}), got "
                             f"{getattr(arr, 'dtype', type(arr).__name__)} {getattr(arr, 'shape', '')}")
        views.append(arr[:n])
    return tuple(views)
