"""Where numba keeps the compiled kernels, keyed by the sources of every kernel module.

numba's own cache checks only the modification time of the file a compiled function lives in.
A kernel that inlines helpers from another module (step_jit -> swing_jit, gait_jit ->
gait_jit_parts) keeps serving the old machine code after a ``git pull`` that changed only the
helpers' file: silently wrong steps or frames.  So, before numba is first imported, point
``NUMBA_CACHE_DIR`` at a directory named by a hash of all of ``footfall/core``'s modules that use
numba: any change to any of them starts from a fresh cache (one compile, about 20 s of CPU).

A ``NUMBA_CACHE_DIR`` set by the user is left alone.
"""

from __future__ import annotations

import hashlib
import os
import shutil
from pathlib import Path

_CORE = Path(__file__).resolve().parent / "core"
_KEEP = 3            # newest cache directories kept; older ones are removed


def kernel_sources_digest(core_dir: Path = _CORE) -> str:
    """A short hash of every module in ``core_dir`` that imports numba (name and bytes)."""
    digest = hashlib.sha256()
    for path in sorted(core_dir.glob("*.py")):
        data = path.read_bytes()
        if b"import numba" in data or b"from numba" in data:
            digest.update(path.name.encode() + b"\0" + data + b"\0")
    return digest.hexdigest()[:16]


def _writable_base() -> Path:
    base = _CORE / "__pycache__"
    try:
        base.mkdir(exist_ok=True)
        if os.access(base, os.W_OK):
            return base
    except OSError:
        pass
    return Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "footfall"


def _prune(base: Path, keep: Path) -> None:
    """Remove all but the newest few ``numba-*`` directories (the current one always stays)."""
    others = sorted((p for p in base.glob("numba-*") if p != keep and p.is_dir()),
                    key=lambda p: p.stat().st_mtime, reverse=True)
    for old in others[_KEEP - 1:]:
        shutil.rmtree(old, ignore_errors=True)


def configure() -> None:
    """Set ``NUMBA_CACHE_DIR`` for this process (and its children) unless it is set already."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return
    try:
        base = _writable_base()
        target = base / f"numba-{kernel_sources_digest()}"
        target.mkdir(parents=True, exist_ok=True)
        _prune(base, target)
    except OSError:
        return                  # numba falls back to its own default
    os.environ["NUMBA_CACHE_DIR"] = str(target)
