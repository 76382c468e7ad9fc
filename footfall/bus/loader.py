"""Find a node class from ``footfall run NODE`` / a launch file's ``node:`` value.

``NODE`` is a module of the ``footfall.nodes`` package whose attribute ``NODE`` is the Node
subclass (``terrain`` -> ``footfall.nodes.terrain.NODE``), or a dotted ``module:Class``.
"""

from __future__ import annotations

import importlib
import pkgutil

from footfall.bus.node import Node
from footfall.errors import ConfigError

NODES_PACKAGE = "footfall.nodes"


def available_nodes() -> list[str]:
    """Module names in footfall.nodes (not imported)."""
    try:
        pkg = importlib.import_module(NODES_PACKAGE)
    except ImportError:
        return []
    return sorted(m.name for m in pkgutil.iter_modules(pkg.__path__) if not m.name.startswith("_"))


def load_node_class(spec: str) -> type[Node]:
    """The Node subclass named by ``spec``; ``ConfigError`` with one line when it cannot be found."""
    if ":" in spec:
        module_name, _, attr = spec.partition(":")
    else:
        module_name, attr = f"{NODES_PACKAGE}.{spec}", "NODE"
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as exc:
        if exc.name and module_name.startswith(exc.name):
            known = ", ".join(available_nodes()) or "none"
            raise ConfigError(f"unknown node {spec!r}: no module {module_name} "
                              f"(nodes in {NODES_PACKAGE}: {known})") from None
        raise
    cls = getattr(module, attr, None)
    if cls is None:
        raise ConfigError(f"node {spec!r}: module {module_name} has no attribute {attr}")
    if not (isinstance(cls, type) and issubclass(cls, Node)):
        raise ConfigError(f"node {spec!r}: {module_name}.{attr} is not a footfall.bus.Node subclass")
    return cls


def default_node_name(spec: str) -> str:
    """``terrain`` -> ``terrain``; ``tests.bus.echo_node:EchoNode`` -> ``echo_node``."""
    module_name = spec.partition(":")[0]
    return module_name.rsplit(".", 1)[-1]
