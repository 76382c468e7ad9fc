"""The recorder says when it loses or falls behind, with counts."""

from __future__ import annotations

import logging
import signal
import threading

from recproc import bus_args, footfall, publisher, read_line

from footfall.recording import BagWriter, iter_messages
from footfall.recording.recorder import Recorder, SeqTracker


def test_seq_tracker_counts_gaps_per_stream_and_restarts():
    tracker = SeqTracker()
    for seq in (0, 1, 2, 5, 6):          # 3 and 4 missing
        tracker.see("t", "a1", seq)
    for seq in (0, 1, 2):                # another agent on the same topic: its own stream
        tracker.see("t", "a2", seq)
    tracker.see("t", "a1", 0)            # the publisher restarted: not a loss
    tracker.see("t", "a1", 1)
    assert tracker.missed == 2 and tracker.restarts == 1


def test_recorder_reports_a_growing_backlog(tmp_path, caplog):
    """A source much faster than the writer: the queue grows and the recorder says so."""
    sent = threading.Event()
    batches = [[("x", bytes([i % 256]) * 64, 1_000 + i * 100 + j) for j in range(500)]
               for i in range(40)]

    def receive(timeout_s):
        if batches:
            return batches.pop(0)
        sent.set()
        stop.set()
        return []

    stop = threading.Event()
    path = tmp_path / "backlog.mcap"
    with BagWriter(path) as writer, caplog.at_level(logging.WARNING):
        recorder = Recorder(writer, receive, backlog_warn=1_000, stop=stop)
        stats = recorder.run()
    assert sent.is_set()
    assert stats.received == stats.written == 20_000
    assert sum(1 for _ in iter_messages(path)) == 20_000
    assert stats.backlog_max > 1_000 and stats.behind_warnings > 0
    assert any("falling behind" in r.getMessage() and "queued" in r.getMessage() for r in caplog.records)


def test_record_reports_missed_messages_with_counts(tmp_path, procs, broker):
    out = tmp_path / "gaps.mcap"
    recorder = procs(footfall("record", "-o", str(out), "gait/frames", *bus_args(broker)))
    recorder.wait_ready()
    pub = procs(publisher(broker, topic="gait/frames", count=500, rate_hz=5000, skip=(100, 101, 300)),
                ready=False)
    assert read_line(pub.popen.stdout, 60.0) == "done 500\n"
    code, _out, err = recorder.stop(signal.SIGINT)
    assert code == 0
    assert "3 messages MISSED" in err
    assert sum(1 for _ in iter_messages(out)) == 497
