"""sample_texels (cpp/src/sample_texels.cpp: the layout alone) against the method it replaced:
pack colors that encode their own sample index and find each sample's first texel that holds
its code (all four channels) in level 0."""
import warnings

import numpy as np
import pytest

import meshcolors as mc
from meshes import model
from test_texture import load_model


def _fmix32(h):
    h ^= h >> np.uint32(16)
    h *= np.uint32(0x85EBCA6B)
    h ^= h >> np.uint32(13)
    h *= np.uint32(0xC2B2AE35)
    h ^= h >> np.uint32(16)
    return h


def index_codes(n):
    """(n, 4) float32: i mod 4096, i / 4096 and two 23-bit hashes of i (exact in float32); a hash
    that is not linear in i, so an extra texel c1 + c2 - c0 holds no sample's code."""
    i = np.arange(n, dtype=np.uint32)
    mask = np.uint32((1 << 23) - 1)
    return np.stack([i & 4095, i >> 12, _fmix32(i.copy()) & mask,
                     _fmix32(i + np.uint32(1 << 31)) & mask], 1).astype(np.float32)


def reference_texels(mesh, r, options):
    n = mc.sample_count(mesh, r)
    enc = index_codes(n)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        lvl = mc.pack(mesh, mc.colors_from_array(mesh, r, enc), options.replace(adjust_8bit=False)).level(0)
    px = lvl.reshape(-1, 4)
    idx = np.clip(px[:, 1].astype(np.int64) * 4096 + px[:, 0].astype(np.int64), 0, n - 1)
    hit = np.flatnonzero((enc[idx] == px).all(1))
    out = np.full(n, -1, np.int64)
    out[idx[hit][::-1]] = hit[::-1]  # the first texel (row-major) of a sample wins
    return out


def levels(mesh, kind):
    if kind == "random":
        return np.random.default_rng(5).integers(0, 5, mesh.face_count).astype(np.int64)
    return np.full(mesh.face_count, kind, np.int64)


@pytest.mark.parametrize("name,kind,max_size", [
    ("spot/spot_triangulated.obj", 3, 16384),
    ("spot/spot_triangulated.obj", "random", 16384),
    ("spot/spot_triangulated.obj", "random", 300),      # lowered faces: some samples -1
    ("blub/blub_quadrangulated.obj", "random", 16384),
    ("blub/blub_quadrangulated.obj", "random", 400),
    ("blub/blub_triangulated.obj", 2, 256),             # every face lowered: only vertices kept
])
def test_sample_texels_matches_index_codes(name, kind, max_size):
    mesh = load_model(name)
    r = levels(mesh, kind)
    o = mc.TextureOptions().replace(max_size=max_size)
    got = mc.sample_texels(mesh, r, o)
    want = reference_texels(mesh, r, o)
    assert got.dtype == np.int64 and got.shape == (mc.sample_count(mesh, r),)
    assert np.array_equal(got, want)
    lowered = max_size < 16384
    assert ((got == -1).any() == lowered) and (got >= 0).any()
    assert np.array_equal(got, mc.sample_texels(mesh, r, o.replace(threads=1)))


def test_sample_texels_gives_the_samples_back():
    """Triangles and quads, mixed levels: level(0)[texels] are the samples themselves."""
    mesh, _ = model()
    r = np.random.default_rng(2).integers(0, 4, mesh.face_count).astype(np.int64)
    n = mc.sample_count(mesh, r)
    values = np.random.default_rng(3).random((n, 4), np.float32)
    t = mc.sample_texels(mesh, r)
    assert (t >= 0).all()
    o = mc.TextureOptions().replace(adjust_8bit=False)
    lvl = mc.pack(mesh, mc.colors_from_array(mesh, r, values), o).level(0).reshape(-1, 4)
    assert np.array_equal(lvl[t], values)
    assert np.array_equal(t, reference_texels(mesh, r, o))


def test_sample_texels_bad_levels():
    mesh, _ = model()
    with pytest.raises(ValueError):
        mc.sample_texels(mesh, np.zeros(mesh.face_count + 1, np.int64))
