"""GaitStream: incremental frames equal the batch, replanning keeps the stream continuous."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from footfall.core.gait import Frames, GaitStream, generate_frames
from footfall.core.motion_check import check_motion
from footfall.errors import InfeasibleError
from test_gait_support import BODY, GEOMETRIC, kinds, scenario, scenario_names


def _stream(spec, plan) -> GaitStream:
    return GaitStream(spec.profile, spec.path, BODY, initial_left_s_m=plan.initial_left_s_m,
                      initial_right_s_m=plan.initial_right_s_m, initial_z_m=plan.initial_z_m)


def _assert_same(a: Frames, b: Frames) -> None:
    assert len(a) == len(b)
    for field in dataclasses.fields(Frames):
        x, y = np.asarray(getattr(a, field.name)), np.asarray(getattr(b, field.name))
        if x.dtype.kind == "f":
            assert np.abs(x - y).max(initial=0.0) <= 1e-12, field.name
        else:
            assert np.array_equal(x, y), field.name


@pytest.mark.parametrize("late_end", [False, True])
@pytest.mark.parametrize("name", scenario_names())
def test_streaming_step_by_step_equals_the_batch(name, late_end):
    """Every scenario, a step at a time; the end of the walk told with the last step or only
    after the frames known so far have been pulled (the last step's heel strike and the final
    standing depend on it, the frames before may not)."""
    spec, plan, batch = scenario(name)
    stream = _stream(spec, plan)
    rng = np.random.default_rng(7)
    blocks = []

    def pull() -> None:
        while True:
            block = stream.next_frames(int(rng.integers(1, 40)))
            if not len(block):
                break
            blocks.append(block)

    for i, step in enumerate(plan.steps):
        stream.add_steps([step], complete=not late_end and i == len(plan.steps) - 1)
        pull()
    if late_end:
        stream.add_steps([], complete=True)
        pull()
    assert stream.finished
    _assert_same(Frames.concatenate(blocks), batch)


def test_frames_wait_for_the_next_step():
    spec, plan, batch = scenario("flat")
    stream = _stream(spec, plan)
    stream.add_steps(plan.steps[:3])
    got = stream.next_frames(10_000)
    assert 0 < len(got) < len(batch) and not stream.finished
    assert len(stream.next_frames(10_000)) == 0           # nothing more until a step arrives
    stream.add_steps(plan.steps[3:], complete=True)
    rest = stream.next_frames(10_000)
    _assert_same(Frames.concatenate([got, rest]), batch)
    assert stream.finished and len(stream.next_frames(5)) == 0


def test_replacing_future_steps_keeps_the_stream_continuous():
    spec, plan, batch = scenario("flat")
    stream = _stream(spec, plan)
    stream.add_steps(plan.steps[:5])
    first = stream.next_frames(10_000)
    # A replan from step 5: the same stance, the steps after it shifted by 5 cm.
    shifted = [dataclasses.replace(st, s_m=st.s_m - 0.05, swing_control_points_sz=st.swing_control_points_sz
                                   - np.array([[0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.05, 0.0]]))
               if i == 0 else dataclasses.replace(st, s_m=st.s_m - 0.05, lift_off_s_m=st.lift_off_s_m - 0.05,
                                                  swing_control_points_sz=st.swing_control_points_sz - [0.05, 0.0])
               for i, st in enumerate(plan.steps[5:])]
    stream.replace_future_steps(5, shifted, complete=True)
    rest = stream.next_frames(10_000)
    frames = Frames.concatenate([first, rest])
    assert stream.finished
    assert kinds(check_motion(frames, spec.profile, spec.path, BODY)) & GEOMETRIC == set()
    step = np.linalg.norm(np.diff(frames.positions_m, axis=0), axis=2)
    k = len(first) - 1                                      # where the new steps took over: no jump
    assert np.all(step[k] <= 2.5 * np.maximum(step[k - 1], step[k + 1]) + 0.015)
    assert frames.positions_m[-1, [3, 8], 0].max() == pytest.approx(plan.steps[-1].s_m - 0.05, abs=1e-9)


def test_a_step_already_in_motion_cannot_be_replaced():
    spec, plan, batch = scenario("flat")
    stream = _stream(spec, plan)
    stream.add_steps(plan.steps[:5])
    stream.next_frames(10_000)
    with pytest.raises(InfeasibleError, match="already in motion"):
        stream.replace_future_steps(3, plan.steps[3:])
    with pytest.raises(InfeasibleError, match="outside"):
        stream.replace_future_steps(9, plan.steps[5:])


def test_generate_frames_of_an_empty_plan_stands_still():
    spec, plan, _ = scenario("flat")
    empty = dataclasses.replace(plan, steps=())
    frames = generate_frames(empty, spec.profile, spec.path, BODY)
    assert len(frames) > 10 and np.all(frames.support == 0)
    assert np.ptp(frames.positions_m, axis=0).max() < 1e-9


def test_lift_off_s_says_until_when_steps_can_be_replaced():
    """GaitStream.lift_off_s(j): steps j.. may be replaced while no pulled frame is later than it;
    for a step not known yet it is the horizon (frames before it are final)."""
    spec, plan, _ = scenario("flat")
    stream = _stream(spec, plan)
    stream.add_steps(plan.steps[:5])
    fps = stream.params.fps
    limit = stream.lift_off_s(4)
    assert 0.0 < limit < stream.lift_off_s(5)
    # pull every frame up to the limit: step 4 can still be replaced
    stream.next_frames(int(limit * fps) + 1)
    assert (stream.frames_emitted - 1) / fps <= limit + 1e-12
    stream.replace_future_steps(4, plan.steps[4:5])
    # one frame past it: step 4 is in motion
    stream.next_frames(1)
    assert (stream.frames_emitted - 1) / fps > limit
    with pytest.raises(InfeasibleError, match="already in motion"):
        stream.replace_future_steps(4, plan.steps[4:5])
    # everything known: the frames stop just before the horizon, lift_off_s of the next step
    stream.next_frames(10_000)
    assert (stream.frames_emitted - 1) / fps < stream.lift_off_s(5) <= stream.frames_emitted / fps + 1e-9
