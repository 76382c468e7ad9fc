"""The toe joints on the wire: JointFrame(s) carry toe_angles_rad, HumanoidModel ball_m and the toe
limits; revision 1 messages (without them) decode as straight toes and a scaled ball."""

from __future__ import annotations

import msgpack
import numpy as np
import pytest

from footfall.bus.codec import decode, encode
from footfall.core.body import Body
from footfall.msg import HumanoidModelMsg, InvalidMessage, JointFrameMsg, JointFramesMsg
from footfall.msg.samples import sample
from footfall.msg.schema import ROOT


def _wire(msg):
    return msgpack.unpackb(encode(msg))


def _pack(obj):
    return msgpack.packb(obj, use_bin_type=True)


def _array(a: np.ndarray) -> dict:
    a = np.ascontiguousarray(a, dtype="<f8")
    return {"dtype": "<f8", "shape": list(a.shape), "data": a.tobytes()}


def test_revision_1_frames_decode_as_straight_toes():
    one = decode((ROOT / "golden" / "JointFrame.r1.msgpack").read_bytes(), JointFrameMsg)
    assert one.toe_angles_rad.shape == (2,) and not one.toe_angles_rad.any()
    block = decode((ROOT / "golden" / "JointFrames.r1.msgpack").read_bytes(), JointFramesMsg)
    assert len(block.toe_angles_rad) == 0 and block.toe_angles().shape == (len(block), 2)
    assert not block.toe_angles().any() and not block.frame(2).toe_angles_rad.any()


def test_toe_angles_survive_the_round_trip():
    msg = sample(JointFrameMsg)
    assert np.array_equal(decode(encode(msg), JointFrameMsg).toe_angles_rad, [0.35, 0.0])
    block = decode(encode(sample(JointFramesMsg)), JointFramesMsg)
    assert np.array_equal(block.toe_angles(), sample(JointFramesMsg).toe_angles_rad)
    assert block.frame(3).toe_angles_rad.tolist() == [0.2, 0.0]


@pytest.mark.parametrize("cls, value, code", [
    (JointFrameMsg, np.array([0.1, np.nan]), "not_finite"),
    (JointFrameMsg, np.array([0.1, 0.2, 0.3]), "shape"),
    (JointFramesMsg, np.zeros((3, 2)), "shape"),              # 4 frames, 3 rows
    (JointFramesMsg, np.zeros((4, 3)), "shape"),
    (JointFramesMsg, np.full((4, 2), np.inf), "not_finite"),
])
def test_bad_toe_angles_are_rejected_with_the_field_named(cls, value, code):
    head, body = _wire(sample(cls))
    with pytest.raises(InvalidMessage) as info:
        decode(_pack([head, {**body, "toe_angles_rad": _array(value)}]), cls, topic="t/x")
    assert info.value.code == code and info.value.field == "toe_angles_rad", str(info.value)
    assert "\n" not in str(info.value)


def test_humanoid_model_carries_the_ball_and_the_toe_limits():
    body = Body.scaled(1.5, toe_min_rad=-0.4, toe_max_rad=1.0)
    back = decode(encode(HumanoidModelMsg.from_body(body)), HumanoidModelMsg).to_body()
    assert back == body and back.ball_m == pytest.approx(0.15 * 1.5 / 1.75)
    old = decode((ROOT / "golden" / "HumanoidModel.r1.msgpack").read_bytes(), HumanoidModelMsg)
    assert old.ball_m is None
    old_body = old.to_body()
    assert old_body.ball_m == pytest.approx(old.toe_m * 0.15 / 0.22)
    assert old_body.toe_max_rad == Body().toe_max_rad and old_body.toe_min_rad == Body().toe_min_rad
    head, wire_body = _wire(HumanoidModelMsg.from_body(Body()))
    with pytest.raises(InvalidMessage) as info:
        decode(_pack([head, {**wire_body, "ball_m": 0.3}]), HumanoidModelMsg, topic="t/x")
    assert info.value.field == "ball_m" and info.value.code == "range"
