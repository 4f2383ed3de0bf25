"""The tier that runs against the official Blender builds: the `bpy` wheels from PyPI (Blender
4.5 LTS on Python 3.11, 5.2 LTS on Python 3.13; scripts/setup_bpy.sh makes their venvs), run with
that venv's python:

    $(bash scripts/setup_bpy.sh 4.5) -m pytest -q -p no:cacheprovider --confcutdir=tests/bpy tests/bpy

The extension zip (MESHCOLORS_EXTENSION_ZIP, else dist/mesh_colors-<v>-linux_x64.zip, made by
scripts/build_wheels.sh + scripts/build_addon.py) is installed the way Blender installs one:
`bpy.ops.extensions.package_install_files` into the "user_default" repository of fresh
BLENDER_USER_* folders (set before bpy is imported), with its wheels; then enabled. Nothing puts
the source tree on sys.path: `meshcolors` must come from the installed wheel.

Where the interpreter has no bpy (the main suite's /usr/bin/python3) this folder is not collected.
Where the zip is missing the tests skip with the reason, unless MESHCOLORS_BPY_REQUIRE=1 (set by
scripts/test.sh), then they fail.
"""
import glob
import importlib.util
import os
import re
import shutil
import sys
import tempfile

import pytest

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

if importlib.util.find_spec("bpy") is None:
    collect_ignore_glob = ["*"]
    BPY = None
else:
    # Fresh user folders before bpy reads them: a clean preferences/extension state every session.
    USER = tempfile.mkdtemp(prefix="meshcolors-bpy-user-")
    for k in ("CONFIG", "SCRIPTS", "EXTENSIONS", "DATAFILES"):
        os.environ["BLENDER_USER_" + k] = os.path.join(USER, k.lower())
    # The source tree must not shadow the installed wheel (tests/conftest.py puts python/ first
    # when pytest loads it; --confcutdir keeps it out, this makes sure).
    sys.path[:] = [p for p in sys.path if os.path.abspath(p or ".") != os.path.join(REPO, "python")]
    import bpy as BPY  # noqa: N812


def cmake_version():
    text = open(os.path.join(REPO, "CMakeLists.txt")).read()
    return re.search(r"project\(meshcolors VERSION ([0-9][0-9.]*)", text).group(1)


def data_file(model, name):
    """A test model's file: tests/data/<model> first, then ../shared/data/<model> beside the repo
    (MESHCOLORS_DATA names another folder holding <model>/)."""
    roots = [os.environ.get("MESHCOLORS_DATA"), os.path.join(REPO, "tests", "data"),
             os.path.join(os.path.dirname(REPO), "shared", "data")]
    for r in roots:
        if r and os.path.isfile(os.path.join(r, model, name)):
            return os.path.join(r, model, name)
    pytest.skip("test model %s/%s is absent (looked in tests/data and ../shared/data)" % (model, name))


def _banner():
    if BPY is None:
        return "bpy tier: no bpy in %s (Python %s): not collected" % (sys.executable, sys.version.split()[0])
    import numpy
    return "bpy tier: Blender %s (official bpy wheel), Python %s, numpy %s" % (
        BPY.app.version_string, sys.version.split()[0], numpy.__version__)


def pytest_sessionstart(session):
    tr = session.config.pluginmanager.get_plugin("terminalreporter")
    if tr is not None:
        tr.write_line(_banner())


def extension_zip():
    z = os.environ.get("MESHCOLORS_EXTENSION_ZIP") or os.path.join(
        REPO, "dist", "mesh_colors-%s-linux_x64.zip" % cmake_version())
    if not os.path.isfile(z):
        msg = ("extension zip %s is missing: run scripts/build_wheels.sh and scripts/build_addon.py "
               "(scripts/test.sh does)" % z)
        if os.environ.get("MESHCOLORS_BPY_REQUIRE") == "1":
            pytest.fail(msg)
        pytest.skip(msg)
    return z


@pytest.fixture(scope="session")
def addon():
    """Install the extension into a fresh user repository, enable it; the add-on module."""
    bpy = BPY
    z = extension_zip()
    repo = bpy.context.preferences.extensions.repos.get("User Default") or next(
        r for r in bpy.context.preferences.extensions.repos if r.module == "user_default")
    assert repo.directory.startswith(os.environ["BLENDER_USER_EXTENSIONS"]), repo.directory
    res = bpy.ops.extensions.package_install_files(filepath=z, repo=repo.module, enable_on_install=True)
    assert res == {'FINISHED'}, res
    name = "bl_ext.%s.mesh_colors" % repo.module
    assert name in [a.module for a in bpy.context.preferences.addons], "not enabled after install"
    mod = sys.modules[name]
    yield mod


@pytest.fixture
def scene(addon):
    """An empty scene; the add-on stays enabled (read_homefile keeps the preferences)."""
    BPY.ops.wm.read_homefile(use_empty=True)
    return BPY.context.scene


@pytest.fixture
def outdir(tmp_path):
    return str(tmp_path)


def pytest_sessionfinish(session, exitstatus):
    if BPY is not None:
        shutil.rmtree(USER, ignore_errors=True)
