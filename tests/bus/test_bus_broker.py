"""The broker over real sockets: exact topic matching, last-value cache per agent, replays,
counters, malformed frames."""

from __future__ import annotations

import dataclasses

import numpy as np

from footfall.bus.transport import topic_frame
from footfall.msg import (
    TOPICS, BrokerStatsMsg, ClockMsg, GroundProfileMsg, Header,
)
from footfall.msg.samples import sample


def _h(agent="", latched=False, seq=0):
    return Header(agent=agent, latched=latched, seq=seq)


def test_exact_topic_matching_guards_zeromq_prefix_matching(broker, recv_all):
    sub = broker.client("planner/footsteps", "a/b")
    pub = broker.client()
    for topic in ("planner/footsteps_debug", "planner/footsteps/x", "a/bc", "a", "a/b", "planner/footsteps"):
        pub.publish(topic, ClockMsg(stamp_ns=len(topic)), header=_h())
    got = recv_all(sub, 2)
    assert sorted(g.topic for g in got) == ["a/b", "planner/footsteps"]
    assert sub.recv(0.2) is None


def test_late_joiner_gets_every_latched_topic_for_every_agent_at_once(broker):
    pub = broker.client()
    sent = {}
    for topic, info in TOPICS.items():
        if not info.latched:
            continue
        for agent in ("a1", "a2", "a3"):
            msg = sample(info.type)
            payload = pub.publish(topic, msg, header=dataclasses.replace(msg.header, agent=agent))
            sent[(topic, agent)] = payload
    pub.publish("gait/frames", sample(TOPICS["gait/frames"].type), header=_h())   # stream: not cached
    # Make sure the broker has everything (a probe through it comes after the traffic).
    pub.wait_ready(5.0)
    late = broker.client(*(t for t, i in TOPICS.items() if i.latched), "gait/frames")
    got = {}
    while len(got) < len(sent):
        raw = late.recv_raw(5.0)
        assert raw is not None, f"missing {set(sent) - set(got)}"
        assert raw.replay and raw.topic != "gait/frames"
        got[(raw.topic, late.decode(raw, TOPICS[raw.topic].type).header.agent)] = raw.payload
    assert got == sent
    assert late.recv_raw(0.2) is None


def test_cache_keeps_the_last_message_per_agent(broker, recv_all):
    pub = broker.client()
    prof = sample(GroundProfileMsg)
    for seq in range(3):
        pub.publish("terrain/profile", dataclasses.replace(prof, request_id=seq),
                    header=_h("a1", True, seq))
    pub.publish("terrain/profile", prof, header=_h("a2", True))
    pub.wait_ready(5.0)
    late = broker.client("terrain/profile")
    got = {g.msg.header.agent: g.msg.request_id for g in recv_all(late, 2)}
    assert got == {"a1": 2, "a2": prof.request_id}


def test_existing_subscriber_drops_replays_it_already_holds(broker):
    first = broker.client("terrain/profile")
    pub = broker.client()
    pub.publish("terrain/profile", sample(GroundProfileMsg), header=_h("a1", True))
    assert first.recv(5.0).raw.replay is False
    second = broker.client("terrain/profile")          # triggers a replay to both
    assert second.recv(5.0).raw.replay is True
    third = broker.client("terrain/profile")           # and another replay to all three
    assert third.recv(5.0).raw.replay                  # sent once to every subscriber of the topic
    assert first.recv(0.3) is None                     # first held it already: both replays dropped
    assert second.recv(0.3) is None


def test_raw_subscribers_without_dedupe_see_the_replay(broker):
    raw_sub = broker.client("terrain/profile", dedupe_replays=False)
    pub = broker.client()
    pub.publish("terrain/profile", sample(GroundProfileMsg), header=_h("a1", True))
    live = raw_sub.recv_raw(5.0)
    assert live is not None and not live.replay
    broker.client("terrain/profile")
    again = raw_sub.recv_raw(5.0)
    assert again is not None and again.replay and again.payload == live.payload


def test_subscribe_all_gets_cache_and_private_probe_topics_stay_hidden(broker):
    pub = broker.client()
    pub.publish("terrain/profile", sample(GroundProfileMsg), header=_h("a1", True))
    pub.wait_ready(5.0)
    everything = broker.client(ready=False)
    everything.subscribe_all()
    everything.wait_ready(5.0)
    topics = set()
    while True:
        raw = everything.recv_raw(0.3)
        if raw is None:
            break
        topics.add(raw.topic)
    assert "terrain/profile" in topics
    assert not any(t.startswith("_") for t in topics)


def test_stats_answer_at_once_and_count_messages_and_malformed_frames(broker):
    pub = broker.client()
    for i in range(5):
        pub.publish("gait/frames", sample(TOPICS["gait/frames"].type), header=_h(seq=i))
    pub.publish_frames(b"no-terminator", b"x")          # not a footfall topic frame
    pub.publish_frames(topic_frame("x/y") + b"junk", b"x")
    pub.wait_ready(5.0)
    stats_sub = broker.client("broker/stats", ready=False)
    stats_sub.wait_ready(5.0)
    msg = stats_sub.recv(5.0).msg
    assert isinstance(msg, BrokerStatsMsg)
    i = msg.topics.index("gait/frames")
    assert int(msg.messages[i]) == 5 and msg.types[i] == "JointFrame" and not msg.latched[i]
    assert int(msg.bytes[i]) > 5 * 500
    assert msg.malformed == 2
    assert not any(t.startswith("_") for t in msg.topics)


def test_stats_rates_follow_the_traffic(broker_factory):
    b = broker_factory(stats_period_s=0.2)
    pub = b.client()
    sub = b.client("broker/stats")
    rates = []
    for _ in range(3):
        got = sub.recv(5.0)
        for i in range(20):
            pub.publish("x/rate", ClockMsg(stamp_ns=i), header=_h(seq=i))
        if "x/rate" in got.msg.topics:
            rates.append(float(got.msg.rate_hz[got.msg.topics.index("x/rate")]))
    assert rates and max(rates) > 0


def test_large_latched_mesh_round_trips_through_the_cache(broker):
    from footfall.msg import TerrainMeshMsg
    rng = np.random.default_rng(4)
    v = rng.normal(size=(200_000, 3))
    f = rng.integers(0, len(v), size=(400_000, 3), dtype=np.uint32)
    pub = broker.client()
    pub.publish("terrain/mesh", TerrainMeshMsg(vertices=v, faces=f, name="big"), header=_h("", True))
    pub.wait_ready(5.0)
    late = broker.client("terrain/mesh")
    got = late.recv(10.0)
    assert got.raw.replay and np.array_equal(got.msg.vertices, v) and np.array_equal(got.msg.faces, f)


def test_replay_filter_keeps_a_replay_only_for_state_not_yet_held():
    from footfall.bus import RawMessage, ReplayFilter
    from footfall.bus.codec import encode
    v1 = encode(sample(GroundProfileMsg), header=_h("a1", True, 1))
    v2 = encode(sample(GroundProfileMsg), header=_h("a1", True, 2))
    other = encode(sample(GroundProfileMsg), header=_h("a2", True, 1))
    f = ReplayFilter()
    assert f.accept(RawMessage("terrain/profile", v2, 0, False))      # live v2
    assert not f.accept(RawMessage("terrain/profile", v1, 0, True))   # an older replay: dropped
    assert not f.accept(RawMessage("terrain/profile", v2, 0, True))   # a copy of what we hold
    assert f.accept(RawMessage("terrain/profile", other, 0, True))    # another agent: new state
    assert f.accept(RawMessage("terrain/profile", v1, 0, False))      # live always passes
