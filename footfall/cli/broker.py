"""``footfall broker``: the XSUB/XPUB forwarder with the last-value cache (footfall.bus.broker).

Addresses come from the options, else ``FOOTFALL_BROKER`` (``tcp://HOST[:PORT]`` or
``PUB,SUB``), else loopback 7600/7601.  Prints nothing; logs the bound endpoints.  With
``FOOTFALL_READY_FD`` set, writes ``ready\\n`` to that descriptor once bound.  SIGINT/SIGTERM
stop it with exit code 0.
"""

from __future__ import annotations

import argparse
import os
import signal

from footfall.errors import ConfigError


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--pub-bind", metavar="ADDR",
                        help="where publishers connect (default tcp://127.0.0.1:7600)")
    parser.add_argument("--sub-bind", metavar="ADDR",
                        help="where subscribers connect (default tcp://127.0.0.1:7601)")
    parser.add_argument("--stats-period", type=float, default=1.0, metavar="S",
                        help="seconds between broker/stats messages (default 1)")


def ready_fd_from_env() -> int | None:
    """FOOTFALL_READY_FD as an int, or None; read only here, at the CLI boundary."""
    text = os.environ.get("FOOTFALL_READY_FD", "").strip()
    if not text:
        return None
    if not text.isdigit():
        raise ConfigError(f"FOOTFALL_READY_FD={text!r}: expected a file descriptor number")
    return int(text)


def broker_addresses(pub: str | None, sub: str | None) -> tuple[str, str]:
    from footfall.bus.transport import DEFAULT_PUB_ADDR, DEFAULT_SUB_ADDR, parse_broker_spec

    env = os.environ.get("FOOTFALL_BROKER", "").strip()
    try:
        env_pub, env_sub = parse_broker_spec(env) if env else (DEFAULT_PUB_ADDR, DEFAULT_SUB_ADDR)
    except ValueError as exc:
        raise ConfigError(f"FOOTFALL_BROKER: {exc}") from None
    return pub or env_pub, sub or env_sub


def run(args: argparse.Namespace) -> int:
    from footfall.bus.broker import Broker

    if args.stats_period <= 0:
        raise ConfigError("--stats-period must be > 0")
    pub, sub = broker_addresses(args.pub_bind, args.sub_bind)
    ready_fd = ready_fd_from_env()
    try:
        broker = Broker(pub_bind=pub, sub_bind=sub, stats_period_s=args.stats_period)
    except ValueError as exc:
        raise ConfigError(str(exc)) from None
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: broker.stop())
    import logging
    logging.getLogger("footfall.broker").info(
        "broker: publishers connect to %s, subscribers to %s", broker.pub_addr, broker.sub_addr)
    if ready_fd is not None:
        from footfall.bus.runtime import _write_ready
        _write_ready(ready_fd)
    broker.run()
    return 0
