"""An agent that joins footfall's bus with nothing but pyzmq and msgpack (and the files in messages/).

This is the proof that a program in any language can integrate: everything it does is written
in messages/README.md and the schema files: two sockets to the broker, topic frames ending in
NUL, payloads ``[header, body]`` in MessagePack, arrays as ``{dtype, shape, data}``, readiness
by a private probe topic.  It never imports footfall.

    python examples/raw_agent.py --agent raw0 --to 5 0       # against a running launch
    # or as an exec: node of a launch file (it writes ready to $FOOTFALL_READY_FD)

It sends a path request, then counts the agent's frames until the gait generator says the walk
has been streamed (a Diagnostic with field ``done``), checking every frame against the
JointFrame schema (field names, array dtypes and shapes).  Exit 0 when the walk arrived whole.
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import struct
import sys
import time

import msgpack
import zmq

MESSAGES = pathlib.Path(__file__).resolve().parents[1] / "messages"


def schema(name: str) -> dict:
    return json.loads((MESSAGES / f"{name}.json").read_text())


def frame(topic: str) -> bytes:
    return topic.encode("ascii") + b"\0"


def array_f8(rows: list[list[float]]) -> dict:
    flat = [v for row in rows for v in row]
    return {"dtype": "<f8", "shape": [len(rows), len(rows[0])], "data": struct.pack(f"<{len(flat)}d", *flat)}


def body_from_schema(name: str, values: dict) -> dict:
    """A body with every schema field: given values, else the schema's default."""
    out = {}
    for f in schema(name)["fields"]:
        if f["name"] in values:
            out[f["name"]] = values[f["name"]]
        elif f.get("required"):
            raise ValueError(f"{name}.{f['name']} is required")
        else:
            out[f["name"]] = f.get("default")
    return out


def check_body(name: str, body: dict) -> None:
    """The fields and arrays of ``body`` agree with messages/<name>.json (what a reader must check)."""
    sizes = {"<f8": 8, "<f4": 4, "<u4": 4, "<i4": 4, "<u8": 8, "|u1": 1}
    for f in schema(name)["fields"]:
        if f["name"] not in body:
            if f.get("required"):
                raise ValueError(f"{name}: missing {f['name']}")
            continue
        value = body[f["name"]]
        if f["type"] == "array":
            shape = value["shape"]
            want = f["shape"]
            if value["dtype"] not in f["dtype"] or len(shape) != len(want) or \
                    any(w not in (-1, s) for w, s in zip(want, shape)):
                raise ValueError(f"{name}.{f['name']}: dtype {value['dtype']} shape {shape}, schema {f['dtype']} {want}")
            n = 1
            for s in shape:
                n *= s
            if len(value["data"]) != n * sizes[value["dtype"]]:
                raise ValueError(f"{name}.{f['name']}: {len(value['data'])} bytes for shape {shape}")
        elif f["type"] == "str" and "enum" in f and value not in f["enum"]:
            raise ValueError(f"{name}.{f['name']}: {value!r} not in {f['enum']}")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--agent", default="raw0")
    p.add_argument("--from", dest="start", type=float, nargs=2, default=[0.0, 0.0], metavar=("X", "Y"))
    p.add_argument("--to", type=float, nargs=2, default=[5.0, 0.0], metavar=("X", "Y"))
    p.add_argument("--timeout-s", type=float, default=30.0)
    a = p.parse_args(argv)
    pub_addr = os.environ.get("FOOTFALL_BROKER_PUB", "tcp://127.0.0.1:7600")
    sub_addr = os.environ.get("FOOTFALL_BROKER_SUB", "tcp://127.0.0.1:7601")
    ctx = zmq.Context.instance()
    pub, sub = ctx.socket(zmq.PUB), ctx.socket(zmq.SUB)
    for s in (pub, sub):
        s.setsockopt(zmq.LINGER, 0)
    pub.connect(pub_addr)
    sub.connect(sub_addr)
    for topic in ("gait/frames", "diagnostics", "planner/footsteps", "terrain/mesh"):
        sub.setsockopt(zmq.SUBSCRIBE, frame(topic))
    # Readiness (messages/README.md): a private probe comes back through the broker.
    probe = f"_probe/raw-{os.getpid()}"
    sub.setsockopt(zmq.SUBSCRIBE, frame(probe))
    deadline = time.monotonic() + 10.0
    while True:
        pub.send_multipart([frame(probe), b"x"])
        if sub.poll(20) and sub.recv_multipart()[0] == frame(probe):
            break
        if time.monotonic() > deadline:
            print(f"raw_agent: no broker at {pub_addr} / {sub_addr}", file=sys.stderr)
            return 1
    sub.setsockopt(zmq.UNSUBSCRIBE, frame(probe))
    ready_fd = os.environ.get("FOOTFALL_READY_FD")
    if ready_fd:
        os.write(int(ready_fd), b"ready\n")
        os.close(int(ready_fd))

    # nav/path is a stream topic: send it once the terrain node is up, which its latched
    # terrain/mesh (re-sent by the broker to every new subscriber) proves.
    deadline = time.monotonic() + a.timeout_s
    while not (sub.poll(100) and sub.recv_multipart()[0].startswith(b"terrain/mesh\0")):
        if time.monotonic() > deadline:
            print("raw_agent: no terrain node on the bus (no terrain/mesh)", file=sys.stderr)
            return 1

    now = time.time_ns()
    header = {"version": schema("Header")["wire_version"], "type": "PathRequest", "seq": 0, "stamp_ns": now,
              "wall_ns": now, "agent": a.agent, "frame_id": "world", "latched": False}
    body = body_from_schema("PathRequest", {"waypoints_xy": array_f8([a.start, a.to]), "request_id": 1})
    pub.send_multipart([frame("nav/path"), msgpack.packb([header, body], use_bin_type=True)])

    frames, steps, status = 0, set(), ""
    deadline = time.monotonic() + a.timeout_s
    while time.monotonic() < deadline:
        if not sub.poll(100):
            continue
        topic_frame, payload = sub.recv_multipart()
        head, body = msgpack.unpackb(payload, raw=False)
        if head.get("agent") != a.agent:
            continue
        if topic_frame.startswith(b"gait/frames\0"):
            check_body("JointFrame", body)
            frames += 1
            steps.add(body["step_index"])
        elif topic_frame.startswith(b"planner/footsteps\0") and body["status"] != "planning":
            status = body["status"]
        elif topic_frame.startswith(b"diagnostics\0"):
            if body.get("field") == "done":
                print(f"raw_agent {a.agent}: plan {status}, {frames} frames, steps {min(steps)}..{max(steps)}",
                      flush=True)
                return 0
            if body.get("field") == "invariants":
                print(f"raw_agent {a.agent}: {body['node']}: {body['reason']}", file=sys.stderr, flush=True)
            elif body.get("level") == "error":
                print(f"raw_agent {a.agent}: {body['node']}: {body['reason']}", file=sys.stderr, flush=True)
                return 1
    print(f"raw_agent {a.agent}: the walk did not finish within {a.timeout_s} s ({frames} frames)", file=sys.stderr)
    return 1


if __name__ == "__main__":
    sys.exit(main())
