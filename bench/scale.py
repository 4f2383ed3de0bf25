"""Scale (issue 5): a generated model with ~1M triangles and a 4096x4096 texture, sampled and
packed, with seconds and peak memory; then seconds against faces and against texels over
more than two decades each, with the fitted exponent (seconds ~ n^k).

    PYTHONPATH=python /usr/bin/python3 bench/scale.py [--out bench/out] [--threads 2] [--r 2]

The model is a flat n x n grid split into 2 n^2 triangles (n = 708: 1,002,528 triangles) with
UV = position, the texture a procedural pattern (smooth gradients, spots, stripes). Resolution:
fixed r (default 2: S = 4, about 8M samples, half the texel count), since density on a 4096^2
texture would ask for r = 4 (140M samples) at this face count. Each large case runs in a child
process and reports its own peak resident memory (ru_maxrss), which sees the C++ allocations;
"after load" is the mesh and the image alone. Goals (reported): 1M triangles + 4096^2 sample and
pack in < 5 s and < 2 GiB on a 2-core machine.
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "python"))


def rss_mib():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def grid(n: int):
    """n x n quads split into 2 n^2 triangles on [0,1]^2, UV = xy."""
    xs = np.linspace(0, 1, n + 1, dtype=np.float32)
    X, Y = np.meshgrid(xs, xs)
    positions = np.stack([X.ravel(), Y.ravel(), np.zeros(X.size, np.float32)], 1)
    idx = np.arange((n + 1) * (n + 1), dtype=np.int32).reshape(n + 1, n + 1)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, 1:].ravel(), idx[1:, :-1].ravel()
    tris = np.stack([np.stack([a, b, c], 1), np.stack([a, c, d], 1)], 1).reshape(-1, 3)
    corners = tris.ravel().astype(np.int32)
    sizes = np.full(len(tris), 3, np.int32)
    uvs = positions[corners, :2].copy()
    return positions, sizes, corners, uvs


def texture(size: int) -> np.ndarray:
    """(size, size, 3) uint8 sRGB procedural texture, computed in row blocks (little memory)."""
    out = np.empty((size, size, 3), np.uint8)
    u = (np.arange(size, dtype=np.float32) + 0.5) / size
    for y0 in range(0, size, 256):
        v = 1 - (np.arange(y0, min(size, y0 + 256), dtype=np.float32) + 0.5) / size
        U, V = np.meshgrid(u, v)
        r = 0.5 + 0.4 * np.sin(2 * np.pi * U * 7) * np.cos(np.pi * V * 5)
        g = 0.5 + 0.35 * np.cos(2 * np.pi * (U * 5 + V * 3))
        b = 0.3 + 0.6 * V
        spots = np.exp(-(((U * 32) % 1 - 0.5) ** 2 + ((V * 32) % 1 - 0.5) ** 2) / 0.02)
        rgb = np.stack([r + 0.4 * spots, g - 0.3 * spots, b], -1)
        stripes = ((U * 96).astype(int) % 6 == 0) & (V > 0.7)
        rgb[stripes] = (0.95, 0.9, 0.2)
        out[y0:y0 + len(v)] = (np.clip(rgb, 0, 1) * 255 + 0.5).astype(np.uint8)
    return out


def measure(n, size, r, method, threads, pack):
    import meshcolors as mc
    arrays = grid(n)
    mesh = mc.Mesh(*arrays)
    px = texture(size)
    image = mc.Image(px, colorspace="srgb", wrap="repeat")
    del px
    loaded = rss_mib()
    t = time.perf_counter()
    colors = mc.sample(mesh, [image], method=method, resolution=r, threads=threads)
    t_sample = time.perf_counter() - t
    after_sample = rss_mib()
    row = {"n": n, "faces": int(mesh.face_count), "texels": size * size, "r": r, "method": method, "threads": threads,
           "samples": int(colors.sample_count), "sample_seconds": t_sample, "rss_loaded_mib": loaded,
           "rss_sample_mib": after_sample}
    if pack:
        t = time.perf_counter()
        mct = mc.pack(mesh, colors, threads=threads)
        row["pack_seconds"] = time.perf_counter() - t
        row["base_size"] = [int(v) for v in mct.level_sizes[0]]
        row["paired_fraction"] = float(mct.stats.paired_fraction)
    row["rss_peak_mib"] = rss_mib()
    return row


def child(n, size, r, method, threads, pack, timeout=900):
    spec = json.dumps({"n": n, "size": size, "r": r, "method": method, "threads": threads, "pack": pack})
    env = dict(os.environ, PYTHONPATH=str(ROOT / "python"))
    p = subprocess.run(["/usr/bin/python3", str(Path(__file__).resolve()), "--worker", spec], capture_output=True,
                       text=True, timeout=timeout, env=env)
    for line in reversed(p.stdout.splitlines()):
        if line.startswith("{"):
            return json.loads(line)
    raise RuntimeError(p.stderr[-2000:])


def exponent(xs, ys):
    k, _ = np.polyfit(np.log(xs), np.log(ys), 1)
    return float(k)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default=str(ROOT / "bench" / "out"))
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--r", type=int, default=2)
    ap.add_argument("--method", default="area")
    ap.add_argument("--n", type=int, default=708, help="grid size of the large model (2 n^2 triangles)")
    ap.add_argument("--size", type=int, default=4096, help="texture size of the large model")
    ap.add_argument("--skip-large", action="store_true")
    ap.add_argument("--worker", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.worker:
        s = json.loads(a.worker)
        print(json.dumps(measure(s["n"], s["size"], s["r"], s["method"], s["threads"], s["pack"])))
        return 0
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    lines = [f"# scale ({a.method}, fixed r = {a.r}, {a.threads} threads; load {os.getloadavg()[0]:.2f} on "
             f"{os.cpu_count()} cores at start)", ""]
    rows = {}
    if not a.skip_large:
        big = child(a.n, a.size, a.r, a.method, a.threads, True)
        total = big["sample_seconds"] + big["pack_seconds"]
        rows["large"] = big
        lines += [f"large: {big['faces']} triangles, {a.size}x{a.size} texture, {big['samples']} samples: sample "
                  f"{big['sample_seconds']:.2f} s + pack {big['pack_seconds']:.2f} s = {total:.2f} s (goal < 5 s: "
                  f"{'met' if total < 5 else 'NOT met'}); peak {big['rss_peak_mib']:.0f} MiB (mesh + image alone "
                  f"{big['rss_loaded_mib']:.0f} MiB; goal < 2048 MiB: {'met' if big['rss_peak_mib'] < 2048 else 'NOT met'}); "
                  f"base image {big['base_size'][0]}x{big['base_size'][1]}, paired {big['paired_fraction']:.1%}", ""]
        print(lines[-2], flush=True)
    # Seconds against faces (texture fixed at 1024^2) and against texels (mesh fixed at 20k faces).
    by_faces = []
    for n in (22, 70, 224, 708):
        r = child(n, 1024, a.r, a.method, a.threads, True)
        by_faces.append(r)
        print(f"  faces {r['faces']:>8d}: sample {r['sample_seconds']:.3f} s, pack {r['pack_seconds']:.3f} s, "
              f"peak {r['rss_peak_mib']:.0f} MiB", flush=True)
    by_texels = []
    for size in (128, 512, 2048, 4096):
        r = child(100, size, a.r, a.method, a.threads, False)
        by_texels.append(r)
        print(f"  texels {r['texels']:>9d}: sample {r['sample_seconds']:.3f} s, peak {r['rss_peak_mib']:.0f} MiB", flush=True)
    kf = exponent([r["faces"] for r in by_faces], [r["sample_seconds"] for r in by_faces])
    kp = exponent([r["faces"] for r in by_faces], [r["pack_seconds"] for r in by_faces])
    kt = exponent([r["texels"] for r in by_texels], [r["sample_seconds"] for r in by_texels])
    lines += ["| faces | texels | samples | sample s | pack s | peak MiB |", "|---|---|---|---|---|---|"]
    lines += [f"| {r['faces']} | {r['texels']} | {r['samples']} | {r['sample_seconds']:.3f} | {r['pack_seconds']:.3f} | "
              f"{r['rss_peak_mib']:.0f} |" for r in by_faces]
    lines += [f"| {r['faces']} | {r['texels']} | {r['samples']} | {r['sample_seconds']:.3f} | | {r['rss_peak_mib']:.0f} |"
              for r in by_texels]
    lines += ["", f"fitted exponents (seconds ~ n^k): sample vs faces k = {kf:.2f}, pack vs faces k = {kp:.2f} "
              f"({by_faces[0]['faces']}..{by_faces[-1]['faces']} faces, 1024^2 texels); sample vs texels k = {kt:.2f} "
              f"({by_texels[0]['texels']}..{by_texels[-1]['texels']} texels, {by_texels[0]['faces']} faces)"]
    print(lines[-1])
    (out / "scale.md").write_text("\n".join(lines) + "\n")
    (out / "scale.json").write_text(json.dumps({"large": rows.get("large"), "by_faces": by_faces, "by_texels": by_texels,
                                                "k_faces": kf, "k_pack": kp, "k_texels": kt}, indent=1))
    print(f"scale: wrote {out}/scale.md, scale.json")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
