"""A real headless Chromium driven over the Chrome DevTools Protocol (no browser downloads).

Used by the browser tests and by the screenshot script of docs/viewer.md. Readiness is read
from Chromium's own "DevTools listening on ws://..." line; page conditions are awaited inside
the page (a promise polling on its own timers), so Python never sleeps to synchronise.
"""

from __future__ import annotations

import base64
import io
import itertools
import json
import os
import pathlib
import selectors
import shutil
import signal
import subprocess
import time

import numpy as np
from PIL import Image
from websockets.sync.client import connect

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--use-gl=swiftshader", "--enable-unsafe-swiftshader", "--mute-audio",
         "--disable-dev-shm-usage", "--remote-debugging-port=0", "--remote-allow-origins=*")


class CdpError(RuntimeError):
    pass


class Browser:
    """One Chromium process with a fresh profile in ``profile_dir``; ``close()`` kills it."""

    def __init__(self, profile_dir: pathlib.Path, *, timeout_s: float = 30.0) -> None:
        self.proc = subprocess.Popen(
            [CHROMIUM, *FLAGS, f"--user-data-dir={profile_dir}", "about:blank"],
            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True)
        self.ws_url = self._read_ws_url(timeout_s)
        self.ws = connect(self.ws_url, max_size=None, open_timeout=timeout_s)
        self._ids = itertools.count(1)
        self.events: list[dict] = []

    def _read_ws_url(self, timeout_s: float) -> str:
        sel = selectors.DefaultSelector()
        sel.register(self.proc.stderr, selectors.EVENT_READ)
        deadline = time.monotonic() + timeout_s
        buf = b""
        try:
            while time.monotonic() < deadline:
                if not sel.select(timeout=max(deadline - time.monotonic(), 0.0)):
                    break
                chunk = os.read(self.proc.stderr.fileno(), 65536)
                if not chunk:
                    break
                buf += chunk
                for line in buf.decode(errors="replace").splitlines():
                    if line.startswith("DevTools listening on "):
                        return line.split(" on ", 1)[1].strip()
        finally:
            sel.close()
        self.close()
        raise CdpError(f"chromium did not report a DevTools endpoint: {buf[-2000:]!r}")

    def send(self, method: str, params: dict | None = None, *, session: str | None = None,
             timeout_s: float = 30.0) -> dict:
        msg_id = next(self._ids)
        msg = {"id": msg_id, "method": method, "params": params or {}}
        if session is not None:
            msg["sessionId"] = session
        self.ws.send(json.dumps(msg))
        deadline = time.monotonic() + timeout_s
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                raise CdpError(f"{method}: no reply within {timeout_s} s")
            reply = json.loads(self.ws.recv(timeout=left))
            if reply.get("id") == msg_id:
                if "error" in reply:
                    raise CdpError(f"{method}: {reply['error']}")
                return reply.get("result", {})
            self.events.append(reply)

    def open(self, url: str, *, width: int = 1024, height: int = 640) -> "Page":
        target = self.send("Target.createTarget", {"url": "about:blank"})["targetId"]
        session = self.send("Target.attachToTarget", {"targetId": target, "flatten": True})["sessionId"]
        page = Page(self, session, target)
        page.send("Emulation.setDeviceMetricsOverride",
                  {"width": width, "height": height, "deviceScaleFactor": 1, "mobile": False})
        page.send("Page.enable")
        page.send("Runtime.enable")
        page.send("Page.navigate", {"url": url})
        return page

    def close(self) -> None:
        try:
            if getattr(self, "ws", None) is not None:
                self.ws.close()
        finally:
            if self.proc.poll() is None:
                os.killpg(self.proc.pid, signal.SIGKILL)
            self.proc.wait(timeout=10)
            if self.proc.stderr:
                self.proc.stderr.close()


class Page:
    def __init__(self, browser: Browser, session: str, target_id: str = "") -> None:
        self.browser = browser
        self.session = session
        self.target_id = target_id

    def close(self) -> None:
        """Close the tab (its websockets close with it)."""
        self.browser.send("Target.closeTarget", {"targetId": self.target_id})

    def send(self, method: str, params: dict | None = None, **kw) -> dict:
        return self.browser.send(method, params, session=self.session, **kw)

    def eval(self, expression: str, *, timeout_s: float = 30.0):
        res = self.send("Runtime.evaluate", {"expression": expression, "awaitPromise": True,
                                             "returnByValue": True}, timeout_s=timeout_s + 5)
        if "exceptionDetails" in res:
            raise CdpError(f"page error: {res['exceptionDetails']}")
        return res["result"].get("value")

    def wait_for(self, condition_js: str, *, timeout_s: float = 30.0) -> bool:
        """True once ``condition_js`` is truthy in the page, False after ``timeout_s``."""
        js = f"""new Promise((resolve) => {{
            const t0 = performance.now();
            const poll = () => {{
                let ok = false;
                try {{ ok = !!({condition_js}); }} catch (e) {{ ok = false; }}
                if (ok) resolve(true);
                else if (performance.now() - t0 > {timeout_s * 1000}) resolve(false);
                else setTimeout(poll, 50);
            }};
            poll();
        }})"""
        return bool(self.eval(js, timeout_s=timeout_s))

    def screenshot(self) -> np.ndarray:
        """The page as (h, w, 3) uint8 RGB."""
        data = self.send("Page.captureScreenshot", {"format": "png"})["data"]
        return np.asarray(Image.open(io.BytesIO(base64.b64decode(data))).convert("RGB"))

    def click(self, x: float, y: float) -> None:
        for kind in ("mouseMoved", "mousePressed", "mouseReleased"):
            self.send("Input.dispatchMouseEvent", {"type": kind, "x": x, "y": y,
                                                   "button": "left" if kind != "mouseMoved" else "none",
                                                   "clickCount": 1 if kind != "mouseMoved" else 0})

    def canvas_rect(self) -> dict:
        """Bounding box of the largest canvas (the 3-D view), CSS pixels."""
        return self.eval("""(() => {
            const cs = [...document.querySelectorAll('canvas')];
            if (!cs.length) return null;
            const c = cs.reduce((a, b) => (a.width * a.height >= b.width * b.height ? a : b));
            const r = c.getBoundingClientRect();
            return {x: r.x, y: r.y, width: r.width, height: r.height};
        })()""")


def non_background_fraction(image: np.ndarray, *, tolerance: int = 12) -> float:
    """Share of pixels that differ from the image's most common colour (the background)."""
    flat = image.reshape(-1, 3).astype(np.int16)
    values, counts = np.unique(flat[:: max(len(flat) // 20000, 1)], axis=0, return_counts=True)
    background = values[np.argmax(counts)]
    diff = np.abs(flat - background).max(axis=1)
    return float((diff > tolerance).mean())


def save_png(image: np.ndarray, path: pathlib.Path) -> None:
    Image.fromarray(image).save(path)
