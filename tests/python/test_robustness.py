"""Nothing crashes, hangs or lies (issue 12): one test per behaviour that a hostile-user run broke.
Each test names the behaviour it guards; the comment says which item of issue 12 it covers."""
import _thread
import os
import resource
import struct
import subprocess
import sys
import textwrap
import threading
import time
import zlib

import numpy as np
import pytest

import meshcolors as mc
from meshes import grid, noise_image

HERE = os.path.dirname(os.path.abspath(__file__))
PYTHON_DIR = os.path.join(HERE, "..", "..", "python")


def one_triangle():
    return (np.eye(3, dtype=np.float32), [3], np.arange(3, dtype=np.int32),
            np.array([[0, 0], [1, 0], [0, 1]], np.float32))


# -- 1, 2: arrays the core reads cannot change under it --------------------------------------------

def test_mesh_is_unaffected_by_later_changes_to_its_input_arrays():  # item 1
    positions, sizes, corners, uvs = grid(3)
    image = mc.Image(noise_image())
    want = mc.sample(mc.Mesh(positions.copy(), sizes, corners.copy(), uvs.copy()), image, method="area", resolution=2).colors.copy()
    mesh = mc.Mesh(positions, sizes, corners, uvs)
    corners[:] = 10 ** 9 % 2 ** 31  # out of range now, in the caller's array
    positions[:] = np.nan
    uvs[:] = np.inf
    np.testing.assert_array_equal(mc.sample(mesh, image, method="area", resolution=2).colors, want)
    # The reproduction: the exposed arrays are read-only views of the mesh's own copies.
    m = mc.Mesh(*one_triangle())
    for view in (m.corner_vertices, m.positions, m.corner_uvs):
        with pytest.raises(ValueError, match="read-only"):
            view[0] = 1
    c = mc.sample(m, mc.Image(np.zeros((8, 8, 4), np.uint8)), resolution=2)
    assert np.isfinite(c.colors).all()


def test_mesh_color_structure_arrays_are_read_only():  # item 2
    mesh = mc.Mesh(*grid(2))
    c = mc.sample(mesh, mc.Image(noise_image()), method="point", resolution=2)
    for name in ("face_r", "edge_r", "edge_first", "face_first"):
        with pytest.raises(ValueError, match="read-only"):
            getattr(c, name)[0] = 10
    mct = mc.pack(mesh, c)
    for view in (mct.corner_us, mct.face_ud):
        with pytest.raises(ValueError, match="read-only"):
            view[0, 0] = 1e30
    out = c.evaluate(np.zeros(4, np.int64), np.full((4, 2), 0.25, np.float32))
    assert np.isfinite(out).all()
    # Colors stay writable data (they address nothing).
    c.colors[0, 0] = 0.5
    assert c.colors[0, 0] == 0.5


# -- 3: colors are checked against the mesh they are used with -------------------------------------

def other_edges_mesh():
    """grid(2)'s vertices, faces and edge count, but every square split along the other diagonal."""
    positions, sizes, _, _ = grid(2)
    corners = []
    for y in range(2):
        for x in range(2):
            a, b, c, d = y * 3 + x, y * 3 + x + 1, (y + 1) * 3 + x + 1, (y + 1) * 3 + x
            corners += [a, b, d, b, c, d]
    corners = np.array(corners, np.int32)
    return positions, sizes, corners, positions[corners, :2].copy()


def test_colors_of_another_topology_are_refused():  # item 3
    a = mc.Mesh(*grid(2))
    b = mc.Mesh(*other_edges_mesh())
    assert (a.vertex_count, a.face_count, a.edge_count) == (b.vertex_count, b.face_count, b.edge_count)
    assert not np.array_equal(a.edges, b.edges)
    image = mc.Image(noise_image())
    rng = np.random.default_rng(1)
    cb = mc.sample(b, image, method="area", face_r=rng.integers(0, 4, b.face_count))
    with pytest.raises(ValueError, match="another mesh"):
        mc.texture_error(a, [image], cb)
    with pytest.raises(ValueError, match="another mesh"):
        mc.pack(a, cb)
    # A different Mesh object of the same topology is fine.
    twin = mc.Mesh(*grid(2))
    ca = mc.sample(a, image, method="area", resolution=2)
    assert np.isfinite(mc.texture_error(twin, [image], ca).rmse)
    mc.pack(twin, ca)


# -- 4: a full disk is an OSError, never a hang or a truncated success -----------------------------

FULL_DISK_CHILD = textwrap.dedent("""
    import os, sys
    sys.path.insert(0, sys.argv[2])
    import numpy as np
    import meshcolors as mc
    from meshes import grid, noise_image
    target = sys.argv[1]
    mesh = mc.Mesh(*grid(8))
    mct = mc.pack(mesh, mc.sample(mesh, mc.Image(noise_image(256, 256)), method="point", resolution=5))
    results = []
    for name, write in (("t.exr", mct._core.write_exr), ("t.png", lambda p: mct._core.write_png(p, "atlas")),
                        ("t.tif", mct._core.write_tiff)):
        path = os.path.join(target, name)
        try:
            write(path)
            results.append(name + ":written:" + str(os.path.getsize(path)))
        except OSError as e:
            results.append(name + ":OSError:" + ("1" if not os.path.exists(path) else "0"))
    print(" ".join(results))
    print("left:" + ",".join(sorted(os.listdir(target))))
""")


def test_full_disk_write_is_an_oserror_not_a_hang(tmp_path):  # item 4
    """A 64 KiB tmpfs (root only: elsewhere tests/cpp's WriteFile.FullDiskIsAnIOError covers the
    same path with fault injection). Each texture here needs more than 64 KiB."""
    mount = tmp_path / "full"
    mount.mkdir()
    if os.geteuid() != 0 or subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(mount)],
                                           capture_output=True).returncode != 0:
        pytest.skip("needs root to mount a small tmpfs (fault injection: WriteFile.FullDiskIsAnIOError)")
    try:
        script = tmp_path / "child.py"
        script.write_text(FULL_DISK_CHILD)
        env = dict(os.environ, PYTHONPATH=PYTHON_DIR)
        out = subprocess.run([sys.executable, str(script), str(mount), HERE], capture_output=True, text=True,
                             timeout=120, env=env)
        assert out.returncode == 0, out.stderr
        lines = out.stdout.split()
        for name in ("t.exr", "t.png", "t.tif"):
            assert f"{name}:OSError:1" in lines, out.stdout  # an error, and no file left at the target
        assert lines[-1] == "left:", out.stdout  # no temporary left either
    finally:
        subprocess.run(["umount", str(mount)], capture_output=True)


# -- 5, 9: progress ---------------------------------------------------------------------------------

def test_slow_progress_callback_costs_at_most_about_its_share():  # item 5
    mesh = mc.Mesh(*grid(48))
    image = mc.Image(noise_image(512, 512))
    t = time.perf_counter()
    mc.sample(mesh, image, method="fit", resolution=5, threads=2)
    alone = time.perf_counter() - t
    calls = []

    def slow(fraction):
        calls.append(fraction)
        time.sleep(0.2)

    t = time.perf_counter()
    mc.sample(mesh, image, method="fit", resolution=5, threads=2, progress=slow)
    with_callback = time.perf_counter() - t
    # Each call is followed by at least as long without one, and the last call (1.0) comes after
    # the work: about 2 x alone + 2 calls. Under the old lock-and-throttle it was ~200 calls.
    assert with_callback < 2 * alone + 1.0, (alone, with_callback, len(calls))
    assert calls[-1] == 1.0 and calls == sorted(calls)


@pytest.mark.parametrize("answer", ["false", "raise"])
def test_progress_answer_at_completion_counts(answer):  # item 9
    mesh = mc.Mesh(*grid(2))
    image = mc.Image(noise_image())
    colors = mc.sample(mesh, image, method="point", resolution=2)

    def last(fraction):
        if fraction == 1.0:
            if answer == "raise":
                raise KeyError("stop at the end")
            return False
        return True

    expected = KeyError if answer == "raise" else mc.Cancelled
    with pytest.raises(expected):
        mc.sample(mesh, image, method="area", resolution=2, progress=last)
    with pytest.raises(expected):
        mc.pack(mesh, colors, progress=last)


# -- 6, 7: the error-target policy: bounded cost, early progress, Ctrl-C, honest estimates ------------

def test_error_target_on_a_face_tiling_its_texture_is_bounded():  # item 6
    image = mc.Image(noise_image(1024, 1024))
    mesh = mc.Mesh(*grid(1, uv_scale=8.0))  # two faces, each over 8 x 8 / 2 repeats of 1024^2
    first = []
    t = time.perf_counter()

    def note(fraction):
        if not first:
            first.append(time.perf_counter() - t)

    colors = mc.sample(mesh, image, method="area", resolution=mc.ErrorTarget(1.0), threads=1, progress=note)
    elapsed = time.perf_counter() - t
    assert elapsed < 10, elapsed  # 24 s before the bounded estimate
    assert first[0] < 0.5, first  # 94 s before
    # Noise far finer than any lattice these faces get cannot reach RMSE 1: the policy says so
    # (the lowest error under the caps), it does not take the faces for flat. (The per-face
    # threshold of before raised r to the cap; the allocation keeps the fewest samples among
    # equally bad levels, so face_r is no longer the thing to check.)
    assert mc.texture_error(mesh, [image], colors).rmse > 10


def test_ctrl_c_interrupts_a_long_call_without_a_callback():  # item 6
    image = mc.Image(noise_image(1024, 1024))
    mesh = mc.Mesh(*grid(6, uv_scale=48.0))  # 72 faces, each about as costly as above: a minute
    timer = threading.Timer(0.5, _thread.interrupt_main)
    t = time.perf_counter()
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            mc.sample(mesh, image, method="area", resolution=mc.ErrorTarget(1.0), threads=1)
    finally:
        timer.cancel()
    assert time.perf_counter() - t < 5


def test_error_target_never_takes_a_huge_face_for_flat():  # item 7
    image = mc.Image(noise_image(256, 256))
    # Each face's footprint: (256 * 64)^2 / 2 texel centres, past the exact-walk limits (2^18 for the estimate, 2^22 for texture_error).
    mesh = mc.Mesh(*grid(1, uv_scale=64.0))
    colors = mc.sample(mesh, image, method="point", resolution=mc.ErrorTarget(2.0), max_r=3)
    err = mc.texture_error(mesh, [image], colors)
    # Noise: RMSE 2 is out of reach, so the result is the lowest error under the cap (r = 3); it
    # may take fewer samples where the estimate finds the levels equally bad, never a worse error.
    cap = mc.texture_error(mesh, [image], mc.sample(mesh, image, method="point", face_r=[3, 3]))
    assert err.rmse <= 1.05 * cap.rmse, (err.rmse, cap.rmse)
    assert err.faces_subsampled == 2 and err.faces_skipped == 0
    assert 10 < err.rmse < 200 and np.isfinite(err.psnr)  # measured, not 0 / inf


# -- 8: no float overflow in the quadrature weights -------------------------------------------------

@pytest.mark.parametrize("method", ["area", "fit"])
def test_faces_past_float_range_keep_their_colors(method):  # item 8
    positions, sizes, corners, uvs = grid(2)
    image = mc.Image(noise_image(16, 16))
    # 3D areas of about 1e50 (surface weighting): only the ratios of the weights matter, so the
    # colors are those of the same mesh at unit size.
    want = mc.sample(mc.Mesh(positions, sizes, corners, uvs), image, method=method, resolution=2, weighting="surface").colors
    huge = mc.Mesh(positions * np.float32(1e25), sizes, corners, uvs)
    got = mc.sample(huge, image, method=method, resolution=2, weighting="surface").colors
    np.testing.assert_allclose(got, want, atol=2e-5)
    # UV extents of 1e37 x 16 texels (texture weighting: areas past float range). No reference
    # here, but the colors must not collapse onto the image minimum (the old NaN, clamped).
    far = mc.Mesh(positions, sizes, corners, uvs * np.float32(1e37))
    c = mc.sample(far, image, method=method, resolution=2).colors
    assert np.isfinite(c).all()
    lo = image.pixels[..., :3].min()
    assert (c[:, :3] > lo + 0.05).mean() > 0.5


# -- 10: integer inputs are validated as integers -------------------------------------------------

def test_indices_must_be_integers_in_range():  # item 10
    positions, sizes, corners, uvs = grid(2)
    n = len(sizes)
    for bad in ([0.7] * n, [2 ** 32] * n, [-1] * n, np.full(n, 2 ** 31, np.int64), [True] * n):
        with pytest.raises(ValueError, match="face_image"):
            mc.Mesh(positions, sizes, corners, uvs, face_image=bad)
    mesh = mc.Mesh(positions, sizes, corners, uvs, face_image=np.zeros(n, np.uint8))
    colors = mc.sample(mesh, mc.Image(noise_image()), method="point", resolution=2)
    mct = mc.pack(mesh, colors)
    xy = np.full((1, 2), 0.25, np.float32)
    for bad in ([2 ** 32], [0.7], [-1], np.array([2 ** 63], np.uint64), [mesh.face_count]):
        with pytest.raises(ValueError, match="face"):
            colors.evaluate(bad, xy)
        with pytest.raises(ValueError, match="face"):
            mct.sample(bad, xy)
    np.testing.assert_array_equal(mct.sample(np.array([1], np.int64), xy), mct.sample([1], xy))


# -- 11, 12: image reading: damaged files and sizes from the header --------------------------------

@pytest.mark.parametrize("ext", ["jpg", "png", "exr", "tif"])
def test_truncated_image_files_are_oserrors(tmp_path, ext):  # item 11
    oiio = pytest.importorskip("OpenImageIO")
    path = str(tmp_path / f"full.{ext}")
    pixels = noise_image(64, 64)
    out = oiio.ImageOutput.create(path)
    out.open(path, oiio.ImageSpec(64, 64, 3, "half" if ext == "exr" else "uint8"))
    out.write_image(pixels.astype(np.float32) / 255 if ext == "exr" else pixels)
    out.close()
    mc.Image.read(path)  # the whole file reads
    data = open(path, "rb").read()
    cut = str(tmp_path / f"cut.{ext}")
    with open(cut, "wb") as f:
        f.write(data[: len(data) // 2])
    with pytest.raises(OSError):
        mc.Image.read(cut)
    with pytest.raises(OSError):
        mc.read_texture(cut)


def png_chunk(kind, body):
    return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body) & 0xFFFFFFFF)


def png_header(width, height):
    return b"\x89PNG\r\n\x1a\n" + png_chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 6, 0, 0, 0))


def test_image_size_is_checked_against_max_bytes_before_allocating(tmp_path):  # item 12
    path = str(tmp_path / "huge.png")
    with open(path, "wb") as f:
        f.write(png_header(60000, 60000))  # claims 60000^2 RGBA, holds a few bytes
        f.write(png_chunk(b"IDAT", zlib.compress(b"\0" * 1000)) + png_chunk(b"IEND", b""))
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    t = time.perf_counter()
    with pytest.raises(MemoryError, match="max_bytes"):
        mc.Image.read(path)
    with pytest.raises(MemoryError, match="max_bytes"):
        mc.read_texture(path)
    assert time.perf_counter() - t < 2
    assert resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before < 512 * 1024  # KiB: no 14 GB
    small = str(tmp_path / "small.png")
    mct = mc.pack(mc.Mesh(*grid(2)), mc.sample(mc.Mesh(*grid(2)), mc.Image(noise_image()), method="point", resolution=2))
    mct._core.write_png(small, "base")
    assert mc.Image.read(small).width > 0
    with pytest.raises(MemoryError):
        mc.Image.read(small, max_bytes=100)
    with pytest.raises(MemoryError):
        mc.read_texture(small, max_bytes=100)
    with pytest.raises(ValueError):
        mc.Image.read(small, max_bytes=1.5)


def test_image_values_past_float_range_once_premultiplied_are_refused():  # found by fuzz_image
    px = np.full((2, 2, 4), 3e38, np.float32)  # finite, but 3e38 x 3e38 is not
    with pytest.raises(ValueError, match="float range"):
        mc.Image(px, "linear")


# -- 13, 14: polygons ------------------------------------------------------------------------------

def circle(n, r=1.0):
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    p = np.stack([r * np.cos(a), r * np.sin(a), np.zeros(n)], 1).astype(np.float32)
    return p, [n], np.arange(n, dtype=np.int32), (p[:, :2] * 0.5 + 0.5).astype(np.float32)


def test_huge_polygons_are_checked_in_n_log_n():  # item 13
    p, sizes, corners, uvs = circle(300_000)
    t = time.perf_counter()
    mesh = mc.Mesh(p, sizes, corners, uvs, allow_degenerate=True)
    assert time.perf_counter() - t < 3  # 13 s with the pairwise check
    assert mesh.face_count == 300_000 - 2
    corners[150_000] = 7
    t = time.perf_counter()
    with pytest.raises(ValueError, match="same vertex twice"):
        mc.Mesh(p, sizes, corners, uvs, allow_degenerate=True)
    assert time.perf_counter() - t < 3


def polygon_mesh(points, **kw):
    p = np.array([[x, y, 0] for x, y in points], np.float32)
    n = len(points)
    return mc.Mesh(p, [n], np.arange(n, dtype=np.int32), p[:, :2] * 0.25, **kw)


def triangle_areas(mesh):
    p = mesh.positions[mesh.corner_vertices[mesh.face_corners]].reshape(-1, 3, 3)
    return 0.5 * np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])[:, 2]


@pytest.mark.parametrize("points", [
    [(0, 0), (1, 0), (2, 0), (2, 1), (0, 1)],            # convex, three collinear corners first
    [(2, 1), (0, 1), (0, 0), (1, 0), (2, 0)],            # the same, collinear corners last
    [(0, 0), (2, 0), (2, 2), (1, 2), (1, 1), (0, 1)],    # an L: one reflex corner
    [(0, 0), (3, 0), (3, 1), (2, 1), (2, 3), (1, 3), (1, 1), (0, 1)],  # a T-like octagon
])
def test_polygons_are_triangulated_without_zero_area_triangles(points):  # item 14
    mesh = polygon_mesh(points)  # used to raise "zero area" for the first two
    assert mesh.degenerate_faces == 0 and mesh.face_count == len(points) - 2
    areas = triangle_areas(mesh)
    shoelace = 0.5 * sum(x0 * y1 - x1 * y0 for (x0, y0), (x1, y1) in zip(points, points[1:] + points[:1]))
    assert (areas > 0).all()  # same winding as the polygon, none flat
    assert abs(areas.sum() - shoelace) < 1e-5  # a partition: no overlap, nothing missing


def test_convex_polygons_keep_the_fan():  # item 14: the usual case does not change
    mesh = polygon_mesh([(0, 0), (2, 0), (3, 1), (2, 2), (0, 2)])
    np.testing.assert_array_equal(mesh.face_corners, [0, 1, 2, 0, 2, 3, 0, 3, 4])


# -- 15: option types --------------------------------------------------------------------------------

def test_progress_callback_must_answer_with_a_bool_or_none():  # item 15 (C++ side: works on this branch)
    mesh = mc.Mesh(*grid(2))
    image = mc.Image(noise_image())
    with pytest.raises(ValueError, match="True or False"):
        mc.sample(mesh, image, method="point", resolution=2, progress=lambda f: "yes")
    with pytest.raises(mc.Cancelled):
        mc.sample(mesh, image, method="point", resolution=2, progress=lambda f: np.bool_(False))
    assert mc.sample(mesh, image, method="point", resolution=2, progress=lambda f: np.bool_(True)).sample_count > 0


# The next two need meshcolors.sample()/pack() to call meshcolors._options (issue 8 rewrites that
# layer; the wiring is the lead's). They fail on the robust branch until then, by design.
def test_numpy_integers_are_integers():  # item 15
    mesh = mc.Mesh(*grid(2))
    image = mc.Image(noise_image())
    want = mc.sample(mesh, image, method="area", resolution=3).colors
    np.testing.assert_array_equal(mc.sample(mesh, image, method="area", resolution=np.int64(3), max_r=np.int32(8), threads=np.int64(1)).colors, want)
    colors = mc.sample(mesh, image, method="area", resolution=3)
    mc.pack(mesh, colors, max_level=np.int64(1), max_size=np.int32(4096), threads=np.int8(1))


@pytest.mark.parametrize("kw", [dict(threads="2"), dict(max_r=2.5), dict(resolution=3.0), dict(method=1),
                                dict(resolution=True), dict(max_bytes="8G"), dict(supersample="x"),
                                dict(weighting=None), dict(progress=3)])
def test_bad_option_types_are_value_errors(kw):  # item 15
    mesh = mc.Mesh(*grid(2))
    image = mc.Image(noise_image())
    args = dict(method="point", resolution=2)
    args.update(kw)
    with pytest.raises(ValueError):
        mc.sample(mesh, image, **args)


@pytest.mark.parametrize("kw", [dict(max_size="big"), dict(max_level=1.5), dict(threads="1"), dict(exact="no"),
                                dict(adjust_margin="x"), dict(progress=3)])
def test_bad_pack_option_types_are_value_errors(kw):  # item 15
    mesh = mc.Mesh(*grid(2))
    colors = mc.sample(mesh, mc.Image(noise_image()), method="point", resolution=2)
    with pytest.raises(ValueError):
        mc.pack(mesh, colors, **kw)
