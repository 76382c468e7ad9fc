"""The command line and environment of each process of a launch.

Our nodes run as ``python -m footfall.cli.main run NODE --name N --namespace NS --params-json J
--remap a:=b --broker-pub P --broker-sub S``; a replay as ``footfall replay FILE ...``; the broker
as ``footfall broker``.  Every process also gets the broker addresses in the environment
(``FOOTFALL_BROKER_PUB`` / ``FOOTFALL_BROKER_SUB``), which is how an ``exec:`` program in any
language finds the bus, and ``FOOTFALL_READY_FD`` when it is to signal readiness.
"""

from __future__ import annotations

import json
import os
import sys

from footfall.launch.check import CheckedProcess
from footfall.launch.spec import BrokerSpec

ENV_BROKER_PUB = "FOOTFALL_BROKER_PUB"
ENV_BROKER_SUB = "FOOTFALL_BROKER_SUB"
ENV_READY_FD = "FOOTFALL_READY_FD"


def footfall_cmd(*args: str) -> list[str]:
    """``footfall ARGS`` run with this interpreter (no dependence on PATH)."""
    return [sys.executable, "-m", "footfall.cli.main", *args]


def broker_command(broker: BrokerSpec, *, log_level: str = "INFO") -> list[str]:
    return footfall_cmd("broker", "--log-level", log_level, "--pub-bind", broker.pub, "--sub-bind", broker.sub)


def process_command(cp: CheckedProcess, broker: BrokerSpec, *, log_level: str = "INFO") -> list[str]:
    spec = cp.spec
    if spec.kind == "exec":
        return list(spec.command)
    if spec.kind == "replay":
        rp = spec.replay
        cmd = footfall_cmd("replay", "--log-level", log_level, rp.file, "--rate", repr(rp.rate),
                           "--pub-addr", broker.pub, "--sub-addr", broker.sub)
        if rp.loop:
            cmd.append("--loop")
        if rp.topics:
            cmd += ["--topics", *rp.topics]
        return cmd
    cmd = footfall_cmd("run", "--log-level", log_level, spec.node, "--name", spec.base_name,
                       "--broker-pub", broker.pub, "--broker-sub", broker.sub)
    if spec.namespace:
        cmd += ["--namespace", spec.namespace]
    if cp.params_json:
        cmd += ["--params-json", json.dumps(cp.params_json)]
    for src, dst in spec.remap:
        cmd += ["--remap", f"{src}:={dst}"]
    return cmd


def process_env(extra: tuple[tuple[str, str], ...], broker: BrokerSpec, *, ready_fd: int | None) -> dict[str, str]:
    env = dict(os.environ)
    env[ENV_BROKER_PUB] = broker.pub
    env[ENV_BROKER_SUB] = broker.sub
    env.setdefault("PYTHONUNBUFFERED", "1")
    env.pop(ENV_READY_FD, None)
    if ready_fd is not None:
        env[ENV_READY_FD] = str(ready_fd)
    env.update(dict(extra))
    return env
