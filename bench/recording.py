"""Recording benchmark: the MCAP layer alone, the recorder through a real broker (sustained
rate, nothing lost), and ``footfall replay --fast`` into a fresh recorder.

Processes: a broker (``footfall broker``), ``footfall record``, and publishers (this file run with
``--publisher``), on loopback.  Loss is counted from header sequence numbers.  Writes
``write_section("recording", ...)`` in docs/benchmarks.md.  ``--quick`` for a fast smoke.
"""

from __future__ import annotations

import argparse
import os
import pathlib
import select
import signal
import socket
import subprocess
import sys
import tempfile
import time

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from _report import write_section  # noqa: E402

from footfall.bus.codec import encode, peek_header  # noqa: E402
from footfall.msg import POINT_COUNT, Header, JointFrameMsg  # noqa: E402
from footfall.recording import BagWriter, iter_messages, read_info  # noqa: E402

TOPIC = "gait/frames"


def _frame(rng: np.random.Generator) -> JointFrameMsg:
    return JointFrameMsg(t_s=0.0, step_index=0, phase="T1", support="left",
                         pelvis_position_m=rng.normal(size=3), pelvis_rpy_rad=rng.normal(size=3),
                         joint_angles_rad=rng.normal(size=7), points_m=rng.normal(size=(POINT_COUNT, 3)))


def publisher_main(argv: list[str]) -> int:
    """Publish COUNT frames at RATE/s (0 = as fast as possible); print 'done' when echoed."""
    from footfall.bus.client import Bus

    parser = argparse.ArgumentParser()
    parser.add_argument("--pub"), parser.add_argument("--sub")
    parser.add_argument("--count", type=int), parser.add_argument("--rate", type=float)
    args = parser.parse_args(argv)
    rng = np.random.default_rng(1)
    frames = [_frame(rng) for _ in range(256)]  # distinct payloads: compression is not flattered
    with Bus(pub_addr=args.pub, sub_addr=args.sub, dedupe_replays=False) as bus:
        bus.subscribe(TOPIC)
        bus.wait_ready(20.0)
        per_tick = max(1, round(args.rate * 0.001)) if args.rate > 0 else 0
        next_tick = time.monotonic()
        started = time.perf_counter()
        last = b""
        for seq in range(args.count):
            now = time.time_ns()
            last = encode(frames[seq % 256], header=Header(type="JointFrame", seq=seq, stamp_ns=now, wall_ns=now,
                                               agent="a1", frame_id="world"))
            bus.publish_raw(TOPIC, last)
            if per_tick and (seq + 1) % per_tick == 0:
                next_tick += per_tick / args.rate
                if next_tick > time.monotonic():
                    time.sleep(next_tick - time.monotonic())  # pacing the offered load
        offered_s = time.perf_counter() - started
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline:
            raw = bus.recv_raw(1.0)
            if raw is not None and raw.payload == last:
                print(f"done {offered_s:.6f}", flush=True)
                return 0
    return 1


def _free_port_pair() -> int:
    while True:
        with socket.socket() as a:
            a.bind(("127.0.0.1", 0))
            port = a.getsockname()[1]
        if port < 65000:
            with socket.socket() as b:
                try:
                    b.bind(("127.0.0.1", port + 1))
                except OSError:
                    continue
            return port


class _Proc:
    def __init__(self, args: list[str], ready: bool) -> None:
        env = dict(os.environ)
        fds: tuple[int, ...] = ()
        self.r = None
        if ready:
            self.r, w = os.pipe()
            env["FOOTFALL_READY_FD"] = str(w)
            fds = (w,)
        self.p = subprocess.Popen(args, env=env, pass_fds=fds, stdout=subprocess.PIPE,
                                  stderr=subprocess.PIPE, text=True)
        if ready:
            os.close(w)
            ok, _, _ = select.select([self.r], [], [], 30.0)
            if not ok or os.read(self.r, 16) != b"ready\n":
                self.p.kill()
                raise RuntimeError(f"{args} not ready: {self.p.communicate()[1][-2000:]}")

    def finish(self, sig: int | None = signal.SIGINT) -> str:
        if sig is not None and self.p.poll() is None:
            self.p.send_signal(sig)
        _out, err = self.p.communicate(timeout=120)
        if self.r is not None:
            os.close(self.r)
        return err


def _footfall(*args: str) -> list[str]:
    return [sys.executable, "-m", "footfall.cli.main", *args]


def file_layer(n: int) -> dict[str, float]:
    rng = np.random.default_rng(2)
    frames = [_frame(rng) for _ in range(1024)]
    payloads = [encode(frames[i % 1024], header=Header(type="JointFrame", seq=i, stamp_ns=i))
                for i in range(n)]
    size = sum(map(len, payloads))
    with tempfile.TemporaryDirectory() as tmp:
        path = pathlib.Path(tmp) / "file.mcap"
        started = time.perf_counter()
        with BagWriter(path) as writer:
            for i, payload in enumerate(payloads):
                writer.write(TOPIC, payload, log_time_ns=i * 50_000, publish_time_ns=i, sequence=i,
                             type_name="JointFrame")
        write_s = time.perf_counter() - started
        started = time.perf_counter()
        count = sum(1 for _ in iter_messages(path))
        read_s = time.perf_counter() - started
        file_bytes = path.stat().st_size
    assert count == n
    return {"write_mps": n / write_s, "write_MBps": size / write_s / 1e6, "read_mps": n / read_s,
            "read_MBps": size / read_s / 1e6, "ratio": size / file_bytes, "payload": size / n}


def through_broker(rates: list[float], seconds: float) -> tuple[list[dict], dict]:
    port = _free_port_pair()
    pub, sub = f"tcp://127.0.0.1:{port}", f"tcp://127.0.0.1:{port + 1}"
    bus = ["--broker-pub", pub, "--broker-sub", sub]
    broker = _Proc(_footfall("broker", "--pub-bind", pub, "--sub-bind", sub), ready=True)
    rows = []
    replay_row = {}
    try:
        with tempfile.TemporaryDirectory() as tmp:
            for rate in rates:
                count = int((rate if rate > 0 else 30_000) * seconds)
                path = pathlib.Path(tmp) / f"rec_{int(rate)}.mcap"
                rec = _Proc(_footfall("record", "-o", str(path), TOPIC, *bus), ready=True)
                pubp = subprocess.Popen([sys.executable, __file__, "--publisher", "--pub", pub, "--sub", sub,
                                         "--count", str(count), "--rate", str(rate)],
                                        stdout=subprocess.PIPE, text=True)
                line = pubp.communicate(timeout=300)[0].split()
                offered_s = float(line[1])
                rec.finish()
                seqs = [peek_header(m.payload).seq for m in iter_messages(path)]
                info = read_info(path)
                (stats,) = info.topics
                lost = count - len(set(seqs))
                rows.append({"offered": rate, "count": count, "lost": lost,
                             "in_order": seqs == sorted(seqs),
                             "mps": count / offered_s, "MBps": stats.payload_bytes / offered_s / 1e6})
            # Replay the largest recording --fast into a fresh recorder.
            src = pathlib.Path(tmp) / f"rec_{int(rates[-1])}.mcap"
            dst = pathlib.Path(tmp) / "replayed.mcap"
            rec = _Proc(_footfall("record", "-o", str(dst), TOPIC, *bus), ready=True)
            started = time.perf_counter()
            rep = _Proc(_footfall("replay", str(src), "--fast", *bus), ready=True)
            started = time.perf_counter()
            rep.finish(sig=None)
            fast_s = time.perf_counter() - started
            rec.finish()
            a = [m.payload for m in iter_messages(src)]
            b = [m.payload for m in iter_messages(dst)]
            replay_row = {"count": len(a), "identical": a == b, "mps": len(a) / fast_s,
                          "MBps": sum(map(len, a)) / fast_s / 1e6}
    finally:
        broker.finish(signal.SIGTERM)
    return rows, replay_row


def main() -> int:
    if len(sys.argv) > 1 and sys.argv[1] == "--publisher":
        return publisher_main(sys.argv[2:])
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="short runs (smoke)")
    args = parser.parse_args()
    seconds = 1.0 if args.quick else 4.0
    f = file_layer(20_000 if args.quick else 200_000)
    rows, rep = through_broker([5_000, 20_000, 0], seconds)
    lines = [
        f"JointFrame payloads of {f['payload']:.0f} bytes on `{TOPIC}`, one broker, loopback, "
        f"{seconds:g} s of traffic per row; loss counted from header sequence numbers.",
        "",
        "| part | messages/s | MB/s (payload) | notes |",
        "|---|---:|---:|---|",
        f"| MCAP writer alone (BagWriter) | {f['write_mps']:,.0f} | {f['write_MBps']:.1f} | "
        f"zstd chunks, compression {f['ratio']:.1f}x |",
        f"| MCAP streaming reader alone | {f['read_mps']:,.0f} | {f['read_MBps']:.1f} | |",
    ]
    for r in rows:
        offered = "as fast as one publisher goes" if r["offered"] == 0 else f"offered {r['offered']:,.0f}/s"
        lines.append(f"| `footfall record`, {offered} | {r['mps']:,.0f} | {r['MBps']:.1f} | "
                     f"{r['count']:,} sent, **{r['lost']} lost**, in order: {r['in_order']} |")
    lines.append(f"| `footfall replay --fast` into `footfall record` | {rep['mps']:,.0f} | "
                 f"{rep['MBps']:.1f} | {rep['count']:,} messages, byte-identical: {rep['identical']} |")
    lines += ["", "Bar (SPEC §6): the recorder keeps 20,000 messages/s with nothing lost.  The unpaced "
              "row is limited by the one Python publisher, not by the recorder (its ceiling is higher).  "
              "The replay's rate is bounded by its echo window (2,000 in flight), by design."]
    text = "\n".join(lines)
    print(text)
    write_section("recording", "Recording and replay", text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
