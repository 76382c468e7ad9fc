"""10,000 fuzzed and mutated payloads into a running node process: no crash, every bad one
counted and reported once per cause, valid traffic unaffected."""

from __future__ import annotations

import msgpack
import numpy as np

from footfall.bus.codec import decode, encode
from footfall.msg import ClockMsg, GroundProfileMsg, Header, HeartbeatMsg, InvalidMessage, JointFrameMsg
from footfall.msg.samples import sample

N_FUZZ = 10_000
N_VALID = 200
TOPICS = {"echo/in": ClockMsg, "terrain/profile": GroundProfileMsg, "gait/frames": JointFrameMsg}


def _structured(rng, cls):
    """Well-formed MessagePack with one semantically bad field."""
    head, body = msgpack.unpackb(encode(sample(cls)))
    key = list(body)[int(rng.integers(len(body)))]
    choice = int(rng.integers(8))
    if choice == 0:
        body[key] = float("nan")
    elif choice == 1:
        body[key] = "x" * int(rng.integers(0, 300))
    elif choice == 2:
        body[key] = {"dtype": "<f8", "shape": [int(rng.integers(1, 2**40)), 3], "data": b"\0" * 24}
    elif choice == 3:
        del body[key]
    elif choice == 4:
        head = {**head, "version": int(rng.integers(2, 255))}
    elif choice == 5:
        head = {**head, "type": "Skeleton"}
    elif choice == 6:
        body[key] = [None] * int(rng.integers(0, 50))
    else:
        body[key] = -(2**63)
    return msgpack.packb([head, body], use_bin_type=True)


def _mutate(rng, base: bytes, cls) -> bytes:
    kind = int(rng.integers(6))
    data = bytearray(base)
    if kind == 0:                                         # bit flips
        for _ in range(int(rng.integers(1, 9))):
            i = int(rng.integers(len(data)))
            data[i] ^= 1 << int(rng.integers(8))
        return bytes(data)
    if kind == 1:                                         # truncation
        return bytes(data[: int(rng.integers(len(data)))])
    if kind == 2:                                         # random bytes
        return rng.bytes(int(rng.integers(0, 300)))
    if kind == 3:                                         # byte overwritten with a type marker
        i = int(rng.integers(len(data)))
        data[i] = int(rng.choice([0xC1, 0xDD, 0xDF, 0xC6, 0xDB, 0xCB, 0xC0, 0x90, 0x80]))
        return bytes(data)
    if kind == 4:                                         # insertion / trailing garbage
        i = int(rng.integers(len(data) + 1))
        return bytes(data[:i] + rng.bytes(int(rng.integers(1, 8))) + data[i:])
    return _structured(rng, cls)


def _cause(payload: bytes, cls) -> tuple[str, str] | None:
    try:
        decode(payload, cls, topic="t")
    except InvalidMessage as exc:
        return exc.field, exc.code
    return None


def test_ten_thousand_fuzzed_payloads_into_a_running_node(broker, spawn):
    rng = np.random.default_rng(20261213)
    node = spawn("run", "tests.bus.echo_node:EchoNode", "--name", "fuzzed",
                 "--broker-pub", broker.pub_addr, "--broker-sub", broker.sub_addr,
                 "--param", "heartbeat_period_s=0.1", "--log-level", "ERROR")
    watch = broker.client("echo/out", "heartbeat", "diagnostics")
    pub = broker.client()
    bases = {t: encode(sample(c)) for t, c in TOPICS.items()}
    names = list(TOPICS)
    valid_fuzz, causes, sent = 0, set(), 0
    valid_every = N_FUZZ // N_VALID
    for i in range(N_FUZZ):
        topic = names[int(rng.integers(len(names)))]
        payload = _mutate(rng, bases[topic], TOPICS[topic])
        cause = _cause(payload, TOPICS[topic])
        if cause is None:
            valid_fuzz += 1
        else:
            causes.add((topic, *cause))
        pub.publish_raw(topic, payload)
        sent += 1
        if i % valid_every == 0:                          # valid traffic, interleaved
            k = i // valid_every
            pub.publish("echo/in", ClockMsg(stamp_ns=10**6 + k), header=Header(seq=k))
            sent += 1
    invalid = N_FUZZ - valid_fuzz
    assert invalid > 9000 and len(causes) > 20

    echoed, diagnostics, beat = [], [], None
    while beat is None or beat.received + beat.handler_errors + beat.dropped < sent:
        got = watch.recv(30.0)
        assert got is not None, f"node went quiet; last heartbeat {beat}"
        if got.topic == "echo/out":
            echoed.append(got.msg.stamp_ns)
        elif got.topic == "diagnostics" and got.msg.node == "fuzzed":
            diagnostics.append(got.msg)
        elif got.topic == "heartbeat" and isinstance(got.msg, HeartbeatMsg) and got.msg.node == "fuzzed":
            beat = got.msg
    assert beat.dropped == invalid
    assert beat.received + beat.handler_errors == N_VALID + valid_fuzz
    ours = [s for s in echoed if 10**6 <= s < 10**6 + N_VALID]
    assert ours == [10**6 + k for k in range(N_VALID)]      # valid traffic: all, in order
    reported = {(d.topic, d.field) for d in diagnostics if d.reason.startswith("dropped")}
    assert len([d for d in diagnostics if d.reason.startswith("dropped")]) == len(causes)
    assert reported == {(t, f) for t, f, _ in causes}
    # Still alive and serving after the storm, then a clean stop.
    pub.publish("echo/in", ClockMsg(stamp_ns=42), header=Header())
    while True:
        got = watch.recv(10.0)
        assert got is not None
        if got.topic == "echo/out" and got.msg.stamp_ns == 42:
            break
    code, err = node.terminate()
    assert code == 0, err
