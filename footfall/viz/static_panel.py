"""The static page's side panel: what the live view's panel shows, as plain HTML + canvas + JS.

viser leaves GUI out of its scene recordings, so a ``--static`` page gets this panel appended
to viser's single-file client: the walk's data as JSON (hip, knee, ankle and toe angles of both legs, step index,
phase and support per frame; energy and planning time per step) and ~150 lines of dependency
free JavaScript that draw the readout, a step timeline and two plots. The panel follows viser's
own playback clock, read from its time slider (``aria-valuenow``, seconds since the first
frame), so play / pause / scrub / speed in viser's bar move it; the panel's own "step < >"
and clicks on its timeline seek by writing viser's time field. Nothing is fetched: the page
opens from ``file://`` with no network.
"""

from __future__ import annotations

import json

import numpy as np

from footfall.viz import geometry as geo
from footfall.viz.walk import WalkData

PANEL_WIDTH_PX = 340
# Joint colours (hip, knee, ankle, toe); the left leg is drawn solid and the right one dashed.
JOINT_RGB = ("#3478f6", "#f0781e", "#21918c", "#a2248f")
# The plotted series, one per joint and leg (the toe joint is l/r_metatarsophalangeal).
JOINTS = ("hip", "knee", "ankle", "toe")
SERIES = ("l_hip", "l_knee", "l_ankle", "l_metatarsophalangeal",
          "r_hip", "r_knee", "r_ankle", "r_metatarsophalangeal")


def leg_angles_deg(angles_rad: np.ndarray, toe_angles_rad: np.ndarray) -> np.ndarray:
    """(k, 8) degrees in ``SERIES`` order from (k, 7) joint angles (skeleton order) and (k, 2)
    toe angles [left, right]: what both panels plot."""
    a, toes = np.degrees(angles_rad), np.degrees(toe_angles_rad)
    return np.column_stack([a[:, 1:4], toes[:, 0], a[:, 4:7], toes[:, 1]])


def panel_data(walk: WalkData, keep: list[int]) -> dict:
    """The panel's data: per kept frame and per step, rounded for size. Times are seconds from
    the first kept frame, which is the page's playback time 0."""
    poses = [walk.poses[i] for i in keep]
    t0 = poses[0].stamp_ns if poses else 0
    deg = (leg_angles_deg(np.array([p.angles_rad for p in poses]),
                          np.array([p.toe_angles_rad for p in poses]))
           if poses else np.zeros((0, len(SERIES))))
    s = walk.steps
    colors = geo.energy_colors(s.energy_j_per_kg)
    return {
        "name": walk.name, "agent": walk.agent,
        "t": [round((p.stamp_ns - t0) / 1e9, 4) for p in poses],
        # angles[j] for j in SERIES (hip, knee, ankle, toe of the left leg, then the right), degrees
        "series": list(SERIES),
        "angles": [np.round(deg[:, j], 2).tolist() for j in range(len(SERIES))],
        "step": [int(p.step_index) for p in poses],
        "phase": [str(p.phase) for p in poses],
        "support": [str(p.support) for p in poses],
        "steps": {"index": s.index.astype(int).tolist(), "left": s.left.astype(bool).tolist(),
                  "energy": np.round(s.energy_j_per_kg, 4).tolist(),
                  "planning_ms": [None if not np.isfinite(v) else round(float(v), 3)
                                  for v in s.planning_ms],
                  "color": ["#%02x%02x%02x" % tuple(int(c) for c in rgb) for rgb in colors]},
    }


def panel_html(data: dict) -> str:
    """The panel (style, markup and script) to put before ``</body>``."""
    blob = json.dumps(data, separators=(",", ":")).replace("</", "<\\/")
    return (_STYLE.replace("WIDTH", str(PANEL_WIDTH_PX)) + _MARKUP
            + f'<script id="ff-data" type="application/json">{blob}</script>\n'
            + "<script>\n" + _SCRIPT.replace("JOINT_RGB", json.dumps(JOINT_RGB))
            .replace("JOINT_NAMES", json.dumps(JOINTS)) + "</script>\n")


def add_panel(html: str, data: dict) -> str:
    """``html`` (viser's page) with the panel inserted before its ``</body>``."""
    at = html.rfind("</body>")
    if at < 0:
        raise ValueError("static page: viser's HTML has no </body> to put the panel before")
    return html[:at] + panel_html(data) + html[at:]


_STYLE = """<style>
#root { position: fixed !important; left: 0; top: 0; bottom: 0; right: WIDTHpx; width: auto !important; }
#ff-panel { position: fixed; top: 0; right: 0; bottom: 0; width: WIDTHpx; box-sizing: border-box;
  overflow-y: auto; padding: 10px 12px; background: #f8f9fa; border-left: 1px solid #ddd;
  font: 13px/1.35 system-ui, sans-serif; color: #222; }
#ff-panel h3 { margin: 4px 0 6px; font-size: 14px; }
#ff-panel .ff-box { background: #fff; border: 1px solid #e3e3e3; border-radius: 6px;
  padding: 6px 8px; margin-bottom: 8px; }
#ff-panel canvas { display: block; width: 100%; }
#ff-panel button { font: inherit; padding: 1px 8px; margin-right: 4px; }
#ff-readout b { font-variant-numeric: tabular-nums; }
.ff-legend span { display: inline-block; margin-right: 8px; white-space: nowrap; }
.ff-legend i { display: inline-block; width: 18px; height: 0; border-top: 2px solid;
  vertical-align: middle; margin-right: 3px; }
</style>
"""

_MARKUP = """<div id="ff-panel">
<h3 id="ff-title">footfall</h3>
<div class="ff-box"><div id="ff-readout">loading</div>
<div style="margin-top:5px">Step <button id="ff-prev">&lt;</button><button id="ff-next">&gt;</button>
<span style="color:#777">play / pause / scrub / speed: the bar under the view</span></div></div>
<div class="ff-box"><div>Timeline: support foot per step (click to seek)</div>
<canvas id="ff-timeline" width="600" height="56"></canvas></div>
<div class="ff-box"><div>Leg angles (deg) over walk time (s)</div>
<div class="ff-legend" id="ff-legend"></div>
<canvas id="ff-angles" width="600" height="330"></canvas></div>
<div class="ff-box"><div>Energy (J/kg, bars) and planning time (ms, dots) per step</div>
<canvas id="ff-energy" width="600" height="300"></canvas></div>
</div>
"""

_SCRIPT = r"""(function () {
const D = JSON.parse(document.getElementById("ff-data").textContent);
const COLORS = JOINT_RGB, JOINTS = JOINT_NAMES, NJ = JOINTS.length;
const n = D.t.length, T = n ? D.t[n - 1] : 0;
const ff = window.__footfall = {data: D, time: 0, frame: 0, seriesDrawn: 0, source: "none"};
document.getElementById("ff-title").textContent = "footfall · " + D.name + " · " + D.agent;
document.getElementById("ff-legend").innerHTML = JOINTS.map((j, k) =>
  `<span><i style="border-color:${COLORS[k]}"></i>L ${j}</span>` +
  `<span><i style="border-color:${COLORS[k]};border-top-style:dashed"></i>R ${j}</span>`).join("");
let ownStart = performance.now();
function viserTime() {   // viser's playback clock: its slider's value, seconds
  const el = document.querySelector("[role=slider][aria-valuenow]");
  if (!el) return null;
  const v = parseFloat(el.getAttribute("aria-valuenow"));
  return Number.isFinite(v) ? v : null;
}
function seek(t) {       // write viser's time field (a React input): it pauses and jumps there
  const inp = [...document.querySelectorAll("input")].find(i => i.closest(".mantine-NumberInput-root"));
  if (!inp) return false;
  const set = Object.getOwnPropertyDescriptor(HTMLInputElement.prototype, "value").set;
  set.call(inp, (t + 1e-3).toFixed(4));   // just past the frame's own time, never before it
  inp.dispatchEvent(new Event("input", {bubbles: true}));
  return true;
}
function frameAt(t) {    // last frame at or before t
  let lo = 0, hi = n - 1;
  if (!n) return 0;
  while (lo < hi) { const m = (lo + hi + 1) >> 1; if (D.t[m] <= t) lo = m; else hi = m - 1; }
  return lo;
}
function stepStart(k) { const i = D.step.indexOf(k); return i < 0 ? null : D.t[i]; }
function ctx2d(id) {
  const c = document.getElementById(id), g = c.getContext("2d");
  g.clearRect(0, 0, c.width, c.height);
  return [c, g];
}
function axes(g, c, x0, x1, y0, y1, yl, pad, xdec = 1) {
  g.strokeStyle = "#bbb"; g.lineWidth = 1; g.fillStyle = "#555"; g.font = "18px sans-serif";
  g.strokeRect(pad.l, pad.t, c.width - pad.l - pad.r, c.height - pad.t - pad.b);
  for (const v of [y0, (y0 + y1) / 2, y1]) {
    const y = pad.t + (1 - (v - y0) / (y1 - y0 || 1)) * (c.height - pad.t - pad.b);
    g.fillText(v.toFixed(Math.abs(y1 - y0) < 10 ? 1 : 0), 2, y + 6);
  }
  g.fillText(x0.toFixed(xdec), pad.l, c.height - 4);
  g.fillText(x1.toFixed(xdec), c.width - pad.r - 34, c.height - 4);
  if (yl) g.fillText(yl, pad.l + 6, pad.t + 20);
}
function drawAngles(t) {
  const [c, g] = ctx2d("ff-angles"), pad = {l: 52, r: 8, t: 8, b: 26};
  let lo = Infinity, hi = -Infinity;
  for (const s of D.angles) for (const v of s) { if (v < lo) lo = v; if (v > hi) hi = v; }
  if (!n) return;
  const w = c.width - pad.l - pad.r, h = c.height - pad.t - pad.b;
  const X = x => pad.l + (T ? x / T : 0) * w, Y = y => pad.t + (1 - (y - lo) / (hi - lo || 1)) * h;
  axes(g, c, 0, T, lo, hi, "", pad);
  let drawn = 0;
  D.angles.forEach((s, j) => {
    g.strokeStyle = COLORS[j % NJ]; g.lineWidth = 2.5; g.setLineDash(j < NJ ? [] : [9, 6]);
    g.beginPath(); s.forEach((v, i) => i ? g.lineTo(X(D.t[i]), Y(v)) : g.moveTo(X(D.t[i]), Y(v)));
    g.stroke(); drawn += s.length > 1;
  });
  g.setLineDash([]); g.strokeStyle = "#d22"; g.lineWidth = 2;
  g.beginPath(); g.moveTo(X(t), pad.t); g.lineTo(X(t), pad.t + h); g.stroke();
  ff.seriesDrawn = drawn;
}
function drawEnergy(step) {
  const [c, g] = ctx2d("ff-energy"), S = D.steps, pad = {l: 52, r: 52, t: 8, b: 26};
  const m = S.index.length;
  if (!m) return;
  const w = c.width - pad.l - pad.r, h = c.height - pad.t - pad.b;
  const emax = Math.max(...S.energy, 1e-9);
  const ms = S.planning_ms.filter(v => v !== null), mmax = Math.max(...ms, 1e-9);
  axes(g, c, S.index[0], S.index[m - 1], 0, emax, "", pad, 0);
  const bw = w / m;
  S.index.forEach((k, i) => {
    const bh = S.energy[i] / emax * h;
    g.fillStyle = S.color[i]; g.fillRect(pad.l + i * bw + 1, pad.t + h - bh, Math.max(1, bw - 2), bh);
    if (k === step) { g.strokeStyle = "#d22"; g.lineWidth = 3; g.strokeRect(pad.l + i * bw + 1, pad.t + h - bh, Math.max(1, bw - 2), bh); }
  });
  g.fillStyle = "#5ec962"; g.strokeStyle = "#2a7a2a";
  S.planning_ms.forEach((v, i) => {
    if (v === null) return;
    g.beginPath(); g.arc(pad.l + (i + 0.5) * bw, pad.t + h - v / mmax * h, 4, 0, 7); g.fill(); g.stroke();
  });
  g.fillStyle = "#2a7a2a"; g.font = "18px sans-serif";
  g.fillText(mmax.toFixed(1) + " ms", c.width - pad.r + 2, pad.t + 16);
}
function drawTimeline(t) {
  const [c, g] = ctx2d("ff-timeline"), w = c.width, h = c.height;
  if (!n) return;
  for (let i = 0; i < n; i++) {
    const x0 = D.t[i] / (T || 1) * w, x1 = (i + 1 < n ? D.t[i + 1] : T) / (T || 1) * w;
    const sup = D.support[i];
    g.fillStyle = sup === "left" ? "#3478f6" : sup === "right" ? "#ff5000" : "#999";
    g.fillRect(x0, 8, Math.max(1, x1 - x0), h - 24);
  }
  g.font = "16px sans-serif";
  [["left", "#3478f6"], ["right", "#ff5000"], ["double", "#777"]].forEach(([s, col], k) => {
    g.fillStyle = col; g.fillText(s, 2 + 80 * k, h - 2); });
  g.fillStyle = "#d22"; g.fillRect(t / (T || 1) * w - 2, 0, 4, h - 14);
}
document.getElementById("ff-timeline").addEventListener("click", e => {
  const r = e.target.getBoundingClientRect();
  seek((e.clientX - r.left) / r.width * T);
});
function stepBy(d) {
  const k = D.step[ff.frame] + d, s = stepStart(k);
  if (s !== null) seek(s);
}
ff.seek = seek; ff.stepBy = stepBy;
document.getElementById("ff-prev").onclick = () => stepBy(-1);
document.getElementById("ff-next").onclick = () => stepBy(1);
drawEnergy(null);
let lastFrame = -1, lastStep = null;
function update() {
  let t = viserTime();
  ff.source = t === null ? "own" : "viser";
  if (t === null) t = T ? ((performance.now() - ownStart) / 1000) % T : 0;
  const i = frameAt(t);
  ff.time = t; ff.frame = i;
  if (i !== lastFrame && n) {
    lastFrame = i;
    document.getElementById("ff-readout").innerHTML =
      `t = <b>${t.toFixed(2)}</b> / ${T.toFixed(2)} s · step <b>${D.step[i]}</b> · ` +
      `phase <b>${D.phase[i]}</b> · support <b>${D.support[i]}</b>`;
    drawAngles(D.t[i]); drawTimeline(D.t[i]);
    if (D.step[i] !== lastStep) { lastStep = D.step[i]; drawEnergy(lastStep); }
  }
  requestAnimationFrame(update);
}
requestAnimationFrame(update);
})();
"""
