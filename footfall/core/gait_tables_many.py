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
  foot and its end (gait_keys._start_row, _last_steps, the same code);
* the columns of all tables in one array each (start rows, the steps' block, end rows put in
  place by index); each table's columns are views of them (``PhaseTable.from_columns``).

Every value comes from the same operations on the same inputs as in ``build_table`` (numpy's
element-wise functions give the same bits at any position of any array; the times are added up
in the same order), so each table equals its own build (tests/core/test_gait_tables_many.py).
The tables carry their placements but no snapshots: a stream resumed from one rebuilds its
rows (and reuses the placements), which gives the same table.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from footfall.core.body import Body
from footfall.core.gait_keys import _last_steps, _standing, _start_row, build_table
from footfall.core.gait_keys_place import place_feet
from footfall.core.gait_table import PhaseTable, _gather, reach_m
from footfall.core.gait_table_steps import Places, levels_of, middle_columns, step_keys
from footfall.core.path import Path2D
from footfall.core.profile import GroundProfile

__all__ = ["build_tables"]

_INT_COLUMNS = {"ease": np.int64, "mode": np.int64, "phase": np.int8, "step": np.int64}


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
    for a in range(len(steps)):
        if a not in many:                # no steps (one standing row), or the per-step pass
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
    walks = []
    all_places: list = []
    for st, profile, path, l0, r0, z in zip(steps, profiles, paths, left, right, z0):
        s_all = [float(l0), float(r0)] + [float(x.s_m) for x in st]
        side_all = [1, -1] + [1 if x.foot == "left" else -1 for x in st]
        places = place_feet(st, s_all, side_all, [], profile=profile, path=path, body=body, params=params,
                            initial_z_m=z)
        rows: list = []
        current = {1: places[0], -1: places[1]}
        start = _start_row(rows, current, side_all, st, body, params, _standing(places[0], places[1], body, d_stand),
                           d_stand)
        walks.append((st, side_all, places, rows, start, len(all_places)))
        all_places += places
    n_steps = np.array([len(st) for st in steps], dtype=np.int64)
    starts = np.cumsum(n_steps) - n_steps                      # each walk's first step in the arrays
    n = int(n_steps.sum())
    walk_of = np.repeat(np.arange(len(steps)), n_steps)
    local = np.arange(n) - starts[walk_of]                      # the step's index in its walk
    base = np.array([w[5] for w in walks], dtype=np.int64)[walk_of]   # its walk's first placement
    side = np.array([sd for w in walks for sd in w[1][2:]], dtype=np.int64)
    land = base + 2 + local
    # The placement each foot stands on before each step: the latest of its side so far, or its
    # initial one (index 0 left, 1 right), as middle_rows' bookkeeping (walks never mix: a
    # walk's indices are above every earlier walk's).
    before = []
    for foot, initial in ((1, 0), (-1, 1)):
        latest = np.maximum.accumulate(np.where(side == foot, land, -1))
        before.append(np.maximum(np.concatenate([[-1], latest[:-1]]), base + initial))
    lift = np.where(side == 1, before[0], before[1])
    stance = np.where(side == 1, before[1], before[0])
    flat_steps = [x for w in walks for x in w[0]]
    durations = params.timing.phase_durations_s([float(x.rise_m) for x in flat_steps])
    pl = Places(all_places, body)
    keys = step_keys(flat_steps, np.arange(n), lift, stance, land, side, pl, durations, body, params,
                     levels_of(pl, params))
    keys.i = local
    first = [w[4] for w in walks]                               # (t, K3, yaw, roll pitch, ankle, angle)
    cols, times = middle_columns(
        keys, pl, t0=np.array([f[0] for f in first]), k3_first=np.array([f[1] for f in first], dtype=np.float64),
        roll_first=(np.array([f[3] for f in first], dtype=np.float64),
                    np.array([f[4] for f in first], dtype=np.float64), np.array([f[5] for f in first])),
        yaw_first=np.array([f[2] for f in first], dtype=np.float64), body=body, params=params, starts=starts)
    last = starts + n_steps - 1
    tables_times = []
    for w, (st, side_all, places, rows, start, p0) in enumerate(walks):
        q = int(last[w])
        lo, hi = int(starts[w]), q + 1
        if q > lo:                       # the step before the last: where the last starts
            state = (keys.k3[q - 1], float(times["yaw_k2"][q - 1]),
                     (float(keys.pitch3[q - 1]), keys.ankle3[q - 1], float(keys.angle3[q - 1])))
        else:
            state = (np.asarray(start[1], dtype=np.float64), start[2], tuple(start[3:]))
        current = {1: all_places[int(before[0][q])], -1: all_places[int(before[1][q])]}
        lift_off_s, k1_s = times["start"][lo:hi].tolist(), times["k1_s"][lo:hi].tolist()
        final_start_s = times["final_s"][lo:hi].tolist()
        end = _last_steps(st, len(st) - 1, current, side_all, places, durations[lo:hi], rows, lift_off_s, k1_s,
                          final_start_s, [], float(times["final_s"][q]), state[0], state[1], state[2], cols,
                          3 * q + 1, 0, True, body, params)
        tables_times.append((end, lift_off_s, k1_s, final_start_s))
    return _assemble(walks, cols, n_steps, starts, tables_times)


def _assemble(walks: list, cols: dict, n_steps: np.ndarray, starts: np.ndarray, times: list) -> list[PhaseTable]:
    """All tables' columns in one array each: per walk its start row, its steps' rows (all but
    the last step's T2, which its end replaces) and its end rows; the tables are views."""
    dict_rows = [row for w in walks for row in w[3]]
    n_dict = np.array([len(w[3]) for w in walks], dtype=np.int64)       # start row + end rows
    n_block = 3 * n_steps - 1
    length = n_dict + n_block
    row_lo = np.cumsum(length) - length
    total = int(length.sum())
    # Destinations: the start row first, the block after it, the end rows last.
    block_dst = np.repeat(row_lo + 1, n_block) + (np.arange(int(n_block.sum())) - np.repeat(np.cumsum(n_block)
                                                                                           - n_block, n_block))
    dict_dst = np.concatenate([[lo] + list(range(lo + 1 + b, lo + b + d))
                               for lo, b, d in zip(row_lo.tolist(), n_block.tolist(), n_dict.tolist())])
    keep = np.ones(3 * int(n_steps.sum()), dtype=bool)
    keep[3 * (starts + n_steps - 1) + 2] = False                         # each walk's last T2
    dicts = _gather(dict_rows)
    big = {}
    for name in PhaseTable.COLUMNS:
        block = cols[name][keep]
        column = np.empty((total,) + block.shape[1:])
        column[block_dst] = block
        column[dict_dst] = dicts[name]
        big[name] = column.astype(_INT_COLUMNS[name]) if name in _INT_COLUMNS else column
    big["t_end"] = big["t0"] + big["dur"]
    big["end_deficit"] = np.zeros(total)
    tables = []
    for w, (lo, hi) in enumerate(zip(row_lo.tolist(), (row_lo + length).tolist())):
        end, lift_off_s, k1_s, final_start_s = times[w]
        table = PhaseTable.from_columns({name: v[lo:hi] for name, v in big.items()}, horizon_s=end, end_s=end,
                                        lift_off_s=lift_off_s, final_start_s=final_start_s, k1_s=k1_s)
        table.places = walks[w][2]
        tables.append(table)
    return tables
