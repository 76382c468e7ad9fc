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
          tmp: pathlib.Path, params: tuple[str, ...] = ()) -> dict:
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
                 "--broker-pub", pub, "--broker-sub", sub,
                 *[a for p in params for a in ("--param", p)]], ready_fd=True)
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


def crowd_rounds(pub: str, sub: str, args, tmp: pathlib.Path) -> list[tuple[str, dict]]:
    """launch/crowd.yaml runs on one broker, alternating: alone, with the visualiser (its
    defaults: SCHED_IDLE), with the visualiser at nice 10 only (sched_idle=false); then once
    with Chromium on the page too. Alternating rounds put the machine's drifting load on every
    mode alike; each visualiser starts before its walk and gets the last walk from the broker's
    latched cache, as a late joiner would."""
    from _viz_crowd import crowd_run
    modes = [("crowd alone", None), ("crowd + visualiser", ()),
             ("crowd + visualiser, nice 10 only", ("sched_idle=false",))]
    plan = [m for _ in range(args.rounds) for m in modes]
    if not args.no_browser:
        plan.append(("crowd + visualiser + Chromium", ()))
    runs = []
    for k, (mode, params) in enumerate(plan):
        vis = browser = None
        stats = tmp / f"crowd_vis_{k}.json"
        if params is not None:
            port = free_tcp_port()
            argv = [sys.executable, "-m", "footfall.cli.main", "run", "visualiser", "--log-level",
                    "WARNING", "--param", f"port={port}", "--param", f"stats_out={stats}",
                    "--broker-pub", pub, "--broker-sub", sub]
            for p in params:
                argv += ["--param", p]
            vis = start(argv, ready_fd=True, nice=VIEWER_NICE)
        try:
            if vis is not None and "Chromium" in mode:
                from browser_cdp import Browser
                browser = Browser(tmp / f"crowd-profile-{k}")
                page = browser.open(f"http://127.0.0.1:{port}/")
                page.wait_for("document.querySelector('canvas')", timeout_s=30)
                page.screenshot()
            out = crowd_run(ROOT, pub, sub, vis_pid=vis.pid if vis else None,
                            browser_sid=browser.proc.pid if browser else None,
                            session_cpu=session_cpu_s)
            if vis is not None:
                time.sleep(0.5)   # frames in flight reach the visualiser before it counts (bench only)
        finally:
            if browser is not None:
                browser.close()
            if vis is not None:
                stop(vis)
        if vis is not None:
            out.update(json.loads(stats.read_text()))
        print(f"{mode}: p99 {out.get('gait_late_p99_ms', float('nan')):.1f} ms "
              f"(start {out.get('start_p99_ms', float('nan')):.1f}, steady "
              f"{out.get('steady_p99_ms', float('nan')):.1f}), load {out['load_1min']:.1f}", flush=True)
        runs.append((mode, out))
    return runs


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="3 s phases (smoke)")
    ap.add_argument("--agents", type=int, default=20)
    ap.add_argument("--seconds", type=float, default=6.0)
    ap.add_argument("--no-browser", action="store_true")
    ap.add_argument("--no-crowd", action="store_true", help="skip the launch/crowd.yaml phases")
    ap.add_argument("--rounds", type=int, default=3, help="alternating crowd rounds (alone, "
                    "visualiser, visualiser at nice 10 only)")
    args = ap.parse_args()
    if args.quick:
        args.seconds, args.rounds = 3.0, 1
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
            plain = phase(pub, sub, points, angles, args, viewer=True, tmp=t,
                          params=("sched_idle=false",))
            view = (node if args.no_browser else
                    phase(pub, sub, points, angles, args, viewer=True, browse=True, tmp=t))
            crowd = None
            if (ROOT / "launch" / "crowd.yaml").exists() and not args.no_crowd:
                crowd = crowd_rounds(pub, sub, args, t)
    finally:
        stop(broker)
    load_after = os.getloadavg()[0]
    ok = node["lag_p99_ms"] <= 50.0
    cols = [("bare subscriber", bare), ("visualiser", node),
            ("visualiser, sched_idle=false", plain)]
    if not args.no_browser:
        cols.append(("visualiser + Chromium", view))

    def row(label, key, fmt):
        return f"| {label} | " + " | ".join(fmt.format(c[key]) if key in c else "-" for _, c in cols) + " |"

    md = "\n".join([
        f"{args.agents} agents x {FPS:.0f} fps of real gait frames (a flat walk planned and animated by",
        f"the core, looped) published through a real broker for {args.seconds:g} s per phase, the",
        "phases one after the other in one run; the visualiser draws at 30 Hz, under SCHED_IDLE (its",
        "default) or not (`sched_idle=false`: then it competes with the other jobs on this machine",
        "at normal priority, which is what its lag needs when they load both cores). The last column adds a",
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
        f"(visualiser alone): **{'met' if ok else 'NOT met'}** ({node['lag_p99_ms']:.1f} ms; "
        f"{plain['lag_p99_ms']:.1f} ms with sched_idle=false). "
        f"Publisher rate with the visualiser / with a bare subscriber: "
        f"**{node['fps_per_agent'] / bare['fps_per_agent']:.3f}**"
        + ("" if args.no_browser else
           f" (with Chromium too: {view['fps_per_agent'] / bare['fps_per_agent']:.3f})") + ".",
        "Updates per agent stay at or below the display rate: newer frames replace older ones in",
        "bounded buffers; nothing queues.",
    ])
    if crowd is not None:
        md += "\n\n" + crowd_markdown(crowd, args.rounds) + "\n"
    print(md)
    write_section("viz", "Visualiser under a crowd", md)
    return 0


def crowd_markdown(crowd: list[tuple[str, dict]], rounds: int) -> str:
    from _viz_crowd import medians, summary_rows
    p99 = medians(crowd, "gait_late_p99_ms")
    start99, steady99 = medians(crowd, "start_p99_ms"), medians(crowd, "steady_p99_ms")
    wait, vcpu = medians(crowd, "gait_wait_pct"), medians(crowd, "vis_cpu_pct")
    lag = medians(crowd, "lag_p99_ms")
    lines = [
        "**The crowd launch** (`launch/crowd.yaml`: 20 agents on fig10a, two planner shards, one",
        "gait generator at real time; one whole walk per run, on the same broker), "
        f"{rounds} alternating round(s) of: alone, with the visualiser (its defaults: SCHED_IDLE), with",
        "the visualiser at nice 10 only (`sched_idle=false`); the visualisers run at nice 10 as",
        "launch/demo.yaml starts them. Gait lateness = each frame's header wall time minus its",
        "scheduled stamp, seen by a separate subscriber; \"walk start\" = until 0.5 s after the last",
        "plan message (the planners still planning), \"steady\" = after. \"Waited for CPU\" = the gait",
        "generator's run-queue delay (/proc schedstat) as a share of wall time.",
        "", *summary_rows(crowd), "",
        "Medians over the rounds (ms; CPU in % of one core):", "",
        "| mode | lateness p99 | p99 at start | p99 steady | gait waited for CPU (%) | visualiser CPU (%) | visualiser lag p99 |",
        "|---|---|---|---|---|---|---|",
    ]
    for mode in p99:
        def g(d):
            return f"{d[mode]:.1f}" if mode in d else "-"
        lines.append(f"| {mode} | {g(p99)} | {g(start99)} | {g(steady99)} | {g(wait)} | {g(vcpu)} | {g(lag)} |")
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
