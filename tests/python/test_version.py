"""One version number: project(meshcolors VERSION x.y.z) in CMakeLists.txt. The package's
__version__, the generated meshcolors._version, pyproject.toml's dynamic version (regex on
CMakeLists.txt), the add-on's bl_info and blender_manifest.toml all agree with it
(scripts/build_addon.py stamps it into what it packages; this catches a hand-edited copy)."""
import os
import re

import meshcolors

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def cmake_version():
    text = open(os.path.join(REPO, "CMakeLists.txt")).read()
    return re.search(r"project\(meshcolors VERSION ([0-9][0-9.]*)", text).group(1)


def test_one_version_everywhere():
    v = cmake_version()
    from meshcolors import _version
    assert _version.__version__ == v
    assert meshcolors.__version__ == v
    init = open(os.path.join(REPO, "addon", "mesh_colors", "__init__.py")).read()
    bl = re.search(r'"version":\s*\(([^)]*)\)', init).group(1)
    assert ".".join(x.strip() for x in bl.split(",")) == v
    manifest = open(os.path.join(REPO, "addon", "mesh_colors", "blender_manifest.toml")).read()
    assert re.search(r'^version\s*=\s*"([^"]+)"', manifest, re.M).group(1) == v
    for w in re.findall(r'"\./wheels/(meshcolors-[^"]+\.whl)"', manifest):
        assert w.startswith("meshcolors-%s-" % v), w
    py = open(os.path.join(REPO, "pyproject.toml")).read()
    assert 'dynamic = ["version"]' in py
    rx = re.search(r"^regex = '(.*)'$", py, re.M).group(1)
    assert re.search(rx, open(os.path.join(REPO, "CMakeLists.txt")).read()).group("value") == v
