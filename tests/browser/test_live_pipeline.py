"""The page of a running pipeline: `footfall launch launch/headless.yaml` + `footfall run visualiser`.

Real processes on a fresh broker, a real headless Chromium. The test asks for a walk on the bus,
waits on the frames it sees there (never a sleep), checks the canvas is not blank and that the
skeleton moves between two screenshots, then clicks the terrain and expects a nav/path message.
"""

from __future__ import annotations

import os
import pathlib
import select
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from browser_cdp import non_background_fraction
from browser_helpers import canvas_region, canvas_shot, dismiss_notifications, leg_mask, save
from footfall.bus.client import Bus
from footfall.launch.testing import LaunchRun, free_broker, free_tcp_port
from footfall.msg import Header, JointFrameMsg, PathRequestMsg

pytestmark = pytest.mark.browser


def _wait_ready(proc: subprocess.Popen, fd: int, timeout_s: float) -> None:
    ready, _, _ = select.select([fd], [], [], timeout_s)
    assert ready and os.read(fd, 64).startswith(b"ready"), \
        f"visualiser not ready in {timeout_s} s (exit {proc.poll()})"


@pytest.fixture()
def pipeline(tmp_path):
    pub, sub = free_broker()
    port = free_tcp_port()
    launch = LaunchRun("launch/headless.yaml", "terrain:=flat", "agents:=0", "--broker-pub", pub,
                       "--broker-sub", sub, cwd=str(_repo()))
    procs = []
    try:
        launch.wait_for(r"processes ready", timeout_s=60)
        r, w = os.pipe()
        env = dict(os.environ, FOOTFALL_READY_FD=str(w))
        vis = subprocess.Popen(
            [sys.executable, "-m", "footfall.cli.main", "run", "visualiser", "--param", f"port={port}",
             "--param", f"stats_out={tmp_path / 'vis.json'}", "--broker-pub", pub, "--broker-sub", sub],
            env=env, pass_fds=(w,), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
            process_group=0)
        os.close(w)
        procs.append(vis)
        _wait_ready(vis, r, 60)
        os.close(r)
        bus = Bus(pub_addr=pub, sub_addr=sub)
        bus.subscribe("gait/frames", JointFrameMsg)
        bus.subscribe("nav/path", PathRequestMsg)
        bus.wait_ready(10)
        yield {"bus": bus, "url": f"http://127.0.0.1:{port}/", "vis": vis,
               "stats": tmp_path / "vis.json"}
        bus.close()
    finally:
        for p in procs:
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGTERM)
            try:
                assert p.wait(timeout=20) == 0, p.stderr.read().decode()[-2000:]
            finally:
                if p.poll() is None:
                    os.killpg(p.pid, signal.SIGKILL)
                p.stderr.close()
        launch.terminate()
        assert launch.wait(timeout_s=30) == 0, launch.output()[-3000:]
        launch.close()


def _repo():
    return pathlib.Path(__file__).resolve().parents[2]


def _frames(bus: Bus, count: int, timeout_s: float) -> list:
    """Wait for ``count`` gait/frames on the bus (other topics are skipped)."""
    got, deadline = [], time.monotonic() + timeout_s
    while len(got) < count:
        left = deadline - time.monotonic()
        assert left > 0, f"only {len(got)} of {count} gait/frames within {timeout_s} s"
        rec = bus.recv(timeout_s=left)
        if rec is not None and rec.topic == "gait/frames":
            got.append(rec.msg)
    return got


def _walk_request(bus: Bus, agent: str = "a0") -> None:
    from footfall.terrain.spec import load_terrain
    spec = load_terrain("flat")
    bus.publish("nav/path", PathRequestMsg(waypoints_xy=np.ascontiguousarray(spec.path.waypoints_xy),
                                           start_s_m=spec.start_s_m, goal_s_m=spec.goal_s_m),
                header=Header(agent=agent))


def _policies(pid: int) -> dict[str, int]:
    """Scheduling policy (/proc stat field 41) of every thread of ``pid``, by thread id."""
    out = {}
    for task in pathlib.Path(f"/proc/{pid}/task").iterdir():
        try:
            out[task.name] = int((task / "stat").read_text().rsplit(")", 1)[1].split()[38])
        except (OSError, IndexError):
            continue        # a thread that just ended
    return out


def test_live_page_shows_the_walk_and_a_click_sends_nav_path(pipeline, browser):
    bus = pipeline["bus"]
    # The node yields to the pipeline: all its threads (viser's and ZeroMQ's too) under SCHED_IDLE.
    policies = _policies(pipeline["vis"].pid)
    assert len(policies) >= 3 and set(policies.values()) == {os.SCHED_IDLE}, policies
    page = browser.open(pipeline["url"])
    assert page.wait_for("document.querySelector('canvas')", timeout_s=30)
    # The terrain comes from the broker's latched cache; wait until it has faded in fully.
    first = canvas_shot(page, min_fraction=0.05)
    assert non_background_fraction(canvas_region(page, first)) >= 0.05, "canvas stayed blank"

    _walk_request(bus)
    _frames(bus, 60, timeout_s=30)            # the walk is streaming through the visualiser
    shot_a = canvas_shot(page, min_leg_px=40, timeout_s=30)
    _frames(bus, 45, timeout_s=10)            # later in the walk (0.75 s at 60 fps)
    legs_a = leg_mask(canvas_region(page, shot_a))
    # The node runs under SCHED_IDLE, so on a busy machine its screen lags the bus: screenshots
    # until the skeleton has moved on (each one is itself the wait), up to 30 s.
    deadline = time.monotonic() + 30
    while True:
        dismiss_notifications(page)
        shot_b = page.screenshot()
        legs_b = leg_mask(canvas_region(page, shot_b))
        moved = (legs_a ^ legs_b).sum()
        if moved > 0.3 * min(legs_a.sum(), legs_b.sum()) or time.monotonic() > deadline:
            break
    save(shot_a, "live_a.png")
    save(shot_b, "live_b.png")
    assert legs_a.sum() >= 40 and legs_b.sum() >= 40, "no skeleton on the live page"
    assert moved > 0.3 * min(legs_a.sum(), legs_b.sum()), "the skeleton did not move within 30 s"

    # Click on the ground: a terrain-coloured pixel of the view (sand, saturated enough).
    region_top = int(0.2 * shot_b.shape[0])
    region = canvas_region(page, shot_b)
    r, g, b = (region[..., k].astype(int) for k in range(3))
    sand = (r - b > 25) & (r - b < 90) & (g > b) & (r < 235) & ~leg_mask(region)
    ys, xs = np.nonzero(sand)
    assert len(ys) > 100, "no terrain pixels to click on"
    k = int(np.argmin((ys - np.median(ys)) ** 2 + (xs - np.median(xs)) ** 2))
    page.click(float(xs[k]), float(ys[k] + region_top))
    deadline = time.monotonic() + 15
    request = None
    while request is None and time.monotonic() < deadline:
        rec = bus.recv(timeout_s=max(deadline - time.monotonic(), 0.01))
        if rec is not None and rec.topic == "nav/path" and rec.msg.header.agent == "a0" \
                and rec.msg.request_id > 0:
            request = rec.msg
    assert request is not None, "clicking the terrain sent no nav/path"
    goal = request.waypoints_xy[-1]
    assert np.isfinite(request.waypoints_xy).all() and len(request.waypoints_xy) == 2
    assert -1.0 < goal[1] < 1.0, f"goal {goal} is off the 1.5 m wide flat strip"
