"""``footfall launch FILE [name:=value ...]``: check a launch file, then run its processes.

Exit codes: 0 after a clean stop (Ctrl-C, SIGTERM, ``--exit-when-done``, a required process
exiting 0); 1 when startup fails or a required process fails; 2 for a bad launch file (nothing
is started).  See docs/launch.md.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import threading

from footfall.errors import LaunchError

EXIT_FAILED = 1


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", help="launch file (launch/*.yaml)")
    parser.add_argument("args", nargs="*", metavar="name:=value", help="launch arguments")
    parser.add_argument("--check", action="store_true", help="only decode and check the launch file, print the plan")
    parser.add_argument("--exit-when-done", action="store_true",
                        help="exit 0 once every agent's walk has been streamed completely")
    parser.add_argument("--timeout-s", type=float, default=None,
                        help="with --exit-when-done: give up (exit 1) after this many seconds")
    parser.add_argument("--broker-pub", default=None, help="override the broker's publisher address")
    parser.add_argument("--broker-sub", default=None, help="override the broker's subscriber address")
    parser.add_argument("--no-broker", action="store_true", help="use an already running broker")
    parser.add_argument("--grace-s", type=float, default=None,
                        help="seconds a process gets between SIGTERM and SIGKILL (default: per node, 5)")
    parser.add_argument("--colour", "--color", choices=["auto", "always", "never"], default="auto",
                        help="colour the per-process log prefixes (default: when stdout is a terminal)")
    parser.add_argument("--linger-s", type=float, default=0.0,
                        help="with --exit-when-done: keep running this many seconds after (to look at the viewer)")
    parser.add_argument("--summary", action="store_true",
                        help="print a summary of every walk at the end (steps, efficiency, frames)")


def run(args: argparse.Namespace) -> int:
    from footfall.launch.check import check_launch
    from footfall.launch.spec import load_launch, parse_arg_overrides
    from footfall.launch.supervisor import Supervisor

    spec = load_launch(args.file, parse_arg_overrides(args.args))
    checked = check_launch(spec)
    broker = spec.broker
    if args.broker_pub or args.broker_sub or args.no_broker:
        broker = dataclasses.replace(broker, pub=args.broker_pub or broker.pub, sub=args.broker_sub or broker.sub,
                                     start=broker.start and not args.no_broker)
    if args.check:
        try:
            _print_plan(checked, broker)
        except BrokenPipeError:      # `footfall launch F --check | head`
            sys.stdout = None
        return 0
    colour = args.colour == "always" or (args.colour == "auto" and sys.stdout.isatty())
    sup = Supervisor(checked, broker=broker, colour=colour, log_level=args.log_level, grace_s=args.grace_s)
    watcher = None
    if args.exit_when_done or args.summary:
        from footfall.launch.done import DoneWatcher, watched_topics
        def done() -> None:
            if args.linger_s > 0:
                print(f"[launch] every walk was streamed; stopping in {args.linger_s:g} s", flush=True)
                threading.Timer(args.linger_s, sup.request_stop, ("every walk was streamed", 0)).start()
            else:
                sup.request_stop("every walk was streamed", 0)

        watcher = DoneWatcher(broker, on_done=done if args.exit_when_done else None, timeout_s=args.timeout_s,
                              on_timeout=lambda: sup.request_stop("--timeout-s reached before every walk was done", 1),
                              topics=watched_topics([t for cp in checked.processes for t in cp.publishes]))
    def where_to_look() -> None:
        for cp in checked.processes:
            if cp.spec.kind == "node" and cp.spec.node == "visualiser":
                host = cp.params_json.get("host", "127.0.0.1")
                print(f"[launch] viewer: open http://{host}:{cp.params_json.get('port', 8080)}/", flush=True)
        print(f"[launch] bus: publishers -> {broker.pub}, subscribers -> {broker.sub} "
              f"(footfall topic list / examples/walk_agents.py)", flush=True)

    try:
        code = sup.run(on_broker_ready=watcher.start if watcher else None, on_ready=where_to_look)
    except LaunchError as exc:
        print(f"footfall launch: error: {exc}", file=sys.stderr)
        return EXIT_FAILED
    finally:
        if watcher is not None:
            watcher.stop()
    if watcher is not None and args.summary:
        print(watcher.summary_text())
        if watcher.violations:
            code = code or EXIT_FAILED
    return code


def _print_plan(checked, broker) -> None:
    print(f"{checked.spec.file}: ok, {len(checked.processes)} processes"
          + (f", broker {broker.pub} / {broker.sub}" if broker.start else f", existing broker {broker.pub}"))
    for cp in checked.processes:
        what = cp.spec.node or " ".join(cp.spec.command) or (cp.spec.replay.file if cp.spec.replay else "")
        print(f"  {cp.spec.name:<24} {cp.spec.kind:<6} {what}")
        if cp.params_json:
            print("      params: " + ", ".join(f"{k}={v!r}" for k, v in cp.params_json.items()))
        for topic, tp in sorted(cp.subscribes.items()):
            print(f"      <- {topic} ({tp})")
        for topic, tp in sorted(cp.publishes.items()):
            print(f"      -> {topic} ({tp})")
