"""Figures for the core engine (issue 2): on spot and blub, each method at the density policy
(samples, wall seconds on 2 threads and 1, texture-space RMSE/PSNR), beside the floor of a
one-color-per-corner method measured in the same run, and each method's error against r.

    PYTHONPATH=python /usr/bin/python3 scripts/figures_core.py [--data tests/data]
"""
import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "python"))
import meshcolors as mc  # noqa: E402
from meshcolors.demo import corner_floor  # noqa: E402

METHODS = ("point", "average", "area", "fit")


def best_of(fn, repeat=3):
    best, out = float("inf"), None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


def model(data, folder, obj, texture):
    d = mc.load_obj(str(data / folder / obj))
    arrays = (d["positions"], d["face_sizes"], d["corner_vertices"], d["corner_uvs"])
    return arrays, mc.Mesh(*arrays), mc.Image.read(str(data / folder / texture))


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--data", default=str(Path(__file__).resolve().parents[1] / "tests" / "data"))
    ap.add_argument("--max-r", type=int, default=6)
    args = ap.parse_args()
    data = Path(args.data)
    models = [("spot", "spot", "spot_triangulated.obj", "spot_texture.png"),
              ("blub", "blub", "blub_triangulated.obj", "blub_texture.png"),
              ("blub quads", "blub", "blub_quadrangulated.obj", "blub_texture.png")]
    print("| model | method | policy | samples | s (2 threads) | s (1 thread) | RMSE | PSNR dB | floor RMSE | floor / RMSE |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    curves = {}
    mips = []
    for name, folder, obj, tex in models:
        if not (data / folder / obj).exists():
            print(f"| {name} | (absent: {data / folder / obj}) |")
            continue
        arrays, mesh, image = model(data, folder, obj, tex)
        t_floor, floor = best_of(lambda: corner_floor(*arrays, image), 1)
        print(f"| {name} | corner floor (point, one color per corner) | r=0 split | {len(arrays[2])} | "
              f"{t_floor:.3f} (incl. error) | | {floor.rmse:.3f} | {floor.psnr:.2f} | | |")
        for method in METHODS:
            for policy in ("density", mc.ErrorTarget(2.0)):
                t2, colors = best_of(lambda: mc.sample(mesh, [image], method=method, resolution=policy, threads=2))
                t1, _ = best_of(lambda: mc.sample(mesh, [image], method=method, resolution=policy, threads=1), 1)
                e = mc.texture_error(mesh, [image], colors)
                label = "density" if policy == "density" else "error<=2"
                print(f"| {name} | {method} | {label} | {colors.sample_count} | {t2:.3f} | {t1:.3f} | {e.rmse:.3f} | "
                      f"{e.psnr:.2f} | {floor.rmse:.3f} | {floor.rmse / e.rmse:.1f}x |")
        for method in METHODS:
            row = []
            for r in range(args.max_r + 1):
                colors = mc.sample(mesh, [image], method=method, resolution=r)
                e = mc.texture_error(mesh, [image], colors)
                row.append((e.rmse, e.rmse_linear, colors.stats.seconds))
            curves[name, method] = row
        if name == "spot":
            # The mip filter: level l of r = 5 area colors against area sampling at r = 5 - l.
            base = mc.sample(mesh, [image], method="area", resolution=5)
            mips = []
            for level in range(1, 6):
                e_mip = mc.texture_error(mesh, [image], base.mip(level))
                e_dir = mc.texture_error(mesh, [image], mc.sample(mesh, [image], method="area", resolution=5 - level))
                mips.append((level, e_mip.rmse, e_dir.rmse))
            for level in (6, 8):
                mips.append((level, mc.texture_error(mesh, [image], base.mip(level)).rmse, float("nan")))
    print()
    print("Mip filter (full weighting) on spot from r = 5 area colors: RMSE of level l vs area sampled at r = 5 - l:")
    for level, a, b in mips:
        print(f"  level {level}: mip {a:.3f}  direct {b:.3f}")
    print()
    print("Texture-space RMSE (8-bit sRGB scale; linear-light RMSE in brackets) against fixed r, and seconds:")
    for (name, method), row in curves.items():
        cells = "  ".join(f"r{r}: {a:.3f} [{b:.3f}] {s:.2f}s" for r, (a, b, s) in enumerate(row))
        print(f"  {name:10s} {method:7s} {cells}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
