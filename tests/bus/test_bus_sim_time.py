"""Sim time over real processes: a `footfall broker` and a `footfall run` node with
``use_sim_time`` and a periodic timer, driven by ``clock`` messages this test publishes the way
``footfall replay --loop --clock`` does (docs/recording.md, "Loops and time going backwards")."""

from __future__ import annotations

import pytest

from footfall.bus import Bus
from footfall.msg import ClockMsg, Header

from bus_helpers import free_tcp_endpoints

PERIOD_NS = 100_000_000          # the node's tick period: 0.1 s of sim time
T0_NS = 1_000_000_000            # the "recording" starts at 1 s


@pytest.fixture
def sim_node(spawn):
    """A broker process, a use_sim_time EchoNode process ticking every 0.1 s of sim time, and a
    client subscribed to its ticks and reset notices."""
    pub, sub = free_tcp_endpoints(2)
    broker = spawn("broker", "--pub-bind", pub, "--sub-bind", sub)
    node = spawn("run", "tests.bus.echo_node:EchoNode", "--broker-pub", pub, "--broker-sub", sub,
                 "--name", "simmer", "--param", "use_sim_time=true",
                 "--param", f"tick_period_s={PERIOD_NS / 1e9}")
    with Bus(pub_addr=pub, sub_addr=sub) as bus:
        bus.subscribe("echo/ticks")
        bus.subscribe("echo/resets")
        bus.wait_ready()
        yield bus, node
    assert node.terminate()[0] == 0
    assert broker.terminate()[0] == 0


def _clock(bus: Bus, stamp_ns: int, *, reset: bool = False) -> None:
    bus.publish("clock", ClockMsg(stamp_ns=stamp_ns),
                header=Header(stamp_ns=stamp_ns, frame_id="reset" if reset else ""))


def _next(bus: Bus, topic: str, timeout_s: float = 5.0):
    """The next message on ``topic`` (others were not subscribed); fails on timeout."""
    got = bus.recv(timeout_s)
    assert got is not None, f"nothing on {topic} within {timeout_s} s"
    assert got.topic == topic, f"expected {topic}, got {got.topic} ({got.msg})"
    return got.msg


def _tick_at(bus: Bus, stamp_ns: int) -> None:
    """Publish a clock one period on and wait for the tick it makes due (lock step: each clock
    is dispatched on its own, so no tick is merged into a later one)."""
    _clock(bus, stamp_ns)
    tick = _next(bus, "echo/ticks")
    assert tick.header.stamp_ns == stamp_ns, \
        f"tick at sim {tick.header.stamp_ns / 1e9:g} s, expected {stamp_ns / 1e9:g} s"


def test_sim_time_timer_fires_again_after_a_replay_loop_resets_the_clock(sim_node):
    bus, _node = sim_node
    _clock(bus, T0_NS)                                   # sim time begins: schedules start here
    for k in (1, 2, 3):
        _tick_at(bus, T0_NS + k * PERIOD_NS)
    end_ns = T0_NS + 40 * PERIOD_NS                      # the pass ends 4 s of sim time later
    _clock(bus, end_ns)
    assert _next(bus, "echo/ticks").header.stamp_ns == end_ns
    # The next loop pass: the replay's first clock goes back to the start, marked "reset".
    _clock(bus, T0_NS, reset=True)
    notice = _next(bus, "echo/resets")
    assert (notice.stamp_ns, notice.header.stamp_ns) == (end_ns, T0_NS)
    # Before the fix the tick stayed due at end_ns + period: silent for the whole pass.
    for k in (1, 2, 3):
        _tick_at(bus, T0_NS + k * PERIOD_NS)


def test_sim_time_going_back_without_the_flag_also_reanchors(sim_node):
    bus, _node = sim_node
    _clock(bus, T0_NS)
    end_ns = T0_NS + 20 * PERIOD_NS
    _tick_at(bus, end_ns)
    back_ns = T0_NS + 5 * PERIOD_NS                      # another clock source restarted, say
    _clock(bus, back_ns)                                 # no "reset" frame_id
    assert _next(bus, "echo/resets").header.stamp_ns == back_ns
    _tick_at(bus, back_ns + PERIOD_NS)
    _tick_at(bus, back_ns + 2 * PERIOD_NS)


def test_a_flagged_reset_to_the_same_stamp_still_tells_the_node(sim_node):
    """A recording whose messages all share one log time loops to the very same stamp: time does
    not go back, but the replay says reset and the node must drop its previous pass."""
    bus, _node = sim_node
    _clock(bus, T0_NS)
    _tick_at(bus, T0_NS + PERIOD_NS)
    _clock(bus, T0_NS + PERIOD_NS, reset=True)
    notice = _next(bus, "echo/resets")
    assert (notice.stamp_ns, notice.header.stamp_ns) == (T0_NS + PERIOD_NS, T0_NS + PERIOD_NS)
    _tick_at(bus, T0_NS + 2 * PERIOD_NS)
