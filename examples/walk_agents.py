"""Walk a few agents around a terrain using nothing but footfall.client.

Start a pipeline first (no scenario agents, path requests from here):

    footfall launch launch/headless.yaml terrain:=flat agents:=0 rate:=0 &
    python examples/walk_agents.py --agents 3

Each agent gets its own straight path across the terrain; the script prints each plan and a
line per walk when its frames have all arrived.
"""

from __future__ import annotations

import argparse
import sys

from footfall.client import Client, ClientTimeout, WalkError


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--agents", type=int, default=3)
    p.add_argument("--length-m", type=float, default=5.0, help="length of each agent's path")
    p.add_argument("--broker-pub", default=None)
    p.add_argument("--broker-sub", default=None)
    p.add_argument("--timeout-s", type=float, default=20.0)
    a = p.parse_args(argv)
    try:
        with Client(broker_pub=a.broker_pub, broker_sub=a.broker_sub) as client:
            walks = [client.walk(f"walker{i}", [[0.0, 0.0], [a.length_m, 0.0]]) for i in range(a.agents)]
            for w in walks:
                plan = w.plan(timeout_s=a.timeout_s)
                print(f"{w.agent}: {plan.status}, {len(plan.steps)} steps, "
                      f"efficiency {plan.efficiency_m_kg_per_j:.3f} m*kg/J", flush=True)
            for w in walks:
                frames = list(w.frames(timeout_s=a.timeout_s))
                last = frames[-1]
                print(f"{w.agent}: {len(frames)} frames, {last.t_s:.2f} s, pelvis ends at "
                      f"x = {last.pelvis_position_m[0]:.2f} m", flush=True)
    except (ClientTimeout, WalkError) as exc:
        print(f"walk_agents: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
