"""Humanoid body files: height scaling, explicit overrides, degree aliases, one-line errors."""

from __future__ import annotations

import math

import pytest

from footfall.core.body import REFERENCE_HEIGHT_M, Body
from footfall.errors import ConfigError
from footfall.io.body import DEFAULT_BODY_FILE, HUMANOID_DIR, load_body

LENGTHS = ("thigh_m", "shank_m", "ankle_height_m", "heel_m", "toe_m", "hip_width_m")


def test_default_file_is_the_core_default_body():
    body = load_body()
    assert body == load_body(DEFAULT_BODY_FILE) == load_body("default")
    ref = Body()
    for name in LENGTHS + ("hip_min_rad", "hip_max_rad", "knee_max_rad", "ankle_min_rad", "ankle_max_rad"):
        assert getattr(body, name) == pytest.approx(getattr(ref, name), abs=1e-12)


@pytest.mark.parametrize("name,height", [("child", 1.2), ("tall", 1.95)])
def test_height_scales_every_length(name, height):
    body = load_body(HUMANOID_DIR / f"{name}.yaml")
    ref = Body()
    assert body.height_m == height
    for field in LENGTHS:
        assert getattr(body, field) == pytest.approx(getattr(ref, field) * height / REFERENCE_HEIGHT_M)
    assert body.knee_max_rad == ref.knee_max_rad      # angles do not scale


def test_explicit_length_overrides_scaling_and_degrees_convert(tmp_path):
    p = tmp_path / "b.yaml"
    p.write_text("height_m: 1.5\nthigh_m: 0.40\nknee_max_deg: 110\n")
    body = load_body(p)
    assert body.thigh_m == 0.40
    assert body.shank_m == pytest.approx(0.43 * 1.5 / 1.75)
    assert body.knee_max_rad == pytest.approx(math.radians(110))


@pytest.mark.parametrize("text,line,field,fragment", [
    ("height_m: 1.2\nknee_mx_deg: 3\n", 2, "knee_mx_deg", "did you mean 'knee_max_deg'"),
    ("height_m: tall\n", 1, "height_m", "expected a number"),
    ("height_m: 1.7\nthigh_m: -0.1\n", 2, "thigh_m", "must be > 0"),
    ("height_m: -1.7\n", 1, "height_m", "must be > 0"),
    ("hip_min_deg: 10\nhip_min_rad: 0.1\n", 1, "hip_min_deg", "not both"),
    ("knee_min_deg: 130\n", 1, "knee_min_rad", "must be <"),
])
def test_bad_body_file_one_line_error(tmp_path, text, line, field, fragment):
    p = tmp_path / "bad.yaml"
    p.write_text(text)
    with pytest.raises(ConfigError) as info:
        load_body(p)
    message = str(info.value)
    assert "\n" not in message and message.startswith(f"{p}:{line}: {field}: "), message
    assert fragment in message


def test_missing_body_file(tmp_path):
    with pytest.raises(ConfigError, match="no such humanoid file"):
        load_body(tmp_path / "x.yaml")
    with pytest.raises(ConfigError, match="bodies: .*child"):
        load_body("giant")
