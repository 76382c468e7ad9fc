"""Starting and stopping viser quietly.

viser 1.1.1 prints a banner and "Server stopped" to stdout with rich, whatever ``verbose`` says;
a CLI that prints results on stdout (``footfall view --static``) and nodes whose stdout the
launcher prefixes should not carry that. The lines go to our log instead.
"""

from __future__ import annotations

import contextlib
import io
import logging

import viser

log = logging.getLogger(__name__)


@contextlib.contextmanager
def _to_log():
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        yield
    text = " ".join(line.strip(" │╭╮╰╯─╷╵") for line in buf.getvalue().splitlines()).split()
    if text:
        log.debug("viser: %s", " ".join(text))


def start_server(*, host: str, port: int) -> viser.ViserServer:
    """A viser server bound to ``host:port`` (0 = any free port).

    viser takes the next free port when ``port`` is busy, and says so only on the stdout we
    silence: the move is logged as a warning here, naming both ports, so that a user who
    opened the configured address knows where the viewer went."""
    with _to_log():
        server = viser.ViserServer(host=host, port=port, verbose=False)
    if port and server.get_port() != port:
        log.warning("port %d is busy: the viewer is at http://%s:%d/ instead", port, host, server.get_port())
    return server


def stop_server(server: viser.ViserServer) -> None:
    with _to_log():
        server.stop()
