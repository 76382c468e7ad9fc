"""bench/viz.py's crowd part: launch/crowd.yaml alone and with the visualiser, alternated.

Per run (one whole walk of 20 agents on one broker) a separate subscriber records each gait
frame's lateness (header wall time minus its scheduled stamp) and when the plans came, and
/proc gives the CPU time of the visualiser and of the gait generator, and how long the gait
generator waited runnable on the run queue (/proc/PID/schedstat field 2): the direct measure
of another process taking its CPU. Late frames are split into the walk's start (until the last
plan message + 0.5 s: the planners still planning 20 walks) and the steady stream after it.
"""

from __future__ import annotations

import os
import pathlib
import re
import subprocess
import threading
import time

import numpy as np

from footfall.bus.client import Bus
from footfall.bus.codec import decode, peek_header
from footfall.msg import DiagnosticMsg

START_MARGIN_S = 0.5     # the start window ends this long after the last plan message
LATE_RE = re.compile(r"(\d+) late frames")


def proc_cpu_s(pid: int) -> float:
    """User + system CPU seconds of a process (all its threads), 0.0 once it is gone."""
    try:
        fields = pathlib.Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return 0.0
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def run_delay_s(pid: int) -> float:
    """Seconds the process's main thread spent runnable but waiting for a CPU."""
    try:
        return int(pathlib.Path(f"/proc/{pid}/schedstat").read_text().split()[1]) / 1e9
    except OSError:
        return 0.0


def node_pid(launcher_pid: int, name: str, timeout_s: float = 30.0) -> int | None:
    """The pid of the launched node ``--name NAME`` (a child of the launcher), or None."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        for d in pathlib.Path("/proc").glob("[0-9]*"):
            try:
                if int((d / "stat").read_text().rsplit(")", 1)[1].split()[1]) != launcher_pid:
                    continue
                argv = (d / "cmdline").read_bytes().split(b"\0")
            except (OSError, ValueError):
                continue
            if b"--name" in argv and argv[argv.index(b"--name") + 1] == name.encode():
                return int(d.name)
        time.sleep(0.005)   # polling /proc for a child that is being spawned (bench only)
    return None


class GaitWatch:
    """A subscriber thread: every gait frame's lateness and arrival, plan arrivals, and the gait
    generator's own count of late frames (its ``done`` diagnostics)."""

    def __init__(self, pub: str, sub: str) -> None:
        self.frames: list[tuple[float, float]] = []     # (arrival monotonic s, lateness ms)
        self.plans: list[float] = []
        self.agents: set[str] = set()
        self.own_late = 0
        self._stop = threading.Event()
        self._ready = threading.Event()
        self._thread = threading.Thread(target=self._run, args=(pub, sub), daemon=True)
        self._thread.start()
        if not self._ready.wait(15):
            raise RuntimeError("gait/frames watcher not ready")

    def _run(self, pub: str, sub: str) -> None:
        bus = Bus(pub_addr=pub, sub_addr=sub)
        try:
            for topic in ("gait/frames", "planner/footsteps", "diagnostics"):
                bus.subscribe(topic)
            bus.wait_ready(10)
            self._ready.set()
            while not self._stop.is_set():
                raw = bus.recv_raw(0.05)
                if raw is None or raw.replay:
                    continue
                now = time.monotonic()
                if raw.topic == "gait/frames":
                    h = peek_header(raw.payload)
                    self.frames.append((now, (h.wall_ns - h.stamp_ns) / 1e6))
                    self.agents.add(h.agent)
                elif raw.topic == "planner/footsteps":
                    self.plans.append(now)
                else:
                    m = LATE_RE.search(decode(raw.payload, DiagnosticMsg).reason)
                    self.own_late += int(m.group(1)) if m else 0
        finally:
            bus.close()

    def stop(self) -> dict:
        self._stop.set()
        self._thread.join(10)
        if not self.frames:
            return {"gait_frames": 0, "gait_agents": 0}
        t = np.array([f[0] for f in self.frames])
        late = np.array([f[1] for f in self.frames])
        start_end = (max(self.plans) if self.plans else t[0]) + START_MARGIN_S
        start, steady = late[t < start_end], late[t >= start_end]

        def p(x, q):
            return float(np.percentile(x, q)) if len(x) else float("nan")
        return {"gait_frames": len(late), "gait_agents": len(self.agents),
                "gait_late_p50_ms": p(late, 50), "gait_late_p99_ms": p(late, 99),
                "start_p99_ms": p(start, 99), "steady_p99_ms": p(steady, 99),
                "start_frames": int(len(start)), "gait_own_late": self.own_late,
                "walk_s": float(t[-1] - t[0])}


def crowd_run(root: pathlib.Path, pub: str, sub: str, *, vis_pid: int | None = None,
              browser_sid: int | None = None, session_cpu=None) -> dict:
    """One whole walk of launch/crowd.yaml on the broker (pub, sub), measured."""
    from footfall.launch.testing import LaunchRun
    out: dict = {}
    watch = GaitWatch(pub, sub)
    try:
        w0 = time.monotonic()
        v0 = proc_cpu_s(vis_pid) if vis_pid else 0.0
        b0 = session_cpu(browser_sid) if browser_sid else 0.0
        run = LaunchRun(str(root / "launch" / "crowd.yaml"), "--no-broker", "--broker-pub", pub,
                        "--broker-sub", sub, "--exit-when-done", cwd=str(root))
        gait = None
        try:
            gait = node_pid(run.proc.pid, "gait_generator")
            g0 = (proc_cpu_s(gait), run_delay_s(gait)) if gait else (0.0, 0.0)
            gw0 = time.monotonic()
            g1 = g0
            while run.proc.poll() is None and gait:   # last reading before the node exits
                g1 = (proc_cpu_s(gait), run_delay_s(gait)) if os.path.exists(f"/proc/{gait}") else g1
                try:
                    out["launch_exit"] = run.wait(timeout_s=0.05)
                except subprocess.TimeoutExpired:
                    if time.monotonic() - w0 > 180:
                        raise
            out["launch_exit"] = run.wait(timeout_s=180)
            gspan = time.monotonic() - gw0
            if gait:
                out["gait_cpu_pct"] = 100.0 * (g1[0] - g0[0]) / gspan
                out["gait_wait_pct"] = 100.0 * (g1[1] - g0[1]) / gspan
        finally:
            run.close()
        span = time.monotonic() - w0
        if vis_pid:
            out["vis_cpu_pct"] = 100.0 * (proc_cpu_s(vis_pid) - v0) / span
        if browser_sid:
            out["browser_cpu_pct"] = 100.0 * (session_cpu(browser_sid) - b0) / span
    finally:
        out.update(watch.stop())
    out["load_1min"] = os.getloadavg()[0]
    return out


def summary_rows(runs: list[tuple[str, dict]]) -> list[str]:
    """Markdown table rows, one per run, in the order they ran."""
    def f(c, k, fmt="{:.1f}"):
        return fmt.format(c[k]) if k in c and c[k] == c[k] else "-"
    rows = ["| run | mode | gait lateness p50 / p99 (ms) | p99 at walk start / steady (ms) | "
            "gait's own late frames | gait waited for CPU (% of wall) | gait CPU (%) | "
            "visualiser CPU (%) | Chromium CPU (%) | load (1 min) | exit |",
            "|---" * 11 + "|"]
    for i, (mode, c) in enumerate(runs, 1):
        rows.append(f"| {i} | {mode} | {f(c, 'gait_late_p50_ms')} / {f(c, 'gait_late_p99_ms')} | "
                    f"{f(c, 'start_p99_ms')} / {f(c, 'steady_p99_ms')} | {c.get('gait_own_late', '-')} | "
                    f"{f(c, 'gait_wait_pct')} | {f(c, 'gait_cpu_pct')} | {f(c, 'vis_cpu_pct')} | "
                    f"{f(c, 'browser_cpu_pct', '{:.0f}')} | {c['load_1min']:.1f} | {c.get('launch_exit', '-')} |")
    return rows


def medians(runs: list[tuple[str, dict]], key: str) -> dict[str, float]:
    by: dict[str, list[float]] = {}
    for mode, c in runs:
        if key in c:
            by.setdefault(mode, []).append(c[key])
    return {m: float(np.median(v)) for m, v in by.items()}

