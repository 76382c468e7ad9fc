"""The phase tables' compiled copies (gait_table_jit.fill_legs, scatter_rows) equal numpy's."""

from __future__ import annotations

import numpy as np
import pytest

from footfall.core.gait_table_jit import fill_legs, scatter_rows
from footfall.core.gait_table_store import _placed


def _fill_legs_numpy(out, dst, left, *sources):
    """fill_legs by numpy indexing: the moving leg is leg 0 where ``left``, else leg 1."""
    n = len(dst)
    mover = np.where(left, 0, 1)
    for r in range(3):
        for src, leg in ((sources[2 * r], mover), (sources[2 * r + 1], 1 - mover)):
            out[dst[:, r], leg] = np.broadcast_to(src, (n, src.shape[1]))


@pytest.mark.parametrize("size", [1, 2, 8])
def test_fill_legs_puts_each_source_where_numpy_indexing_does(size):
    rng = np.random.default_rng(31 + size)
    n, total = 57, 3 * 57 + 9
    dst = rng.permutation(total)[:3 * n].reshape(n, 3)             # any distinct rows, in any order
    left = rng.random(n) < 0.5
    # per step sources, and (1, P) defaults shared by every step
    sources = [rng.standard_normal((n if k % 3 else 1, size)) for k in range(6)]
    want, got = np.full((total, 2, size), np.nan), np.full((total, 2, size), np.nan)
    _fill_legs_numpy(want, dst, left, *sources)
    fill_legs(got, dst, left, *sources)
    assert np.array_equal(want, got, equal_nan=True)                # rows no step's are left alone
    assert np.isnan(got).sum() == (total - 3 * n) * 2 * size


def test_scatter_rows_equals_fancy_index_assignment():
    rng = np.random.default_rng(7)
    src = rng.standard_normal((40, 3))
    src[0, 0] = -0.0
    dst = rng.permutation(50)[:40]
    want, got = np.full((50, 3), 9.0), np.full((50, 3), 9.0)
    want[dst] = src
    scatter_rows(got, dst, src)
    assert np.array_equal(want, got) and np.array_equal(np.signbit(want), np.signbit(got))


def test_placed_puts_the_steps_rows_at_their_rows_and_refuses_rows_outside():
    rng = np.random.default_rng(11)
    block = rng.standard_normal((5, 3, 2, 2))
    dst = (2 + 3 * np.arange(5))[:, None] + np.arange(3)
    got = _placed(block, (dst, 19))
    assert got.shape == (19, 2, 2)
    assert np.array_equal(got[dst.reshape(-1)], block.reshape(15, 2, 2))
    assert np.array_equal(_placed(block, None), block.reshape(15, 2, 2))
    with pytest.raises(IndexError, match="_placed"):
        _placed(block, (dst, 16))
