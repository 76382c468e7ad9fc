"""The broker's capture copy (cache and counters) is bounded: when its reader falls behind, the
copy drops and counts, and forwarding never waits."""

from __future__ import annotations

from footfall.bus import Broker, Bus
from footfall.msg import ClockMsg, Header


def test_a_full_capture_queue_drops_and_counts_but_forwarding_goes_on():
    # The broker's Python side is not running (run() never called): only the C proxy forwards,
    # so the capture queue of 8 messages fills at once.
    broker = Broker(pub_bind="tcp://127.0.0.1:*", sub_bind="tcp://127.0.0.1:*", capture_hwm=8)
    buses = []
    try:
        sub = Bus(pub_addr=broker.pub_addr, sub_addr=broker.sub_addr)
        pub = Bus(pub_addr=broker.pub_addr, sub_addr=broker.sub_addr)
        buses += [sub, pub]
        sub.subscribe("clock", ClockMsg)
        sub.wait_ready(10.0)
        pub.wait_ready(10.0)        # its path to the broker is up too: nothing is lost before it
        n = 3000
        for k in range(n):
            pub.publish("clock", ClockMsg(stamp_ns=k), header=Header(seq=k))
        got = []
        while len(got) < n:
            r = sub.recv(5.0)
            assert r is not None, f"forwarding stalled after {len(got)} of {n}"
            got.append(r.msg.stamp_ns)
        assert got == list(range(n))
        broker._count_capture_drops()
        # Every message is two frames; at most 8 messages (plus the probes before) were kept.
        assert 2 * n - 2 * 8 <= broker.capture_dropped <= broker._sockets.captured_frames + 2 * n
        assert broker.stats().capture_dropped == broker.capture_dropped
        clock = broker._topics.get(b"clock\0")     # none kept at all when probes filled the queue
        assert (clock.messages if clock else 0) < n
    finally:
        for b in buses:
            b.close()
        broker.close()


def test_a_keeping_up_broker_reports_no_capture_drops(broker_factory, recv_all):
    b = broker_factory(stats_period_s=0.05)
    sub = b.client("clock")
    pub = b.client()
    for k in range(500):
        pub.publish("clock", ClockMsg(stamp_ns=k), header=Header(seq=k))
    assert [m.msg.stamp_ns for m in recv_all(sub, 500)] == list(range(500))
    stats = b.client("broker/stats")
    for _ in range(100):                       # stats every 50 ms: until one has counted all 500
        got = stats.recv(5.0)
        assert got is not None
        counts = dict(zip(got.msg.topics, got.msg.messages.tolist()))
        if counts.get("clock") == 500:
            break
    assert counts.get("clock") == 500
    assert got.msg.capture_dropped == 0
