""""Camera follows" in a real headless Chromium: the camera keeps its offset from the walker
through a bursty stream, keeps the user's zoom, and a browser that connects while the view is
paused is framed on the walker at once.

The camera is read from the browser's own reports (viser's ``ViewerCameraMessage``, world
frame): every report the browser makes after its placement is recorded, so a single torn or
drifted frame fails the test, not only the end state.

The drift these tests catch needs the render thread to lose the GIL between the two camera
messages of one move (viser then sends them in separate websocket windows and the browser
renders, and reports, between them). The real visualiser has a receive thread decoding frames
for that; here a receive thread drains a crowd's frames through the real codec and adapter
while the followed walker's frames come in bursts, and the interpreter's switch interval is
shortened for the duration so the threads interleave as finely as a loaded node's do.
"""

from __future__ import annotations

import contextlib
import sys
import threading
import time

import numpy as np
import pytest

from browser_helpers import real_walk
from footfall.bus.codec import decode, encode
from footfall.msg import POINT_NAMES, Header, JointFrameMsg
from footfall.viz.adapt import ViewerFeed
from footfall.viz.follow import FOLLOW_OFFSET_M, follow_target
from footfall.viz.geometry import POINTS
from footfall.viz.viewer import Viewer

pytestmark = pytest.mark.browser

VIEW_TO_WIRE = np.array([POINTS.index(n) for n in POINT_NAMES])
TOL_M = 1e-4
RECEIVERS = 2            # busy receive threads


class CameraReports:
    """Every camera report of every browser of a viser server: (client id, position, look_at)."""

    def __init__(self, server) -> None:
        self.cv = threading.Condition()
        self.reports: list[tuple[int, np.ndarray, np.ndarray]] = []

        async def connected(client) -> None:
            async def reported(cam) -> None:
                with self.cv:
                    self.reports.append((client.client_id, np.array(cam.position), np.array(cam.look_at)))
                    self.cv.notify_all()
            client.camera.on_update(reported)
        server.on_client_connect(connected)

    def wait(self, predicate, what: str, timeout_s: float = 30.0):
        """The first report (cid, position, look_at) for which ``predicate`` holds."""
        with self.cv:
            seen = 0

            def found():
                nonlocal seen
                for r in self.reports[seen:]:
                    seen += 1
                    if predicate(*r):
                        return r
                return None
            hit = self.cv.wait_for(found, timeout=timeout_s)
            assert hit, f"no camera report {what} within {timeout_s} s (last: {self.reports[-1:]})"
            return hit

    def since(self, index: int) -> list[tuple[int, np.ndarray, np.ndarray]]:
        with self.cv:
            return list(self.reports[index:])


def _frame_msg(pose, agent: str, seq: int) -> bytes:
    msg = JointFrameMsg(t_s=pose.stamp_ns / 1e9, step_index=pose.step_index, phase=pose.phase,
                        support=pose.support, pelvis_position_m=pose.positions_m[0],
                        pelvis_rpy_rad=np.zeros(3), joint_angles_rad=pose.angles_rad,
                        toe_angles_rad=pose.toe_angles_rad,
                        points_m=np.ascontiguousarray(pose.positions_m[VIEW_TO_WIRE]))
    return encode(msg, header=Header(seq=seq, stamp_ns=10**9 + pose.stamp_ns, agent=agent))


@contextlib.contextmanager
def busy_receiver(viewer, poses, *, agents: int = 4):
    """A receive thread that decodes and feeds a crowd's frames (not the followed walker's)
    as fast as it can, with the switch interval shortened: the GIL changes hands often."""
    wire = [_frame_msg(p, f"crowd{k}", i) for k in range(agents) for i, p in enumerate(poses[:60])]
    feed, stop = ViewerFeed(viewer), threading.Event()

    def run():
        k = 0
        while not stop.is_set():
            feed.handle(decode(wire[k % len(wire)], JointFrameMsg))
            k += 1
    old = sys.getswitchinterval()
    threads = [threading.Thread(target=run, name=f"busy-receiver-{k}", daemon=True) for k in range(RECEIVERS)]
    sys.setswitchinterval(1e-6)
    for thread in threads:
        thread.start()
    try:
        yield
    finally:
        stop.set()
        for thread in threads:
            thread.join(timeout=10)
        sys.setswitchinterval(old)


def feed_in_bursts(viewer, poses, rng, *, fps: float = 60.0) -> None:
    """The walker's frames in blocks of 1-15, each block at once and the blocks on the walk's
    own schedule (the gait generator's frames as a loaded visualiser receives them)."""
    t0, k = time.monotonic(), 0
    while k < len(poses):
        n = int(rng.integers(1, 16))
        for pose in poses[k:k + n]:
            viewer.add_pose("a0", pose)
        k += n
        time.sleep(max(0.0, t0 + k / fps - time.monotonic()))   # sleep-ok: paces the stream


@pytest.fixture()
def live(browser):
    """A viewer (not started) on the upstairs terrain, its camera reports recorded."""
    _, _, _, walk = real_walk("upstairs")
    v = Viewer(port=0, gui=True, track_capacity=len(walk.poses) + 100)
    reports = CameraReports(v.server)
    v.set_terrain(walk.terrain_vertices_m, walk.terrain_faces)
    pages: list = []
    try:
        yield v, reports, walk.poses, pages
    finally:
        for page in pages:
            page.close()
        v.close()


def _open(browser, v, pages, *, width=480, height=360):
    """A page on the viewer (small: software WebGL draws it faster, so it reports more often)."""
    page = browser.open(v.url, width=width, height=height)
    pages.append(page)
    return page


def _placed_on(pose, offset=FOLLOW_OFFSET_M):
    target = follow_target(pose.positions_m[0])
    return lambda cid, p, la: np.abs(la - target).max() < TOL_M and np.abs(p - la - offset).max() < TOL_M


def test_the_follow_keeps_the_camera_offset_through_bursty_frames(live, browser):
    v, reports, poses, pages = live
    rng = np.random.default_rng(41)
    v.add_pose("a0", poses[0])
    v.start()
    _open(browser, v, pages)
    reports.wait(lambda *r: True, "from the new browser")
    v.add_pose("a0", poses[1])      # a frame change after it connected (as the old viewer needed)
    cid, _, _ = reports.wait(_placed_on(poses[1]), "placing the camera behind-left of the walker")
    start = len(reports.since(0))
    with busy_receiver(v, poses):
        feed_in_bursts(v, poses[2:], rng)
    last = follow_target(poses[-1].positions_m[0])
    reports.wait(lambda c, p, la: np.abs(la - last).max() < TOL_M, "on the walker's last frame")
    walked = reports.since(start)
    offsets = np.array([p - la for _, p, la in walked])
    worst = np.abs(offsets - FOLLOW_OFFSET_M).max(axis=1)
    assert worst.max() < TOL_M, (f"{np.count_nonzero(worst >= TOL_M)} of {len(walked)} camera reports"
                                 f" off the follow offset, by up to {worst.max():.3f} m")
    assert len(walked) >= 8, f"only {len(walked)} camera reports while the walker walked"


def test_the_users_zoom_is_kept_while_the_camera_follows(live, browser):
    v, reports, poses, pages = live
    rng = np.random.default_rng(42)
    half = len(poses) // 2
    v.add_pose("a0", poses[0])
    v.start()
    page = _open(browser, v, pages, width=900, height=600)
    cid, _, _ = reports.wait(_placed_on(poses[0]), "placing the camera")
    v.playback.pause()           # the walker stands still while the user zooms
    rect = page.canvas_rect()
    for _ in range(4):
        page.send("Input.dispatchMouseEvent", {"type": "mouseWheel", "x": rect["x"] + rect["width"] / 3,
                                               "y": rect["y"] + rect["height"] / 2, "deltaX": 0, "deltaY": -100})
    reports.wait(lambda c, p, la: c == cid and np.linalg.norm(p - la) < 0.9 * np.linalg.norm(FOLLOW_OFFSET_M),
                 "zoomed in")
    v.playback.go_live()
    feed_in_bursts(v, poses[1:half], rng)
    held = v.camera_follow.offsets_m()[cid]
    feed_in_bursts(v, poses[half:], rng)
    _, p, la = reports.wait(_placed_on(poses[-1], v.camera_follow.offsets_m()[cid]),
                            "on the walker's last frame at the zoomed offset")
    offset = p - la
    assert np.linalg.norm(offset) < 0.9 * np.linalg.norm(FOLLOW_OFFSET_M), "the zoom was undone"
    # a dolly keeps the direction: the camera is still behind-left of the walker, only nearer
    unit = FOLLOW_OFFSET_M / np.linalg.norm(FOLLOW_OFFSET_M)
    assert np.abs(offset / np.linalg.norm(offset) - unit).max() < 1e-3
    assert np.abs(offset - held).max() < TOL_M, "the offset changed while the walker walked"


def test_a_browser_that_connects_while_paused_is_framed_on_the_walker(live, browser):
    """Ticks are driven here (the viewer is not started): the paused frame is drawn before the
    browser connects, and nothing on screen changes after that."""
    v, reports, poses, pages = live
    for pose in poses[:90]:
        v.add_pose("a0", pose)
    v.playback.scrub(poses[40].stamp_ns)      # paused, on a frame that is not the newest
    v.tick(0.0)
    assert v.agents["a0"].shown_stamp_ns == poses[40].stamp_ns and v.playback.mode == "paused"
    _open(browser, v, pages)
    placed, deadline = _placed_on(poses[40]), time.monotonic() + 30.0
    while True:
        v.tick(1 / 30)
        assert v.agents["a0"].shown_stamp_ns == poses[40].stamp_ns     # the screen is still
        with reports.cv:        # each turn waits on the browser's reports, up to one tick
            if reports.cv.wait_for(lambda: any(placed(*r) for r in reports.reports), timeout=1 / 30):
                break
        assert time.monotonic() < deadline, (
            f"the browser that connected while paused was not placed on the walker (reports: "
            f"{reports.reports[-1:]})")


def test_a_terrain_that_arrives_after_the_browser_does_not_throw_the_camera_off(live, browser):
    """viser resets a browser's camera to the first initial camera it gets; the viewer sets one
    from the start, so the terrain's framing (sent when the terrain comes) moves no camera."""
    v, reports, poses, pages = live
    terrain = v._terrain
    v._terrain, v._terrain_dirty = None, False          # as if no terrain had come yet
    v.add_pose("a0", poses[0])
    v.start()
    _open(browser, v, pages)
    reports.wait(_placed_on(poses[0]), "placing the camera")
    v.set_terrain(*terrain)
    feed_in_bursts(v, poses[1:60], np.random.default_rng(43))
    last = follow_target(poses[59].positions_m[0])
    _, p, la = reports.wait(lambda c, p, la: np.abs(la - last).max() < TOL_M, "on the walker's frame 59")
    assert np.abs(p - la - FOLLOW_OFFSET_M).max() < TOL_M, f"the camera's offset is now {p - la}"


def test_a_late_reset_to_the_initial_camera_is_not_taken_for_the_users_orbit(live, browser):
    """viser resets a browser's camera to the server's initial camera on its own schedule; on a
    loaded machine that lands after the follow placed it (the bursty test failed 3 of 3 runs at
    load 5 that way: offsets 0.15 m off, or never placed). Sent here on purpose, after the
    placement, with the walker standing still: the follow must put the camera back, at its own
    offset, not adopt the initial camera as the user's orbit."""
    v, reports, poses, pages = live
    v.add_pose("a0", poses[0])
    v.start()
    _open(browser, v, pages)
    placed = _placed_on(poses[0])
    cid, _, _ = reports.wait(placed, "placing the camera")
    init_p, init_la = np.asarray(v.server.initial_camera.position), np.asarray(v.server.initial_camera.look_at)
    assert np.abs(init_p - init_la - FOLLOW_OFFSET_M).max() > 0.01          # (a reset is visible)
    client = v.server.get_clients()[cid]

    def reset() -> None:        # on the event loop, as viser's own reset and the follow's moves
        with client.atomic():
            client.camera.position = tuple(init_p)
            client.camera.look_at = tuple(init_la)
    v.server.get_event_loop().call_soon_threadsafe(reset)
    state = {"reset": False}

    def back_after_reset(c, p, la):
        if c == cid and np.abs(p - init_p).max() < TOL_M and np.abs(la - init_la).max() < TOL_M:
            state["reset"] = True
            return False
        return state["reset"] and placed(c, p, la)
    reports.wait(back_after_reset, "back on the walker after the reset to the initial camera")
    assert np.abs(v.camera_follow.offsets_m()[cid] - FOLLOW_OFFSET_M).max() < TOL_M


def test_the_follow_moves_the_camera_on_the_event_loop_where_reports_are_read(live, browser):
    """viser's camera setters write the state a report's callbacks read; run on the render
    thread, one landed between a report's arrival and its reads once in CI (a report read as
    the new position with the old look-at, 0.16 m off). Here the event loop is held while the
    follow moves the camera: nothing may be written until the loop runs again."""
    v, reports, poses, pages = live
    v.add_pose("a0", poses[0])
    v.start()
    _open(browser, v, pages)
    cid, _, _ = reports.wait(_placed_on(poses[0]), "placing the camera")
    v.playback.pause()                   # the render thread moves no camera of its own now
    camera = v.server.get_clients()[cid].camera
    held, release = threading.Event(), threading.Event()

    def hold() -> None:
        held.set()
        release.wait(timeout=30)
    v.server.get_event_loop().call_soon_threadsafe(hold)
    try:
        assert held.wait(timeout=30), "viser's event loop did not run"
        before = camera.position.copy(), camera.look_at.copy()
        target = follow_target(poses[60].positions_m[0])
        assert v.camera_follow.update(target, moved=True) == 1
        assert np.array_equal(camera.position, before[0]) and np.array_equal(camera.look_at, before[1]), (
            "the camera state was written off the event loop")
    finally:
        release.set()
    reports.wait(lambda c, p, la: c == cid and np.abs(la - target).max() < TOL_M
                 and np.abs(p - la - FOLLOW_OFFSET_M).max() < TOL_M, "on the new target")
