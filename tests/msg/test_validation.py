"""Every received message is validated: types, shapes, dtypes, finite numbers, ranges, bounds.

Each bad payload must raise InvalidMessage (a MessageError) naming the field and a cause code,
without allocating from a hostile length field.
"""

from __future__ import annotations

import tracemalloc

import msgpack
import numpy as np
import pytest

from footfall.bus.codec import Limits, decode, encode, peek_header
from footfall.errors import MessageError
from footfall.msg import (
    ClockMsg, FootstepPlanMsg, GroundProfileMsg, InvalidMessage, JointFrameMsg, JointFramesMsg,
    PathRequestMsg, SkeletonMsg, TerrainMeshMsg,
)
from footfall.msg.samples import sample


def _wire(msg):
    return msgpack.unpackb(encode(msg))


def _pack(obj):
    return msgpack.packb(obj, use_bin_type=True)


def _bad(payload, cls, code, field=None):
    with pytest.raises(InvalidMessage) as info:
        decode(payload, cls, topic="t/x")
    assert isinstance(info.value, MessageError)
    assert info.value.code == code, str(info.value)
    if field is not None:
        assert info.value.field == field, str(info.value)
    assert info.value.topic == "t/x" and "\n" not in str(info.value)
    return info.value


def test_non_finite_float_field_is_rejected_with_its_name():
    head, body = _wire(sample(JointFrameMsg))
    for bad in (float("nan"), float("inf"), -float("inf")):
        _bad(_pack([head, {**body, "t_s": bad}]), JointFrameMsg, "not_finite", "t_s")


def test_non_finite_array_element_is_rejected():
    head, body = _wire(sample(JointFrameMsg))
    pts = np.zeros((11, 3))
    pts[4, 1] = np.nan
    body["points_m"] = {"dtype": "<f8", "shape": [11, 3], "data": pts.tobytes()}
    err = _bad(_pack([head, body]), JointFrameMsg, "not_finite", "points_m")
    assert "element 13" in str(err)


@pytest.mark.parametrize("mutate, code", [
    (lambda a: {**a, "dtype": ">f8"}, "dtype"),
    (lambda a: {**a, "dtype": "object"}, "dtype"),
    (lambda a: {**a, "shape": [11]}, "shape"),
    (lambda a: {**a, "shape": [10, 3]}, "shape"),
    (lambda a: {**a, "shape": [11, -3]}, "shape"),
    (lambda a: {**a, "data": a["data"][:-1]}, "size"),
    (lambda a: {**a, "data": "text"}, "size"),
    (lambda a: {k: v for k, v in a.items() if k != "data"}, "array"),
    (lambda a: [1, 2, 3], "type"),
])
def test_bad_array_maps_are_rejected(mutate, code):
    head, body = _wire(sample(JointFrameMsg))
    body["points_m"] = mutate(body["points_m"])
    _bad(_pack([head, body]), JointFrameMsg, code, "points_m")


def test_hostile_array_shape_does_not_allocate():
    head, body = _wire(sample(GroundProfileMsg))
    body["vertices_sz"] = {"dtype": "<f8", "shape": [10**12, 2], "data": b"\0" * 32}
    tracemalloc.start()
    _bad(_pack([head, body]), GroundProfileMsg, "too_large", "vertices_sz")
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 1_000_000


@pytest.mark.parametrize("prefix", [
    b"\xdd\xff\xff\xff\xff",          # array of 4 G items
    b"\xdf\xff\xff\xff\xff",          # map of 4 G pairs
    b"\xc6\xff\xff\xff\xff",          # bin of 4 GB
    b"\xdb\xff\xff\xff\xff",          # str of 4 GB
    b"\x92\xdd\x7f\xff\xff\xff",      # nested
])
def test_hostile_container_lengths_fail_fast_without_allocating(prefix):
    tracemalloc.start()
    _bad(prefix + b"\x00" * 16, ClockMsg, "malformed")
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 1_000_000


def test_oversized_payload_is_rejected_before_unpacking():
    payload = encode(sample(TerrainMeshMsg))
    with pytest.raises(InvalidMessage) as info:
        decode(payload, TerrainMeshMsg, limits=Limits(max_message_bytes=len(payload) - 1))
    assert info.value.code == "too_large"


def test_truncated_payloads_are_rejected_at_every_length():
    payload = encode(sample(FootstepPlanMsg))
    for n in range(len(payload)):
        with pytest.raises(InvalidMessage):
            decode(payload[:n], FootstepPlanMsg)


def test_trailing_bytes_deep_nesting_and_non_bytes_are_rejected():
    payload = encode(sample(ClockMsg))
    _bad(payload + b"\x00", ClockMsg, "malformed")
    _bad(b"\x91" * 5000 + b"\x00", ClockMsg, "malformed")
    _bad("text", ClockMsg, "type")


def test_wrong_version_type_and_framing_are_rejected():
    head, body = _wire(sample(ClockMsg))
    _bad(_pack([{**head, "version": 2}, body]), ClockMsg, "version", "header.version")
    _bad(_pack([{**head, "type": "JointFrame"}, body]), ClockMsg, "wrong_type", "header.type")
    _bad(_pack([head, body, {}]), ClockMsg, "framing")
    _bad(_pack({"header": head}), ClockMsg, "framing")
    _bad(_pack([{**head, "seq": -1}, body]), ClockMsg, "range", "header.seq")
    _bad(_pack([{**head, "agent": "x" * 129}, body]), ClockMsg, "too_long", "header.agent")
    with pytest.raises(InvalidMessage):
        decode(_pack([{**head, "type": "Nope"}, body]))       # no expected type: unknown name


@pytest.mark.parametrize("cls, field, value, code", [
    (ClockMsg, "stamp_ns", -1, "range"),
    (ClockMsg, "stamp_ns", 1.5, "type"),
    (ClockMsg, "stamp_ns", True, "type"),
    (JointFrameMsg, "phase", "T9", "enum"),
    (JointFrameMsg, "step_index", -2, "range"),
    (JointFrameMsg, "t_s", "0.5", "type"),
    (FootstepPlanMsg, "status", "done", "enum"),
    (FootstepPlanMsg, "steps", {"a": 1}, "type"),
    (PathRequestMsg, "start_s_m", -0.1, "range"),
    (SkeletonMsg, "joint_names", [1, 2], "type"),
])
def test_scalar_and_list_fields_are_checked(cls, field, value, code):
    head, body = _wire(sample(cls))
    _bad(_pack([head, {**body, field: value}]), cls, code)


def test_missing_required_field_named_and_missing_optional_takes_default():
    head, body = _wire(sample(PathRequestMsg))
    _bad(_pack([head, {k: v for k, v in body.items() if k != "waypoints_xy"}]), PathRequestMsg,
         "missing", "waypoints_xy")
    msg = decode(_pack([head, {k: v for k, v in body.items() if k != "request_id"}]), PathRequestMsg)
    assert msg.request_id == 0
    msg = decode(_pack([head, {**body, "added_in_a_later_revision": 1}]), PathRequestMsg)
    assert msg.terrain == "stairs_up"                          # unknown keys are ignored


def test_cross_field_checks():
    head, body = _wire(sample(TerrainMeshMsg))
    faces = np.array([[0, 1, 9]], dtype="<u4")
    bad = {**body, "faces": {"dtype": "<u4", "shape": [1, 3], "data": faces.tobytes()}}
    _bad(_pack([head, bad]), TerrainMeshMsg, "range", "faces")
    head, body = _wire(sample(FootstepPlanMsg))
    body["steps"][1]["index"] = 5
    _bad(_pack([head, body]), FootstepPlanMsg, "range", "steps[1].index")
    head, body = _wire(sample(FootstepPlanMsg))
    body["steps"][2]["foot"] = "middle"
    _bad(_pack([head, body]), FootstepPlanMsg, "enum", "steps[2].foot")
    head, body = _wire(sample(GroundProfileMsg))
    v = np.array([[0, 0], [1, 0], [0.5, 0.1]], dtype="<f8")
    _bad(_pack([head, {**body, "vertices_sz": {"dtype": "<f8", "shape": [3, 2], "data": v.tobytes()}}]),
         GroundProfileMsg, "range", "vertices_sz")
    head, body = _wire(sample(JointFramesMsg))
    body["phase"] = {"dtype": "|u1", "shape": [4], "data": bytes([1, 2, 9, 1])}
    _bad(_pack([head, body]), JointFramesMsg, "range", "phase")
    head, body = _wire(sample(SkeletonMsg))
    _bad(_pack([head, {**body, "parents": [-1, 0, 1, 2, 0, 4, 6, 3, 6]}]), SkeletonMsg, "range")


def test_peek_header_reads_only_the_header():
    payload = encode(sample(TerrainMeshMsg))
    assert peek_header(payload).type == "TerrainMesh"
    with pytest.raises(InvalidMessage):
        peek_header(b"\x92\xc0")
    with pytest.raises(InvalidMessage):
        peek_header(b"")
