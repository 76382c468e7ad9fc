"""`footfall topic hz`'s estimate on synthetic receive times: exact for a steady stream, 1 / the
mean interval for an irregular one, and not fooled by a window that opens inside a publisher's
catch-up burst or a receiver's drained backlog."""

from __future__ import annotations

import re

import numpy as np
import pytest

from footfall.cli.topic import hz_report

LINE = re.compile(r"average rate: (\S+) Hz  min: (\S+) ms  max: (\S+) ms  std dev: (\S+) ms"
                  r"  window: (\d+)\Z")


def _parse(line: str) -> tuple[float, float, float, float, int]:
    m = LINE.match(line)
    assert m, line
    return float(m[1]), float(m[2]), float(m[3]), float(m[4]), int(m[5])


def _deadline_stream(n: int, period_s: float, stall_at_s: float, stall_s: float,
                     rng: np.random.Generator) -> np.ndarray:
    """Send times (s) of a publisher on the schedule k * period_s that stops for ``stall_s`` at
    ``stall_at_s`` and then sends everything due back to back (5 us apart), with 20 us jitter."""
    due = np.arange(n) * period_s
    t = due + rng.uniform(0.0, 20e-6, n)
    late = (due >= stall_at_s) & (due < stall_at_s + stall_s)
    t[late] = stall_at_s + stall_s + 5e-6 * np.arange(int(late.sum()))
    return np.maximum.accumulate(t)


def _ns(t_s: np.ndarray) -> list[int]:
    return [int(round(x * 1e9)) for x in t_s]


def test_a_steady_stream_reports_its_rate_and_the_whole_window():
    rng = np.random.default_rng(1)
    t = np.arange(1001) * 1e-3 + rng.normal(0.0, 50e-6, 1001)
    rate, lo, hi, std, window = _parse(hz_report(_ns(np.sort(t))))
    assert window == 1000 and abs(rate - 1000.0) < 1.0
    dts = np.diff(np.sort(t)) * 1e3
    assert abs(lo - dts.min()) < 1e-3 and abs(hi - dts.max()) < 1e-3 and abs(std - dts.std()) < 1e-3


@pytest.mark.parametrize("stall_ms", [20, 70, 150])
def test_a_window_opening_inside_a_catch_up_burst_reports_the_stream_rate(stall_ms):
    rng = np.random.default_rng(stall_ms)
    t = _deadline_stream(3000, 1e-3, stall_at_s=0.5, stall_s=stall_ms / 1e3, rng=rng)
    # the window (the last 1001 receipts) opens on the 10th message of the catch-up burst
    first = int(np.searchsorted(t, 0.5 + stall_ms / 1e3)) + 10
    window = t[first:first + 1001]
    plain = 1000 / (window[-1] - window[0])
    assert plain > 1000.0 * (1 + 0.8 * (stall_ms - 10) / 1e3)   # what 1 / mean interval says
    rate, _, _, _, n = _parse(hz_report(_ns(window)))
    assert n == 1000 and abs(rate - 1000.0) < 2.0


@pytest.mark.parametrize("seed", range(5))
def test_a_drained_backlog_at_the_front_does_not_inflate_the_rate(seed):
    # the receiver was asleep for 100 ms (100 messages queued), then drained them 5 us apart,
    # preempted now and then for 2-10 ms on a loaded machine, until it caught up
    rng = np.random.default_rng(seed)
    arrive = np.arange(1001) * 1e-3 + rng.uniform(0.0, 30e-6, 1001)
    read, now = [], 0.1
    for a in arrive:
        now = max(now, a) + 5e-6
        if a < 0.15 and rng.random() < 0.1:
            now += rng.uniform(2e-3, 10e-3)
        read.append(now)
    plain = 1000 / (read[-1] - read[0])
    assert plain > 1080.0                                    # what 1 / mean interval says
    rate, _, _, _, _ = _parse(hz_report(_ns(np.array(read))))
    assert abs(rate - 1000.0) < 2.0


def test_bursts_inside_the_window_and_periodic_bursts_cost_little():
    rng = np.random.default_rng(3)
    # a catch-up burst in the middle of the window: the ends are on time, so the rate is exact
    t = _deadline_stream(1001, 1e-3, stall_at_s=0.4, stall_s=0.07, rng=rng)
    assert abs(_parse(hz_report(_ns(t)))[0] - 1000.0) < 0.5
    # five agents on one topic, each at 200 Hz, sent together every 5 ms (1000 messages/s):
    # the window may open anywhere in a tick's burst (at most 4 extra intervals in 1000)
    t = (np.repeat(np.arange(400) * 5e-3, 5) + np.tile(np.arange(5) * 4e-6, 400)
         + np.repeat(rng.uniform(0.0, 20e-6, 400), 5))
    for offset in range(5):
        rate, _, _, _, _ = _parse(hz_report(_ns(t[500 + offset:1505])))
        assert abs(rate - 1000.0) < 5.0, offset


def test_an_irregular_stream_keeps_its_whole_window():
    # Poisson arrivals: no stall to find, so the rate is exactly 1 / the mean interval
    rng = np.random.default_rng(4)
    for _ in range(50):
        t = np.cumsum(rng.exponential(1e-3, 1001))
        ns = _ns(t)
        rate, _, _, _, _ = _parse(hz_report(ns))
        assert abs(rate - 1000 / ((ns[-1] - ns[0]) / 1e9)) < 2e-3


def test_fewer_than_two_messages():
    assert hz_report([]) == "no new messages" and hz_report([5]) == "no new messages"
