"""Pipeline benchmark: path request -> first joint frame latency, agents one planner keeps
walking, RSS per node.  Real processes through `footfall launch`, loopback TCP.

    .venv/bin/python bench/pipeline.py [--quick]

1. Latency: a subscriber sends a nav/path for a new agent (a straight 3 m path beside the
   scenario's, so the terrain node ray-casts it) and times until that agent's first gait/frames
   message arrives; p50/p99 over 200 requests, each once the previous walk was streamed (an
   idle pipeline; bar: p99 <= 20 ms).
2. Planner capacity: one footstep_planner process gets N ground profiles at once; steps planned
   per second of wall time / 2 steps/s per walking agent = agents it keeps walking in real time
   (bar: >= 500).  Planner settings are the defaults (bfp, n = 4, 13 levels).
3. RSS of every node, from /proc/<pid>/status (pids from their heartbeats).
"""

from __future__ import annotations

import argparse
import pathlib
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


def latency(n: int) -> tuple[list[float], dict[str, float]]:
    pub, sub = free_broker()
    with LaunchRun("launch/headless.yaml", "terrain:=flat", "agents:=0", "rate:=0",
                   "--broker-pub", pub, "--broker-sub", sub, cwd=str(ROOT)) as run:
        run.wait_for(r"\[launch\] \d+ processes ready", timeout_s=60)
        with Bus(pub_addr=pub, sub_addr=sub) as bus:
            bus.subscribe("gait/frames")
            bus.subscribe("terrain/profile")
            bus.subscribe("planner/footsteps")
            bus.subscribe("diagnostics")
            bus.subscribe("heartbeat", HeartbeatMsg)
            bus.wait_ready(10)
            pids = node_pids(bus, {"terrain", "footstep_planner", "gait_generator"})
            xy = np.array([[0.0, 0.2], [3.0, 0.2]])
            out = []
            hops: dict[str, list[float]] = {"terrain": [], "planner": [], "gait": []}
            for i in range(n + 3):                       # the first 3 warm the caches, not counted
                agent = f"lat{i}"
                t0 = time.perf_counter()
                now = time.time_ns()
                bus.publish("nav/path", PathRequestMsg(waypoints_xy=xy, request_id=i + 1),
                            header=Header(agent=agent, stamp_ns=now, wall_ns=now))
                seen: dict[str, int] = {}
                while True:
                    raw = bus.recv_raw(10.0)
                    if raw is None:
                        raise SystemExit(f"no frame for {agent} within 10 s")
                    if raw.topic in ("heartbeat",):
                        continue
                    head = bus.decode(raw).header
                    if head.agent != agent:
                        continue
                    seen.setdefault(raw.topic, head.wall_ns)
                    if raw.topic == "gait/frames":
                        break
                latency_ms = (time.perf_counter() - t0) * 1e3
                while True:            # an idle pipeline for the next request: wait for this walk's end
                    raw = bus.recv_raw(10.0)
                    if raw is None:
                        raise SystemExit(f"the walk of {agent} did not end within 10 s")
                    if raw.topic == "diagnostics":
                        d = bus.decode(raw)
                        if d.header.agent == agent and d.field == "done":
                            break
                if i >= 3:
                    out.append(latency_ms)
                    if {"terrain/profile", "planner/footsteps"} <= set(seen):
                        hops["terrain"].append((seen["terrain/profile"] - now) / 1e6)
                        hops["planner"].append((seen["planner/footsteps"] - seen["terrain/profile"]) / 1e6)
                        hops["gait"].append((seen["gait/frames"] - seen["planner/footsteps"]) / 1e6)
            rss = {name: rss_mb(pid) for name, pid in pids.items()}
        run.terminate()
        run.wait(30)
    return out, rss, {k: statistics.median(v) if v else float("nan") for k, v in hops.items()}


def planner_capacity(agents: int) -> tuple[float, int, float]:
    """(steps planned per second, steps, seconds) for ``agents`` profiles sent at once."""
    from footfall.terrain.spec import load_terrain

    spec = load_terrain("flat")
    pub, sub = free_broker()
    with tempfile.TemporaryDirectory() as tmp:
        f = pathlib.Path(tmp) / "planner.yaml"
        f.write_text("external: [terrain/profile, gait/progress]\n"
                     "nodes:\n  - {name: footstep_planner, node: footstep_planner, params: {update_period_s: 1.0}}\n")
        with LaunchRun(str(f), "--broker-pub", pub, "--broker-sub", sub, cwd=str(ROOT)) as run:
            run.wait_for(r"\[launch\] \d+ processes ready", timeout_s=60)
            with Bus(pub_addr=pub, sub_addr=sub) as bus:
                bus.subscribe("planner/footsteps", FootstepPlanMsg)
                bus.wait_ready(10)
                msg = GroundProfileMsg(vertices_sz=np.ascontiguousarray(spec.profile.vertices_sz),
                                       waypoints_xy=np.ascontiguousarray(spec.path.waypoints_xy),
                                       start_s_m=spec.start_s_m, goal_s_m=spec.goal_s_m, terrain="flat")
                t0 = time.perf_counter()
                for i in range(agents):
                    now = time.time_ns()
                    bus.publish("terrain/profile", msg, header=Header(agent=f"cap{i}", stamp_ns=now, wall_ns=now,
                                                                       latched=True))
                done, steps = set(), 0
                while len(done) < agents:
                    m = bus.recv(timeout_s=120)
                    if m is None:
                        raise SystemExit(f"planner answered {len(done)} of {agents} agents")
                    if m.msg.status != "planning" and m.msg.header.agent not in done:
                        done.add(m.msg.header.agent)
                        steps += len(m.msg.steps)
                elapsed = time.perf_counter() - t0
            run.terminate()
            run.wait(30)
    return steps / elapsed, steps, elapsed


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="20 requests, 10 agents (a smoke run)")
    a = p.parse_args()
    n_req, n_agents = (20, 10) if a.quick else (200, 40)
    lat, rss, hops = latency(n_req)
    p50, p99 = statistics.median(lat), float(np.percentile(lat, 99))
    rate, steps, secs = planner_capacity(n_agents)
    agents_rt = rate / 2.0
    body = f"""Path request to first joint frame at a subscriber ({len(lat)} requests, one at a time, each a
new agent on a 3 m path the terrain node ray-casts, each sent once the previous walk has been
streamed; headless launch, gait at rate 0):

| p50 | p99 | max | bar |
|---|---|---|---|
| {p50:.1f} ms | {p99:.1f} ms | {max(lat):.1f} ms | p99 <= 20 ms: {"met" if p99 <= 20 else "NOT met"} |

Median time per hop (publish wall clocks in the headers): request -> terrain/profile
{hops["terrain"]:.1f} ms (ray cast), -> first planner/footsteps {hops["planner"]:.1f} ms (first planning
call), -> first gait/frames {hops["gait"]:.1f} ms (gait table and first frame).

One footstep_planner process, {n_agents} agents' profiles (flat, {steps} steps) sent at once: {rate:.0f} steps
planned per second ({secs:.2f} s), i.e. **{agents_rt:.0f} agents** kept walking at 2 steps/s each
(bar >= 500: {"met" if agents_rt >= 500 else "NOT met"}; the planning core's speed decides this figure).

RSS per node: {", ".join(f"{k} {v:.0f} MB" for k, v in sorted(rss.items()))}.
"""
    print(body)
    if not a.quick:
        write_section("pipeline", "Pipeline: request-to-frame latency, planner capacity, RSS", body)
    return 0


if __name__ == "__main__":
    sys.exit(main())
