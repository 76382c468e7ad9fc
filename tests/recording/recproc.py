"""Helpers for the recording tests' real processes: a broker on random loopback ports, `footfall record`
and `footfall replay` started with a readiness pipe, and a paced publisher process."""

from __future__ import annotations

import os
import pathlib
import select
import signal
import subprocess
import sys
import time

HERE = pathlib.Path(__file__).resolve().parent
PUBLISHER = HERE / "publisher.py"
BROKER_SCRIPT = (
    "import sys\n"
    "from footfall.bus.broker import serve\n"
    "def ready(b):\n"
    "    print(b.pub_addr, b.sub_addr, flush=True)\n"
    "import signal, threading\n"
    "stop = threading.Event()\n"
    "signal.signal(signal.SIGTERM, lambda *a: stop.set())\n"
    "serve(pub_bind='tcp://127.0.0.1:*', sub_bind='tcp://127.0.0.1:*', on_ready=ready, stop_event=stop)\n"
)


def read_line(stream, timeout_s: float) -> str:
    """One line from a pipe within ``timeout_s`` (fails the test otherwise)."""
    fd = stream.fileno()
    deadline = time.monotonic() + timeout_s
    buf = b""
    while not buf.endswith(b"\n"):
        left = deadline - time.monotonic()
        ready, _, _ = select.select([fd], [], [], max(left, 0))
        if not ready:
            raise AssertionError(f"no line within {timeout_s} s (got {buf!r})")
        chunk = os.read(fd, 1)
        if not chunk:
            raise AssertionError(f"pipe closed before a full line (got {buf!r})")
        buf += chunk
    return buf.decode()


class Proc:
    """A child process with a readiness pipe; stopped and reaped by the fixture."""

    def __init__(self, args: list[str], *, ready: bool = True, **kwargs) -> None:
        env = dict(os.environ)
        pass_fds: tuple[int, ...] = ()
        self._ready_r = None
        if ready:
            r, w = os.pipe()
            env["FOOTFALL_READY_FD"] = str(w)
            pass_fds = (w,)
            self._ready_r = r
        self.popen = subprocess.Popen(args, env=env, pass_fds=pass_fds, stdout=subprocess.PIPE,
                                      stderr=subprocess.PIPE, **kwargs)
        if ready:
            os.close(w)

    def wait_ready(self, timeout_s: float = 20.0) -> None:
        ready, _, _ = select.select([self._ready_r], [], [], timeout_s)
        data = os.read(self._ready_r, 64) if ready else b""
        if data != b"ready\n":
            self.popen.kill()
            out, err = self.popen.communicate(timeout=10)
            raise AssertionError(f"{self.popen.args} not ready within {timeout_s} s: {err.decode()[-2000:]}")

    def stop(self, sig: int = signal.SIGINT, timeout_s: float = 30.0) -> tuple[int, str, str]:
        if self.popen.poll() is None:
            self.popen.send_signal(sig)
        out, err = self.popen.communicate(timeout=timeout_s)
        return self.popen.returncode, out.decode(), err.decode()

    def wait(self, timeout_s: float = 60.0) -> tuple[int, str, str]:
        out, err = self.popen.communicate(timeout=timeout_s)
        return self.popen.returncode, out.decode(), err.decode()

    def close(self) -> None:
        if self.popen.poll() is None:
            self.popen.kill()
            self.popen.communicate(timeout=10)
        if self._ready_r is not None:
            os.close(self._ready_r)
            self._ready_r = None


def footfall(*args: str) -> list[str]:
    return [sys.executable, "-m", "footfall.cli.main", *args]


def bus_args(broker) -> list[str]:
    return ["--broker-pub", broker[0], "--broker-sub", broker[1]]


def publisher(broker, *, topic: str, count: int, rate_hz: float, agent: str = "a1",
              skip: tuple[int, ...] = ()) -> list[str]:
    return [sys.executable, str(PUBLISHER), "--pub-addr", broker[0], "--sub-addr", broker[1],
            "--topic", topic, "--count", str(count), "--rate", str(rate_hz), "--agent", agent,
            *[f"--skip={s}" for s in skip]]
