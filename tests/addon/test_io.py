"""The add-on's host-free half (mesh_colors.io) without Blender: the numpy twin of the preview
shader against the core's reference sampler, the EXR writer, the re-run hash, the pipeline and
the export re-pack."""
import os
import sys

import numpy as np
import pytest

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(REPO, "addon"))
sys.path.insert(0, os.path.join(REPO, "tests", "blender", "scripts"))

import meshcolors as mc  # noqa: E402
import shader_reference as reference  # noqa: E402
from mesh_colors.io import exr, pipeline  # noqa: E402

DATA = os.path.join(REPO, "tests", "data")


def test_exr_writer_roundtrip(tmp_path):
    oiio = pytest.importorskip("OpenImageIO")
    a = (np.random.default_rng(1).random((7, 5, 4), np.float32) * 3 - 1)
    for half in (False, True):
        p = str(tmp_path / ("x%d.exr" % half))
        exr.write_exr_numpy(p, a, half=half)
        inp = oiio.ImageInput.open(p)
        b = inp.read_image(oiio.FLOAT)
        inp.close()
        assert np.abs(a - b).max() <= (1e-3 if half else 0.0)


def test_hash_sees_every_input():
    rng = np.random.default_rng(0)
    md = pipeline.MeshData("m", rng.random((4, 3), np.float32), np.array([4], np.int32), np.arange(4, dtype=np.int32),
                           rng.random((4, 2), np.float32), np.zeros(1, np.int32))
    im = [pipeline.ImageData("i", rng.integers(0, 255, (4, 4, 3), np.uint8))]
    s = pipeline.default_settings()
    h = pipeline.content_hash(md, im, s)
    assert h == pipeline.content_hash(md, im, pipeline.default_settings())
    assert h == pipeline.content_hash(md, im, pipeline.default_settings(threads=1))  # results do not depend on it
    md.corner_uvs[0, 0] += 1e-6
    assert pipeline.content_hash(md, im, s) != h
    md.corner_uvs[0, 0] -= 1e-6
    im[0].array[0, 0, 0] ^= 1
    assert pipeline.content_hash(md, im, s) != h
    im[0].array[0, 0, 0] ^= 1
    assert pipeline.content_hash(md, im, pipeline.default_settings(method="fit")) != h
    assert pipeline.content_hash(md, im, pipeline.default_settings(max_size=4096)) != h
    assert pipeline.content_hash(md, im, pipeline.default_settings(half_float=not s.half_float)) != h
    with pytest.raises(ValueError):
        pipeline.default_settings(method="nope")
    with pytest.raises(ValueError):
        pipeline.default_settings(no_such_option=1)


def test_settings_take_the_core_defaults():
    s = pipeline.default_settings()
    assert s.sample == mc.SampleOptions()
    # The add-on's one choice of its own: the images in the .blend are float, so no 8-bit adjustment.
    assert s.texture == mc.TextureOptions(adjust_8bit=False)


def _spot():
    d = mc.load_obj(os.path.join(DATA, "spot", "spot_triangulated.obj"))
    md = pipeline.MeshData("spot", d["positions"], d["face_sizes"], d["corner_vertices"], d["corner_uvs"],
                           np.zeros(len(d["face_sizes"]), np.int32))
    return md


def _spot_rgb():
    oiio = pytest.importorskip("OpenImageIO")
    inp = oiio.ImageInput.open(os.path.join(DATA, "spot", "spot_texture.png"))
    rgba = inp.read_image(oiio.UINT8)
    inp.close()
    return pipeline.ImageData("spot", np.ascontiguousarray(rgba[:, :, :3]), "srgb", "repeat")


def test_pipeline_and_shader_twin_match_core_sampler():
    md = _spot()
    res = pipeline.convert(md, [_spot_rgb()], pipeline.default_settings(measure_error=False))
    assert res.uv.shape == (len(md.corner_vertices), 2) and res.u_s.shape == res.uv.shape
    assert res.u_d.shape == (len(md.face_sizes), 2) and res.face_r.shape == (len(md.face_sizes),)
    # Pairing needs equal r on both triangles; the default 'auto' (issue 13) sets r by content, so
    # fewer neighbours match than under density (> 0.9): 0.893 measured on spot.
    assert res.figures["mct_paired_fraction"] > 0.85 and res.atlas is not None
    assert "error_psnr" not in res.figures
    mct = res.texture
    # queries: random interior points of random faces, at random levels of detail
    rng = np.random.default_rng(3)
    n = 4000
    faces = rng.integers(0, len(md.face_sizes), n)
    b = rng.random((n, 2))
    flip = b.sum(1) > 1
    b[flip] = 1 - b[flip]
    lod = rng.random(n) * (mct.levels - 1)
    fc = md.face_sizes.cumsum() - 3
    corners = fc[faces][:, None] + np.arange(3)
    us = res.u_s[corners]
    q = (1 - b.sum(1))[:, None] * us[:, 0] + b[:, 0:1] * us[:, 1] + b[:, 1:2] * us[:, 2]
    ud = res.u_d[faces]
    atlas_up = res.atlas[::-1].astype(np.float64)  # bottom row first, as the GPU texture
    offs = np.array(res.atlas_offsets, np.float64)
    # spot at density: r_f 2..7, so most faces stop shrinking before the last level
    assert mct.levels == int(res.face_r.max()) + 1 and np.array_equal(res.block_r, res.face_r)
    ours = reference.trilinear(atlas_up, q, ud, offs, lod, block_r=res.block_r[faces])
    core = mct.sample(faces, b.astype(np.float32), lod.astype(np.float32), filter="trilinear", container="atlas")
    assert np.abs(ours - core).max() < 1e-4
    ours0 = reference.bilinear(atlas_up, reference.level_pos(q, ud, offs, 0))
    core0 = mct.sample(faces, b.astype(np.float32), None, filter="bilinear", container="base")
    assert np.abs(ours0 - core0).max() < 1e-4
    # the level-0 UVs address the same texels as the 4D coordinates at level 0
    w, h = res.level0.shape[1], res.level0.shape[0]
    assert np.abs(res.uv * [w, h] - (res.u_s + np.repeat(res.u_d, 3, axis=0))).max() < 1e-3


def test_repack_from_stored_samples_is_deterministic_and_seam_free(tmp_path):
    """What export does: the stored samples and levels, packed again for 8-bit files, give the
    same bytes every time, and the 8-bit level 0 has no seam above one code value."""
    md = _spot()
    s = pipeline.default_settings(resolution=3, measure_error=False)
    res = pipeline.convert(md, [_spot_rgb()], s)
    stored = pipeline.MeshData("spot", md.positions, md.face_sizes, md.corner_vertices, res.uv,
                               np.zeros(len(md.face_sizes), np.int32))
    a = pipeline.repack(stored, res.face_r, res.samples, s.texture.replace(adjust_8bit=True))
    b = pipeline.repack(stored, res.face_r, res.samples.copy(), s.texture.replace(adjust_8bit=True))
    same = pipeline.repack(stored, res.face_r, res.samples, s.texture)  # what the .blend holds
    assert np.array_equal(same.level(0), res.level0)
    assert np.array_equal(a.u8("base"), b.u8("base")) and np.array_equal(a.u8("atlas"), b.u8("atlas"))
    assert a.stats.unresolved_extras == 0
    assert a.seam_error(0, "base", u8=True) <= 1 / 255
    # the unadjusted float texture in the .blend and the 8-bit one share the layout
    assert np.array_equal(a.corner_us, res.u_s) and np.array_equal(a.face_ud, res.u_d)


def test_pipeline_maps_share_the_base_color_layout():
    """Issue 11: a roughness map on its own UVs converts into the base color's blocks; the levels
    follow the more detailed map; the hash sees the maps; export repacks each map alike."""
    md = _spot()
    rng = np.random.default_rng(5)
    rough = pipeline.ImageData("rough", (rng.random((256, 256, 3)) * 255).astype(np.uint8), colorspace="linear")
    m = pipeline.MapData("Roughness", (md.corner_uvs * 0.8 + 0.1).astype(np.float32), md.face_image, [rough], data=True)
    # rmse:2 is within reach on spot's base color (most faces at r = 0: 4,797 of 5,856), never on
    # the noise, which sits at its caps (5,036 faces above the base color's level). At rmse:1 the
    # base color is out of reach too and sits at its own caps, mostly above the noise's: 0-4 faces.
    s = pipeline.default_settings(resolution="rmse:2.0")
    alone = pipeline.convert(md, [_spot_rgb()], s)
    res = pipeline.convert(md, [_spot_rgb()], s, maps=[m])
    assert list(res.figures["maps"]) == ["Base Color", "Roughness"] and len(res.maps) == 1
    assert np.all(res.face_r >= alone.face_r) and np.any(res.face_r > alone.face_r)  # the noisy map is finer
    r = res.maps[0]
    assert r.level0.shape == res.level0.shape and len(r.samples) == len(res.samples) and r.data
    assert res.figures["maps"]["Roughness"]["error_psnr"] > 10
    assert res.figures["stored_bytes"] == 2 * 16 * (len(res.samples) + res.level0.shape[0] * res.level0.shape[1])
    stored = pipeline.MeshData("spot", md.positions, md.face_sizes, md.corner_vertices, res.uv,
                               np.zeros(len(md.face_sizes), np.int32))
    again = pipeline.repack(stored, res.face_r, r.samples, s.texture)
    assert np.array_equal(again.level(0), r.level0)
    h = pipeline.content_hash(md, [_spot_rgb()], s, [m])
    assert h != pipeline.content_hash(md, [_spot_rgb()], s)
    m.corner_uvs[0, 0] += 1e-3
    assert h != pipeline.content_hash(md, [_spot_rgb()], s, [m])
