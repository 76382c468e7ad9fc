"""``footfall`` entry point.

Each subcommand lives in its own module ``footfall.cli.<name>`` with two functions,
``configure(parser)`` and ``run(args) -> int``, imported only when that command runs, so that
``footfall topic pub`` in a script starts fast.  Exit codes: 0 ok, 2 bad input, 3 infeasible.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys

from footfall import __version__
from footfall.errors import FootfallError

# name -> (module, one-line help).  Add a line here when adding a subcommand module.
COMMANDS: dict[str, tuple[str, str]] = {
    "broker": ("footfall.cli.broker", "run the bus broker (XSUB/XPUB forwarder, last-value cache for latched topics)"),
    "run": ("footfall.cli.run", "run one node (footfall.nodes module or module:Class) on the bus"),
    "topic": ("footfall.cli.topic", "inspect the bus: topic list | echo TOPIC | hz TOPIC | pub TOPIC TYPE JSON"),
    "plan": ("footfall.cli.plan", "plan footsteps offline: terrain + path -> plan.json (no processes)"),
    "launch": ("footfall.cli.launch", "check a launch file and run its processes (broker, nodes, programs)"),
    "bag": ("footfall.cli.bag", "look inside a recording: info (topics, counts, rates), cat (decoded)"),
    "record": ("footfall.cli.record", "record bus topics to an MCAP file (exact payload bytes)"),
    "replay": ("footfall.cli.replay", "replay an MCAP recording onto the bus (rate, loop, --fast, --clock)"),
    "view": ("footfall.cli.view", "open a walk (recording.mcap, or plan.json frames.json) in the browser viewer, or --static out.html"),
    "figures": ("footfall.cli.figures", "draw the paper's figures (Fig. 2, Table 2, Fig. 10 strips, Fig. 11, joint angles) as PNGs"),
    "terrain": ("footfall.cli.terrain", "check a terrain (spec, heightmap, mesh): summary, --mesh-out, ray-cast --profile-out"),
    "warm": ("footfall.cli.warm", "compile the numba kernels now (make demo and make test do it first)"),
}

EXIT_BAD_INPUT = 2


def _top_parser() -> argparse.ArgumentParser:
    width = max((len(n) for n in COMMANDS), default=8)
    lines = [f"  {name:<{width}}  {text}" for name, (_, text) in COMMANDS.items()]
    parser = argparse.ArgumentParser(
        prog="footfall",
        description="Plan and animate humanoid walking on uneven terrain.",
        epilog="commands:\n" + "\n".join(lines) + "\n\n'footfall COMMAND --help' explains one.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"footfall {__version__}")
    parser.add_argument("command", nargs="?", help=argparse.SUPPRESS)
    return parser


def build_parser(name: str) -> argparse.ArgumentParser:
    """The parser of one subcommand, with the options every entry has."""
    module_name, text = COMMANDS[name]
    module = importlib.import_module(module_name)
    parser = argparse.ArgumentParser(prog=f"footfall {name}", description=text)
    parser.add_argument(
        "--log-level", default="INFO", choices=["DEBUG", "INFO", "WARNING", "ERROR"],
        help="logging threshold (default INFO)",
    )
    module.configure(parser)
    parser.set_defaults(_run=module.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0].startswith("-"):
        top = _top_parser()
        top.parse_args(argv)
        top.print_help()
        return 0 if argv else EXIT_BAD_INPUT
    name, rest = argv[0], argv[1:]
    if name not in COMMANDS:
        print(f"footfall: error: unknown command {name!r} (try 'footfall --help')", file=sys.stderr)
        return EXIT_BAD_INPUT
    parser = build_parser(name)
    args = parser.parse_args(rest)
    logging.basicConfig(
        level=args.log_level, format="%(asctime)s %(levelname)s %(name)s: %(message)s",
        stream=sys.stderr,
    )
    try:
        return int(args._run(args) or 0)
    except FootfallError as exc:
        print(f"footfall {name}: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
