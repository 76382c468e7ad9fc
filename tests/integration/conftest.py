"""Real pipelines for the integration tier: ``footfall launch`` as a child process on fresh
loopback ports, waited on by readiness lines, stopped with SIGTERM and its exit code asserted."""

import contextlib

import pytest

from footfall.launch.testing import LaunchRun, free_broker


@contextlib.contextmanager
def launched(file: str, *args: str, ready_timeout_s: float = 60.0):
    pub, sub = free_broker()
    run = LaunchRun(file, *args, "--broker-pub", pub, "--broker-sub", sub)
    try:
        run.wait_for(r"\[launch\] \d+ processes ready", timeout_s=ready_timeout_s)
        yield run, pub, sub
    finally:
        run.close()


@pytest.fixture
def pipeline():
    return launched
