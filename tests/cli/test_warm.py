"""`footfall warm` and the numba cache directory keyed by the kernels' sources."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from footfall import numba_cache

ROOT = Path(__file__).resolve().parents[2]


def _kernels(tmp_path: Path) -> Path:
    core = tmp_path / "core"
    core.mkdir()
    (core / "a_jit.py").write_text("import numba\n\n@numba.njit\ndef f(x):\n    return x\n")
    (core / "b_parts.py").write_text("from numba import njit\n\n@njit\ndef g(x):\n    return 2 * x\n")
    (core / "plain.py").write_text("def h(x):\n    return x\n")
    return core


def test_the_digest_follows_every_kernel_module_and_nothing_else(tmp_path):
    core = _kernels(tmp_path)
    first = numba_cache.kernel_sources_digest(core)
    (core / "plain.py").write_text("def h(x):\n    return x + 1\n")
    assert numba_cache.kernel_sources_digest(core) == first          # no numba: not a key
    (core / "b_parts.py").write_text("from numba import njit\n\n@njit\ndef g(x):\n    return 3 * x\n")
    changed = numba_cache.kernel_sources_digest(core)
    assert changed != first                                          # a helper module changed
    (core / "b_parts.py").write_text("from numba import njit\n\n@njit\ndef g(x):\n    return 2 * x\n")
    assert numba_cache.kernel_sources_digest(core) == first


def test_a_cache_dir_set_by_the_user_is_kept(monkeypatch, tmp_path):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "mine"))
    numba_cache.configure()
    assert os.environ["NUMBA_CACHE_DIR"] == str(tmp_path / "mine")


def test_old_cache_dirs_are_pruned_and_the_current_one_kept(tmp_path):
    for i in range(6):
        d = tmp_path / f"numba-{i:016d}"
        d.mkdir()
        os.utime(d, (1000 + i, 1000 + i))
    current = tmp_path / "numba-0000000000000000"                   # the oldest one is current
    numba_cache._prune(tmp_path, current)
    left = sorted(p.name for p in tmp_path.glob("numba-*"))
    assert current.name in left
    assert left == sorted([current.name, "numba-0000000000000005", "numba-0000000000000004"])


def test_footfall_warm_runs_every_stage_and_names_the_cache():
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    out = subprocess.run([sys.executable, "-m", "footfall.cli.main", "warm"], cwd=ROOT, env=env,
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    from footfall.cli.warm import STAGES
    for name in STAGES:
        assert f"footfall warm: {name} ..." in out.stdout
    digest = numba_cache.kernel_sources_digest()
    assert f"numba-{digest}" in out.stdout.splitlines()[-1]
