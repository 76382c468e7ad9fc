"""Memory for the phase tables' columns: the leg-column block reused across batches, and step
rows placed into a table's columns (footfall/core/gait_table_steps.py builds them)."""

from __future__ import annotations

import sys
import threading

import numpy as np

from footfall.core import gait_table_jit as jit

_STORE: list = []       # the last leg-column block of many rows, for the next (see _leg_store)
_STORE_LOCK = threading.Lock()


def _leg_store(size: int) -> np.ndarray:
    """An uninitialised float64 block of ``size`` for the leg columns: the previous batch's when
    nothing refers to it any more (its tables are gone) and it is large enough, else a new one.
    A batch of 100 agents' tables is ~40 MB: fresh, its pages are zeroed by the kernel on first
    touch (measured ~3 % of a batch); reused, they are already mapped."""
    if size < (1 << 19):                   # small blocks come from malloc's free lists anyway
        return np.empty(size)
    with _STORE_LOCK:                      # (two threads must not both take a free block)
        if _STORE and _STORE[0].size >= size and sys.getrefcount(_STORE[0]) == 2:   # (the list, the argument)
            return _STORE[0][:size]
        block = np.empty(size)
        _STORE[:] = [block]
        return block


def _placed(block: np.ndarray, rows_at) -> np.ndarray:
    """Rows (n, 3, ...) as a column: (3 n, ...), or at rows ``rows_at[0]`` of ``rows_at[1]``."""
    if rows_at is None:
        return block.reshape((-1,) + block.shape[2:])
    dst, total = rows_at
    out = np.empty((total,) + block.shape[2:])              # (rows that are no step's: the caller's)
    rows = np.ascontiguousarray(dst, dtype=np.int64).reshape(-1)
    if len(rows) != len(block) * 3 or (len(rows) and not 0 <= rows.min() <= rows.max() < total):
        raise IndexError(f"_placed: {len(rows)} destination rows for {len(block)} steps in {total} rows")
    width = int(np.prod(block.shape[2:], dtype=np.int64))
    # (the blocks are float64 and contiguous already: no copy)
    jit.scatter_rows(out.reshape(total, width), rows, np.ascontiguousarray(block, dtype=np.float64).reshape(-1, width))
    return out
