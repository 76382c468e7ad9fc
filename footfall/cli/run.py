"""``footfall run NODE``: run one node on the bus until SIGINT/SIGTERM (exit code 0).

NODE is a module of footfall.nodes (its ``NODE`` attribute) or ``module:Class``.  With
``FOOTFALL_READY_FD`` set, the node writes ``ready\\n`` there once its subscriptions are live.
"""

from __future__ import annotations

import argparse
import json

from footfall.errors import ConfigError


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("node", metavar="NODE", help="module in footfall.nodes, or module:Class")
    parser.add_argument("--name", help="node name (default: the module name)")
    parser.add_argument("--namespace", default="", metavar="NS", help="prefix of relative topics")
    parser.add_argument("--param", action="append", default=[], metavar="KEY=VALUE",
                        help="a parameter (repeatable); strings convert to the declared type")
    parser.add_argument("--params-json", metavar="JSON", help="parameters as a JSON object")
    parser.add_argument("--remap", action="append", default=[], metavar="FROM:=TO",
                        help="rename a declared topic (repeatable)")
    parser.add_argument("--broker-pub", metavar="ADDR", help="broker publisher address")
    parser.add_argument("--broker-sub", metavar="ADDR", help="broker subscriber address")
    parser.add_argument("--strict", action="store_true",
                        help="raise on a bad message instead of dropping it (tests)")


def parse_remaps(items: list[str]) -> dict[str, str]:
    out = {}
    for item in items:
        src, sep, dst = item.partition(":=")
        if not sep or not src.strip() or not dst.strip():
            raise ConfigError(f"--remap {item!r}: expected FROM:=TO")
        out[src.strip()] = dst.strip()
    return out


def run(args: argparse.Namespace) -> int:
    from footfall.bus.loader import default_node_name, load_node_class
    from footfall.bus.params import parse_assignments
    from footfall.bus.runtime import run_node
    from footfall.cli.broker import broker_addresses, ready_fd_from_env

    params: dict[str, object] = {}
    if args.params_json:
        try:
            loaded = json.loads(args.params_json)
        except json.JSONDecodeError as exc:
            raise ConfigError(f"--params-json: not JSON ({exc.msg} at column {exc.colno})") from None
        if not isinstance(loaded, dict):
            raise ConfigError("--params-json: expected a JSON object")
        params.update(loaded)
    params.update(parse_assignments(args.param))
    remaps = parse_remaps(args.remap)
    pub, sub = broker_addresses(args.broker_pub, args.broker_sub)
    node_cls = load_node_class(args.node)
    name = args.name or default_node_name(args.node)
    return run_node(node_cls, name=name, params=params, broker_pub=pub, broker_sub=sub,
                    remaps=remaps, namespace=args.namespace, strict=args.strict,
                    ready_fd=ready_fd_from_env())
