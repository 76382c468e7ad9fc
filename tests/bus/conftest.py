"""Fixtures for tests/bus: a real broker on random loopback ports, clients that always close."""

from __future__ import annotations

import threading

import pytest

from footfall.bus import Broker, Bus


class RunningBroker:
    def __init__(self, **kwargs) -> None:
        self.broker = Broker(pub_bind="tcp://127.0.0.1:*", sub_bind="tcp://127.0.0.1:*", **kwargs)
        self.pub_addr, self.sub_addr = self.broker.pub_addr, self.broker.sub_addr
        self._thread = threading.Thread(target=self.broker.run, name="broker", daemon=True)
        self._thread.start()
        self._clients: list[Bus] = []

    def client(self, *topics: str, ready: bool = True, **kwargs) -> Bus:
        bus = Bus(pub_addr=self.pub_addr, sub_addr=self.sub_addr, **kwargs)
        self._clients.append(bus)
        for t in topics:
            bus.subscribe(t)
        if ready:
            bus.wait_ready(10.0)
        return bus

    def close(self) -> None:
        for c in self._clients:
            c.close()
        self.broker.stop()
        self._thread.join(10.0)
        assert not self._thread.is_alive()


@pytest.fixture
def broker():
    b = RunningBroker()
    yield b
    b.close()


@pytest.fixture
def broker_factory():
    made = []

    def make(**kwargs):
        b = RunningBroker(**kwargs)
        made.append(b)
        return b
    yield make
    for b in made:
        b.close()


def _recv_all(bus: Bus, n: int, *, timeout_s: float = 5.0):
    """Exactly ``n`` decoded messages (fails on timeout)."""
    out = []
    for _ in range(n):
        got = bus.recv(timeout_s)
        assert got is not None, f"timed out after {len(out)} of {n} messages"
        out.append(got)
    return out


@pytest.fixture
def recv_all():
    return _recv_all


class Spawned:
    """A `footfall ...` subprocess that signals readiness on FOOTFALL_READY_FD."""

    def __init__(self, args: list[str], *, env_extra: dict[str, str] | None = None) -> None:
        import os
        import pathlib
        import subprocess
        import sys

        root = pathlib.Path(__file__).resolve().parents[2]
        read_fd, write_fd = os.pipe()
        env = {**os.environ, "FOOTFALL_READY_FD": str(write_fd),
               "PYTHONPATH": f"{root}{os.pathsep}{os.environ.get('PYTHONPATH', '')}",
               **(env_extra or {})}
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "footfall.cli.main", *args], env=env, pass_fds=(write_fd,),
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        os.close(write_fd)
        self._ready_fd = read_fd

    def wait_ready(self, timeout_s: float = 20.0) -> None:
        import os
        import select

        ready, _, _ = select.select([self._ready_fd], [], [], timeout_s)
        line = os.read(self._ready_fd, 64) if ready else b""
        os.close(self._ready_fd)
        if line != b"ready\n":
            self.proc.kill()
            out, err = self.proc.communicate(timeout=10)
            raise AssertionError(f"not ready ({line!r}); exit {self.proc.returncode}; stderr:\n{err}")

    def wait_for_stderr(self, text: str, timeout_s: float = 20.0) -> str:
        """Read stderr until ``text`` appears (select with a deadline, no sleep)."""
        import os
        import select
        import time

        fd, seen = self.proc.stderr.fileno(), b""
        deadline = time.monotonic() + timeout_s
        while text.encode() not in seen:
            left = deadline - time.monotonic()
            ready, _, _ = select.select([fd], [], [], max(0.0, left))
            chunk = os.read(fd, 4096) if ready else b""
            if not chunk:
                raise AssertionError(f"{text!r} not on stderr within {timeout_s} s: {seen!r}")
            seen += chunk
        return seen.decode()

    def terminate(self, timeout_s: float = 10.0) -> tuple[int, str]:
        import signal

        self.proc.send_signal(signal.SIGTERM)
        _, err = self.proc.communicate(timeout=timeout_s)
        return self.proc.returncode, err

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.communicate(timeout=10)


@pytest.fixture
def spawn():
    made: list[Spawned] = []

    def start(*args: str, ready: bool = True, **kwargs) -> Spawned:
        p = Spawned(list(args), **kwargs)
        made.append(p)
        if ready:
            p.wait_ready()
        return p
    yield start
    for p in made:
        p.kill()
