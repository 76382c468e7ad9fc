"""Terrain spec files: every scenario loads, and every mistake is one line with file:line: field."""

from __future__ import annotations

import math
import pathlib
import re

import numpy as np
import pytest

from footfall.errors import ConfigError
from footfall.terrain.spec import (
    TERRAIN_DIR, load_terrain, scenario_names, terrain_from_mapping, terrain_to_mapping,
)

REQUIRED = ("flat", "upstairs", "uphill", "downstairs", "downhill", "fig10a", "fig10b",
            "fig11_obstacle", "curved_180", "wall_60cm", "gap_wide", "demo_course")
FOOT_M = 0.265


def test_every_required_scenario_is_present():
    assert set(REQUIRED) <= set(scenario_names())


@pytest.mark.parametrize("name", scenario_names())
def test_scenario_loads_and_is_walkable_at_both_ends(name):
    spec = load_terrain(TERRAIN_DIR / f"{name}.yaml")
    assert spec.name == name
    assert spec.description.strip(), "every scenario says what it is"
    prof = spec.profile
    v = prof.vertices_sz
    # >= 1.5 m of level ground before the first and after the last feature.
    assert v[1, 0] - v[0, 0] >= 1.5 - 1e-9 and v[1, 1] == v[0, 1]
    assert v[-1, 0] - v[-2, 0] >= 1.5 - 1e-9 and v[-1, 1] == v[-2, 1]
    assert prof.s_min_m <= spec.start_s_m < spec.goal_s_m <= prof.s_max_m
    assert spec.path.length_m >= spec.goal_s_m
    assert spec.source.endswith(f"{name}.yaml")


@pytest.mark.parametrize("name", ["upstairs", "downstairs", "fig10a", "fig10b", "demo_course"])
def test_stair_scenarios_stay_in_the_spec_ranges(name):
    spec = load_terrain(name)
    for stairs in (p for p in spec.pieces if type(p).__name__ == "Stairs"):
        assert 0.15 <= abs(stairs.rise_m) <= 0.20
        assert 0.28 <= stairs.run_m <= 0.35 and stairs.run_m > FOOT_M
    for slope in (p for p in spec.pieces if type(p).__name__ == "Slope"):
        assert 5.0 <= abs(slope.angle_deg) <= 15.0


def test_some_stair_has_treads_barely_longer_than_the_foot():
    runs = [p.run_m for n in scenario_names() for p in load_terrain(n).pieces if type(p).__name__ == "Stairs"]
    assert min(runs) == pytest.approx(0.28)


def test_fig11_obstacle_is_5cm_by_40cm_and_a_fixed_stride_lands_on_it():
    spec = load_terrain("fig11_obstacle")
    (s_up, z0, z1), (s_down, z2, z3) = spec.profile.risers()
    assert z1 - z0 == pytest.approx(0.05) and z2 - z3 == pytest.approx(0.05)
    assert s_down - s_up == pytest.approx(0.40)
    # A fixed 0.6 m stride from start places some sole fully on top of the box.
    landings = spec.start_s_m + 0.6 * np.arange(1, 10)
    on_top = (landings - 0.045 >= s_up) & (landings + 0.22 <= s_down)
    assert on_top.any()


def test_curved_180_turns_by_half_a_circle():
    spec = load_terrain("curved_180")
    assert math.degrees(spec.path.heading_changes_rad().sum()) == pytest.approx(180.0, abs=0.5)


def test_infeasible_scenarios_exceed_the_limits():
    (s, z0, z1), = load_terrain("wall_60cm").profile.risers()
    assert z1 - z0 >= 0.40
    gap = load_terrain("gap_wide").profile.risers()
    assert gap[1, 0] - gap[0, 0] > 0.90


def test_mapping_round_trip_keeps_profile_and_path():
    spec = load_terrain("demo_course")
    back = terrain_from_mapping(terrain_to_mapping(spec), name_hint="roundtrip")
    np.testing.assert_array_equal(back.profile.vertices_sz, spec.profile.vertices_sz)
    np.testing.assert_array_equal(back.path.waypoints_xy, spec.path.waypoints_xy)
    assert (back.start_s_m, back.goal_s_m) == (spec.start_s_m, spec.goal_s_m)
    assert back.source == "roundtrip"


def test_defaults_start_goal_and_straight_path():
    spec = terrain_from_mapping({"name": "t", "profile": {"start_z_m": 0.2, "pieces": [{"flat": 3.0}]}})
    assert spec.start_s_m == pytest.approx(0.3) and spec.goal_s_m == pytest.approx(2.7)
    np.testing.assert_allclose(spec.path.waypoints_xy, [[0, 0], [3, 0]])
    np.testing.assert_allclose(spec.profile.vertices_sz, [[0, 0.2], [3, 0.2]])


def test_polyline_with_equal_s_riser_is_accepted():
    spec = terrain_from_mapping({"name": "p", "profile": {"polyline": [[0, 0], [1, 0], [1, 0.1], [2, 0.1]]}})
    np.testing.assert_allclose(spec.profile.risers(), [[1.0, 0.0, 0.1]])


def _write(tmp_path: pathlib.Path, text: str) -> pathlib.Path:
    p = tmp_path / "bad.yaml"
    p.write_text(text)
    return p


BAD = [
    # (file text, line, field, message fragment)
    ("name: x\nprofle: {}\n", 2, "profle", "did you mean 'profile'"),
    ("name: x\nprofile:\n  pieces:\n    - flat: 1.5\n    - stairs: {count: 3, rise_m: 0.1, rn_m: 0.3}\n",
     5, "profile.pieces[1].stairs.rn_m", "did you mean 'run_m'"),
    ("name: x\nprofile:\n  pieces:\n    - flat: high\n", 4, "profile.pieces[0].flat", "expected a number"),
    ("name: x\nprofile:\n  pieces:\n    - flat: 1\n    - stairs:\n        count: 2\n        rise_m: 0.1\n"
     "        run_m: -0.3\n    - flat: 1\n", 8, "profile.pieces[1].stairs.run_m", "must be > 0"),
    ("name: x\nprofile:\n  pieces:\n    - flat: 1\n    - stairs: {count: 2.5, rise_m: 0.1, run_m: 0.3}\n",
     5, "profile.pieces[1].stairs.count", "whole number"),
    ("name: x\nprofile:\n  pieces:\n    - flat: -2\n", 4, "profile.pieces[0].flat", "must be > 0"),
    ("name: x\nprofile:\n  pieces:\n    - flat: 1\n    - ramp: 2\n", 5, "profile.pieces[1].ramp", "unknown key"),
    ("name: x\nprofile:\n  polyline:\n    - [0, 0]\n    - [1, 0]\n    - [0.5, 0.1]\n    - [2, 0.1]\n",
     6, "profile.polyline[2]", "s must not decrease"),
    ("name: x\nprofile:\n  polyline:\n    - [0, 0]\n    - [1, .nan]\n", 5, "profile.polyline[1][1]", "finite"),
    ("name: Upstairs\nprofile: {pieces: [{flat: 1}]}\n", 1, "name", "[a-z0-9_]+"),
    ("name: x\nprofile:\n  pieces:\n    - riser: 0.2\n    - flat: 1\n", 4, "profile.pieces[0]", "start with a riser"),
    ("name: x\nprofile: {pieces: [{flat: 3}]}\nstart_s_m: 5\n", 3, "start_s_m", "must lie on the profile"),
    ("name: x\nprofile: {pieces: [{flat: 3}]}\npath:\n  waypoints: [[0, 0], [1, 0]]\n", 4,
     "path.waypoints", "shorter than goal_s_m"),
    ("name: x\nprofile: {pieces: [{flat: 3}], polyline: [[0, 0], [1, 0]]}\n", 2, "profile", "exactly one"),
    ("name: 7\nprofile: {pieces: [{flat: 3}]}\n", 1, "name", "expected text"),
]


@pytest.mark.parametrize("text,line,field,fragment", BAD, ids=[b[2] for b in BAD])
def test_bad_spec_gives_one_line_error_with_file_line_field(tmp_path, text, line, field, fragment):
    p = _write(tmp_path, text)
    with pytest.raises(ConfigError) as info:
        load_terrain(p)
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith(f"{p}:{line}: {field}: "), message
    assert fragment in message


def test_missing_file_and_unknown_scenario(tmp_path):
    with pytest.raises(ConfigError, match=re.escape(f"{tmp_path / 'none.yaml'}: no such terrain file")):
        load_terrain(tmp_path / "none.yaml")
    with pytest.raises(ConfigError, match="no such terrain file or scenario .*upstairs"):
        load_terrain("upstairz")


def test_plain_mapping_errors_name_the_hint():
    with pytest.raises(ConfigError, match=r"^bus:x: profile.pieces\[0\].flat: must be > 0"):
        terrain_from_mapping({"name": "x", "profile": {"pieces": [{"flat": -1}]}}, name_hint="bus:x")


@pytest.mark.parametrize("text,fragment", [
    ("", "document: expected a mapping, got nothing"),
    ("- 1\n- 2\n", "document: expected a mapping, got a list"),
    ("name: x\nprofile: [1, 2]\n", "profile: expected a mapping"),
    ("name: x\nprofile:\n  pieces: []\n", "profile.pieces: expected a non-empty list"),
    ("name: x\nprofile:\n  pieces:\n    - {flat: 1, riser: 0.1}\n", "profile.pieces[0]: expected one of"),
    ("name: x\nprofile:\n  pieces: [{flat: 1}]\npath: {waypoints: [[0, 0], [0, 0], [3, 0]]}\n",
     "path.waypoints[1]: coincides with waypoint 0"),
    ("name: x\nprofile: {polyline: [[0, 0], [1, 0]], start_z_m: 1}\n", "profile.start_z_m: only with `pieces`"),
    ("name: x\nprofile:\n  polyline: [[0, 0], [1, 0], [1, 0.1], [1, 0.2], [2, 0]]\n", "three points share s"),
    ("name: x\nprofile: {pieces: [{flat: 3}]}\nstart_s_m: 2\ngoal_s_m: 1\n", "goal_s_m: must be beyond start_s_m"),
    ("name: x\nprofile: {pieces: [{flat: 3}]}\n\tbad: 1\n", "YAML syntax error"),
])
def test_more_malformed_specs_fail_on_one_line(tmp_path, text, fragment):
    p = _write(tmp_path, text)
    with pytest.raises(ConfigError) as info:
        load_terrain(p)
    message = str(info.value)
    assert message.startswith(f"{p}:") and "\n" not in message
    assert fragment in message, message
