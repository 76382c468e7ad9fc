"""The language-neutral contract in ``messages/``, written from the Python types (one source).

    python -m footfall.msg.schema --write    # messages/<Type>.json, topics.json, README table,
                                             # and golden samples that do not exist yet
    python -m footfall.msg.schema --check    # exit 1 if messages/ has drifted (tests do this too)

Golden files are never rewritten: ``messages/golden/<Type>.r<REVISION>.msgpack`` is the sample of
that revision, and today's decoder must read every one of them (schema evolution).
"""

from __future__ import annotations

import argparse
import logging
import json
import pathlib
import sys
from typing import Any

import numpy as np

from footfall.msg import MESSAGE_TYPES, STRUCT_TYPES, TOPICS, WIRE_VERSION
from footfall.msg.spec import field_table

ROOT = pathlib.Path(__file__).resolve().parents[2] / "messages"
TABLE_BEGIN, TABLE_END = "<!-- topics:begin -->", "<!-- topics:end -->"


log = logging.getLogger("footfall.msg.schema")

def _default(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, tuple):
        return list(value)
    return value


def schema_of(cls: type) -> dict[str, Any]:
    """The JSON schema document of one type."""
    is_message = cls in MESSAGE_TYPES
    fields = []
    for row in field_table(cls):
        entry = {"name": row.name, **row.spec.as_schema(), "required": row.required}
        if not row.required:
            entry["default"] = _default(row.default)
        fields.append(entry)
    doc = " ".join((cls.__doc__ or "").split())
    return {
        "type": cls.WIRE_NAME,
        "kind": "message" if is_message else "struct",
        "revision": cls.REVISION,
        "wire_version": WIRE_VERSION,
        "doc": doc,
        "topics": [{"name": t.name, "latched": t.latched} for t in TOPICS.values() if t.type is cls],
        "fields": fields,
    }


def topics_document() -> list[dict[str, Any]]:
    return [{"name": t.name, "type": t.type.WIRE_NAME, "latched": t.latched,
             "publishers": list(t.publishers), "subscribers": list(t.subscribers), "doc": t.doc}
            for t in TOPICS.values()]


def topics_table() -> str:
    rows = ["| topic | type | kind | published by | subscribed by | what |",
            "|---|---|---|---|---|---|"]
    for t in TOPICS.values():
        rows.append(f"| `{t.name}` | [{t.type.WIRE_NAME}]({t.type.WIRE_NAME}.json) | "
                    f"{'latched' if t.latched else 'stream'} | {', '.join(t.publishers)} | "
                    f"{', '.join(t.subscribers)} | {t.doc} |")
    return "\n".join(rows)


def expected_files() -> dict[pathlib.Path, str]:
    """Every generated file of messages/ and its exact text (golden files excluded)."""
    out = {}
    for cls in (*STRUCT_TYPES, *MESSAGE_TYPES):
        out[ROOT / f"{cls.WIRE_NAME}.json"] = json.dumps(schema_of(cls), indent=2) + "\n"
    out[ROOT / "topics.json"] = json.dumps(topics_document(), indent=2) + "\n"
    return out


def golden_path(cls: type) -> pathlib.Path:
    return ROOT / "golden" / f"{cls.WIRE_NAME}.r{cls.REVISION}.msgpack"


def readme_with_table(text: str) -> str:
    start, end = text.index(TABLE_BEGIN) + len(TABLE_BEGIN), text.index(TABLE_END)
    return text[:start] + "\n" + topics_table() + "\n" + text[end:]


def drift() -> list[str]:
    """Human-readable list of what in messages/ differs from the Python types."""
    problems = []
    for path, text in expected_files().items():
        if not path.exists():
            problems.append(f"{path.name} is missing")
        elif path.read_text() != text:
            problems.append(f"{path.name} differs from the Python types")
    readme = ROOT / "README.md"
    if not readme.exists() or TABLE_BEGIN not in readme.read_text():
        problems.append("README.md lacks the topic table markers")
    elif readme_with_table(readme.read_text()) != readme.read_text():
        problems.append("README.md topic table differs from footfall.msg.topics")
    for cls in (*STRUCT_TYPES, *MESSAGE_TYPES):
        if not golden_path(cls).exists():
            problems.append(f"golden/{golden_path(cls).name} is missing")
    known = {f"{c.WIRE_NAME}.json" for c in (*STRUCT_TYPES, *MESSAGE_TYPES)} | {"topics.json"}
    for path in ROOT.glob("*.json"):
        if path.name not in known:
            problems.append(f"{path.name} describes no known type")
    return problems


def write() -> None:
    from footfall.bus.codec import encode, encode_struct
    from footfall.msg.samples import sample

    ROOT.mkdir(exist_ok=True)
    (ROOT / "golden").mkdir(exist_ok=True)
    for path, text in expected_files().items():
        path.write_text(text)
    readme = ROOT / "README.md"
    if readme.exists() and TABLE_BEGIN in readme.read_text():
        readme.write_text(readme_with_table(readme.read_text()))
    for cls in (*STRUCT_TYPES, *MESSAGE_TYPES):
        path = golden_path(cls)
        if not path.exists():   # never rewrite: old bytes must stay readable
            obj = sample(cls)
            path.write_bytes(encode(obj) if cls in MESSAGE_TYPES else encode_struct(obj))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m footfall.msg.schema")
    parser.add_argument("--write", action="store_true", help="(re)write messages/")
    parser.add_argument("--check", action="store_true", help="exit 1 when messages/ has drifted")
    args = parser.parse_args(argv)
    if args.write:
        write()
    problems = drift()
    logging.basicConfig(format="%(message)s")
    for p in problems:
        log.error("messages/: %s", p)
    return 1 if problems and (args.check or args.write) else 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
