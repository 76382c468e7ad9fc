"""Schemas from messages/ travel with the recording; older revisions of a type still decode."""

from __future__ import annotations

import json
import subprocess

import msgpack
import numpy as np
from mcap.reader import make_reader
from recproc import footfall

from footfall.bus.codec import decode, encode, peek_header
from footfall.msg import MESSAGE_TYPES, TOPICS, Header, HeartbeatMsg
from footfall.recording import BagWriter, iter_messages, schemas
from footfall.recording.decode import to_plain


def _heartbeat(seq: int) -> HeartbeatMsg:
    return HeartbeatMsg(header=Header(type="Heartbeat", seq=seq, stamp_ns=10 + seq, agent="a1"),
                        node="planner", state="ready", pid=42, uptime_s=1.5, received=7,
                        published=3, dropped=1, handler_errors=0, timer_late=2,
                        publishes=("planner/footsteps",), subscribes=("terrain/profile",))


def test_channel_schema_is_the_types_file_from_messages(tmp_path, monkeypatch):
    messages = tmp_path / "messages"
    messages.mkdir()
    text = json.dumps({"name": "Heartbeat", "revision": 1, "fields": {"node": {"type": "str"}}})
    (messages / "Heartbeat.json").write_text(text)
    monkeypatch.setattr(schemas, "MESSAGES_DIR", messages)
    schemas.schema_for_type.cache_clear()
    try:
        path = tmp_path / "run.mcap"
        with BagWriter(path, schema_for=schemas.schema_for) as writer:
            for seq in range(3):
                writer.write("heartbeat", encode(_heartbeat(seq)), log_time_ns=100 + seq,
                             publish_time_ns=10 + seq, type_name="Heartbeat")
            writer.write("odd/topic", b"\x01\x02", log_time_ns=200, publish_time_ns=0,
                         type_name="NoSuchType")
    finally:
        schemas.schema_for_type.cache_clear()
    channels = {m.topic: m.channel for m in iter_messages(path)}
    beat = channels["heartbeat"]
    assert beat.schema_name == "Heartbeat" and beat.schema_data == text.encode()
    assert beat.schema_encoding == schemas.SCHEMA_ENCODING
    assert beat.metadata == {"type": "Heartbeat", "revision": str(HeartbeatMsg.REVISION)}
    assert channels["odd/topic"].schema_name == "" and channels["odd/topic"].metadata == {"type": "NoSuchType"}
    with open(path, "rb") as handle:  # the standard reader sees the same schema
        summary = make_reader(handle).get_summary()
    assert [s.data for s in summary.schemas.values()] == [text.encode()]


def test_schema_names_cannot_escape_messages_dir():
    for name in ("", "../etc/passwd", "a/b", ".hidden"):
        assert schemas.schema_for_type(name) is None


def test_an_older_revision_of_a_type_decodes_with_defaults(tmp_path):
    """An older writer's Heartbeat had only node, state and uptime_s (fields are only ever added
    at the end, with defaults): its recording must still decode today, the new fields taking
    their defaults; and a newer writer's extra field is ignored."""
    rng = np.random.default_rng(13)
    current = _heartbeat(0)
    head, body = msgpack.unpackb(encode(current), raw=False)
    old_body = {k: body[k] for k in ("node", "state", "uptime_s")}
    newer_body = dict(body, added_later=float(rng.normal()))
    path = tmp_path / "old.mcap"
    old_schema = schemas.TopicSchema(name="Heartbeat", encoding=schemas.SCHEMA_ENCODING,
                                     data=json.dumps({"fields": list(old_body)}).encode(), revision=0)
    with BagWriter(path, schema_for=lambda _t, _ty: old_schema) as writer:
        for i, payload_body in enumerate((old_body, newer_body)):
            payload = msgpack.packb([dict(head, seq=i), payload_body], use_bin_type=True)
            writer.write("heartbeat", payload, log_time_ns=1000 + i, publish_time_ns=10,
                         type_name="Heartbeat")
    proc = subprocess.run(footfall("bag", "cat", str(path), "--json"), capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    old, newer = (json.loads(line)["message"] for line in proc.stdout.splitlines())
    assert old["node"] == "planner" and old["uptime_s"] == 1.5
    assert old["received"] == 0 and old["publishes"] == [] and old["pid"] == 0  # the defaults
    assert newer["received"] == 7 and "added_later" not in newer
    assert newer["header"]["seq"] == 1


def test_every_golden_message_records_and_cats(tmp_path):
    """The committed golden payload of every message type (messages/golden) goes into a
    recording with its schema and comes out of `bag cat --json` decoded as its type."""
    topic_of = {info.type.WIRE_NAME: name for name, info in TOPICS.items()}
    golden = {cls.WIRE_NAME: schemas.MESSAGES_DIR / "golden" / f"{cls.WIRE_NAME}.r{cls.REVISION}.msgpack"
              for cls in MESSAGE_TYPES}
    path = tmp_path / "golden.mcap"
    with BagWriter(path, schema_for=schemas.schema_for) as writer:
        for i, (name, file) in enumerate(sorted(golden.items())):
            payload = file.read_bytes()
            writer.write(topic_of.get(name, f"golden/{name}"), payload, log_time_ns=1000 + i,
                         publish_time_ns=peek_header(payload).stamp_ns, type_name=name)
    proc = subprocess.run(footfall("bag", "cat", str(path), "--json"), capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    lines = [json.loads(line) for line in proc.stdout.splitlines()]
    assert [line["message"]["header"]["type"] for line in lines] == sorted(golden)
    for line, (name, file) in zip(lines, sorted(golden.items())):
        assert "$undecodable" not in line["message"]
        assert line["message"] == json.loads(json.dumps(to_plain(decode(file.read_bytes()))))
    channels = {m.channel.schema_name: m.channel for m in iter_messages(path)}
    assert set(channels) == set(golden)
    for name, channel in channels.items():
        assert channel.schema_data == (schemas.MESSAGES_DIR / f"{name}.json").read_bytes()
