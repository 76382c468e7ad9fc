"""A headless run (terrain, planner, gait) recorded, then (1) replayed into a fresh recorder:
the same payloads in the same order, byte for byte; (2) its nav/path and terrain/profile
replayed into fresh planner and gait nodes: the recorded plan and frames, exactly (only wall-clock stamps and measured planning times differ).

The planner batches its progressive updates by wall time (``update_period_s``, default here), so
how a plan arrives in pieces differs between runs; the frames must not (the gait's frames depend
on the plan only: tests/nodes/test_gait_chunking.py checks it chunk by chunk).  Only the final
plan's header ``seq``, which counts those updates, is left out of the comparison.

Floats are compared to 1e-12 (relative): step energies differ by one ulp between two runs of
the same planner on the same input now and then (numpy's SIMD reductions depend on array
alignment); anything a viewer could see, or a real divergence (1e-4 rad above), still fails."""

from __future__ import annotations

import math
import signal
import sys

import numpy as np
from recproc import BROKER_SCRIPT, bus_args, footfall, read_line

from footfall.bus.client import Bus
from footfall.bus.codec import decode
from footfall.msg import DiagnosticMsg, Header, PathRequestMsg
from footfall.recording import iter_messages
from footfall.recording.decode import to_plain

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
    """(topic, message as plain data) without what depends on the wall clock."""
    out = []
    for m in iter_messages(path, topics=set(topics)):
        body = to_plain(decode(m.payload, topic=m.topic))
        body["header"].update(stamp_ns=0, wall_ns=0)
        body.pop("planning_ms", None)
        out.append((m.topic, body))
    return out


def _same(a, b, where="") -> list[str]:
    """Where ``a`` and ``b`` differ: exact, except floats to 1e-12 relative."""
    if isinstance(a, float) and isinstance(b, float):
        return [] if math.isclose(a, b, rel_tol=1e-12, abs_tol=1e-12) else [f"{where}: {a!r} != {b!r}"]
    if isinstance(a, dict) and isinstance(b, dict):
        if a.keys() != b.keys():
            return [f"{where}: keys {sorted(a)} != {sorted(b)}"]
        return [d for k in a for d in _same(a[k], b[k], f"{where}.{k}")]
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return [f"{where}: {len(a)} items != {len(b)}"]
        return [d for i, (x, y) in enumerate(zip(a, b)) for d in _same(x, y, f"{where}[{i}]")]
    return [] if a == b and type(a) is type(b) else [f"{where}: {a!r} != {b!r}"]


def _final_plan(content):
    plans = [body for topic, body in content if topic == "planner/footsteps" and body["status"] == "complete"]
    assert len(plans) == 1
    plans[0]["header"].update(seq=0)    # counts the progressive updates, batched by wall time
    return plans[0]


def test_headless_run_replays_byte_exact_and_reproduces_plan_and_frames(tmp_path, procs):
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

    # Byte-exact: the whole headless run replayed (--fast) into a fresh recorder, no nodes.
    copy = tmp_path / "copy.mcap"
    broker, broker_proc = _start_broker(procs)
    rec = procs(footfall("record", "-o", str(copy), *INPUTS, *OUTPUTS, *bus_args(broker)))
    rec.wait_ready()
    replay = procs(footfall("replay", str(first), "--fast", *bus_args(broker)))
    assert replay.wait(60.0)[0] == 0
    assert rec.stop()[0] == 0
    broker_proc.stop(signal.SIGTERM)
    recorded = [(m.topic, m.payload) for m in iter_messages(first)]
    assert len({t for t, _p in recorded}) == 4 and len(recorded) > 100
    assert [(m.topic, m.payload) for m in iter_messages(copy)] == recorded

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
    frames = [body for topic, body in original if topic == "gait/frames"]
    assert len(frames) > 100
    assert _same([body for topic, body in rerun if topic == "gait/frames"], frames, "frames") == []
    assert _same(_final_plan(rerun), _final_plan(original), "plan") == []
