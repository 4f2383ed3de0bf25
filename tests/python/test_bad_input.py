"""Bad input gets a clear Python exception, never a crash or a hang."""
import os
import time

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import meshcolors as mc
from meshes import grid, noise_image


@pytest.fixture
def arrays():
    return [a.copy() for a in grid(2)]


def test_non_finite_positions_and_uvs(arrays):
    positions, sizes, corners, uvs = arrays
    for bad in (np.nan, np.inf, -np.inf):
        p = positions.copy()
        p[3, 1] = bad
        with pytest.raises(ValueError, match="position"):
            mc.Mesh(p, sizes, corners, uvs)
        t = uvs.copy()
        t[5, 0] = bad
        with pytest.raises(ValueError, match="UV"):
            mc.Mesh(positions, sizes, corners, t)


def test_zero_area_faces(arrays):
    positions, sizes, corners, uvs = arrays
    flat_uv = uvs.copy()
    flat_uv[0:3] = [0.5, 0.5]
    with pytest.raises(ValueError, match="zero area in UV"):
        mc.Mesh(positions, sizes, corners, flat_uv)
    # Documented fallback: kept, counted, still sampled to finite colors.
    mesh = mc.Mesh(positions, sizes, corners, flat_uv, allow_degenerate=True)
    assert mesh.degenerate_faces == 1
    colors = mc.sample(mesh, [mc.Image(noise_image())], method="fit", resolution=2)
    assert np.isfinite(colors.colors).all()
    p = positions.copy()
    p[:, 1] = 0  # every face collapses to a line in 3D
    with pytest.raises(ValueError, match="zero area in 3D"):
        mc.Mesh(p, sizes, corners, uvs)
    mesh = mc.Mesh(p, sizes, corners, uvs, allow_degenerate=True)
    for method in ("point", "area", "fit"):
        assert np.isfinite(mc.sample(mesh, [mc.Image(noise_image())], method=method, resolution=2).colors).all()


def test_indices_out_of_range(arrays):
    positions, sizes, corners, uvs = arrays
    c = corners.copy()
    c[4] = 9
    with pytest.raises(ValueError, match="out of range"):
        mc.Mesh(positions, sizes, c, uvs)
    c[4] = -1
    with pytest.raises(ValueError, match="negative"):
        mc.Mesh(positions, sizes, c, uvs)
    with pytest.raises(ValueError, match="corners"):
        mc.Mesh(positions, sizes[:-1], corners, uvs)
    s = sizes.copy()
    s[0] = 2
    with pytest.raises(ValueError):
        mc.Mesh(positions, s, corners, uvs)
    with pytest.raises(ValueError, match="same vertex twice"):
        c = corners.copy()
        c[1] = c[0]
        mc.Mesh(positions, sizes, c, uvs)
    with pytest.raises(ValueError, match="image"):
        mc.Mesh(positions, sizes, corners, uvs, face_image=np.full(len(sizes), -1))


def test_empty_mesh_and_wrong_shapes():
    with pytest.raises(ValueError, match="empty"):
        mc.Mesh(np.zeros((0, 3), np.float32), np.zeros(0, np.int32), np.zeros(0, np.int32), np.zeros((0, 2), np.float32))
    with pytest.raises(ValueError, match="shape"):
        mc.Mesh(np.zeros((3, 2), np.float32), [3], [0, 1, 2], np.zeros((3, 2), np.float32))
    with pytest.raises(ValueError, match="rows"):
        mc.Mesh(np.eye(3, dtype=np.float32), [3], [0, 1, 2], np.zeros((2, 2), np.float32))
    with pytest.raises(ValueError):
        mc.Mesh(np.eye(3, dtype=np.float32), [3.5], [0, 1, 2], np.zeros((3, 2), np.float32))


def test_missing_and_unreadable_images(tmp_path):
    with pytest.raises(OSError, match="cannot read"):
        mc.Image.read(str(tmp_path / "nope.png"))
    junk = tmp_path / "junk.png"
    junk.write_bytes(b"\x89PNG\r\n\x1a\n this is not a png")
    with pytest.raises(OSError):
        mc.Image.read(str(junk))
    with pytest.raises(ValueError):
        mc.Image(np.zeros((4, 4, 5), np.uint8))
    with pytest.raises(ValueError):
        mc.Image(np.zeros((0, 4, 3), np.uint8))
    with pytest.raises(ValueError, match="NaN or infinite"):
        mc.Image(np.full((2, 2, 3), np.nan, np.float32), "linear")
    with pytest.raises(ValueError):
        mc.Image(np.zeros((2, 2, 3), np.uint8), colorspace="cmyk")
    with pytest.raises(ValueError):
        mc.sample(mc.Mesh(*grid(1)), [], method="area", resolution=1)


def test_image_round_trip_through_a_file(tmp_path):
    import OpenImageIO as oiio
    px = noise_image(16, 8, seed=3, channels=4)
    path = str(tmp_path / "t.png")
    out = oiio.ImageOutput.create(path)
    spec = oiio.ImageSpec(16, 8, 4, oiio.UINT8)
    spec.attribute("oiio:UnassociatedAlpha", 1)  # the pixels are straight alpha, write them as they are
    out.open(path, spec)
    out.write_image(px)
    out.close()
    a = mc.Image.read(path)
    b = mc.Image(px, "srgb")
    np.testing.assert_allclose(a.pixels, b.pixels, atol=1e-6)


def test_resolution_too_large_for_memory():
    mesh = mc.Mesh(*grid(8))
    image = mc.Image(noise_image())
    t = time.perf_counter()
    with pytest.raises(MemoryError, match="GiB"):
        mc.sample(mesh, [image], method="area", resolution=10, max_bytes=1 << 30)
    with pytest.raises(MemoryError):
        mc.sample(mesh, [image], method="fit", resolution=10, max_bytes=64 << 20)
    assert time.perf_counter() - t < 5  # refused up front, not after trying
    with pytest.raises(ValueError):
        mc.sample(mesh, [image], method="area", resolution="density", max_r=11)


def test_uvs_far_outside_the_unit_square():
    positions, sizes, corners, uvs = grid(3)
    image = mc.Image(noise_image())
    for offset in (1e3, -1e5, 1e6):
        mesh = mc.Mesh(positions, sizes, corners, uvs * 0.25 + np.float32(offset))
        for method in ("point", "area", "fit"):
            colors = mc.sample(mesh, [image], method=method, resolution=3)
            assert np.isfinite(colors.colors).all()
            assert colors.colors.min() >= 0 and colors.colors.max() <= 1
    # A face spanning a million repeats of the texture stays bounded in time.
    huge = uvs * np.float32(1e6)
    mesh = mc.Mesh(positions, sizes, corners, huge)
    t = time.perf_counter()
    colors = mc.sample(mesh, [image], method="area", resolution="density")
    err = mc.texture_error(mesh, [image], colors)
    assert time.perf_counter() - t < 30
    # Measured on a subsample (never skipped into a perfect score).
    assert err.faces_subsampled == mesh.face_count and err.faces_skipped == 0
    assert np.isfinite(err.rmse) and err.rmse > 0


finite = st.one_of(st.floats(-1e6, 1e6, width=32), st.sampled_from([np.nan, np.inf, -np.inf, 2.0 ** 100, 0.0]))


@settings(max_examples=int(os.environ.get("MESHCOLORS_HYPOTHESIS_EXAMPLES", 150)), deadline=None,
          suppress_health_check=list(HealthCheck))
@given(
    nv=st.integers(0, 6),
    sizes=st.lists(st.integers(0, 6), min_size=0, max_size=5),
    data=st.data(),
    method=st.sampled_from(["point", "area", "fit"]),
    r=st.integers(-1, 4),
)
def test_random_arrays_never_crash(nv, sizes, data, method, r):
    """Random arrays thrown at the whole API: either a clean exception or finite output."""
    ncorner = sum(sizes)
    positions = data.draw(hnp.arrays(np.float32, (nv, 3), elements=finite))
    corners = data.draw(hnp.arrays(np.int64, ncorner, elements=st.integers(-2, nv + 1)))
    uvs = data.draw(hnp.arrays(np.float32, (ncorner, 2), elements=finite))
    try:
        mesh = mc.Mesh(positions, np.array(sizes, np.int64), corners, uvs,
                       allow_degenerate=data.draw(st.booleans()))
    except ValueError:
        return
    image = mc.Image(noise_image(4, 4))
    try:
        colors = mc.sample(mesh, [image], method=method, resolution=r)
    except ValueError as exc:
        assert r < 0, exc  # only the negative level is invalid here
        return
    assert np.isfinite(colors.colors).all()
    q = data.draw(st.integers(0, 5))
    faces = data.draw(hnp.arrays(np.uint32, q, elements=st.integers(0, mesh.face_count - 1)))
    coords = data.draw(hnp.arrays(np.float32, (q, 2), elements=st.floats(-2, 2, width=32)))
    assert np.isfinite(colors.evaluate(faces, coords)).all()
    err = mc.texture_error(mesh, [image], colors)
    assert err.rmse >= 0
    assert colors.mip(data.draw(st.integers(0, 6))).sample_count > 0
