"""Fit against area at the density policy (issue 13, goal 4): seconds, CG iterations and
texture-space RMSE of method "fit" beside method "area", on spot and blub, for this checkout's
module and (optionally) a baseline module built from an older commit, all in the same run.

    PYTHONPATH=python /usr/bin/python3 bench/fit_multigrid.py [--baseline DIR] [--repeat 5] [--threads 1]

DIR is a folder holding a built `meshcolors` package (e.g. `git archive fe924d7 | tar -x -C
/tmp/base`, built there, then DIR = /tmp/base/python). Each (module, model) runs in its own child
interpreter (two builds of the module cannot share one); a child alternates area and fit
--repeat times and keeps the best wall seconds of each (and the least process CPU seconds, which
suffer less from other jobs on a shared machine). RMSE: mc.texture_error (SPEC 6, 8-bit sRGB).

Goal 4 (printed, not asserted): fit@density costs <= 2x area@density (same module, run and
threads) with an RMSE no more than 0.1% above the baseline's fit (the old solver); without
--baseline the error half is not evaluated. Cost = the least process CPU seconds: on the shared
2-core machine the wall time of one call varied 2x between repeats (spot area 0.85..2.3 s for
0.50..0.53 s of CPU), so wall seconds measure the other jobs; both ratios are printed. A second
row reports the solver itself: issue 13 asked for a multilevel one over the mip levels, which
was not built (sample_fit.cpp's header says why: CG with the lumped mass gains ~1/3 per step
independently of the lattice spacing, and its slow modes are the oscillating ones a coarse
lattice cannot represent). That row also prints the RMSE after 1, 2 and 3 iterations (the option
fit_iterations caps them; this module only): what fewer iterations (a looser tolerance, or a
cheaper cycle that gains less per step) would cost in error; and the share of fit's remaining
error that the coarse lattice represents (coarse_share): e = converged fit (tolerance 1e-8) minus
the colors after k = 0 (area), 1, 2, 3 iterations, restricted to the r-1 lattice by the mesh-color
mip (full weighting, MeshColors.mip(1)) and interpolated back (MeshColors.evaluate, linear) at the
interior lattice points: |e - P R e| / |e| near 1 means the error lies in modes the coarse grid
cannot represent, so no coarse-grid correction removes much of it (a smooth e gives ~0). The row
also prints the budget: fit's floor (fit_iterations=0: area's pass in fit mode, which writes the
residual and mass out, and the clamp; timed with the others, least CPU) as a multiple of area,
and the cost of one CG pass, (fit - floor) / iterations, so 2x area leaves (2 - floor) / pass
passes for the solve; and the converged fit's RMSE (tolerance 1e-9), the error an exact solver
would give. goals() returns [(goal name, met, figures)].
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PY = "/usr/bin/python3"
MODELS = ("spot", "blub")
RMSE_SLACK = 1.001  # "same error": within 0.1% of the old solver's RMSE


def interior_points(colors):
    """(faces, coords, sample index) of every interior lattice point of triangle faces."""
    import numpy as np
    fr, ff = np.asarray(colors.face_r), np.asarray(colors.face_first)
    base = len(np.asarray(colors.vertex_colors)) + len(np.asarray(colors.edge_colors))
    faces, coords, index = [], [], []
    templates = {}
    for f, r in enumerate(fr):
        S = 1 << int(r)
        if S not in templates:
            ij = np.array([(i, j) for j in range(1, S) for i in range(1, S - j)], np.float32).reshape(-1, 2)
            templates[S] = ij / S
        t = templates[S]
        faces.append(np.full(len(t), f, np.uint32))
        coords.append(t)
        index.append(base + int(ff[f]) + np.arange(len(t)))
    return np.concatenate(faces), np.concatenate(coords), np.concatenate(index)


def coarse_share(mc, mesh, image, threads: int) -> dict:
    """{k: (rms of e, |e - P R e| / |e|)} for e = converged fit - fit after k iterations."""
    import numpy as np
    o = dict(method="fit", resolution="density", threads=threads)
    xs = mc.sample(mesh, [image], fit_tolerance=1e-8, **o)
    faces, coords, index = interior_points(xs)
    fr, star = np.asarray(xs.face_r), np.asarray(xs.colors, np.float64)
    out = {}
    for k in (0, 1, 2, 3):
        xk = np.asarray(mc.sample(mesh, [image], fit_iterations=k, fit_tolerance=0.0, **o).colors, np.float64)
        e = (star - xk).astype(np.float32)
        coarse = mc.colors_from_array(mesh, fr, e).mip(1, threads=threads)
        pe = np.asarray(coarse.evaluate(faces, coords, threads=threads), np.float64)[:, :3]
        ei = e[index, :3].astype(np.float64)
        norm = float(np.sqrt((ei * ei).sum()))
        out[str(k)] = (float(np.sqrt((ei * ei).mean())), float(np.sqrt(((ei - pe) ** 2).sum())) / norm if norm else 0.0)
    # References: white noise (the roughest error) and the fit colors themselves (smooth).
    for label, e in (("noise", np.random.default_rng(1).standard_normal(star.shape).astype(np.float32)),
                     ("colors", star.astype(np.float32))):
        pe = np.asarray(mc.colors_from_array(mesh, fr, e).mip(1, threads=threads).evaluate(faces, coords, threads=threads),
                        np.float64)[:, :3]
        ei = e[index, :3].astype(np.float64)
        out[label] = (float(np.sqrt((ei * ei).mean())), float(np.sqrt(((ei - pe) ** 2).sum() / (ei * ei).sum())))
    return out


def child(spec: dict) -> dict:
    import meshcolors as mc
    name = spec["model"]
    d = mc.load_obj(str(ROOT / "tests" / "data" / name / f"{name}_triangulated.obj"))
    mesh = mc.Mesh(d["positions"], d["face_sizes"], d["corner_vertices"], d["corner_uvs"])
    image = mc.Image.read(str(ROOT / "tests" / "data" / name / f"{name}_texture.png"))
    out = {}
    # "floor": fit with fit_iterations=0, i.e. area's pass in fit mode (residual and mass written
    # out) and the clamp, no CG: what fit costs before its solver does anything.
    runs = {"area": {"method": "area"}, "fit": {"method": "fit"}, "floor": {"method": "fit", "fit_iterations": 0}}
    best = {m: [float("inf"), float("inf")] for m in runs}
    colors = {}
    for _ in range(spec["repeat"]):
        for method, o in runs.items():
            w, c = time.perf_counter(), time.process_time()
            colors[method] = mc.sample(mesh, [image], resolution="density", threads=spec["threads"], **o)
            best[method][0] = min(best[method][0], time.perf_counter() - w)
            best[method][1] = min(best[method][1], time.process_time() - c)
    out["floor"] = {"seconds": best["floor"][0], "cpu_seconds": best["floor"][1]}
    if spec.get("caps"):
        out["coarse_share"] = coarse_share(mc, mesh, image, spec["threads"])
        conv = mc.sample(mesh, [image], method="fit", resolution="density", threads=spec["threads"], fit_tolerance=1e-9)
        out["converged"] = {"iterations": int(conv.stats.fit_iterations),
                            "rmse": float(mc.texture_error(mesh, [image], conv, threads=2).rmse)}
        out["rmse_by_iterations"] = {}
        for cap in spec["caps"]:
            c = mc.sample(mesh, [image], method="fit", resolution="density", threads=spec["threads"], fit_iterations=cap)
            out["rmse_by_iterations"][str(cap)] = float(mc.texture_error(mesh, [image], c, threads=2).rmse)
    for method in ("area", "fit"):
        e = mc.texture_error(mesh, [image], colors[method], threads=2)
        st = colors[method].stats
        out[method] = {"seconds": best[method][0], "cpu_seconds": best[method][1], "samples": int(st.samples),
                       "iterations": int(st.fit_iterations), "residual": float(st.fit_residual),
                       "rmse": float(e.rmse)}
    return out


def run_child(pythonpath: str, model: str, repeat: int, threads: int, caps: tuple = ()) -> dict:
    spec = {"model": model, "repeat": repeat, "threads": threads, "caps": list(caps)}
    env = dict(os.environ, PYTHONPATH=pythonpath)
    p = subprocess.run([PY, __file__, "--child", json.dumps(spec)], env=env, capture_output=True, text=True,
                       timeout=1800)
    if p.returncode != 0:
        raise RuntimeError(f"child for {model} with {pythonpath} failed:\n{p.stderr[-2000:]}")
    return json.loads(p.stdout.strip().splitlines()[-1])


def measure(baseline: str | None, repeat: int, threads: int) -> dict:
    """{model: {"new": child result, "base": child result or None}}."""
    results = {}
    for model in MODELS:
        if not (ROOT / "tests" / "data" / model).exists():
            print(f"fit_multigrid: {model} skipped (tests/data/{model} absent)")
            continue
        new = run_child(str(ROOT / "python"), model, repeat, threads, caps=(1, 2, 3))
        base = run_child(baseline, model, repeat, threads) if baseline else None
        results[model] = {"new": new, "base": base}
    return results


def print_table(results: dict, threads: int) -> None:
    print(f"density policy, {threads} thread(s); seconds = best wall, cpu = least process CPU")
    print(f"{'model':6} {'module':8} {'method':6} {'samples':>9} {'seconds':>8} {'cpu':>7} {'iters':>5} "
          f"{'residual':>9} {'rmse':>8}")
    for model, r in results.items():
        for module in ("base", "new"):
            if not r[module]:
                continue
            for method in ("area", "fit"):
                m = r[module][method]
                print(f"{model:6} {module:8} {method:6} {m['samples']:9d} {m['seconds']:8.3f} {m['cpu_seconds']:7.3f} "
                      f"{m['iterations']:5d} {m['residual']:9.2e} {m['rmse']:8.5f}")
            if "floor" in r[module]:  # fit_iterations=0
                m = r[module]["floor"]
                print(f"{model:6} {module:8} {'floor':6} {'':9} {m['seconds']:8.3f} {m['cpu_seconds']:7.3f}")


def goals(results: dict | None = None, baseline: str | None = None, repeat: int = 5,
          threads: int = 1) -> list[tuple[str, bool, str]]:
    """Goal 4 per model: [(goal name, met, figures)]. Measures first when `results` is None."""
    if results is None:
        results = measure(baseline, repeat, threads)
    out = []
    for model, r in results.items():
        new, base = r["new"], r["base"]
        ratio = new["fit"]["seconds"] / new["area"]["seconds"]
        cpu_ratio = new["fit"]["cpu_seconds"] / new["area"]["cpu_seconds"]
        figures = (f"cpu: fit {new['fit']['cpu_seconds']:.3f} s / area {new['area']['cpu_seconds']:.3f} s = "
                   f"{cpu_ratio:.2f}x (wall {ratio:.2f}x), {new['fit']['iterations']} iterations, "
                   f"RMSE {new['fit']['rmse']:.5f}")
        met = cpu_ratio <= 2.0
        if base:
            old_ratio = base["fit"]["cpu_seconds"] / base["area"]["cpu_seconds"]
            met = met and new["fit"]["rmse"] <= base["fit"]["rmse"] * RMSE_SLACK
            figures += (f"; old solver: cpu fit {base['fit']['cpu_seconds']:.3f} s / area "
                        f"{base['area']['cpu_seconds']:.3f} s = {old_ratio:.2f}x, {base['fit']['iterations']} "
                        f"iterations, RMSE {base['fit']['rmse']:.5f}")
        else:
            met = False
            figures += "; no --baseline: the old solver's RMSE not measured, error half not evaluated"
        out.append((f"4 {model}: fit@density <= 2x area@density, RMSE <= old fit's", met, figures))
    if results:
        its = ", ".join(f"{m} {r['new']['fit']['iterations']}" for m, r in results.items())
        caps = "; ".join(
            f"{m} " + ", ".join(f"{k} it {v:.5f}" for k, v in r["new"].get("rmse_by_iterations", {}).items())
            + f", {r['new']['fit']['iterations']} it {r['new']['fit']['rmse']:.5f}"
            for m, r in results.items())
        share = "; ".join(
            f"{m} " + ", ".join((f"after {k}: {v[1]:.3f}" if k.isdigit() else f"{k} {v[1]:.3f}") for k, v in r["new"].get("coarse_share", {}).items())
            for m, r in results.items())
        budget = "; ".join(
            f"{m} floor {r['new']['floor']['cpu_seconds']:.3f} s = "
            f"{r['new']['floor']['cpu_seconds'] / r['new']['area']['cpu_seconds']:.2f}x area, a CG pass "
            f"~{(r['new']['fit']['cpu_seconds'] - r['new']['floor']['cpu_seconds']) / max(r['new']['fit']['iterations'], 1):.3f} s "
            f"= {(r['new']['fit']['cpu_seconds'] - r['new']['floor']['cpu_seconds']) / max(r['new']['fit']['iterations'], 1) / r['new']['area']['cpu_seconds']:.2f}x area"
            for m, r in results.items() if "floor" in r["new"])
        conv = "; ".join(f"{m} {r['new']['converged']['rmse']:.5f} ({r['new']['converged']['iterations']} it)"
                         for m, r in results.items() if "converged" in r["new"])
        out.append(("4 solver: multilevel over the mesh-color mip levels", False,
                    f"not built: one-grid CG from the point colors, lumped-mass preconditioned, one pass over the "
                    f"samples per iteration; iterations to |r|/|b| < 1e-5: {its} (see cpp/src/sample_fit.cpp's "
                    f"header for why coarse grids do not help); RMSE by iteration cap: {caps}; fit's remaining "
                    f"error outside the r-1 lattice, |e - P R e| / |e| (interior samples): {share}; the budget against 2x "
                    f"area, from fit's floor (fit_iterations=0: area's pass in fit mode + the clamp, least CPU) and a "
                    f"CG pass ((fit - floor) / iterations): {budget}; converged (tolerance 1e-9) RMSE: {conv}"))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--baseline", default=None, help="folder holding a baseline meshcolors package")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--child", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        print(json.dumps(child(json.loads(args.child))))
        return
    results = measure(args.baseline, args.repeat, args.threads)
    print_table(results, args.threads)
    for name, met, figures in goals(results):
        print(f"[{'met' if met else 'NOT met'}] {name}: {figures}")


if __name__ == "__main__":
    main()
