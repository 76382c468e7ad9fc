"""Real processes: `footfall broker` + `footfall run` as subprocesses, readiness on
FOOTFALL_READY_FD, the `footfall topic` tools, one-line errors with exit 2, SIGTERM exit 0."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time

import pytest

from footfall.bus import Bus
from footfall.msg import ClockMsg, GroundProfileMsg, Header
from footfall.msg.samples import sample

from bus_helpers import HzTool, free_tcp_endpoints


def _footfall(*args: str, timeout_s: float = 30.0, **env: str) -> subprocess.CompletedProcess:
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    full_env = {**os.environ, "PYTHONPATH": root, **env}
    full_env.pop("FOOTFALL_READY_FD", None)
    return subprocess.run([sys.executable, "-m", "footfall.cli.main", *args], capture_output=True,
                          text=True, timeout=timeout_s, env=full_env)


@pytest.fixture
def broker_proc(spawn):
    pub, sub = free_tcp_endpoints(2)
    proc = spawn("broker", "--pub-bind", pub, "--sub-bind", sub, "--stats-period", "0.2")
    proc.addrs = ("--broker-pub", pub, "--broker-sub", sub)
    proc.pub, proc.sub = pub, sub
    return proc


def test_broker_and_node_processes_talk_and_stop_cleanly(broker_proc, spawn):
    node = spawn("run", "tests.bus.echo_node:EchoNode", *broker_proc.addrs, "--param", "factor=4",
                 "--namespace", "r1", "--remap", "echo/out:=/doubled")
    with Bus(pub_addr=broker_proc.pub, sub_addr=broker_proc.sub) as bus:
        bus.subscribe("doubled")
        bus.subscribe("heartbeat")
        bus.wait_ready()
        bus.publish("r1/echo/in", ClockMsg(stamp_ns=5), header=Header(agent="a1"))
        while True:
            got = bus.recv(10.0)
            assert got is not None
            if got.topic == "doubled":
                break
        assert got.msg.stamp_ns == 20 and got.msg.header.agent == "a1"
        code, err = node.terminate()
        assert code == 0, err
        stopping = None
        while stopping is None:
            got = bus.recv(5.0)
            if got is None:
                break
            if got.topic == "heartbeat" and got.msg.state == "stopping":
                stopping = got.msg
    code, err = broker_proc.terminate()
    assert code == 0, err
    assert "Traceback" not in err


def test_topic_list_names_publishers_from_heartbeats(broker_proc, spawn):
    node = spawn("run", "tests.bus.echo_node:EchoNode", *broker_proc.addrs, "--name", "lister",
                 "--param", "heartbeat_period_s=0.2")
    listing = _footfall("topic", *broker_proc.addrs, "list", "--wait", "0.6")
    assert listing.returncode == 0, listing.stderr
    row = next(line for line in listing.stdout.splitlines() if line.startswith("heartbeat "))
    assert "Heartbeat" in row and "stream" in row and row.endswith("lister")
    assert node.terminate()[0] == 0


def test_late_node_gets_latched_state_published_before_it_started(broker_proc, spawn):
    with Bus(pub_addr=broker_proc.pub, sub_addr=broker_proc.sub) as bus:
        bus.subscribe("echo/out")
        bus.wait_ready()
        bus.publish("terrain/profile", sample(GroundProfileMsg),
                    header=Header(agent="a7", latched=True))
        bus.wait_ready()                              # the profile is at the broker now
        node = spawn("run", "tests.bus.echo_node:EchoNode", *broker_proc.addrs)
        got = bus.recv(10.0)                          # EchoNode echoes len(profile) per profile
        assert got is not None and got.msg.stamp_ns == len(sample(GroundProfileMsg).vertices_sz)
        assert got.msg.header.agent == "a7"
        assert node.terminate()[0] == 0


def test_topic_pub_echo_list_hz(broker_proc, spawn):
    a = broker_proc.addrs
    echo = subprocess.Popen(
        [sys.executable, "-m", "footfall.cli.main", "topic", *a, "echo", "terrain/profile", "--json",
         "--count", "1", "--timeout", "20"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    body = json.dumps({"vertices_sz": [[0, 0], [1, 0], [1, 0.2], [2, 0.2]],
                       "waypoints_xy": [[0, 0], [2, 0]], "goal_s_m": 2.0})
    done = _footfall("topic", *a, "pub", "terrain/profile", "GroundProfile", body, "--agent", "a1")
    assert done.returncode == 0, done.stderr
    # Latched: even if echo subscribed after the pub, the broker's cache delivers it.
    out, err = echo.communicate(timeout=30)
    assert echo.returncode == 0, err
    msg = json.loads(out.splitlines()[0])
    assert msg["header"]["agent"] == "a1" and msg["vertices_sz"][2] == [1.0, 0.2]
    listing = _footfall("topic", "list", "--wait", "0", *a)          # options after the action too
    assert listing.returncode == 0, listing.stderr
    row = next(line for line in listing.stdout.splitlines() if line.startswith("terrain/profile"))
    assert "GroundProfile" in row and "latched" in row
    text = _footfall("topic", *a, "echo", "terrain/profile", "--count", "1", "--timeout", "10")
    assert text.returncode == 0 and "(cached)" in text.stdout and "vertices_sz: float64[4, 2]" in text.stdout


@pytest.fixture
def hz_tool(broker_proc):
    made: list[HzTool] = []

    def start(topic: str, **kwargs) -> HzTool:
        tool = HzTool(broker_proc.addrs, topic, **kwargs)
        made.append(tool)
        return tool
    yield start
    for tool in made:
        tool.close()


# Both hz tests compare hz's final report with the true rate of the very messages in its window
# (their send times), not with the publisher's nominal rate: on a loaded machine a deadline
# schedule (the publishers here) falls behind and catches up in bursts, so the true rate of a
# given second of messages is not the nominal one.  hz listens before the first message and its
# window holds the whole stream, which has ended before that report: the window is known exactly.
# (tests/bus/test_topic_hz.py checks hz's burst tolerance on synthetic receive times.)

def test_topic_hz_measures_a_paced_publisher(broker_proc, hz_tool):
    hz = hz_tool("x/rate", period_s=0.25)
    assert hz.next_line() is not None                   # a first report: hz is subscribed
    n = 300
    with Bus(pub_addr=broker_proc.pub, sub_addr=broker_proc.sub) as bus:
        bus.subscribe("x/rate", ClockMsg)
        bus.wait_ready()
        pub = _footfall("topic", *broker_proc.addrs, "pub", "x/rate", "Clock", '{"stamp_ns": 1}',
                        "--rate", "200", "--count", str(n))
        assert pub.returncode == 0, pub.stderr
        sent_ns = []
        for _ in range(n):
            got = bus.recv(10.0)
            assert got is not None, f"only {len(sent_ns)} of {n} messages came back"
            sent_ns.append(got.msg.header.stamp_ns)           # the publisher's send time
    rate_hz, window = hz.settled_report()
    assert window == n - 1                               # hz counted every message, once
    true_hz = window / ((sent_ns[-1] - sent_ns[0]) / 1e9)
    assert 100.0 < true_hz < 400.0                       # paced near 200 Hz (bursts after stalls)
    assert abs(rate_hz - true_hz) < 0.03 * true_hz, (rate_hz, true_hz)


def test_topic_hz_is_accurate_at_1khz(broker_proc, hz_tool):
    hz = hz_tool("x/khz", period_s=0.25, window=1000)
    assert hz.next_line() is not None                   # a first report: hz is subscribed
    n = 1001                                            # one second at 1 kHz: the window's 1000
    sent_s: list[float] = []
    with Bus(pub_addr=broker_proc.pub, sub_addr=broker_proc.sub) as bus:
        bus.subscribe("x/khz")
        bus.wait_ready()
        msg = ClockMsg(stamp_ns=1)
        start = None                                     # the schedule starts with the first send
        while len(sent_s) < n:                           # 1 kHz on a deadline schedule (spun, not slept)
            now = time.perf_counter()
            start = now if start is None else start
            if now >= start + len(sent_s) * 1e-3:
                bus.publish("x/khz", msg, header=Header(seq=len(sent_s)))
                sent_s.append(now)
        seq = -1
        while seq != n - 1:                              # our copy of the last one is back: the
            got = bus.recv(10.0)                         # broker has forwarded every message
            assert got is not None, f"the broker did not return message {n - 1}"
            seq = got.msg.header.seq
    rate_hz, window = hz.settled_report()
    assert window == n - 1                               # hz counted every message, once
    true_hz = window / (sent_s[-1] - sent_s[0])
    assert 500.0 < true_hz < 1000.5                      # paced at 1 kHz (later after a stall)
    assert abs(rate_hz - true_hz) < 0.03 * true_hz, (rate_hz, true_hz)


@pytest.mark.parametrize("args, text", [
    (("run", "no_such_node"), "unknown node 'no_such_node'"),
    (("run", "tests.bus.echo_node:EchoNode", "--param", "factor=x"), "parameter factor: expected an integer"),
    (("run", "tests.bus.echo_node:EchoNode", "--param", "nope=1"), "unknown parameter 'nope'"),
    (("run", "tests.bus.echo_node:EchoNode", "--params-json", "{bad"), "--params-json: not JSON"),
    (("run", "tests.bus.echo_node:EchoNode", "--remap", "a=b"), "expected FROM:=TO"),
    (("topic", "pub", "x/y", "Clock", '{"stamp_ns": -1}'), "field stamp_ns"),
    (("topic", "pub", "x/y", "Clock", "{"), "JSON argument"),
    (("topic", "pub", "x/y", "Nope", "{}"), "unknown message type 'Nope'"),
    (("topic", "pub", "terrain/profile", "Clock", '{"stamp_ns": 1}'), "carries GroundProfile"),
    (("topic", "echo", "bad topic"), "invalid topic name"),
])
def test_user_errors_are_one_line_with_exit_code_2(args, text):
    done = _footfall(*args, FOOTFALL_BROKER="tcp://127.0.0.1:9")
    assert done.returncode == 2, (done.stdout, done.stderr)
    lines = [line for line in done.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and text in lines[0] and "Traceback" not in done.stderr


def test_bad_broker_env_is_a_one_line_error():
    done = _footfall("topic", "list", FOOTFALL_BROKER="udp://x")
    assert done.returncode == 2 and "FOOTFALL_BROKER" in done.stderr


def test_node_stopped_before_the_broker_exists_exits_zero(spawn):
    pub, sub = free_tcp_endpoints(2)
    node = spawn("run", "tests.bus.echo_node:EchoNode", "--broker-pub", pub, "--broker-sub", sub,
                 ready=False)
    node.wait_for_stderr("waiting for the broker")
    code, err = node.terminate()                       # SIGTERM while still probing for a broker
    assert code == 0, err
