"""Mesh color textures (Yuksel 2017) from Python: pack, the reference sampler, seams, footprints,
files. Generated meshes always; spot and blub from tests/data."""
import os
import pathlib

import numpy as np
import pytest

import meshcolors as mc

DATA = pathlib.Path(__file__).resolve().parents[1] / "data"


# -- meshes and colors -----------------------------------------------------------------------
def grid(n, kind="tri"):
    """n x n grid in the unit square: 'tri' (alternating diagonals), 'quad', or 'mixed' (every
    other quad split in two)."""
    xs = np.linspace(0, 1, n + 1, dtype=np.float32)
    pos = np.array([(x, y, 0.0) for y in xs for x in xs], np.float32)
    vid = lambda x, y: y * (n + 1) + x  # noqa: E731
    sizes, corners = [], []
    for y in range(n):
        for x in range(n):
            a, b, c, d = vid(x, y), vid(x + 1, y), vid(x + 1, y + 1), vid(x, y + 1)
            split = kind == "tri" or (kind == "mixed" and (x + y) % 2)
            if not split:
                sizes.append(4)
                corners += [a, b, c, d]
            elif (x + y) % 2:
                sizes += [3, 3]
                corners += [a, b, c, a, c, d]
            else:
                sizes += [3, 3]
                corners += [a, b, d, b, c, d]
    corners = np.array(corners, np.int32)
    return mc.Mesh(pos, np.array(sizes, np.int32), corners, pos[corners, :2].copy())


def separate_triangles(k):
    pos, corners = [], []
    for i in range(k):
        x = 2.0 * i
        pos += [(x, 0, 0), (x + 1, 0, 0), (x, 1, 0)]
        corners += [3 * i, 3 * i + 1, 3 * i + 2]
    pos = np.array(pos, np.float32)
    corners = np.array(corners, np.int32)
    return mc.Mesh(pos, np.full(k, 3, np.int32), corners, pos[corners, :2].copy())


def random_colors(mesh, r, seed=0, saturated=False):
    r = np.broadcast_to(np.asarray(r, np.int64), (mesh.face_count,)).copy()
    n = mc.sample_count(mesh, r)
    rng = np.random.default_rng(seed)
    rgb = rng.integers(0, 2, (n, 3)).astype(np.float32) if saturated else rng.random((n, 3), np.float32)
    return mc.colors_from_array(mesh, r, np.concatenate([rgb, np.ones((n, 1), np.float32)], 1))


def load_model(name):
    path = DATA / name
    if not path.exists():
        raise FileNotFoundError(f"test model {path} is missing from tests/data (it is part of the repository)")
    d = mc.load_obj(str(path))
    return mc.Mesh(d["positions"], d["face_sizes"], d["corner_vertices"], d["corner_uvs"])


# -- checks ------------------------------------------------------------------------------------
def lattice_queries(mesh, colors):
    """Every lattice sample (face, coords) of the colors."""
    sizes = np.asarray(mesh.face_sizes)
    r = np.asarray(colors.face_r)
    faces, coords = [], []
    for f in range(mesh.face_count):
        S = 1 << int(r[f])
        for j in range(S + 1):
            for i in range((S - j if sizes[f] == 3 else S) + 1):
                faces.append(f)
                coords.append((i / S, j / S))
    return np.array(faces, np.uint32), np.array(coords, np.float32)


def container_levels(mct, container):
    return mct.chain_levels if container == "chain" else mct.levels


def exactness(mct, container):
    worst = 0.0
    for lvl in range(container_levels(mct, container)):
        colors = mct.level_colors(lvl)
        faces, coords = lattice_queries(mct.mesh, colors)
        want = colors.evaluate(faces, coords, "linear")  # section 2, the ground truth
        got = mct.sample(faces, coords, np.full(len(faces), lvl), "bilinear", container)
        worst = max(worst, float(np.abs(got - want).max()))
    return worst


def max_seam(mct, container, u8=False):
    return max(mct.seam_error(lvl, container, u8=u8) for lvl in range(container_levels(mct, container)))


def check_all(mct):
    # (No block claims another's texels: tests/cpp/test_texture.cpp, texture_claims is internal.)
    for container in ("chain", "atlas"):
        assert exactness(mct, container) <= 1e-6
        assert max_seam(mct, container) <= 1e-5
        assert max_seam(mct, container, u8=True) <= 1 / 255


# -- tests ---------------------------------------------------------------------------------------
def test_uniform_triangles_pair_perfectly_and_are_exact():
    mesh = grid(6)
    mct = mc.pack(mesh, random_colors(mesh, 3))
    s = mct.stats
    assert s.paired_fraction == 1.0 and s.matching_maximum
    assert mct.levels == 4
    assert np.all(mct.corner_us % 8 == 0)
    assert np.all(mct.face_ud % 1 == 0.5)
    check_all(mct)


def test_mixed_triangles_and_quads():
    for kind in ("quad", "mixed"):
        mesh = grid(5, kind)
        mct = mc.pack(mesh, random_colors(mesh, 2, seed=1))
        assert mct.stats.quad_blocks > 0
        check_all(mct)


def test_mixed_resolutions_default_and_extra_levels():
    mesh = grid(6)
    r = 1 + (np.arange(mesh.face_count) * 7 + np.arange(mesh.face_count) // 5) % 4
    colors = random_colors(mesh, r, seed=2)
    mct = mc.pack(mesh, colors)
    assert mct.levels == 5 == mct.chain_levels  # down to the finest face's vertex colors
    assert np.array_equal(mct.layout_r, r)      # every face's block at its own resolution
    check_all(mct)
    # Corner positions: a block shrinks until its own vertex-color level, then stays put.
    for lvl in range(mct.levels):
        p = mct.corner_position(lvl, "atlas")
        first = np.asarray(mesh.face_first)
        f = np.repeat(np.arange(mesh.face_count), np.diff(first))
        want = mct.corner_us / (2.0 ** np.minimum(lvl, r[f]))[:, None] + mct.face_ud[f] + mct.atlas_offsets[lvl]
        assert np.array_equal(p, want)
    deeper = mc.pack(mesh, colors, max_level=6)  # past every face's vertex colors
    assert deeper.levels == 7
    check_all(deeper)
    fewer = mc.pack(mesh, colors, max_level=1)
    assert fewer.levels == 2
    check_all(fewer)


def test_unpairable_triangles():
    mesh = separate_triangles(7)
    for r in (1, 3):
        mct = mc.pack(mesh, random_colors(mesh, r, seed=3))
        s = mct.stats
        assert s.paired_fraction == 0.0
        assert s.unshared_pairs + s.lone_triangles > 0
        check_all(mct)


def test_single_face():
    for n in (3, 4):
        pos = np.array([(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)][:n], np.float32)
        mesh = mc.Mesh(pos, np.array([n], np.int32), np.arange(n, dtype=np.int32), pos[:, :2].copy())
        for r in (0, 2):
            mct = mc.pack(mesh, random_colors(mesh, r, seed=4))
            assert mct.levels == r + 1
            check_all(mct)


def test_ngon_corners():
    """A pentagon is fan-triangulated: per-internal-corner UVs for every fan triangle, `uv` per
    input corner from the first triangle using it."""
    pos = np.array([(0, 0, 0), (1, 0, 0), (1.5, 1, 0), (0.5, 1.5, 0), (-0.5, 1, 0)], np.float32)
    mesh = mc.Mesh(pos, np.array([5], np.int32), np.arange(5, dtype=np.int32), pos[:, :2].copy())
    mct = mc.pack(mesh, random_colors(mesh, 2, seed=15))
    assert mesh.face_count == 3
    assert mct.uv.shape == (5, 2) and mct.corner_uv().shape == (9, 2)
    corners = np.asarray(mesh.face_corners)
    first = {}
    for q, c in enumerate(corners):
        first.setdefault(int(c), q)
    np.testing.assert_array_equal(mct.uv, mct.corner_uv()[[first[c] for c in range(5)]])
    check_all(mct)


def test_nonmanifold_edge_stays_seam_free():
    """Three triangles on one edge: a shared diagonal filters bilinearly, so pairing two of them
    would leave the third with a seam; they are laid out unpaired."""
    pos = np.array([(0, 0, 0), (1, 0, 0), (0.5, 1, 0), (0.5, -1, 0), (0.5, 0, 1)], np.float32)
    corners = np.array([0, 1, 2, 1, 0, 3, 0, 1, 4], np.int32)
    uv = np.array([(0, 0), (1, 0), (0.5, 1), (1, 0), (0, 0), (0.5, -1), (0, 0), (1, 0), (0.3, 0.7)], np.float32)
    mesh = mc.Mesh(pos, np.array([3, 3, 3], np.int32), corners, uv)
    assert mesh.nonmanifold_edges == 1
    for r in (0, 3):
        mct = mc.pack(mesh, random_colors(mesh, r, seed=16, saturated=True))
        check_all(mct)


def test_saturated_colors_force_the_8bit_adjustment():
    mesh = grid(6)
    r = 2 + np.arange(mesh.face_count) % 2  # neighbours of different r cannot pair
    colors = random_colors(mesh, r, seed=5, saturated=True)
    mct = mc.pack(mesh, colors)
    s = mct.stats
    assert s.max_adjustment > 0 and s.unresolved_extras == 0
    check_all(mct)
    raw = mc.pack(mesh, colors, adjust_8bit=False)
    assert raw.stats.max_adjustment == 0
    assert max_seam(raw, "chain") <= 1e-5  # float needs no adjustment
    assert max_seam(raw, "chain", u8=True) > 1 / 255  # 8-bit does


def test_trilinear_is_the_blend_of_two_bilinear_lookups():
    mesh = grid(4)
    mct = mc.pack(mesh, random_colors(mesh, 3, seed=6))
    rng = np.random.default_rng(7)
    n = 3000
    faces = rng.integers(0, mesh.face_count, n)
    xy = rng.random((n, 2), np.float32)
    flip = xy.sum(1) > 1
    xy[flip] = 1 - xy[flip]
    lod = rng.random(n, np.float32) * (mct.levels - 1)
    lo = np.floor(lod)
    hi = np.minimum(lo + 1, mct.levels - 1)
    for container in ("chain", "atlas"):
        tri = mct.sample(faces, xy, lod, "trilinear", container)
        a = mct.sample(faces, xy, lo, "bilinear", container)
        b = mct.sample(faces, xy, hi, "bilinear", container)
        f = (lod - lo)[:, None]
        assert np.abs(tri - ((1 - f) * a + f * b)).max() <= 1e-6
    # the two containers give the same values
    assert np.abs(mct.sample(faces, xy, lod, "trilinear", "chain") -
                  mct.sample(faces, xy, lod, "trilinear", "atlas")).max() <= 1e-6


def test_level0_is_a_plain_uv_atlas():
    """Bilinear filtering of level(0) at the interpolated `uv` gives the reference sampler's values."""
    mesh = grid(3, "mixed")
    mct = mc.pack(mesh, random_colors(mesh, 3, seed=8))
    img = mct.level(0)
    h, w = img.shape[:2]
    uv = mct.uv
    first = np.asarray(mesh.face_first)
    corners = np.asarray(mesh.face_corners)
    rng = np.random.default_rng(9)
    for f in range(mesh.face_count):
        c = uv[corners[first[f]:first[f + 1]]].astype(np.float64)
        x, y = rng.random(2) * 0.5
        if len(c) == 3:
            p = c[0] + x * (c[1] - c[0]) + y * (c[2] - c[0])
        else:
            p = (1 - x) * (1 - y) * c[0] + x * (1 - y) * c[1] + x * y * c[2] + (1 - x) * y * c[3]
        gx, gy = p[0] * w - 0.5, p[1] * h - 0.5
        x0, y0 = int(np.floor(gx)), int(np.floor(gy))
        fx, fy = gx - x0, gy - y0
        at = lambda X, Y: img[h - 1 - min(max(Y, 0), h - 1), min(max(X, 0), w - 1)]  # noqa: E731
        v = ((1 - fx) * (1 - fy) * at(x0, y0) + fx * (1 - fy) * at(x0 + 1, y0) + (1 - fx) * fy * at(x0, y0 + 1)
             + fx * fy * at(x0 + 1, y0 + 1))
        ref = mct.sample([f], [[x, y]], None, "bilinear", "base")[0]
        assert np.abs(v - ref).max() <= 1e-5
    assert uv.min() >= 0 and uv.max() <= 1


def test_file_round_trip(tmp_path):
    mesh = grid(4, "mixed")
    mct = mc.pack(mesh, random_colors(mesh, 3, seed=10))
    paths = mct.write(tmp_path / "out")
    assert [os.path.basename(p) for p in paths] == ["base.png", "atlas.png", "chain.exr", "chain.tif"]
    rng = np.random.default_rng(11)
    n = 1000
    faces = rng.integers(0, mesh.face_count, n)
    xy = rng.random((n, 2), np.float32) * 0.5
    lod = rng.random(n, np.float32) * (mct.levels - 1)
    want = mct.sample(faces, xy, lod, "trilinear", "chain")

    tif = mc.read_texture(paths[3])
    assert len(tif) == mct.levels
    for lvl in range(mct.levels):
        np.testing.assert_array_equal(tif[lvl], mct.chain_level(lvl))
    np.testing.assert_array_equal(mct.sample(faces, xy, lod, "trilinear", "chain", images=tif), want)

    exr = mc.read_texture(paths[2])
    assert len(exr) == mct.levels
    assert len(mc.read_texture(paths[2], all_levels=True)) > mct.levels or max(mct.chain_size) == 1
    assert np.abs(mct.sample(faces, xy, lod, "trilinear", "chain", images=exr) - want).max() <= 1e-3  # half

    for path, container in ((paths[0], "base"), (paths[1], "atlas")):
        back = mc.read_texture(path)
        assert len(back) == 1
        ref = mct.sample(faces, xy, lod if container == "atlas" else None, "trilinear", container, u8=True)
        got = mct.sample(faces, xy, lod if container == "atlas" else None, "trilinear", container, images=back)
        np.testing.assert_array_equal(got, ref)
        u8 = mct.u8(container)
        assert back[0].shape == u8.shape


def test_max_size_lowers_or_raises():
    mesh = grid(8)
    colors = random_colors(mesh, 6, seed=12)
    with pytest.warns(RuntimeWarning, match="lowered"):
        mct = mc.pack(mesh, colors, max_size=512)
    assert mct.stats.lowered_steps > 0 and int(mct.r.max()) < 6
    assert max(mct.chain_size + mct.atlas_size) <= 512
    assert max_seam(mct, "chain") <= 1e-5
    with pytest.raises(MemoryError):
        mc.pack(mesh, colors, max_size=512, exact=True)


def test_bad_input_raises():
    mesh = grid(2)
    mct = mc.pack(mesh, random_colors(mesh, 2))
    with pytest.raises(ValueError):
        mct.sample([0], [[0.1, 0.1]], filter="cubic")
    with pytest.raises(ValueError):
        mct.sample([0], [[0.1, 0.1]], container="nope")
    with pytest.raises(ValueError):
        mct.sample([10_000], [[0.1, 0.1]])
    with pytest.raises(ValueError):
        mc.pack(mesh, random_colors(mesh, 2), max_level=99)
    with pytest.raises(ValueError):
        mc.pack(grid(3), random_colors(mesh, 2))
    with pytest.raises(OSError):
        mc.read_texture("/nonexistent/file.exr")


@pytest.mark.parametrize("name", ["spot/spot_triangulated.obj", "blub/blub_triangulated.obj",
                                  "blub/blub_quadrangulated.obj"])
def test_models_pairing_seams_and_footprints(name):
    mesh = load_model(name)
    for r, saturated in ((2, True), (3, False)):
        mct = mc.pack(mesh, random_colors(mesh, r, seed=13, saturated=saturated))
        s = mct.stats
        if s.triangles:
            assert s.paired_fraction >= 0.98
        assert s.unresolved_extras == 0
        for container in ("chain", "atlas"):
            assert max_seam(mct, container) <= 1e-5
            assert max_seam(mct, container, u8=True) <= 1 / 255
        if r == 2:
            assert exactness(mct, "chain") <= 1e-6
    # Mixed resolutions: equal-r pairs only, so many unshared diagonals and finer faces whose
    # boundary interpolates a coarser edge; saturated colors force the 8-bit adjustment.
    r = 2 + (np.arange(mesh.face_count) * 2654435761 % 7 < 3)
    mct = mc.pack(mesh, random_colors(mesh, r, seed=14, saturated=True))
    assert mct.levels == 4
    assert mct.stats.unresolved_extras == 0
    for container in ("chain", "atlas"):
        assert max_seam(mct, container) <= 1e-5
        assert max_seam(mct, container, u8=True) <= 1 / 255


def test_files_hold_no_clock_so_the_same_texture_gives_the_same_bytes(tmp_path):
    """OIIO stamps EXR (capDate) and TIFF (DateTime) with the clock unless told otherwise; export
    must be reproducible, so the writers fix the stamp."""
    import time
    mesh = grid(3)
    mct = mc.pack(mesh, random_colors(mesh, 2, seed=3))
    first = mct.write(tmp_path / "a")
    time.sleep(1.1)
    second = mct.write(tmp_path / "b")
    for p, q in zip(first, second):
        assert open(p, "rb").read() == open(q, "rb").read(), os.path.basename(p)


MODELS = {"spot": ("spot/spot_triangulated.obj", "spot/spot_texture.png"),
          "blub-tris": ("blub/blub_triangulated.obj", "blub/blub_texture.png"),
          "blub-quads": ("blub/blub_quadrangulated.obj", "blub/blub_texture.png")}


@pytest.mark.parametrize("name", list(MODELS))
@pytest.mark.parametrize("policy", ["density", "mixed"])
def test_full_mip_chain_on_the_models(name, policy):
    """Issue 14: at the density policy (and at mixed fixed levels r = 0..4) the texture holds every
    level down to L = max r_f, where every face is at vertex colors, although the coarsest face is
    there from level r_min on; the seam bounds hold at every level of both containers, float and
    8-bit; the atlas at density keeps >= 70% of its texels unique samples."""
    obj, png = MODELS[name]
    mesh = load_model(obj)
    if policy == "density":
        colors = mc.sample(mesh, [mc.Image.read(str(DATA / png))], method="area", resolution="density")
    else:
        rng = np.random.default_rng(14)
        colors = random_colors(mesh, rng.integers(0, 5, mesh.face_count), seed=15)
    mct = mc.pack(mesh, colors)
    r = np.asarray(mct.r)
    assert r.min() < r.max()  # the case that used to leave fewer levels
    assert mct.levels == int(r.max()) + 1
    assert 1 <= mct.chain_levels <= mct.levels
    for container in ("chain", "atlas"):
        for lvl in range(container_levels(mct, container)):
            assert mct.seam_error(lvl, container, points_per_segment=2) <= 1e-5, (container, lvl)
            assert mct.seam_error(lvl, container, u8=True, points_per_segment=2) <= 1 / 255, (container, lvl)
    if policy == "density":
        assert mct.stats.texel_efficiency_atlas >= 0.70, mct.stats.texel_efficiency_atlas


def test_write_only_the_files_asked_for(tmp_path):
    """Issue 13: a directory gets the files named (in MCT.FILES order), not every container."""
    mesh = grid(4, "mixed")
    mct = mc.pack(mesh, random_colors(mesh, 3, seed=10))
    paths = mct.write(tmp_path / "two", files=["atlas.png", "base.png"])
    assert [os.path.basename(p) for p in paths] == ["base.png", "atlas.png"]
    assert sorted(os.listdir(tmp_path / "two")) == ["atlas.png", "base.png"]
    assert [os.path.basename(p) for p in mct.write(tmp_path / "exr", files=["chain.exr"])] == ["chain.exr"]
    with pytest.raises(ValueError, match="unknown texture file"):
        mct.write(tmp_path / "bad", files=["chain.jpg"])


def test_eight_bit_images_are_the_same_bytes_and_seams(tmp_path):
    """MCT.eight_bit() (issue 13 goal 7: every level encoded once, for both PNGs and the 8-bit
    seam figure) gives what the MCT's own u8(), write() and seam_error(u8=True) give: the same
    bytes for every container and level, the same files, the same seam figures. Mixed
    resolutions (interpolated boundary texels), unshared diagonals (extra texels), quads, a
    chain shorter than the levels (the atlas's levels past the chain), alpha below 1."""
    spot = load_model("spot/spot_triangulated.obj")
    mesh = grid(12, "mixed")
    r = 1 + np.arange(mesh.face_count) % 4
    colors = random_colors(mesh, r, seed=5)
    translucent = np.asarray(colors.colors).copy()
    translucent[::3, 3] = 0.5
    translucent[::7, 3] = 0.0
    with pytest.warns(RuntimeWarning, match="lowered"):  # lowered to fit: fewer chain levels than levels
        small = mc.pack(spot, random_colors(spot, 2 + (np.arange(spot.face_count) * 7) % 4, seed=6), max_size=256)
    assert small.chain_levels < small.levels
    cases = [mc.pack(mesh, colors), mc.pack(mesh, mc.colors_from_array(mesh, r, translucent)), small,
             mc.pack(separate_triangles(3), random_colors(separate_triangles(3), 2, seed=7))]
    for k, mct in enumerate(cases):
        eight = mct.eight_bit()
        for container in ("base", "atlas", "chain"):
            for lvl in range(container_levels(mct, container) if container == "chain" else 1):
                np.testing.assert_array_equal(eight.u8(container, lvl), mct.u8(container, lvl))
                assert eight.seam_error(lvl, container) == mct.seam_error(lvl, container, u8=True)
        a = mct.write(tmp_path / ("own%d" % k), files=["base.png", "atlas.png"])
        b = mct.write(tmp_path / ("eight%d" % k), files=["base.png", "atlas.png"], eight_bit=eight)
        c = [mct.write(tmp_path / ("one%d_%s.png" % (k, n)), container=n)[0] for n in ("base", "atlas")]
        for x, y, z in zip(a, b, c):
            assert open(x, "rb").read() == open(y, "rb").read() == open(z, "rb").read()
        # the seam figure from the files read back as float images (the float sampler on the
        # whole decoded image, as the figure was measured before)
        for container, path in zip(("base", "atlas"), a):
            back = mc.read_texture(path)
            for lvl in range(mct.levels if container == "atlas" else 1):
                assert eight.seam_error(lvl, container) == mct.seam_error(lvl, container, u8=True, images=back)
    with pytest.raises(ValueError, match="another texture"):
        cases[0].write(tmp_path / "x", eight_bit=cases[1].eight_bit())


def test_pack_samples_is_pack_of_colors_from_array():
    """pack_samples (the export's repack, the samples copied once) gives pack(colors_from_array)'s
    texture: every level image and level's colors, the 8-bit images, the stats; bad input is
    refused as colors_from_array refuses it."""
    spot = load_model("spot/spot_triangulated.obj")
    for mesh, r, opts in [(grid(12, "mixed"), 1 + np.arange(grid(12, "mixed").face_count) % 4, {}),
                          (spot, 2 + (np.arange(spot.face_count) * 7) % 4, {"adjust_8bit": True}),
                          (spot, np.full(spot.face_count, 3), {"adjust_8bit": False, "max_level": 5})]:
        samples = np.asarray(random_colors(mesh, r, seed=8, saturated=True).colors)
        a = mc.pack(mesh, mc.colors_from_array(mesh, r, samples), **opts)
        b = mc.pack_samples(mesh, r, samples, **opts)
        assert a.levels == b.levels and a.stats.max_adjustment == b.stats.max_adjustment
        for lvl in range(a.levels):
            assert np.array_equal(a.level(lvl), b.level(lvl))
            assert np.array_equal(np.asarray(a.level_colors(lvl).colors), np.asarray(b.level_colors(lvl).colors))
        assert np.array_equal(a.u8("atlas"), b.u8("atlas"))
    bad = samples.copy()
    bad[len(bad) // 2, 1] = np.nan
    with pytest.raises(ValueError, match="finite"):
        mc.pack_samples(mesh, r, bad)
    with pytest.raises(ValueError, match="array for these levels"):
        mc.pack_samples(mesh, r, samples[:-1])


def test_png_of_many_bands_reads_back_exactly(tmp_path):
    """The PNG encoder deflates bands of about 1 MiB of rows separately and joins them: a texture of
    several bands (and a width that is no power of two) decodes to its 8-bit texels exactly."""
    mesh = grid(32, "mixed")
    mct = mc.pack(mesh, random_colors(mesh, 5, seed=3))
    u8 = mct.u8("base")
    assert u8.nbytes > 3 << 20, u8.shape  # several bands
    path = mct.write(tmp_path / "base.png")[0]
    import OpenImageIO as oiio
    inp = oiio.ImageInput.open(path)
    try:
        back = inp.read_image(oiio.UINT8)
    finally:
        inp.close()
    np.testing.assert_array_equal(back, u8)
    again = mct.write(tmp_path / "again.png")[0]
    assert open(path, "rb").read() == open(again, "rb").read()


def test_sample_texels_find_every_sample_in_level0():
    """Issue 13: level 0 holds a copy of every sample; sample_texels says where, for any colors
    of those levels, so a stored level-0 image gives the samples back bit for bit (the add-on
    stores no samples image then). Mixed resolutions (coarser shared edges, interpolated
    boundary texels), unshared diagonals (extra texels c1 + c2 - c0: with a near-linear hash
    their codes matched other samples' on spot), quads; lowered faces get -1."""
    spot = load_model("spot/spot_triangulated.obj")
    cases = [(grid(6, "mixed"), 1 + np.arange(grid(6, "mixed").face_count) % 4),
             (spot, 2 + (np.arange(spot.face_count) * 7) % 4)]
    for mesh, r in cases:
        texels = mc.sample_texels(mesh, r)
        assert texels.shape == (mc.sample_count(mesh, r),) and texels.min() >= 0
        for seed in (1, 2):
            colors = random_colors(mesh, r, seed=seed)
            level0 = mc.pack(mesh, colors, adjust_8bit=False).level(0).reshape(-1, 4)
            assert np.array_equal(level0[texels], np.asarray(colors.colors))
    mesh = grid(8)
    r = np.full(mesh.face_count, 6)
    with pytest.warns(RuntimeWarning, match="lowered"):
        lowered = mc.pack(mesh, random_colors(mesh, r, seed=3), max_size=512, adjust_8bit=False)
    texels = mc.sample_texels(mesh, r, mc.TextureOptions(max_size=512))
    assert np.any(texels < 0) and int(lowered.r.max()) < 6


def test_png_runs_and_tiny_images_read_back_exactly(tmp_path):
    """The PNG encoder's own deflate (Huffman-coded literals and runs at distance 1, issue 13):
    flat colour (runs longer than deflate's 258, a band of one byte value) and the smallest
    images decode to their 8-bit texels exactly (OpenImageIO's libpng reads them)."""
    import OpenImageIO as oiio

    def back(path):
        inp = oiio.ImageInput.open(path)
        try:
            return inp.read_image(oiio.UINT8)
        finally:
            inp.close()

    mesh = grid(32, "mixed")
    r = np.full(mesh.face_count, 5)
    flat = np.tile(np.float32([0.25, 0.5, 0.75, 1.0]), (mc.sample_count(mesh, r), 1))
    cases = [mc.pack(mesh, mc.colors_from_array(mesh, r, flat)), mc.pack(separate_triangles(1), random_colors(separate_triangles(1), 0)),
             mc.pack(separate_triangles(3), random_colors(separate_triangles(3), 1, seed=4))]
    for k, mct in enumerate(cases):
        for container in ("base", "atlas"):
            path = mct.write(tmp_path / ("%d_%s.png" % (k, container)), container=container)[0]
            np.testing.assert_array_equal(back(path), mct.u8(container))
    assert os.path.getsize(tmp_path / "0_base.png") < cases[0].u8("base").nbytes / 50  # runs are coded as runs
