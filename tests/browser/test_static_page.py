"""`footfall view --static`: a self-contained page that opens from file:// with no server."""

import json
import subprocess
import sys

import numpy as np

from browser_helpers import canvas_region, canvas_shot, leg_mask, real_walk, record_walk, save
from browser_cdp import non_background_fraction


def _write_plan_and_frames(tmp_path, name="upstairs"):
    """plan.json and frames.json in the issue 2/3 formats, from a real plan and gait."""
    spec, plan, frames, _ = real_walk(name)
    steps = [{"index": s.index, "foot": s.foot, "s_m": s.s_m, "x_m": s.x_m, "y_m": s.y_m,
              "z_m": s.z_m, "yaw_rad": s.yaw_rad, "length_m": s.length_m, "rise_m": s.rise_m,
              "energy_j_per_kg": s.energy_j_per_kg,
              "swing_control_points_sz": np.asarray(s.swing_control_points_sz).tolist()}
             for s in plan.steps]
    plan_doc = {"format": "footfall.plan/1", "terrain": spec.name, "status": plan.status,
                "reason": plan.reason, "steps": steps, "planning_ms": list(plan.planning_ms)}
    frames_doc = {"format": "footfall.frames/1", "fps": 60, "t_s": frames.t_s.tolist(),
                  "points": ["pelvis", "l_hip", "l_knee", "l_ankle", "l_heel", "l_toe",
                             "r_hip", "r_knee", "r_ankle", "r_heel", "r_toe"],
                  "positions_m": frames.positions_m.tolist(),
                  "joints": ["sacroiliac", "l_hip", "l_knee", "l_ankle", "r_hip", "r_knee", "r_ankle"],
                  "angles_rad": frames.angles_rad.tolist(), "support": frames.support_names,
                  "step_index": frames.step_index.tolist(), "phase": frames.phase_names,
                  "toe_joints": ["l_metatarsophalangeal", "r_metatarsophalangeal"],
                  "toe_angles_rad": frames.toe_angles_rad.tolist()}
    plan_path, frames_path = tmp_path / "plan.json", tmp_path / "frames.json"
    plan_path.write_text(json.dumps(plan_doc))
    frames_path.write_text(json.dumps(frames_doc))
    return plan_path, frames_path


def test_static_page_renders_the_walk_from_file_url(tmp_path, browser):
    plan_path, frames_path = _write_plan_and_frames(tmp_path)
    out = tmp_path / "walk.html"
    proc = subprocess.run([sys.executable, "-m", "footfall.cli.main", "view", "--static", str(out),
                           str(plan_path), str(frames_path)], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "wrote" in proc.stdout and out.stat().st_size > 100_000
    html = out.read_text()
    assert "__VISER_EMBED_DATA__" in html

    page = browser.open(out.as_uri())
    assert page.wait_for("document.querySelector('canvas')", timeout_s=30)
    shot = canvas_shot(page, min_leg_px=30)
    save(shot, "static.png")
    region = canvas_region(page, shot)
    assert non_background_fraction(region) > 0.02, "the static page's canvas stayed blank"
    assert leg_mask(region).sum() >= 30, "no skeleton on the static page"
    _check_panel(page, html)
    _check_toe_plots(page, real_walk("upstairs")[2])


def _check_toe_plots(page, frames):
    """The toe joints reach the angle plot: the panel's series 3 and 7 are the frames' left and
    right toe angles in degrees at the page's frame times, and the toe colour is drawn."""
    from footfall.viz.static_panel import JOINT_RGB, SERIES
    data = page.eval("__footfall.data")
    assert data["series"] == list(SERIES)
    t = np.asarray(data["t"])
    idx = np.searchsorted(frames.t_s - frames.t_s[0], t - 5e-4)   # page time 0 = the first frame
    idx = np.minimum(idx, len(frames) - 1)          # t is rounded to 0.1 ms
    assert np.abs(frames.t_s[idx] - frames.t_s[0] - t).max() < 1e-3
    want = np.degrees(frames.toe_angles_rad[idx])
    got = np.column_stack([data["angles"][3], data["angles"][7]])
    assert np.abs(got - want).max() < 0.01, "the plotted toe angles are not the frames' ones"
    assert got.max() > 30.0, "no push-off toe bend in the plotted walk"
    assert got.min() > -5.0
    rgb = [int(JOINT_RGB[3][k:k + 2], 16) for k in (1, 3, 5)]
    toe_px = page.eval(f"""(() => {{ const c = document.getElementById('ff-angles');
        const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
        let k = 0; for (let i = 0; i < d.length; i += 4)
          k += d[i + 3] > 200 && Math.abs(d[i] - {rgb[0]}) + Math.abs(d[i + 1] - {rgb[1]})
               + Math.abs(d[i + 2] - {rgb[2]}) < 40;
        return k; }})()""")
    assert toe_px > 200, f"the toe series is not drawn ({toe_px} toe-coloured pixels)"
    legend = page.eval("document.getElementById('ff-legend').innerText")
    assert "L toe" in legend and "R toe" in legend, legend


def _check_panel(page, html):
    """The side panel: follows viser's playback clock, plots both legs, seeks by step."""
    assert "<script src=" not in html and 'href="http' not in html   # nothing fetched
    assert page.wait_for("window.__footfall && __footfall.source === 'viser' && __footfall.time > 0.3",
                         timeout_s=30), "the panel does not follow viser's playback clock"
    t1 = page.eval("__footfall.time")
    assert page.wait_for(f"__footfall.time > {t1} + 0.3", timeout_s=30), "playback time stood still"
    text = page.eval("document.getElementById('ff-readout').innerText")
    assert "step" in text and "phase" in text and "support" in text, text
    # eight angle series drawn: left and right hip, knee, ankle, toe, and the two legs' data differ
    assert page.eval("__footfall.seriesDrawn") == 8
    assert page.eval("""(() => { const a = __footfall.data.angles;
        return [0, 1, 2, 3].every(j => a[j].some((v, i) => Math.abs(v - a[j + 4][i]) > 1)); })()""")
    # the plots are drawn: hip-blue pixels in the angle canvas, energy bars in the energy one
    for canvas_id in ("ff-angles", "ff-energy", "ff-timeline"):
        inked = page.eval(f"""(() => {{ const c = document.getElementById('{canvas_id}');
            const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
            let k = 0; for (let i = 3; i < d.length; i += 4) k += d[i] > 0; return k / (d.length / 4); }})()""")
        assert inked > 0.02, f"{canvas_id} is blank ({inked:.3f} inked)"
    # seeking pauses viser's player there; "Step >" and "<" move to the next / previous step's
    # first frame (paused first, so playback cannot move on between reading and clicking)
    step_js = "__footfall.data.step[__footfall.frame]"
    page.eval("__footfall.seek(__footfall.data.t[__footfall.data.step.indexOf(1)])")
    assert page.wait_for(f"{step_js} === 1", timeout_s=10), "seeking did not reach step 1"
    page.eval("document.getElementById('ff-next').click()")
    assert page.wait_for(f"{step_js} === 2", timeout_s=10), "Step > did not reach step 2"
    assert page.wait_for("document.getElementById('ff-readout').innerText.includes('step 2')",
                         timeout_s=10)
    t2 = page.eval("__footfall.time")
    page.eval("document.getElementById('ff-prev').click()")
    assert page.wait_for(f"{step_js} === 1", timeout_s=10), "Step < did not go back to step 1"
    assert page.eval("__footfall.time") < t2
    save(page.screenshot(), "static_panel.png")


def test_static_bad_inputs_are_one_line_errors(tmp_path):
    bad = tmp_path / "plan.json"
    bad.write_text("{not json")
    frames = tmp_path / "frames.json"
    frames.write_text("{}")
    cases = [
        ([str(tmp_path / "missing.mcap")], "no such file"),
        ([str(bad), str(frames)], "plan.json:1: not valid JSON"),
        ([str(frames)], "give one recording.mcap"),
    ]
    argvs = [["--static", str(tmp_path / "o.html"), *inputs] for inputs, _ in cases]
    argvs.append([str(bad), str(frames), "--static", str(tmp_path / "o.txt")])
    expects = [e for _, e in cases] + ["must end in .html"]
    for argv, expected in zip(argvs, expects):
        proc = subprocess.run([sys.executable, "-m", "footfall.cli.main", "view", *argv],
                              capture_output=True, text=True, timeout=60)
        assert proc.returncode == 2, proc.stderr
        lines = proc.stderr.strip().splitlines()
        assert len(lines) == 1 and expected in lines[0], proc.stderr
        assert "Traceback" not in proc.stderr


def test_static_without_a_name_writes_the_page_beside_the_recording(tmp_path):
    _, _, _, walk = real_walk("flat")
    rec = tmp_path / "run.mcap"
    record_walk(rec, walk, agent="a1")
    proc = subprocess.run([sys.executable, "-m", "footfall.cli.main", "view", str(rec), "--static"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    page = tmp_path / "run.html"
    assert str(page) in proc.stdout and "__VISER_EMBED_DATA__" in page.read_text()
    assert '"agent":"a1"' in page.read_text()          # the panel's data names the agent


def test_view_serves_a_recording_to_the_browser(tmp_path, browser):
    """`footfall view run.mcap`: the server prints its URL (readiness), the page shows the walk
    playing, SIGTERM stops it with exit code 0."""
    import os
    import select
    import signal


    from footfall.launch.testing import free_tcp_port

    _, _, _, walk = real_walk("upstairs")
    rec = tmp_path / "run.mcap"
    record_walk(rec, walk, agent="a3")
    port = free_tcp_port()
    proc = subprocess.Popen([sys.executable, "-m", "footfall.cli.main", "view", str(rec),
                             "--port", str(port)], stdout=subprocess.PIPE,
                            stderr=subprocess.DEVNULL, text=True, process_group=0)
    try:
        ready, _, _ = select.select([proc.stdout], [], [], 60)
        line = proc.stdout.readline() if ready else ""
        assert f"http://127.0.0.1:{port}/" in line, line
        page = browser.open(f"http://127.0.0.1:{port}/")
        assert page.wait_for("document.querySelector('canvas')", timeout_s=30)
        shot = canvas_shot(page, min_leg_px=30)
        save(shot, "view_recording.png")
        assert leg_mask(canvas_region(page, shot)).sum() >= 30, "no skeleton on the served page"
        # the recording's agent is the selected one (a Mantine select: its value is an input's)
        assert page.wait_for("[...document.querySelectorAll('input')].some(i => i.value === 'a3')",
                             timeout_s=10)
        assert page.wait_for("document.body.innerText.includes('playing')", timeout_s=10)
        # the live panel's angle plot lists the toe joints of both legs
        assert page.wait_for("document.body.innerText.includes('L toe') && "
                             "document.body.innerText.includes('R toe')", timeout_s=10)
        save(page.screenshot(), "view_recording_panel.png")
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGTERM)
        code = proc.wait(timeout=20)
        proc.stdout.close()
    assert code == 0
