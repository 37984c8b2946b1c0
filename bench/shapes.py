"""Shape-analysis timings: superquadric fit per part, tool analysis first vs cached, and their ratios.

    python bench/shapes.py [--repeat N]

Ratios are within one run (the machine's speed cancels); nothing here is asserted.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np
import trimesh
from scipy.spatial.transform import Rotation

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

import shapes_fixtures as fx  # noqa: E402

from affpddl.semattach.shapes import analyse_parts, clear_cache, describe_tool, fit_superquadric  # noqa: E402


def bench_fits(repeat: int) -> None:
    shapes = {"box": trimesh.creation.box((0.2, 0.05, 0.03)), "cylinder": trimesh.creation.cylinder(0.02, 0.15),
              "ellipsoid": trimesh.creation.icosphere(3).apply_scale((0.05, 0.03, 0.02))}
    print("superquadric fit (1 mm noise, random poses)")
    print(f"  {'shape':10s} {'points':>6s} {'median ms':>10s} {'max ms':>8s} {'max size err':>12s}")
    for name, mesh in shapes.items():
        truth = np.sort(mesh.extents / 2)
        for n in (500, 800):
            times, errs = [], []
            for k in range(repeat):
                m = mesh.copy()
                T = np.eye(4)
                T[:3, :3] = Rotation.random(random_state=k).as_matrix()
                m.apply_transform(T)
                pts, _ = trimesh.sample.sample_surface(m, n, seed=k)
                pts = pts + np.random.default_rng(k).normal(scale=0.001, size=pts.shape)
                t0 = time.perf_counter()
                sq = fit_superquadric(pts)
                times.append(time.perf_counter() - t0)
                errs.append(np.max(np.abs(np.sort(sq.a) / truth - 1)))
            print(f"  {name:10s} {n:6d} {statistics.median(times) * 1e3:10.1f} {max(times) * 1e3:8.1f} "
                  f"{max(errs) * 100:11.2f}%")


def bench_tools() -> None:
    clear_cache()
    print("tool analysis (CoACD parts + fits + predicates): first vs cached")
    print(f"  {'tool':14s} {'parts':>5s} {'parts s':>8s} {'preds ms':>8s} {'cached ms':>9s} {'ratio':>8s}")
    ratios, firsts = [], []
    for tool in fx.tools():
        t0 = time.perf_counter()
        an = analyse_parts(tool.mesh)
        tp = time.perf_counter()
        describe_tool(tool.mesh, an)
        t1 = time.perf_counter()
        describe_tool(tool.mesh.copy())  # same geometry, another object: both caches hit
        t2 = time.perf_counter()
        ratios.append((t1 - t0) / (t2 - t1))
        firsts.append(t1 - t0)
        print(f"  {tool.name:14s} {len(an.parts):5d} {tp - t0:8.2f} {(t1 - tp) * 1e3:8.1f} {(t2 - t1) * 1e3:9.2f} "
              f"{ratios[-1]:8.0f}x")
    print(f"  total first {sum(firsts):.1f} s; cached speed-up median {statistics.median(ratios):.0f}x, "
          f"min {min(ratios):.0f}x")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=10)
    args = ap.parse_args()
    bench_fits(args.repeat)
    bench_tools()


if __name__ == "__main__":
    main()
