"""The pure core imports neither the transport nor the file system (STYLE.md, layer 1)."""

import ast
import pathlib

CORE = pathlib.Path(__file__).resolve().parents[2] / "footfall" / "core"
FORBIDDEN_MODULES = {"zmq", "msgpack", "socket", "yaml", "json", "mcap", "pathlib", "shutil"}
FORBIDDEN_CALLS = {"open"}


def _core_files():
    files = sorted(CORE.rglob("*.py"))
    assert files, "footfall/core has no modules"
    return files


def test_core_imports_no_transport_or_io():
    offenders = []
    for path in _core_files():
        tree = ast.parse(path.read_text(), filename=str(path))
        for node in ast.walk(tree):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name.split(".")[0] for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                names = [node.module.split(".")[0]]
            offenders += [f"{path.name}:{node.lineno} imports {n}" for n in names if n in FORBIDDEN_MODULES]
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id in FORBIDDEN_CALLS:
                offenders.append(f"{path.name}:{node.lineno} calls {node.func.id}()")
    assert offenders == []


def test_core_does_not_import_outer_layers():
    offenders = []
    for path in _core_files():
        tree = ast.parse(path.read_text(), filename=str(path))
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("footfall."):
                if not node.module.startswith(("footfall.core", "footfall.errors")):
                    offenders.append(f"{path.name}:{node.lineno} imports {node.module}")
    assert offenders == []
