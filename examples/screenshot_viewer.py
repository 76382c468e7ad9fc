"""Take the README's screenshot of the live viewer (docs/img/viewer.png), reproducibly.

It starts the real pipeline with the real launcher (`footfall launch launch/demo.yaml
scenario:=fig10a agents:=0` on a fresh broker, the viewer on a free port), opens the page in
headless Chromium (software WebGL, driven over the DevTools protocol by
tests/browser/browser_cdp.py), sends agent a0 along the scenario's own path (footfall.client),
pauses the view when the streamed walk reaches ``--at-s``, reloads the page (so the viewer
frames it afresh behind-left of the walker), steps frame by frame to exactly that instant, zooms
in with the mouse wheel, waits until the page shows the instant and has stopped changing, and
writes the screenshot. Two runs give the same picture to within a pixel (edges), but for the
lag and planning-time figures. Every process it started is stopped before it exits.

    .venv/bin/python examples/screenshot_viewer.py                     # docs/img/viewer.png
    .venv/bin/python examples/screenshot_viewer.py --scenario upstairs --at-s 3 --out /tmp/v.png

Needs /usr/bin/chromium and the [viz] extra; takes 15-40 s on a shared 2-core machine
(software WebGL fades the scene in slowly). Exit 0 and one line naming the file written;
otherwise one line on stderr and exit 1 (2 for bad arguments).
"""

from __future__ import annotations

import argparse
import contextlib
import pathlib
import re
import signal
import sys
import tempfile
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests" / "browser"))     # browser_cdp: the browser tier's CDP driver

from browser_cdp import Browser, CdpError, save_png  # noqa: E402
from browser_helpers import canvas_region, dismiss_notifications, leg_mask  # noqa: E402
from footfall.client import Client  # noqa: E402
from footfall.errors import FootfallError  # noqa: E402
from footfall.launch.testing import LaunchRun, free_broker, free_tcp_port  # noqa: E402

AGENT = "a0"
MIN_LEG_PX = 150            # the skeleton drawn at full strength (viser fades a new scene in)
STATUS_RX = r"(live|paused|playing) at [0-9.]+x · t = ([0-9.]+) s"


class ShotError(Exception):
    """A step that did not happen in time: one line for the user."""


def parse_size(text: str) -> tuple[int, int]:
    m = re.fullmatch(r"(\d+)x(\d+)", text.strip())
    if not m or not (320 <= int(m[1]) <= 4000 and 240 <= int(m[2]) <= 4000):
        raise argparse.ArgumentTypeError(f"{text!r}: give WIDTHxHEIGHT in pixels, e.g. 1400x860")
    return int(m[1]), int(m[2])


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):
        """Bad arguments: one line and exit code 2 (argparse would print its usage too)."""
        self.exit(2, f"screenshot_viewer: error: {message}\n")


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    p = _Parser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=pathlib.Path, default=ROOT / "docs" / "img" / "viewer.png",
                   help="PNG to write (default: docs/img/viewer.png of this repository)")
    p.add_argument("--scenario", default="fig10a", help="a scenario of config/terrains (default fig10a)")
    p.add_argument("--size", type=parse_size, default=(1400, 860), help="page size, WIDTHxHEIGHT (1400x860)")
    p.add_argument("--at-s", type=float, default=2.3,
                   help="walk time of the picture, s since the walk's first frame (default 2.3: "
                        "fig10a's walker on its third stair)")
    p.add_argument("--zoom-clicks", type=int, default=6,
                   help="mouse-wheel clicks zooming the camera in on the walker (default 6; 0 = the "
                        "viewer's own framing; negative zooms out)")
    p.add_argument("--timeout-s", type=float, default=120.0, help="bound of each wait (default 120)")
    a = p.parse_args(argv)
    if not (np.isfinite(a.at_s) and a.at_s > 0):
        p.error(f"--at-s {a.at_s}: must be a walk time > 0 s")
    if not a.out.parent.is_dir():
        p.error(f"--out {a.out}: no such directory {a.out.parent}")
    from footfall.terrain.spec import load_terrain
    try:
        a.spec = load_terrain(a.scenario)      # a typo is reported before anything starts
    except FootfallError as exc:
        p.error(f"--scenario: {exc}")
    return a


def status(page) -> tuple[str, float] | None:
    """(mode, walk time s) of the panel's status line, None before the first frame."""
    text = page.eval("document.body.innerText")
    m = re.search(STATUS_RX, text or "")
    return (m[1], float(m[2])) if m else None


def click_button(page, label: str, times: int = 1) -> None:
    """Click a viser panel button by its label (viser sends the click to the node)."""
    found = page.eval(f"""(() => {{
        const b = [...document.querySelectorAll('button')].find(b => b.innerText.trim() === {label!r});
        if (!b) return false;
        for (let i = 0; i < {times}; i++) b.click();
        return true; }})()""")
    if not found:
        raise ShotError(f"the viewer's panel has no {label!r} button")


def wait_status(page, js_condition: str, what: str, timeout_s: float) -> tuple[str, float]:
    """Wait in the page until the status line's ``mode`` and ``t`` (s) satisfy ``js_condition``."""
    js = (f"(() => {{ const m = document.body.innerText.match(/{STATUS_RX}/); if (!m) return false;"
          f" const mode = m[1], t = parseFloat(m[2]); return {js_condition}; }})()")
    if not page.wait_for(js, timeout_s=timeout_s):
        raise ShotError(f"the viewer's status never showed {what} within {timeout_s:g} s (last: {status(page)})")
    return status(page)


def settled_shot(page, timeout_s: float) -> np.ndarray:
    """Screenshots until two in a row are identical with the skeleton drawn in full colour
    (viser fades a scene in for seconds in software WebGL); each screenshot is the wait."""
    deadline = time.monotonic() + timeout_s
    last = None
    while True:
        dismiss_notifications(page)
        shot = page.screenshot()
        legs = int(leg_mask(canvas_region(page, shot)).sum())
        if last is not None and legs >= MIN_LEG_PX and np.array_equal(shot, last):
            return shot
        if time.monotonic() > deadline:
            raise ShotError(f"the page did not settle within {timeout_s:g} s ({legs} skeleton pixels)")
        last = shot


def zoom(page, clicks: int) -> None:
    """Mouse-wheel clicks on the middle of the 3-D view (the camera dollies toward the walker,
    its look-at point while it follows)."""
    rect = page.canvas_rect()
    if rect is None:
        raise ShotError("the viewer page has no canvas to zoom")
    x, y = rect["x"] + rect["width"] / 2, rect["y"] + rect["height"] / 2
    for _ in range(abs(clicks)):
        page.send("Input.dispatchMouseEvent", {"type": "mouseWheel", "x": x, "y": y, "deltaX": 0,
                                               "deltaY": -100 if clicks > 0 else 100})


def step_to(page, target_s: float, fps: float, timeout_s: float) -> float:
    """Step the paused view one frame a click until it shows walk time ``target_s``. One click
    at a time, each waited for on the status line: viser's client coalesces rapid updates of
    one control, so a burst of clicks would step fewer frames than it clicked."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        _, shown = wait_status(page, "mode === 'paused'", "paused", timeout_s)
        n = round((target_s - shown) * fps)
        if n == 0:
            return shown
        click_button(page, ">" if n > 0 else "<")
        with contextlib.suppress(ShotError):       # a lost click is clicked again
            wait_status(page, f"Math.abs(t - {shown}) > {0.5 / fps}", f"a step from t = {shown:.2f} s", 5.0)
    raise ShotError(f"stepping frames did not reach t = {target_s:.2f} s (it shows {status(page)})")


def reopen(page, timeout_s: float) -> None:
    """Reload the page, so the viewer frames it afresh: a browser the viewer has not seen is
    placed at ``viewer.FOLLOW_OFFSET_M`` from the walker, from nothing but the pose on screen.
    (Since cf3a8d4 a camera that followed the whole walk ends framed the same way; the reload
    keeps the picture independent of how the live stream arrived.)"""
    page.eval("window.__ffShotOld = true")
    page.send("Page.reload", {"ignoreCache": True})
    deadline = time.monotonic() + timeout_s
    while True:
        with contextlib.suppress(CdpError):        # the old document is going away meanwhile
            if page.wait_for("!window.__ffShotOld && document.querySelector('canvas')", timeout_s=1.0):
                return
        if time.monotonic() > deadline:
            raise ShotError(f"the reloaded viewer page drew no canvas within {timeout_s:g} s")


def take(a: argparse.Namespace) -> str:
    spec = a.spec
    width, height = a.size
    pub, sub = free_broker()
    port = free_tcp_port()
    with contextlib.ExitStack() as stack:
        launch = LaunchRun("launch/demo.yaml", f"scenario:={a.scenario}", "agents:=0", f"port:={port}",
                           "--broker-pub", pub, "--broker-sub", sub, cwd=str(ROOT))
        stack.callback(launch.close)
        try:
            launch.wait_for(r"processes ready", timeout_s=a.timeout_s)
        except AssertionError:
            tail = [line for line in launch.lines if line.strip()][-1:] or ["(no output)"]
            raise ShotError(f"the launch did not get ready within {a.timeout_s:g} s; it said: {tail[0]}") from None
        profile = pathlib.Path(stack.enter_context(tempfile.TemporaryDirectory(prefix="ff-shot-")))
        browser = Browser(profile)
        stack.callback(browser.close)
        page = browser.open(f"http://127.0.0.1:{port}/", width=width, height=height)
        if not page.wait_for("document.querySelector('canvas')", timeout_s=a.timeout_s):
            raise ShotError("the viewer page drew no canvas")
        client = stack.enter_context(Client(broker_pub=pub, broker_sub=sub, ready_timeout_s=a.timeout_s))

        walk = client.walk(AGENT, spec.path.waypoints_xy, start_s_m=spec.start_s_m, goal_s_m=spec.goal_s_m)
        plan = walk.plan(timeout_s=a.timeout_s)
        if plan.status != "complete":
            raise ShotError(f"the plan of {a.scenario} is {plan.status}")
        stamps = []
        for frame in walk.frames(timeout_s=a.timeout_s):
            stamps.append(frame.t_s)
            if frame.t_s >= a.at_s:
                click_button(page, "Play / pause")     # the view stops at the instant on screen
                break
        else:
            raise ShotError(f"the walk ended at t = {stamps[-1] if stamps else 0:.2f} s, before --at-s {a.at_s:g}")
        fps = 1.0 / float(np.median(np.diff(stamps))) if len(stamps) > 2 else 60.0
        target = round(a.at_s * fps) / fps
        wait_status(page, "mode === 'paused'", "paused", a.timeout_s)
        reopen(page, a.timeout_s)
        settled_shot(page, a.timeout_s)            # faded in: the browser has told viser its camera
        step_to(page, target + 1.0 / fps, fps, a.timeout_s)   # at least one frame change: the
        shown = step_to(page, target, fps, a.timeout_s)        # viewer frames the new page
        settled_shot(page, a.timeout_s)
        zoom(page, a.zoom_clicks)
        shot = settled_shot(page, a.timeout_s)
        if shot.shape[:2] != (height, width):
            raise ShotError(f"the screenshot is {shot.shape[1]}x{shot.shape[0]}, not {width}x{height}")
        save_png(shot, a.out)
        launch.terminate()
        code = launch.wait(timeout_s=60)
        if code != 0:
            raise ShotError(f"the launch exited with code {code} when stopped")
    return f"wrote {a.out} ({width}x{height}, {a.scenario} at t = {shown:.2f} s)"


def _terminate(signum, frame) -> None:
    raise SystemExit(f"screenshot_viewer: error: stopped by signal {signum}")   # unwinds: cleanup runs


def main(argv: list[str] | None = None) -> int:
    a = parse_args(argv)
    signal.signal(signal.SIGTERM, _terminate)
    try:
        print(take(a), flush=True)
    except (ShotError, FootfallError, CdpError, OSError, TimeoutError) as exc:
        print(f"screenshot_viewer: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("screenshot_viewer: error: interrupted", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
