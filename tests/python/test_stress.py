"""Numerical stability under stress through the Python API (issue 5); the C++ side is
tests/cpp/test_stress.cpp (which also runs under ASan/UBSan). Small sizes: a few seconds.

Bounds (8-bit sRGB scale unless said otherwise): outputs finite and inside the source's range;
a 1x1 (constant) source is reproduced with RMSE <= 1e-3; an affine source with RMSE <= 0.05
(point, area, fit); a packed float texture has seam error <= 1e-5 x the source range, on
non-manifold meshes too; the 8-bit images' seam error stays within a few code values.
"""
import time

import numpy as np
import pytest

import meshcolors as mc

METHODS = ("point", "area", "fit", "average")


def tri_mesh(P, UV, allow_degenerate=False):
    return mc.Mesh(np.asarray(P, np.float32), np.array([3], np.int32), np.array([0, 1, 2], np.int32),
                   np.asarray(UV, np.float32), allow_degenerate=allow_degenerate)


def affine_image(w=32, h=32):
    y, x = np.mgrid[0:h, 0:w].astype(np.float32)
    u, v = (x + 0.5) / w, 1 - (y + 0.5) / h
    px = np.stack([0.1 + 0.5 * u + 0.2 * v, 0.8 - 0.3 * u + 0.1 * v, 0.2 + 0.1 * u + 0.6 * v, np.ones_like(u)], -1)
    return mc.Image(px.astype(np.float32), colorspace="linear", wrap="clamp")


def check(mesh, image, colors, lo, hi, tol=1e-5):
    c = colors.colors
    assert np.isfinite(c).all()
    span = max(1.0, hi - lo)
    assert c[:, :3].min() >= lo - tol * span and c[:, :3].max() <= hi + tol * span
    e = mc.texture_error(mesh, [image], colors)
    assert np.isfinite(e.rmse) and np.isfinite(e.max_abs)
    return e


@pytest.mark.parametrize("angle", [1e-3, 1e-6])
def test_slivers_stay_exact_on_affine(angle):
    t = np.tan(angle)
    mesh = tri_mesh([[0.05, 0.5, 0], [0.95, 0.5, 0], [0.95, 0.5 + t, 0]], [[0.05, 0.5], [0.95, 0.5], [0.95, 0.5 + t]])
    img = affine_image()
    for m in ("point", "area", "fit"):
        for r in (0, 4, "density"):
            e = check(mesh, img, mc.sample(mesh, img, method=m, resolution=r, threads=2), 0.0, 1.0)
            assert e.rmse <= 0.05, (m, r, e)


@pytest.mark.parametrize("scale", [1e-8, 1e8])
def test_coordinate_scale_does_not_matter(scale):
    img = mc.Image((np.random.default_rng(1).random((16, 16, 3)) * 255).astype(np.uint8), "srgb", "repeat")
    P = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float64)
    UV = [[0.1, 0.1], [0.9, 0.1], [0.1, 0.9]]
    for m in METHODS:
        a = mc.sample(tri_mesh(P, UV), img, method=m, resolution=3).colors
        b = mc.sample(tri_mesh(P * scale, UV), img, method=m, resolution=3).colors
        assert np.abs(a - b).max() <= 1e-5


def test_far_uvs_match_the_origin():
    img = mc.Image((np.random.default_rng(2).random((16, 16, 4)) * 255).astype(np.uint8), "srgb", "repeat")
    P = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]
    base = np.array([[0.25, 0.25], [0.75, 0.25], [0.25, 0.75]])
    for m in METHODS:
        a = mc.sample(tri_mesh(P, base), img, method=m, resolution=4).colors
        b = mc.sample(tri_mesh(P, base + 1e6), img, method=m, resolution=4).colors
        assert np.abs(a - b).max() <= 1e-5, m
    t0 = time.perf_counter()
    huge = tri_mesh(P, [[-3e7, 1e7], [3e7, 1e7], [0, 3e7]])
    for m in METHODS:
        check(huge, img, mc.sample(huge, img, method=m, resolution=3), 0.0, 1.0)
    assert time.perf_counter() - t0 < 30


def test_tiny_and_wide_textures():
    mesh = tri_mesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 0], [1, 0], [0, 1]])
    one = mc.Image(np.array([[[200, 10, 30, 255]]], np.uint8), "srgb", "repeat")
    for m in METHODS:
        for r in (0, 3):
            assert check(mesh, one, mc.sample(mesh, one, method=m, resolution=r), 0.0, 1.0).rmse <= 1e-3
    u = (np.arange(16384) + 0.5) / 16384
    px = np.zeros((1, 16384, 4), np.float32)
    px[0, :, 0], px[0, :, 1], px[0, :, 2], px[0, :, 3] = 0.1 + 0.8 * u, 0.9 - 0.7 * u, 0.5, 1
    wide = mc.Image(px, "linear", "clamp")
    for m in ("point", "area", "fit"):
        e = check(mesh, wide, mc.sample(mesh, wide, method=m, resolution=2, threads=2), 0.0, 1.0)
        assert e.rmse <= 0.05


@pytest.mark.parametrize("method", METHODS)
def test_hdr_source_clamped_and_packed(method):
    rng = np.random.default_rng(3)
    rgb = (rng.random((16, 16, 3)) ** 4 * 1e4).astype(np.float32)
    px = np.concatenate([rgb, np.ones((16, 16, 1), np.float32)], -1)
    img = mc.Image(px, "linear", "clamp")
    g = np.mgrid[0:3, 0:3].reshape(2, -1).T[:, ::-1] / 2.0
    P = np.c_[g, np.zeros(9)].astype(np.float32)
    corners = np.array([0, 1, 4, 0, 4, 3, 1, 2, 5, 1, 5, 4, 3, 4, 7, 3, 7, 6, 4, 5, 8, 4, 8, 7], np.int32)
    mesh = mc.Mesh(P, np.full(8, 3, np.int32), corners, P[corners, :2].copy())
    for res in (0, 3, mc.ErrorTarget(1.0)):
        colors = mc.sample(mesh, img, method=method, resolution=res, threads=2)
        check(mesh, img, colors, float(rgb.min()), float(rgb.max()))
        mct = mc.pack(mesh, colors, adjust_8bit=False)
        assert np.isfinite(mct.level(0)).all()
        assert mct.seam_error(0) <= 1e-5 * 1e4
        mct8 = mc.pack(mesh, colors)  # the 8-bit adjustment on HDR data: bounded, finite
        assert np.isfinite(mct8.stats.max_adjustment) and np.isfinite(mct8.colors.colors).all()


def test_non_manifold_edge_packs_without_seams():
    """Three triangles on one edge: the edge must not be a pair's shared diagonal (bilinear on
    the diagonal is not linear, so the third face's block would disagree)."""
    P = np.array([[0, 0, 0], [1, 0, 0], [0.5, 1, 0], [0.5, -1, 0], [0.5, 0, 1]], np.float32)
    corners = np.array([0, 1, 2, 1, 0, 3, 0, 1, 4], np.int32)
    uv = np.array([[0.1, 0.1], [0.3, 0.1], [0.2, 0.3], [0.3, 0.1], [0.1, 0.1], [0.2, 0.0],
                   [0.6, 0.6], [0.9, 0.6], [0.7, 0.9]], np.float32)
    mesh = mc.Mesh(P, np.full(3, 3, np.int32), corners, uv)
    img = mc.Image((np.random.default_rng(0).random((64, 64, 4)) * 255).astype(np.uint8), "srgb", "repeat")
    for m in METHODS:
        for r in (0, 2, 4):
            mct = mc.pack(mesh, mc.sample(mesh, img, method=m, resolution=r))
            assert mct.seam_error(0) <= 1e-5, (m, r)
            assert mct.seam_error(0, u8=True) * 255 <= 2.0, (m, r)


def test_badly_conditioned_fit_bounded():
    n = 8
    xs = np.cumsum([0] + [10.0 ** (3 if k % 2 else -3) for k in range(n)])
    xs = xs / xs[-1]
    P = np.array([[x, y, 0] for x in xs for y in (0, 1)], np.float32)
    corners = np.array([[2 * k, 2 * k + 2, 2 * k + 3, 2 * k, 2 * k + 3, 2 * k + 1] for k in range(n)], np.int32).ravel()
    mesh = mc.Mesh(P, np.full(2 * n, 3, np.int32), corners, P[corners, :2].copy(), allow_degenerate=True)
    img = mc.Image((np.random.default_rng(5).random((64, 64, 4)) * 255).astype(np.uint8), "srgb", "repeat")
    for r in (0, 3, "density"):
        area = mc.sample(mesh, img, method="area", resolution=r)
        fit = mc.sample(mesh, img, method="fit", resolution=r, fit_iterations=40)
        assert fit.stats.fit_iterations <= 40
        ea, ef = check(mesh, img, area, 0, 1), check(mesh, img, fit, 0, 1)
        assert ef.rmse_linear <= ea.rmse_linear * 1.001 + 1e-3
        mct = mc.pack(mesh, fit, adjust_8bit=False)
        assert mct.seam_error(0) <= 1e-5
