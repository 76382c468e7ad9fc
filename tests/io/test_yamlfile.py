"""YAML loading with line numbers and typed decoding: every error names file, line and field."""

from dataclasses import dataclass
from typing import Literal

import pytest

from footfall.errors import ConfigError
from footfall.io.yamlfile import decode_dataclass, load_yaml, loads_yaml


@dataclass(frozen=True, slots=True, kw_only=True)
class Inner:
    rise_m: float
    count: int = 1


@dataclass(frozen=True, slots=True, kw_only=True)
class Outer:
    name: str
    kind: Literal["a", "b"] = "a"
    inner: Inner | None = None
    points: tuple[tuple[float, float], ...] = ()
    enabled: bool = True


def test_lines_are_remembered():
    doc = loads_yaml("a: 1\nb:\n  - x\n  - y\nc: {d: 2}\n", name="t.yaml")
    assert doc.line == 1 and doc.key_lines == {"a": 1, "b": 2, "c": 5}
    assert doc["b"].item_lines == [3, 4]
    assert doc["c"].where() == "t.yaml:5"


def test_decode_ok_and_defaults():
    doc = loads_yaml("name: x\ninner: {rise_m: 2}\npoints: [[0, 1], [2, 3.5]]\n", name="t.yaml")
    out = decode_dataclass(Outer, doc)
    assert out == Outer(name="x", inner=Inner(rise_m=2.0), points=((0.0, 1.0), (2.0, 3.5)))


@pytest.mark.parametrize("text, message", [
    ("name: x\nknid: a\n", "t.yaml:2: knid: unknown key (did you mean 'kind'?)"),
    ("kind: a\n", "t.yaml:1: document: missing required key 'name'"),
    ("name: x\ninner:\n  rise_m: high\n", "t.yaml:3: inner.rise_m: expected a number, got str 'high'"),
    ("name: x\ninner: {rise_m: .nan}\n", "t.yaml:2: inner.rise_m: expected a finite number, got nan"),
    ("name: x\nkind: c\n", "t.yaml:2: kind: expected one of 'a', 'b', got 'c'"),
    ("name: x\npoints: [[0, 1], [2]]\n", "t.yaml:2: points[1]: expected 2 items, got 1"),
    ("name: x\nenabled: 1\n", "t.yaml:2: enabled: expected true or false, got int 1"),
    ("name: x\nname: y\n", "t.yaml:2: duplicate key 'name'"),
    ("name: [x\n", "t.yaml:2: YAML syntax error"),
])
def test_errors_name_file_line_and_field(text, message):
    with pytest.raises(ConfigError) as info:
        decode_dataclass(Outer, loads_yaml(text, name="t.yaml"))
    assert str(info.value).startswith(message)
    assert "\n" not in str(info.value)


def test_missing_file_is_one_line(tmp_path):
    with pytest.raises(ConfigError, match=r"nope.yaml: no such terrain file$"):
        load_yaml(tmp_path / "nope.yaml", what="terrain file")


def test_a_scalar_where_a_mapping_belongs_names_the_line_of_its_key():
    doc = loads_yaml("name: x\n\ninner: 0.5\n", name="t.yaml")
    with pytest.raises(ConfigError) as exc:
        decode_dataclass(Outer, doc)
    assert str(exc.value) == "t.yaml:3: inner: expected a mapping, got float 0.5"


@pytest.mark.parametrize("kind, text, expected", [
    ("gait", "fps: 60.0\nflat: 0.5\n", ":2: gait.flat: expected a mapping"),
    ("terrain", "name: t\nprofile:\n  pieces:\n    - flat: 3.0\npath: 5\n", ":5: path: expected a mapping"),
    ("launch", "nodes:\n  - {name: a, node: terrain}\nbroker: 3\n", ":3: broker: expected a mapping"),
])
def test_files_name_the_line_of_a_scalar_given_for_a_block(tmp_path, kind, text, expected):
    from footfall.io.gait_config import load_gait
    from footfall.launch.spec import load_launch
    from footfall.terrain.spec import load_terrain

    path = tmp_path / f"{kind}.yaml"
    path.write_text(text)
    loader = {"gait": load_gait, "terrain": load_terrain, "launch": load_launch}[kind]
    with pytest.raises(ConfigError) as exc:
        loader(str(path))
    message = str(exc.value)
    assert message.startswith(str(path) + expected) and "\n" not in message
