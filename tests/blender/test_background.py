"""Background-mode conversion of spot (triangles) and blub (quads), with Cycles renders."""
import os

import pytest

from conftest import data_file, requires_blender, requires_core, run_blender

pytestmark = [requires_blender, requires_core]

# Render PSNR floor (8-bit sRGB, masked to the object, 128 px, 16 spp, same seed for both renders).
# The texture-space error of the default (auto/area) conversion is ~52 dB on spot (density: ~44);
# at 128 px each pixel averages many texels, so the render difference is smaller still. Measured
# here 51.8-59.5 dB on spot and 50.4-58.1 on blub under auto (50-53 dB on spot at density).
# 35 dB (an RMS difference of 4.5/255) leaves room for other renderers' noise while still failing
# on any real defect: a wrong UV map, an sRGB/linear mix-up (~20 dB) or seams.
RENDER_PSNR_FLOOR = 35.0


@pytest.fixture(scope="module")
def spot(tmp_path_factory):
    d = tmp_path_factory.mktemp("spot")
    model = data_file("spot", "spot_triangulated.obj")
    tex = data_file("spot", "spot_texture.png")
    res, _ = run_blender("bg_convert.py", [d / "r.json", model, tex, d / "renders", d / "spot.blend"])
    res["dir"] = str(d)
    return res


@pytest.fixture(scope="module")
def blub(tmp_path_factory):
    d = tmp_path_factory.mktemp("blub")
    model = data_file("blub", "blub_quadrangulated.obj")
    tex = data_file("blub", "blub_texture.png")
    res, _ = run_blender("bg_convert.py", [d / "r.json", model, tex, d / "renders"])
    return res


def _report(name, res):
    f = res["figures"]
    print("\n%s: %s samples, %.2f s (wall %.2f s), texture PSNR %s dB, render PSNR %s dB" % (
        name, f.get("samples"), f.get("total_seconds", 0), res["convert_wall_seconds"], f.get("error_psnr"),
        ", ".join("%.2f" % p for p in res["render"]["psnr"])))


@pytest.mark.parametrize("model", ["spot", "blub"])
def test_converts_and_renders(model, request):
    res = request.getfixturevalue(model)
    _report(model, res)
    f = res["figures"]
    assert f["status"] == "done", f["message"]
    assert f["samples"] > 0 and f["faces"] == res["faces"]
    assert res["render"]["psnr_min"] >= RENDER_PSNR_FLOOR, res["render"]
    assert all(c["pixels"] > 1000 for c in res["render"]["cameras"])


@pytest.mark.parametrize("model", ["spot", "blub"])
def test_stores_result_on_object(model, request):
    res = request.getfixturevalue(model)
    assert res["uv_layers"][-1] == "MeshColors"
    n = res["faces"]
    assert res["attributes"]["mc_r"] == ["FACE", "INT", n]
    assert res["attributes"]["mc_u_d"][:2] == ["FACE", "FLOAT2"]
    # a 3D vector: since Blender 3.5 every 2D corner attribute is a UV map
    assert res["attributes"]["mc_u_s"][:2] == ["CORNER", "FLOAT_VECTOR"]
    node = res["converted_node"]
    assert node["interpolation"] == "Linear" and node["uv_map"] == "MeshColors"
    assert node["packed"] and node["is_float"] and node["colorspace"] in ("Linear", "Linear Rec.709")
    # the texels Blender holds are the core's level 0 (no 8-bit rounding): rounded to half float by
    # default (issue 13), against level 0 packed again from the stored half samples. An extra
    # texel c1 + c2 - c0 (in [-1, 2) for samples in [0, 1]) is rounded once to half (half an ulp
    # below 2: 2^-11) where the repack adds three samples each rounded to half (2^-12 each below
    # 1): measured 1.007e-3 on spot under auto's levels; exactly 0 with 32-bit float
    assert res["stored_half"]
    if res["texel_roundtrip_max"] is not None:
        assert res["texel_roundtrip_max"] <= 2.0 ** -11 + 3 * 2.0 ** -12
    assert res["slot_material"] != res["mesh_material"] == "source"


@pytest.mark.parametrize("model", ["spot", "blub"])
def test_original_untouched(model, request):
    res = request.getfixturevalue(model)
    b, a = res["before"], res["after"]
    assert a["geometry"] == b["geometry"]
    for name, digest in b["uvs"].items():
        assert a["uvs"][name] == digest, "UV map %s changed" % name
    assert a["active_uv"] == b["active_uv"] and a["render_uv"] == b["render_uv"]
    assert a["mesh_materials"] == b["mesh_materials"], "the original material was modified"
    assert res["after_render"] == a, "rendering the comparison changed the object"
    assert res["face_sizes"] == ([4] if model == "blub" else [3])


def test_unchanged_rerun_is_skipped(spot):
    assert spot["rerun"]["status"] == "unchanged"
    assert "unchanged" in spot["rerun"]["message"]
    assert spot["op_unchanged"] == ["CANCELLED"]
    assert "spot_triangulated" in spot["op_unchanged_last_run"]
    assert spot["op_fixed"] == ["FINISHED"]
    assert spot["op_fixed_figures"]["r_max"] == 2 and spot["op_fixed_figures"]["resolution"] == "2"


def test_undo_restores_object(spot):
    assert spot["undo_op"] == ["FINISHED"]
    assert spot["undo_converted"] != spot["undo_before"]
    assert spot["undo_after"] == spot["undo_before"]


def test_saved_blend_keeps_images(spot):
    assert os.path.getsize(os.path.join(spot["dir"], "spot.blend")) > 100_000


@pytest.mark.parametrize("model", ["spot"])
def test_export_writes_mct_files(model, request):
    res = request.getfixturevalue(model)
    assert res["export_op"] == ["FINISHED"]
    files = res["export_files"]
    name = "spot_triangulated"
    # the default files (issue 13: level 0 and the atlas, not every container; the others on
    # request: test_export_from_reloaded_blend)
    assert sorted(files) == sorted(["%s/base.png" % name, "%s/atlas.png" % name, name + "_mct.json"]), files


@pytest.fixture(scope="module")
def seams(tmp_path_factory):
    d = tmp_path_factory.mktemp("seams")
    res, _ = run_blender("bg_render_seams.py", [d / "r.json", data_file("spot", "spot_triangulated.obj"),
                                                data_file("spot", "spot_texture.png"), d / "work"])
    print("\nrender vs reference:", res["render_vs_mesh_colors"])
    return res


def test_cycles_render_has_no_seams_in_float(seams):
    """Cycles, one sample at each pixel centre, diffuse-color pass of the converted material, against
    the MCT reference sampler at the same surface points: the float image renders what the CPU
    reference computes, at face edges as inside faces (no seam, to float rounding), in 32-bit
    float as in half float."""
    assert seams["near_edge_pixels"] > 1000
    # 32-bit and half float (issue 13: the default, as the seam stays <= 1e-3); they do differ
    assert seams["half_vs_float32_texels"] > 0
    for kind in ("float32", "half"):
        f = seams["render_vs_mesh_colors"][kind]
        assert f["max_near_edge"] < 1e-3 and f["max_interior"] < 1e-3, (kind, f)


def test_cycles_filters_8bit_in_srgb_space(seams):
    """Why the add-on stores float: the same layout as an 8-bit sRGB PNG renders far from its own
    linear-light reference wherever there is contrast, because Cycles interpolates 8-bit images in
    sRGB space (so neither the filtering nor the extra texels c3 = c1 + c2 - c0 are linear in
    light). Measured here; not a requirement on Blender."""
    u8, f = seams["render_vs_mesh_colors"]["u8_srgb"], seams["render_vs_mesh_colors"]["float32"]
    assert u8["max_near_edge"] > 10 * f["max_near_edge"]


def test_restore_original_materials(spot):
    assert spot["restore_op"] == ["FINISHED"]
    assert spot["restored_slot"] == "source" and spot["restored_link"] == "DATA"
    assert spot["after_restore_rerun"] == "done"   # materials changed: not "unchanged"
    assert spot["after_restore_slot"] != "source"


def test_export_from_reloaded_blend(spot, tmp_path):
    res, _ = run_blender("bg_export_reloaded.py", [tmp_path / "r.json", tmp_path / "out"],
                         blend=os.path.join(spot["dir"], "spot.blend"))
    assert res["op"] == ["FINISHED"]
    assert "spot_triangulated_mct.json" in res["files"], res["files"]
    assert res["listing"] == ["atlas.png", "base.png", "chain.exr", "chain.tif"], res["listing"]
    # the file holds the texture packed from the stored samples (to half precision)
    assert res["exr_max_difference"] is not None and res["exr_max_difference"] <= 2e-3
