"""Mip chains of the mesh color texture (issue 14): per model and resolution policy, the levels
L against max r_f, texel efficiency (level 0, chain, atlas) and the seam error at every level in
both containers, float (linear) and 8-bit (sRGB code scale). Baseline in the same run: the same
colors packed with max_level = min r_f, the levels the texture held before blocks kept their
size past vertex colors (the chain then stopped at the coarsest face).

    PYTHONPATH=python /usr/bin/python3 bench/mips.py [--quick] [--json out.json]
"""
import argparse
import json
import os
import sys
import time

import numpy as np

import meshcolors as mc

DATA = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "data")
MODELS = {"spot": ("spot", "spot_triangulated.obj", "spot_texture.png"),
          "blub-tris": ("blub", "blub_triangulated.obj", "blub_texture.png"),
          "blub-quads": ("blub", "blub_quadrangulated.obj", "blub_texture.png")}


def load(name):
    folder, obj, png = MODELS[name]
    d = mc.load_obj(os.path.join(DATA, folder, obj))
    mesh = mc.Mesh(d["positions"], d["face_sizes"], d["corner_vertices"], d["corner_uvs"])
    return mesh, mc.Image.read(os.path.join(DATA, folder, png))


def mixed_r(mesh, seed=14):
    """A fixed mixed-level case: r_f in 0..4 by a fixed pseudo-random draw."""
    return np.random.default_rng(seed).integers(0, 5, mesh.face_count)


def measure(mct, points=2):
    out = {"levels": mct.levels, "chain_levels": mct.chain_levels, "r_max": int(np.max(mct.r)), "r_min": int(np.min(mct.r)),
           "eff_level0": mct.stats.texel_efficiency, "eff_chain": mct.stats.texel_efficiency_chain,
           "eff_atlas": mct.stats.texel_efficiency_atlas, "chain": list(mct.chain_size),
           "atlas": list(mct.atlas_size), "seam": []}
    for l in range(mct.levels):
        row = {}
        for c in ("chain", "atlas"):
            if c == "chain" and l >= mct.chain_levels:
                row[c + "_float"] = row[c + "_u8"] = float("nan")
                continue
            row[c + "_float"] = mct.seam_error(l, c, points_per_segment=points)
            row[c + "_u8"] = mct.seam_error(l, c, u8=True, points_per_segment=points)
        out["seam"].append(row)
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="spot only")
    ap.add_argument("--json")
    a = ap.parse_args()
    results = {}
    for name in (["spot"] if a.quick else list(MODELS)):
        mesh, image = load(name)
        for policy in ("density", "mixed"):
            if policy == "density":
                colors = mc.sample(mesh, [image], method="area", resolution="density")
            else:
                colors = mc.sample(mesh, [image], method="area", face_r=mixed_r(mesh))
            t0 = time.perf_counter()
            mct = mc.pack(mesh, colors)
            sec = time.perf_counter() - t0
            m = measure(mct)
            m["pack_seconds"] = sec
            t0 = time.perf_counter()
            base = mc.pack(mesh, colors, max_level=int(np.min(colors.face_r)))
            base_sec = time.perf_counter() - t0
            m["baseline"] = {"levels": base.levels, "eff_level0": base.stats.texel_efficiency,
                             "eff_chain": base.stats.texel_efficiency_chain,
                             "eff_atlas": base.stats.texel_efficiency_atlas, "pack_seconds": base_sec}
            results[f"{name}/{policy}"] = m
            print(f"{name:10s} {policy:8s} levels {m['levels']} chain {m['chain_levels']} (r {m['r_min']}..{m['r_max']}) "
                  f"eff level0 {m['eff_level0']:.1%} chain {m['eff_chain']:.1%} atlas {m['eff_atlas']:.1%} "
                  f"chain size {m['chain']} atlas size {m['atlas']} pack {sec:.2f} s")
            b = m["baseline"]
            print(f"{'':10s} {'baseline':8s} levels {b['levels']} (max_level = min r_f) eff level0 "
                  f"{b['eff_level0']:.1%} chain {b['eff_chain']:.1%} atlas {b['eff_atlas']:.1%} "
                  f"pack {b['pack_seconds']:.2f} s")
            for l, s in enumerate(m["seam"]):
                print(f"    level {l}: seam chain {s['chain_float']:.2e} / {s['chain_u8'] * 255:.3f} code, "
                      f"atlas {s['atlas_float']:.2e} / {s['atlas_u8'] * 255:.3f} code")
            sys.stdout.flush()
    if a.json:
        with open(a.json, "w") as f:
            json.dump(results, f, indent=1)


if __name__ == "__main__":
    main()
