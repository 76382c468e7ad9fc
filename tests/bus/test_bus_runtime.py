"""The node runtime through the FakeBus harness: dispatch, params, timers, diagnostics, naming."""

from __future__ import annotations

import dataclasses
import os
import select
import threading

import msgpack
import pytest

from footfall.bus import Node, on, resolve_topic, timer
from footfall.bus.codec import encode
from footfall.bus.fake import FakeBus, NodeHarness
from footfall.bus.params import parse_assignments, parse_params
from footfall.bus.transport import RawMessage
from footfall.errors import ConfigError, MessageError
from footfall.msg import ClockMsg, GroundProfileMsg, Header, JointFrameMsg
from footfall.msg.samples import sample

from echo_node import EchoNode


def test_handler_sees_validated_message_and_publishes_with_header():
    h = NodeHarness(EchoNode, params={"factor": "3"}).start()
    h.feed("echo/in", ClockMsg(stamp_ns=7), agent="a9")
    (out,) = h.published("echo/out")
    assert out.stamp_ns == 21 and out.header.agent == "a9" and out.header.seq == 0
    assert out.header.stamp_ns == h.clock.wall_ns and not out.header.latched
    h.feed("echo/in", ClockMsg(stamp_ns=1))
    assert [m.header.seq for m in h.published("echo/out")] == [0, 1]
    ready = h.heartbeats()[0]
    assert ready.state == "ready" and "echo/in" in ready.subscribes and "echo/out" in ready.publishes


def test_bad_message_dropped_counted_and_reported_once_per_cause():
    h = NodeHarness(EchoNode, strict=False).start()
    good = h.runner.counters["received"]
    for _ in range(5):
        h.feed_raw("echo/in", b"\x00garbage")
    head, body = msgpack.unpackb(encode(ClockMsg(stamp_ns=1)))
    h.feed_raw("echo/in", msgpack.packb([{**head, "version": 9}, body]))   # another cause
    h.feed("echo/in", ClockMsg(stamp_ns=1))
    assert h.runner.counters["dropped"] == 6
    assert h.runner.counters["received"] == good + 1
    diags = h.diagnostics()
    assert len(diags) == 2 and all(d.topic == "echo/in" and d.count == 1 for d in diags)
    assert max(h.runner.causes.values()) == 5


def test_strict_mode_raises_message_error():
    h = NodeHarness(EchoNode, strict=True).start()
    with pytest.raises(MessageError):
        h.feed_raw("echo/in", b"\x00")


def test_handler_exception_is_caught_counted_and_reported_once():
    h = NodeHarness(EchoNode, strict=False).start()
    bad = dataclasses.replace(sample(JointFrameMsg), step_index=999)
    for _ in range(3):
        h.feed("gait/frames", bad)
    h.feed("gait/frames", sample(JointFrameMsg))
    assert h.runner.counters["handler_errors"] == 3 and h.node.frames == 4
    errors = [d for d in h.diagnostics() if d.level == "error"]
    assert len(errors) == 1 and "cursed" in errors[0].reason


def test_a_timer_that_raises_is_caught_counted_and_reported_once_and_keeps_ticking():
    h = NodeHarness(EchoNode, params={"tick_period_s": 0.1, "tick_fail_at": 3}, strict=False).start()
    h.advance(1.0, step_s=0.1)
    assert [m.stamp_ns for m in h.published("echo/ticks")] == [1, 2, 4, 5, 6, 7, 8, 9, 10]
    assert h.runner.counters["handler_errors"] == 1
    (error,) = [d for d in h.diagnostics() if d.level == "error"]
    assert "timer tick raised RuntimeError: tick 3 is cursed" in error.reason
    strict = NodeHarness(EchoNode, params={"tick_period_s": 0.1, "tick_fail_at": 1}, strict=True).start()
    with pytest.raises(RuntimeError, match="cursed"):
        strict.advance(0.2, step_s=0.1)


def test_timers_keep_a_deadline_schedule_and_count_lateness():
    h = NodeHarness(EchoNode, params={"tick_period_s": 0.1}).start()
    h.advance(1.0, step_s=0.03)                        # ticks fire up to 0.02 s late, never drift
    t = h.node.timers["tick"]
    assert t.ticks == 10 and t.late_ticks == 0
    assert t.next_ns == h.runner.timers[0].next_ns
    h.advance(0.55, step_s=0.55)                       # a stall of 5 periods: one late tick, rest skipped
    assert t.ticks == 11 and t.late_ticks == 1 and t.skipped == 4
    assert [m.stamp_ns for m in h.published("echo/ticks")] == list(range(1, 12))
    (late,) = [d for d in h.diagnostics() if "fell behind" in d.reason]
    assert "skipped 4 tick(s)" in late.reason


def test_heartbeat_every_period_with_counters():
    h = NodeHarness(EchoNode, params={"heartbeat_period_s": 0.5}).start()
    h.feed("echo/in", ClockMsg(stamp_ns=1))
    h.advance(1.6, step_s=0.1)
    beats = h.heartbeats()
    assert len(beats) == 1 + 3 and beats[-1].received == 1 and beats[-1].published >= 1


def _clock_node(period_s: float) -> type[Node]:
    """A node whose timer of ``period_s`` records the node's time (sim time here) at each tick."""
    class ClockedNode(Node):
        publishes = {"out": ClockMsg}

        def setup(self):
            self.seen = []

        @timer(period_s)
        def tick(self):
            self.seen.append(self.now_ns())

    return ClockedNode


def test_sim_time_follows_the_clock_topic():
    h = NodeHarness(_clock_node(0.5), params={"use_sim_time": "true"}).start()
    assert h.node.now_ns() == 0
    for t_ns in (10**9, 10**9 + 4 * 10**8, 10**9 + 6 * 10**8, 2 * 10**9 + 2 * 10**8):
        h.feed("clock", ClockMsg(stamp_ns=t_ns))
    assert h.node.now_ns() == 2 * 10**9 + 2 * 10**8
    assert h.node.seen == [10**9 + 6 * 10**8, 2 * 10**9 + 2 * 10**8]


def test_timer_schedules_begin_at_readiness_not_at_construction():
    class SlowSetup(Node):
        publishes = {"out": ClockMsg}

        def setup(self):
            self.ticks = 0
            harness.clock.advance(1.0)    # a slow setup (imports, a big terrain) before readiness

        @timer(0.01)
        def tick(self):
            self.ticks += 1

    harness = NodeHarness(SlowSetup)
    harness.start()
    harness.advance(0.05)
    t = harness.node.timers["tick"]
    assert t.skipped == 0 and t.late_ticks == 0, "setup time was counted as timer lateness"
    assert 4 <= harness.node.ticks <= 5


def test_sim_time_going_back_reanchors_timers_and_tells_the_node():
    class LoopNode(Node):
        publishes = {"out": ClockMsg}

        def setup(self):
            self.seen, self.resets = [], []

        @timer(0.5)
        def tick(self):
            self.seen.append(self.now_ns())

        def on_time_reset(self, old_ns, new_ns):
            self.resets.append((old_ns, new_ns))

    h = NodeHarness(LoopNode, params={"use_sim_time": "true"}).start()
    for t_ns in (10**9, 16 * 10**8, 22 * 10**8):
        h.feed("clock", ClockMsg(stamp_ns=t_ns))
    assert h.node.seen == [16 * 10**8, 22 * 10**8]
    # a replay loops: the clock starts again from its first stamp
    for t_ns in (10**9, 16 * 10**8):
        h.feed("clock", ClockMsg(stamp_ns=t_ns))
    assert h.node.resets == [(22 * 10**8, 10**9)]
    assert h.runner.time_resets == 1
    assert h.node.seen == [16 * 10**8, 22 * 10**8, 16 * 10**8], \
        "timers stayed silent after the clock went back"
    # footfall replay flags a loop back to the very same stamp: still a reset
    h.feed("clock", ClockMsg(stamp_ns=16 * 10**8), frame_id="reset")
    assert h.node.resets[-1] == (16 * 10**8, 16 * 10**8) and h.runner.time_resets == 2
    h.feed("clock", ClockMsg(stamp_ns=21 * 10**8))
    assert h.node.seen[-1] == 21 * 10**8


def test_a_burst_of_clocks_drained_at_once_ticks_at_each_clock():
    """Clocks that arrive together (a replay ahead of a busy node) are one drain of the loop: the
    schedule starts at the first of them and each due tick fires at its own clock's time."""
    h = NodeHarness(_clock_node(0.1), params={"use_sim_time": "true"}).start()
    stamps = [10**9 + k * 10**8 for k in range(6)]
    burst = [(t, "") for t in stamps] + [(10**9, "reset")] + [(t, "") for t in stamps[1:3]]
    for t_ns, frame_id in burst:                         # a pass, a loop back, a new pass
        h.bus.inject(RawMessage("clock", encode(ClockMsg(stamp_ns=t_ns), header=Header(
            stamp_ns=t_ns, frame_id=frame_id)), 0))
    h.runner.spin_once(0.0)
    assert h.node.seen == stamps[1:] + stamps[1:3]
    assert h.runner.time_resets == 1 and not h.diagnostics()


def test_params_convert_from_strings_and_json_with_clear_errors():
    @dataclasses.dataclass(frozen=True, slots=True, kw_only=True)
    class P:
        rate_hz: float = 30.0
        levels: int = 13
        kind: str = "bfp"
        on: bool = False
        steps: tuple[float, ...] = ()

    p = parse_params(P, {"rate_hz": "60", "levels": 5, "on": "yes", "steps": "0.3,0.6"})
    assert (p.rate_hz, p.levels, p.on, p.steps) == (60.0, 5, True, (0.3, 0.6))
    for values, text in (({"rate": "1"}, "unknown parameter 'rate'"),
                         ({"levels": "many"}, "parameter levels: expected an integer"),
                         ({"rate_hz": "nan"}, "expected a finite number"),
                         ({"on": "maybe"}, "expected true or false")):
        with pytest.raises(ConfigError, match=text):
            parse_params(P, values, node="planner")
    with pytest.raises(ConfigError):
        parse_assignments(["novalue"])
    with pytest.raises(ConfigError, match="unknown parameter"):
        NodeHarness(EchoNode, params={"facter": 2})


def test_node_declarations_are_checked_at_class_creation():
    with pytest.raises(TypeError, match="no handler"):
        class Missing(Node):
            subscribes = {"terrain/profile": GroundProfileMsg}
    with pytest.raises(TypeError, match="undeclared"):
        class Extra(Node):
            @on("x/y")
            def f(self, msg, topic):
                pass


def test_publish_checks_topic_and_type():
    h = NodeHarness(EchoNode).start()
    with pytest.raises(ValueError):
        h.node.publish("not/declared", ClockMsg(stamp_ns=1))
    with pytest.raises(TypeError):
        h.node.publish("echo/out", sample(JointFrameMsg))


def test_latched_flag_comes_from_the_topic_table():
    class Pub(Node):
        publishes = {"terrain/profile": GroundProfileMsg}

    h = NodeHarness(Pub).start()
    h.node.publish("terrain/profile", sample(GroundProfileMsg), agent="a1")
    (msg,) = h.published("terrain/profile")
    assert msg.header.latched and msg.header.agent == "a1"


def test_remaps_and_namespaces():
    assert resolve_topic("terrain/profile", namespace="r1") == "r1/terrain/profile"
    assert resolve_topic("heartbeat", namespace="r1") == "heartbeat"
    assert resolve_topic("/global/x", namespace="r1") == "global/x"
    assert resolve_topic("echo/in", namespace="r1", remaps={"echo/in": "other"}) == "r1/other"
    h = NodeHarness(EchoNode, namespace="r1", remaps={"echo/out": "/flat"}).start()
    h.feed("r1/echo/in", ClockMsg(stamp_ns=2))
    h.feed("echo/in", ClockMsg(stamp_ns=3))            # not our wire name: ignored
    assert [m.stamp_ns for m in h.published("flat")] == [2]


def test_fake_bus_loops_back_exact_topics():
    bus = FakeBus()
    bus.subscribe("a/b", ClockMsg)
    bus.publish("a/bc", ClockMsg(stamp_ns=1))
    bus.publish("a/b", ClockMsg(stamp_ns=2))
    got = bus.recv()
    assert got.topic == "a/b" and got.msg.stamp_ns == 2 and bus.recv() is None
    assert [r.topic for r in bus.sent] == ["a/bc", "a/b"]


def test_run_node_in_a_thread_stops_on_request_with_exit_code_0(broker):
    from footfall.bus import run_node

    class StopOnFirst(Node):
        subscribes = {"stop/now": ClockMsg}

        def on_now(self, msg, topic):
            self.request_stop()

    result = {}
    r, w = os.pipe()
    thread = threading.Thread(target=lambda: result.setdefault("code", run_node(
        StopOnFirst, name="stopper", broker_pub=broker.pub_addr, broker_sub=broker.sub_addr,
        ready_fd=w, handle_signals=False)))
    thread.start()
    assert select.select([r], [], [], 20)[0] and os.read(r, 16) == b"ready\n"
    os.close(r)
    pub = broker.client()
    pub.publish("stop/now", ClockMsg(stamp_ns=1))
    thread.join(20)
    assert not thread.is_alive() and result["code"] == 0
