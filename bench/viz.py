"""Benchmark: the visualiser under a crowd of 20 agents streaming gait/frames at 60 fps.

Through a real broker, with a real headless Chromium connected to the page:
- the visualiser's CPU share (its process, all threads; % of one core) and its message lag
  (receive wall time minus the header's wall time), p50 / p99 (bar: p99 <= 50 ms);
- the publisher not slowed by the viewer: the same 20 x 60 fps publisher is run twice side by
  side in one run, once with a bare draining subscriber and once with the visualiser (+ browser),
  and its achieved rate and tick lateness are compared.

    .venv/bin/python bench/viz.py [--quick] [--agents 20] [--seconds 6] [--no-browser] [--no-crowd]
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import select
import signal
import subprocess
import sys
import tempfile
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests" / "browser"))

from bench._report import write_section  # noqa: E402
from footfall.bus.client import Bus  # noqa: E402
from footfall.launch.testing import free_broker, free_tcp_port  # noqa: E402
from footfall.msg import Header, JointFrameMsg  # noqa: E402

FPS = 60.0
VIEWER_NICE = 10   # the crowd phases run the visualiser as launch/demo.yaml does (nice: 10)
DRAIN_SCRIPT = """
import signal, sys
from footfall.bus.client import Bus
bus = Bus(pub_addr=sys.argv[1], sub_addr=sys.argv[2]); bus.subscribe('gait/frames')
bus.wait_ready(10); print('ready', flush=True)
stop = []; signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
n = 0
while not stop:
    if bus.recv_raw(0.05) is not None: n += 1
print(n, flush=True)
"""


def start(argv: list[str], *, ready_fd: bool, nice: int = 0) -> subprocess.Popen:
    """A child that signals readiness on FOOTFALL_READY_FD (or prints 'ready'), at ``nice``."""
    if not ready_fd:
        proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
        line = proc.stdout.readline()
        if not line.startswith("ready"):
            raise RuntimeError(f"{argv[:4]} did not start")
        return proc
    r, w = os.pipe()
    proc = subprocess.Popen(argv, env=dict(os.environ, FOOTFALL_READY_FD=str(w)), pass_fds=(w,),
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            preexec_fn=(lambda: os.nice(nice)) if nice else None)
    os.close(w)
    ok, _, _ = select.select([r], [], [], 60)
    if not ok or not os.read(r, 16).startswith(b"ready"):
        proc.kill()
        raise RuntimeError(f"{argv[:6]} not ready")
    os.close(r)
    return proc


def stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
    try:
        proc.wait(timeout=20)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


def cpu_s(pid: int) -> float:
    fields = pathlib.Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def session_cpu_s(sid: int) -> float:
    """CPU seconds of every process in session ``sid`` (Chromium and its GPU/renderer children)."""
    total = 0.0
    for stat in pathlib.Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[3]) == sid:
            total += (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    return total


def crowd_frames(agents: int) -> tuple[np.ndarray, np.ndarray]:
    """A real walk (flat, planned and animated by the core) as wire points, offset per agent:
    (frames, 11, 3) points in wire order and (frames, 7) angles."""
    from footfall.core.body import Body
    from footfall.core.gait import generate_frames
    from footfall.core.plan import PlannerConfig
    from footfall.core.walk import place_on_path, plan_walk
    from footfall.msg import POINT_NAMES
    from footfall.terrain.spec import load_terrain
    from footfall.viz.geometry import POINTS
    spec, body = load_terrain("flat"), Body()
    plan = place_on_path(plan_walk(spec.profile, body, PlannerConfig(), start_s_m=spec.start_s_m,
                                   goal_s_m=spec.goal_s_m), spec.path, hip_width_m=body.hip_width_m)
    frames = generate_frames(plan, spec.profile, spec.path, body)
    view_to_wire = np.array([POINTS.index(n) for n in POINT_NAMES])
    return frames.positions_m[:, view_to_wire], frames.angles_rad


def publish_crowd(pub: str, sub: str, points: np.ndarray, angles: np.ndarray, *, agents: int,
                  seconds: float) -> dict[str, float]:
    """20 agents x 60 fps on a deadline schedule; returns achieved rate and lateness."""
    bus = Bus(pub_addr=pub, sub_addr=sub)
    period_ns = int(1e9 / FPS)
    n_frames = len(points)
    seq = 0
    late_ms, busy_ms = [], []
    t_start = time.monotonic_ns()
    next_ns = t_start
    end_ns = t_start + int(seconds * 1e9)
    ticks = 0
    try:
        while next_ns < end_ns:
            now = time.monotonic_ns()
            if now < next_ns:
                time.sleep((next_ns - now) / 1e9)   # the publisher's own pacing, not a sync
                now = time.monotonic_ns()
            late_ms.append((now - next_ns) / 1e6)
            k = ticks % n_frames
            wall = time.time_ns()
            for a in range(agents):
                pts = points[k].copy()
                pts[:, 1] += 1.0 * a            # side by side, 1 m apart
                msg = JointFrameMsg(t_s=k / FPS, step_index=0, phase="T1", support="double",
                                    pelvis_position_m=pts[10], pelvis_rpy_rad=np.zeros(3),
                                    joint_angles_rad=angles[k], points_m=pts)
                bus.publish("gait/frames", msg, header=Header(seq=seq, stamp_ns=wall + a,
                                                              wall_ns=time.time_ns(), agent=f"c{a}"))
                seq += 1
            busy_ms.append((time.monotonic_ns() - now) / 1e6)
            ticks += 1
            next_ns += period_ns
    finally:
        bus.close()
    elapsed = (time.monotonic_ns() - t_start) / 1e9
    return {"fps_per_agent": ticks / elapsed, "late_p99_ms": float(np.percentile(late_ms, 99)),
            "busy_median_ms": float(np.median(busy_ms)), "messages": seq}


def phase(pub, sub, points, angles, args, *, viewer: bool, browse: bool = False,
          tmp: pathlib.Path) -> dict:
    py = sys.executable
    out: dict = {}
    if not viewer:
        drain = start([py, "-c", DRAIN_SCRIPT, pub, sub], ready_fd=False)
        try:
            out.update(publish_crowd(pub, sub, points, angles, agents=args.agents, seconds=args.seconds))
        finally:
            stop(drain)
        return out
    port = free_tcp_port()
    stats = tmp / "vis.json"
    vis = start([py, "-m", "footfall.cli.main", "run", "visualiser", "--log-level", "WARNING",
                 "--param", f"port={port}", "--param", f"stats_out={stats}",
                 "--broker-pub", pub, "--broker-sub", sub], ready_fd=True)
    browser = None
    try:
        if browse:
            from browser_cdp import Browser
            browser = Browser(tmp / "profile")
            page = browser.open(f"http://127.0.0.1:{port}/")
            # measure once the page is up and connected, not its first load
            page.wait_for("document.querySelector('canvas')", timeout_s=30)
            page.screenshot()
        c0, w0 = cpu_s(vis.pid), time.monotonic()
        out.update(publish_crowd(pub, sub, points, angles, agents=args.agents, seconds=args.seconds))
        out["vis_cpu_pct"] = 100.0 * (cpu_s(vis.pid) - c0) / (time.monotonic() - w0)
        # Let the frames still in flight (broker, sockets) arrive before the count is taken at
        # stop; a benchmark's pause, not a synchronisation in a test.
        time.sleep(0.5)
    finally:
        if browser is not None:
            browser.close()
        stop(vis)
    out.update(json.loads(stats.read_text()))
    out["updates_per_agent_s"] = out.get("updates_sent", 0) / args.seconds / args.agents
    return out


class GaitWatch:
    """A subscriber thread on gait/frames: the gait generator's own lateness per frame (header
    wall time minus its scheduled stamp) and the frames per agent."""

    def __init__(self, pub: str, sub: str) -> None:
        import threading
        self.late_ms: list[float] = []
        self.agents: dict[str, int] = {}
        self._stop = threading.Event()
        self._ready = threading.Event()
        self._thread = threading.Thread(target=self._run, args=(pub, sub), daemon=True)
        self._thread.start()
        if not self._ready.wait(15):
            raise RuntimeError("gait/frames watcher not ready")

    def _run(self, pub: str, sub: str) -> None:
        bus = Bus(pub_addr=pub, sub_addr=sub)
        try:
            bus.subscribe("gait/frames", JointFrameMsg)
            bus.wait_ready(10)
            self._ready.set()
            while not self._stop.is_set():
                raw = bus.recv_raw(0.05)
                if raw is None:
                    continue
                from footfall.bus.codec import peek_header
                h = peek_header(raw.payload)
                self.late_ms.append((h.wall_ns - h.stamp_ns) / 1e6)
                self.agents[h.agent] = self.agents.get(h.agent, 0) + 1
        finally:
            bus.close()

    def stop(self) -> dict:
        self._stop.set()
        self._thread.join(10)
        lat = np.array(self.late_ms) if self.late_ms else np.array([np.nan])
        return {"gait_frames": len(self.late_ms), "gait_agents": len(self.agents),
                "gait_late_p50_ms": float(np.percentile(lat, 50)),
                "gait_late_p99_ms": float(np.percentile(lat, 99))}


def crowd_phase(pub: str, sub: str, args, *, viewer: bool, browse: bool = False,
                tmp: pathlib.Path) -> dict:
    """launch/crowd.yaml (20 agents, two planner shards, one gait generator) on our broker,
    one whole walk, optionally with the visualiser and a browser on its page."""
    from footfall.launch.testing import LaunchRun
    out: dict = {}
    vis = browser = None
    stats = tmp / "crowd_vis.json"
    if viewer:
        port = free_tcp_port()
        vis = start([sys.executable, "-m", "footfall.cli.main", "run", "visualiser", "--log-level",
                     "WARNING", "--param", f"port={port}", "--param", f"stats_out={stats}",
                     "--broker-pub", pub, "--broker-sub", sub], ready_fd=True, nice=VIEWER_NICE)
        if browse:
            from browser_cdp import Browser
            browser = Browser(tmp / f"crowd-profile-{time.monotonic_ns()}")
            page = browser.open(f"http://127.0.0.1:{port}/")
            page.wait_for("document.querySelector('canvas')", timeout_s=30)
            page.screenshot()
    watch = GaitWatch(pub, sub)
    try:
        c0, w0 = (cpu_s(vis.pid), time.monotonic()) if vis else (0.0, time.monotonic())
        b0 = session_cpu_s(browser.proc.pid) if browser else 0.0
        run = LaunchRun(str(ROOT / "launch" / "crowd.yaml"), "--no-broker", "--broker-pub", pub,
                        "--broker-sub", sub, "--exit-when-done", cwd=str(ROOT))
        try:
            out["launch_exit"] = run.wait(timeout_s=180)
        finally:
            run.close()
        if browser:
            out["browser_cpu_pct"] = 100.0 * (session_cpu_s(browser.proc.pid) - b0) / (time.monotonic() - w0)
        if vis:
            out["vis_cpu_pct"] = 100.0 * (cpu_s(vis.pid) - c0) / (time.monotonic() - w0)
            time.sleep(0.5)   # frames in flight reach the visualiser before it counts (bench only)
    finally:
        out.update(watch.stop())
        if browser is not None:
            browser.close()
        if vis is not None:
            stop(vis)
    if viewer:
        out.update(json.loads(stats.read_text()))
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="3 s phases (smoke)")
    ap.add_argument("--agents", type=int, default=20)
    ap.add_argument("--seconds", type=float, default=6.0)
    ap.add_argument("--no-browser", action="store_true")
    ap.add_argument("--no-crowd", action="store_true", help="skip the launch/crowd.yaml phases")
    args = ap.parse_args()
    if args.quick:
        args.seconds = 3.0
    points, angles = crowd_frames(args.agents)
    load_before = os.getloadavg()[0]
    pub, sub = free_broker()
    broker = start([sys.executable, "-m", "footfall.cli.main", "broker", "--log-level", "WARNING",
                    "--pub-bind", pub, "--sub-bind", sub], ready_fd=True)
    try:
        with tempfile.TemporaryDirectory() as tmp:
            t = pathlib.Path(tmp)
            bare = phase(pub, sub, points, angles, args, viewer=False, tmp=t)
            node = phase(pub, sub, points, angles, args, viewer=True, tmp=t)
            view = (node if args.no_browser else
                    phase(pub, sub, points, angles, args, viewer=True, browse=True, tmp=t))
            crowd = None
            if (ROOT / "launch" / "crowd.yaml").exists() and not args.no_crowd:
                crowd = [("crowd alone", crowd_phase(pub, sub, args, viewer=False, tmp=t)),
                         ("crowd + visualiser", crowd_phase(pub, sub, args, viewer=True, tmp=t))]
                if not args.no_browser:
                    crowd.append(("crowd + visualiser + Chromium",
                                  crowd_phase(pub, sub, args, viewer=True, browse=True, tmp=t)))
    finally:
        stop(broker)
    load_after = os.getloadavg()[0]
    ok = node["lag_p99_ms"] <= 50.0
    cols = [("bare subscriber", bare), ("visualiser", node)]
    if not args.no_browser:
        cols.append(("visualiser + Chromium", view))

    def row(label, key, fmt):
        return f"| {label} | " + " | ".join(fmt.format(c[key]) if key in c else "-" for _, c in cols) + " |"

    md = "\n".join([
        f"{args.agents} agents x {FPS:.0f} fps of real gait frames (a flat walk planned and animated by",
        f"the core, looped) published through a real broker for {args.seconds:g} s per phase, the",
        "phases one after the other in one run; the visualiser draws at 30 Hz. The last column adds a",
        "headless Chromium on the page: its software WebGL (swiftshader) rendering competes for the",
        "same 2 cores, which a browser on a GPU would not. Machine load average (1 min) at the",
        f"start / end: {load_before:.1f} / {load_after:.1f} (other jobs share these 2 cores).",
        "",
        "| | " + " | ".join(name for name, _ in cols) + " |",
        "|---" * (len(cols) + 1) + "|",
        row("publisher rate per agent (fps)", "fps_per_agent", "{:.1f}"),
        row("publisher tick lateness p99 (ms)", "late_p99_ms", "{:.2f}"),
        row("publisher busy per tick, median (ms)", "busy_median_ms", "{:.2f}"),
        row("visualiser CPU (% of one core)", "vis_cpu_pct", "{:.0f}"),
        row("lag p50 (ms)", "lag_p50_ms", "{:.2f}"),
        row("lag p99 (ms)", "lag_p99_ms", "{:.2f}"),
        row("lag max (ms)", "lag_max_ms", "{:.1f}"),
        row("frames published", "messages", "{:d}"),
        row("frames received", "frames", "{:d}"),
        row("skeleton updates per agent per s", "updates_per_agent_s", "{:.1f}"),
        "",
        f"Lag = receive wall time in the visualiser minus the header's wall time. Bar p99 <= 50 ms "
        f"(visualiser alone): **{'met' if ok else 'NOT met'}** ({node['lag_p99_ms']:.1f} ms). "
        f"Publisher rate with the visualiser / with a bare subscriber: "
        f"**{node['fps_per_agent'] / bare['fps_per_agent']:.3f}**"
        + ("" if args.no_browser else
           f" (with Chromium too: {view['fps_per_agent'] / bare['fps_per_agent']:.3f})") + ".",
        "Updates per agent stay at or below the display rate: newer frames replace older ones in",
        "bounded buffers; nothing queues.",
    ])
    if crowd is not None:
        def crow(label, fmt):
            return f"| {label} | " + " | ".join(fmt(c) for _, c in crowd) + " |"

        def opt(key, f):
            return lambda c: f.format(c[key]) if key in c else "-"
        md += "\n".join([
            "", "",
            "**The crowd launch** (`launch/crowd.yaml`: 20 agents on fig10a, two planner shards, one",
            "gait generator at real time; one whole walk per run, on the same broker). Gait lateness =",
            "each frame's header wall time minus its scheduled stamp, seen by a separate subscriber: a",
            "gait generator slowed by the viewer would show here. The visualiser runs at nice 10, as",
            "launch/demo.yaml starts it; Chromium runs at normal priority.",
            "",
            "| | " + " | ".join(name for name, _ in crowd) + " |",
            "|---" * (len(crowd) + 1) + "|",
            crow("gait frames seen (agents)", lambda c: f"{c['gait_frames']} ({c['gait_agents']})"),
            crow("gait lateness p50 / p99 (ms)",
                 lambda c: f"{c['gait_late_p50_ms']:.2f} / {c['gait_late_p99_ms']:.2f}"),
            crow("visualiser CPU (% of one core)", opt("vis_cpu_pct", "{:.0f}")),
            crow("Chromium CPU, all its processes (%)", opt("browser_cpu_pct", "{:.0f}")),
            crow("visualiser lag p50 / p99 (ms)", lambda c: f"{c['lag_p50_ms']:.2f} / {c['lag_p99_ms']:.2f}"
                 if "lag_p50_ms" in c else "-"),
            crow("frames the visualiser received", opt("frames", "{}")),
            crow("launch exit code", opt("launch_exit", "{}")),
        ]) + "\n"
    print(md)
    write_section("viz", "Visualiser under a crowd", md)
    return 0


if __name__ == "__main__":
    sys.exit(main())
