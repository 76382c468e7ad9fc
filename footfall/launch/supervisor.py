"""Run the processes of a checked launch: broker first, readiness, respawn, required, shutdown.

One single-threaded loop (``selectors`` over the children's output pipes, their readiness pipes
and a signal wake-up pipe) does everything, so there is no race between a child exiting, a
signal arriving and a restart falling due.  Readiness is a pipe: the child gets its write end as
``FOOTFALL_READY_FD`` and writes ``ready\\n`` once its subscriptions reached the broker; the
launcher never guesses with a sleep.  Children's stdout and stderr are read line by line and
re-printed behind a coloured ``[name]`` prefix.

Shutdown (Ctrl-C, SIGTERM, a required process exiting, or ``request_stop``) signals the
processes in reverse start order, each SIGTERM then SIGKILL after its grace period, the broker
last; the launcher then exits 0 (1 when a required process failed or startup failed).
"""

from __future__ import annotations

import ctypes
import logging
import os
import selectors
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from typing import Callable, TextIO

from footfall.errors import LaunchError
from footfall.launch.check import CheckedLaunch, CheckedProcess
from footfall.launch.commands import broker_command, process_command, process_env
from footfall.launch.spec import BrokerSpec, ProcessSpec, Respawn

log = logging.getLogger(__name__)

# An uptime after which a crash no longer counts as "in a row" for the respawn backoff.
STABLE_UPTIME_S = 10.0
_COLOURS = (36, 32, 33, 35, 34, 91, 92, 93, 95, 96)
_PR_SET_PDEATHSIG = 1


def _libc_prctl():
    try:
        return ctypes.CDLL(None, use_errno=True).prctl
    except (OSError, AttributeError):
        return None


# Resolved once in the parent: the child, between fork and exec, only makes the call.
_PRCTL = _libc_prctl() if sys.platform.startswith("linux") else None


def _die_with_parent() -> None:  # pragma: no cover - runs in the child between fork and exec
    # If the launcher is killed -9 its children must not live on as orphans holding ports.
    _PRCTL(_PR_SET_PDEATHSIG, int(signal.SIGTERM))


def _child_setup(nice: int):
    """What the child does between fork and exec: die with the launcher, lower its priority."""
    if nice == 0:
        return _die_with_parent if _PRCTL is not None else None

    def setup() -> None:  # pragma: no cover - runs in the child
        if _PRCTL is not None:
            _die_with_parent()
        os.nice(nice)
    return setup


@dataclass
class Managed:
    """One supervised process and its state (mutable: the loop owns it)."""

    spec: ProcessSpec
    command: list[str]
    colour: int
    popen: subprocess.Popen | None = None
    out_fd: int | None = None
    ready_fd: int | None = None
    ready: bool = False
    started_at: float = 0.0
    restarts_in_a_row: int = 0
    restart_due: float | None = None
    buffer: bytes = b""
    exits: list[int] = field(default_factory=list)

    @property
    def running(self) -> bool:
        return self.popen is not None and self.popen.returncode is None


class Supervisor:
    """Start, watch and stop the processes of ``launch`` (see the module docstring)."""

    def __init__(self, launch: CheckedLaunch, *, broker: BrokerSpec, out: TextIO | None = None,
                 colour: bool = False, log_level: str = "INFO",
                 grace_s: float | None = None) -> None:
        self.launch = launch
        self.broker = broker
        self.out = out or sys.stdout
        self.colour = colour
        self.grace_override_s = grace_s
        self._sel = selectors.DefaultSelector()
        self._stop_reason: str | None = None
        self._stop_code = 0
        self._lock = threading.Lock()
        self._wake_r, self._wake_w = os.pipe()
        os.set_blocking(self._wake_r, False)
        os.set_blocking(self._wake_w, False)
        self._sel.register(self._wake_r, selectors.EVENT_READ, ("wake", None))
        self.managed: list[Managed] = []
        if broker.start:
            bspec = ProcessSpec(name="broker", kind="broker", where=launch.spec.file, ready="fd", grace_s=5.0)
            self.managed.append(Managed(spec=bspec, command=broker_command(broker, log_level=log_level), colour=90))
        for i, cp in enumerate(launch.processes):
            self.managed.append(Managed(spec=cp.spec, command=process_command(cp, broker, log_level=log_level),
                                        colour=_COLOURS[i % len(_COLOURS)]))

    # ----------------------------------------------------------------------------- public
    def request_stop(self, reason: str, code: int = 0) -> None:
        """Ask the loop to shut everything down (thread-safe, signal-safe)."""
        with self._lock:
            if self._stop_reason is None:
                self._stop_reason, self._stop_code = reason, code
        try:
            os.write(self._wake_w, b"x")
        except (BlockingIOError, OSError):
            pass

    def run(self, *, on_broker_ready: Callable[[], None] | None = None,
            on_ready: Callable[[], None] | None = None) -> int:
        """Run until stopped; returns the exit code.  Raises LaunchError when startup fails."""
        old = self._install_signals()
        try:
            try:
                self._startup(on_broker_ready, on_ready)
                while self._stop_reason is None:
                    self._step(self._next_timeout())
            except LaunchError:
                self._shutdown()
                raise
            self._say(f"stopping: {self._stop_reason}")
            self._shutdown()
            return self._stop_code
        finally:
            self._restore_signals(old)
            os.close(self._wake_r)
            os.close(self._wake_w)

    # ----------------------------------------------------------------------------- startup
    def _startup(self, on_broker_ready, on_ready) -> None:
        brokers = [m for m in self.managed if m.spec.kind == "broker"]
        others = [m for m in self.managed if m.spec.kind != "broker"]
        for m in brokers:
            self._spawn(m)
            self._wait_ready([m])
        if brokers:
            self._say(f"broker ready: publishers -> {self.broker.pub}, subscribers -> {self.broker.sub}")
        if on_broker_ready is not None and self._stop_reason is None:
            on_broker_ready()
        # Replays start last, once every node is subscribed: a replayed stream topic would
        # otherwise reach nobody (only latched topics are cached by the broker).
        replays = [m for m in others if m.spec.kind == "replay"]
        nodes = [m for m in others if m.spec.kind != "replay"]
        for m in nodes:
            self._spawn(m)
        self._wait_ready(nodes)
        if replays and self._stop_reason is None:
            self._say(f"{len(nodes)} nodes ready; starting {len(replays)} replay(s): "
                      + ", ".join(m.spec.name for m in replays))
            for m in replays:
                self._spawn(m)
            self._wait_ready(replays)
        if self._stop_reason is None:
            self._say(f"{len(self.managed)} processes ready: " + ", ".join(m.spec.name for m in self.managed))
            if on_ready is not None:
                on_ready()

    def _wait_ready(self, group: list[Managed]) -> None:
        deadlines = {id(m): time.monotonic() + m.spec.ready_timeout_s for m in group}
        while self._stop_reason is None:
            pending = [m for m in group if not m.ready]
            if not pending:
                return
            now = time.monotonic()
            for m in pending:
                if not m.running:
                    code = m.popen.returncode if m.popen else None
                    raise LaunchError(f"{m.spec.where}: {m.spec.name} exited with code {code} before it was ready")
                if now > deadlines[id(m)]:
                    raise LaunchError(f"{m.spec.where}: {m.spec.name} was not ready within "
                                      f"{m.spec.ready_timeout_s:g} s (no 'ready' on FOOTFALL_READY_FD)")
            self._step(min(0.2, max(0.0, min(deadlines[id(m)] for m in pending) - now)), startup=True)

    # ----------------------------------------------------------------------------- processes
    def _spawn(self, m: Managed) -> None:
        out_r, out_w = os.pipe()
        ready_r = ready_w = None
        if m.spec.ready == "fd":
            ready_r, ready_w = os.pipe()
        env = process_env(m.spec.env, self.broker, ready_fd=ready_w)
        try:
            m.popen = subprocess.Popen(
                m.command, stdin=subprocess.DEVNULL, stdout=out_w, stderr=out_w, env=env,
                pass_fds=(ready_w,) if ready_w is not None else (), process_group=0,
                preexec_fn=_child_setup(m.spec.nice),
            )
        except OSError as exc:
            for fd in (out_r, out_w, ready_r, ready_w):
                if fd is not None:
                    os.close(fd)
            raise LaunchError(f"{m.spec.where}: {m.spec.name}: cannot start {m.command[0]!r}: {exc.strerror}") from None
        os.close(out_w)
        os.set_blocking(out_r, False)
        m.out_fd, m.buffer, m.started_at, m.restart_due = out_r, b"", time.monotonic(), None
        self._sel.register(out_r, selectors.EVENT_READ, ("out", m))
        if ready_w is not None:
            os.close(ready_w)
            os.set_blocking(ready_r, False)
            m.ready_fd, m.ready = ready_r, False
            self._sel.register(ready_r, selectors.EVENT_READ, ("ready", m))
        else:
            m.ready = True
        log.debug("started %s (pid %s): %s", m.spec.name, m.popen.pid, " ".join(m.command))

    def _close_fd(self, m: Managed, attr: str) -> None:
        fd = getattr(m, attr)
        if fd is not None:
            try:
                self._sel.unregister(fd)
            except (KeyError, ValueError):
                pass
            os.close(fd)
            setattr(m, attr, None)

    def _step(self, timeout: float, *, startup: bool = False) -> None:
        for key, _ in self._sel.select(timeout):
            kind, m = key.data
            if kind == "wake":
                try:
                    while os.read(self._wake_r, 4096):
                        pass
                except BlockingIOError:
                    pass
            elif kind == "out":
                self._read_output(m)
            elif kind == "ready":
                self._read_ready(m)
        now = time.monotonic()
        for m in self.managed:
            if m.popen is not None and m.popen.returncode is None and m.popen.poll() is not None:
                self._on_exit(m, startup=startup)
            if m.restart_due is not None and now >= m.restart_due and self._stop_reason is None:
                self._say(f"respawning {m.spec.name} (restart {m.restarts_in_a_row})")
                self._spawn(m)

    def _read_ready(self, m: Managed) -> None:
        try:
            data = os.read(m.ready_fd, 64)
        except BlockingIOError:
            return
        if b"ready" in data:
            m.ready = True
            log.debug("%s is ready", m.spec.name)
        if not data or m.ready:
            self._close_fd(m, "ready_fd")

    def _read_output(self, m: Managed, *, final: bool = False) -> None:
        while m.out_fd is not None:
            try:
                data = os.read(m.out_fd, 65536)
            except BlockingIOError:
                break
            if not data:
                self._close_fd(m, "out_fd")
                final = True
                break
            m.buffer += data
            *lines, m.buffer = m.buffer.split(b"\n")
            for line in lines:
                self._emit(m, line.decode("utf-8", "replace"))
        if final and m.buffer:
            self._emit(m, m.buffer.decode("utf-8", "replace"))
            m.buffer = b""

    def _emit(self, m: Managed, line: str) -> None:
        prefix = f"[{m.spec.name}]"
        if self.colour:
            prefix = f"\x1b[{m.colour}m{prefix}\x1b[0m"
        self.out.write(f"{prefix} {line}\n")
        self.out.flush()

    def _say(self, text: str) -> None:
        prefix = "\x1b[1m[launch]\x1b[0m" if self.colour else "[launch]"
        self.out.write(f"{prefix} {text}\n")
        self.out.flush()

    def _on_exit(self, m: Managed, *, startup: bool) -> None:
        code = m.popen.returncode
        m.exits.append(code)
        self._read_output(m, final=True)
        self._close_fd(m, "out_fd")
        self._close_fd(m, "ready_fd")
        how = f"signal {-code}" if code < 0 else f"code {code}"
        if self._stop_reason is not None:
            # It ended by itself between the stop request and its turn in the ordered shutdown
            # (which skips it then): said here, or its end would go unreported.
            self._say(f"{m.spec.name} exited ({how})")
            return
        uptime = time.monotonic() - m.started_at
        if m.spec.kind == "broker":
            self.request_stop(f"the broker exited ({how})", 1)
        elif m.spec.respawn.enabled:
            m.restarts_in_a_row = 0 if uptime >= STABLE_UPTIME_S else m.restarts_in_a_row
            delay = m.spec.respawn.delay_for(m.restarts_in_a_row)
            m.restarts_in_a_row += 1
            m.restart_due = time.monotonic() + delay
            self._say(f"{m.spec.name} exited ({how}); respawning in {delay:.2f} s")
        elif startup and not m.ready:
            pass  # _wait_ready reports it with the reason
        elif m.spec.required:
            self.request_stop(f"required {m.spec.name} exited ({how})", 0 if code == 0 else 1)
        else:
            self._say(f"{m.spec.name} exited ({how})")
            alive = [x for x in self.managed if x.spec.kind != "broker" and (x.running or x.restart_due is not None)]
            if not alive and not startup:
                failed = any(x.exits and x.exits[-1] != 0 for x in self.managed if x.spec.kind != "broker")
                self.request_stop("every process has exited", 1 if failed else 0)

    def _next_timeout(self) -> float:
        due = [m.restart_due for m in self.managed if m.restart_due is not None]
        # The poll of exit codes rides on SIGCHLD waking the selector; 0.5 s bounds a lost wake-up.
        return max(0.0, min([0.5] + [d - time.monotonic() for d in due]))

    # ----------------------------------------------------------------------------- shutdown
    def _shutdown(self) -> None:
        order = [m for m in reversed(self.managed) if m.spec.kind != "broker"]
        order += [m for m in self.managed if m.spec.kind == "broker"]
        for m in order:
            m.restart_due = None
            if not m.running:
                continue
            grace = self.grace_override_s if self.grace_override_s is not None else m.spec.grace_s
            self._signal(m, signal.SIGTERM)
            deadline = time.monotonic() + grace
            while m.popen.poll() is None and time.monotonic() < deadline:
                self._pump_output(min(0.05, max(0.0, deadline - time.monotonic())))
            if m.popen.poll() is None:
                self._say(f"{m.spec.name} ignored SIGTERM for {grace:g} s: killing it")
                self._signal(m, signal.SIGKILL)
                m.popen.wait()
            self._read_output(m, final=True)
            self._close_fd(m, "out_fd")
            self._close_fd(m, "ready_fd")
            code = m.popen.returncode
            self._say(f"{m.spec.name} stopped ({f'signal {-code}' if code < 0 else f'code {code}'})")
        self._sel.close()

    def _pump_output(self, timeout: float) -> None:
        for key, _ in self._sel.select(timeout):
            kind, m = key.data
            if kind == "out":
                self._read_output(m)
            elif kind == "wake":
                try:
                    os.read(self._wake_r, 4096)
                except BlockingIOError:
                    pass
            elif kind == "ready":
                self._read_ready(m)

    @staticmethod
    def _signal(m: Managed, sig: int) -> None:
        try:
            m.popen.send_signal(sig)
        except ProcessLookupError:
            pass

    # ----------------------------------------------------------------------------- signals
    def _install_signals(self) -> dict:
        if threading.current_thread() is not threading.main_thread():
            return {}
        old = {}
        def on_stop(signum, _frame):
            self.request_stop(f"received {signal.Signals(signum).name}", 0)
        for sig in (signal.SIGINT, signal.SIGTERM):
            old[sig] = signal.signal(sig, on_stop)
        old[signal.SIGCHLD] = signal.signal(signal.SIGCHLD, lambda *_: None)
        old["wakeup"] = signal.set_wakeup_fd(self._wake_w)
        return old

    @staticmethod
    def _restore_signals(old: dict) -> None:
        if not old:
            return
        signal.set_wakeup_fd(old.pop("wakeup"))
        for sig, handler in old.items():
            signal.signal(sig, handler)
