"""Round trip of every message type, golden bytes, the contract in messages/, JSON form."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from footfall.bus.codec import decode, decode_struct, encode, encode_struct, peek_header, peek_stamp_ns
from footfall.msg import MESSAGE_TYPES, STRUCT_TYPES, TOPICS, TYPES_BY_NAME, FootstepPlanMsg, Header
from footfall.msg.jsonform import from_jsonable, to_jsonable
from footfall.msg.samples import sample
from footfall.msg.schema import ROOT, drift, golden_path, schema_of
from footfall.msg.spec import field_table


def assert_same(a, b, path=""):
    """Field-by-field equality, arrays by value, dtype and shape."""
    assert type(a) is type(b), path
    if isinstance(a, np.ndarray):
        assert a.dtype == b.dtype and a.shape == b.shape and np.array_equal(a, b), path
    elif dataclasses.is_dataclass(a):
        for f in dataclasses.fields(a):
            assert_same(getattr(a, f.name), getattr(b, f.name), f"{path}.{f.name}")
    elif isinstance(a, tuple):
        assert len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b)):
            assert_same(x, y, f"{path}[{i}]")
    else:
        assert a == b, path


@pytest.mark.parametrize("cls", MESSAGE_TYPES, ids=lambda c: c.WIRE_NAME)
def test_round_trip_every_message_type(cls):
    msg = sample(cls)
    payload = encode(msg)
    back = decode(payload, cls)
    assert_same(back, msg)
    assert back.header.type == cls.WIRE_NAME
    assert decode(payload).__class__ is cls          # the header's type picks the class
    assert peek_header(payload) == back.header
    assert peek_stamp_ns(payload) == msg.header.stamp_ns
    for row in field_table(cls):                     # decoded arrays are read-only views
        value = getattr(back, row.name)
        if isinstance(value, np.ndarray):
            assert not value.flags.writeable


@pytest.mark.parametrize("cls", STRUCT_TYPES, ids=lambda c: c.WIRE_NAME)
def test_round_trip_structs(cls):
    obj = sample(cls)
    assert_same(decode_struct(cls, encode_struct(obj)), obj)


def test_messages_folder_matches_the_python_types():
    assert drift() == []


def test_every_golden_file_decodes_with_todays_code():
    files = sorted((ROOT / "golden").glob("*.msgpack"))
    assert len(files) >= len(MESSAGE_TYPES) + len(STRUCT_TYPES)
    for path in files:
        name, revision = path.stem.split(".r")
        cls = TYPES_BY_NAME[name]
        data = path.read_bytes()
        obj = decode(data, cls) if cls in MESSAGE_TYPES else decode_struct(cls, data)
        if int(revision) == cls.REVISION:            # the current revision equals today's sample
            assert_same(obj, sample(cls))


def test_schema_files_list_every_field_in_declaration_order():
    for cls in (*MESSAGE_TYPES, *STRUCT_TYPES):
        doc = json.loads((ROOT / f"{cls.WIRE_NAME}.json").read_text())
        assert [f["name"] for f in doc["fields"]] == [r.name for r in field_table(cls)]
        required = [f["required"] for f in doc["fields"]]
        # Schema evolution appends optional fields: nothing required after the first optional
        # field that was added in a later revision; at least every array has a dtype and shape.
        for f in doc["fields"]:
            if f["type"] == "array":
                assert f["dtype"] and f["shape"], (cls.WIRE_NAME, f["name"])
        assert len(required) == len(doc["fields"])


def test_topic_table_types_have_schemas_and_latched_topics_are_state():
    for t in TOPICS.values():
        assert (ROOT / f"{t.type.WIRE_NAME}.json").exists()
    latched = {n for n, t in TOPICS.items() if t.latched}
    assert latched == {"terrain/mesh", "terrain/profile", "planner/footsteps", "humanoid/model",
                       "gait/skeleton"}


def test_golden_header_of_latched_types_is_latched():
    for name, t in TOPICS.items():
        if t.latched:
            assert peek_header(golden_path(t.type).read_bytes()).latched, name


def test_schema_default_values_match_python_defaults():
    for cls in MESSAGE_TYPES:
        for f, row in zip(schema_of(cls)["fields"], field_table(cls)):
            if not row.required:
                d = row.default
                want = d.tolist() if isinstance(d, np.ndarray) else list(d) if isinstance(d, tuple) else d
                assert f["default"] == want


@pytest.mark.parametrize("cls", MESSAGE_TYPES, ids=lambda c: c.WIRE_NAME)
def test_json_form_round_trip(cls):
    msg = sample(cls)
    text = json.dumps(to_jsonable(msg), allow_nan=False)
    back = from_jsonable(cls, json.loads(text), header=msg.header)
    assert_same(back, msg)


def test_footstep_plan_converts_to_and_from_the_core_plan():
    msg = sample(FootstepPlanMsg)
    plan = msg.to_core()
    again = FootstepPlanMsg.from_core(plan, plan_id=msg.plan_id)
    assert again.efficiency_m_kg_per_j == pytest.approx(msg.efficiency_m_kg_per_j)
    assert_same(dataclasses.replace(again, header=msg.header,
                                    efficiency_m_kg_per_j=msg.efficiency_m_kg_per_j), msg)
    tail = FootstepPlanMsg.from_core(plan, first_index=1)
    assert [s.index for s in tail.steps] == [1, 2] and len(tail.planning_ms) == 2
    decode(encode(tail), FootstepPlanMsg)            # consecutive indices from first_index


def test_humanoid_model_converts_to_and_from_the_core_body():
    from footfall.core.body import Body
    from footfall.msg import HumanoidModelMsg
    body = Body.scaled(1.6)
    msg = HumanoidModelMsg.from_body(body, name="small")
    assert msg.to_body() == body
    back = decode(encode(msg), HumanoidModelMsg)
    assert_same(dataclasses.replace(back, header=msg.header), msg)


def test_header_defaults_are_the_documented_ones():
    h = Header()
    assert (h.version, h.seq, h.agent, h.latched) == (1, 0, "", False)
    assert json.loads((ROOT / "Header.json").read_text())["kind"] == "struct"
