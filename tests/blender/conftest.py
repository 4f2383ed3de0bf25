"""Helpers for the Blender tests: they drive `blender -b` (and `xvfb-run blender` for the viewport
preview) as subprocesses and read back a JSON written by the Blender-side script.

Skips (with the reason) when Blender is not installed, when the compiled core is not built, and
 MESHCOLORS_PYTHONPATH points the add-on at another
build of the core; BLENDER names the executable.
"""
import glob
import json
import os
import shutil
import subprocess

import pytest

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
DATA = os.path.join(REPO, "tests", "data")  # public-domain models kept in the repo
SCRIPTS = os.path.join(os.path.dirname(os.path.abspath(__file__)), "scripts")
BLENDER = os.environ.get("BLENDER") or shutil.which("blender")
XVFB = shutil.which("xvfb-run")


def core_built():
    if os.environ.get("MESHCOLORS_PYTHONPATH"):
        return True
    return bool(glob.glob(os.path.join(REPO, "python", "meshcolors", "_core*.so"))
                or glob.glob(os.path.join(REPO, "addon", "mesh_colors", "meshcolors", "_core*.so")))


def core_has_pack():
    """Whether the repo's core has meshcolors.pack (the mesh color texture half)."""
    if os.environ.get("MESHCOLORS_PYTHONPATH"):
        return True
    proc = subprocess.run(["/usr/bin/python3" if os.path.exists("/usr/bin/python3") else "python3", "-c",
                           "import meshcolors; print(hasattr(meshcolors, 'pack'))"],
                          capture_output=True, text=True, env=dict(os.environ, PYTHONPATH=os.path.join(REPO, "python")))
    return proc.stdout.strip() == "True"


requires_blender = pytest.mark.skipif(BLENDER is None, reason="Blender is not installed (apt install blender); "
                                      "set BLENDER=/path/to/blender to use another")
requires_core = pytest.mark.skipif(not core_built(), reason="the compiled core python/meshcolors/_core*.so is not "
                                   "built (cmake -S . -B build && cmake --build build)")


def data_file(*parts):
    path = os.path.join(DATA, *parts)
    if not os.path.exists(path):
        raise FileNotFoundError("test model %s is missing from tests/data (it is part of the repository)" % path)
    return path


def run_blender(script, args=(), blend=None, timeout=240, gui=False, env=None, check=True):
    """Run a Blender-side script; returns (json_result, completed_process)."""
    out = str(args[0]) if args and str(args[0]).endswith(".json") else None
    cmd = []
    if gui:
        if XVFB is None:
            pytest.skip("xvfb-run is not installed (apt install xvfb)")
        cmd += [XVFB, "-a", "-s", "-screen 0 1280x800x24"]
    cmd += [BLENDER]
    if not gui:
        cmd += ["-b"]
    cmd += ["--factory-startup"]
    if blend:
        cmd += [blend]
    cmd += ["--python-exit-code", "1", "--python", os.path.join(SCRIPTS, script), "--"] + [str(a) for a in args]
    e = dict(os.environ)
    # The scripts put the core on sys.path themselves (_prelude.py); an inherited PYTHONPATH (as
    # scripts/test.sh sets for pytest) would defeat the tests of an add-on without its core.
    e.pop("PYTHONPATH", None)
    e.update(env or {})
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=e)
    result = None
    if out and os.path.exists(out):
        with open(out) as f:
            result = json.load(f)
    if check and (proc.returncode != 0 or result is None or "traceback" in (result or {})):
        tail = (proc.stdout[-4000:] + "\n" + proc.stderr[-3000:])
        tb = (result or {}).get("traceback", "")
        raise AssertionError("blender script %s failed (rc %d)\n%s\n%s" % (script, proc.returncode, tb, tail))
    return result, proc
