"""Bus benchmark: footfall's bus vs raw pyzmq + msgpack through a bare zmq.proxy (same topology).

Three processes per run, publisher -> forwarder -> subscriber, on loopback TCP:

* raw:      PUB + msgpack.packb(dict, arrays as bytes) -> zmq.proxy(XSUB, XPUB) -> SUB +
            msgpack.unpackb + np.frombuffer (no validation);
* footfall: Bus.publish(JointFrameMsg) -> footfall Broker (last-value cache, counters) ->
            Bus.recv (bounded decode, full validation, replay filter).

One-way latency: the publisher stamps the wall clock before encoding, the subscriber reads it
after decoding; 1 kHz paced, so queueing does not count.  Throughput: a burst as fast as the
publisher can send, counted at the subscriber.  Also measured: JointFrames blocks (100 frames a
message, the gait's as-fast-as-possible mode) and the broker's forwarding rate alone (raw
endpoints through the footfall broker).  Rounds alternate raw and footfall; medians reported.

    .venv/bin/python bench/bus.py [--quick]
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import pathlib
import socket
import statistics
import sys
import time

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from _report import write_section  # noqa: E402

TOPIC = "gait/frames"
BATCH = 100
WARM, LAT, LAT_END, TP, TP_END = 0, 1, 2, 3, 4


def _endpoints(ipc: bool = False) -> tuple[str, str]:
    if ipc:
        base = f"ipc:///tmp/footfall-bench-{os.getpid()}-{time.monotonic_ns()}"
        return base + "-pub", base + "-sub"
    socks = [socket.socket() for _ in range(2)]
    for s in socks:
        s.bind(("127.0.0.1", 0))
    out = tuple(f"tcp://127.0.0.1:{s.getsockname()[1]}" for s in socks)
    for s in socks:
        s.close()
    return out  # type: ignore[return-value]


# ------------------------------------------------------------------------------ forwarders

def _raw_proxy(pub: str, sub: str, ready) -> None:
    import zmq
    ctx = zmq.Context()
    xsub, xpub = ctx.socket(zmq.XSUB), ctx.socket(zmq.XPUB)
    for s in (xsub, xpub):
        s.setsockopt(zmq.SNDHWM, 100_000)
        s.setsockopt(zmq.RCVHWM, 100_000)
        s.setsockopt(zmq.LINGER, 0)
    xsub.bind(pub)
    xpub.bind(sub)
    ready.send("ready")
    try:
        zmq.proxy(xsub, xpub)
    except (KeyboardInterrupt, zmq.ContextTerminated):
        pass


def _footfall_broker(pub: str, sub: str, ready) -> None:
    import signal
    from footfall.bus.broker import Broker
    broker = Broker(pub_bind=pub, sub_bind=sub)
    signal.signal(signal.SIGTERM, lambda *_: broker.stop())
    ready.send("ready")
    broker.run()


# ------------------------------------------------------------------------------ payloads

def _frame_arrays(k: int):
    return (np.array([0.5 + k * 1e-3, 0.0, 0.92]), np.array([0.0, 0.02, 0.0]),
            np.linspace(-0.2, 0.4, 7), np.linspace(0.0, 1.0, 33).reshape(11, 3))


class RawCodec:
    def __init__(self) -> None:
        import msgpack
        self.packb, self.unpackb = msgpack.packb, msgpack.unpackb

    def encode(self, kind: int, k: int) -> bytes:
        pos, rpy, ang, pts = _frame_arrays(k)
        return self.packb({
            "version": 1, "type": "JointFrame", "seq": k, "stamp_ns": 0, "wall_ns": time.time_ns(),
            "agent": "a1", "frame_id": "world", "latched": False, "t_s": k / 60.0, "step_index": kind,
            "phase": "T1", "support": "left", "pelvis_position_m": pos.tobytes(),
            "pelvis_rpy_rad": rpy.tobytes(), "joint_angles_rad": ang.tobytes(), "points_m": pts.tobytes()})

    def decode(self, payload: bytes) -> tuple[int, int, int]:
        d = self.unpackb(payload)
        for key in ("pelvis_position_m", "pelvis_rpy_rad", "joint_angles_rad", "points_m"):
            np.frombuffer(d[key], dtype=np.float64)
        return d["step_index"], d["wall_ns"], 1


class FootfallCodec:
    def __init__(self, batch: bool) -> None:
        from footfall.bus.codec import decode, encode
        from footfall.msg import Header, JointFrameMsg, JointFramesMsg
        self.batch, self._enc, self._dec, self.H = batch, encode, decode, Header
        self.cls = JointFramesMsg if batch else JointFrameMsg

    def message(self, kind: int, k: int):
        pos, rpy, ang, pts = _frame_arrays(k)
        if not self.batch:
            return self.cls(t_s=k / 60.0, step_index=kind, phase="T1", support="left",
                            pelvis_position_m=pos, pelvis_rpy_rad=rpy, joint_angles_rad=ang, points_m=pts)
        n = BATCH
        return self.cls(t_s=np.arange(n) / 60.0, step_index=np.full(n, kind, dtype=np.int32),
                        phase=np.ones(n, dtype=np.uint8), support=np.ones(n, dtype=np.uint8),
                        pelvis_position_m=np.tile(pos, (n, 1)), pelvis_rpy_rad=np.tile(rpy, (n, 1)),
                        joint_angles_rad=np.tile(ang, (n, 1)), points_m=np.tile(pts, (n, 1, 1)))

    def encode(self, kind: int, k: int) -> bytes:
        msg = self.message(kind, k)
        return self._enc(msg, header=self.H(seq=k, wall_ns=time.time_ns(), agent="a1", frame_id="world"))

    def decode(self, payload: bytes) -> tuple[int, int, int]:
        msg = self._dec(payload, self.cls, topic=TOPIC)
        kind = int(msg.step_index[0]) if self.batch else msg.step_index
        return kind, msg.header.wall_ns, len(msg.t_s) if self.batch else 1


# ------------------------------------------------------------------------------ endpoints

def _publisher(mode: str, pub_addr: str, control, n_lat: int, n_tp: int) -> None:
    import zmq
    ctx = zmq.Context()
    sock = ctx.socket(zmq.PUB)
    sock.setsockopt(zmq.SNDHWM, 200_000)
    sock.setsockopt(zmq.LINGER, 2000)
    sock.connect(pub_addr)
    codec = RawCodec() if mode.startswith("raw") else FootfallCodec(mode == "footfall_batch")
    frame = TOPIC.encode() + (b"" if mode.startswith("raw") else b"\0")
    while not control.poll(0.005):                 # warm up until the subscriber hears us
        sock.send_multipart((frame, codec.encode(WARM, 0)))
    control.recv()
    next_t = time.perf_counter()
    for k in range(n_lat):
        next_t += 1e-3
        delay = next_t - time.perf_counter()
        if delay > 0:
            time.sleep(delay)  # sleep-ok: pacing at 1 kHz, not synchronisation
        sock.send_multipart((frame, codec.encode(LAT, k)))
    sock.send_multipart((frame, codec.encode(LAT_END, 0)))
    control.recv()                                 # the subscriber has drained the latency run
    # Pre-encoded, plain send() calls: the burst measures forwarder + subscriber, not the publisher.
    payloads = [codec.encode(TP, k) for k in range(min(n_tp, 1000))]
    more = int(zmq.SNDMORE)
    for k in range(n_tp):
        sock.send(frame, more)
        sock.send(payloads[k % len(payloads)])
    sock.send_multipart((frame, codec.encode(TP_END, 0)))
    control.recv()
    sock.close()
    ctx.term()


def _subscriber(mode: str, pub_addr: str, sub_addr: str, control) -> None:
    import zmq
    ctx = zmq.Context()
    sock = ctx.socket(zmq.SUB)
    sock.setsockopt(zmq.RCVHWM, 200_000)
    sock.setsockopt(zmq.LINGER, 0)
    raw_mode = mode.startswith("raw") or mode == "broker_only"
    sock.setsockopt(zmq.SUBSCRIBE, TOPIC.encode() + (b"" if mode.startswith("raw") else b"\0"))
    sock.connect(sub_addr)
    if mode == "broker_only":
        codec = None
    else:
        codec = RawCodec() if mode.startswith("raw") else FootfallCodec(mode == "footfall_batch")
    bus = None
    if not raw_mode:
        # The real client path: footfall's Bus (replay filter, probes skipped) + validating decode.
        from footfall.bus.client import Bus
        sock.close()
        bus = Bus(pub_addr=pub_addr, sub_addr=sub_addr)
        bus.subscribe(TOPIC)

    def recv() -> bytes:
        if bus is not None:
            raw = None
            while raw is None:
                raw = bus.recv_raw(10.0)
            return raw.payload
        return sock.recv_multipart()[1]

    lat_ns, warm_sent = [], False
    t_first = t_last = None
    cpu_lat0 = cpu_tp0 = cpu_tp1 = cpu_lat1 = None
    frames = 0
    while True:
        payload = recv()
        if codec is None:                           # broker_only: count, no decode
            import msgpack
            kind = msgpack.unpackb(payload)[1]["step_index"]
            n = 1
            wall = 0
        else:
            kind, wall, n = codec.decode(payload)
        now = time.time_ns()
        if kind == WARM and not warm_sent:
            control.send("warm")
            warm_sent = True
        elif kind == LAT:
            lat_ns.append(now - wall)
            if cpu_lat0 is None:
                cpu_lat0 = time.process_time()
        elif kind == LAT_END:
            cpu_lat1 = time.process_time()
            control.send("lat_done")
        elif kind == TP:
            if t_first is None:
                t_first, cpu_tp0 = time.perf_counter(), time.process_time()
            t_last, cpu_tp1 = time.perf_counter(), time.process_time()
            frames += n
        elif kind == TP_END:
            break
    # CPU seconds of this process per message: in the burst (hot caches, queue never empty)
    # and at 1 kHz (one message a millisecond, cold caches; includes waiting in poll).
    msgs = max(1, frames // (BATCH if mode == "footfall_batch" else 1) - 1)
    control.send({"lat_us": [x / 1e3 for x in lat_ns], "frames": frames,
                  "tp_s": (t_last - t_first) if t_first else float("nan"),
                  "cpu_tp_us": (cpu_tp1 - cpu_tp0) / msgs * 1e6 if cpu_tp0 is not None else float("nan"),
                  "cpu_lat_us": ((cpu_lat1 - cpu_lat0) / max(1, len(lat_ns) - 1) * 1e6
                                 if cpu_lat0 is not None and cpu_lat1 is not None else float("nan"))})
    if bus is not None:
        bus.close()
    else:
        sock.close()
    ctx.term()


def _cpu_s(pid: int) -> float:
    """User + system CPU seconds of a process (all its threads), from /proc; NaN elsewhere."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            fields = f.read().rpartition(")")[2].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return float("nan")


def run_once(mode: str, n_lat: int, n_tp: int, *, forwarder: str | None = None,
             ipc: bool = False) -> dict:
    pub, sub = _endpoints(ipc)
    ready_a, ready_b = mp.Pipe()
    use_proxy = (forwarder or ("proxy" if mode == "raw" else "broker")) == "proxy"
    forwarder = mp.Process(target=_raw_proxy if use_proxy else _footfall_broker, args=(pub, sub, ready_b))
    forwarder.start()
    if not ready_a.poll(20):
        raise RuntimeError("forwarder did not start")
    ready_a.recv()
    sub_ctl, sub_ctl_child = mp.Pipe()
    pub_ctl, pub_ctl_child = mp.Pipe()
    subscriber = mp.Process(target=_subscriber, args=(mode, pub, sub, sub_ctl_child))
    publisher = mp.Process(target=_publisher, args=(mode, pub, pub_ctl_child, n_lat, n_tp))
    subscriber.start()
    publisher.start()
    try:
        for expected in ("warm", "lat_done"):
            if not sub_ctl.poll(120):
                raise RuntimeError(f"{mode}: subscriber never sent {expected}")
            assert sub_ctl.recv() == expected
            if expected == "warm":
                fwd_cpu0 = _cpu_s(forwarder.pid)
            else:
                fwd_lat_cpu = _cpu_s(forwarder.pid) - fwd_cpu0
                fwd_cpu0 = _cpu_s(forwarder.pid)
            pub_ctl.send("go")
        if not sub_ctl.poll(300):
            raise RuntimeError(f"{mode}: no throughput result")
        result = sub_ctl.recv()
        fwd_tp_cpu = _cpu_s(forwarder.pid) - fwd_cpu0
        pub_ctl.send("done")
    finally:
        publisher.join(30)
        subscriber.join(30)
        forwarder.terminate()
        forwarder.join(10)
        for p in (publisher, subscriber, forwarder):
            if p.is_alive():
                p.kill()
    lat = np.array(result["lat_us"])
    n_msgs = max(1, n_tp)
    return {"cpu_tp_us": result["cpu_tp_us"], "cpu_lat_us": result["cpu_lat_us"],
            "fwd_cpu_tp_us": fwd_tp_cpu / n_msgs * 1e6, "fwd_cpu_lat_us": fwd_lat_cpu / max(1, n_lat) * 1e6,
            "p50": float(np.percentile(lat, 50)) if len(lat) else float("nan"),
            "p99": float(np.percentile(lat, 99)) if len(lat) else float("nan"),
            "rate": result["frames"] / result["tp_s"], "received": result["frames"],
            "sent": n_tp * (BATCH if mode == "footfall_batch" else 1)}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--quick", action="store_true", help="small runs (smoke test)")
    parser.add_argument("--rounds", type=int, default=None, help="alternating rounds (default 5)")
    parser.add_argument("--ipc", action="store_true",
                        help="ipc:// endpoints instead of loopback TCP (not written to the report)")
    args = parser.parse_args(argv)
    rounds, n_lat, n_tp = (1, 300, 5_000) if args.quick else (5, 1_000, 30_000)
    rounds = args.rounds or rounds
    load_before = os.getloadavg()[0]
    modes = ("raw", "footfall", "footfall_batch", "broker_only")
    results: dict[str, list[dict]] = {m: [] for m in modes}
    for r in range(rounds):
        # raw and footfall back to back, the order swapped every round (load drifts).
        order = ("raw", "footfall") if r % 2 == 0 else ("footfall", "raw")
        for mode in (*order, "footfall_batch", "broker_only"):
            tp = n_tp // BATCH if mode == "footfall_batch" else n_tp
            res = run_once(mode, n_lat if mode in ("raw", "footfall") else 50, tp, ipc=args.ipc)
            results[mode].append(res)
            lat = (f"p50 {res['p50']:7.1f} us  p99 {res['p99']:7.1f} us  "
                   if mode in ("raw", "footfall") else " " * 32)
            print(f"round {r + 1} {mode:15s} {lat}{res['rate']:9.0f} frames/s "
                  f"({res['received']}/{res['sent']})  CPU/msg: sub {res['cpu_tp_us']:6.1f} us burst, "
                  f"{res['cpu_lat_us']:6.1f} us 1 kHz; forwarder {res['fwd_cpu_tp_us']:5.1f} us burst, "
                  f"{res['fwd_cpu_lat_us']:5.1f} us 1 kHz", flush=True)

    def med(mode: str, key: str) -> float:
        return statistics.median(x[key] for x in results[mode])

    def per_round(key: str) -> list[float]:
        return [f[key] / r[key] for f, r in zip(results["footfall"], results["raw"])]

    ratio = med("footfall", "p50") / med("raw", "p50")
    # Load on the shared machine drifts: the ratio of each round (raw and footfall run back to
    # back) is the fairer figure; both are reported.
    round_ratios = per_round("p50")
    round_ratio = statistics.median(round_ratios)
    cpu_ratio = statistics.median(per_round("cpu_lat_us"))
    lost = {m: sum(x["sent"] - x["received"] for x in v) for m, v in results.items()}

    def row(label: str, mode: str, lat: bool) -> str:
        cells = (f"{med(mode, 'p50'):.0f} µs | {med(mode, 'p99'):.0f} µs" if lat else "– | –")
        cpu_lat = f"{med(mode, 'cpu_lat_us'):.1f}" if lat else "–"
        return (f"| {label} | {cells} | {med(mode, 'rate'):,.0f} | {lost[mode]} | "
                f"{med(mode, 'cpu_tp_us'):.1f} | {cpu_lat} | {med(mode, 'fwd_cpu_tp_us'):.1f} |")

    rows = [
        "| path | p50 latency | p99 latency | throughput (frames/s) | lost | subscriber CPU/msg, burst (µs) "
        "| subscriber CPU/msg, 1 kHz (µs) | forwarder CPU/msg, burst (µs) |",
        "|---|---|---|---|---|---|---|---|",
        row("raw pyzmq + msgpack via bare zmq.proxy", "raw", True),
        row("footfall Bus + codec/validation + Broker (single JointFrame)", "footfall", True),
        row(f"footfall, JointFrames blocks of {BATCH} (validated; CPU per block)", "footfall_batch", False),
        row("footfall Broker forwarding alone (raw endpoints, msgpack only)", "broker_only", False),
    ]
    transport = "ipc://" if args.ipc else "loopback TCP"
    body = "\n".join([
        f"One-way latency of a JointFrame-sized message (~670 B) paced at 1 kHz ({n_lat} samples), and a "
        f"burst of {n_tp:,} messages; publisher, forwarder and subscriber are separate processes on "
        f"{transport}; median of {rounds} round(s), raw and footfall back to back in alternating order. "
        "CPU is `time.process_time` of the subscriber per message (burst: queue never empty; 1 kHz: one "
        "message a millisecond, including the poll) and /proc CPU of the forwarder process per message.",
        "",
        *rows,
        "",
        f"**p50 latency ratio footfall / raw: {ratio:.2f}** (median of per-round ratios "
        f"{round_ratio:.2f}: {', '.join(f'{x:.2f}' for x in round_ratios)}; bar: ≤ 1.5). "
        f"Subscriber CPU per message at 1 kHz, footfall / raw: {cpu_ratio:.2f} (median of rounds). "
        f"Bar ≥ 50,000 joint frames/s through the broker: single messages "
        f"{med('footfall', 'rate'):,.0f}/s, blocks {med('footfall_batch', 'rate'):,.0f}/s, broker forwarding "
        f"{med('broker_only', 'rate'):,.0f}/s.",
        "",
        "Latency includes encoding and decoding on both sides; footfall's decode validates every field. "
        f"The machine was shared (1-minute load average {load_before:.1f} before, {os.getloadavg()[0]:.1f} "
        "after, on 2 cores), so absolute figures vary between runs; the ratio is measured side by side.",
    ])
    if args.ipc:
        print(body)
        return 0
    path = write_section("bus", "Bus: footfall vs raw pyzmq + msgpack", body)
    print(f"ratio p50 {ratio:.2f} (per round {round_ratio:.2f}); wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
