"""The incremental paths of the gait core give the same bits as computing everything afresh."""

from __future__ import annotations

import dataclasses

import numpy as np

from footfall.core.gait import Frames, GaitStream, generate_frames_batch
from footfall.core.turning import placement_yaws_rad
from test_gait_support import BODY, scenario


def test_headings_continued_from_known_ones_equal_the_full_computation():
    """A stream's placements keep their headings; the rest continue from them (U-turn)."""
    spec, plan, _ = scenario("curved_180")
    s = [plan.initial_left_s_m, plan.initial_right_s_m] + [st.s_m for st in plan.steps]
    side = [1, -1] + [1 if st.foot == "left" else -1 for st in plan.steps]
    full = placement_yaws_rad(spec.path, s, side)
    assert np.ptp(full) > 3.0                       # the walk really turns
    for k in (2, 3, len(s) // 2, len(s) - 1, len(s)):
        assert np.array_equal(placement_yaws_rad(spec.path, s, side, known_rad=full[:k]), full)


def test_batch_equals_each_agent_bit_for_bit():
    specs = [scenario(n) for n in ("flat", "curved_180", "upstairs")]
    batch = generate_frames_batch([p for _, p, _ in specs], [sp.profile for sp, _, _ in specs],
                                  [sp.path for sp, _, _ in specs], BODY)
    for (_, _, one), got in zip(specs, batch, strict=True):
        for field in dataclasses.fields(Frames):
            assert np.array_equal(getattr(one, field.name), getattr(got, field.name)), field.name


def test_stream_a_step_at_a_time_equals_the_batch_bit_for_bit():
    """Resumed table builds (kept placements, headings, push-offs) change no bit of a frame."""
    for name in ("curved_180", "downstairs"):
        spec, plan, batch = scenario(name)
        stream = GaitStream(spec.profile, spec.path, BODY, initial_left_s_m=plan.initial_left_s_m,
                            initial_right_s_m=plan.initial_right_s_m, initial_z_m=plan.initial_z_m)
        blocks = []
        for i, step in enumerate(plan.steps):
            stream.add_steps([step], complete=i == len(plan.steps) - 1)
            while len(block := stream.next_frames(7)):
                blocks.append(block)
        got = Frames.concatenate(blocks)
        for field in dataclasses.fields(Frames):
            assert np.array_equal(getattr(batch, field.name), getattr(got, field.name)), (name, field.name)

