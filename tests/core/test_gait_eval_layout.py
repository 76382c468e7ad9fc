"""How evaluate_many hands many tables to the kernels: build_tables' tables (row ranges of shared
columns) in place, other tables copied together; the same frames either way, and what the lowering
writes lands in each table."""

from __future__ import annotations

import math

import numpy as np

from footfall.core import gait_eval, gait_keys
from footfall.core.gait import Frames, GaitParams
from footfall.core.gait_tables_many import build_tables
from test_gait_support import BODY, scenario

PARAMS = GaitParams()
NAMES = ("flat", "upstairs", "fig10a", "curved_180", "gap_wide")


def _walks():
    return [scenario(name) for name in NAMES]


def _frames(tables, walks):
    counts = [int(math.floor(t.end_s * PARAMS.fps + 1e-9)) + 1 for t in tables]
    return gait_eval.evaluate_many(tables, [np.arange(n) for n in counts], profiles=[s.profile for s, _, _ in walks],
                                   paths=[s.path for s, _, _ in walks], body=BODY, params=PARAMS)


def _shared_tables(walks):
    return build_tables([p.steps for _, p, _ in walks], profiles=[s.profile for s, _, _ in walks],
                        paths=[s.path for s, _, _ in walks], initial_left_s_m=[p.initial_left_s_m for _, p, _ in walks],
                        initial_right_s_m=[p.initial_right_s_m for _, p, _ in walks],
                        initial_z_m=[p.initial_z_m for _, p, _ in walks], body=BODY, params=PARAMS)


def _own_tables(walks):
    return [gait_keys.build_table(p.steps, profile=s.profile, path=s.path, body=BODY, params=PARAMS,
                                  initial_left_s_m=p.initial_left_s_m, initial_right_s_m=p.initial_right_s_m,
                                  initial_z_m=p.initial_z_m, complete=True) for s, p, _ in walks]


def test_build_tables_are_read_in_place_and_other_tables_are_copied():
    walks = _walks()
    shared = _shared_tables(walks)
    cat, row_lo, copied = gait_eval._layout(shared)
    assert not copied
    for t, lo in zip(shared, row_lo.tolist()):
        assert np.shares_memory(t.t0, cat["t0"]) and cat["t0"][lo] == t.t0[0]
        assert np.array_equal(cat["ctrl"][lo:lo + len(t)], t.ctrl)
    # the block the tables name: each table's columns are its rows there
    by_block, starts = gait_eval._blocked(shared)
    for t, lo in zip(shared, starts.tolist()):
        for name in gait_eval._COLUMNS:
            assert np.array_equal(by_block[name][lo:lo + len(t)], getattr(t, name)), name
    assert gait_eval._blocked(_own_tables(walks)) is None
    # a table whose column was replaced (no longer a view of the block) is not read in place
    stale = _shared_tables(walks)
    stale[1].ctrl = stale[1].ctrl.copy()
    assert gait_eval._blocked(stale) is None and gait_eval._layout(stale)[2]
    _, row_lo, copied = gait_eval._layout(_own_tables(walks))
    assert copied and row_lo.tolist() == np.cumsum([0] + [len(t) for t in _own_tables(walks)][:-1]).tolist()


def test_the_same_frames_and_lowering_in_place_as_copied():
    walks = _walks()
    shared, own = _shared_tables(walks), _own_tables(walks)
    for a, b in zip(_frames(shared, walks), _frames(own, walks)):
        for name in Frames.__dataclass_fields__:
            assert np.array_equal(getattr(a, name), getattr(b, name)), name
    for a, b in zip(shared, own):
        assert a.prepared_rows == len(a) and b.prepared_rows == len(b)
        for name in ("lower", "swing_lift", "end_deficit"):
            assert np.array_equal(getattr(a, name), getattr(b, name)), name
    # (the lowering wrote something to compare: the pelvis is lowered and a swing lifted somewhere)
    assert any(np.abs(t.lower).max() > 0.0 for t in shared) and any(t.swing_lift.max() > 0.0 for t in shared)
    # and each equals its walk animated alone (the frames of scenario())
    for (_, _, alone), frames in zip(walks, _frames(_shared_tables(walks), walks)):
        assert np.array_equal(alone.positions_m, frames.positions_m)


def test_a_mix_of_shared_and_own_tables_is_copied():
    walks = _walks()
    mixed = _shared_tables(walks)[:3] + _own_tables(walks)[3:]
    _, _, copied = gait_eval._layout(mixed)
    assert copied
    for (_, _, alone), frames in zip(walks, _frames(mixed, walks)):
        assert np.array_equal(alone.positions_m, frames.positions_m)


def test_generate_frames_batch_into_reused_buffers_gives_the_same_frames():
    from footfall.core.gait import generate_frames_batch

    walks = _walks()
    args = ([p for _, p, _ in walks], [s.profile for s, _, _ in walks], [s.path for s, _, _ in walks], BODY)
    fresh = generate_frames_batch(*args, params=PARAMS)
    total = sum(len(f) for f in fresh)
    buffers = gait_eval.frame_buffers(total + 7)
    for x in buffers:
        x.fill(99)                                                      # stale content from a last call
    for _ in range(2):                                                  # twice into the same arrays
        reused = generate_frames_batch(*args, params=PARAMS, out=buffers)
        for a, b in zip(fresh, reused):
            assert np.shares_memory(b.positions_m, buffers[0])
            for name in Frames.__dataclass_fields__:
                assert np.array_equal(getattr(a, name), getattr(b, name)), name
