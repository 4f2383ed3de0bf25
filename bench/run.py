"""Run time against error (issue 5): every model x method x resolution policy, beside two
baselines measured in the same run (the one-color-per-corner point sample and Blender's own
Cycles bake to a color attribute).

    PYTHONPATH=python /usr/bin/python3 bench/run.py --out bench/out            # everything
    PYTHONPATH=python /usr/bin/python3 bench/run.py --out bench/out --quick    # r 0..4, fewer configs

Models: spot and blub from tests/data, the built-in procedurally
textured UV sphere of meshcolors.demo ("sphere", 512x256 texture) and a larger one
("sphere-large", 128x256 rings/segments, 2048x1024 texture). Methods: point, area, fit and
average (SPEC 4's plain hat average). Policies: fixed r = 0..6, density, error targets 1, 2, 4.

Each configuration runs in its own child process (a fresh interpreter), so its peak memory
(ru_maxrss of the child, which sees the C++ allocations) is its own. Per configuration: wall
seconds of mc.sample with 2 threads (best of --repeat) and with 1, peak resident MiB (after
loading the model, and after sampling and packing), samples, texture-space error (SPEC 6:
mc.texture_error, 8-bit sRGB scale and linear), and the seam error of its mesh color texture
(mc.pack, then the reference sampler's seam error at level 0 on the float chain and on the 8-bit
images, in 8-bit code values).

Writes OUT/results.csv, OUT/results.md and OUT/error_vs_seconds.png (RMSE against seconds,
log-log, Pareto front of the mesh color configurations marked, baselines as stars). Goals
(reported, not asserted): on spot, area at density has >= 5x lower RMSE than Blender's bake
and takes <= 1/10 of its time; at r = 0 fit beats Blender's bake.
"""
from __future__ import annotations

import argparse
import csv
import json
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "python"))
PY = "/usr/bin/python3"
METHODS = ("point", "area", "fit", "average")
# The core's spelling; "default" is SampleOptions() as it comes (no resolution, no max_r given).
POLICIES = [str(r) for r in range(7)] + ["density", "default", "rmse:1", "rmse:2", "rmse:4"]


def rss_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # Linux: KiB


# -- models -------------------------------------------------------------------------------------
def model_list(data: Path):
    out = []
    for name, folder, obj, tex in (("spot", "spot", "spot_triangulated.obj", "spot_texture.png"),
                                   ("blub", "blub", "blub_triangulated.obj", "blub_texture.png")):
        if (data / folder / obj).exists():
            out.append({"name": name, "obj": str(data / folder / obj), "texture": str(data / folder / tex)})
        else:
            print(f"bench: {name} skipped ({data / folder / obj} absent)")
    out.append({"name": "sphere", "generated": [48, 96, 512, 256]})
    out.append({"name": "sphere-large", "generated": [128, 256, 2048, 1024]})
    return out


def load_model(spec, workdir: Path, filter_space: str = "linear"):
    """(positions, face_sizes, corner_vertices, corner_uvs), mc.Image, texture path (a PNG).
    filter_space "encoded": as the add-on hands an 8-bit sRGB image over (Cycles' filtering)."""
    import meshcolors as mc
    if "obj" in spec:
        d = mc.load_obj(spec["obj"])
        arrays = (d["positions"], d["face_sizes"], d["corner_vertices"], d["corner_uvs"])
        return arrays, mc.Image.read(spec["texture"], filter_space=filter_space), spec["texture"]
    from meshcolors.demo import painted_texture, sphere
    rings, segments, w, h = spec["generated"]
    arrays = sphere(rings, segments)
    px = painted_texture(w, h)
    path = workdir / f"{spec['name']}_texture.png"
    if not path.exists():
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        plt.imsave(str(path), px)
    return arrays, mc.Image(px, colorspace="srgb", wrap="repeat", filter_space=filter_space), str(path)


# -- child: one configuration -------------------------------------------------------------------
def worker(args) -> dict:
    import meshcolors as mc
    spec = json.loads(args.worker)
    workdir = Path(spec["workdir"])
    arrays, image, _ = load_model(spec["model"], workdir, spec.get("filter_space", "linear"))
    mesh = mc.Mesh(*arrays)
    res = spec["policy"]  # SampleOptions.resolution takes it as written
    rss_loaded = rss_mib()
    row = {"model": spec["model"]["name"], "method": spec["method"], "policy": spec["policy"],
           "faces": int(mesh.face_count), "texels": int(image.width * image.height)}
    if res == "default":
        options = mc.SampleOptions(method=spec["method"], threads=2)
    else:
        options = mc.SampleOptions(method=spec["method"], resolution=res, max_r=spec["max_r"], threads=2)
    best, colors = float("inf"), None
    for _ in range(spec["repeat"]):
        t = time.perf_counter()
        colors = mc.sample(mesh, [image], options)
        best = min(best, time.perf_counter() - t)
    rss_sampled = rss_mib()
    t = time.perf_counter()
    one = mc.sample(mesh, [image], options, threads=1)
    # Goal 8 (issue 13): the result does not depend on the thread count, bit for bit.
    row["same_bits_1_2_threads"] = bool(np.array_equal(np.asarray(one.colors).view(np.uint32),
                                                       np.asarray(colors.colors).view(np.uint32)))
    row.update(seconds_2t=best, seconds_1t=time.perf_counter() - t, samples=int(colors.sample_count),
               r_min=int(colors.face_r.min()), r_max=int(colors.face_r.max()),
               rss_loaded_mib=rss_loaded, rss_sample_mib=rss_sampled)
    if spec["pack"]:  # the whole pipeline once more, as the add-on and the CLI run it
        conv = mc.convert(mesh, [image], options)
        colors, e, mct = conv.colors, conv.error, conv.texture
        row["pack_seconds"] = conv.seconds["pack"]
    else:
        e = mc.texture_error(mesh, [image], colors, threads=2)
    row.update(rmse=e.rmse, psnr=e.psnr, rmse_linear=e.rmse_linear, max_err=e.max_abs)
    if spec["pack"]:
        row["seam_float"] = mct.seam_error(0, "chain", threads=2)
        row["seam_u8"] = mct.seam_error(0, "chain", u8=True, threads=2) * 255.0
        row["texel_efficiency"] = float(mct.stats.texel_efficiency)
        row["mct_rmse"] = mc.texture_error(mesh, [image], mct.colors, threads=2).rmse
    row["rss_peak_mib"] = rss_mib()
    return row


def run_child(spec: dict, timeout: float) -> dict:
    cmd = [PY, str(Path(__file__).resolve()), "--worker", json.dumps(spec)]
    env = dict(os.environ, PYTHONPATH=str(ROOT / "python"))
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=env)
    except subprocess.TimeoutExpired:
        return {"error": f"timeout > {timeout:.0f} s"}
    for line in reversed(p.stdout.splitlines()):
        if line.startswith("{"):
            return json.loads(line)
    err = (p.stderr.strip().splitlines() or ["?"])[-1]
    return {"error": err[:120]}


# -- baselines ----------------------------------------------------------------------------------
def corner_floor_row(spec, workdir):
    import meshcolors as mc
    from meshcolors.demo import corner_floor
    arrays, image, _ = load_model(spec, workdir)
    t = time.perf_counter()
    positions, sizes, corners, uvs = arrays
    split = mc.Mesh(positions[corners], sizes, np.arange(len(corners), dtype=np.int32), uvs)
    colors = mc.sample(split, [image], method="point", resolution=0, threads=2)
    seconds = time.perf_counter() - t
    e = corner_floor(*arrays, image)
    return {"model": spec["name"], "method": "corner point (baseline)", "policy": "r0 split", "seconds_2t": seconds,
            "samples": int(colors.sample_count), "rmse": e.rmse, "psnr": e.psnr, "rmse_linear": e.rmse_linear,
            "max_err": e.max_abs, "faces": int(split.face_count), "texels": int(image.width * image.height)}


def blender_row(spec, workdir, timeout):
    import meshcolors as mc
    blender = shutil.which("blender")
    if not blender:
        return {"model": spec["name"], "method": "blender bake (baseline)", "error": "blender not found"}
    arrays, image, texture = load_model(spec, workdir)
    positions, sizes, corners, uvs = arrays
    npz = workdir / f"{spec['name']}_mesh.npz"
    np.savez(npz, positions=positions, face_sizes=sizes, corner_vertices=corners, corner_uvs=uvs)
    out = workdir / f"{spec['name']}_bake.npy"
    cmd = [blender, "-b", "--factory-startup", "--python", str(ROOT / "bench" / "blender_bake.py"), "--",
           str(npz), texture, str(out), "2"]
    t = time.perf_counter()
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return {"model": spec["name"], "method": "blender bake (baseline)", "error": "timeout"}
    wall = time.perf_counter() - t
    if not out.exists():
        return {"model": spec["name"], "method": "blender bake (baseline)", "error": (p.stderr or p.stdout)[-120:]}
    meta = json.loads((workdir / f"{spec['name']}_bake.npy.json").read_text())
    baked = np.load(out).astype(np.float32)
    baked[:, 3] = 1.0
    # One vertex per corner, the baked corner colors as r = 0 vertex colors, same error measure.
    split = mc.Mesh(positions[corners], sizes, np.arange(len(corners), dtype=np.int32), uvs)
    colors = mc.colors_from_array(split, np.zeros(split.face_count, np.int64), baked)
    e = mc.texture_error(split, [image], colors, threads=2)
    return {"model": spec["name"], "method": "blender bake (baseline)", "policy": "EMIT, 1 sample/corner",
            "seconds_2t": meta["seconds"], "seconds_wall": wall, "samples": int(len(corners)), "rmse": e.rmse,
            "psnr": e.psnr, "rmse_linear": e.rmse_linear, "max_err": e.max_abs,
            "faces": int(split.face_count), "texels": int(image.width * image.height)}


# -- outputs ------------------------------------------------------------------------------------
COLUMNS = ["model", "method", "policy", "faces", "texels", "samples", "r_min", "r_max", "seconds_2t", "seconds_1t",
           "seconds_wall", "rss_loaded_mib", "rss_sample_mib", "rss_peak_mib", "rmse", "psnr", "rmse_linear",
           "max_err", "pack_seconds", "seam_float", "seam_u8", "texel_efficiency", "mct_rmse", "error"]


def fmt(v):
    if isinstance(v, float):
        return f"{v:.4g}" if abs(v) < 1e5 else f"{v:.3e}"
    return "" if v is None else str(v)


def pareto(points):
    """Indices of the points (seconds, rmse) no other point beats in both."""
    order = sorted(range(len(points)), key=lambda i: (points[i][0], points[i][1]))
    front, best = [], float("inf")
    for i in order:
        if points[i][1] < best:
            front.append(i)
            best = points[i][1]
    return front


def write_outputs(rows, out: Path):
    with open(out / "results.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: r.get(k, "") for k in COLUMNS})
    md = ["| model | method | policy | samples | s (2 thr) | s (1 thr) | peak MiB | RMSE | PSNR dB | seam (8-bit codes) | pack s |",
          "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if "error" in r and r["error"]:
            md.append(f"| {r.get('model')} | {r.get('method')} | {r.get('policy', '')} | | | | | ({r['error']}) | | | |")
            continue
        md.append("| " + " | ".join(fmt(r.get(k)) for k in ("model", "method", "policy", "samples", "seconds_2t", "seconds_1t",
                                                          "rss_peak_mib", "rmse", "psnr", "seam_u8", "pack_seconds")) + " |")
    (out / "results.md").write_text("\n".join(md) + "\n")

    try:
        import matplotlib
    except ImportError:  # the tables above are the results; the plot is optional
        print("bench: matplotlib absent (apt-get install python3-matplotlib): no error_vs_seconds.png")
        return
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    models = list(dict.fromkeys(r["model"] for r in rows))
    fig, axes = plt.subplots(1, len(models), figsize=(5.2 * len(models), 4.4), squeeze=False)
    colors = {"point": "tab:blue", "area": "tab:green", "fit": "tab:red", "average": "tab:gray"}
    for ax, model in zip(axes[0], models):
        ok = [r for r in rows if r["model"] == model and not r.get("error") and r.get("seconds_2t")]
        ours = [r for r in ok if r["method"] in colors]
        for m, c in colors.items():
            pts = [(r["seconds_2t"], r["rmse"]) for r in ours if r["method"] == m]
            if pts:
                ax.scatter(*zip(*pts), s=18, c=c, label=m, alpha=0.8)
        if ours:
            pts = [(r["seconds_2t"], max(r["rmse"], 1e-3)) for r in ours]
            front = pareto(pts)
            ax.plot([pts[i][0] for i in front], [pts[i][1] for i in front], "k--", lw=1, label="Pareto front")
            for i in front:
                ax.annotate(f"{ours[i]['method']} {ours[i]['policy']}", pts[i], fontsize=6, xytext=(3, 3),
                            textcoords="offset points")
        for r in ok:
            if "baseline" in r["method"]:
                ax.scatter([r["seconds_2t"]], [r["rmse"]], marker="*", s=140,
                           c="orange" if "blender" in r["method"] else "purple", label=r["method"], zorder=5)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("seconds (2 threads)")
        ax.set_ylabel("texture-space RMSE (8-bit sRGB)")
        ax.set_title(model)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(out / "error_vs_seconds.png", dpi=120)


def affine_exactness() -> tuple[float, float]:
    """Goal 8's exactness half: a texture affine in UV over a warped grid (triangles and quads,
    UVs inside the texel-centre range) is reproduced by point, area and fit at r = 0..4. Returns
    the worst absolute error of the evaluated colors against the affine values, (point/area,
    fit); the C++ test Exactness.AffineTextureReproduced bounds them by 2e-6 and 2e-5."""
    import meshcolors as mc
    rng = np.random.default_rng(1)
    worst = {"pa": 0.0, "fit": 0.0}
    n, size = 4, 64
    ys, xs = np.mgrid[0:size, 0:size]
    u, v = (xs + 0.5) / size, 1.0 - (ys + 0.5) / size  # texel centres; row 0 at the top
    affine = lambda u, v: np.stack([0.1 + 0.5 * u + 0.2 * v, 0.3 + 0.4 * v, 0.7 - 0.3 * u + 0.1 * v,
                                    np.ones_like(u)], -1)
    image = mc.Image(affine(u, v).astype(np.float32), colorspace="linear", wrap="clamp")
    g = np.linspace(0.0, 1.0, n + 1)
    pos = np.array([[x, y, 0.0] for y in g for x in g], np.float32)
    uvs_v = 0.1 + 0.8 * pos[:, :2] + 0.02 * np.sin(7 * pos[:, [1, 0]])  # warped: a triangle stays affine
    for quads in (False, True):
        sizes, corners = [], []
        for y in range(n):
            for x in range(n):
                a, b, c, d = y * (n + 1) + x, y * (n + 1) + x + 1, (y + 1) * (n + 1) + x + 1, (y + 1) * (n + 1) + x
                if quads:
                    sizes.append(4), corners.extend([a, b, c, d])
                else:
                    sizes += [3, 3]
                    corners.extend([a, b, c, a, c, d])
        corners = np.array(corners, np.int32)
        # A quad's UVs must be a parallelogram for the texture to stay affine over it: plain grid UVs.
        uv = (0.1 + 0.8 * pos[corners, :2]) if quads else uvs_v[corners]
        mesh = mc.Mesh(pos, np.array(sizes, np.int32), corners, uv.astype(np.float32))
        F = mesh.face_count
        faces = np.repeat(np.arange(F, dtype=np.uint32), 20)
        coords = rng.random((len(faces), 2)).astype(np.float32)
        if not quads:
            flip = coords.sum(1) > 1
            coords[flip] = 1 - coords[flip]
        first = np.asarray(mesh.face_first)
        fc = np.asarray(mesh.face_corners)
        cu = np.asarray(mesh.corner_uvs, np.float64)
        c0, c1, c2 = (cu[fc[first[faces] + k]] for k in range(3))
        x, y = coords[:, :1].astype(np.float64), coords[:, 1:].astype(np.float64)
        if quads:
            c3 = cu[fc[first[faces] + 3]]
            uvq = (1 - x) * (1 - y) * c0 + x * (1 - y) * c1 + x * y * c2 + (1 - x) * y * c3
        else:
            uvq = c0 + x * (c1 - c0) + y * (c2 - c0)
        want = affine(uvq[:, 0], uvq[:, 1])
        for method in ("point", "area", "fit"):
            for r in range(5):
                colors = mc.sample(mesh, [image], method=method, resolution=r, fit_tolerance=1e-7, threads=2)
                got = colors.evaluate(faces, coords)
                key = "fit" if method == "fit" else "pa"
                worst[key] = max(worst[key], float(np.abs(got - want).max()))
    return worst["pa"], worst["fit"]


def kernel_figures() -> dict:
    """Goal 1's per-sample kernel figures from bench/kernels.py (current build, no callgrind)."""
    sys.path.insert(0, str(ROOT / "bench"))
    import kernels
    data = ROOT / "tests" / "data" / "spot"
    common = ["--obj", str(data / "spot_triangulated.obj"), "--texture", str(data / "spot_texture.png"),
              "--policy", "density"]
    return kernels.measure(str(ROOT / "python"), common, ["point", "area"], callgrind=False, repeat=3)


OTHER_GOALS = ("allocation", "fit_multigrid", "scale", "output_size")  # bench/<name>.py: goals 2-7


def other_goals(quick: bool) -> list:
    """(goal, met, figures) from the other benchmarks' optional goals() (issue 13, goals 2-7):
    each bench/<name>.py that defines goals() is imported and asked; absent ones are listed."""
    import importlib
    import inspect
    sys.path.insert(0, str(ROOT / "bench"))
    out = []
    for name in OTHER_GOALS:
        if not (ROOT / "bench" / f"{name}.py").exists():
            out.append((f"bench/{name}.py", None, "absent"))
            continue
        try:
            mod = importlib.import_module(name)
            fn = getattr(mod, "goals", None)
            if fn is None:
                out.append((f"bench/{name}.py", None, "has no goals()"))
                continue
            res = fn(quick=quick) if "quick" in inspect.signature(fn).parameters else fn()
            out.extend((str(g), bool(m), str(f)) for g, m, f in res)
        except Exception as e:  # one benchmark's failure does not hide the others' lines
            out.append((f"bench/{name}.py", False, f"failed: {type(e).__name__}: {e}"))
    return out


def goals(rows, kernels_res=None, exact=None, others=()):
    """Issue 13's goals as lines 'goal N: ...: met / NOT met (figures)', from the rows of this
    run (the Blender bake beside them), plus the earlier issue-5 goals."""
    lines = []
    get = lambda m, meth, pol: next((r for r in rows if r["model"] == m and r["method"] == meth
                                     and r.get("policy") == pol and not r.get("error")), None)
    mark = lambda ok: "met" if ok else "NOT met"
    bake = next((r for r in rows if r["model"] == "spot" and r["method"].startswith("blender") and not r.get("error")), None)
    area_default = get("spot", "area", "default")
    if bake and area_default:
        t = area_default["seconds_2t"] / bake["seconds_2t"]
        lines.append(f"goal 1: spot area at the default policy <= 0.1x the bake's time (2 threads): {mark(t <= 0.1)} "
                     f"({area_default['seconds_2t']:.3f} s vs bake {bake['seconds_2t']:.3f} s = {t:.2f}x; "
                     f"{area_default['samples']} samples, RMSE {area_default['rmse']:.3f} vs bake {bake['rmse']:.3f})")
    else:
        lines.append("goal 1: spot area at the default policy vs the bake: not evaluated (" +
                     ("no bake" if not bake else "no area/default row") + ")")
    encoded = get("spot", "area (encoded)", "default")
    if bake and encoded:  # the same goal on the add-on's path (Blender's 8-bit images: encoded filtering)
        t = encoded["seconds_2t"] / bake["seconds_2t"]
        lines.append(f"goal 1 (the add-on's path, filter_space encoded): {mark(t <= 0.1)} "
                     f"({encoded['seconds_2t']:.3f} s vs bake {bake['seconds_2t']:.3f} s = {t:.2f}x; "
                     f"{encoded['samples']} samples, RMSE {encoded['rmse']:.3f} against the code-filtered source)")
    if kernels_res:
        sys.path.insert(0, str(ROOT / "bench"))
        import kernels
        for goal, met, figures in kernels.goals(kernels_res):
            lines.append(f"goal {goal}: {mark(met)} ({figures})")
    checked = [r for r in rows if "same_bits_1_2_threads" in r]
    if checked:
        differ = [f"{r['model']} {r['method']} {r['policy']}" for r in checked if not r["same_bits_1_2_threads"]]
        ok = not differ
        figures = f"{len(checked)} configurations bit-compared 1 vs 2 threads" + (f"; differ: {', '.join(differ)}" if differ else "")
        if exact is not None:
            ok = ok and exact[0] <= 2e-6 and exact[1] <= 2e-5
            figures += f"; affine texture, r 0..4, worst error point/area {exact[0]:.2e} (<= 2e-6), fit {exact[1]:.2e} (<= 2e-5)"
        lines.append(f"goal 8: bit-identical across thread counts, affine textures exact: {mark(ok)} ({figures})")
    for goal, met, figures in others:
        lines.append(f"goal {goal}: {'not evaluated' if met is None else mark(met)} ({figures})")
    # The earlier goals (issue 5), kept for comparison.
    area = get("spot", "area", "density")
    fit0 = get("spot", "fit", "0")
    if bake and area:
        ratio, tratio = bake["rmse"] / area["rmse"], area["seconds_2t"] / bake["seconds_2t"]
        lines.append(f"issue 5: spot area@density RMSE {area['rmse']:.3f} vs Blender bake {bake['rmse']:.3f}: {ratio:.1f}x lower "
                     f"(goal >= 5x: {mark(ratio >= 5)}); time {area['seconds_2t']:.3f} s vs bake "
                     f"{bake['seconds_2t']:.3f} s = {tratio:.2f} of it (goal <= 0.1: {mark(tratio <= 0.1)})")
    if bake and fit0:
        lines.append(f"issue 5: spot fit@r0 RMSE {fit0['rmse']:.3f} vs Blender bake {bake['rmse']:.3f} "
                     f"(goal fit < bake: {mark(fit0['rmse'] < bake['rmse'])})")
    return lines


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default=str(ROOT / "bench" / "out"))
    ap.add_argument("--data", default=str(ROOT / "tests" / "data"))
    ap.add_argument("--models", default="", help="comma-separated subset (spot,blub,sphere,sphere-large)")
    ap.add_argument("--methods", default=",".join(METHODS))
    ap.add_argument("--policies", default=",".join(POLICIES))
    ap.add_argument("--quick", action="store_true", help="spot and blub; point, area (and fit on spot); r 0 and 4, density, default")
    ap.add_argument("--max-r", type=int, default=8, help="cap of the density and error policies")
    ap.add_argument("--large-max-r", type=int, default=4, help="largest fixed r on sphere-large")
    ap.add_argument("--repeat", type=int, default=2, help="best of N for the 2-thread timing")
    ap.add_argument("--no-pack", action="store_true", help="skip packing and the seam error")
    ap.add_argument("--no-blender", action="store_true")
    ap.add_argument("--no-goals", action="store_true", help="skip the goal-only measurements (kernels, exactness, "
                    "bench/{allocation,fit_multigrid,scale,output_size}.py goals())")
    ap.add_argument("--timeout", type=float, default=600)
    ap.add_argument("--worker", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        print(json.dumps(worker(args)))
        return 0

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    workdir = Path(tempfile.mkdtemp(prefix="meshcolors-bench-"))
    models = model_list(Path(args.data))
    if args.models:
        keep = args.models.split(",")
        models = [m for m in models if m["name"] in keep]
    policies = args.policies.split(",")
    methods = args.methods.split(",")
    if args.quick:  # a couple of minutes: spot and blub, point/area/fit, the policies the goals read
        policies = [p for p in policies if p in ("0", "4", "density", "default")]
        models = [m for m in models if m["name"] in ("spot", "blub")]
        methods = [m for m in methods if m in ("point", "area", "fit")]
    rows = []
    print(f"bench: {len(models)} models, {len(policies)} policies, methods {','.join(methods)}; load "
          f"{os.getloadavg()[0]:.2f} at start on {os.cpu_count()} cores")
    for spec in models:
        rows.append(corner_floor_row(spec, workdir))
        print(f"  {spec['name']}: corner point baseline RMSE {rows[-1]['rmse']:.3f}", flush=True)
        if not args.no_blender:
            rows.append(blender_row(spec, workdir, args.timeout))
            r = rows[-1]
            print(f"  {spec['name']}: blender bake " + (f"RMSE {r['rmse']:.3f} in {r['seconds_2t']:.3f} s (wall with start-up "
                  f"{r['seconds_wall']:.1f} s)" if not r.get("error") else r["error"]), flush=True)
        for method in methods:
            if args.quick and method == "fit" and spec["name"] != "spot":
                continue  # fit on blub at density alone takes ~20 s with packing
            for policy in policies:
                if spec["name"] == "sphere-large" and policy.startswith("r") and int(policy[1:]) > args.large_max_r:
                    continue
                # Spot's area at the default policy once more as the add-on runs it (8-bit sRGB
                # images filtered in their codes, filter_space "encoded"): goal 1's second line.
                spaces = ["linear"] + (["encoded"] if (spec["name"], method, policy) == ("spot", "area", "default") else [])
                for space in spaces:
                    label = method if space == "linear" else f"{method} (encoded)"
                    child = {"model": spec, "method": method, "policy": policy, "repeat": args.repeat,
                             "max_r": args.max_r, "pack": not args.no_pack, "workdir": str(workdir),
                             "filter_space": space}
                    r = run_child(child, args.timeout)
                    r.setdefault("model", spec["name"])
                    r["method"] = label
                    r.setdefault("policy", policy)
                    rows.append(r)
                    if r.get("error"):
                        print(f"  {spec['name']} {label} {policy}: {r['error']}", flush=True)
                    else:
                        print(f"  {spec['name']} {label:7s} {policy:8s} {r['samples']:>9d} samples  {r['seconds_2t']:.3f} s "
                              f"(1 thr {r['seconds_1t']:.3f})  RMSE {r['rmse']:.3f}  peak {r['rss_peak_mib']:.0f} MiB"
                              + (f"  seam(8-bit) {r['seam_u8']:.3g}" if 'seam_u8' in r else ""), flush=True)
        write_outputs(rows, out)  # after every model, so a long run leaves results behind
    kernels_res = exact = None
    others = []
    if not args.no_goals:
        print("bench: goal figures (kernels, affine exactness, the other benchmarks' goals())", flush=True)
        try:
            kernels_res = kernel_figures()
        except Exception as e:
            print(f"  kernels: {e}")
        exact = affine_exactness()
        others = other_goals(args.quick)
    lines = goals(rows, kernels_res, exact, others)
    (out / "goals.txt").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    print(f"bench: wrote {out}/results.csv, results.md, error_vs_seconds.png, goals.txt")
    shutil.rmtree(workdir, ignore_errors=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
