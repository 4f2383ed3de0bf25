"""Export from what is stored in the .blend, never from memory (issue 8)."""
import pytest

from conftest import data_file, requires_blender, requires_core, run_blender

pytestmark = [requires_blender, requires_core]


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    d = tmp_path_factory.mktemp("export")
    res, _ = run_blender("bg_export_stored.py", [d / "r.json", data_file("spot", "spot_triangulated.obj"),
                                                 data_file("spot", "spot_texture.png"), d])
    again, _ = run_blender("bg_export_stored.py", [d / "r2.json", "--reopen", d], blend=str(d / "stored.blend"))
    res["new_session"] = again["new_session"]
    return res


def test_export_is_byte_identical_after_rename_reload_and_in_a_new_blender(exported):
    first = exported["after_conversion"]
    assert exported["status"] == "done"
    assert {"base.png", "atlas.png"} <= set(first), first
    for when in ("after_rename", "after_reload", "new_session"):
        assert exported[when] == first, when


def test_exported_8bit_png_has_no_seam(exported):
    assert exported["seam_u8_file"] <= 1 / 255
    assert exported["seam_float"] <= 1e-5


def test_export_refuses_a_changed_mesh(exported):
    assert "changed since it was converted" in exported["edited_error"]


def test_half_float_default_and_32bit_option(exported):
    """Issue 13: the images in the .blend are half float by default (smaller), 32-bit on request
    (level 0 then exactly as packed from the stored samples); both export the default files."""
    assert exported["stored_half"] and exported["float32_status"] == "done"
    assert not exported["float32_stored_half"]
    assert exported["packed_float32"] > 1.5 * exported["packed_half"], exported
    assert exported["float32_level0_max_difference"] == 0.0
    assert set(exported["float32_export"]) == {"base.png", "atlas.png"}


def test_atlas_is_not_stored_and_comes_back_the_same(exported):
    """Issue 13: the preview's mip atlas is not packed into the .blend (it was 309 of 777 MB on
    the 4096^2 scan); the preview makes it from the stored samples, in the stored layout, with the
    stored level 0 as its level-0 region, and the same again after the file is reopened."""
    first, again = exported["atlas"], exported["atlas_after_reload"]
    assert not exported["atlas_image_before_preview"] and not exported["atlas_image_saved"]
    assert not first["packed"] and first["layout_as_stored"] and again["layout_as_stored"]
    assert again["digest"] == first["digest"]
    assert first["level0_max_difference"] <= 1e-3, first  # half level 0 vs half samples packed again
    assert exported["float32_atlas"]["level0_max_difference"] == 0.0, exported["float32_atlas"]


def test_samples_read_from_level0_export_the_same_bytes(exported):
    """Issue 13: the samples are not stored twice (level 0 holds a copy of each, found again by
    meshcolors.sample_texels): export from level 0 writes the same bytes as from a samples image
    of their own, half and 32-bit, and the .blend holds less."""
    assert exported["samples_in"] == "level0"
    img32, img16 = exported["float32_samples_image"], exported["half_samples_image"]
    assert img32["samples_in"] == img16["samples_in"] == "image"
    assert img32["export"] == exported["float32_export"]
    assert img16["export"] == exported["after_conversion"]
    assert exported["packed_half"] < 0.8 * img16["packed"], (exported["packed_half"], img16["packed"])
    lo, hi = exported["auto_levels"]
    assert lo < hi and exported["auto_level0"]["samples_in"] == "level0", exported["auto_levels"]
    assert exported["auto_level0"]["export"] == exported["auto_samples_image"]  # mixed levels too
