"""Tangent-space normal maps (issue 11): decoded in the original UVs' tangent frame into
object-space normals, as Cycles' Normal Map node decodes them.

The model is a bent grid (a cylinder patch, so the tangent frame turns from face to face) whose
right half mirrors the left half's UVs (u(s) = u(1 - s)): there the tangent points the other way and the
bitangent sign is -1, as MikkTSpace gives for mirrored UVs. The normal map is an analytic
tangent-space field (its x is 0 on the mirror line, so the decoded normal is continuous there).
"""
import numpy as np
import pytest

import meshcolors as mc

PHI = 1.5  # radians of cylinder the patch spans


def ts_field(u, v):
    """Analytic tangent-space normal at UV (unit vectors, (..., 3))."""
    x = 0.45 * np.sin(4 * np.pi * u) * np.cos(2 * np.pi * v)
    y = 0.35 * np.cos(4 * np.pi * u) * np.sin(2 * np.pi * v)
    n = np.stack([x, y, np.ones_like(x)], axis=-1)
    return n / np.linalg.norm(n, axis=-1, keepdims=True)


def field_image(size, field=ts_field, **kw):
    """The field at texel centres, encoded 0.5 n + 0.5, float RGB (row 0 at the top)."""
    c = (np.arange(size) + 0.5) / size
    u, v = np.meshgrid(c, 1.0 - c)
    return mc.Image((0.5 * field(u, v) + 0.5).astype(np.float32), normal_map="tangent", wrap="clamp", **kw)


def bent_grid(n=8, quads=True, mirrored=True):
    """(positions, sizes, corners, uvs, tangents, normals) of an n x n cylinder patch."""
    s = np.linspace(0, 1, n + 1)
    S, T = np.meshgrid(s, s)
    theta = PHI * S
    pos = np.stack([np.sin(theta), T, np.cos(theta)], -1).reshape(-1, 3)
    sizes, corners, uvs, tangents, normals = [], [], [], [], []
    vid = lambda x, y: y * (n + 1) + x
    for y in range(n):
        for x in range(n):
            right = mirrored and x >= n // 2
            quad = [vid(x, y), vid(x + 1, y), vid(x + 1, y + 1), vid(x, y + 1)]
            faces = [quad] if quads else ([quad[:3], [quad[0], quad[2], quad[3]]] if (x + y) % 2 else
                                          [[quad[0], quad[1], quad[3]], quad[1:]])
            for face in faces:
                sizes.append(len(face))
                for v in face:
                    sv, tv = s[v % (n + 1)], s[v // (n + 1)]
                    th = PHI * sv
                    corners.append(v)
                    # Inside the map's border (no clamped taps), the mirror line at u = 0.5.
                    uvs.append([0.1 + 0.8 * (1 - sv if right else sv), 0.1 + 0.8 * tv])
                    t = np.array([np.cos(th), 0, -np.sin(th)])
                    tangents.append([*(-t if right else t), -1.0 if right else 1.0])
                    normals.append([np.sin(th), 0, np.cos(th)])
    f32 = lambda a: np.asarray(a, np.float32)
    return f32(pos), np.array(sizes), np.array(corners), f32(uvs), f32(tangents), f32(normals)


def make_mesh(n=8, quads=True, mirrored=True):
    pos, sizes, corners, uvs, tan, nor = bent_grid(n, quads, mirrored)
    return mc.Mesh(pos, sizes, corners, uvs, corner_tangents=tan, corner_normals=nor)


def lattice_queries(mesh, r):
    """Every lattice point (face, face coordinates) at level r."""
    S = 2 ** r
    faces, coords = [], []
    for f, size in enumerate(mesh.face_sizes):
        for j in range(S + 1):
            for i in range(S + 1 - j if size == 3 else S + 1):
                faces.append(f)
                coords.append([i / S, j / S])
    return np.array(faces, np.int64), np.array(coords, np.float32)


def corner_weights(mesh, faces, coords):
    """(count, 4) interpolation weights of the face corners (barycentric / bilinear), and the
    (count, 4) input corner indices (the 4th repeats corner 0 on triangles, with weight 0)."""
    first, fc, sizes = mesh.face_first, mesh.face_corners, mesh.face_sizes[faces]
    x, y = coords[:, 0].astype(np.float64), coords[:, 1].astype(np.float64)
    tri = sizes == 3
    w = np.where(tri[:, None], np.stack([1 - x - y, x, y, 0 * x], -1),
                 np.stack([(1 - x) * (1 - y), x * (1 - y), x * y, (1 - x) * y], -1))
    k = np.minimum(np.arange(4)[None, :], (sizes - 1)[:, None])
    return w, fc[first[faces][:, None] + k]


def expected_object_normals(mesh, faces, coords, field=ts_field):
    """The field decoded at (faces, coords) with the interpolated corner frame: the reference."""
    w, c = corner_weights(mesh, faces, coords)
    lerp = lambda a: np.einsum("qk,qkc->qc", w, a[c].astype(np.float64))
    uv, tan, nor = lerp(mesh.corner_uvs), lerp(mesh.corner_tangents), lerp(mesh.corner_normals)
    t, sign = tan[:, :3], tan[:, 3:]
    b = sign * np.cross(nor, t)
    ts = field(uv[:, 0], uv[:, 1])
    n = ts[:, :1] * t + ts[:, 1:2] * b + ts[:, 2:] * nor
    return n / np.linalg.norm(n, axis=-1, keepdims=True)


def decode(rgba):
    n = 2 * rgba[:, :3].astype(np.float64) - 1
    return n / np.linalg.norm(n, axis=-1, keepdims=True)


@pytest.mark.parametrize("quads", [True, False])
def test_point_samples_match_the_analytic_object_normal(quads):
    mesh = make_mesh(8, quads)
    image = field_image(256)
    r = 3
    colors = mc.sample(mesh, [image], method="point", resolution=r)
    faces, coords = lattice_queries(mesh, r)
    got = colors.evaluate(faces, coords)
    want = 0.5 * expected_object_normals(mesh, faces, coords) + 0.5
    # Only the bilinear filtering of the 256^2 map separates them: measured 6.7e-5 of code.
    assert np.abs(got[:, :3] - want).max() < 3e-4
    np.testing.assert_array_equal(got[:, 3], 1.0)
    # The decode really happens: the raw tangent-space codes are far from it.
    assert np.abs(got[:, 2] - 1.0).max() > 0.3


def test_mirrored_half_needs_the_sign():
    """The same mesh with the bitangent signs of the mirrored half dropped to +1 decodes y the
    wrong way there: the comparison above would fail."""
    pos, sizes, corners, uvs, tan, nor = bent_grid(8, True)
    tan[:, 3] = 1.0
    wrong = mc.Mesh(pos, sizes, corners, uvs, corner_tangents=tan, corner_normals=nor)
    right = make_mesh(8, True)
    image = field_image(256)
    faces, coords = lattice_queries(right, 3)
    want = 0.5 * expected_object_normals(right, faces, coords) + 0.5
    got = mc.sample(wrong, [image], method="point", resolution=3).evaluate(faces, coords)
    assert np.abs(got[:, :3] - want).max() > 0.1


def test_flat_map_gives_the_interpolated_normal():
    """(0.5, 0.5, 1) decodes to normalize(N) with N the interpolated corner normal: point samples
    hold exactly that. Area and fit add the hat average of the residual, which is not zero here
    (normalize(N) is not linear across a face), but tiny on this curvature (measured 7.6e-5)."""
    mesh = make_mesh(6, quads=True)
    flat = mc.Image(np.tile(np.float32([0.5, 0.5, 1.0]), (16, 16, 1)), normal_map="tangent")
    for method, tol in (("point", 2e-6), ("area", 3e-4), ("fit", 3e-4)):
        colors = mc.sample(mesh, [flat], method=method, resolution=2)
        faces, coords = lattice_queries(mesh, 2)
        got = decode(colors.evaluate(faces, coords))
        w, c = corner_weights(mesh, faces, coords)
        nor = np.einsum("qk,qkc->qc", w, mesh.corner_normals[c].astype(np.float64))
        nor /= np.linalg.norm(nor, axis=-1, keepdims=True)
        assert np.abs(got - nor).max() < tol, method


@pytest.mark.parametrize("method", ["area", "fit", "average"])
def test_filtering_methods_decode_too(method):
    mesh = make_mesh(8, quads=False)
    image = field_image(256)
    colors = mc.sample(mesh, [image], method=method, resolution=3)
    faces, coords = lattice_queries(mesh, 3)
    got = colors.evaluate(faces, coords)
    want = 0.5 * expected_object_normals(mesh, faces, coords) + 0.5
    # Filters average over the hats (a lattice cell is 1/64 of the patch): smoothing, measured
    # 4.5e-4 (area, fit) of code at r = 3 (average, smoother: 9.3e-3); a wrong frame is off by > 0.1.
    assert np.abs(got[:, :3] - want).max() < (2e-3 if method != "average" else 2e-2)
    err = mc.texture_error(mesh, [image], colors)
    assert err.psnr > 40, err.psnr


def test_texture_error_measures_decoded_codes():
    mesh = make_mesh(8, quads=True)
    image = field_image(128)
    good = mc.sample(mesh, [image], method="area", resolution=4)
    e = mc.texture_error(mesh, [image], good)
    assert e.texels > 0 and e.psnr > 40
    # The same colors measured against the map taken as an ordinary image (no decode): far off.
    plain = mc.Image(image.pixels, colorspace="linear", wrap="clamp")
    assert mc.texture_error(mesh, [plain], good).psnr < e.psnr - 15
    # Finer sampling measures better.
    coarse = mc.texture_error(mesh, [image], mc.sample(mesh, [image], method="area", resolution=1))
    assert coarse.psnr < e.psnr


def test_error_target_policy_uses_the_decoded_error():
    # The allocation (issue 13) aims the mesh's RMSE of the decoded codes at the target: measured
    # 0.2499 for 0.25 here; the flat map on a bent grid (the interpolated normal, which the
    # lattice holds nearly exactly: 0.107 at r = 0) needs no refinement at all.
    mesh = make_mesh(8, quads=True)
    image = field_image(128)
    bumpy = mc.sample(mesh, [image], method="area", resolution="rmse:0.25", max_r=6)
    achieved = mc.texture_error(mesh, [image], bumpy).rmse
    assert 0.7 * 0.25 <= achieved <= 1.2 * 0.25, achieved
    assert bumpy.face_r.max() >= 2
    flat_image = mc.Image(np.tile(np.float32([0.5, 0.5, 1.0]), (128, 128, 1)), normal_map="tangent")
    flat = mc.sample(mesh, [flat_image], method="area", resolution="rmse:0.25", max_r=6)
    assert flat.face_r.max() == 0


@pytest.mark.parametrize("method", ["point", "area", "fit"])
def test_thread_count_does_not_change_results(method):
    mesh = make_mesh(8, quads=False)
    image = field_image(64)
    a = mc.sample(mesh, [image], method=method, resolution=3, threads=1).colors
    b = mc.sample(mesh, [image], method=method, resolution=3, threads=2).colors
    np.testing.assert_array_equal(a, b)


def test_ordinary_images_ignore_the_frame():
    pos, sizes, corners, uvs, tan, nor = bent_grid(8, True)
    plain_mesh = mc.Mesh(pos, sizes, corners, uvs)
    framed = mc.Mesh(pos, sizes, corners, uvs, corner_tangents=tan, corner_normals=nor)
    rng = np.random.default_rng(3)
    image = mc.Image(rng.random((32, 32, 4), dtype=np.float32), colorspace="linear")
    for method in ("point", "area", "fit", "average"):
        a = mc.sample(plain_mesh, [image], method=method, resolution=2).colors
        b = mc.sample(framed, [image], method=method, resolution=2).colors
        np.testing.assert_array_equal(a, b)
    assert image.normal_map is None and not plain_mesh.has_tangents and framed.has_tangents


def test_alpha_passes_through():
    mesh = make_mesh(4, quads=True)
    px = np.empty((16, 16, 4), np.float32)
    px[..., :3] = [0.5, 0.5, 1.0]
    px[..., 3] = 0.5
    colors = mc.sample(mesh, [mc.Image(px, normal_map="tangent")], method="point", resolution=1)
    c = colors.colors
    np.testing.assert_allclose(c[:, 3], 0.5, atol=1e-6)
    # Premultiplied: straight codes in [0, 1], the interpolated normal's direction.
    assert np.all(c[:, :3] <= 0.5 + 1e-6) and np.all(c[:, :3] >= -1e-6)


def test_mesh_keeps_copies_of_the_frame():
    pos, sizes, corners, uvs, tan, nor = bent_grid(2, True)
    mesh = mc.Mesh(pos, sizes, corners, uvs, corner_tangents=tan.astype(np.float64), corner_normals=nor)
    np.testing.assert_array_equal(mesh.corner_tangents, tan)
    np.testing.assert_array_equal(mesh.corner_normals, nor)
    tan[:] = 0
    assert np.abs(mesh.corner_tangents).max() > 0.5
    assert not mesh.corner_tangents.flags.writeable


def test_ngons_carry_their_corner_frame():
    # A pentagon (fan-triangulated): internal faces index input corners, so the frame follows.
    ang = np.linspace(0, 2 * np.pi, 6)[:5]
    pos = np.stack([np.cos(ang), np.sin(ang), 0 * ang], -1).astype(np.float32)
    uvs = (0.5 + 0.4 * pos[:, :2]).astype(np.float32)
    tan = np.tile(np.float32([1, 0, 0, 1]), (5, 1))
    nor = np.tile(np.float32([0, 0, 1]), (5, 1))
    mesh = mc.Mesh(pos, [5], np.arange(5), uvs, corner_tangents=tan, corner_normals=nor)
    assert mesh.face_count == 3
    image = field_image(64)
    colors = mc.sample(mesh, [image], method="point", resolution=2)
    faces, coords = lattice_queries(mesh, 2)
    want = 0.5 * expected_object_normals(mesh, faces, coords) + 0.5
    assert np.abs(colors.evaluate(faces, coords)[:, :3] - want).max() < 0.02


def test_bad_input_raises():
    pos, sizes, corners, uvs, tan, nor = bent_grid(2, True)
    image = field_image(16)
    plain_mesh = mc.Mesh(pos, sizes, corners, uvs)
    with pytest.raises(ValueError, match="no tangents"):
        mc.sample(plain_mesh, [image])
    with pytest.raises(ValueError, match="no tangents"):
        mc.sample(plain_mesh, [image], resolution="rmse:2")
    framed = mc.Mesh(pos, sizes, corners, uvs, corner_tangents=tan, corner_normals=nor)
    colors = mc.sample(framed, [image], resolution=1)
    with pytest.raises(ValueError, match="no tangents"):
        mc.texture_error(plain_mesh, [image], colors)
    with pytest.raises(ValueError, match="both"):
        mc.Mesh(pos, sizes, corners, uvs, corner_tangents=tan)
    with pytest.raises(ValueError, match="both"):
        mc.Mesh(pos, sizes, corners, uvs, corner_normals=nor)
    with pytest.raises(ValueError, match=r"shape \(n, 4\)"):
        mc.Mesh(pos, sizes, corners, uvs, corner_tangents=tan[:, :3], corner_normals=nor)
    with pytest.raises(ValueError, match=r"shape \(n, 3\)"):
        mc.Mesh(pos, sizes, corners, uvs, corner_tangents=tan, corner_normals=tan)
    with pytest.raises(ValueError, match="rows"):
        mc.Mesh(pos, sizes, corners, uvs, corner_tangents=tan[1:], corner_normals=nor[1:])
    bad = tan.copy()
    bad[3, 1] = np.nan
    with pytest.raises(ValueError, match="non-finite tangent at corner 3"):
        mc.Mesh(pos, sizes, corners, uvs, corner_tangents=bad, corner_normals=nor)
    bad = nor.copy()
    bad[5, 2] = np.inf
    with pytest.raises(ValueError, match="non-finite normal at corner 5"):
        mc.Mesh(pos, sizes, corners, uvs, corner_tangents=tan, corner_normals=bad)
    px = np.full((4, 4, 3), 128, np.uint8)
    with pytest.raises(ValueError, match="sRGB"):
        mc.Image(px, colorspace="srgb", normal_map="tangent")
    with pytest.raises(ValueError, match="normal_map"):
        mc.Image(px, normal_map="object")
    # colorspace left out: a normal map is read linear (128 -> 128/255, no sRGB curve).
    assert abs(mc.Image(px, normal_map="tangent").pixels[0, 0, 0] - 128 / 255) < 1e-6
