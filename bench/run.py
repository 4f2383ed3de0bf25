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
POLICIES = [str(r) for r in range(7)] + ["density", "rmse:1", "rmse:2", "rmse:4"]  # the core's spelling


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


def load_model(spec, workdir: Path):
    """(positions, face_sizes, corner_vertices, corner_uvs), mc.Image, texture path (a PNG)."""
    import meshcolors as mc
    if "obj" in spec:
        d = mc.load_obj(spec["obj"])
        arrays = (d["positions"], d["face_sizes"], d["corner_vertices"], d["corner_uvs"])
        return arrays, mc.Image.read(spec["texture"]), spec["texture"]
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
    return arrays, mc.Image(px, colorspace="srgb", wrap="repeat"), str(path)


# -- child: one configuration -------------------------------------------------------------------
def worker(args) -> dict:
    import meshcolors as mc
    spec = json.loads(args.worker)
    workdir = Path(spec["workdir"])
    arrays, image, _ = load_model(spec["model"], workdir)
    mesh = mc.Mesh(*arrays)
    res = spec["policy"]  # SampleOptions.resolution takes it as written
    rss_loaded = rss_mib()
    row = {"model": spec["model"]["name"], "method": spec["method"], "policy": spec["policy"],
           "faces": int(mesh.face_count), "texels": int(image.width * image.height)}
    options = mc.SampleOptions(method=spec["method"], resolution=res, max_r=spec["max_r"], threads=2)
    best, colors = float("inf"), None
    for _ in range(spec["repeat"]):
        t = time.perf_counter()
        colors = mc.sample(mesh, [image], options)
        best = min(best, time.perf_counter() - t)
    rss_sampled = rss_mib()
    t = time.perf_counter()
    mc.sample(mesh, [image], options, threads=1)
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

    import matplotlib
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


def goals(rows):
    lines = []
    get = lambda m, meth, pol: next((r for r in rows if r["model"] == m and r["method"] == meth
                                     and r.get("policy") == pol and not r.get("error")), None)
    bake = next((r for r in rows if r["model"] == "spot" and r["method"].startswith("blender") and not r.get("error")), None)
    area = get("spot", "area", "density")
    fit0 = get("spot", "fit", "0")
    if bake and area:
        ratio, tratio = bake["rmse"] / area["rmse"], area["seconds_2t"] / bake["seconds_2t"]
        lines.append(f"spot: area@density RMSE {area['rmse']:.3f} vs Blender bake {bake['rmse']:.3f}: {ratio:.1f}x lower "
                     f"(goal >= 5x: {'met' if ratio >= 5 else 'NOT met'}); time {area['seconds_2t']:.3f} s vs bake "
                     f"{bake['seconds_2t']:.3f} s = {tratio:.2f} of it (goal <= 0.1: {'met' if tratio <= 0.1 else 'NOT met'})")
    if bake and fit0:
        lines.append(f"spot: fit@r0 RMSE {fit0['rmse']:.3f} vs Blender bake {bake['rmse']:.3f} "
                     f"(goal fit < bake: {'met' if fit0['rmse'] < bake['rmse'] else 'NOT met'})")
    if not bake:
        lines.append("spot or the Blender bake is absent: goals not evaluated")
    return lines


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default=str(ROOT / "bench" / "out"))
    ap.add_argument("--data", default=str(ROOT / "tests" / "data"))
    ap.add_argument("--models", default="", help="comma-separated subset (spot,blub,sphere,sphere-large)")
    ap.add_argument("--methods", default=",".join(METHODS))
    ap.add_argument("--policies", default=",".join(POLICIES))
    ap.add_argument("--quick", action="store_true", help="r 0..4, density, rmse:2; no sphere-large")
    ap.add_argument("--max-r", type=int, default=8, help="cap of the density and error policies")
    ap.add_argument("--large-max-r", type=int, default=4, help="largest fixed r on sphere-large")
    ap.add_argument("--repeat", type=int, default=2, help="best of N for the 2-thread timing")
    ap.add_argument("--no-pack", action="store_true", help="skip packing and the seam error")
    ap.add_argument("--no-blender", action="store_true")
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
    if args.quick:
        policies = [p for p in policies if p in ("0", "1", "2", "3", "4", "density", "rmse:2")]
        models = [m for m in models if m["name"] != "sphere-large"]
    rows = []
    print(f"bench: {len(models)} models, {len(policies)} policies, methods {args.methods}; load "
          f"{os.getloadavg()[0]:.2f} at start on {os.cpu_count()} cores")
    for spec in models:
        rows.append(corner_floor_row(spec, workdir))
        print(f"  {spec['name']}: corner point baseline RMSE {rows[-1]['rmse']:.3f}", flush=True)
        if not args.no_blender:
            rows.append(blender_row(spec, workdir, args.timeout))
            r = rows[-1]
            print(f"  {spec['name']}: blender bake " + (f"RMSE {r['rmse']:.3f} in {r['seconds_2t']:.3f} s (wall with start-up "
                  f"{r['seconds_wall']:.1f} s)" if not r.get("error") else r["error"]), flush=True)
        for method in args.methods.split(","):
            for policy in policies:
                if spec["name"] == "sphere-large" and policy.startswith("r") and int(policy[1:]) > args.large_max_r:
                    continue
                child = {"model": spec, "method": method, "policy": policy, "repeat": args.repeat,
                         "max_r": args.max_r, "pack": not args.no_pack, "workdir": str(workdir)}
                r = run_child(child, args.timeout)
                r.setdefault("model", spec["name"])
                r.setdefault("method", method)
                r.setdefault("policy", policy)
                rows.append(r)
                if r.get("error"):
                    print(f"  {spec['name']} {method} {policy}: {r['error']}", flush=True)
                else:
                    print(f"  {spec['name']} {method:7s} {policy:8s} {r['samples']:>9d} samples  {r['seconds_2t']:.3f} s "
                          f"(1 thr {r['seconds_1t']:.3f})  RMSE {r['rmse']:.3f}  peak {r['rss_peak_mib']:.0f} MiB"
                          + (f"  seam(8-bit) {r['seam_u8']:.3g}" if 'seam_u8' in r else ""), flush=True)
        write_outputs(rows, out)  # after every model, so a long run leaves results behind
    lines = goals(rows)
    (out / "goals.txt").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    print(f"bench: wrote {out}/results.csv, results.md, error_vs_seconds.png, goals.txt")
    shutil.rmtree(workdir, ignore_errors=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
