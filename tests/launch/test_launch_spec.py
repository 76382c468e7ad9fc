"""Launch files decoded and checked before anything starts: every error names file and line."""

import pytest

from footfall.errors import ConfigError
from footfall.launch.check import check_launch
from footfall.launch.spec import load_launch, parse_arg_overrides, resolve_topic


def write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_args_defaults_overrides_and_typed_placeholders(tmp_path):
    f = write(tmp_path, "a.yaml", """\
args: {prog: echo, count: 3, word: hi}
broker: {start: false}
nodes:
  - name: say
    exec: ["{prog}", "{word}-{count}", "{count}"]
""")
    spec = load_launch(f)
    assert spec.processes[0].command == ("echo", "hi-3", "3")
    spec = load_launch(f, parse_arg_overrides(["count:=7", "word:=yo"]))
    assert spec.args == {"prog": "echo", "count": 7, "word": "yo"}
    assert spec.processes[0].command == ("echo", "yo-7", "7")


def test_arg_errors(tmp_path):
    f = write(tmp_path, "a.yaml", "args:\n  need: null\nnodes:\n  - {name: x, exec: [\"{nope}\"]}\n")
    with pytest.raises(ConfigError, match=r"a.yaml:2: args.need: required argument; give need:=VALUE"):
        load_launch(f)
    with pytest.raises(ConfigError, match=r"a.yaml:1: args: unknown launch argument 'other' \(declared: need\)"):
        load_launch(f, {"need": 1, "other": 2})
    with pytest.raises(ConfigError, match=r"a.yaml:4: 0: \{nope\} is not a launch argument"):
        load_launch(f, {"need": 1})
    with pytest.raises(ConfigError, match="expected name:=value"):
        parse_arg_overrides(["rate=1"])


def test_includes_namespaces_remaps_and_external(tmp_path):
    write(tmp_path, "inner.yaml", """\
args: {topic_type: PathRequest}
external: [cmd/in]
nodes:
  - name: talker
    exec: [prog]
    publishes: {chat: "{topic_type}", /global/out: PathRequest}
""")
    outer = write(tmp_path, "outer.yaml", f"""\
broker: {{start: false}}
include:
  - {{file: {tmp_path}/inner.yaml, namespace: left}}
  - {{file: {tmp_path}/inner.yaml, namespace: right}}
nodes:
  - name: listener
    namespace: left
    exec: [prog]
    subscribes: {{talk: PathRequest, /right/chat: PathRequest, /global/out: PathRequest}}
    remap: {{talk: chat}}
""")
    spec = load_launch(outer)
    assert [p.name for p in spec.processes] == ["left/talker", "right/talker", "left/listener"]
    assert set(spec.external) == {"left/cmd/in", "right/cmd/in"}
    checked = check_launch(spec)
    listener = checked.processes[2]
    assert set(listener.subscribes) == {"left/chat", "right/chat", "global/out"}
    assert set(checked.processes[1].publishes) == {"right/chat", "global/out"}


def test_resolve_topic():
    assert resolve_topic("gait/frames", namespace="a/b", remap=()) == "a/b/gait/frames"
    assert resolve_topic("/clock", namespace="a", remap=()) == "clock"
    assert resolve_topic("x", namespace="", remap=(("x", "/y"),)) == "y"


def test_params_file_then_inline(tmp_path):
    write(tmp_path, "p.yaml", "a: 1\nb: 2\n")
    f = write(tmp_path, "l.yaml", f"nodes:\n  - name: n\n    node: terrain\n    params_file: {tmp_path}/p.yaml\n"
                                  "    params: {b: 3}\n")
    params = load_launch(f).processes[0].params
    assert params["a"] == (1, f"{tmp_path}/p.yaml:1") and params["b"] == (3, f"{f}:5")


@pytest.mark.parametrize("body, message", [
    ("  - {name: a, exec: [x], respwn: true}\n", r"l.yaml:3: nodes\[0\].respwn: unknown key \(did you mean 'respawn'\?\)"),
    ("  - {name: a, exec: [x]}\n  - {name: a, exec: [y]}\n", r"l.yaml:4: name 'a' is used twice \(first at .*l.yaml:3\)"),
    ("  - {name: a}\n", r"l.yaml:3: nodes\[0\]: give exactly one of node:, exec: or replay:"),
    ("  - {name: a, exec: [x], respawn: yes please}\n", r"l.yaml:3: nodes\[0\].respawn: expected true or false"),
    ("  - {name: a, exec: [x], required: true, respawn: true}\n", r"l.yaml:3: nodes\[0\]: a node cannot be both"),
    ("  - {name: a, exec: [x], ready: maybe}\n", r"l.yaml:3: nodes\[0\].ready: expected one of 'fd', 'started'"),
    ("  - {name: a, exec: [x], respawn_backoff: 0.5}\n", r"l.yaml:3: nodes\[0\]: respawn_backoff must be >= 1"),
    ("  - {name: a, exec: [x], nice: 25}\n", r"l.yaml:3: nodes\[0\].nice: expected 0 \(normal\) to 19"),
    ("  - {name: a, exec: [x], nice: low}\n", r"l.yaml:3: nodes\[0\].nice: expected a whole number"),
    ("  - {name: a, exec: [x], publishes: {'bad topic': PathRequest}}\n", r"l.yaml:3: nodes\[0\].publishes: expected a topic"),
    ("  - {name: a, exec: [x], params: {k: 1}}\n", r"l.yaml:3: nodes\[0\].params: only node: entries take params"),
    ("  - name: a\n    exec: [x]\n    subscribes: {t/x: PathRequest}\n", r"l.yaml:5: a subscribes to t/x \(PathRequest\) but nothing in the launch publishes it"),
    ("  - name: pub\n    exec: [x]\n    publishes: {t/x: PathRequest}\n  - name: sub\n    exec: [y]\n"
     "    subscribes: {t/x: JointFrame}\n",
     r"l.yaml:8: sub subscribes to t/x as JointFrame, but pub \(.*l.yaml:5\) publishes PathRequest"),
    ("  - name: p1\n    exec: [x]\n    publishes: {t/x: PathRequest}\n  - name: p2\n    exec: [y]\n"
     "    publishes: {t/x: JointFrame}\n",
     r"l.yaml:8: p2 publishes t/x as JointFrame, but p1 \(.*l.yaml:5\) publishes it as PathRequest"),
    ("  - {name: a, node: footstep_planer}\n", r"l.yaml:3: a.node: unknown node 'footstep_planer' \(available: "),
])
def test_bad_launch_files_name_the_line(tmp_path, body, message):
    f = write(tmp_path, "l.yaml", "broker: {start: false}\nnodes:\n" + body)
    with pytest.raises(ConfigError, match=message):
        check_launch(load_launch(f))


def test_missing_include_names_the_including_line(tmp_path):
    f = write(tmp_path, "l.yaml", "include:\n  - {file: nowhere.yaml}\n")
    with pytest.raises(ConfigError, match=r"l.yaml:2: include\[0\]: nowhere.yaml: no such launch file"):
        load_launch(f)


def test_include_cycle_is_an_error(tmp_path):
    f = write(tmp_path, "l.yaml", f"include: [{tmp_path}/l.yaml]\n")
    with pytest.raises(ConfigError, match=r"include cycle or too deep"):
        load_launch(f)


def test_unknown_message_type_and_external_topics(tmp_path):
    f = write(tmp_path, "l.yaml", "nodes:\n  - name: a\n    exec: [x]\n    subscribes:\n      nav/path: PathRequst\n")
    with pytest.raises(ConfigError, match=r"l.yaml:5: a.subscribes.nav/path: unknown message type 'PathRequst'"):
        check_launch(load_launch(f))
    ok = write(tmp_path, "ok.yaml", "external: [ns/nav/path]\nnodes:\n  - name: a\n    exec: [x]\n"
                                    "    subscribes: {nav/path: PathRequest, diagnostics: Diagnostic}\n"
                                    "    publishes: {diagnostics: Diagnostic}\n    namespace: ns\n")
    checked = check_launch(load_launch(ok))
    # system topics stay global under a namespace
    assert set(checked.processes[0].subscribes) == {"ns/nav/path", "diagnostics"}
    assert "ns/nav/path" in load_launch(ok).external


def test_a_node_whose_dependency_is_missing_is_a_one_line_error(tmp_path, monkeypatch):
    import sys

    import footfall.nodes
    extra = tmp_path / "more_nodes"
    extra.mkdir()
    (extra / "needsdep.py").write_text("import surely_not_installed_module_xyz\n")
    monkeypatch.setattr(footfall.nodes, "__path__", [*footfall.nodes.__path__, str(extra)])
    monkeypatch.delitem(sys.modules, "footfall.nodes.needsdep", raising=False)
    f = write(tmp_path, "l.yaml", "nodes:\n  - {name: v, node: needsdep}\n")
    with pytest.raises(ConfigError, match=r"l.yaml:2: v.node: node 'needsdep' needs the module "
                                          r"'surely_not_installed_module_xyz', which is not installed"):
        check_launch(load_launch(f))
