"""Pipeline benchmark: path request -> first joint frame latency, agents one planner keeps
walking, RSS per node.  Real processes through `footfall launch`, loopback TCP.

    .venv/bin/python bench/pipeline.py [--quick]

1. Latency: a subscriber sends a nav/path for a new agent (a straight path beside the
   scenario's, so the terrain node ray-casts it) and times until that agent's first gait/frames
   message arrives; p50/p99 over 200 requests, each once the previous walk was streamed (an
   idle pipeline; bar: p99 <= 20 ms); once with one path repeated, once with a new ground
   profile per request; median time per hop from header stamps and the nodes' own figures.
2. Planner capacity: one footstep_planner process gets N ground profiles at once; steps planned
   per second of wall time / 2 steps/s per walking agent = agents it keeps walking in real time
   (bar: >= 500), with the planner's CPU time per step.  All agents on one profile (they share
   its step model), and each on its own.  Planner settings are the defaults (bfp, n = 4, 13 levels).
3. RSS of every node, from /proc/<pid>/status (pids from their heartbeats).
"""

from __future__ import annotations

import argparse
import os
import pathlib
import re
import statistics
import sys
import tempfile
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "bench"))
sys.path.insert(0, str(ROOT))

from _report import write_section  # noqa: E402

from footfall.bus.client import Bus  # noqa: E402
from footfall.launch.testing import LaunchRun, free_broker  # noqa: E402
from footfall.msg import FootstepPlanMsg, GroundProfileMsg, HeartbeatMsg, Header, PathRequestMsg  # noqa: E402


def rss_mb(pid: int) -> float:
    try:
        for line in pathlib.Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return float("nan")


def node_pids(bus: Bus, names: set[str], timeout_s: float = 5.0) -> dict[str, int]:
    pids: dict[str, int] = {}
    deadline = time.monotonic() + timeout_s
    while set(pids) < names and time.monotonic() < deadline:
        m = bus.recv(timeout_s=0.5)
        if m is not None and m.topic == "heartbeat":
            pids[m.msg.node] = m.msg.pid
    return pids


def cpu_s(pid: int) -> float:
    """User + system CPU seconds of a process so far (from /proc/<pid>/stat), NaN if gone."""
    try:
        fields = pathlib.Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError):
        return float("nan")


FIRST_MS = re.compile(r"first frame ([0-9.]+) ms after its plan")


def wait_warm(run: LaunchRun, names: set[str], timeout_s: float = 900.0) -> None:
    """Wait until each of ``names`` (planner, gait) has logged its warm-up walk: the nodes warm
    up right after readiness (nodes/warm_up.py), and a figure timed from readiness would count it.
    With a cold numba cache (a fresh checkout) that is the compile: minutes on a loaded machine."""
    deadline = time.monotonic() + timeout_s
    while not all(any(f"{n} warmed up" in line for line in list(run.lines)) for n in names):
        run.wait_for(r"warmed up", timeout_s=max(0.1, deadline - time.monotonic()))


def latency(n: int, *, fresh_profiles: bool) -> tuple[list[float], dict[str, float], dict[str, float]]:
    """Request -> first frame latencies (ms), RSS per node (MB), median ms per hop.

    ``fresh_profiles``: every request a path of another length, so no two requests share a
    ground profile (the planner's per-profile step model starts cold each time); otherwise the
    same 3 m path every time (the planner's step model of that profile is warm after the first)."""
    pub, sub = free_broker()
    with LaunchRun("launch/headless.yaml", "terrain:=flat", "agents:=0", "rate:=0",
                   "--broker-pub", pub, "--broker-sub", sub, cwd=str(ROOT)) as run:
        run.wait_for(r"\[launch\] \d+ processes ready", timeout_s=120)
        wait_warm(run, {"planner", "gait"})
        with Bus(pub_addr=pub, sub_addr=sub) as bus:
            bus.subscribe("gait/frames")
            bus.subscribe("terrain/profile")
            bus.subscribe("planner/footsteps")
            bus.subscribe("diagnostics")
            bus.subscribe("heartbeat", HeartbeatMsg)
            bus.wait_ready(10)
            pids = node_pids(bus, {"terrain", "footstep_planner", "gait_generator"})
            out = []
            hops: dict[str, list[float]] = {k: [] for k in ("terrain", "planner", "planning", "gait", "gait_node",
                                                            "to_subscriber")}
            for i in range(n + 3):                       # the first 3 warm the caches, not counted
                agent = f"lat{i}"
                length_m = 3.0 + (0.011 * i if fresh_profiles else 0.0)
                xy = np.array([[0.0, 0.2], [length_m, 0.2]])
                t0 = time.perf_counter()
                now = time.time_ns()
                bus.publish("nav/path", PathRequestMsg(waypoints_xy=xy, request_id=i + 1),
                            header=Header(agent=agent, stamp_ns=now, wall_ns=now))
                seen: dict[str, int] = {}
                first_plan = None
                while True:
                    raw = bus.recv_raw(10.0)
                    if raw is None:
                        raise SystemExit(f"no frame for {agent} within 10 s")
                    if raw.topic in ("heartbeat",):
                        continue
                    got = bus.decode(raw)
                    head = got.header
                    if head.agent != agent:
                        continue
                    seen.setdefault(raw.topic, head.wall_ns)
                    if raw.topic == "planner/footsteps" and first_plan is None:
                        first_plan = got
                    if raw.topic == "gait/frames":
                        break
                latency_ms = (time.perf_counter() - t0) * 1e3
                arrived_ns = time.time_ns()
                gait_ms = float("nan")
                while True:            # an idle pipeline for the next request: wait for this walk's end
                    raw = bus.recv_raw(10.0)
                    if raw is None:
                        raise SystemExit(f"the walk of {agent} did not end within 10 s")
                    if raw.topic == "diagnostics":
                        d = bus.decode(raw)
                        if d.header.agent == agent and d.field == "done":
                            m = FIRST_MS.search(d.reason)
                            gait_ms = float(m.group(1)) if m else float("nan")
                            break
                if i >= 3:
                    out.append(latency_ms)
                    if {"terrain/profile", "planner/footsteps"} <= set(seen):
                        hops["terrain"].append((seen["terrain/profile"] - now) / 1e6)
                        hops["planner"].append((seen["planner/footsteps"] - seen["terrain/profile"]) / 1e6)
                        hops["planning"].append(float(first_plan.planning_ms[0]))
                        hops["gait"].append((seen["gait/frames"] - seen["planner/footsteps"]) / 1e6)
                        hops["gait_node"].append(gait_ms)
                        hops["to_subscriber"].append((arrived_ns - seen["gait/frames"]) / 1e6)
            rss = {name: rss_mb(pid) for name, pid in pids.items()}
        run.terminate()
        run.wait(30)
    return out, rss, {k: statistics.median(v) if v else float("nan") for k, v in hops.items()}


def planner_capacity(agents: int, *, shared_profile: bool) -> tuple[float, int, float, float]:
    """(steps planned per second, steps, seconds, planner CPU ms per step) for ``agents``
    profiles sent at once: all the flat scenario's (``shared_profile``), or each a flat ground
    of another length (no two agents share a step model)."""
    from footfall.terrain.spec import load_terrain

    spec = load_terrain("flat")
    pub, sub = free_broker()
    with tempfile.TemporaryDirectory() as tmp:
        f = pathlib.Path(tmp) / "planner.yaml"
        f.write_text("external: [terrain/profile, gait/progress]\n"
                     "nodes:\n  - {name: footstep_planner, node: footstep_planner, params: {update_period_s: 1.0}}\n")
        with LaunchRun(str(f), "--broker-pub", pub, "--broker-sub", sub, cwd=str(ROOT)) as run:
            run.wait_for(r"\[launch\] \d+ processes ready", timeout_s=120)
            wait_warm(run, {"planner"})
            with Bus(pub_addr=pub, sub_addr=sub) as bus:
                bus.subscribe("planner/footsteps", FootstepPlanMsg)
                bus.subscribe("heartbeat", HeartbeatMsg)
                bus.wait_ready(10)
                pid = node_pids(bus, {"footstep_planner"}).get("footstep_planner", -1)
                msgs = []
                for i in range(agents):
                    vertices = spec.profile.vertices_sz.copy()
                    if not shared_profile:
                        vertices[-1, 0] += 0.001 * (i + 1)     # another ground profile, the same walk
                    msgs.append(GroundProfileMsg(vertices_sz=np.ascontiguousarray(vertices),
                                                 waypoints_xy=np.ascontiguousarray(spec.path.waypoints_xy),
                                                 start_s_m=spec.start_s_m, goal_s_m=spec.goal_s_m, terrain="flat"))
                cpu0 = cpu_s(pid)
                t0 = time.perf_counter()
                for i, msg in enumerate(msgs):
                    now = time.time_ns()
                    bus.publish("terrain/profile", msg, header=Header(agent=f"cap{i}", stamp_ns=now, wall_ns=now,
                                                                       latched=True))
                done, steps = set(), 0
                while len(done) < agents:
                    m = bus.recv(timeout_s=120)
                    if m is None:
                        raise SystemExit(f"planner answered {len(done)} of {agents} agents")
                    if m.topic != "planner/footsteps":
                        continue
                    if m.msg.status != "planning" and m.msg.header.agent not in done:
                        done.add(m.msg.header.agent)
                        steps += len(m.msg.steps)
                elapsed = time.perf_counter() - t0
                cpu_ms_per_step = (cpu_s(pid) - cpu0) * 1e3 / max(1, steps)
            run.terminate()
            run.wait(30)
    return steps / elapsed, steps, elapsed, cpu_ms_per_step


def _latency_rows(runs: dict[str, tuple[list[float], dict, dict]]) -> str:
    rows = ["| requests | p50 | p99 | max | bar p99 <= 20 ms |", "|---|---|---|---|---|"]
    for label, (lat, _, _) in runs.items():
        p99 = float(np.percentile(lat, 99))
        rows.append(f"| {label} | {statistics.median(lat):.1f} ms | {p99:.1f} ms | {max(lat):.1f} ms | "
                    f"{'met' if p99 <= 20 else 'NOT met'} |")
    rows += ["", "| median per hop (ms) | " + " | ".join(runs) + " |", "|---|" + "---|" * len(runs)]
    names = {"terrain": "request -> terrain/profile (ray cast)",
             "planner": "-> first planner/footsteps", "planning": "... of which the first planning call",
             "gait": "-> first gait/frames", "gait_node": "... of which the gait node's work",
             "to_subscriber": "-> at the subscriber"}
    for key, text in names.items():
        rows.append(f"| {text} | " + " | ".join(f"{h[key]:.2f}" for _, _, h in runs.values()) + " |")
    return "\n".join(rows)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="20 requests, 10 agents (a smoke run)")
    a = p.parse_args()
    n_req, n_agents = (20, 10) if a.quick else (200, 40)
    load0 = os.getloadavg()
    runs = {"one path, repeated": latency(n_req, fresh_profiles=False),
            "a new profile each": latency(n_req, fresh_profiles=True)}
    rss = runs["one path, repeated"][1]
    shared = planner_capacity(n_agents, shared_profile=True)
    distinct = planner_capacity(n_agents, shared_profile=False)
    load1 = os.getloadavg()
    cap = ["| agents' profiles | steps | steps/s | agents at 2 steps/s | planner CPU per step | bar >= 500 |",
           "|---|---|---|---|---|---|"]
    for label, (rate, steps, secs, cpu_ms) in (("one profile, shared", shared), ("a profile each", distinct)):
        cap.append(f"| {label} | {steps} | {rate:.0f} | **{rate / 2:.0f}** | {cpu_ms:.2f} ms | "
                   f"{'met' if rate / 2 >= 500 else 'NOT met'} |")
    cap_text = "\n".join(cap)
    body = f"""Path request to first joint frame at a subscriber ({n_req} requests, one at a time, each a
new agent on a straight path the terrain node ray-casts, each sent once the previous walk has
been streamed; headless launch, gait at rate 0).  "One path, repeated": the same 3 m path every
time (the planner's step model of that profile is warm); "a new profile each": every path 11 mm
longer than the last, so every request starts the planner's step model cold.

{_latency_rows(runs)}

Hops from the publish wall clocks in the headers; the first planning call from the first
planner message's `planning_ms` (the core's receding-horizon call, StepTable set-up included);
the gait node's work from its `done` diagnostic (first plan message handled -> frame 0 sent).

One footstep_planner process, {n_agents} agents' profiles (flat, 3.7 m walks) sent at once;
agents kept walking in real time = steps planned per second / 2 (CPU from /proc):

{cap_text}

RSS per node: {", ".join(f"{k} {v:.0f} MB" for k, v in sorted(rss.items()))}.  Load average
(1 min) {load0[0]:.1f} at the start, {load1[0]:.1f} at the end (2 cores, shared).
"""
    print(body)
    if not a.quick:
        write_section("pipeline", "Pipeline: request-to-frame latency, planner capacity, RSS", body)
    return 0


if __name__ == "__main__":
    sys.exit(main())
