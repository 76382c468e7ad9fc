"""footfall's bus: codec, transport, broker, node runtime, fake bus (docs/bus.md).

    from footfall.bus import Node, on, timer, run_node, Bus
"""

from footfall.bus.broker import Broker
from footfall.bus.client import Bus, Received, ReplayFilter
from footfall.bus.codec import Limits, decode, encode, peek_header, peek_stamp_ns
from footfall.bus.node import Node, Timer, on, timer
from footfall.bus.params import NoParams, RuntimeParams, parse_params, split_params
from footfall.bus.runtime import Runner, resolve_topic, run_node
from footfall.bus.transport import DEFAULT_PUB_ADDR, DEFAULT_SUB_ADDR, RawMessage

__all__ = [
    "Broker", "Bus", "DEFAULT_PUB_ADDR", "DEFAULT_SUB_ADDR", "Limits", "Node", "NoParams",
    "RawMessage", "Received", "ReplayFilter", "Runner", "RuntimeParams", "Timer", "decode",
    "encode", "on", "parse_params", "peek_header", "peek_stamp_ns", "resolve_topic", "run_node",
    "split_params", "timer",
]
