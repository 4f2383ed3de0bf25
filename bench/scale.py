"""Scale (issues 5 and 13): a generated model with ~1M triangles and a 4096x4096 texture, sampled
and packed, with seconds per stage and peak memory; packing speed on spot (issue 13 goal 5); then
seconds against faces and against texels over more than two decades each, with the fitted
exponent (seconds ~ n^k).

    PYTHONPATH=python /usr/bin/python3 bench/scale.py [--out bench/out] [--threads 2] [--r R] [--resolution RES]
        [--skip-large] [--skip-spot] [--skip-sweep] [--skip-other-goals]

The model is a flat n x n grid split into 2 n^2 triangles (n = 708: 1,002,528 triangles) with
UV = position, the texture a procedural pattern (smooth gradients, spots, stripes). Resolution:
the default policy and method (SampleOptions()), or a fixed r with --r (the issue 5 figures used
r = 2: S = 4, about 8M samples, half the texel count), or any resolution with --resolution (auto,
rmse:X: the level choice is then timed apart and reported inside the sample seconds). Each large case runs in a child process
and reports its own peak resident memory (ru_maxrss), which sees the C++ allocations; "after
load" is the mesh and the image alone.

Goals (issue 13, printed as met / NOT met by goals()):
  5. spot packed at fixed r = 6 in <= 0.3 s (2 threads, best of 3); pack seconds ~ samples^k
     over r = 2..6 with k <= 1.1.
  6. 1M triangles + 4096^2 texture, sample + pack <= 2 s on 2 cores, peak RSS < 2 GiB.
Other benchmarks' goals (bench/output_size.py, when it has goals()) are printed after ours, in
their own section below.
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
    """One case in this process: seconds per stage (mesh build, sample, pack and the pack's own
    stages) and the peak RSS after each. r None: the default policy (SampleOptions())."""
    import meshcolors as mc
    t = time.perf_counter()
    arrays = grid(n)
    px = texture(size)
    t_generate = time.perf_counter() - t
    t = time.perf_counter()
    mesh = mc.Mesh(*arrays)
    del arrays
    image = mc.Image(px, colorspace="srgb", wrap="repeat")
    del px
    t_build = time.perf_counter() - t
    loaded = rss_mib()
    options = mc.SampleOptions(threads=threads) if method is None else mc.SampleOptions(method=method, threads=threads)
    if r is not None:
        options.resolution = str(r)
    # The goal's memory bound as the sampler's own working-memory limit: a policy that asks for
    # more (density at this face count: r = 4, about 128M samples) is refused up front instead of
    # swapping the machine; the row then says so.
    options.max_bytes = int(GOAL6_MIB) << 20
    t = time.perf_counter()
    t_choose = None
    try:
        if isinstance(options.resolution, str) and options.resolution != "density":
            # A per-face policy (auto, rmse:X): its level choice timed apart (what sample() does
            # first), then the sampling at those levels; sample_seconds counts both.
            from meshcolors import _core
            face_r = _core._choose_levels(mesh, [image], options)
            t_choose = time.perf_counter() - t
            colors = mc.sample(mesh, [image], options, face_r=face_r)
        else:
            colors = mc.sample(mesh, [image], options)
    except MemoryError as e:
        return {"n": n, "faces": int(mesh.face_count), "texels": size * size, "r": r, "method": options.method,
                "resolution": options.resolution, "threads": threads, "error": str(e), "rss_loaded_mib": loaded,
                "rss_peak_mib": rss_mib()}
    t_sample = time.perf_counter() - t
    after_sample = rss_mib()
    row = {"n": n, "faces": int(mesh.face_count), "texels": size * size, "r": r, "method": options.method,
           "resolution": options.resolution, "threads": threads, "samples": int(colors.sample_count),
           "generate_seconds": t_generate, "build_seconds": t_build, "sample_seconds": t_sample,
           "choose_seconds": t_choose,
           "rss_loaded_mib": loaded, "rss_sample_mib": after_sample}
    if pack:
        t = time.perf_counter()
        mct = mc.pack(mesh, colors, threads=threads)
        row["pack_seconds"] = time.perf_counter() - t
        st = mct.stats
        row["pack_stages"] = {"pairing": st.pairing_seconds, "layout": st.layout_seconds,
                              "fill": st.fill_seconds, "mip (of fill)": st.mip_seconds}
        row["base_size"] = [int(v) for v in mct.level_sizes[0]]
        row["levels"] = int(mct.levels)
        row["paired_fraction"] = float(st.paired_fraction)
    row["rss_peak_mib"] = rss_mib()
    return row


def measure_spot(threads, repeat=3):
    """Goal 5: spot packed at fixed r = 2..6 (point-sampled colors: packing does not depend on
    how they were made), best of `repeat`, plus the density policy. Full mip chains (the default
    max_level)."""
    import meshcolors as mc
    root = ROOT / "tests" / "data" / "spot"
    d = mc.load_obj(str(root / "spot_triangulated.obj"))
    mesh = mc.Mesh(d["positions"], d["face_sizes"], d["corner_vertices"], d["corner_uvs"])
    image = mc.Image.read(str(root / "spot_texture.png"))
    rows = []
    for res in ("2", "3", "4", "5", "6", "density"):
        colors = mc.sample(mesh, [image], method="point", resolution=res, threads=threads)
        best, best_cpu = float("inf"), float("inf")
        for _ in range(repeat):
            mct = None
            c = time.process_time()
            t = time.perf_counter()
            mct = mc.pack(mesh, colors, threads=threads)
            best = min(best, time.perf_counter() - t)
            best_cpu = min(best_cpu, time.process_time() - c)
        st = mct.stats
        # The floor beside it, same run: one thread writing as many fresh bytes as the pack's output
        # holds (every level's float image and level colors), as numpy allocates and fills them.
        floats = sum(int(w) * int(h) * 4 for w, h in mct.level_sizes) + 4 * int(colors.sample_count) * 4 // 3
        t = time.perf_counter()
        np.full(floats, 0.5, np.float32)
        floor = time.perf_counter() - t
        rows.append({"resolution": res, "samples": int(colors.sample_count), "levels": int(mct.levels),
                     "pack_seconds": best, "pack_cpu_seconds": best_cpu, "output_mib": floats * 4 / 2**20,
                     "write_output_seconds": floor, "fill_seconds": st.fill_seconds, "mip_seconds": st.mip_seconds,
                     "pairing_seconds": st.pairing_seconds, "layout_seconds": st.layout_seconds})
        del mct
    return {"threads": threads, "rows": rows, "rss_peak_mib": rss_mib(), "load": os.getloadavg()[0]}


def child(spec, timeout=900):
    env = dict(os.environ, PYTHONPATH=str(ROOT / "python"))
    p = subprocess.run(["/usr/bin/python3", str(Path(__file__).resolve()), "--worker", json.dumps(spec)],
                       capture_output=True, text=True, timeout=timeout, env=env)
    for line in reversed(p.stdout.splitlines()):
        if line.startswith("{"):
            return json.loads(line)
    raise RuntimeError(p.stderr[-2000:])


def run_case(n, size, r, method, threads, pack):
    return child({"kind": "case", "n": n, "size": size, "r": r, "method": method, "threads": threads, "pack": pack})


def exponent(xs, ys):
    k, _ = np.polyfit(np.log(xs), np.log(ys), 1)
    return float(k)


# -- goals of issue 13 measured here (5: packing, 6: scale) -------------------------------------
GOAL5_SECONDS, GOAL5_EXPONENT = 0.3, 1.1
GOAL6_SECONDS, GOAL6_MIB = 2.0, 2048.0


def goals(spot=None, large=None):
    """[(goal name, met, figures)] for issue 13 goals 5 and 6, from measure_spot() and the large
    case's row (each measured here when not given)."""
    if spot is None:
        spot = child({"kind": "spot", "threads": 2})
    if large is None:
        large = run_case(708, 4096, None, None, 2, True)
    out = []
    rows = {r["resolution"]: r for r in spot["rows"]}
    fixed = [rows[str(r)] for r in range(2, 7)]
    k = exponent([r["samples"] for r in fixed], [r["pack_seconds"] for r in fixed])
    r6 = rows["6"]["pack_seconds"]
    figures = (f"spot r = 6: {rows['6']['samples']} samples, pack {r6:.3f} s (goal <= {GOAL5_SECONDS} s); pack ~ samples^k, "
               f"k = {k:.2f} over r = 2..6 (goal <= {GOAL5_EXPONENT}); " +
               ", ".join(f"r={r['resolution']} {r['pack_seconds'] * 1e3:.0f} ms" for r in spot["rows"]) +
               f"; {spot['threads']} threads; r = 6 CPU {rows['6']['pack_cpu_seconds']:.3f} s; beside it, one thread writing "
               f"its {rows['6']['output_mib']:.0f} MiB of output took {rows['6']['write_output_seconds']:.3f} s "
               f"(load {spot['load']:.1f})")
    out.append(("5. packing: spot r = 6 <= 0.3 s, growth ~ linear", r6 <= GOAL5_SECONDS and k <= GOAL5_EXPONENT, figures))
    if "error" in large:
        out.append(("6. scale: 1M triangles + 4096^2, sample + pack <= 2 s, peak < 2 GiB", False,
                    f"{large['faces']} triangles, resolution {large['resolution']}, {large['method']}: sampling refused at "
                    f"max_bytes = {GOAL6_MIB:.0f} MiB: {large['error']}"))
        return out
    total = large["sample_seconds"] + large.get("pack_seconds", float("nan"))
    peak = large["rss_peak_mib"]
    figures = (f"{large['faces']} triangles, {int(np.sqrt(large['texels']))}^2 texture, resolution {large['resolution']}, "
               f"{large['method']}: {large['samples']} samples; sample {large['sample_seconds']:.2f} s + pack "
               f"{large.get('pack_seconds', float('nan')):.2f} s = {total:.2f} s (goal <= {GOAL6_SECONDS} s); peak "
               f"{peak:.0f} MiB (goal < {GOAL6_MIB:.0f}); {large['threads']} threads")
    out.append(("6. scale: 1M triangles + 4096^2, sample + pack <= 2 s, peak < 2 GiB",
                total <= GOAL6_SECONDS and peak < GOAL6_MIB, figures))
    return out


def print_goals(rows):
    for name, met, figures in rows:
        print(f"goal {name}: {'met' if met else 'NOT met'} -- {figures}", flush=True)


# -- other benchmarks' goals (reported here; each benchmark owns its own section) ---------------
def other_goals():
    """Goals of bench/output_size.py (issue 13 goal 7), when that file exists and has goals()."""
    path = ROOT / "bench" / "output_size.py"
    if not path.exists():
        return []
    import importlib.util
    spec = importlib.util.spec_from_file_location("output_size", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return list(mod.goals()) if hasattr(mod, "goals") else []


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default=str(ROOT / "bench" / "out"))
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--r", type=int, default=None, help="fixed r for the large case (default: the default policy)")
    ap.add_argument("--resolution", default=None,
                    help="resolution of the large case, e.g. auto or rmse:2 (overrides --r; default: the default policy); "
                         "a per-face policy's level choice is timed apart (choose_seconds, counted in sample)")
    ap.add_argument("--method", default=None, help="sampling method (default: SampleOptions' default)")
    ap.add_argument("--sweep-r", type=int, default=2, help="fixed r of the faces/texels sweeps")
    ap.add_argument("--n", type=int, default=708, help="grid size of the large model (2 n^2 triangles)")
    ap.add_argument("--size", type=int, default=4096, help="texture size of the large model")
    ap.add_argument("--skip-large", action="store_true")
    ap.add_argument("--skip-spot", action="store_true")
    ap.add_argument("--skip-sweep", action="store_true")
    ap.add_argument("--skip-other-goals", action="store_true", help="do not run bench/output_size.py's goals()")
    ap.add_argument("--worker", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.worker:
        s = json.loads(a.worker)
        if s["kind"] == "spot":
            print(json.dumps(measure_spot(s["threads"])))
        else:
            print(json.dumps(measure(s["n"], s["size"], s["r"], s["method"], s["threads"], s["pack"])))
        return 0
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    lines = [f"# scale ({a.threads} threads; load {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores at start)", ""]
    result = {}
    if not a.skip_spot:
        spot = child({"kind": "spot", "threads": a.threads})
        result["spot"] = spot
        lines += ["| spot resolution | samples | levels | pack s | pack CPU s | fill s | mip s | ns/sample | output MiB | "
                  "writing it, 1 thread, s |", "|---|---|---|---|---|---|---|---|---|---|"]
        lines += [f"| {r['resolution']} | {r['samples']} | {r['levels']} | {r['pack_seconds']:.3f} | {r['pack_cpu_seconds']:.3f} | "
                  f"{r['fill_seconds']:.3f} | {r['mip_seconds']:.3f} | {r['pack_seconds'] / r['samples'] * 1e9:.0f} | "
                  f"{r['output_mib']:.0f} | {r['write_output_seconds']:.3f} |" for r in spot["rows"]]
        lines.append("")
        print("\n".join(lines[-len(spot["rows"]) - 3:]), flush=True)
    if not a.skip_large:
        big = run_case(a.n, a.size, a.resolution if a.resolution is not None else a.r, a.method, a.threads, True)
        result["large"] = big
    if "large" in result and "error" in result["large"]:
        lines += [f"large: {big['faces']} triangles, {a.size}x{a.size} texture, {big['method']} at {big['resolution']}: "
                  f"{big['error']}", ""]
        print(lines[-2], flush=True)
    elif "large" in result:
        total = big["sample_seconds"] + big["pack_seconds"]
        stages = ", ".join(f"{k} {v:.2f} s" for k, v in big["pack_stages"].items())
        lines += [f"large: {big['faces']} triangles, {a.size}x{a.size} texture, {big['method']} at {big['resolution']}, "
                  f"{big['samples']} samples: generate {big['generate_seconds']:.2f} s, build {big['build_seconds']:.2f} s "
                  f"(not counted); sample {big['sample_seconds']:.2f} s"
                  f"{'' if big.get('choose_seconds') is None else ' (choosing levels ' + format(big['choose_seconds'], '.2f') + ' s of it)'}"
                  f" + pack {big['pack_seconds']:.2f} s ({stages}) = "
                  f"{total:.2f} s; peak {big['rss_peak_mib']:.0f} MiB (mesh + image alone {big['rss_loaded_mib']:.0f} MiB, "
                  f"after sampling {big['rss_sample_mib']:.0f} MiB); base image {big['base_size'][0]}x{big['base_size'][1]}, "
                  f"{big['levels']} levels, paired {big['paired_fraction']:.1%}", ""]
        print(lines[-2], flush=True)
    if "spot" in result and "large" in result:
        rows = goals(result["spot"], result["large"])
        result["goals"] = [list(g) for g in rows]
        print_goals(rows)
        lines += [f"- goal {n}: **{'met' if m else 'NOT met'}** -- {f}" for n, m, f in rows] + [""]
    if not a.skip_sweep:
        # Seconds against faces (texture fixed at 1024^2) and against texels (mesh fixed at 20k faces).
        by_faces = []
        for n in (22, 70, 224, 708):
            r = run_case(n, 1024, a.sweep_r, a.method, a.threads, True)
            by_faces.append(r)
            print(f"  faces {r['faces']:>8d}: sample {r['sample_seconds']:.3f} s, pack {r['pack_seconds']:.3f} s, "
                  f"peak {r['rss_peak_mib']:.0f} MiB", flush=True)
        by_texels = []
        for size in (128, 512, 2048, 4096):
            r = run_case(100, size, a.sweep_r, a.method, a.threads, False)
            by_texels.append(r)
            print(f"  texels {r['texels']:>9d}: sample {r['sample_seconds']:.3f} s, peak {r['rss_peak_mib']:.0f} MiB", flush=True)
        kf = exponent([r["faces"] for r in by_faces], [r["sample_seconds"] for r in by_faces])
        kp = exponent([r["faces"] for r in by_faces], [r["pack_seconds"] for r in by_faces])
        kt = exponent([r["texels"] for r in by_texels], [r["sample_seconds"] for r in by_texels])
        lines += [f"sweeps at fixed r = {a.sweep_r}:", "", "| faces | texels | samples | sample s | pack s | peak MiB |",
                  "|---|---|---|---|---|---|"]
        lines += [f"| {r['faces']} | {r['texels']} | {r['samples']} | {r['sample_seconds']:.3f} | {r['pack_seconds']:.3f} | "
                  f"{r['rss_peak_mib']:.0f} |" for r in by_faces]
        lines += [f"| {r['faces']} | {r['texels']} | {r['samples']} | {r['sample_seconds']:.3f} | | {r['rss_peak_mib']:.0f} |"
                  for r in by_texels]
        lines += ["", f"fitted exponents (seconds ~ n^k): sample vs faces k = {kf:.2f}, pack vs faces k = {kp:.2f} "
                  f"({by_faces[0]['faces']}..{by_faces[-1]['faces']} faces, 1024^2 texels); sample vs texels k = {kt:.2f} "
                  f"({by_texels[0]['texels']}..{by_texels[-1]['texels']} texels, {by_texels[0]['faces']} faces)"]
        print(lines[-1])
        result.update(by_faces=by_faces, by_texels=by_texels, k_faces=kf, k_pack=kp, k_texels=kt)
    # Other benchmarks' goals, in their own section (bench/output_size.py owns it).
    if not a.skip_other_goals:
        rows = other_goals()
        if rows:
            print_goals(rows)
            lines += ["", "other goals (bench/output_size.py):"] + [f"- goal {n}: **{'met' if m else 'NOT met'}** -- {f}"
                                                                   for n, m, f in rows]
            result["other_goals"] = [list(g) for g in rows]
    (out / "scale.md").write_text("\n".join(lines) + "\n")
    (out / "scale.json").write_text(json.dumps(result, indent=1))
    print(f"scale: wrote {out}/scale.md, scale.json")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
