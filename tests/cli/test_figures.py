"""``footfall figures``: every PNG is written, is an image with content, and shows both legs."""

from __future__ import annotations

import pathlib
import subprocess
import sys

import numpy as np
from matplotlib import image

ROOT = pathlib.Path(__file__).resolve().parents[2]
NAMES = ("fig2_efficiency", "table2_planning", "strip_upstairs", "strip_fig10a", "strip_fig10b", "fig11_planning",
         "joint_angles_flat")
LEFT, RIGHT = np.array([0x1F, 0x5F, 0xA8]) / 255, np.array([0xC0, 0x39, 0x2B]) / 255


def _has_colour(img: np.ndarray, rgb: np.ndarray) -> bool:
    return bool((np.abs(img[..., :3] - rgb).max(axis=-1) < 0.08).sum() > 200)


def test_figures_are_written_and_drawn(tmp_path):
    bench = tmp_path / "no-benchmarks.md"        # absent: the planning times are measured now
    proc = subprocess.run([sys.executable, "-m", "footfall.cli.main", "figures", "--out", str(tmp_path),
                           "--benchmarks", str(bench)], capture_output=True, text=True, timeout=240, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    for name in NAMES:
        path = tmp_path / f"{name}.png"
        assert f"wrote {path}" in proc.stdout
        img = image.imread(path)
        assert img.shape[0] > 300 and img.shape[1] > 600
        assert img[..., :3].std() > 0.05                      # not a blank canvas
    for name in ("strip_upstairs", "strip_fig10a", "strip_fig10b", "fig11_planning"):
        img = image.imread(tmp_path / f"{name}.png")
        assert _has_colour(img, LEFT) and _has_colour(img, RIGHT), name
    assert _has_colour(image.imread(tmp_path / "table2_planning.png"), RIGHT)
