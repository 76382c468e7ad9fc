"""The phase tables of many walks at once, each equal bit for bit to its own ``build_table`` (paper §5.1).

A crowd (``footfall.core.gait.generate_frames_batch``) needs one phase table per agent.  Built
one at a time, every table pays numpy's fixed cost per call on arrays of a few hundred steps,
a hundred times.  Here the array work is done once over all walks' steps concatenated:

* the placements of each walk (gait_keys_place.place_feet, per walk: each has its own path and
  profile, and the headings are sequential), gathered into one ``Places``;
* which placement each foot lifts from and stands on, for every step of every walk (the
  walks' placement indices offset, in arrays);
* every step's key poses and push-offs in one ``step_keys`` and every row's columns in one
  ``middle_columns`` (each walk's first step continues from its own start row and time);
* per walk, only what is per walk in ``build_table`` too: its start row, its last step's stance
  foot and its end (gait_keys_ends._start_rows, _end_poses and gait_keys._last_steps, the same code; the last step's keys are
  step_keys', gait_table_steps.last_step_keys, as in build_table);
* the columns of all tables in one array each (start rows, the steps' block, end rows put in
  place by index); each table's columns are views of them (``PhaseTable.from_columns``).

Every value comes from the same operations on the same inputs as in ``build_table`` (numpy's
element-wise functions give the same bits at any position of any array; the times are added up
in the same order), so each table equals its own build (tests/core/test_gait_tables_many.py).
The tables carry neither placements nor snapshots: a stream resumed from one rebuilds its rows,
which gives the same table (tested).
"""

from __future__ import annotations

import itertools
import operator
from collections.abc import Sequence

import numpy as np

from footfall.core.body import Body
from footfall.core.gait_keys import _last_steps, build_table
from footfall.core.gait_keys_ends import _end_poses, _start_rows
from footfall.core.gait_keys_place import PlacedFeet
from footfall.core.gait_table import PhaseTable, _gather, reach_m
from footfall.core.gait_table_steps import Places, last_step_keys, levels_of, middle_columns, step_keys
from footfall.core.path import Path2D
from footfall.core.profile import GroundProfile

__all__ = ["build_tables"]

_INT_COLUMNS = {"ease": np.int64, "mode": np.int64, "phase": np.int8, "step": np.int64}
_FIELDS = operator.attrgetter("s_m", "z_m", "pitch_rad", "rise_m")


def build_tables(steps: Sequence[Sequence], *, profiles: Sequence[GroundProfile], paths: Sequence[Path2D],
                 initial_left_s_m: Sequence[float], initial_right_s_m: Sequence[float],
                 initial_z_m: Sequence[float], body: Body, params) -> list[PhaseTable]:
    """The complete phase tables (``build_table(..., complete=True)``) of walks ``steps[a]`` (each
    a sequence of plan Footsteps) on ``profiles[a]`` along ``paths[a]`` from the initial stance
    ``initial_*[a]``, with a shared ``body`` and ``params``: one table per walk, equal to its own
    build bit for bit (see the module docstring).  Raises ValueError when the sequences'
    lengths differ."""
    steps = [list(s) for s in steps]
    lists = {"profiles": list(profiles), "paths": list(paths), "initial_left_s_m": list(initial_left_s_m),
             "initial_right_s_m": list(initial_right_s_m), "initial_z_m": list(initial_z_m)}
    if any(len(v) != len(steps) for v in lists.values()):
        counts = ", ".join(f"{len(v)} {k}" for k, v in lists.items())
        raise ValueError(f"build_tables: {len(steps)} step sequences but {counts} (one of each per walk)")
    profiles, paths = lists["profiles"], lists["paths"]
    left, right, z0 = lists["initial_left_s_m"], lists["initial_right_s_m"], lists["initial_z_m"]
    out: list[PhaseTable | None] = [None] * len(steps)
    arrays = params.heel_rise_t1 >= 1.0 and params.level_push_off.heel_rise_t1 >= 1.0
    many = [a for a in range(len(steps)) if steps[a] and arrays]
    for a in sorted(set(range(len(steps))) - set(many)):   # no steps (one standing row), or the per-step pass
        out[a] = build_table(steps[a], profile=profiles[a], path=paths[a], body=body, params=params,
                             initial_left_s_m=left[a], initial_right_s_m=right[a], initial_z_m=z0[a],
                             complete=True)
    if many:
        for a, table in zip(many, _many([steps[a] for a in many], [profiles[a] for a in many],
                                        [paths[a] for a in many], [left[a] for a in many],
                                        [right[a] for a in many], [z0[a] for a in many], body, params)):
            out[a] = table
    return out


def _many(steps: list, profiles: list, paths: list, left: list, right: list, z0: list, body: Body,
          params) -> list[PhaseTable]:
    """build_tables of walks that all have steps, on the array path."""
    d_stand = reach_m(params.knee_standing_rad, body)
    n_steps = np.array([len(st) for st in steps], dtype=np.int64)
    starts = np.cumsum(n_steps) - n_steps                      # each walk's first step in the arrays
    n = int(n_steps.sum())
    walk_of = np.repeat(np.arange(len(steps)), n_steps)
    local = np.arange(n) - starts[walk_of]                      # the step's index in its walk
    # Every step's fields in one pass (the values build_table reads, as float64).
    flat_steps = [x for st in steps for x in st]
    # (fromiter and concatenate: np.array of 20,000 tuples or (4, 2) arrays inspects each one
    # for its shape first, 1.5 times as long)
    fields = np.fromiter(itertools.chain.from_iterable(map(_FIELDS, flat_steps)), dtype=np.float64,
                         count=4 * n).reshape(-1, 4)                                        # s, z, pitch, rise
    ctrl = np.concatenate([x.swing_control_points_sz for x in flat_steps], dtype=np.float64,
                          casting="same_kind").reshape(-1, 4, 2)
    side = np.fromiter((1 if x.foot == "left" else -1 for x in flat_steps), dtype=np.int64, count=n)
    seg = np.concatenate([[0], np.cumsum(n_steps + 2)])         # each walk's placements
    initial = np.zeros(int(seg[-1]), dtype=bool)
    initial[seg[:-1]] = initial[seg[:-1] + 1] = True
    side_all = np.empty(len(initial), dtype=np.int64)
    side_all[initial] = np.tile([1, -1], len(steps))
    side_all[~initial] = side
    sides = [side_all[a:b].tolist() for a, b in zip(seg[:-1].tolist(), seg[1:].tolist())]
    feet = PlacedFeet(fields[:, :3], initial, side_all, seg, profiles, paths, left, right, z0, body, params)
    base = seg[:-1][walk_of]                                    # the step's walk's first placement
    land = base + 2 + local
    # The placement each foot stands on before each step: the latest of its side so far, or its
    # initial one (index 0 left, 1 right), as middle_rows' bookkeeping (walks never mix: a
    # walk's indices are above every earlier walk's).
    before = []
    for foot, own in ((1, 0), (-1, 1)):
        latest = np.maximum.accumulate(np.where(side == foot, land, -1))
        before.append(np.maximum(np.concatenate([[-1], latest[:-1]]), base + own))
    lift = np.where(side == 1, before[0], before[1])
    stance = np.where(side == 1, before[1], before[0])
    # Each walk's start row (S), all in one call; ``first``: per walk the state its first step
    # starts from (t, K3, yaw, roll pitch, ankle, angle).
    start_rows, first = _start_rows([{1: feet.at(k), -1: feet.at(k + 1)} for k in seg[:-1].tolist()],
                                    [sd[2] for sd in sides], fields[starts, 0], body, params, d_stand)
    walks = [(st, sides[w], [start_rows[w]], first[w]) for w, st in enumerate(steps)]
    durations = params.timing.phase_durations_s(fields[:, 3])
    pl = Places.from_arrays(feet.s, feet.pitch, feet.xy, feet.yaw, feet.ankle, feet.toe, feet.toe_ground,
                            feet.seat_lift, feet.heel_down)
    keys = step_keys(flat_steps, np.arange(n), lift, stance, land, side, pl, durations, body, params,
                     levels_of(pl, params), ctrl=ctrl, rise=fields[:, 3])
    keys.i = local
    # All tables in one set of columns: per walk its start row, its steps' T3, T1, T2 rows (the
    # last step's T2 is where its end rows go: they overwrite it) and room for two end rows.
    row_lo = 3 * starts + 2 * np.arange(len(walks))
    dst = (row_lo + 1)[walk_of, None] + 3 * local[:, None] + np.arange(3)
    cols, times = middle_columns(
        keys, pl, t0=np.array([f[0] for f in first]), k3_first=np.array([f[1] for f in first], dtype=np.float64),
        roll_first=(np.array([f[3] for f in first], dtype=np.float64),
                    np.array([f[4] for f in first], dtype=np.float64), np.array([f[5] for f in first])),
        yaw_first=np.array([f[2] for f in first], dtype=np.float64), body=body, params=params, starts=starts,
        rows_at=(dst, int(3 * n + 2 * len(walks))))
    last = starts + n_steps - 1
    # Each walk's feet before its last step and where it lands; the standing poses that end the
    # walks in one call (gait_keys._end_poses).
    ends = [({1: feet.at(b0), -1: feet.at(b1)}, feet.at(k), sd)
            for b0, b1, k, sd in zip(before[0][last].tolist(), before[1][last].tolist(), land[last].tolist(),
                                     side[last].tolist())]
    end_poses, final_pitch = _end_poses([e[1] for e in ends], [e[0][-e[2]] for e in ends], body, params, d_stand)
    tables_times = []
    for w, (st, walk_sides, rows, start) in enumerate(walks):   # each walk's last step and end
        q = int(last[w])
        lo, hi = int(starts[w]), q + 1
        if q > lo:                       # the step before the last: where the last starts
            state = (keys.k3[q - 1], float(times["yaw_k2"][q - 1]),
                     (float(keys.pitch3[q - 1]), keys.ankle3[q - 1], float(keys.angle3[q - 1])))
        else:
            state = (np.asarray(start[1], dtype=np.float64), start[2], tuple(start[3:]))
        current, landing, _ = ends[w]
        lift_off_s, k1_s = times["start"][lo:hi].tolist(), times["k1_s"][lo:hi].tolist()
        final_start_s = times["final_s"][lo:hi].tolist()
        end = _last_steps(st, len(st) - 1, current, walk_sides, {len(st) + 1: landing}, durations[lo:hi], rows,
                          lift_off_s, k1_s, final_start_s, [], float(times["final_s"][q]), state[0], state[1],
                          state[2], cols, int(dst[q, 1]), 0, True, body, params, last_step_keys(keys, q),
                          (end_poses[w], final_pitch[w]))
        tables_times.append((end, lift_off_s, k1_s, final_start_s))
    return _assemble(walks, cols, row_lo, 3 * n_steps, tables_times)


def _assemble(walks: list, cols: dict, row_lo: np.ndarray, n_block: np.ndarray, times: list) -> list[PhaseTable]:
    """Each walk's start and end rows put into the columns (rows ``row_lo`` and from ``row_lo +
    n_block`` on); the tables are views of them."""
    dict_rows = [row for w in walks for row in w[2]]
    n_dict = [len(w[2]) for w in walks]                                  # start row + end rows
    dict_dst = np.concatenate([[lo] + list(range(lo + b, lo + b + d - 1))
                               for lo, b, d in zip(row_lo.tolist(), n_block.tolist(), n_dict)])
    dicts = _gather(dict_rows)
    # Rows no table covers (room for a second end row that a walk did not need) are set to 0.
    spare = np.array([lo + b + 1 for lo, b, d in zip(row_lo.tolist(), n_block.tolist(), n_dict) if d == 2],
                     dtype=np.int64)
    big = {}
    for name in PhaseTable.COLUMNS:
        column = cols[name]
        column[dict_dst] = dicts[name]
        column[spare] = 0.0
        big[name] = column.astype(_INT_COLUMNS[name]) if name in _INT_COLUMNS else column
    big["t_end"] = big["t0"] + big["dur"]
    big["end_deficit"] = np.zeros(len(big["t0"]))
    tables = []
    for w, (lo, length) in enumerate(zip(row_lo.tolist(), (n_block + np.array(n_dict) - 1).tolist())):
        end, lift_off_s, k1_s, final_start_s = times[w]
        table = PhaseTable.from_columns({name: v[lo:lo + length] for name, v in big.items()}, horizon_s=end,
                                        end_s=end, lift_off_s=lift_off_s, final_start_s=final_start_s, k1_s=k1_s,
                                        block=(big, lo))
        tables.append(table)
    return tables
