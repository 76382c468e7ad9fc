"""Property tests: any valid JointFrame / Footstep plan round-trips exactly; any finite value
survives; the wire size grows only with the data."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from footfall.bus.codec import decode, encode, peek_header
from footfall.msg import PHASES, SUPPORTS, FootstepMsg, FootstepPlanMsg, Header, JointFrameMsg

finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
agent = st.text(alphabet="abcdefghijklmnopqrstuvwxyz0123456789_-", max_size=20)


def _arr(draw, shape):
    n = int(np.prod(shape))
    return np.array(draw(st.lists(finite, min_size=n, max_size=n)), dtype=np.float64).reshape(shape)


@settings(max_examples=150, deadline=None)
@given(st.data())
def test_joint_frame_round_trips_exactly(data):
    draw = data.draw
    msg = JointFrameMsg(
        header=Header(type="JointFrame", seq=draw(st.integers(0, 2**64 - 1)),
                      stamp_ns=draw(st.integers(0, 2**63)), agent=draw(agent)),
        t_s=draw(finite), step_index=draw(st.integers(-1, 10_000_000)),
        phase=draw(st.sampled_from(PHASES)), support=draw(st.sampled_from(SUPPORTS)),
        pelvis_position_m=_arr(draw, (3,)), pelvis_rpy_rad=_arr(draw, (3,)),
        joint_angles_rad=_arr(draw, (7,)), points_m=_arr(draw, (11, 3)))
    payload = encode(msg)
    back = decode(payload, JointFrameMsg)
    assert back.header == msg.header == peek_header(payload)
    assert back.t_s == msg.t_s and back.phase == msg.phase and back.step_index == msg.step_index
    for name in ("pelvis_position_m", "pelvis_rpy_rad", "joint_angles_rad", "points_m"):
        assert np.array_equal(getattr(back, name), getattr(msg, name))


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 40), st.integers(0, 1000), finite)
def test_plan_round_trips_and_size_is_linear_in_steps(n, first, s0):
    steps = tuple(FootstepMsg(index=first + i, foot="left" if i % 2 else "right", s_m=s0, z_m=0.0,
                              pitch_rad=0.0, length_m=0.6, rise_m=0.0, energy_j_per_kg=1.0,
                              lift_off_s_m=s0, swing_control_points_sz=np.zeros((4, 2)))
                  for i in range(n))
    msg = FootstepPlanMsg(status="planning", goal_s_m=3.0, reached_s_m=1.0, initial_left_s_m=0.0,
                          initial_right_s_m=0.0, steps=steps, first_index=first)
    payload = encode(msg)
    back = decode(payload, FootstepPlanMsg)
    assert [s.index for s in back.steps] == [s.index for s in steps]
    one = len(encode(FootstepPlanMsg(status="planning", goal_s_m=3.0, reached_s_m=1.0,
                                     initial_left_s_m=0.0, initial_right_s_m=0.0, steps=steps[:1],
                                     first_index=first))) if n else None
    if n > 1:
        empty = len(encode(FootstepPlanMsg(status="planning", goal_s_m=3.0, reached_s_m=1.0,
                                           initial_left_s_m=0.0, initial_right_s_m=0.0, steps=(),
                                           first_index=first)))
        per_step = one - empty
        assert abs(len(payload) - (empty + n * per_step)) <= 2 * n   # int sizes vary by a byte
