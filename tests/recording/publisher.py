"""A paced publisher process for the recording tests: COUNT JointFrame messages on TOPIC at RATE
messages/s (deadline-scheduled in 1 ms ticks), header seq 0..COUNT-1, then waits until its last
message has come back through the broker (so closing loses nothing) and prints ``done N``."""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from footfall.bus.client import Bus
from footfall.bus.codec import encode
from footfall.msg import POINT_COUNT, Header, JointFrameMsg

TICK_S = 0.001


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--pub-addr", required=True)
    parser.add_argument("--sub-addr", required=True)
    parser.add_argument("--topic", required=True)
    parser.add_argument("--count", type=int, required=True)
    parser.add_argument("--rate", type=float, required=True)
    parser.add_argument("--agent", default="a1")
    parser.add_argument("--skip", type=int, action="append", default=[],
                        help="a seq number never sent (to test loss reports)")
    args = parser.parse_args()
    rng = np.random.default_rng(11)
    frame = JointFrameMsg(
        t_s=0.0, step_index=0, phase="T1", support="left",
        pelvis_position_m=rng.normal(size=3), pelvis_rpy_rad=rng.normal(size=3),
        joint_angles_rad=rng.normal(size=7), points_m=rng.normal(size=(POINT_COUNT, 3)),
    )
    with Bus(pub_addr=args.pub_addr, sub_addr=args.sub_addr, dedupe_replays=False) as bus:
        bus.subscribe(args.topic)
        bus.wait_ready(20.0)
        per_tick = max(1, round(args.rate * TICK_S))
        period_s = per_tick / args.rate
        next_tick = time.monotonic()
        last = b""
        skip = set(args.skip)
        for seq in range(args.count):
            if seq in skip:
                continue
            now_ns = time.time_ns()
            header = Header(type="JointFrame", seq=seq, stamp_ns=now_ns, wall_ns=now_ns,
                            agent=args.agent, frame_id="world")
            last = encode(frame, header=header)
            bus.publish_raw(args.topic, last)
            if (seq + 1) % per_tick == 0:
                next_tick += period_s
                wait_s = next_tick - time.monotonic()
                if wait_s > 0:
                    time.sleep(wait_s)  # sleep-ok: pacing the offered load, not synchronising
        # Our own last message coming back proves the broker has everything we sent.
        deadline = time.monotonic() + 30.0
        while time.monotonic() < deadline:
            raw = bus.recv_raw(max(0.0, deadline - time.monotonic()))
            if raw is not None and raw.payload == last:
                print(f"done {args.count}", flush=True)
                return 0
    print("last message never came back", file=sys.stderr)
    return 1


if __name__ == "__main__":
    sys.exit(main())
