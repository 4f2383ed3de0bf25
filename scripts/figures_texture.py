#!/usr/bin/env python3
"""Figures for mesh color textures (Yuksel 2017) on spot and blub at r = 2..6: pairing fraction,
texel efficiency (unique samples / texels) for level 0 and the whole chain in each container,
pack seconds, the largest 8-bit adjustment, seam error. Prints a Markdown table.

    PYTHONPATH=python /usr/bin/python3 scripts/figures_texture.py [--data tests/data] [--r 2 6]

Colors are sampled from each model's own texture (method 'point' by default: the packing does not
care how they were made, and it keeps r = 6 quick). Pack seconds: the median of --repeat runs and
the first (cold: the process touches the memory for the first time) run, 2 threads unless
--threads. Seam errors are the largest over every level: float on the chain, 8-bit (sRGB code
scale, 1/255 = one code) on the atlas. Goals (reported, not asserted): level-0 texel efficiency
at r = 4 above 85% on both models; packing spot at r = 4 in under 50 ms.
"""
import argparse
import pathlib
import statistics
import sys
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "python"))
import meshcolors as mc  # noqa: E402

MODELS = [("spot", "spot/spot_triangulated.obj", "spot/spot_texture.png"),
          ("blub", "blub/blub_triangulated.obj", "blub/blub_texture.png"),
          ("blub quads", "blub/blub_quadrangulated.obj", "blub/blub_texture.png")]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--data", default=str(ROOT / "tests" / "data"))
    ap.add_argument("--r", nargs=2, type=int, default=[2, 6], metavar=("FROM", "TO"))
    ap.add_argument("--method", default="point", choices=["point", "area", "fit"])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--quads", action="store_true", help="also blub's quad mesh")
    args = ap.parse_args()
    data = pathlib.Path(args.data)
    rows = []
    sweep = []
    for name, obj, png in MODELS:
        if name == "blub quads" and not args.quads:
            continue
        if not (data / obj).exists():
            print(f"skipping {name}: {data / obj} not found", file=sys.stderr)
            continue
        d = mc.load_obj(str(data / obj))
        mesh = mc.Mesh(d["positions"], d["face_sizes"], d["corner_vertices"], d["corner_uvs"])
        image = mc.Image.read(str(data / png))
        for r in range(args.r[0], args.r[1] + 1):
            colors = mc.sample(mesh, image, method=args.method, resolution=r, threads=args.threads)
            times = []
            mct = None
            for _ in range(max(1, args.repeat)):
                t0 = time.perf_counter()
                mct = mc.pack(mesh, colors, threads=args.threads)
                times.append(time.perf_counter() - t0)
            s = mct.stats
            seam_float = max(mct.seam_error(lvl, "chain", threads=args.threads) for lvl in range(mct.chain_levels))
            seam_u8 = max(mct.seam_error(lvl, "atlas", u8=True, threads=args.threads) for lvl in range(mct.levels))
            # The texture's bilinear filter against the mesh colors' own (piecewise linear on the
            # lattice, SPEC 2) at random surface points, level 0, on the 8-bit scale (linear x 255).
            rng = np.random.default_rng(0)
            q = 100_000
            faces = rng.integers(0, mesh.face_count, q).astype(np.uint32)
            xy = rng.random((q, 2), np.float32)
            tri = np.asarray(mesh.face_sizes)[faces] == 3
            flip = tri & (xy.sum(1) > 1)
            xy[flip] = 1 - xy[flip]
            diff = mct.sample(faces, xy, None, "bilinear", "base") - mct.colors.evaluate(faces, xy, "linear")
            vs_rms = float(np.sqrt(np.mean(diff[:, :3] ** 2)) * 255)
            w, h = (int(v) for v in mct.level_sizes[0])
            rows.append((name, r, s["paired_fraction"], s["texel_efficiency"], s.texel_efficiency_level0_chain,
                         s.texel_efficiency_chain, s.texel_efficiency_atlas,
                         statistics.median(times), times[0], s["max_adjustment"], seam_float, seam_u8, vs_rms,
                         f"{w}x{h}", "{}x{}".format(*mct.chain_size), "{}x{}".format(*mct.atlas_size)))
            if r == 4 and name == "spot":
                for L in range(0, 5):
                    m2 = mc.pack(mesh, colors, max_level=L, threads=args.threads)
                    s2 = m2.stats
                    sweep.append((name, r, L + 1, s2.texel_efficiency_level0_chain,
                                  s2.texel_efficiency_chain, s2.texel_efficiency_atlas,
                                  "{}x{}".format(*m2.chain_size)))
            print(f"{name} r={r} done", file=sys.stderr)
            del mct
    print("| model | r | paired | eff. level 0 (base/atlas) | eff. level 0 (chain) | eff. all levels (chain) "
          "| eff. all levels (atlas) | pack s (median) | pack s (first) | max 8-bit adjustment "
          "| seam float | seam 8-bit (codes) | texture vs mesh colors (RMS, /255) | base | chain level 0 | atlas |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for row in rows:
        (name, r, paired, e0, e0c, ec, ea, tm, t1, adj, sf, s8, vs, base, chain, atlas) = row
        print(f"| {name} | {r} | {paired:.2%} | {e0:.1%} | {e0c:.1%} | {ec:.1%} | {ea:.1%} | {tm:.3f} | {t1:.3f} "
              f"| {adj:.4f} | {sf:.1e} | {s8 * 255:.2f}/255 | {vs:.2f} | {base} | {chain} | {atlas} |")
    # The chain's trade-off: fewer levels waste less of its level 0 (a full chain to vertex colors
    # is bounded by S^2 / (2S)^2 = 25%: every coarser level's +1 texels must fit in W >> l).
    if sweep:
        print()
        print("| model | r | levels | eff. level 0 (chain) | eff. all levels (chain) | eff. all levels (atlas) | chain level 0 |")
        print("|---|---|---|---|---|---|---|")
        for name, r, L, e0c, ec, ea, chain in sweep:
            print(f"| {name} | {r} | {L} | {e0c:.1%} | {ec:.1%} | {ea:.1%} | {chain} |")
    goals = []
    for name, r, _, e0, *_rest in rows:
        if r == 4 and name in ("spot", "blub"):
            goals.append(f"{name}: level-0 efficiency at r=4 {e0:.1%} (goal > 85%)")
        if r == 4 and name == "spot":
            goals.append(f"spot: pack at r=4 {_rest[3] * 1000:.1f} ms median (goal < 50 ms)")
    print()
    for g in goals:
        print("- " + g)


if __name__ == "__main__":
    main()
