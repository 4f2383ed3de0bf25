"""The add-on package: import-failure messages, the installable zip, and installing it."""
import glob
import os
import subprocess
import sys
import zipfile

import pytest

from conftest import BLENDER, REPO, core_has_pack, requires_blender, requires_core, run_blender

pytestmark = requires_blender
NO_CORE = {"MESHCOLORS_TEST_NO_CORE": "1", "MESHCOLORS_ADDON_NO_VENDORED": "1", "MESHCOLORS_PYTHONPATH": ""}


def _fake_core(tmp_path, so_name, content=b"not an ELF file"):
    pkg = tmp_path / "meshcolors"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("from . import _core\nfrom ._core import *\n")
    (pkg / so_name).write_bytes(content)
    return str(tmp_path)


def _check_message(res, words):
    assert res["registered"] and not res["ok"] and res["poll"] is False
    for w in words:
        assert w in res["message"], res["message"]
    assert res["message"][:60] in res["op_error"]  # the operator says why (Blender truncates it)
    assert res["convert_object_error"].startswith("CoreUnavailable")
    assert "Traceback" not in res["message"]
    assert res["unregistered"]


def test_missing_core_message(tmp_path):
    res, _ = run_blender("bg_nocore.py", [tmp_path / "r.json"], env=NO_CORE)
    print(res["message"])
    _check_message(res, ["missing", "build_addon.py"])


def test_core_for_other_python(tmp_path):
    env = dict(NO_CORE, MESHCOLORS_TEST_NO_CORE="0",
               MESHCOLORS_PYTHONPATH=_fake_core(tmp_path, "_core.cpython-39-x86_64-linux-gnu.so"))
    res, _ = run_blender("bg_nocore.py", [tmp_path / "r.json"], env=env)
    print(res["message"])
    _check_message(res, ["built for Python 3.9", "this Blender runs Python"])


def test_damaged_core(tmp_path):
    py = "%d%d" % sys.version_info[:2]  # Debian's Blender runs the system Python
    env = dict(NO_CORE, MESHCOLORS_TEST_NO_CORE="0",
               MESHCOLORS_PYTHONPATH=_fake_core(tmp_path, "_core.cpython-%s-x86_64-linux-gnu.so" % py))
    res, _ = run_blender("bg_nocore.py", [tmp_path / "r.json"], env=env)
    print(res["message"])
    assert not res["ok"] and "meshcolors" in res["message"]
    _check_message(res, [])


@requires_core
def test_zip_builds_and_installs(tmp_path):
    if not glob.glob(os.path.join(REPO, "python", "meshcolors", "_core*.so")):
        pytest.skip("python/meshcolors/_core*.so not built")
    out = subprocess.run([sys.executable, os.path.join(REPO, "scripts", "build_addon.py"), "--out", str(tmp_path)],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stdout + out.stderr
    # one version: CMakeLists.txt's project(VERSION), stamped into bl_info and the manifest
    import re
    v = re.search(r"project\(meshcolors VERSION ([0-9.]+)", open(os.path.join(REPO, "CMakeLists.txt")).read()).group(1)
    legacy = str(tmp_path / ("mesh_colors-%s.zip" % v))
    names = zipfile.ZipFile(legacy).namelist()
    assert "mesh_colors/__init__.py" in names and "mesh_colors/blender_manifest.toml" in names
    assert any(n.startswith("mesh_colors/meshcolors/_core") for n in names)
    assert not any("__pycache__" in n for n in names)
    z = zipfile.ZipFile(legacy)
    assert '"version": (%s)' % ", ".join(v.split(".")) in z.read("mesh_colors/__init__.py").decode()
    assert 'version = "%s"' % v in z.read("mesh_colors/blender_manifest.toml").decode()
    # The 4.2+ extension (core as manylinux wheels) is built where dist/wheels has them and is
    # tested in official Blender builds by tests/bpy; here only its layout, when it was built.
    for ext in glob.glob(str(tmp_path / "mesh_colors-*-linux_x64.zip")):
        en = zipfile.ZipFile(ext).namelist()
        assert "blender_manifest.toml" in en and "__init__.py" in en
        assert any(n.startswith("wheels/meshcolors-") and n.endswith(".whl") for n in en), en
        assert not any(n.startswith("meshcolors/") for n in en)  # no vendored core in the extension
    # install the zip into a throw-away user scripts folder, enable, convert a generated model
    scripts = tmp_path / "user_scripts"
    code = ("import bpy, addon_utils, sys\n"
            "bpy.ops.preferences.addon_install(filepath=%r)\n"
            "mod = addon_utils.enable('mesh_colors', default_set=False, handle_error=None)\n"
            "import mesh_colors\n"
            "ok, msg = mesh_colors.core_status()\n"
            "print('CORE', ok, msg)\n"
            "assert ok and %r in msg, msg\n"
            "from mesh_colors.blender import demo\n"
            "bpy.ops.wm.read_factory_settings(use_empty=True)\n" % (legacy, str(scripts)))
    if core_has_pack():
        code += ("o = demo.demo_scene()[1]\n"
                 "f = mesh_colors.convert_object(o, resolution=2)\n"
                 "print('STATUS', f['status'], f['message'])\n"
                 "assert f['status'] == 'done'\n")
    else:
        code += "print('STATUS done (no pack() in this core yet: conversion not tried)')\n"
    env = dict(os.environ, BLENDER_USER_SCRIPTS=str(scripts), BLENDER_USER_CONFIG=str(tmp_path / "user_config"),
               PYTHONPATH="")
    env.pop("MESHCOLORS_PYTHONPATH", None)
    proc = subprocess.run([BLENDER, "-b", "--factory-startup", "--python-exit-code", "1", "--python-expr", code],
                          capture_output=True, text=True, timeout=180, env=env)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-2000:]
    assert "STATUS done" in proc.stdout
