"""Helpers for tests/bus that are not fixtures (a unique module name: tests have no packages)."""

from __future__ import annotations


def free_tcp_endpoints(n: int = 2) -> list[str]:
    """Loopback endpoints on ports free right now (for subprocess brokers)."""
    import socket

    socks, out = [], []
    for _ in range(n):
        s = socket.socket()
        s.bind(("127.0.0.1", 0))
        socks.append(s)
        out.append(f"tcp://127.0.0.1:{s.getsockname()[1]}")
    for s in socks:
        s.close()
    return out


class HzTool:
    """``footfall topic hz`` as a subprocess whose report lines are read as they are printed
    (select with a deadline, no sleep).  ``close()`` always ends it."""

    def __init__(self, addrs: tuple[str, ...], topic: str, *, period_s: float = 0.25,
                 window: int = 1000) -> None:
        import os
        import pathlib
        import subprocess
        import sys

        root = pathlib.Path(__file__).resolve().parents[2]
        env = {**os.environ, "PYTHONPATH": f"{root}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
        env.pop("FOOTFALL_READY_FD", None)
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "footfall.cli.main", "topic", *addrs, "hz", topic,
             "--period", str(period_s), "--window", str(window)],
            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        self._buf = b""

    def next_line(self, timeout_s: float = 20.0) -> str | None:
        """The next report line; None when none came within ``timeout_s`` (0 = do not wait)."""
        import os
        import select
        import time

        fd = self.proc.stdout.fileno()
        deadline = time.monotonic() + timeout_s
        while b"\n" not in self._buf:
            ready, _, _ = select.select([fd], [], [], max(0.0, deadline - time.monotonic()))
            if not ready:
                return None
            chunk = os.read(fd, 4096)
            if not chunk:
                err = self.proc.stderr.read().decode()
                raise AssertionError(f"topic hz exited ({self.proc.wait()}): {err}")
            self._buf += chunk
        line, self._buf = self._buf.split(b"\n", 1)
        return line.decode()

    def settled_report(self, timeout_s: float = 20.0) -> tuple[float, int]:
        """(rate Hz, window) of the final report, once the stream has ended: the lines already
        printed are skipped (a publisher stalled for a whole period mid-stream repeats a report
        too), then the first report repeated unchanged by the next one (no message between)."""
        import time

        while self.next_line(0.0) is not None:
            pass
        deadline = time.monotonic() + timeout_s
        previous = None
        while True:
            line = self.next_line(max(0.0, deadline - time.monotonic()))
            assert line is not None, f"topic hz did not settle within {timeout_s} s"
            if line == previous and line.startswith("average rate"):
                words = line.split()
                return float(words[2]), int(words[-1])
            previous = line

    def close(self) -> None:
        import signal
        import subprocess

        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)       # hz exits 0 on SIGINT
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(10)
        self.proc.stdout.close()
        self.proc.stderr.close()
