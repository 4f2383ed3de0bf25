"""Output sized to the job (issue 13, goal 7): a generated photogrammetry-like model (a noisy
4096^2 texture, ~7k triangles in many UV islands, as a scan's) through the converter CLI end to
end, with the seconds of every stage, the .blend's bytes and the bytes of every exported file.

    /usr/bin/python3 bench/output_size.py [--out DIR] [--size 4096] [--n 24] [--render] [--keep]
                                         [--resolution default,auto] [-- EXTRA CLI OPTIONS]

--resolution: the CLI's resolution policies to run, comma-separated, each once ("default": the
CLI's own default, no option given; others are passed as --resolution X). The goal lines give the
first one's figures (the default policy's) with the others' in brackets; a policy that is the
default already is not run twice.

The model: a cube-sphere (6 faces x n x n quads, split into 2 triangles each: n = 24 gives 6912
triangles) with a low-frequency bumpy surface; each cube face is cut into 4 x 4 charts, each chart
an island of the atlas (a 10 x 10 grid of cells with a gutter), its UVs its own grid with a
small jitter (no two islands share a UV edge: seams everywhere, as in a scan). The texture:
smooth colour variation plus per-texel noise of +-24 codes (8-bit sRGB), black outside the
islands. Written as OBJ + MTL + PNG into a temporary folder (kept with --keep).

Goals (printed, from goals()): convert <= 30 s, .blend <= 200 MB, export <= 5 s (2 cores).
The issue's figures before this work (same kind of model): 18 s convert, 110 s export, 31 s
render, 1.0 GB .blend, 810 MB of texture files.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
GOALS = {"convert_seconds": 30.0, "blend_bytes": 200e6, "export_seconds": 5.0}


def cube_sphere(n: int, seed: int = 1):
    """Vertices (V,3) and quads (Q,4) of a bumpy cube-sphere with n x n quads per cube face;
    also per quad its cube face and (i, j) in that face's grid."""
    rng = np.random.default_rng(seed)
    t = np.linspace(-1, 1, n + 1)
    A, B = np.meshgrid(t, t, indexing="ij")
    faces = []
    for axis in range(3):
        for sign in (-1.0, 1.0):
            p = np.empty((n + 1, n + 1, 3))
            p[..., axis] = sign
            p[..., (axis + 1) % 3] = A * sign
            p[..., (axis + 2) % 3] = B
            faces.append(p.reshape(-1, 3))
    P = np.concatenate(faces)
    P /= np.linalg.norm(P, axis=1, keepdims=True)
    # weld the shared cube edges (same point from two faces)
    key = np.round(P * 1e6).astype(np.int64)
    _, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    inverse = inverse.reshape(-1)
    V = P[first]
    k = rng.normal(size=(8, 3))
    bump = 1 + 0.08 * np.sin(V @ k.T * 3).sum(1) / 8 ** 0.5
    V = V * bump[:, None]
    quads, info = [], []
    for f in range(6):
        base = f * (n + 1) * (n + 1)
        for i in range(n):
            for j in range(n):
                a = base + i * (n + 1) + j
                quads.append([a, a + n + 1, a + n + 2, a + 1])
                info.append((f, i, j))
    quads = inverse[np.array(quads)]
    return V.astype(np.float32), quads, np.array(info)


def charts_uv(info, n: int, size: int, charts_per_side: int = 4, cells: int = 10, gutter: int = 6, seed: int = 2):
    """Per quad corner UVs (Q,4,2): each cube face split into charts_per_side^2 islands, island
    k at cell k of a cells x cells grid over the texture, with `gutter` texels of border."""
    rng = np.random.default_rng(seed)
    m = n // charts_per_side                  # quads per chart side
    cell = size / cells
    scale = (cell - 2 * gutter) / m           # texels per quad side
    f, i, j = info[:, 0], info[:, 1], info[:, 2]
    chart = f * charts_per_side ** 2 + (i // m) * charts_per_side + (j // m)
    cx, cy = chart % cells, chart // cells
    li, lj = i % m, j % m
    corner = np.array([[0, 0], [1, 0], [1, 1], [0, 1]])  # (di, dj) of a, a+n+1, a+n+2, a+1
    gi = li[:, None] + corner[None, :, 0]
    gj = lj[:, None] + corner[None, :, 1]
    # a smooth in-chart distortion (the same at a shared grid point: no cracks inside an island)
    jx = 0.25 * np.sin(1.7 * gi + 0.9 * gj + chart[:, None])
    jy = 0.25 * np.cos(1.1 * gi - 1.3 * gj + 2 * chart[:, None])
    x = cx[:, None] * cell + gutter + (gi + jx.clip(-0.3, 0.3) * (gi % m != 0) * (gj % m != 0)) * scale
    y = cy[:, None] * cell + gutter + (gj + jy.clip(-0.3, 0.3) * (gi % m != 0) * (gj % m != 0)) * scale
    del rng
    return np.stack([x / size, y / size], -1), chart


def noisy_texture(size: int, uv, chart, seed: int = 3):
    """(size, size, 3) uint8: smooth colour + per-texel noise inside the islands, black outside."""
    rng = np.random.default_rng(seed)
    u = ((np.arange(size) + 0.5) / size).astype(np.float32)
    out = np.zeros((size, size, 3), np.uint8)
    # island mask from each chart's UV bounding box (charts are axis-aligned cells), 2 texels more
    mask = np.zeros((size, size), bool)
    for c in np.unique(chart):
        p = uv[chart == c].reshape(-1, 2)
        x0, y0 = np.floor(p.min(0) * size).astype(int) - 2
        x1, y1 = np.ceil(p.max(0) * size).astype(int) + 2
        mask[max(0, size - y1):size - y0, max(0, x0):x1] = True
    for y0 in range(0, size, 512):
        v = 1 - ((np.arange(y0, min(size, y0 + 512)) + 0.5) / size).astype(np.float32)
        U, V = np.meshgrid(u, v)
        base = np.stack([0.55 + 0.25 * np.sin(9 * U + 4 * V), 0.45 + 0.2 * np.cos(7 * V - 3 * U),
                         0.35 + 0.2 * np.sin(5 * (U + V))], -1) * 255
        noise = rng.integers(-24, 25, size=base.shape, dtype=np.int16)
        px = np.clip(base + noise, 0, 255).astype(np.uint8)
        px[~mask[y0:y0 + 512]] = 0
        out[y0:y0 + 512] = px
    return out


def write_png(path, px):
    import OpenImageIO as oiio
    out = oiio.ImageOutput.create(path)
    spec = oiio.ImageSpec(px.shape[1], px.shape[0], px.shape[2], "uint8")
    spec.attribute("png:compressionLevel", 1)
    if not (out.open(path, spec) and out.write_image(px) and out.close()):
        raise OSError("cannot write %s" % path)


def make_model(folder: Path, size: int, n: int):
    """OBJ + MTL + PNG of the photogrammetry-like model; returns (obj path, triangles). A model of
    the same size and n already in folder is reused (scan_<size>_<n>.done marks it complete)."""
    done = folder / ("scan_%d_%d.done" % (size, n))
    if done.exists() and (folder / "scan.obj").exists():
        return folder / "scan.obj", 12 * n * n
    V, quads, info = cube_sphere(n)
    uv, chart = charts_uv(info, n, size)
    tex = noisy_texture(size, uv, chart)
    write_png(str(folder / "scan_texture.png"), tex)
    (folder / "scan.mtl").write_text("newmtl scan\nKd 1 1 1\nmap_Kd scan_texture.png\n")
    lines = ["mtllib scan.mtl", "o scan"]
    lines += ["v %.6f %.6f %.6f" % tuple(p) for p in V]
    lines += ["vt %.7f %.7f" % tuple(t) for t in uv.reshape(-1, 2)]
    lines.append("usemtl scan")
    for q, quad in enumerate(quads):  # two triangles per quad, corners' UVs their own (vt per corner)
        a, b, c, d = (int(x) + 1 for x in quad)
        ta, tb, tc, td = (4 * q + k + 1 for k in range(4))
        lines.append("f %d/%d %d/%d %d/%d" % (a, ta, b, tb, c, tc))
        lines.append("f %d/%d %d/%d %d/%d" % (a, ta, c, tc, d, td))
    path = folder / "scan.obj"
    path.write_text("\n".join(lines) + "\n")
    done.write_text("")
    return path, 2 * len(quads)


def run_cli(model: Path, outdir: Path, render: bool, extra):
    cmd = ["blender", "-b", "--factory-startup", "--python", str(ROOT / "scripts" / "convert.py"), "--",
           str(model), str(outdir)] + ([] if render else ["--no-render"]) + list(extra)
    env = dict(os.environ)
    t = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env)
    wall = time.perf_counter() - t
    if proc.returncode != 0:
        sys.stdout.write(proc.stdout[-4000:] + proc.stderr[-4000:])
        raise SystemExit("the converter failed (exit %d)" % proc.returncode)
    fig = json.loads((outdir / (model.stem + "_figures.json")).read_text())
    fig["cli_wall_seconds"] = wall
    return fig


FIGURES = {}   # per policy label (the first is the default's): the figures of main()'s last run


def goals():
    """[(goal_name, met, figures)] of goal 7 from the last run (main() fills FIGURES): the
    default policy's figures decide, the other policies' are printed beside them; measured now,
    with the defaults, when nothing ran yet (bench/run.py asks for it)."""
    if not FIGURES:
        main([])
    if not FIGURES:
        return [("7 convert, .blend, export", False, "the measurement did not finish")]
    labels = list(FIGURES)
    f = FIGURES[labels[0]]

    def others(fmt):
        return "".join("; %s: %s" % (k, fmt(FIGURES[k])) for k in labels[1:])

    def files(g):
        return ", ".join("%s %.1f MB" % (os.path.basename(k), v / 1e6) for k, v in sorted(g["export_files"].items()))

    def conv(g):
        return "%.1f s (%d samples)" % (g["convert_seconds"], g["samples"])

    def blend(g):
        return "%.1f MB" % (g["blend_bytes"] / 1e6)

    def export(g):
        return "%.2f s, %.1f MB in %d files (%s)" % (g["export_seconds"], sum(g["export_files"].values()) / 1e6,
                                                     len(g["export_files"]), files(g))

    return [("7 convert <= 30 s", f["convert_seconds"] <= GOALS["convert_seconds"],
             "%s: %.1f s (%d triangles, %d^2 texture, %d samples)%s" % (
                 labels[0], f["convert_seconds"], f["triangles"], f["size"], f["samples"], others(conv))),
            ("7 .blend <= 200 MB", f["blend_bytes"] <= GOALS["blend_bytes"], "%s: %s%s" % (labels[0], blend(f), others(blend))),
            ("7 export <= 5 s", f["export_seconds"] <= GOALS["export_seconds"],
             "%s: %s%s" % (labels[0], export(f), others(export)))]


def blend_images(blend):
    """{image name: packed bytes} of a saved .blend (Blender run on it), {} when that fails."""
    code = ("import bpy, json; print('MCIMAGES' + json.dumps({i.name: (i.packed_file.size if i.packed_file else 0) "
            "for i in bpy.data.images}))")
    proc = subprocess.run(["blender", "-b", "--factory-startup", str(blend), "--python-expr", code],
                          capture_output=True, text=True)
    for line in proc.stdout.splitlines():
        if line.startswith("MCIMAGES"):
            return json.loads(line[len("MCIMAGES"):])
    return {}


def main(argv=None):
    argv = sys.argv[1:] if argv is None else list(argv)
    extra = []
    if "--" in argv:
        k = argv.index("--")
        argv, extra = argv[:k], argv[k + 1:]
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", help="folder for the model and the results (default: a temporary one)")
    ap.add_argument("--size", type=int, default=4096)
    ap.add_argument("--n", type=int, default=24, help="quads per cube-face side (2 x 6 n^2 triangles)")
    ap.add_argument("--render", action="store_true", help="also render (Cycles) as the CLI does by default")
    ap.add_argument("--keep", action="store_true", help="keep the temporary folder")
    ap.add_argument("--resolution", default="default,auto",
                    help="policies to run, comma-separated (default: the CLI's default, then auto)")
    a = ap.parse_args(argv)
    if "--resolution" in extra:  # the older form, -- --resolution X: that policy alone
        k = extra.index("--resolution")
        a.resolution, extra = ",".join(extra[k + 1:k + 2]), extra[:k] + extra[k + 2:]
    work = Path(a.out) if a.out else Path(tempfile.mkdtemp(prefix="mc_output_size_"))
    work.mkdir(parents=True, exist_ok=True)
    try:
        t = time.perf_counter()
        model, tris = make_model(work, a.size, a.n)
        gen = time.perf_counter() - t
        print("model: %d triangles, %d^2 noisy texture, made in %.1f s (%s)" % (tris, a.size, gen, model))
        FIGURES.clear()
        for policy in [p.strip() for p in a.resolution.split(",") if p.strip()]:
            if policy in FIGURES:
                continue  # the default is this policy: not run twice
            out = work / ("out_" + policy.replace(":", "_"))
            if out.exists():
                shutil.rmtree(out)
            opt = [] if policy == "default" else ["--resolution", policy]
            fig = run_cli(model, out, a.render, opt + extra)
            obj = next(iter(fig["objects"].values()))
            label = str(obj.get("resolution", policy)) if policy == "default" else policy
            if label in FIGURES:
                continue  # the default is this policy: not run twice
            files = {os.path.relpath(p, out / "mct"): os.path.getsize(p) for p in fig["mct_files"]}
            FIGURES[label] = dict(size=a.size, triangles=tris, samples=int(obj.get("samples", 0)),
                                  convert_seconds=float(fig["convert_seconds"]), export_seconds=float(fig["export_seconds"]),
                                  blend_bytes=os.path.getsize(fig["blend"]), export_files=files)
            print("== policy %s%s" % (label, " (the default)" if policy == "default" else ""))
            print("stages (s): import %.2f  convert %.2f  export %.2f  render %s  save %.2f  | CLI wall %.1f"
                  % (fig["import_seconds"], fig["convert_seconds"], fig["export_seconds"],
                     "%.2f" % fig["renders"]["seconds"] if fig.get("renders") else "-", fig["save_seconds"],
                     fig["cli_wall_seconds"]))
            print("convert breakdown (s): %s" % ", ".join("%s %.2f" % (k, v) for k, v in obj.items()
                                                         if k.endswith("_seconds") and isinstance(v, (int, float))))
            for p in fig["mct_files"]:
                if p.endswith("_mct.json"):
                    st = json.load(open(p)).get("seconds", {})
                    print("export breakdown (s): %s" % ", ".join("%s %.2f" % kv for kv in st.items()))
            print("samples %d, texture PSNR %s dB" % (FIGURES[label]["samples"],
                                                      "%.2f" % obj["error_psnr"] if "error_psnr" in obj else "-"))
            print(".blend: %d bytes (%.1f MB); packed images: %s" % (
                FIGURES[label]["blend_bytes"], FIGURES[label]["blend_bytes"] / 1e6,
                ", ".join("%s %.1f MB" % (k, v / 1e6) for k, v in blend_images(fig["blend"]).items() if v) or "none"))
            for k, v in sorted(files.items()):
                print("export file %-40s %12d bytes" % (k, v))
            print("export total %d bytes" % sum(files.values()))
        for name, met, figs in goals():
            print("goal %-22s %-8s %s" % (name, "met" if met else "NOT met", figs))
    finally:
        if not a.out and not a.keep:
            shutil.rmtree(work, ignore_errors=True)
        elif a.keep:
            print("kept", work)


if __name__ == "__main__":
    main()
