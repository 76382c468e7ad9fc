"""Launch files decoded into typed specs, with the file and line of everything (SPEC §4).

A launch file is data (STYLE.md point 4): nothing in it runs as code.  The format::

    description: The whole pipeline without a viewer.      # optional
    args:                                                   # launch arguments and their defaults
      terrain: config/terrains/demo_course.yaml             # `footfall launch F terrain:=other.yaml`
      rate: 1.0                                             # null = the argument is required
    broker: {pub: tcp://127.0.0.1:7600, sub: tcp://127.0.0.1:7601, start: true}   # optional
    external: [nav/path]                # subscribed topics whose publishers live outside the launch
    include:
      - {file: launch/other.yaml, namespace: left, args: {rate: 0}}
    nodes:
      - name: planner                   # unique (after namespaces); the log prefix
        node: footstep_planner          # one of ours (footfall.nodes.<node>) ...
        params: {shard: 0/2}            # inline params (over params_file)
        params_file: config/planner.yaml
        namespace: crowd                # topics resolve under it; remap: {from: to}
        env: {OMP_NUM_THREADS: "1"}
        respawn: true                   # with respawn_delay_s, respawn_backoff, respawn_max_delay_s
        required: false                 # if it exits, everything stops
      - name: agent
        exec: [python, examples/raw_agent.py, --agents, "3"]   # ... or any program
        publishes: {nav/path: PathRequest}       # exec nodes declare their topics and types
        subscribes: {gait/frames: JointFrame}
        ready: started                  # or fd: the program writes "ready\\n" to $FOOTFALL_READY_FD
      - name: replay
        replay: {file: run.mcap, rate: 1.0, loop: false, topics: [nav/path]}

The one substitution: a string ``{name}`` names a launch argument.  A value that is exactly
``{name}`` takes the argument's value with its type (``rate:=0`` is the number 0); ``{name}``
inside a longer string is replaced by its text.  Paths are relative to the working directory.
"""

from __future__ import annotations

import dataclasses
import pathlib
import re
from dataclasses import dataclass, field
from typing import Any, Literal

from footfall.errors import ConfigError
from footfall.io.yamlfile import YamlMap, YamlSeq, check_keys, decode_dataclass, decode_value, fail, load_yaml, where
from footfall.launch.args import parse_arg_overrides, resolve_args, substitute

__all__ = ["BrokerSpec", "LaunchSpec", "ProcessSpec", "ReplaySpec", "Respawn", "load_launch",
           "parse_arg_overrides", "resolve_topic"]

ProcessKind = Literal["broker", "node", "exec", "replay"]
ReadyMode = Literal["fd", "started"]

DEFAULT_BROKER_PUB = "tcp://127.0.0.1:7600"
DEFAULT_BROKER_SUB = "tcp://127.0.0.1:7601"
MAX_INCLUDE_DEPTH = 8

_TOP_KEYS = ("description", "args", "broker", "external", "include", "nodes")
_NODE_KEYS = ("name", "node", "exec", "replay", "params", "params_file", "namespace", "remap", "env",
              "publishes", "subscribes", "ready", "respawn", "respawn_delay_s", "respawn_backoff",
              "respawn_max_delay_s", "required", "grace_s", "ready_timeout_s", "nice")
_KIND_KEYS = ("node", "exec", "replay")
_NAME_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_\-]*$")
_NS_RE = re.compile(r"^[A-Za-z0-9_\-]+(/[A-Za-z0-9_\-]+)*$")
_TOPIC_RE = re.compile(r"^/?[A-Za-z0-9_\-]+(/[A-Za-z0-9_\-]+)*$")


@dataclass(frozen=True, slots=True, kw_only=True)
class ReplaySpec:
    """A recording played into the bus (``footfall replay``)."""

    file: str
    rate: float = 1.0
    loop: bool = False
    topics: tuple[str, ...] = ()        # empty = every topic of the recording


@dataclass(frozen=True, slots=True, kw_only=True)
class Respawn:
    """Restart policy: the n-th restart in a row waits ``min(delay_s * backoff**n, max_delay_s)``."""

    enabled: bool = False
    delay_s: float = 0.5
    backoff: float = 2.0
    max_delay_s: float = 10.0

    def __post_init__(self) -> None:
        if self.delay_s < 0 or self.max_delay_s < 0:
            raise ValueError("respawn delays must be >= 0 s")
        if self.backoff < 1.0:
            raise ValueError("respawn_backoff must be >= 1")

    def delay_for(self, restarts_in_a_row: int) -> float:
        """Seconds to wait before restart number ``restarts_in_a_row`` (0-based)."""
        return min(self.delay_s * self.backoff ** restarts_in_a_row, self.max_delay_s)


@dataclass(frozen=True, slots=True, kw_only=True)
class ProcessSpec:
    """One process of a launch, as written (topics before namespace and remap resolution)."""

    name: str                           # unique, namespace included ("crowd/planner")
    kind: ProcessKind
    where: str                          # "file:line" of the entry, for every later error
    node: str = ""                      # kind "node": the module name in footfall.nodes
    command: tuple[str, ...] = ()       # kind "exec"
    replay: ReplaySpec | None = None    # kind "replay"
    namespace: str = ""
    params: dict = field(default_factory=dict)        # name -> (value, "file:line")
    remap: tuple[tuple[str, str], ...] = ()
    env: tuple[tuple[str, str], ...] = ()
    publishes: tuple[tuple[str, str], ...] = ()       # exec only: (topic, message type name)
    subscribes: tuple[tuple[str, str], ...] = ()
    topic_lines: dict = field(default_factory=dict)   # topic -> "file:line" of its declaration
    ready: ReadyMode = "fd"
    respawn: Respawn = Respawn()
    required: bool = False
    grace_s: float = 5.0
    ready_timeout_s: float = 30.0
    nice: int = 0                       # OS scheduling niceness, 0..19: observers yield to the pipeline

    @property
    def base_name(self) -> str:
        return self.name.rsplit("/", 1)[-1]


@dataclass(frozen=True, slots=True, kw_only=True)
class BrokerSpec:
    pub: str = DEFAULT_BROKER_PUB       # where publishers connect (the broker's XSUB side)
    sub: str = DEFAULT_BROKER_SUB       # where subscribers connect (the broker's XPUB side)
    start: bool = True                  # false: use a broker that is already running


@dataclass(frozen=True, slots=True, kw_only=True)
class LaunchSpec:
    file: str
    description: str
    args: dict                          # the resolved launch arguments, name -> value
    broker: BrokerSpec
    external: dict                      # topic -> "file:line" (resolved, absolute)
    processes: tuple[ProcessSpec, ...]


def load_launch(path: str | pathlib.Path, overrides: dict[str, Any] | None = None) -> LaunchSpec:
    """Read a launch file (and its includes) into a LaunchSpec; every error is ``file:line: ...``."""
    doc = load_yaml(path, what="launch file")
    top = check_keys(doc if doc is not None else YamlMap(), "", allowed=_TOP_KEYS)
    args = resolve_args(top, overrides or {}, strict=True)
    processes: list[ProcessSpec] = []
    external: dict[str, str] = {}
    _collect(top, args, namespace="", processes=processes, external=external, depth=0, chain=(str(path),))
    broker = _broker(top, args)
    names: dict[str, str] = {}
    for proc in processes:
        if proc.name in names:
            raise ConfigError(f"{proc.where}: name {proc.name!r} is used twice (first at {names[proc.name]})")
        names[proc.name] = proc.where
    description = top.get("description", "")
    if not isinstance(description, str):
        fail(top, "description", "expected text", key="description")
    return LaunchSpec(file=str(path), description=description, args=args, broker=broker,
                      external=external, processes=tuple(processes))


def _broker(top: YamlMap, args: dict[str, Any]) -> BrokerSpec:
    node = top.get("broker")
    if node is None:
        return BrokerSpec()
    node = substitute(node, args)
    return decode_dataclass(BrokerSpec, node, field="broker", parent=top, key="broker")


def _collect(top: YamlMap, args: dict[str, Any], *, namespace: str, processes: list[ProcessSpec],
             external: dict[str, str], depth: int, chain: tuple[str, ...]) -> None:
    ext = substitute(top.get("external") or YamlSeq(), args)
    if not isinstance(ext, list):
        fail(top, "external", "expected a list of topics", key="external")
    for i, topic in enumerate(ext):
        _check_topic(topic, ext, f"external[{i}]", i)
        external[resolve_topic(topic, namespace=namespace, remap=())] = where(ext, i)
    includes = top.get("include") or YamlSeq()
    if not isinstance(includes, list):
        fail(top, "include", "expected a list of {file, namespace, args}", key="include")
    for i, inc in enumerate(includes):
        inc = substitute(inc, args)
        if isinstance(inc, str):
            inc_file, inc_ns, inc_args, field_name = inc, "", {}, f"include[{i}]"
            inc_where = where(includes, i)
        else:
            check_keys(inc, f"include[{i}]", allowed=("file", "namespace", "args"), required=("file",))
            inc_file, inc_ns = inc["file"], inc.get("namespace", "")
            inc_args = inc.get("args") or {}
            field_name, inc_where = f"include[{i}]", where(inc)
            if not isinstance(inc_ns, str) or (inc_ns and not _NS_RE.match(inc_ns)):
                fail(inc, f"{field_name}.namespace", "expected a/b style text", key="namespace")
            if not isinstance(inc_args, dict):
                fail(inc, f"{field_name}.args", "expected a mapping", key="args")
        if not isinstance(inc_file, str):
            raise ConfigError(f"{inc_where}: {field_name}.file: expected a path")
        if depth + 1 > MAX_INCLUDE_DEPTH or inc_file in chain:
            raise ConfigError(f"{inc_where}: {field_name}: include cycle or too deep ({' -> '.join(chain + (inc_file,))})")
        try:
            sub_doc = load_yaml(inc_file, what="launch file")
        except ConfigError as exc:
            raise ConfigError(f"{inc_where}: {field_name}: {exc}") from None
        sub_top = check_keys(sub_doc if sub_doc is not None else YamlMap(), "", allowed=_TOP_KEYS)
        sub_args = resolve_args(sub_top, dict(inc_args), strict=True)
        _collect(sub_top, sub_args, namespace=join_ns(namespace, inc_ns), processes=processes,
                 external=external, depth=depth + 1, chain=chain + (inc_file,))
    nodes = top.get("nodes") or YamlSeq()
    if not isinstance(nodes, list):
        fail(top, "nodes", "expected a list of node entries", key="nodes")
    for i, entry in enumerate(nodes):
        entry = substitute(entry, args)
        processes.append(_process(entry, f"nodes[{i}]", namespace=namespace))


def join_ns(a: str, b: str) -> str:
    return "/".join(p for p in (a.strip("/"), b.strip("/")) if p)


def resolve_topic(topic: str, *, namespace: str, remap: tuple[tuple[str, str], ...]) -> str:
    """The bus topic a node's local ``topic`` becomes: remapped first, then under the namespace.

    A topic starting with ``/`` is absolute (no namespace); the leading ``/`` is dropped.  The
    runtime's own topics (diagnostics, heartbeat, clock, broker/stats) are always global.
    """
    from footfall.msg.topics import SYSTEM_TOPICS
    for src, dst in remap:
        if topic == src:
            topic = dst
            break
    if topic.startswith("/"):
        return topic[1:]
    if topic in SYSTEM_TOPICS:
        return topic
    return join_ns(namespace, topic)


def _check_topic(topic: Any, parent: Any, field_name: str, key: Any) -> None:
    if not isinstance(topic, str) or not _TOPIC_RE.match(topic):
        fail(parent, field_name, f"expected a topic like 'gait/frames', got {topic!r}", key=key)


def _str_pairs(entry: YamlMap, key: str, field_name: str, *, topics: bool) -> tuple[tuple[str, str], ...]:
    node = entry.get(key)
    if node is None:
        return ()
    if not isinstance(node, dict):
        fail(entry, f"{field_name}.{key}", "expected a mapping", key=key)
    out = []
    for k, v in node.items():
        if topics:
            _check_topic(k, node, f"{field_name}.{key}", k)
        if isinstance(v, bool) or not isinstance(v, (str, int, float)):
            fail(node, f"{field_name}.{key}.{k}", f"expected text, got {v!r}", key=k)
        if topics and key == "remap":
            _check_topic(v, node, f"{field_name}.{key}.{k}", k)
        out.append((str(k), str(v)))
    return tuple(out)


def _process(entry: Any, field_name: str, *, namespace: str) -> ProcessSpec:
    check_keys(entry, field_name, allowed=_NODE_KEYS, required=("name",))
    kinds = [k for k in _KIND_KEYS if k in entry]
    if len(kinds) != 1:
        fail(entry, field_name, "give exactly one of node:, exec: or replay:")
    kind = kinds[0]
    name = entry["name"]
    if not isinstance(name, str) or not _NAME_RE.match(name):
        fail(entry, f"{field_name}.name", f"expected letters, digits, _ or -, got {name!r}", key="name")
    own_ns = entry.get("namespace", "")
    if not isinstance(own_ns, str) or (own_ns and not _NS_RE.match(own_ns)):
        fail(entry, f"{field_name}.namespace", f"expected a/b style text, got {own_ns!r}", key="namespace")
    ns = join_ns(namespace, own_ns)
    kw: dict[str, Any] = {"name": join_ns(ns, name), "kind": kind, "where": where(entry), "namespace": ns}
    if kind == "node":
        mod = entry["node"]
        if not isinstance(mod, str) or not _NAME_RE.match(mod):
            fail(entry, f"{field_name}.node", f"expected a node name, got {mod!r}", key="node")
        kw["node"] = mod
    elif kind == "exec":
        cmd = entry["exec"]
        if isinstance(cmd, str):
            cmd = [cmd]
        if not isinstance(cmd, list) or not cmd or not all(isinstance(c, (str, int, float)) and not isinstance(c, bool) for c in cmd):
            fail(entry, f"{field_name}.exec", "expected [program, arg, ...] of text", key="exec")
        kw["command"] = tuple(str(c) for c in cmd)
        kw["ready"] = "started"
    else:
        kw["replay"] = decode_value(ReplaySpec, entry["replay"], field=f"{field_name}.replay", parent=entry, key="replay")
    if kind != "exec" and ("publishes" in entry or "subscribes" in entry):
        bad = "publishes" if "publishes" in entry else "subscribes"
        fail(entry, f"{field_name}.{bad}", f"only exec: entries declare their topics (a {kind} declares its own)", key=bad)
    kw["params"] = _params(entry, field_name)
    if kind != "node" and kw["params"]:
        fail(entry, f"{field_name}.params", "only node: entries take params (pass arguments in exec:)", key="params")
    kw["remap"] = _str_pairs(entry, "remap", field_name, topics=True)
    kw["env"] = _str_pairs(entry, "env", field_name, topics=False)
    for key in ("publishes", "subscribes"):
        pairs = _str_pairs(entry, key, field_name, topics=True)
        kw[key] = pairs
        lines = kw.setdefault("topic_lines", {})
        for topic, _ in pairs:
            lines[(key, topic)] = where(entry[key], topic)
    if "ready" in entry:
        kw["ready"] = decode_value(ReadyMode, entry["ready"], field=f"{field_name}.ready", parent=entry, key="ready")
    respawn_kw = {}
    for key, attr, tp in (("respawn", "enabled", bool), ("respawn_delay_s", "delay_s", float),
                          ("respawn_backoff", "backoff", float), ("respawn_max_delay_s", "max_delay_s", float)):
        if key in entry:
            respawn_kw[attr] = decode_value(tp, entry[key], field=f"{field_name}.{key}", parent=entry, key=key)
    try:
        kw["respawn"] = Respawn(**respawn_kw)
    except ValueError as exc:
        raise ConfigError(f"{where(entry)}: {field_name}: {exc}") from None
    for key, tp in (("required", bool), ("grace_s", float), ("ready_timeout_s", float)):
        if key in entry:
            kw[key] = decode_value(tp, entry[key], field=f"{field_name}.{key}", parent=entry, key=key)
            if tp is float and kw[key] <= 0:
                fail(entry, f"{field_name}.{key}", "must be > 0", key=key)
    if "nice" in entry:
        kw["nice"] = decode_value(int, entry["nice"], field=f"{field_name}.nice", parent=entry, key="nice")
        if not 0 <= kw["nice"] <= 19:
            fail(entry, f"{field_name}.nice", f"expected 0 (normal) to 19 (lowest priority), got {kw['nice']}", key="nice")
    if kw.get("required") and kw["respawn"].enabled:
        fail(entry, field_name, "a node cannot be both required and respawn")
    return ProcessSpec(**kw)


def _params(entry: YamlMap, field_name: str) -> dict[str, tuple[Any, str]]:
    """Params from ``params_file`` then inline ``params``: name -> (value, "file:line")."""
    out: dict[str, tuple[Any, str]] = {}
    pf = entry.get("params_file")
    files = [] if pf is None else (list(pf) if isinstance(pf, list) else [pf])
    for i, path in enumerate(files):
        if not isinstance(path, str):
            fail(entry, f"{field_name}.params_file", "expected a path or a list of paths", key="params_file")
        try:
            doc = load_yaml(path, what="params file")
        except ConfigError as exc:
            raise ConfigError(f"{where(entry, 'params_file')}: {field_name}.params_file: {exc}") from None
        if doc is None:
            continue
        if not isinstance(doc, dict):
            fail(doc, "document", "a params file is a mapping of param names to values")
        for k, v in doc.items():
            out[str(k)] = (v, where(doc, k))
    inline = entry.get("params")
    if inline is not None:
        if not isinstance(inline, dict):
            fail(entry, f"{field_name}.params", "expected a mapping", key="params")
        for k, v in inline.items():
            out[str(k)] = (v, where(inline, k))
    return out


def spec_replace(proc: ProcessSpec, **changes: Any) -> ProcessSpec:
    return dataclasses.replace(proc, **changes)
