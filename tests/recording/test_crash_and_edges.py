"""A recorder killed with SIGKILL, an empty recording, damaged files through every command,
readiness and exit codes."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys

import numpy as np
from recproc import BROKER_SCRIPT, bus_args, footfall, publisher, read_line

from footfall.bus.client import Bus
from footfall.bus.codec import peek_header
from footfall.recording import BagWriter, iter_messages, read_info


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(footfall(*args), capture_output=True, text=True, timeout=60)


def test_sigkill_mid_recording_leaves_a_readable_file(tmp_path, procs, broker):
    out = tmp_path / "killed.mcap"
    recorder = procs(footfall("record", "-o", str(out), "gait/frames", *bus_args(broker)))
    recorder.wait_ready()
    rate, count = 5000, 12_500  # 2.5 s: at least two flushes happen before the kill
    pub = procs(publisher(broker, topic="gait/frames", count=count, rate_hz=rate), ready=False)
    assert read_line(pub.popen.stdout, 60.0) == f"done {count}\n"
    recorder.popen.send_signal(signal.SIGKILL)
    code, _out, _err = recorder.wait(30.0)
    assert code == -signal.SIGKILL
    seqs = [peek_header(m.payload).seq for m in iter_messages(out)]
    # Everything up to the last flushed chunk, in order, with no hole: a prefix of what was sent,
    # and at most about one flush period (1 s, plus the 0.1 s check) short of all of it.
    assert seqs == list(range(len(seqs)))
    assert len(seqs) >= count - int(1.6 * rate)
    info = read_info(out)
    assert not info.closed_cleanly and info.message_count == len(seqs)
    shown = _run("bag", "info", str(out))
    assert shown.returncode == 0 and "NOT closed cleanly" in shown.stdout
    as_json = json.loads(_run("bag", "info", str(out), "--json").stdout)
    assert as_json["closed_cleanly"] is False and as_json["message_count"] == len(seqs)
    # And it replays: the replay warns but sends what is there.
    again = tmp_path / "again.mcap"
    rec2 = procs(footfall("record", "-o", str(again), "gait/frames", *bus_args(broker)))
    rec2.wait_ready()
    replay = procs(footfall("replay", str(out), "--fast", *bus_args(broker)))
    code, _o, err = replay.wait(60.0)
    assert code == 0 and "not closed cleanly" in err
    assert rec2.stop()[0] == 0
    assert [m.payload for m in iter_messages(again)] == [m.payload for m in iter_messages(out)]


def test_empty_recording_with_no_traffic(tmp_path, procs, broker):
    out = tmp_path / "empty.mcap"
    recorder = procs(footfall("record", "-o", str(out), "nothing/here", *bus_args(broker)))
    recorder.wait_ready()
    code, _out, err = recorder.stop(signal.SIGTERM)
    assert code == 0, err
    info = read_info(out)
    assert info.closed_cleanly and info.message_count == 0
    shown = _run("bag", "info", str(out))
    assert shown.returncode == 0 and "messages:  0" in shown.stdout
    assert _run("bag", "cat", str(out)).returncode == 0
    # Replaying an empty file is a no-op that still exits 0.
    replay = procs(footfall("replay", str(out), *bus_args(broker)))
    replay.wait_ready()
    assert replay.wait(60.0)[0] == 0


def test_record_duration_stops_by_itself(tmp_path, procs, broker):
    out = tmp_path / "timed.mcap"
    recorder = procs(footfall("record", "-o", str(out), "--all", "--duration", "0.5", *bus_args(broker)))
    recorder.wait_ready()
    code, _out, err = recorder.wait(60.0)
    assert code == 0, err
    assert read_info(out).closed_cleanly


def test_damaged_file_is_one_line_and_exit_2_for_every_command(tmp_path):
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(b"\x89MCAP0\r\n" + bytes(range(256)) * 4)
    for args in (("bag", "info", str(bad)), ("bag", "cat", str(bad), "--json"),
                 ("replay", str(bad), "--fast")):
        proc = _run(*args)
        assert proc.returncode == 2, args
        assert "Traceback" not in proc.stderr
        lines = proc.stderr.strip().splitlines()
        assert len(lines) == 1 and str(bad) in lines[0] and "corrupted" in lines[0], args


def test_bad_command_lines_are_clear(tmp_path):
    cases = [
        (("record", "-o", str(tmp_path / "x.mcap")), "--all"),
        (("record", "-o", str(tmp_path / "x.mcap"), "--all", "a/b"), "--all"),
        (("record", "-o", str(tmp_path / "x.mcap"), "--all", "--duration", "-1"), "--duration"),
        (("record", "-o", str(tmp_path / "no" / "dir" / "x.mcap"), "a/b"), "cannot write"),
        (("replay", str(tmp_path / "missing.mcap")), "no such recording"),
        (("replay", str(tmp_path / "missing.mcap"), "--rate", "0"), "--rate"),
        (("replay", str(tmp_path / "missing.mcap"), "--remap", "a=b"), "OLD:=NEW"),
    ]
    for args, needle in cases:
        proc = _run(*args)
        assert proc.returncode == 2, (args, proc.stderr)
        assert "Traceback" not in proc.stderr and needle in proc.stderr, (args, proc.stderr)
        assert len(proc.stderr.strip().splitlines()) == 1, (args, proc.stderr)


def test_keyboard_step_and_resume_on_a_terminal(tmp_path, procs, broker):
    rng = np.random.default_rng(12)
    src = tmp_path / "keys.mcap"
    payloads = [rng.bytes(40) for _ in range(50)]
    with BagWriter(src) as writer:
        for i, payload in enumerate(payloads):
            writer.write("keys/topic", payload, log_time_ns=1_000_000_000 + i * 20_000_000,
                         publish_time_ns=0)
    master, slave = os.openpty()
    try:
        with Bus(pub_addr=broker[0], sub_addr=broker[1]) as bus:
            bus.subscribe("keys/topic")
            bus.wait_ready(20.0)
            replay = procs(footfall("replay", str(src), "--paused", *bus_args(broker)), stdin=slave)
            replay.wait_ready()
            os.write(master, b"sss")
            got = []
            while len(got) < 3:
                raw = bus.recv_raw(20.0)
                assert raw is not None, "a step did not send"
                got.append(raw.payload)
            assert got == payloads[:3]
            # Paused: nothing more comes until resumed (a bounded wait for an absence).
            assert bus.recv_raw(0.3) is None
            os.write(master, b" ")
            while len(got) < len(payloads):
                raw = bus.recv_raw(20.0)
                assert raw is not None, "resume did not continue"
                got.append(raw.payload)
            assert got == payloads
            code, _out, err = replay.wait(60.0)
            assert code == 0, err
            assert "paused" in err and "resumed" in err
    finally:
        os.close(master)
        os.close(slave)


def test_paused_without_a_terminal_is_an_error(tmp_path):
    proc = _run("replay", str(tmp_path / "x.mcap"), "--paused")
    assert proc.returncode == 2 and "terminal" in proc.stderr


def test_replay_of_topics_not_in_the_recording_is_an_error(tmp_path):
    src = tmp_path / "one.mcap"
    with BagWriter(src) as writer:
        writer.write("a/b", b"\x00", log_time_ns=1, publish_time_ns=1)
    proc = _run("replay", str(src), "--topics", "a/bc")
    assert proc.returncode == 2 and "none of the topics a/bc" in proc.stderr and "a/b" in proc.stderr


def test_recorder_stops_cleanly_when_the_broker_is_gone(tmp_path, procs):
    broker_proc = procs([sys.executable, "-c", BROKER_SCRIPT], ready=False)
    broker = tuple(read_line(broker_proc.popen.stdout, 20.0).split())
    out = tmp_path / "orphan.mcap"
    recorder = procs(footfall("record", "-o", str(out), "--all", *bus_args(broker)))
    recorder.wait_ready()
    broker_proc.popen.kill()
    broker_proc.wait(30.0)
    code, _out, err = recorder.stop(signal.SIGTERM)
    assert code == 0, err
    assert "did not answer the final probe" in err
    assert read_info(out).closed_cleanly


def test_a_stop_signal_after_the_replay_is_done_does_not_change_its_exit_code(tmp_path, broker):
    # A launcher's orderly stop can reach a replay that has finished and is exiting; Python's
    # shutdown restores the default handlers, which would end it by SIGTERM instead of code 0.
    src = tmp_path / "one.mcap"
    with BagWriter(src) as writer:
        writer.write("one/topic", b"x", log_time_ns=1_000_000_000, publish_time_ns=0)
    # After main returns, the script does what CPython's shutdown does (_PySignal_Fini: a signal
    # with a Python function as handler goes back to SIG_DFL; SIG_IGN stays), then signals itself.
    script = ("import os, signal, sys\n"
              "from footfall.cli.main import main\n"
              "rc = main(sys.argv[1:])\n"
              "for s in (signal.SIGTERM, signal.SIGINT):\n"
              "    if callable(signal.getsignal(s)):\n"
              "        signal.signal(s, signal.SIG_DFL)\n"
              "os.kill(os.getpid(), signal.SIGTERM)\n"
              "os.kill(os.getpid(), signal.SIGINT)\n"
              "sys.exit(rc)\n")
    proc = subprocess.run([sys.executable, "-c", script, "replay", str(src), "--fast", *bus_args(broker)],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert "footfall replay: 1 messages" in proc.stderr
