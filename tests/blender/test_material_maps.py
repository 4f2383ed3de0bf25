"""Issue 11: the whole material converts. scripts/bg_material_maps.py builds a smooth sphere with
base color, roughness, metallic, a tangent-space normal map (a bump pattern) and emission, converts
it in the add-on and renders under a raking light; the command-line converter converts the .glb
it wrote (Blender's glTF exporter: roughness and metallic in one image, split again by Separate
Color on import)."""
import json
import os
import subprocess

import pytest

from conftest import BLENDER, REPO, core_has_pack, requires_blender, requires_core, run_blender

pytestmark = [requires_blender, requires_core,
              pytest.mark.skipif(not core_has_pack(), reason="the core has no meshcolors.pack yet")]
FLOOR = 40.0
MAPS = ["Base Color", "Roughness", "Metallic", "Emission Color", "Normal"]


@pytest.fixture(scope="module")
def pbr(tmp_path_factory):
    d = tmp_path_factory.mktemp("material_maps")
    res, _ = run_blender("bg_material_maps.py", [d / "r.json", d / "work"], timeout=300)
    res["work"] = str(d / "work")
    for name, f in res.get("maps", {}).items():
        print("%-16s samples %8d  texture PSNR %.2f dB" % (name, f["samples"], f["error_psnr"]))
    print("render PSNR", res.get("render_psnr"), "flat normal map vs bumpy", res.get("flat_psnr"),
          "stored bytes", res.get("stored_bytes"))
    return res


def test_every_map_converts_into_one_layout(pbr):
    assert pbr["status"] == "done", pbr["message"]
    assert list(pbr["maps"]) == MAPS, pbr["maps"]
    samples = {f["samples"] for f in pbr["maps"].values()}
    sizes = {(f["mct_width"], f["mct_height"]) for f in pbr["maps"].values()}
    assert len(samples) == 1 and len(sizes) == 1, pbr["maps"]  # the same lattice and blocks
    assert all(f["error_psnr"] > FLOOR for f in pbr["maps"].values()), pbr["maps"]
    w, h = sizes.pop()
    assert pbr["stored_bytes"] == len(MAPS) * 16 * (samples.pop() + w * h)
    assert pbr["stored_maps"] == MAPS[1:]
    # export packs each map again from its own stored samples (within half-float rounding, should
    # the .blend store half), and not from another map's
    assert pbr["stored_map_max_diff"] <= 2e-3 and pbr["other_map_max_diff"] > 0.05, pbr
    for m in MAPS[1:]:
        assert "pbr " + m.replace(" ", "_") in pbr["export_dirs"], pbr["export_dirs"]
    # the default files (base.png, atlas.png) for color maps; a data map's are linear, so it gets
    # chain.exr instead of the core's sRGB-encoded PNGs
    names = {os.path.dirname(p): set() for p in pbr["export_files"]}
    for p in pbr["export_files"]:
        names[os.path.dirname(p)].add(os.path.basename(p))
    assert names["pbr"] >= {"base.png", "atlas.png"} and names["pbr Emission_Color"] == {"base.png", "atlas.png"}, names
    for m in ("Roughness", "Metallic", "Normal"):
        assert names["pbr " + m] == {"chain.exr"}, names


def test_no_image_node_reads_the_original_uvs(pbr):
    assert len(pbr["original_on_original_uvs"]) == 5  # the check finds them where they are
    assert pbr["on_original_uvs"] == [], pbr["on_original_uvs"]
    images = {n: (img, cs) for n, img, cs in pbr["image_nodes"]}
    assert len(images) == 5
    by_image = {img: cs for img, cs in images.values()}
    for m in ("Roughness", "Metallic", "Normal"):  # data maps: no colour decode
        assert by_image["MC pbr " + m] == "Non-Color", by_image
    assert by_image["MC pbr Emission Color"] != "Non-Color"
    assert pbr["normal_map_space"] == ["OBJECT"]


def test_render_matches_under_raking_light_and_bumps_show(pbr):
    assert all(n > 300 for n in pbr["render_pixels"]), pbr["render_pixels"]
    assert min(pbr["render_psnr"]) >= FLOOR, pbr["render_psnr"]
    # the normal map matters in this light: a flat one differs clearly from the bumpy original
    assert max(pbr["flat_psnr"]) < 32.0, pbr["flat_psnr"]
    assert min(pbr["render_psnr"]) - max(pbr["flat_psnr"]) > 10.0


def test_cli_on_the_gltf_prints_every_map(pbr, tmp_path):
    path = os.path.join(pbr["work"], "pbr.glb")
    cmd = [BLENDER, "-b", "--factory-startup", "--python", os.path.join(REPO, "scripts", "convert.py"), "--",
           path, str(tmp_path), "--size", "96", "--samples", "8", "--cameras", "2", "--raking"]
    env = dict(os.environ)
    if env.get("MESHCOLORS_PYTHONPATH"):
        env["MESHCOLORS_ADDON_NO_VENDORED"] = "1"
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300, env=env)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-2000:]
    summary = json.load(open(os.path.join(str(tmp_path), "pbr_figures.json")))
    f = summary["objects"]["pbr"]
    # the glTF importer's metallicRoughness image through Separate Color: one map, both inputs
    assert list(f["maps"]) == ["Base Color", "Roughness+Metallic", "Emission Color", "Normal"], f["maps"]
    lines = [l for l in proc.stdout.splitlines() if " map " in l and "texture PSNR" in l]
    print("\n".join(lines))
    assert len(lines) == 4 and all(f["maps"][m]["error_psnr"] > FLOOR for m in f["maps"]), lines
    assert any("stored bytes %d" % f["stored_bytes"] in l for l in proc.stdout.splitlines())
    line = next(l for l in proc.stdout.splitlines() if "render PSNR" in l)
    print(line.strip())
    assert min(summary["renders"]["psnr"]) >= FLOOR, line


def test_a_material_without_a_base_color_image_converts_its_other_maps(pbr):
    r = pbr["rough_only"]
    assert r["status"] == "done", r["message"]
    assert r["maps"] == ["Base Color", "Roughness"] and r["converted"] and r["on_original_uvs"] == [], r
