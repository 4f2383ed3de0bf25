"""The sampling kernels on their own (issue 13, goal 1): point and area on spot at the density
policy's levels, one thread, as ns per stored sample (best of --repeat wall times) and as
callgrind instruction counts (repeatable where wall time on a shared machine is not), beside a
baseline build measured in the same run.

    PYTHONPATH=python /usr/bin/python3 bench/kernels.py [--baseline DIR] [--no-callgrind]

DIR is a folder holding a meshcolors package built from another commit (e.g. fe924d7: `git
archive fe924d7 | tar -x -C /tmp/base && cmake -S /tmp/base -B /tmp/base/build ... && cmake
--build /tmp/base/build`, then DIR = /tmp/base/python); also taken from $MESHCOLORS_BASELINE.
Without one only the current build is measured.

The levels come from the density policy once (mc.sample with resolution="density") and are then
passed as face_r, so the figures are the sampler alone (storage, slot maps, taps, quadrature,
gathers, clamp), not the level choice. Callgrind counts only the instructions inside
meshcolors::sample_with_levels (--toggle-collect), one call, threads=1; valgrind must be on
PATH (apt-get install -y valgrind), else those columns are skipped.

--filter-space encoded measures the add-on's path: Blender hands every 8-bit sRGB image over
with filter_space="encoded" (Cycles filters those in their codes), and the kernels' figures for
that case are not the linear filter's (issue 13, fifth wave: encoded faces took the general tap).

Goals printed: point <= 15 ns and area <= 40 ns per sample per core (judged on the linear filter,
mc.Image.read's default).
"""
from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PY = "/usr/bin/python3"
GOALS_NS = {"point": 15.0, "area": 40.0}


def child(args) -> dict:
    """In a fresh interpreter on the chosen PYTHONPATH: time (or run once, under callgrind)."""
    import meshcolors as mc
    d = mc.load_obj(args.obj)
    mesh = mc.Mesh(d["positions"], d["face_sizes"], d["corner_vertices"], d["corner_uvs"])
    image = mc.Image.read(args.texture, filter_space=args.filter_space)
    levels = mc.sample(mesh, [image], method="point", resolution=args.policy, threads=2).face_r
    out = {}
    for method in args.methods.split(","):
        options = mc.SampleOptions(method=method, threads=1)
        if args.once:
            colors = mc.sample(mesh, [image], options, face_r=levels)
            out[method] = {"samples": int(colors.sample_count)}
            continue
        best = float("inf")
        for _ in range(args.repeat):
            t = time.perf_counter()
            colors = mc.sample(mesh, [image], options, face_r=levels)
            best = min(best, time.perf_counter() - t)
        e = mc.texture_error(mesh, [image], colors, threads=2)
        out[method] = {"seconds": best, "samples": int(colors.sample_count), "rmse": float(e.rmse),
                       "ns_per_sample": best / colors.sample_count * 1e9}
    return out


def run_child(pythonpath: str, extra: list[str], callgrind: bool = False) -> dict:
    cmd = [PY, str(Path(__file__).resolve()), "--child"] + extra
    env = dict(os.environ, PYTHONPATH=pythonpath)
    outfile = None
    if callgrind:
        outfile = tempfile.mktemp(prefix="kernels-callgrind-")
        cmd = ["valgrind", "--tool=callgrind", f"--callgrind-out-file={outfile}", "--collect-atstart=no",
               "--toggle-collect=*meshcolors::sample_with_levels*"] + cmd + ["--once"]
    p = subprocess.run(cmd, capture_output=True, text=True, env=env)
    lines = [ln for ln in p.stdout.splitlines() if ln.startswith("{")]
    if p.returncode != 0 or not lines:
        raise RuntimeError(f"child failed ({pythonpath}): {(p.stderr or p.stdout)[-400:]}")
    res = json.loads(lines[-1])
    if callgrind:
        # "summary: N" (or "totals: N") is the instruction count of what was collected.
        text = Path(outfile).read_text(errors="replace")
        m = re.search(r"^(?:summary|totals):\s+(\d+)", text, re.M)
        os.unlink(outfile)
        res["instructions"] = int(m.group(1)) if m else None
    return res


def measure(pythonpath: str, common: list[str], methods: list[str], callgrind: bool, repeat: int) -> dict:
    timed = run_child(pythonpath, common + ["--methods", ",".join(methods), "--repeat", str(repeat)])
    if callgrind:
        for m in methods:  # one call per process, so each count holds that method only
            cg = run_child(pythonpath, common + ["--methods", m], callgrind=True)
            timed[m]["instructions"] = cg["instructions"]
            timed[m]["instructions_per_sample"] = cg["instructions"] / cg[m]["samples"] if cg["instructions"] else None
    return timed


def goals(current: dict) -> list[tuple[str, bool, str]]:
    """(goal, met, figures) for run.py's goals section."""
    out = []
    for m, limit in GOALS_NS.items():
        if m in current:
            ns = current[m]["ns_per_sample"]
            out.append((f"1: {m} <= {limit:g} ns/sample/core (spot, density, 1 thread)", ns <= limit,
                        f"{ns:.1f} ns/sample, {current[m]['samples']} samples, {current[m]['seconds']:.4f} s"))
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--baseline", default=os.environ.get("MESHCOLORS_BASELINE", ""),
                    help="folder with the baseline meshcolors package (its python/ dir)")
    ap.add_argument("--data", default=str(ROOT / "tests" / "data"))
    ap.add_argument("--policy", default="density")
    ap.add_argument("--methods", default="point,area")
    ap.add_argument("--filter-space", default="linear", choices=("linear", "encoded"),
                    help="the image's filter space (encoded: as the add-on reads 8-bit sRGB images)")
    ap.add_argument("--repeat", type=int, default=5, help="best of N wall times")
    ap.add_argument("--no-callgrind", action="store_true")
    ap.add_argument("--json", help="also write the figures here")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--once", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--obj", help=argparse.SUPPRESS)
    ap.add_argument("--texture", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        print(json.dumps(child(args)))
        return 0
    data = Path(args.data) / "spot"
    common = ["--obj", str(data / "spot_triangulated.obj"), "--texture", str(data / "spot_texture.png"),
              "--policy", args.policy, "--filter-space", args.filter_space]
    methods = args.methods.split(",")
    callgrind = not args.no_callgrind and shutil.which("valgrind") is not None
    if not args.no_callgrind and not callgrind:
        print("kernels: valgrind not on PATH, instruction counts skipped")
    builds = [("current", str(ROOT / "python"))]
    if args.baseline:
        builds.insert(0, ("baseline", args.baseline))
    print(f"kernels: spot at {args.policy}, filter space {args.filter_space}, 1 thread, best of {args.repeat}; load {os.getloadavg()[0]:.2f} "
          f"on {os.cpu_count()} cores")
    results = {name: measure(path, common, methods, callgrind, args.repeat) for name, path in builds}
    print(f"{'build':9s} {'method':6s} {'samples':>9s} {'seconds':>8s} {'ns/sample':>9s} {'instr':>13s} "
          f"{'instr/sample':>12s} {'RMSE':>7s}")
    for name, res in results.items():
        for m in methods:
            r = res[m]
            ins = r.get("instructions")
            print(f"{name:9s} {m:6s} {r['samples']:>9d} {r['seconds']:>8.4f} {r['ns_per_sample']:>9.1f} "
                  f"{ins if ins else '-':>13} {r.get('instructions_per_sample') or float('nan'):>12.1f} {r['rmse']:>7.4f}")
    if "baseline" in results:
        for m in methods:
            b, c = results["baseline"][m], results["current"][m]
            line = f"{m}: {b['ns_per_sample'] / c['ns_per_sample']:.2f}x faster (wall)"
            if b.get("instructions") and c.get("instructions"):
                line += f", {b['instructions'] / c['instructions']:.2f}x fewer instructions"
            print(line)
    for goal, met, figures in (goals(results["current"]) if args.filter_space == "linear" else ()):
        print(f"goal {goal}: {'met' if met else 'NOT met'} ({figures})")
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
