"""Gait settings files: the ``level_push_off`` block (config/gait/default.yaml) loads into
``GaitParams.level_push_off``, changes the frames when changed, and fails in one line on a typo."""

from __future__ import annotations

import math
import sys
import pathlib

import numpy as np
import pytest

from footfall.core.gait import GaitParams, generate_frames
from footfall.core.gait_keys_pushoff import LEVEL, LevelPushOff
from footfall.core.path import Path2D
from footfall.core.profile import GroundProfile
from footfall.errors import ConfigError
from footfall.io.gait_config import DEFAULT_GAIT_FILE, load_gait

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "core"))
from test_gait_support import BODY, flat_plan  # noqa: E402


def _write(tmp_path, block: str) -> pathlib.Path:
    """The default gait file with its ``level_push_off`` block replaced by ``block``."""
    text = DEFAULT_GAIT_FILE.read_text(encoding="utf-8")
    head = text[: text.index("level_push_off:")]
    p = tmp_path / "gait.yaml"
    p.write_text(head + block, encoding="utf-8")
    return p


def _stance_hip_min_deg(params: GaitParams) -> float:
    plan = flat_plan(8, step_m=0.6)
    frames = generate_frames(plan, GroundProfile([[-2.0, 0.0], [20.0, 0.0]]), Path2D.straight(20.0), BODY,
                             params=params)
    mid = (frames.step_index >= 2) & (frames.step_index <= 5)
    return float(np.degrees(frames.angles_rad[:, [1, 4]])[mid].min())


def test_the_default_file_gives_the_built_in_level_push_off_exactly():
    params = load_gait()
    assert params.level_push_off == LevelPushOff() == LEVEL
    assert params == GaitParams()                 # every field bit for bit, so the frames are too
    assert params.level_push_off.back_knee_rad == math.radians(8.0)


def _heel_strike_ankle_deg(params: GaitParams) -> float:
    """The front ankle at heel strike (the first frame of each middle step's double support)."""
    plan = flat_plan(8, step_m=0.6)
    frames = generate_frames(plan, GroundProfile([[-2.0, 0.0], [20.0, 0.0]]), Path2D.straight(20.0), BODY,
                             params=params)
    deg = np.degrees(frames.angles_rad)
    out = []
    for i in range(2, 6):
        k2 = np.nonzero((frames.step_index == i) & (frames.phase == 2))[0][0]
        out.append(deg[k2, 3 if plan.steps[i].foot == "left" else 6])
    return float(np.median(out))


def test_a_changed_knob_in_the_file_changes_the_frames(tmp_path):
    """Pelvis at K2 no further ahead than the Table-1 heel strike: less terminal-stance hip
    extension (about -18 degrees by default); no toe-up limit: the foot lands flat."""
    default = _stance_hip_min_deg(load_gait())
    params = load_gait(_write(tmp_path, "level_push_off:\n  k2_fraction: 0.5\n  back_knee_deg: 8.0\n"))
    assert params.level_push_off == LevelPushOff(k2_fraction=0.5)
    changed = _stance_hip_min_deg(params)
    assert -20.0 <= default <= -10.0, default
    assert changed > default + 2.0, (default, changed)
    strike = _heel_strike_ankle_deg(load_gait())
    text = DEFAULT_GAIT_FILE.read_text(encoding="utf-8")
    (tmp_path / "flat.yaml").write_text(text.replace("heel_strike_pitch_max_deg: 25.0", "heel_strike_pitch_max_deg: 0.0"),
                                        encoding="utf-8")
    flat = load_gait(tmp_path / "flat.yaml")
    assert flat.heel_strike_pitch_max_rad == 0.0
    assert -7.0 <= strike <= -3.0 and _heel_strike_ankle_deg(flat) < strike - 8.0


@pytest.mark.parametrize("block, line, message", [
    ("level_push_off:\n  k2_fraction: 0.57\n  k2_fracton: 0.5\n", 3,
     "gait.level_push_off.k2_fracton: unknown key (did you mean 'k2_fraction'?)"),
    ("level_push_off:\n  rise_m: high\n", 2, "gait.level_push_off.rise_m: expected a number, got str 'high'"),
    ("level_push_off:\n  margin_degs: 2.0\n", 2, "gait.level_push_off.margin_degs: unknown key"),
    ("level_push_off:\n  pitch_deg: steep\n", 2, "level_push_off.pitch_deg: expected a finite number of degrees"),
    ("level_push_off:\n  yaw_deg: 30.0\n  yaw_rad: 0.5\n", 2, "level_push_off.yaw_deg: give either yaw_deg or yaw_rad"),
    ("level_push_off:\n  k2_fraction: 1.5\n", 2, "level_push_off.k2_fraction must be in [0, 1], got 1.5"),
    ("level_push_off: 0.57\n", 1, "gait.level_push_off: expected a mapping"),
    ("level_push_of:\n  k2_fraction: 0.5\n", 1, "gait.level_push_of: unknown key (did you mean 'level_push_off'?)"),
])
def test_a_bad_level_push_off_block_is_one_line_naming_the_line(tmp_path, block, line, message):
    p = _write(tmp_path, block)
    first = DEFAULT_GAIT_FILE.read_text(encoding="utf-8").count("\n", 0, DEFAULT_GAIT_FILE.read_text(
        encoding="utf-8").index("level_push_off:"))
    with pytest.raises(ConfigError) as err:
        load_gait(p)
    text = str(err.value)
    assert "\n" not in text
    assert text.startswith(f"{p}:{first + line}: "), text
    assert message in text, text
