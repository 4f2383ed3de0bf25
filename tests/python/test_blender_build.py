"""The build for Blender (MESHCOLORS_OIIO=OFF): no OpenImageIO, its own PNG/EXR/TIFF writers.

scripts/test.sh builds it into build-nooiio/python/meshcolors (CMake option
MESHCOLORS_PYTHON_OUTPUT_DIR); skipped with the reason where that build is absent. A child
process runs that build (it cannot share a process with the OpenImageIO build: same module name)
and writes the MCT files of a model; this process reads them back with OpenImageIO and compares
them with what the OpenImageIO build writes for the same MCT: the same images (PNG bytes exactly,
EXR halves exactly, TIFF floats exactly), the same levels."""
import json
import os
import subprocess
import sys

import numpy as np
import pytest

import meshcolors as mc

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
NOOIIO = os.environ.get("MESHCOLORS_NOOIIO_PYTHONPATH", os.path.join(REPO, "build-nooiio", "python"))

CHILD = r"""
import json, sys
import numpy as np
import meshcolors as mc
sys.path.insert(0, %(tests)r)
from meshes import model
mesh, image = model()
colors = mc.sample(mesh, [image], method="point", resolution=3)
mct = mc.pack(mesh, colors)
out = {"files": mct.write(%(folder)r), "core": mc._core.__file__, "levels": mct.levels}
try:
    mc.Image.read(out["files"][0])
    out["read"] = "no error"
except OSError as e:
    out["read"] = str(e)
try:
    mc.read_texture(out["files"][2])
    out["read_texture"] = "no error"
except OSError as e:
    out["read_texture"] = str(e)
print(json.dumps(out))
"""


def _nooiio():
    if not os.path.isdir(os.path.join(NOOIIO, "meshcolors")) or not any(
            n.startswith("_core") for n in os.listdir(os.path.join(NOOIIO, "meshcolors"))):
        pytest.skip("the build without OpenImageIO is absent (%s; scripts/test.sh builds it)" % NOOIIO)


def test_writers_without_openimageio_match_openimageio(tmp_path):
    _nooiio()
    import meshes
    folder = str(tmp_path / "nooiio")
    code = CHILD % {"tests": os.path.dirname(os.path.abspath(meshes.__file__)), "folder": folder}
    env = dict(os.environ, PYTHONPATH=NOOIIO)
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-3000:]
    res = json.loads(proc.stdout.strip().splitlines()[-1])
    assert res["core"].startswith(NOOIIO)
    assert "built without OpenImageIO" in res["read"]
    assert "built without OpenImageIO" in res["read_texture"]

    mesh, image = meshes.model()
    colors = mc.sample(mesh, [image], method="point", resolution=3)
    mct = mc.pack(mesh, colors)
    ref = mct.write(str(tmp_path / "oiio"))
    assert mct.levels == res["levels"]
    import OpenImageIO as oiio
    for mine, theirs in zip(res["files"], ref):
        name = os.path.basename(mine)
        a_all, b_all = mc.read_texture(mine, all_levels=True), mc.read_texture(theirs, all_levels=True)
        assert len(a_all) == len(b_all), name
        for lv, (a, b) in enumerate(zip(a_all, b_all)):
            assert a.shape == b.shape, (name, lv)
            assert np.array_equal(a, b), (name, lv, float(np.abs(a - b).max()))
        ia, ib = oiio.ImageInput.open(mine), oiio.ImageInput.open(theirs)
        try:
            sa, sb = ia.spec(), ib.spec()
            assert (sa.width, sa.height, sa.nchannels, str(sa.format)) == \
                   (sb.width, sb.height, sb.nchannels, str(sb.format)), name
            if name.endswith(".exr"):
                assert sa.get_int_attribute("meshcolors:levels") == mct.levels
                assert sa.tile_width == 64
        finally:
            ia.close()
            ib.close()
    # the two real-level counts agree too (EXR: the attribute; TIFF: the subimages)
    assert len(mc.read_texture(res["files"][2])) == mct.levels == len(mc.read_texture(res["files"][3]))
