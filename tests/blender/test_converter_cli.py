"""scripts/convert.py: `blender -b --python scripts/convert.py -- INPUT OUTDIR` on .obj (with and
without .mtl), .glb, and the built-in demo."""
import json
import os
import subprocess

import pytest

from conftest import BLENDER, REPO, core_has_pack, data_file, requires_blender, requires_core, run_blender

pytestmark = [requires_blender, requires_core,
              pytest.mark.skipif(not core_has_pack(), reason="the core has no meshcolors.pack yet")]
FAST = ["--size", "96", "--samples", "8", "--cameras", "2"]


def convert(args, timeout=300):
    cmd = [BLENDER, "-b", "--factory-startup", "--python", os.path.join(REPO, "scripts", "convert.py"), "--"] + args
    env = dict(os.environ)
    if env.get("MESHCOLORS_PYTHONPATH"):
        env["MESHCOLORS_ADDON_NO_VENDORED"] = "1"
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=env)
    return proc


def check_outputs(outdir, name, n_objects, files=("atlas.png", "base.png")):
    fig = os.path.join(outdir, name + "_figures.json")
    assert os.path.exists(fig)
    summary = json.load(open(fig))
    assert len(summary["objects"]) >= n_objects and not summary["skipped"], summary["skipped"]
    assert os.path.getsize(os.path.join(outdir, name + ".blend")) > 10_000
    mct = [f for _, _, fs in os.walk(os.path.join(outdir, "mct")) for f in fs]
    # the files asked for (default: level 0 and the atlas, issue 13), per object, and the json
    assert sorted(f for f in mct if not f.endswith("_mct.json")) == sorted(list(files) * len(summary["objects"])), mct
    assert sum(f.endswith("_mct.json") for f in mct) == len(summary["objects"]), mct
    renders = os.listdir(os.path.join(outdir, "renders"))
    assert sum(f.endswith("_original.png") for f in renders) == 2
    assert sum(f.endswith("_converted.png") for f in renders) == 2
    psnr = summary["renders"]["psnr"]
    print(name, "render PSNR", psnr, "seconds", summary["seconds"])
    assert min(psnr) > 30.0
    return summary


@pytest.fixture(scope="module")
def inputs(tmp_path_factory):
    d = tmp_path_factory.mktemp("inputs")
    res, _ = run_blender("bg_make_inputs.py", [d / "r.json", d / "files"])
    return d / "files"


def test_obj_without_mtl(tmp_path):
    model = data_file("spot", "spot_triangulated.obj")
    proc = convert([model, str(tmp_path)] + FAST)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-2000:]
    assert "spot_texture.png" in proc.stdout  # the image beside the .obj was used
    check_outputs(str(tmp_path), "spot_triangulated", 1)


def test_obj_with_mtl(tmp_path, inputs):
    """Also: --export picks the files, --float32 stores 32-bit images."""
    proc = convert([str(inputs / "demo.obj"), str(tmp_path)] + FAST + ["--export", "exr,base", "--float32"])
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-2000:]
    summary = check_outputs(str(tmp_path), "demo", 2, files=("base.png", "chain.exr"))
    assert summary["options"]["half_float"] is False


def test_export_option_refuses_unknown_files(tmp_path):
    proc = convert([str(tmp_path / "x.obj"), str(tmp_path / "out"), "--export", "base,jpg"])
    assert proc.returncode != 0 and "--export: unknown file 'jpg'" in proc.stderr, proc.stderr[-2000:]


def test_glb(tmp_path, inputs):
    proc = convert([str(inputs / "demo.glb"), str(tmp_path)] + FAST)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-2000:]
    check_outputs(str(tmp_path), "demo", 2)


def test_default_model(tmp_path):
    proc = convert([str(tmp_path / "demo")] + FAST)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-2000:]
    assert "== Mesh Colors: " in proc.stdout and " 0 skipped" in proc.stdout
    check_outputs(str(tmp_path / "demo"), "demo", 2)


def test_bad_input_reports(tmp_path):
    proc = convert([str(tmp_path / "nope.obj"), str(tmp_path / "out")])
    assert proc.returncode != 0
    assert "input not found" in proc.stdout + proc.stderr
