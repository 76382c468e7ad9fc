"""The MCAP layer alone: exact bytes, order, standard-tool compatibility, damaged files."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from mcap.reader import make_reader

from footfall.errors import ConfigError
from footfall.recording import BagWriter, TopicSchema, iter_messages, read_info

SCHEMA = TopicSchema(name="Thing", encoding="jsonschema", data=b'{"type": "object"}', revision=3)


def _traffic(rng: np.random.Generator, n: int) -> list[tuple[str, bytes, int, int]]:
    topics = ["a/b", "a/bc", "gait/frames", "clock"]
    out = []
    t_ns = 1_700_000_000_000_000_000
    for i in range(n):
        t_ns += int(rng.integers(1, 2_000_000))
        payload = rng.bytes(int(rng.integers(0, 300))) + i.to_bytes(4, "little")
        out.append((topics[int(rng.integers(len(topics)))], payload, t_ns, t_ns - 1000))
    return out


def _write(path, traffic, **kwargs) -> None:
    with BagWriter(path, schema_for=lambda _t, _ty: SCHEMA, **kwargs) as writer:
        for topic, payload, log_ns, pub_ns in traffic:
            writer.write(topic, payload, log_time_ns=log_ns, publish_time_ns=pub_ns)


def test_round_trip_keeps_exact_bytes_times_and_order_across_topics(tmp_path):
    rng = np.random.default_rng(7)
    traffic = _traffic(rng, 5000)
    path = tmp_path / "run.mcap"
    _write(path, traffic, chunk_size_bytes=20_000)
    got = [(m.topic, m.payload, m.log_time_ns, m.publish_time_ns) for m in iter_messages(path)]
    assert got == traffic
    info = read_info(path)
    assert info.closed_cleanly and info.unreadable_tail_bytes == 0
    assert info.chunk_count > 10
    assert info.message_count == len(traffic)
    by_topic = {t.topic: t for t in info.topics}
    for topic in {t for t, *_ in traffic}:
        assert by_topic[topic].message_count == sum(1 for t, *_ in traffic if t == topic)
        assert by_topic[topic].type_name == "Thing"


def test_standard_mcap_reader_lists_our_file(tmp_path):
    rng = np.random.default_rng(8)
    traffic = _traffic(rng, 800)
    path = tmp_path / "run.mcap"
    _write(path, traffic, chunk_size_bytes=4096)
    with open(path, "rb") as handle:
        reader = make_reader(handle)
        summary = reader.get_summary()
        assert summary.statistics.message_count == len(traffic)
        schemas = {s.name: s for s in summary.schemas.values()}
        assert schemas["Thing"].data == SCHEMA.data and schemas["Thing"].encoding == "jsonschema"
        assert {c.message_encoding for c in summary.channels.values()} == {"msgpack"}
        payloads = [m.data for _s, _c, m in reader.iter_messages(log_time_order=False)]
    assert payloads == [p for _t, p, _l, _pub in traffic]


def test_empty_recording_reads_as_zero_messages(tmp_path):
    path = tmp_path / "empty.mcap"
    BagWriter(path).close()
    assert list(iter_messages(path)) == []
    info = read_info(path)
    assert info.closed_cleanly and info.message_count == 0 and info.duration_s == 0.0


def test_unclosed_file_reads_up_to_the_last_flushed_chunk(tmp_path):
    rng = np.random.default_rng(9)
    traffic = _traffic(rng, 3000)
    path = tmp_path / "open.mcap"
    writer = BagWriter(path, schema_for=lambda _t, _ty: SCHEMA)
    for topic, payload, log_ns, pub_ns in traffic[:2000]:
        writer.write(topic, payload, log_time_ns=log_ns, publish_time_ns=pub_ns)
    writer.flush()
    for topic, payload, log_ns, pub_ns in traffic[2000:]:
        writer.write(topic, payload, log_time_ns=log_ns, publish_time_ns=pub_ns)
    # Not closed: the file is what the kernel holds now (the writer's chunk in progress is not).
    data = path.read_bytes()
    copy = tmp_path / "copy.mcap"
    copy.write_bytes(data)
    got = [m.payload for m in iter_messages(copy)]
    assert got == [p for _t, p, _l, _pub in traffic[:2000]]
    info = read_info(copy)
    assert not info.closed_cleanly and info.message_count == 2000
    # Cut in the middle of the chunk: everything before that chunk is still there.
    copy.write_bytes(data[: len(data) - 7])
    assert not read_info(copy).closed_cleanly
    assert [m.payload for m in iter_messages(copy)] == got[: len(list(iter_messages(copy)))]
    writer.close()


@pytest.mark.parametrize("damage", ["garbage", "bad_magic", "flip_chunk", "zero_bytes", "text"])
def test_damaged_files_give_one_clear_error(tmp_path, damage):
    rng = np.random.default_rng(10)
    path = tmp_path / "run.mcap"
    _write(path, _traffic(rng, 2000))
    data = bytearray(path.read_bytes())
    if damage == "garbage":
        data = bytearray(rng.bytes(5000))
    elif damage == "bad_magic":
        data[1] ^= 0xFF
    elif damage == "flip_chunk":
        # The first chunk's compressed body starts shortly after the header records.
        start = bytes(data).index(b"zstd") + 16
        data[start + 40] ^= 0x55
    elif damage == "zero_bytes":
        data = bytearray()
    elif damage == "text":
        data = bytearray(b"this is not a recording\n" * 10)
    path.write_bytes(bytes(data))
    with pytest.raises(ConfigError) as caught:
        read_info(path)
    message = str(caught.value)
    assert str(path) in message and "\n" not in message
    # And the CLI: exit 2, one line, no traceback.
    proc = subprocess.run([sys.executable, "-m", "footfall.cli.main", "bag", "info", str(path)],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and str(path) in proc.stderr


def test_missing_file_is_a_clear_error(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "footfall.cli.main", "bag", "info",
                           str(tmp_path / "nope.mcap")], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and "no such recording" in proc.stderr and "Traceback" not in proc.stderr


def test_a_full_disk_is_a_clear_error():
    # /dev/full accepts the open and fails every write with ENOSPC.
    with pytest.raises(ConfigError, match=r"/dev/full: writing the recording failed: No space left"):
        writer = BagWriter("/dev/full")
        for i in range(10_000):
            writer.write("t", bytes(2000), log_time_ns=i, publish_time_ns=i)
        writer.close()


def test_any_truncation_reads_as_a_prefix(tmp_path):
    """Wherever a recording is cut (a crash at any byte), what reads is a prefix of what was
    written, and nothing raises past the magic."""
    rng = np.random.default_rng(21)
    traffic = _traffic(rng, 1500)
    full = tmp_path / "full.mcap"
    _write(full, traffic, chunk_size_bytes=8000)
    data = full.read_bytes()
    payloads = [p for _t, p, _l, _pub in traffic]
    cut_path = tmp_path / "cut.mcap"
    lengths = set()
    for cut in sorted(set(rng.integers(8, len(data), size=150).tolist())):
        cut_path.write_bytes(data[:cut])
        got = [m.payload for m in iter_messages(cut_path)]
        assert got == payloads[: len(got)], cut
        assert not read_info(cut_path).closed_cleanly
        lengths.add(len(got))
    assert len(lengths) > 5  # the cuts landed in many different chunks


def test_random_damage_is_either_read_or_a_config_error(tmp_path):
    """Bounded, careful decoding: damaged bytes anywhere never escape as another exception."""
    rng = np.random.default_rng(22)
    full = tmp_path / "full.mcap"
    _write(full, _traffic(rng, 600), chunk_size_bytes=6000)
    data = full.read_bytes()
    damaged = tmp_path / "damaged.mcap"
    outcomes = {"read": 0, "error": 0}
    for _ in range(150):
        buf = bytearray(data)
        for pos in rng.integers(8, len(buf), size=int(rng.integers(1, 4))):
            buf[pos] = int(rng.integers(256))
        damaged.write_bytes(bytes(buf))
        try:
            read_info(damaged)
            outcomes["read"] += 1
        except ConfigError as exc:
            assert str(damaged) in str(exc) and "\n" not in str(exc)
            outcomes["error"] += 1
    assert outcomes["error"] > 10
