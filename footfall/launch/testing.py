"""Run ``footfall launch`` as a real child process and wait on what it prints (tests, benchmarks).

``LaunchRun`` reads the launcher's merged output on a thread into a list of lines; callers wait
for a line matching a pattern with a timeout (readiness, never a sleep), then stop it with
SIGTERM and assert its exit code.  Leaving the ``with`` block always ends the process group.
"""

from __future__ import annotations

import os
import re
import signal
import socket
import subprocess
import sys
import threading
import time


def free_tcp_port() -> int:
    """A TCP port on loopback that nothing listens on right now."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def free_broker() -> tuple[str, str]:
    """Two fresh loopback addresses: (publishers connect here, subscribers connect here)."""
    a, b = free_tcp_port(), free_tcp_port()
    while b == a:
        b = free_tcp_port()
    return f"tcp://127.0.0.1:{a}", f"tcp://127.0.0.1:{b}"


class LaunchRun:
    """``footfall launch FILE ARGS...`` in a child process (its own process group)."""

    def __init__(self, file: str, *args: str, cwd: str | None = None, env: dict | None = None) -> None:
        self.argv = [sys.executable, "-m", "footfall.cli.main", "launch", str(file), *args]
        full_env = dict(os.environ, PYTHONUNBUFFERED="1")
        full_env.update(env or {})
        self.proc = subprocess.Popen(self.argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, cwd=cwd,
                                     env=full_env, text=True, bufsize=1, process_group=0)
        self.lines: list[str] = []
        self._cond = threading.Condition()
        self._eof = False
        self._cursor = 0
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        for line in self.proc.stdout:
            with self._cond:
                self.lines.append(line.rstrip("\n"))
                self._cond.notify_all()
        with self._cond:
            self._eof = True
            self._cond.notify_all()

    def wait_for(self, pattern: str, timeout_s: float = 30.0) -> re.Match:
        """Block until a line after the previous match matches ``pattern`` (regex).

        Raises AssertionError (with the launcher's last output) on timeout or exit.
        """
        rx = re.compile(pattern)
        deadline = time.monotonic() + timeout_s
        with self._cond:
            seen = self._cursor
            while True:
                for i in range(seen, len(self.lines)):
                    m = rx.search(self.lines[i])
                    if m:
                        self._cursor = i + 1
                        return m
                seen = len(self.lines)
                left = deadline - time.monotonic()
                if self._eof or left <= 0:
                    why = "exited" if self._eof else f"no match within {timeout_s} s"
                    raise AssertionError(f"{pattern!r}: launcher {why}; output:\n" + "\n".join(self.lines[-60:]))
                self._cond.wait(left)

    def terminate(self) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)

    def wait(self, timeout_s: float = 30.0) -> int:
        code = self.proc.wait(timeout_s)
        self._reader.join(timeout_s)
        return code

    def output(self) -> str:
        with self._cond:
            return "\n".join(self.lines)

    def close(self) -> None:
        """Stop the launcher (SIGTERM, then SIGKILL of its whole group) and reap it."""
        if self.proc.poll() is None:
            self.terminate()
            try:
                self.proc.wait(20)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait(5)
        self._reader.join(5)
        if self.proc.stdout:
            self.proc.stdout.close()

    def __enter__(self) -> "LaunchRun":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
