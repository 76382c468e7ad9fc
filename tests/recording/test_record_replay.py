"""Record and replay with real processes: a broker, paced publishers, `footfall record` and
`footfall replay`, all on random loopback ports."""

from __future__ import annotations

import signal
import time

import numpy as np

from footfall.bus.client import Bus
from footfall.bus.codec import peek_header
from footfall.msg import ClockMsg, JointFrameMsg
from footfall.recording import iter_messages, read_info
from footfall.recording.schemas import MESSAGES_DIR
from recproc import bus_args, footfall, publisher, read_line


def _seqs(path, topic):
    return [peek_header(m.payload).seq for m in iter_messages(path, topics={topic})]


def test_recorder_keeps_20000_per_second_with_nothing_lost(tmp_path, procs, broker):
    out = tmp_path / "fast.mcap"
    recorder = procs(footfall("record", "-o", str(out), "gait/frames", *bus_args(broker)))
    recorder.wait_ready()
    count = 40_000  # 2 s at 20,000 messages/s
    pub = procs(publisher(broker, topic="gait/frames", count=count, rate_hz=20_000), ready=False)
    assert read_line(pub.popen.stdout, 60.0) == f"done {count}\n"
    code, _out, err = recorder.stop(signal.SIGINT)
    assert code == 0, err
    assert "MISSED" not in err
    assert _seqs(out, "gait/frames") == list(range(count))
    info = read_info(out)
    assert info.closed_cleanly and info.message_count == count
    (frames,) = info.topics
    assert frames.type_name == "JointFrame"
    # The channel carries the type's schema file from messages/, byte for byte.
    channel = next(iter_messages(out)).channel
    assert channel.schema_data == (MESSAGES_DIR / "JointFrame.json").read_bytes()
    assert channel.metadata == {"type": "JointFrame", "revision": str(JointFrameMsg.REVISION)}
    # The publisher was paced at 20,000/s: the recorded receive times say so too.
    assert 10_000 < frames.rate_hz < 40_000


def test_byte_exact_record_replay_record(tmp_path, procs, broker):
    first, second = tmp_path / "first.mcap", tmp_path / "second.mcap"
    topics = ["gait/frames", "nav/path"]
    rec1 = procs(footfall("record", "-o", str(first), *topics, *bus_args(broker)))
    rec1.wait_ready()
    # Two publishers at once: the recording interleaves the topics.
    pubs = [procs(publisher(broker, topic=t, count=3000, rate_hz=3000, agent=f"agent{i}"), ready=False)
            for i, t in enumerate(topics)]
    for pub in pubs:
        assert read_line(pub.popen.stdout, 60.0) == "done 3000\n"
    assert rec1.stop()[0] == 0
    recorded = [(m.topic, m.payload) for m in iter_messages(first)]
    assert len(recorded) == 6000
    interleaved = sum(1 for a, b in zip(recorded, recorded[1:]) if a[0] != b[0])
    assert interleaved > 10

    rec2 = procs(footfall("record", "-o", str(second), *topics, *bus_args(broker)))
    rec2.wait_ready()
    replay = procs(footfall("replay", str(first), "--fast", *bus_args(broker)))
    replay.wait_ready()
    code, _out, err = replay.wait(60.0)
    assert code == 0, err
    assert rec2.stop()[0] == 0
    assert [(m.topic, m.payload) for m in iter_messages(second)] == recorded


def test_scheduled_replay_with_window_topics_and_remap(tmp_path, procs, broker):
    first, second = tmp_path / "first.mcap", tmp_path / "second.mcap"
    rec1 = procs(footfall("record", "-o", str(first), "gait/frames", *bus_args(broker)))
    rec1.wait_ready()
    pub = procs(publisher(broker, topic="gait/frames", count=2000, rate_hz=2000), ready=False)
    assert read_line(pub.popen.stdout, 60.0) == "done 2000\n"
    assert rec1.stop()[0] == 0
    messages = list(iter_messages(first))
    t0 = messages[0].log_time_ns
    window = [m.payload for m in messages if 0.25e9 <= m.log_time_ns - t0 < 0.75e9]

    rec2 = procs(footfall("record", "-o", str(second), "old/frames", *bus_args(broker)))
    rec2.wait_ready()
    replay = procs(footfall("replay", str(first), "--rate", "2", "--start", "0.25", "--duration",
                            "0.5", "--remap", "gait/frames:=old/frames", "--topics", "gait/frames",
                            *bus_args(broker)))
    replay.wait_ready()
    code, _out, err = replay.wait(60.0)
    assert code == 0, err
    assert rec2.stop()[0] == 0
    replayed = list(iter_messages(second))
    assert [m.payload for m in replayed] == window and window
    assert {m.topic for m in replayed} == {"old/frames"}
    # At rate 2 the replayed spacing is half the recorded one (measured over the whole window,
    # on the recorder's receive times: a ratio, not a wall-clock bound).
    kept = set(window)
    rec_times = [m.log_time_ns for m in messages if m.payload in kept]
    rec_span = rec_times[-1] - rec_times[0]
    rep_span = replayed[-1].log_time_ns - replayed[0].log_time_ns
    assert 0.3 < rep_span / rec_span < 0.8


def _record_300_frames(tmp_path, procs, broker):
    """`footfall record` of 300 gait/frames published at 1 kHz: (the file, its messages)."""
    first = tmp_path / "first.mcap"
    rec = procs(footfall("record", "-o", str(first), "gait/frames", *bus_args(broker)))
    rec.wait_ready()
    pub = procs(publisher(broker, topic="gait/frames", count=300, rate_hz=1000), ready=False)
    assert read_line(pub.popen.stdout, 60.0) == "done 300\n"
    assert rec.stop()[0] == 0
    return first, list(iter_messages(first))


def test_clock_sim_time_and_reset_on_loop(tmp_path, procs, broker):
    first, recorded = _record_300_frames(tmp_path, procs, broker)
    with Bus(pub_addr=broker[0], sub_addr=broker[1]) as bus:
        bus.subscribe("clock", ClockMsg)
        bus.wait_ready(20.0)
        replay = procs(footfall("replay", str(first), "--loop", "--clock", "200", "--rate", "3",
                                *bus_args(broker)))
        replay.wait_ready()
        clocks = []
        while sum(1 for c in clocks if c.header.frame_id == "reset") < 2:
            got = bus.recv(20.0)
            assert got is not None, "no clock within 20 s"
            clocks.append(got.msg)
    assert replay.stop(signal.SIGINT)[0] == 0
    stamps = np.array([c.stamp_ns for c in clocks], dtype=np.int64)
    resets = [i for i, c in enumerate(clocks) if c.header.frame_id == "reset"]
    assert stamps[0] == recorded[0].log_time_ns
    # Sim time moves forward in 5 ms steps, and goes back exactly at the resets.
    steps = np.diff(stamps)
    back = [i + 1 for i in np.flatnonzero(steps < 0)]
    assert back == resets
    forward = np.delete(steps, [i - 1 for i in resets])
    assert (forward == 5_000_000).all()
    assert all(stamps[i] == recorded[0].log_time_ns for i in resets)
    assert all(c.header.stamp_ns == c.stamp_ns for c in clocks)


def test_a_looping_replay_drives_a_sim_time_node_through_every_pass(tmp_path, procs, broker):
    """`footfall replay --loop --clock` into a `footfall run` node with use_sim_time and a 50 ms
    timer, all real processes: the node ticks on the recording's time in every pass, and hears
    of each loop's reset (its timer re-anchored, not left due at the end of the pass before)."""
    first, recorded = _record_300_frames(tmp_path, procs, broker)
    t0_ns, t_end_ns = recorded[0].log_time_ns, recorded[-1].log_time_ns
    node = procs(footfall("run", "tests.bus.echo_node:EchoNode", *bus_args(broker), "--name", "simmer",
                          "--param", "use_sim_time=true", "--param", "tick_period_s=0.05"))
    node.wait_ready()
    passes: list[list[int]] = [[]]            # tick stamps (sim time), pass by pass
    with Bus(pub_addr=broker[0], sub_addr=broker[1]) as bus:
        bus.subscribe("echo/ticks", ClockMsg)
        bus.subscribe("echo/resets", ClockMsg)
        bus.wait_ready(20.0)
        replay = procs(footfall("replay", str(first), "--loop", "--clock", "200", "--rate", "3",
                                *bus_args(broker)))
        replay.wait_ready()
        deadline = time.monotonic() + 60.0
        while len(passes) < 4 or not passes[-1]:
            counts = [len(p) for p in passes]
            assert time.monotonic() < deadline, f"not 3 loop passes with ticks in 60 s (ticks per pass: {counts})"
            got = bus.recv(20.0)
            assert got is not None, f"nothing from the node within 20 s (ticks per pass: {counts})"
            if got.topic == "echo/resets":
                assert got.msg.header.stamp_ns == t0_ns, "a loop's reset is not back at the start"
                passes.append([])
            else:
                passes[-1].append(got.msg.header.stamp_ns)
    assert replay.stop(signal.SIGINT)[0] == 0
    assert node.stop(signal.SIGTERM)[0] == 0
    for k, stamps in enumerate(passes[1:], 1):
        assert stamps, f"pass {k} had no tick: {passes}"
        assert all(t0_ns < t <= t_end_ns + 50_000_000 for t in stamps), (k, stamps, t0_ns, t_end_ns)
        assert all(b > a for a, b in zip(stamps, stamps[1:])), f"pass {k} ticks out of order: {stamps}"
