"""Benchmark: terrain extrusion and ray-cast profiles (accuracy and time), per scenario and heightmap.

Run by ``make bench``; ``--quick`` for a smoke run.  Writes its section of docs/benchmarks.md.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

import numpy as np

from footfall.core.path import Path2D
from footfall.terrain.mesh import extrude_profile, heightmap_to_mesh
from footfall.terrain.raycast import profile_from_mesh
from footfall.terrain.spec import load_terrain, scenario_names

sys.path.insert(0, str(__import__("pathlib").Path(__file__).resolve().parent))
from _report import write_section  # noqa: E402


def _ms(fn, repeats: int) -> tuple[float, float, object]:
    """(first call ms, median of the next ``repeats`` calls ms, last result)."""
    t0 = time.perf_counter()
    out = fn()
    first = (time.perf_counter() - t0) * 1e3
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append((time.perf_counter() - t0) * 1e3)
    return first, statistics.median(times) if times else first, out


def scenarios(repeats: int) -> str:
    rows = ["| scenario | vertices | faces | extrude ms | profile ms, heightfield (cold / warm) | "
            "profile ms, trimesh rays (warm) | vertices back | max riser s error | max riser height error |",
            "|---|---|---|---|---|---|---|---|---|"]
    ratios = []
    for name in scenario_names():
        spec = load_terrain(name)
        _, t_ext, mesh = _ms(lambda: extrude_profile(spec.profile, spec.path), repeats)
        span = (spec.profile.s_min_m, spec.profile.s_max_m)
        cold, warm, got = _ms(lambda: profile_from_mesh(mesh, spec.path, s_range_m=span), repeats)
        _, warm_tm, _ = _ms(lambda: profile_from_mesh(mesh, spec.path, s_range_m=span, backend="trimesh"), repeats)
        ratios.append(warm_tm / warm)
        r_want, r_got = spec.profile.risers(), got.risers()
        if len(r_want) and r_got.shape == r_want.shape:
            ds = f"{np.abs(r_got[:, 0] - r_want[:, 0]).max() * 1e6:.1f} um"
            dz = f"{np.abs(r_got[:, 1:] - r_want[:, 1:]).max() * 1e6:.2f} um"
        else:
            ds = dz = "-" if not len(r_want) else f"MISMATCH {len(r_got)} vs {len(r_want)}"
        rows.append(f"| {name} | {len(spec.profile.vertices_sz)} | {len(mesh.faces)} | {t_ext:.2f} | "
                    f"{cold:.2f} / {warm:.2f} | {warm_tm:.1f} | {len(got.vertices_sz)} | {ds} | {dz} |")
    rows.append(f"\nHeightfield is {statistics.median(ratios):.0f}x faster than trimesh's rays (median over "
                "the scenarios, warm, measured side by side).")
    return "\n".join(rows)


def heightmaps(sizes: list[int], repeats: int) -> str:
    rows = ["| grid | triangles | profile 10 m ms, heightfield (cold incl. build / warm) | "
            "trimesh rays (cold incl. rtree / warm) | profile vertices |", "|---|---|---|---|---|"]
    rng = np.random.default_rng(0)
    for n in sizes:
        cell = 10.0 / (n - 1)
        heights = np.cumsum(rng.normal(0.0, 0.002, (n, n)), axis=1)
        mesh = heightmap_to_mesh(heights, cell_m=cell)
        path = Path2D(np.array([[0.05, 5.0], [9.95, 5.0]]))
        cold, warm, got = _ms(lambda: profile_from_mesh(mesh, path), repeats)
        cold_tm, warm_tm, _ = _ms(lambda: profile_from_mesh(mesh, path, backend="trimesh"), repeats)
        rows.append(f"| {n} x {n} | {len(mesh.faces)} | {cold:.0f} / {warm:.1f} | {cold_tm:.0f} / {warm_tm:.0f} | "
                    f"{len(got.vertices_sz)} |")
    return "\n".join(rows)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="fewer repeats and grids (smoke run)")
    args = parser.parse_args(argv)
    repeats = 1 if args.quick else 5
    body = ("Every scenario extruded 1.5 m wide, then its profile ray cast back at 1 cm samples with "
            "risers bisected to 10 um; default backend `heightfield` (vectorised vertical rays) beside "
            "trimesh's `ray_triangle` with rtree.\n\n"
            + scenarios(repeats) + "\n\nHeightmaps (a random walk in x, 10 m square), one straight 10 m path:\n\n"
            + heightmaps([50, 200] if args.quick else [50, 200, 400], repeats))
    print(body)
    write_section("terrain", "Terrain: extrusion and ray-cast profiles", body)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
