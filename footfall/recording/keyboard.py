"""Keyboard control of a replay when stdin is a terminal: space pauses/resumes, s steps, q quits.

The terminal goes into cbreak mode (keys arrive without Enter, no echo) for the duration of the
replay and is restored on exit, whatever the exit.
"""

from __future__ import annotations

import logging
import os
import select
import termios
import threading
import tty

from footfall.recording.player import Controls

_log = logging.getLogger(__name__)

HELP = "replay keys: [space] pause/resume  [s] step one message (while paused)  [q] quit"


class TerminalControls(Controls):
    """``Controls`` fed by single key presses on a terminal file descriptor."""

    def __init__(self, fd: int, *, stop: threading.Event | None = None, echo=None) -> None:
        super().__init__(stop)
        self.fd = fd
        self._saved = None
        # The CLI echoes to the terminal; a library user gets log lines.
        self._echo = echo or (lambda text: _log.info("%s", text))

    def __enter__(self) -> TerminalControls:
        self._saved = termios.tcgetattr(self.fd)
        tty.setcbreak(self.fd)
        self._echo(HELP)
        return self

    def __exit__(self, *_exc: object) -> None:
        if self._saved is not None:
            termios.tcsetattr(self.fd, termios.TCSADRAIN, self._saved)
            self._saved = None

    def poll(self, timeout_s: float) -> None:
        ready, _, _ = select.select([self.fd], [], [], max(timeout_s, 0.0))
        if not ready:
            return
        try:
            keys = os.read(self.fd, 64).decode("utf-8", "replace")
        except OSError:
            return
        if not keys:
            # End of input (the terminal went away): stop reading it, keep playing.
            self.fd_closed()
            return
        for key in keys:
            self.key(key)

    def fd_closed(self) -> None:
        self.poll = super().poll  # type: ignore[method-assign]

    def key(self, key: str) -> None:
        """Act on one key (also the entry point for tests driving a pseudo-terminal)."""
        if key == " ":
            self.paused = not self.paused
            self._echo("replay: paused (space resumes, s steps)" if self.paused else "replay: resumed")
        elif key in "sS" and self.paused:
            self.request_step()
        elif key in "qQ":
            self.stop.set()
