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
