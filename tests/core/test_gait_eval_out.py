"""Reusable output buffers of the batch evaluation (gait_eval.evaluate_many(out=)) and the reach
limit's root finder, which the reference and the kernels must run alike."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from footfall.core import gait_eval, gait_jit_parts, gait_keys, gait_ref
from footfall.core.gait import Frames, GaitParams
from test_gait_support import BODY, scenario

PARAMS = GaitParams()


def _tables(names):
    walks = [scenario(n) for n in names]
    tables = [gait_keys.build_table(p.steps, profile=s.profile, path=s.path, body=BODY, params=PARAMS,
                                    initial_left_s_m=p.initial_left_s_m, initial_right_s_m=p.initial_right_s_m,
                                    initial_z_m=p.initial_z_m, complete=True) for s, p, _ in walks]
    counts = [int(math.floor(t.end_s * PARAMS.fps + 1e-9)) + 1 for t in tables]
    return walks, tables, [np.arange(c) for c in counts]


def _many(walks, tables, picks, out=None):
    return gait_eval.evaluate_many(tables, picks, profiles=[s.profile for s, _, _ in walks],
                                   paths=[s.path for s, _, _ in walks], body=BODY, params=PARAMS, out=out)


def _same(a: Frames, b: Frames) -> bool:
    return all(np.array_equal(getattr(a, f.name), getattr(b, f.name)) for f in dataclasses.fields(Frames))


@pytest.mark.filterwarnings("ignore::RuntimeWarning")
def test_reused_buffers_give_the_frames_of_fresh_ones_bit_for_bit():
    walks, tables, picks = _tables(["flat", "upstairs", "curved_180"])
    fresh = _many(walks, tables, picks)
    total = sum(len(p) for p in picks)
    buffers = gait_eval.frame_buffers(total + 17)              # larger than needed: the first rows are used
    for x in buffers:
        x.fill(7 if x.dtype.kind != "f" else np.nan)          # stale content must be overwritten
    got = _many(walks, tables, picks, out=buffers)
    assert all(_same(a, b) for a, b in zip(fresh, got, strict=True))
    assert np.shares_memory(got[0].positions_m, buffers[0])
    # Again with other agents in the same buffers: the frames of those, and the first result overwritten.
    walks2, tables2, picks2 = _tables(["downstairs", "fig10b"])
    again = _many(walks2, tables2, picks2, out=buffers)
    assert all(_same(a, b) for a, b in zip(_many(walks2, tables2, picks2), again, strict=True))
    assert not _same(got[0], fresh[0])


def test_buffers_of_the_wrong_layout_are_refused_naming_the_array():
    walks, tables, picks = _tables(["flat"])
    n = len(picks[0])
    good = gait_eval.frame_buffers(n)
    with pytest.raises(ValueError, match="9 arrays"):
        _many(walks, tables, picks, out=good[:8])
    short = list(good)
    short[1] = np.empty((n - 1, 7))
    with pytest.raises(ValueError, match=r"out\[1\]"):
        _many(walks, tables, picks, out=short)
    wrong = list(good)
    wrong[5] = np.empty(n, np.int64)                           # support is int8
    with pytest.raises(ValueError, match=r"out\[5\].*int8"):
        _many(walks, tables, picks, out=wrong)
    strided = list(good)
    strided[0] = np.empty((2 * n, 11, 3))[::2]
    with pytest.raises(ValueError, match=r"out\[0\]"):
        _many(walks, tables, picks, out=strided)


def test_the_reach_root_finder_settings_are_the_same_in_reference_and_kernels():
    for name in ("REACH_ITERATIONS", "REACH_TOL_M", "REACH_TOL_B", "REACH_PROBE"):
        assert getattr(gait_ref, name) == getattr(gait_jit_parts, name), name
