"""The replay schedule on a simulated clock: order, rate, window, topics, remap, loop, sim time,
pause and step.  The transport is the only part left out (test_record_replay.py has it)."""

from __future__ import annotations

import numpy as np
import pytest

from footfall.errors import ConfigError
from footfall.recording import BagWriter
from footfall.recording.player import Controls, ReplayOptions, parse_remap, play

T0_NS = 1_800_000_000_000_000_000


class SimControls(Controls):
    """Controls whose waiting advances a simulated monotonic clock; scripted key presses."""

    def __init__(self, script=None):
        super().__init__()
        self.t = 100.0
        self.script = dict(script or {})  # publish count -> action

    def now(self) -> float:
        return self.t

    def poll(self, timeout_s: float) -> None:
        self.t += timeout_s


def _bag(tmp_path, rng, n=200):
    path = tmp_path / "in.mcap"
    traffic = []
    t_ns = T0_NS
    with BagWriter(path) as writer:
        for i in range(n):
            t_ns += int(rng.integers(0, 40_000_000))
            topic = ["nav/path", "terrain/profile", "gait/frames"][int(rng.integers(3))]
            payload = rng.bytes(int(rng.integers(1, 64)))
            writer.write(topic, payload, log_time_ns=t_ns, publish_time_ns=t_ns - 5)
            traffic.append((topic, payload, t_ns))
    return path, traffic


def _run(path, options, controls=None):
    controls = controls or SimControls()
    sent, clocks = [], []

    def publish(topic, payload):
        sent.append((topic, payload, controls.now()))
        action = controls.script.get(len(sent))
        if action == "pause":
            controls.paused = True
        elif action == "stop":
            controls.stop.set()

    stats = play(path, options, publish=publish,
                 publish_clock=lambda ns, reset: clocks.append((ns, reset, controls.now())),
                 controls=controls, now=controls.now)
    return sent, clocks, stats


@pytest.mark.parametrize("rate", [1.0, 2.5, 0.3])
def test_messages_go_out_in_file_order_on_their_deadlines(tmp_path, rate):
    rng = np.random.default_rng(1)
    path, traffic = _bag(tmp_path, rng)
    sent, _clocks, stats = _run(path, ReplayOptions(rate=rate))
    assert [(t, p) for t, p, _ in sent] == [(t, p) for t, p, _ in traffic]
    start = sent[0][2]
    for (_t, _p, at), (_t2, _p2, log_ns) in zip(sent, traffic):
        due = start + (log_ns - traffic[0][2]) / 1e9 / rate
        # Never early; late by at most one poll quantum of the simulated clock.
        assert due - 1e-9 <= at <= due + 1e-6
    assert stats.messages == len(traffic) and stats.passes == 1


def test_fast_mode_sends_everything_without_waiting(tmp_path):
    rng = np.random.default_rng(2)
    path, traffic = _bag(tmp_path, rng)
    sent, _clocks, _stats = _run(path, ReplayOptions(fast=True))
    assert [p for _t, p, _ in sent] == [p for _t, p, _ in traffic]
    assert {at for *_x, at in sent} == {sent[0][2]}


def test_window_topics_and_remap(tmp_path):
    rng = np.random.default_rng(3)
    path, traffic = _bag(tmp_path, rng, n=400)
    options = ReplayOptions(start_s=1.0, duration_s=2.0, topics=frozenset({"nav/path", "gait/frames"}),
                            remap=parse_remap(["gait/frames:=old/frames"]), fast=True)
    sent, _c, _s = _run(path, options)
    kept = [(t, p) for t, p, ns in traffic if t in options.topics]
    # The window is relative to the first message of the kept topics.
    first = next(ns for t, _p, ns in traffic if t in options.topics)
    expected = [("old/frames" if t == "gait/frames" else t, p) for t, p, ns in traffic
                if t in options.topics and 1e9 <= ns - first < 3e9]
    assert kept and expected and [(t, p) for t, p, _ in sent] == expected


def test_loop_repeats_and_the_clock_says_reset_when_time_goes_back(tmp_path):
    rng = np.random.default_rng(4)
    path, traffic = _bag(tmp_path, rng, n=50)
    controls = SimControls(script={len(traffic) * 3: "stop"})
    sent, clocks, stats = _run(path, ReplayOptions(loop=True, clock_hz=50.0), controls)
    assert len(sent) == 3 * len(traffic) and stats.passes >= 3
    assert [p for _t, p, _ in sent] == [p for _t, p, _ in traffic] * 3
    resets = [i for i, (_ns, reset, _at) in enumerate(clocks) if reset]
    assert len(resets) == 2
    steps = np.diff([ns for ns, _r, _a in clocks])
    # Time goes backwards exactly where a clock says reset, and only there.
    assert [i + 1 for i in np.flatnonzero(steps < 0)] == resets


def test_clock_is_recorded_time_at_its_rate(tmp_path):
    rng = np.random.default_rng(5)
    path, traffic = _bag(tmp_path, rng, n=100)
    sent, clocks, _stats = _run(path, ReplayOptions(clock_hz=100.0))
    values = np.array([ns for ns, _r, _a in clocks])
    assert values[0] == traffic[0][2]
    assert (np.diff(values) == 10_000_000).all()
    assert values[-1] <= traffic[-1][2] < values[-1] + 10_000_000
    # Each tick goes out at its own due time, before any message logged after it.
    start = clocks[0][2]
    for ns, _r, at in clocks:
        assert abs(at - (start + (ns - traffic[0][2]) / 1e9)) < 1e-6


def test_pause_holds_and_step_sends_one_message(tmp_path):
    rng = np.random.default_rng(6)
    path, traffic = _bag(tmp_path, rng, n=30)

    class Scripted(SimControls):
        polls_paused = 0

        def poll(self, timeout_s):
            super().poll(timeout_s)
            if self.paused:
                self.polls_paused += 1
                if self.polls_paused == 50:   # 5 s of pause, then one step
                    self.request_step()
                if self.polls_paused == 80:   # 3 s later, resume
                    self.paused = False

    controls = Scripted(script={10: "pause"})
    sent, _c, _s = _run(path, ReplayOptions(), controls)
    assert [p for _t, p, _ in sent] == [p for _t, p, _ in traffic]
    gap_step = sent[10][2] - sent[9][2]
    gap_resume = sent[11][2] - sent[10][2]
    assert gap_step >= 5.0 - 1e-6          # held while paused
    assert gap_resume >= 3.0 - 1e-6        # the step sent exactly one message
    # After the resume, the schedule continues at the recorded spacing.
    for k in range(12, len(sent)):
        want = (traffic[k][2] - traffic[k - 1][2]) / 1e9
        assert abs((sent[k][2] - sent[k - 1][2]) - want) < 1e-6


@pytest.mark.parametrize("kwargs", [dict(rate=0), dict(rate=-1), dict(rate=float("nan")),
                                    dict(start_s=-1), dict(duration_s=0), dict(clock_hz=0)])
def test_bad_options_are_config_errors(kwargs):
    with pytest.raises(ConfigError):
        ReplayOptions(**kwargs)


@pytest.mark.parametrize("item", ["a", "a:=", ":=b", "a=b"])
def test_bad_remap_is_a_config_error(item):
    with pytest.raises(ConfigError, match="OLD:=NEW"):
        parse_remap([item])
