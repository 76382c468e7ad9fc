"""Write one benchmark's section of docs/benchmarks.md, with the machine it ran on.

Each benchmark owns the text between ``<!-- bench:NAME -->`` and ``<!-- /bench:NAME -->``; the
other sections are kept as they are, so benchmarks can run one at a time.
"""

from __future__ import annotations

import datetime as _dt
import os
import pathlib
import platform
import re

DOC = pathlib.Path(__file__).resolve().parents[1] / "docs" / "benchmarks.md"
HEADER = """# Benchmarks

Written by `make bench` (each `bench/*.py` rewrites its own section). Figures are medians and
ratios measured side by side in one run on the machine named in each section; they are not
asserted by tests.
"""


def machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        for line in pathlib.Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:   # a shared machine's load inflates wall-clock figures: say how loaded it was
        load = ", load average %.1f when written" % os.getloadavg()[0]
    except OSError:
        load = ""
    return (f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}, "
            f"{platform.system()} {platform.release()}{load}")


def write_section(name: str, title: str, body_md: str) -> pathlib.Path:
    """Replace (or append) section ``name`` of docs/benchmarks.md."""
    DOC.parent.mkdir(parents=True, exist_ok=True)
    text = DOC.read_text() if DOC.exists() else HEADER
    stamp = _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    block = (f"<!-- bench:{name} -->\n## {title}\n\n_Run {stamp} on {machine()}._\n\n"
             f"{body_md.strip()}\n<!-- /bench:{name} -->")
    pattern = re.compile(rf"<!-- bench:{re.escape(name)} -->.*?<!-- /bench:{re.escape(name)} -->", re.S)
    text = pattern.sub(lambda _: block, text) if pattern.search(text) else text.rstrip() + "\n\n" + block + "\n"
    DOC.write_text(text)
    return DOC
