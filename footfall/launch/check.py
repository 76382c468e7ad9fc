"""Everything about a launch that can be wrong, found before any process starts (SPEC §4).

- every ``node:`` names a module ``footfall.nodes.<node>`` exposing ``NODE``;
- params convert to that node's typed ``Params`` (unknown name, wrong type: ``file:line``);
- every subscribed topic (after namespace and remap) has a publisher in the launch of the same
  message type, or is listed under ``external:``; two publishers of one topic agree on its type;
- ``exec:`` entries name known message types.

The result is a ``CheckedLaunch``: for each process its resolved topics and its params as JSON
ready values, which the supervisor turns into command lines.
"""

from __future__ import annotations

import dataclasses
import importlib
import pathlib
import typing
from dataclasses import dataclass
from typing import Any

from footfall.errors import ConfigError
from footfall.io.yamlfile import YamlMap, decode_value
from footfall.launch.spec import LaunchSpec, ProcessSpec, resolve_topic


@dataclass(frozen=True, slots=True, kw_only=True)
class NodeInterface:
    """What a node class declares: topic -> message type name, and its Params dataclass."""

    subscribes: dict
    publishes: dict
    params_cls: type | None


@dataclass(frozen=True, slots=True, kw_only=True)
class CheckedProcess:
    spec: ProcessSpec
    subscribes: dict                    # resolved topic -> message type name
    publishes: dict
    params_json: dict                   # param name -> JSON-ready value (validated)
    lines: dict                         # ("publishes"|"subscribes", resolved topic) -> "file:line"

    def at(self, key: str, topic: str) -> str:
        return self.lines.get((key, topic), self.spec.where)


@dataclass(frozen=True, slots=True, kw_only=True)
class CheckedLaunch:
    spec: LaunchSpec
    processes: tuple[CheckedProcess, ...]


BROKER_PUBLISHES = {("broker/stats", "BrokerStats")}


def available_nodes() -> list[str]:
    """Names usable as ``node:``: the modules of footfall.nodes."""
    try:
        pkg = importlib.import_module("footfall.nodes")
    except ImportError:
        return []
    out = []
    for base in getattr(pkg, "__path__", []):
        out += [p.stem for p in pathlib.Path(base).glob("*.py") if not p.stem.startswith("_")]
    return sorted(set(out))


def _type_name(tp: Any) -> str:
    if isinstance(tp, str):
        return tp
    return getattr(tp, "WIRE_NAME", None) or getattr(tp, "__name__", str(tp))


def node_interface(name: str) -> NodeInterface:
    """Import ``footfall.nodes.<name>`` and read its NODE class's declarations."""
    try:
        module = importlib.import_module(f"footfall.nodes.{name}")
    except ModuleNotFoundError as exc:
        if exc.name in (f"footfall.nodes.{name}", "footfall.nodes"):
            raise LookupError(f"unknown node {name!r} (available: {', '.join(available_nodes()) or 'none'})") from None
        raise LookupError(f"node {name!r} needs the module {exc.name!r}, which is not installed "
                          f"(the viewer needs: pip install -e '.[viz]')") from None
    except ImportError as exc:
        raise LookupError(f"node {name!r} cannot be imported: {exc}") from None
    cls = getattr(module, "NODE", None)
    if cls is None:
        raise LookupError(f"footfall.nodes.{name} has no NODE class")
    # Every node also publishes what its runner adds: diagnostics and heartbeat.
    publishes = {"diagnostics": "Diagnostic", "heartbeat": "Heartbeat"}
    publishes.update({t: _type_name(tp) for t, tp in dict(getattr(cls, "publishes", {}) or {}).items()})
    return NodeInterface(
        subscribes={t: _type_name(tp) for t, tp in dict(getattr(cls, "subscribes", {}) or {}).items()},
        publishes=publishes,
        params_cls=getattr(cls, "Params", None),
    )


def known_message_types() -> set[str]:
    """Wire names of the bus's message types (PathRequest, JointFrame, ...)."""
    from footfall.msg import MESSAGE_TYPES
    return {cls.WIRE_NAME for cls in MESSAGE_TYPES}


def standard_topic_types() -> dict[str, str]:
    """The topic table of messages/ (topic -> type name), for replays that name their topics."""
    from footfall.msg import TOPICS
    return {name: info.type.WIRE_NAME for name, info in TOPICS.items()}


def _located(value_where: str) -> tuple[str, int]:
    file, _, line = value_where.rpartition(":")
    return (file, int(line)) if line.isdigit() else (value_where, 0)


def convert_params(proc: ProcessSpec, params_cls: type | None) -> dict[str, Any]:
    """Check ``proc.params`` against ``params_cls``; returns name -> JSON-ready value."""
    if not proc.params:
        return {}
    if params_cls is None:
        name, (_, at) = next(iter(proc.params.items()))
        raise ConfigError(f"{at}: {proc.name}.params.{name}: node {proc.node!r} takes no params")
    from footfall.bus.params import RuntimeParams

    hints = {**typing.get_type_hints(RuntimeParams), **typing.get_type_hints(params_cls)}
    runtime = {f.name for f in dataclasses.fields(RuntimeParams)}
    fields = {f.name for f in dataclasses.fields(params_cls) if f.init} | runtime
    kwargs: dict[str, Any] = {}
    out: dict[str, Any] = {}
    for name, (value, at) in proc.params.items():
        holder = YamlMap({name: value})
        holder.file, holder.line = _located(at)
        holder.key_lines = {name: holder.line}
        if name not in fields:
            import difflib
            hint = difflib.get_close_matches(name, sorted(fields), n=1)
            extra = f" (did you mean {hint[0]!r}?)" if hint else f" (params: {', '.join(sorted(fields)) or 'none'})"
            raise ConfigError(f"{at}: {proc.name}.params.{name}: unknown param of node {proc.node!r}{extra}")
        kwargs[name] = decode_value(hints[name], value, field=f"{proc.name}.params.{name}", parent=holder, key=name)
        out[name] = _jsonable(value)
    own = {f.name for f in dataclasses.fields(params_cls) if f.init}
    try:
        params_cls(**{k: v for k, v in kwargs.items() if k in own})
        RuntimeParams(**{k: v for k, v in kwargs.items() if k in runtime and k not in own})
    except (ValueError, TypeError) as exc:
        raise ConfigError(f"{proc.where}: {proc.name}.params: {exc}") from None
    return out


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    return value


def check_launch(spec: LaunchSpec) -> CheckedLaunch:
    """Resolve and check every process of ``spec``; raises ConfigError naming file and line."""
    known = known_message_types()
    standard = standard_topic_types()
    checked: list[CheckedProcess] = []
    wildcard_publisher = False
    for proc in spec.processes:
        remap = proc.remap
        if proc.kind == "node":
            try:
                iface = node_interface(proc.node)
            except LookupError as exc:
                raise ConfigError(f"{proc.where}: {proc.name}.node: {exc}") from None
            subs, pubs = iface.subscribes, iface.publishes
            params = convert_params(proc, iface.params_cls)
            local_topics = set(subs) | set(pubs)
            for src, _ in remap:
                if src not in local_topics:
                    raise ConfigError(f"{proc.where}: {proc.name}.remap.{src}: node {proc.node!r} has no topic "
                                      f"{src!r} (topics: {', '.join(sorted(local_topics))})")
        elif proc.kind == "exec":
            subs, pubs = dict(proc.subscribes), dict(proc.publishes)
            for key, table in (("subscribes", subs), ("publishes", pubs)):
                for topic, tp in table.items():
                    if tp not in known:
                        at = proc.topic_lines.get((key, topic), proc.where)
                        raise ConfigError(f"{at}: {proc.name}.{key}.{topic}: unknown message type {tp!r} "
                                          f"(known: {', '.join(sorted(known))})")
            params = {}
        else:
            subs, params = {}, {}
            topics = proc.replay.topics if proc.replay else ()
            if not topics:
                wildcard_publisher = True
            pubs = {t: standard.get(t, "*") for t in topics}
        lines = {(key, resolve_topic(t, namespace=proc.namespace, remap=remap)): at
                 for (key, t), at in proc.topic_lines.items()}
        checked.append(CheckedProcess(
            spec=proc, params_json=params, lines=lines,
            subscribes={resolve_topic(t, namespace=proc.namespace, remap=remap): tp for t, tp in subs.items()},
            publishes={resolve_topic(t, namespace=proc.namespace, remap=remap): tp for t, tp in pubs.items()},
        ))
    publishers: dict[str, tuple[str, CheckedProcess]] = {}
    for cp in checked:
        for topic, tp in cp.publishes.items():
            if topic in publishers and "*" not in (tp, publishers[topic][0]) and publishers[topic][0] != tp:
                other = publishers[topic][1]
                raise ConfigError(f"{cp.at('publishes', topic)}: {cp.spec.name} publishes {topic} as {tp}, but "
                                  f"{other.spec.name} ({other.at('publishes', topic)}) publishes it as "
                                  f"{publishers[topic][0]}")
            publishers.setdefault(topic, (tp, cp))
    for cp in checked:
        for topic, tp in cp.subscribes.items():
            if topic in spec.external or (topic, tp) in BROKER_PUBLISHES:
                continue
            if topic not in publishers:
                if wildcard_publisher:
                    continue
                raise ConfigError(f"{cp.at('subscribes', topic)}: {cp.spec.name} subscribes to {topic} ({tp}) but nothing in the "
                                  f"launch publishes it (add a publisher, or list it under external:)")
            ptp, pub = publishers[topic]
            if ptp not in (tp, "*"):
                raise ConfigError(f"{cp.at('subscribes', topic)}: {cp.spec.name} subscribes to {topic} as {tp}, but "
                                  f"{pub.spec.name} ({pub.at('publishes', topic)}) publishes {ptp}")
    return CheckedLaunch(spec=spec, processes=tuple(checked))
