"""Fixtures of the recording tests: started processes (killed and reaped at the end) and a
broker process on random loopback ports."""

from __future__ import annotations

import signal
import sys

import pytest
from recproc import BROKER_SCRIPT, Proc, read_line


@pytest.fixture
def procs():
    """Start processes with ``procs(args, ready=True)``; all are killed and reaped at the end."""
    started: list[Proc] = []

    def start(args: list[str], **kwargs) -> Proc:
        proc = Proc(args, **kwargs)
        started.append(proc)
        return proc

    yield start
    for proc in reversed(started):
        proc.close()


@pytest.fixture
def broker(procs):
    """A broker process on random loopback ports: ``(pub_addr, sub_addr)``."""
    proc = procs([sys.executable, "-c", BROKER_SCRIPT], ready=False)
    pub_addr, sub_addr = read_line(proc.popen.stdout, 20.0).split()
    yield pub_addr, sub_addr
    proc.stop(signal.SIGTERM)
