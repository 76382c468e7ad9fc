"""``footfall figures --out docs/figures/``: the paper's figures from this implementation (PNG).

* fig2_efficiency.png: efficiency vs step length on flat ground (Fig. 2, Eq. 5);
* table2_planning.png: our planning time per step beside the paper's Table 2 (read from
  docs/benchmarks.md's planning section when present, else measured now);
* strip_upstairs.png, strip_fig10a.png, strip_fig10b.png: stick-figure strips like Fig. 10;
* fig11_planning.png: fixed 0.6 m strides vs planned steps over the low obstacle (Fig. 11);
* joint_angles_flat.png: hip, knee, ankle and toe joint over one level gait cycle.

Stick figures draw each foot heel - ball - toe tip (the ball, the toe joint, placed from the
published angles by footfall.core.skeleton.foot_sole_points), so the toes bent in push-off show.
"""

from __future__ import annotations

import argparse
import pathlib
import re
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[2]
PAPER_TABLE2_MS = {"flat": 15, "upstairs": 67, "uphill": 19, "downstairs": 103, "downhill": 13, "fig10a": 44,
                   "fig10b": 69}
LEFT, RIGHT, GROUND = "#1f5fa8", "#c0392b", "#8c8c7a"


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", type=pathlib.Path, default=ROOT / "docs" / "figures", help="output folder")
    parser.add_argument("--benchmarks", type=pathlib.Path, default=ROOT / "docs" / "benchmarks.md",
                        help="where to read planning times from (measured now when absent)")


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _walk(name: str, config=None):
    from footfall.core.body import Body
    from footfall.core.gait import generate_frames
    from footfall.core.plan import PlannerConfig
    from footfall.core.walk import place_on_path, plan_walk
    from footfall.terrain.spec import load_terrain

    spec, body = load_terrain(name), Body()
    plan = plan_walk(spec.profile, body, config or PlannerConfig(), start_s_m=spec.start_s_m, goal_s_m=spec.goal_s_m)
    plan = place_on_path(plan, spec.path, hip_width_m=body.hip_width_m)
    return spec, body, plan, generate_frames(plan, spec.profile, spec.path, body)


def fig2(out: pathlib.Path) -> pathlib.Path:
    from footfall.core.body import Body
    from footfall.core.energy import EnergyParams, efficiency_curve

    plt = _plt()
    s = np.linspace(0.30, 0.90, 61)
    eff = efficiency_curve(s, Body(), params=EnergyParams())
    fig, ax = plt.subplots(figsize=(6, 3.6), dpi=120)
    ax.plot(s, eff, color=LEFT, lw=2)
    k = int(np.nanargmax(eff))
    ax.plot([s[k]], [eff[k]], "o", color=RIGHT)
    ax.annotate(f"best {s[k]:.2f} m", (s[k], eff[k]), textcoords="offset points", xytext=(8, -14))
    ax.set(xlabel="step length (m)", ylabel="efficiency (m·kg/J)", title="Fig. 2: efficiency vs step length, flat")
    ax.grid(alpha=0.3)
    return _save(fig, out / "fig2_efficiency.png")


def _planning_times(bench: pathlib.Path) -> tuple[dict[str, tuple[float, float]], str]:
    """terrain -> (bfp, exact) ms per step at K = 13, and where the numbers came from."""
    if bench.is_file():
        rows = {}
        for m in re.finditer(r"^\| (\w+) \| 13 \| ([\d.]+) \| [\d.]+ \| ([\d.]+) \| [\d.]+ \| \d+ \|$",
                             bench.read_text(), re.M):
            rows[m.group(1)] = (float(m.group(2)), float(m.group(3)))
        if set(PAPER_TABLE2_MS) <= set(rows):
            return rows, f"from {bench.name} (bench/planning.py)"
    from footfall.core.plan import PlannerConfig

    rows = {}
    for name in PAPER_TABLE2_MS:
        times = []
        for kind in ("bfp", "exact"):
            t0 = time.perf_counter()
            spec, body, plan, _ = _walk(name, PlannerConfig(kind=kind))
            times.append(sum(plan.planning_ms) / max(len(plan.steps), 1) if plan.planning_ms
                         else (time.perf_counter() - t0) * 1e3 / max(len(plan.steps), 1))
        rows[name] = (times[0], times[1])
    return rows, "measured by footfall figures (one run)"


def table2(out: pathlib.Path, bench: pathlib.Path) -> pathlib.Path:
    plt = _plt()
    rows, source = _planning_times(bench)
    names = list(PAPER_TABLE2_MS)
    x = np.arange(len(names))
    fig, ax = plt.subplots(figsize=(7.5, 3.8), dpi=120)
    ax.bar(x - 0.27, [PAPER_TABLE2_MS[n] for n in names], 0.27, label="paper, Table 2 (Java, 1.3 GHz)", color=GROUND)
    ax.bar(x, [rows[n][0] for n in names], 0.27, label="ours, bfp", color=LEFT)
    ax.bar(x + 0.27, [rows[n][1] for n in names], 0.27, label="ours, exact", color=RIGHT)
    ax.set_xticks(x, names)
    ax.set(ylabel="planning ms per step", title=f"Planning time per step, 13 levels ({source})")
    ax.legend(fontsize=8)
    ax.grid(axis="y", alpha=0.3)
    return _save(fig, out / "table2_planning.png")


def _ground(ax, profile, lo: float, hi: float) -> None:
    v = profile.vertices_sz
    s = np.concatenate([[lo], v[:, 0], [hi]])
    z = np.concatenate([[profile.height_at(lo)], v[:, 1], [profile.height_at(hi)]])
    keep = (s >= lo) & (s <= hi)
    base = z.min() - 0.15
    ax.fill_between(s[keep], z[keep], base, color=GROUND, alpha=0.35, lw=0)
    ax.plot(s[keep], z[keep], color=GROUND, lw=1.2)


def _balls(frames, body) -> np.ndarray:
    """The ball of each foot (n, 2, 3), from the published ankle and angles."""
    from footfall.core.skeleton import foot_pitch_rad, foot_sole_points, quaternion_yaw_rad

    yaw, a = quaternion_yaw_rad(frames.pelvis_pose[:, 3:7]), frames.angles_rad
    return np.stack([foot_sole_points(frames.positions_m[:, 3 + 5 * leg], yaw + frames.hip_rotation_rad[:, leg],
                                      foot_pitch_rad(a, leg), body=body,
                                      toe_rad=frames.toe_angles_rad[:, leg])[1] for leg in (0, 1)], axis=1)


def _sticks(ax, frames, body, every: int) -> None:
    # Points 11 and 12 are the balls of the feet: leg, then heel - ball - toe tip, then ball - ankle.
    p = np.concatenate([frames.positions_m, _balls(frames, body)], axis=1)
    for k in range(0, len(frames), every):
        for chain, colour in (([0, 1, 2, 3, 4, 11, 5, 11, 3], LEFT), ([0, 6, 7, 8, 9, 12, 10, 12, 8], RIGHT)):
            ax.plot(p[k, chain, 0], p[k, chain, 2], color=colour, lw=0.9, alpha=0.75)
    ax.plot(p[:, 0, 0], p[:, 0, 2], color="k", lw=0.6, alpha=0.5)


def strip(out: pathlib.Path, name: str) -> pathlib.Path:
    plt = _plt()
    spec, body, plan, frames = _walk(name)
    lo, hi = frames.positions_m[:, :, 0].min() - 0.3, frames.positions_m[:, :, 0].max() + 0.3
    fig, ax = plt.subplots(figsize=(12, 3.2), dpi=120)
    _ground(ax, spec.profile, lo, hi)
    _sticks(ax, frames, body, every=6)
    for st in plan.steps:
        ax.plot([st.s_m - body.heel_m, st.s_m + body.toe_m], [st.z_m, st.z_m], color=LEFT if st.foot == "left" else RIGHT,
                lw=3, solid_capstyle="butt")
    ax.set_aspect("equal")
    ax.set(xlim=(lo, hi), xlabel="s (m)", ylabel="z (m)",
           title=f"{name}: {len(plan.steps)} steps, efficiency {plan.efficiency_m_kg_per_j:.3f} m·kg/J "
                 f"(left blue, right red, every 0.1 s)")
    return _save(fig, out / f"strip_{name}.png")


def fig11(out: pathlib.Path) -> pathlib.Path:
    from footfall.core.plan import PlannerConfig

    plt = _plt()
    fixed_cfg = PlannerConfig(min_step_m=0.6, max_step_m=0.6 + 1e-6, levels=2, initial_step_m=0.6,
                              terrain_candidates=False)
    walks = [("with planning (bfp)", _walk("fig11_obstacle")), ("fixed 0.6 m strides", _walk("fig11_obstacle", fixed_cfg))]
    fig, axes = plt.subplots(2, 1, figsize=(11, 5.2), dpi=120, sharex=True)
    for ax, (label, (spec, body, plan, frames)) in zip(axes, walks):
        lo, hi = -0.2, frames.positions_m[:, :, 0].max() + 0.3
        _ground(ax, spec.profile, lo, hi)
        _sticks(ax, frames, body, every=8)
        for st in plan.steps:
            ax.plot([st.s_m - body.heel_m, st.s_m + body.toe_m], [st.z_m, st.z_m],
                    color=LEFT if st.foot == "left" else RIGHT, lw=3, solid_capstyle="butt")
        ax.set_aspect("equal")
        lengths = ", ".join(f"{st.length_m:.2f}" for st in plan.steps)
        ax.set_title(f"{label}: efficiency {plan.efficiency_m_kg_per_j:.3f} m·kg/J; steps {lengths}", fontsize=9)
        ax.set_ylabel("z (m)")
    axes[-1].set_xlabel("s (m)")
    fig.suptitle("Fig. 11: a 5 cm obstacle, with and without footstep planning")
    return _save(fig, out / "fig11_planning.png")


def joint_angles(out: pathlib.Path) -> pathlib.Path:
    plt = _plt()
    spec, body, plan, frames = _walk("flat")
    # One stride of the left leg: from its heel strike (K2 of a left step) to the next one.
    lefts = [i for i, st in enumerate(plan.steps) if st.foot == "left"]
    strikes = [int(np.nonzero((frames.step_index == i) & (frames.phase == 2))[0][0]) for i in lefts]
    a, b = strikes[1], strikes[2]
    lift = int(np.nonzero((frames.step_index == lefts[2]) & (frames.phase == 3))[0][0])
    t = np.linspace(0.0, 100.0, b - a + 1)
    # Columns: the seven joint angles, then the toe joints (7 = left); the toe band is the
    # metatarsophalangeal extension of normal walking, up to about 50-55 deg in pre-swing.
    deg = np.degrees(np.concatenate([frames.angles_rad, frames.toe_angles_rad], axis=1)[a:b + 1])
    fig, axes = plt.subplots(1, 4, figsize=(13, 3.2), dpi=120)
    panels = (("hip", 1, (-20, 30)), ("knee", 2, (0, 70)), ("ankle", 3, (-25, 10)), ("toe joint", 7, (0, 55)))
    for ax, (name, col, band) in zip(axes, panels):
        ax.axhspan(*band, color=GROUND, alpha=0.15, lw=0)
        ax.plot(t, deg[:, col], color=LEFT, lw=2)
        ax.set(title=f"left {name}", xlabel="% gait cycle (from heel strike)", ylabel="deg")
        ax.grid(alpha=0.3)
    toe_off = 100.0 * (lift - a) / (b - a)
    for ax in axes:
        ax.axvline(toe_off, color=RIGHT, lw=0.8, ls="--")
    fig.suptitle("Joint angles over a level gait cycle (shaded: normal adult range; dashed: toe-off)", fontsize=10)
    return _save(fig, out / "joint_angles_flat.png")


def _save(fig, path: pathlib.Path) -> pathlib.Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path)
    import matplotlib.pyplot as plt

    plt.close(fig)
    return path


def run(args: argparse.Namespace) -> int:
    out = args.out
    written = [fig2(out), table2(out, args.benchmarks)]
    written += [strip(out, name) for name in ("upstairs", "fig10a", "fig10b")]
    written += [fig11(out), joint_angles(out)]
    for path in written:
        print(f"wrote {path}")
    return 0
