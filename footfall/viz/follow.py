""""Camera follows": each browser's camera travels with the selected walker at a fixed offset.

The viewer owns the offset. Every browser's camera looks at the walker's target point and sits
at ``target + offset``; the offset starts at ``FOLLOW_OFFSET_M`` (behind-left, above) and
changes only when the user orbits or zooms. Both are sent in one atomic message window per
browser, as absolute values, never as a step added to what the browser last reported.

Why (a drift seen in the real pipeline, found while taking the README's screenshot): viser's
``camera.position`` setter sends the position and then the shifted look-at as two messages. When
the render thread lost the GIL between them (the node's receive thread decoding frames), viser's
event loop sent them in two websocket windows about 17 ms apart; the browser rendered a frame in
between and reported its camera *torn*: the new position with the old look-at. The old follow
added ``target - reported look-at`` to the reported position, so a torn report added the
walker's last step to the offset again, and the framing drifted by a different amount each run.

The cameras are placed on viser's event loop, the thread that takes in the browsers' reports,
never on the render thread. viser keeps one camera state per browser: a report replaces it, and
the position and look-at setters write into it (the position setter also moves the look-at).
Run from another thread, a setter could write between a report's arrival and its callbacks'
reads, and the callbacks would see a pair the browser never reported (the new position with the
reported look-at: off by the walker's last steps, 0.16 m once in CI). On the event loop the
setters and the report callbacks take turns.

Reports from the browser still matter: they carry the user's orbit and zoom. A report is taken
as the user's when its position is none of the positions the follow sent recently and the
browser has already shown (in an earlier report) that it applied its placement; then its
``position - look_at`` is the new offset. A report of the server's initial camera is not the
user's: viser resets a browser to it on its own schedule, which on a loaded machine can come
after the placement (and even after the browser applied it); such a report, like any report
made before the browser applied its placement, has the browser placed again at the next update.
"""

from __future__ import annotations

import collections
import dataclasses
import logging
import threading

import numpy as np
import viser

log = logging.getLogger(__name__)

FOLLOW_OFFSET_M = np.array([-2.0, -3.2, 1.6])     # camera from the walker: behind-left, above
TARGET_BELOW_PELVIS_M = 0.45                       # look at the hips' height minus this
SENT_KEPT = 90             # positions remembered per browser (~3 s of follow at 30 Hz)
SAME_POSITION_M = 1e-6     # a report this close to a sent position is the follow's own


def follow_target(pelvis_m: np.ndarray) -> np.ndarray:
    """The point the camera looks at, (3,) metres: 0.45 m below the pelvis (about knee
    height), so the whole body and the ground it walks on are framed."""
    return np.asarray(pelvis_m, dtype=np.float64) - (0.0, 0.0, TARGET_BELOW_PELVIS_M)


@dataclasses.dataclass(slots=True)
class _Browser:
    """What the follow knows of one connected browser."""

    client: viser.ClientHandle
    offset_m: np.ndarray | None = None       # camera - target, None until placed on a walker
    acked: bool = False                      # a report since the placement showed it applied
    user_offset_m: np.ndarray | None = None  # the user's orbit/zoom, not yet taken over
    replace: bool = False                    # not where the follow put it: place it again
    sent_m: collections.deque = dataclasses.field(
        default_factory=lambda: collections.deque(maxlen=SENT_KEPT))

    def is_own(self, position_m: np.ndarray) -> bool:
        return any(np.abs(position_m - p).max() <= SAME_POSITION_M for p in self.sent_m)


class CameraFollow:
    """Per-browser follow state of one viser server; ``update`` is called by the render thread,
    the report callbacks run on viser's event loop."""

    def __init__(self, server: viser.ViserServer) -> None:
        self._server = server
        self._lock = threading.Lock()
        self._browsers: dict[int, _Browser] = {}
        server.on_client_connect(self._connected)
        server.on_client_disconnect(self._disconnected)

    # viser's event loop ---------------------------------------------------------------------
    async def _connected(self, client: viser.ClientHandle) -> None:
        # viser calls this after the browser's first camera report (its camera can be set from
        # then on), before that report's on_update callbacks.
        with self._lock:
            self._browsers[client.client_id] = _Browser(client)
        client.camera.on_update(self._reported)

    async def _disconnected(self, client: viser.ClientHandle) -> None:
        with self._lock:
            self._browsers.pop(client.client_id, None)

    async def _reported(self, camera: viser.CameraHandle) -> None:
        """Classify a camera report. Async, so it runs on the event loop right after viser
        stored the report: the two reads see that report, not a later one."""
        position, look_at = np.array(camera.position), np.array(camera.look_at)
        with self._lock:
            browser = self._browsers.get(camera.client.client_id)
            if browser is None or browser.offset_m is None:
                return                  # not placed yet: the placement overrides it
            if browser.is_own(position):
                browser.acked, browser.replace = True, False   # where the follow put it
            elif browser.acked and not self._is_initial(position, look_at):
                # Made after the browser applied the placement, and not a position the
                # follow sent: the user moved the camera.
                browser.user_offset_m = position - look_at
            else:
                # Made before the browser applied the placement, or viser reset it to the
                # initial camera: place it again.
                browser.replace = True

    def _is_initial(self, position_m: np.ndarray, look_at_m: np.ndarray) -> bool:
        initial = self._server.initial_camera
        return bool(np.abs(position_m - np.asarray(initial.position)).max() <= SAME_POSITION_M
                    and np.abs(look_at_m - np.asarray(initial.look_at)).max() <= SAME_POSITION_M)

    # render thread ----------------------------------------------------------------------------
    def offsets_m(self) -> dict[int, np.ndarray]:
        """The camera offset from the walker target of each placed browser, (3,) metres."""
        with self._lock:
            return {cid: b.offset_m.copy() for cid, b in self._browsers.items()
                    if b.offset_m is not None}

    def update(self, target_m: np.ndarray, *, moved: bool) -> int:
        """Put the cameras on ``target_m`` (3,) metres: a browser not placed yet always (at
        FOLLOW_OFFSET_M, whether the view plays or is paused), the others when ``moved`` (the
        walker's frame on screen changed), keeping the offset the user gave them. The moves run on
        viser's event loop, soon after this returns. Returns the number of cameras moved."""
        target = np.asarray(target_m, dtype=np.float64)
        sends = []
        with self._lock:
            for browser in self._browsers.values():
                if browser.offset_m is None:
                    browser.offset_m, browser.acked = FOLLOW_OFFSET_M.copy(), False
                elif browser.replace:
                    browser.replace = False
                elif browser.user_offset_m is not None:
                    browser.offset_m, browser.user_offset_m = browser.user_offset_m, None
                    log.debug("browser %d: camera offset now %s", browser.client.client_id,
                              browser.offset_m.round(3))
                    if not moved:
                        continue        # it is already where the user put it
                elif not moved:
                    continue
                position = target + browser.offset_m
                browser.sent_m.append(position)
                sends.append((browser.client, position))
        if sends:
            try:
                self._server.get_event_loop().call_soon_threadsafe(_place_all, sends, target)
            except RuntimeError:            # the server's event loop is closed: it is stopping
                return 0
        return len(sends)


def _place_all(sends: list, target_m: np.ndarray) -> None:
    for client, position in sends:
        _place(client, position, target_m)


def _place(client: viser.ClientHandle, position_m: np.ndarray, look_at_m: np.ndarray) -> None:
    """Camera at ``position_m`` looking at ``look_at_m`` (both (3,) metres), in one atomic
    window, so the browser applies both before it renders (and reports) again.

    viser's setters skip a value close to the one the server holds, and what it holds may be a
    stale report of the browser (the camera has moved on since): then the value is sent after
    a nudge away from it, in the same window, so it always reaches the browser."""
    cam = client.camera
    with client.atomic():
        # position first: viser's position setter moves the look-at along with it
        for name, value in (("position", position_m), ("look_at", look_at_m)):
            if np.allclose(getattr(cam, name), value):
                setattr(cam, name, value + 1e-3 * (1.0 + np.abs(value)))
            setattr(cam, name, value)
