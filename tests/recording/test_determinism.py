"""Replaying a recorded nav/path and terrain/profile into fresh planner and gait nodes reproduces
the recorded plan and frames exactly (only wall-clock stamps and measured planning times differ)."""

from __future__ import annotations

import dataclasses
import signal
import sys

import numpy as np
from recproc import BROKER_SCRIPT, bus_args, footfall, read_line

from footfall.bus.client import Bus
from footfall.bus.codec import decode
from footfall.msg import DiagnosticMsg, Header, PathRequestMsg
from footfall.recording import iter_messages

INPUTS = ["nav/path", "terrain/profile"]
OUTPUTS = ["planner/footsteps", "gait/frames"]


def _start_broker(procs):
    proc = procs([sys.executable, "-c", BROKER_SCRIPT], ready=False)
    return tuple(read_line(proc.popen.stdout, 20.0).split()), proc


def _nodes(procs, broker):
    started = []
    for node, params in (("footstep_planner", ["kind=bfp"]), ("gait_generator", ["rate=0"])):
        args = ["run", node, *[f"--param={p}" for p in params], *bus_args(broker)]
        started.append(procs(footfall(*args)))
    for proc in started:
        proc.wait_ready()
    return started


def _wait_done(bus: Bus, agent: str) -> None:
    while True:
        got = bus.recv(60.0)
        assert got is not None, "the gait never reported the walk done"
        msg = got.msg
        if isinstance(msg, DiagnosticMsg) and msg.field == "done" and msg.header.agent == agent:
            return


def _content(path, topics):
    """Decoded messages without what depends on the wall clock."""
    out = []
    for m in iter_messages(path, topics=set(topics)):
        msg = decode(m.payload, topic=m.topic)
        header = dataclasses.replace(msg.header, stamp_ns=0, wall_ns=0)
        changes = {"header": header}
        if hasattr(msg, "planning_ms"):
            changes["planning_ms"] = np.zeros(0)
        msg = dataclasses.replace(msg, **changes)
        out.append((m.topic, repr(msg)))
    return out


def _final_plan(content):
    plans = [text for topic, text in content if topic == "planner/footsteps" and "status='complete'" in text]
    assert len(plans) == 1
    return plans[0]


def test_replayed_inputs_reproduce_plan_and_frames(tmp_path, procs):
    first, second = tmp_path / "run.mcap", tmp_path / "rerun.mcap"
    # The original run: terrain, planner and gait nodes, a walk requested on nav/path.
    broker, broker_proc = _start_broker(procs)
    rec = procs(footfall("record", "-o", str(first), *INPUTS, *OUTPUTS, *bus_args(broker)))
    rec.wait_ready()
    _nodes(procs, broker)
    terrain = procs(footfall("run", "terrain", "--param=terrain=upstairs", "--param=agents=0",
                             *bus_args(broker)))
    terrain.wait_ready()
    with Bus(pub_addr=broker[0], sub_addr=broker[1]) as bus:
        bus.subscribe("diagnostics", DiagnosticMsg)
        bus.wait_ready(20.0)
        bus.publish("nav/path", PathRequestMsg(waypoints_xy=np.array([[0.0, 0.0], [5.3, 0.0]])),
                    header=Header(agent="w1", stamp_ns=1, wall_ns=1))
        _wait_done(bus, "w1")
    assert rec.stop()[0] == 0
    broker_proc.stop(signal.SIGTERM)
    inputs = [m.topic for m in iter_messages(first, topics=set(INPUTS))]
    assert inputs == ["nav/path", "terrain/profile"]

    # The rerun: a fresh broker (no cached plan), fresh planner and gait, the inputs replayed.
    broker, _proc = _start_broker(procs)
    rec = procs(footfall("record", "-o", str(second), *OUTPUTS, *bus_args(broker)))
    rec.wait_ready()
    _nodes(procs, broker)
    with Bus(pub_addr=broker[0], sub_addr=broker[1]) as bus:
        bus.subscribe("diagnostics", DiagnosticMsg)
        bus.wait_ready(20.0)
        replay = procs(footfall("replay", str(first), "--topics", *INPUTS, *bus_args(broker)))
        replay.wait_ready()
        assert replay.wait(60.0)[0] == 0
        _wait_done(bus, "w1")
    assert rec.stop()[0] == 0

    original, rerun = _content(first, OUTPUTS), _content(second, OUTPUTS)
    frames = [text for topic, text in original if topic == "gait/frames"]
    assert len(frames) > 100
    assert [t for topic, t in rerun if topic == "gait/frames"] == frames
    assert _final_plan(rerun) == _final_plan(original)
