"""Image wrap per axis (and Clip), interpolation (linear, closest, cubic B-spline as Cycles) and
filter space (encoded: the sRGB codes interpolated, as Cycles filters 8-bit sRGB images), and
zero-area faces kept (issue 10)."""
import os
import sys

import numpy as np
import pytest

import meshcolors as mc

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def srgb_to_linear(v):
    v = np.asarray(v, np.float64)
    return np.where(v <= 0.04045, v / 12.92, ((v + 0.055) / 1.055) ** 2.4)


def ramp(w=8, h=4):
    """Linear float image, value = column index / w in every channel (row 0 at the top)."""
    a = np.tile((np.arange(w, dtype=np.float32) / w)[None, :, None], (h, 1, 3))
    return a


def test_wrap_per_axis():
    rng = np.random.default_rng(0)
    a = rng.random((8, 8, 3)).astype(np.float32)
    im = mc.Image(a, "linear", wrap=("mirror", "clamp"))
    assert im.wrap == ("mirror", "clamp")
    assert mc.Image(a, "linear", wrap=["repeat", "repeat"]).wrap == "repeat"
    uv = np.array([[0.3, 0.4], [1.7, 0.4], [0.3, 1.6], [0.3, 3.0]])
    s = im.sample(uv)
    np.testing.assert_allclose(s[1], s[0], atol=1e-6)          # u mirrored: 1.7 -> 0.3
    top = im.sample(np.array([[0.3, 1.0 - 0.5 / 8]]))[0]        # v clamped to the top texel row
    np.testing.assert_allclose(s[2], top, atol=1e-6)
    np.testing.assert_allclose(s[3], top, atol=1e-6)
    with pytest.raises(ValueError):
        mc.Image(a, "linear", wrap=("mirror",))
    with pytest.raises(ValueError):
        mc.Image(a, "linear", wrap="wrap")


def test_clip_is_black_outside():
    # no alpha channel: opaque black (Cycles' Color output fades to black at the border)
    rgb = mc.Image(np.ones((4, 4, 3), np.float32), "linear", wrap="clip")
    np.testing.assert_allclose(rgb.sample(np.array([[1.5, 0.5]]))[0], [0, 0, 0, 1])
    # with alpha: transparent black
    a = np.ones((4, 4, 4), np.float32)
    im = mc.Image(a, "linear", wrap="clip")
    s = im.sample(np.array([[0.5, 0.5], [1.5, 0.5], [0.5, -0.7], [1.0 + 0.25, 0.5]]))
    np.testing.assert_allclose(s[0], 1.0)
    np.testing.assert_allclose(s[1:], 0.0)
    # half a texel inside the border: blends with the black outside
    s = im.sample(np.array([[1.0 - 0.5 / 4 + 0.5 / 4 * 0.5, 0.5]]))
    assert 0.0 < s[0, 0] < 1.0


def test_closest_takes_the_texel_under_the_point():
    a = ramp()
    im = mc.Image(a, "linear", interpolation="closest")
    assert im.interpolation == "closest"
    u = np.array([0.01, 0.124, 0.126, 0.5, 0.99, 1.01, -0.01])
    s = im.sample(np.stack([u, np.full_like(u, 0.5)], 1))[:, 0]
    expect = (np.floor(u * 8) % 8) / 8
    np.testing.assert_allclose(s, expect, atol=1e-6)


def test_cubic_is_the_b_spline():
    # a B-spline reproduces linear functions: inside the ramp the tap is the ramp itself
    a = ramp(16, 4)
    im = mc.Image(a, "linear", interpolation="cubic", wrap="clamp")
    u = np.linspace(0.2, 0.8, 13)
    s = im.sample(np.stack([u, np.full_like(u, 0.5)], 1))[:, 0]
    np.testing.assert_allclose(s, u - 0.5 / 16, atol=1e-5)
    # and smooths a spike: at a texel centre 2/3 of it, 1/6 at the neighbours
    b = np.zeros((1, 8, 3), np.float32)
    b[0, 4] = 1
    im = mc.Image(b, "linear", interpolation="cubic", wrap="clamp")
    centres = (np.arange(3, 6) + 0.5) / 8
    s = im.sample(np.stack([centres, np.full(3, 0.5)], 1))[:, 0]
    np.testing.assert_allclose(s, [1 / 6, 2 / 3, 1 / 6], atol=1e-6)


def test_encoded_filter_space_interpolates_srgb_codes():
    a = np.zeros((1, 2, 3), np.uint8)
    a[0, 1] = 255
    mid = np.array([[0.5, 0.5]])
    lin = mc.Image(a, "srgb", wrap="clamp").sample(mid)[0, 0]
    enc = mc.Image(a, "srgb", wrap="clamp", filter_space="encoded")
    assert enc.filter_space == "encoded"
    np.testing.assert_allclose(lin, 0.5, atol=1e-6)                      # linear light
    np.testing.assert_allclose(enc.sample(mid)[0, 0], srgb_to_linear(0.5), atol=1e-5)  # codes
    # texel centres are the same either way
    centres = np.array([[0.25, 0.5], [0.75, 0.5]])
    np.testing.assert_allclose(enc.sample(centres), mc.Image(a, "srgb").sample(centres), atol=1e-6)
    # a linear image ignores it
    assert mc.Image(a, "linear", filter_space="encoded").filter_space == "linear"
    with pytest.raises(ValueError):
        mc.Image(a, "srgb", filter_space="srgb")


def test_closest_source_sampled_as_shown():
    """A mesh colors conversion of a Closest image follows the steps, not their bilinear blur."""
    rng = np.random.default_rng(2)
    a = rng.random((4, 4, 3)).astype(np.float32)
    pos = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], np.float32)
    uv = pos[:, :2].copy()
    mesh = mc.Mesh(pos, np.array([4], np.int32), np.arange(4, dtype=np.int32), uv)
    closest = mc.Image(a, "linear", interpolation="closest", wrap="clamp")
    c = mc.sample(mesh, [closest], method="point", resolution=6)
    # off the texel centre (where bilinear would blend with texels 0 and row 1) but a few
    # lattice cells inside texel (column 1, row 2): the mesh colors hold that texel's value
    v = c.evaluate(np.array([0], np.uint32), np.array([[1.2 / 4, 1 - 2.2 / 4]], np.float32))[0, :3]
    np.testing.assert_allclose(v, a[2, 1], atol=1e-5)
    lin = mc.sample(mesh, [mc.Image(a, "linear", wrap="clamp")], method="point", resolution=6)
    w = lin.evaluate(np.array([0], np.uint32), np.array([[1.2 / 4, 1 - 2.2 / 4]], np.float32))[0, :3]
    assert np.abs(w - a[2, 1]).max() > 1e-3


def test_zero_area_faces_kept_from_neighbours():
    """Faces of zero area in 3D and in UV convert (allow_degenerate), nothing NaN, counted,
    no seam in the mesh color texture."""
    pos = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0], [0, 1, 0], [1, 1, 0], [2, 1, 0]], np.float32)
    sizes = np.array([4, 4, 3], np.int32)
    cv = np.array([0, 1, 4, 3, 1, 2, 5, 4, 0, 1, 2], np.int32)  # last: zero area in 3D (collinear)
    uv = np.concatenate([pos[cv[:8], :2] / 2, [[0.1, 0.1], [0.2, 0.1], [0.3, 0.1]]]).astype(np.float32)
    uv[4:8] = uv[4]  # the second quad: zero area in UV
    with pytest.raises(ValueError):
        mc.Mesh(pos, sizes, cv, uv)
    mesh = mc.Mesh(pos, sizes, cv, uv, allow_degenerate=True)
    assert mesh.degenerate_faces == 2
    rng = np.random.default_rng(3)
    im = mc.Image(rng.integers(0, 255, (16, 16, 3), np.uint8), "srgb")
    for method in ("point", "area", "fit"):
        res = mc.convert(mesh, [im], mc.SampleOptions(method=method, resolution=3), mc.TextureOptions())
        assert np.isfinite(res.colors.colors).all(), method
        assert res.texture.seam_error(0, "base") < 1e-5, method


def test_pipeline_keeps_zero_area_faces_and_refuses_only_all():
    sys.path.insert(0, os.path.join(REPO, "addon"))
    from mesh_colors.io import pipeline
    pos = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [2, 0, 0]], np.float32)
    uv = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0.5, 0.5], [0.5, 0.5], [0.5, 0.5]], np.float32)
    md = pipeline.MeshData("m", pos, np.array([4, 3], np.int32), np.array([0, 1, 2, 3, 0, 1, 4], np.int32),
                           uv, np.zeros(2, np.int32))
    ims = [pipeline.ImageData("i", np.random.default_rng(0).integers(0, 255, (8, 8, 3), np.uint8))]
    r = pipeline.convert(md, ims, pipeline.default_settings(resolution=2))
    assert r.figures["degenerate_faces"] == 1
    assert np.isfinite(r.samples).all()
    md0 = pipeline.MeshData("z", pos, np.array([3], np.int32), np.array([0, 1, 4], np.int32),
                            uv[:3], np.zeros(1, np.int32))
    with pytest.raises(ValueError, match="no face has area"):
        pipeline.convert(md0, ims, pipeline.default_settings(resolution=2))
