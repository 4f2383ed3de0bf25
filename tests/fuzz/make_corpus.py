"""Writes the checked-in seed corpora of the two libFuzzer harnesses (issue 12):

  tests/fuzz/corpus/core/   real small meshes (two triangles, a quad grid, a cube with UV islands,
                            a pentagon with collinear corners, a tetrahedron, mixed faces) with
                            small images and options, in fuzz_core.cpp's byte format;
  tests/fuzz/corpus/image/  real small image files (PNG 8/16-bit gray/RGB/RGBA, JPEG, EXR scanline
                            and tiled with MIP levels, TIFF float with subimages, TGA, BMP, HDR,
                            PNM, the files MCT.write makes) behind fuzz_image.cpp's 25-byte prefix.

    PYTHONPATH=python /usr/bin/python3 tests/fuzz/make_corpus.py

Deterministic (fixed seeds); rerun it only when a harness's input format changes.
"""
import os
import struct
import sys
import tempfile

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
EXTENSIONS = [".png", ".jpg", ".exr", ".tif", ".tga", ".bmp", ".hdr", ".pnm"]  # fuzz_image.cpp's order


# -- fuzz_core's format ---------------------------------------------------------------------------
def coord(v):
    """Reader::coord(): a kind byte (>= 5: plain) and a u16, value (u16 - 32768) / 8192 in [-4, 4)."""
    q = int(round(v * 8192)) + 32768
    q = min(max(q, 0), 65535)
    return bytes([5]) + struct.pack("<H", q)


def core_input(positions, faces, *, method=1, policy=0, weighting=0, threads=0, fixed_r=2, max_r=3,
               target=16, flags=0, images=((4, 4), (2, 2)), seed=0):
    """faces: list of (corner vertex list, uv list, image index)."""
    rng = np.random.default_rng(seed)
    out = bytearray([len(positions) - 3, len(faces) - 1])
    for p in positions:
        for x in p:
            out += coord(x)
    for verts, uvs, image in faces:
        out.append(len(verts) - 3)
        out.append(0 if image == 1 else 1)  # face_image: byte % 3 == 0 -> image 1
        for v, (u, w) in zip(verts, uvs):
            out.append(v)
            out += coord(u * 4) + coord(w * 4)  # the harness scales UVs by 0.25
    out.append(flags)
    for w, h in images:
        out.append((w - 1) + 8 * (h - 1))
        out.append(0)  # LDR
        out += bytes(rng.integers(0, 256, w * h * 4, dtype=np.uint8))
        out.append(0)  # repeat
    out.append(method | (policy << 2) | (weighting << 6) | (threads << 7))
    out += bytes([fixed_r, max_r, target, 20, 4])
    for k in range(8):  # evaluate queries: face, b1, b2 (in range)
        out += bytes([k % len(faces), 32 + 40, 32 + 60])
    out.append(1)  # mip level
    if flags & 16:
        out.append(2)
    out.append(0)  # container
    out += bytes([16] * 8)  # lods
    out.append(1)  # bilinear
    return bytes(out)


def core_seeds():
    seeds = {}
    sq = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)]
    uv = lambda vs, pos: [(pos[v][0], pos[v][1]) for v in vs]  # noqa: E731
    seeds["two_triangles"] = core_input(sq, [([0, 1, 2], uv([0, 1, 2], sq), 0), ([0, 2, 3], uv([0, 2, 3], sq), 0)])
    grid = [(x / 2, y / 2, 0) for y in range(3) for x in range(3)]
    quads = []
    for y in range(2):
        for x in range(2):
            vs = [y * 3 + x, y * 3 + x + 1, (y + 1) * 3 + x + 1, (y + 1) * 3 + x]
            quads.append((vs, uv(vs, grid), (x + y) % 2))
    seeds["quad_grid_fit"] = core_input(grid, quads, method=2, fixed_r=3, flags=8)
    cube = [(x, y, z) for z in (0, 1) for y in (0, 1) for x in (0, 1)]
    sides = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]]
    islands = [(0, 0), (0.34, 0), (0.67, 0), (0, 0.5), (0.34, 0.5), (0.67, 0.5)]
    cube_faces = [(s, [(ox + 0.3 * a, oy + 0.45 * b) for a, b in ((0, 0), (1, 0), (1, 1), (0, 1))], 0)
                  for s, (ox, oy) in zip(sides, islands)]
    seeds["cube_islands_density"] = core_input(cube, cube_faces, policy=1, max_r=3, flags=2)
    pent = [(0, 0, 0), (1, 0, 0), (2, 0, 0), (2, 1, 0), (0, 1, 0), (1, 2, 0)]
    seeds["pentagon_collinear"] = core_input(pent, [([0, 1, 2, 3, 4], uv([0, 1, 2, 3, 4], [(p[0] / 2, p[1] / 2) for p in pent]), 0),
                                                    ([4, 3, 5], [(0, 0.5), (1, 0.5), (0.5, 1)], 1)], flags=1)
    tet = [(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1)]
    tris = [[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]]
    seeds["tetrahedron_error_target"] = core_input(
        tet, [(t, [(0.1 + 0.2 * k, 0.1 + 0.25 * (i % 3)) for i in range(3)], k % 2) for k, t in enumerate(tris)],
        policy=2, max_r=4, target=8, images=((8, 8), (4, 8)), seed=3)
    mixed = [(0, 0, 0), (1, 0, 0), (2, 0, 0), (0, 1, 0), (1, 1, 0), (2, 1, 0), (1, 2, 0)]
    seeds["mixed_surface_weighting"] = core_input(
        mixed, [([0, 1, 4, 3], [(0, 0), (0.5, 0), (0.5, 0.5), (0, 0.5)], 0),
                ([1, 2, 5, 4], [(0.5, 0), (1, 0), (1, 0.5), (0.5, 0.5)], 0),
                ([3, 4, 6], [(0, 0.5), (0.5, 0.5), (0.25, 1)], 1)],
        method=3, weighting=1, threads=1, fixed_r=2, flags=16 | 4, seed=5)
    return seeds


# -- fuzz_image's format ---------------------------------------------------------------------------
def image_prefix(ext, seed):
    rng = np.random.default_rng(seed)
    q = bytearray(rng.integers(0, 200, 24, dtype=np.uint8))
    return bytes([EXTENSIONS.index(ext)]) + bytes(q)


def image_seeds(tmp):
    import OpenImageIO as oiio
    rng = np.random.default_rng(7)
    files = {}

    def write(name, ext, arrays, fmt, tiled=False, mip=False, extra=None):
        path = os.path.join(tmp, name + ext)
        out = oiio.ImageOutput.create(path)
        for k, a in enumerate(arrays):
            h, w, c = a.shape
            spec = oiio.ImageSpec(w, h, c, fmt)
            if tiled:
                spec.tile_width = spec.tile_height = 16
            for key, value in (extra or {}).items():
                spec.attribute(key, value)
            mode = "Create" if k == 0 else ("AppendMIPLevel" if mip else "AppendSubimage")
            assert out.open(path, spec, mode), oiio.geterror()
            assert out.write_image(a), out.geterror()
        out.close()
        files[name + ext] = open(path, "rb").read()

    u8 = lambda h, w, c: rng.integers(0, 256, (h, w, c), dtype=np.uint8)  # noqa: E731
    f32 = lambda h, w, c: rng.random((h, w, c), dtype=np.float32)  # noqa: E731
    write("rgba8", ".png", [u8(8, 8, 4)], "uint8")
    write("gray8", ".png", [u8(5, 7, 1)], "uint8")
    write("rgb16", ".png", [rng.integers(0, 65536, (4, 6, 3), dtype=np.uint16)], "uint16")
    write("rgb", ".jpg", [u8(16, 16, 3)], "uint8")
    write("gray", ".jpg", [u8(8, 8, 1)], "uint8")
    write("scanline_half", ".exr", [f32(6, 5, 4)], "half", extra={"compression": "zip"})
    write("tiled_mips", ".exr", [f32(16, 16, 4), f32(8, 8, 4), f32(4, 4, 4), f32(2, 2, 4), f32(1, 1, 4)], "half",
          tiled=True, mip=True, extra={"openexr:levelmode": 1, "textureformat": "Plain Texture", "meshcolors:levels": 3})
    write("subimages_float", ".tif", [f32(8, 8, 4), f32(4, 4, 4)], "float", extra={"meshcolors:levels": 2})
    write("rgb8", ".tif", [u8(4, 4, 3)], "uint8")
    write("rgba", ".tga", [u8(4, 5, 4)], "uint8")
    write("rgb", ".bmp", [u8(4, 4, 3)], "uint8")
    write("rgb", ".hdr", [f32(4, 4, 3) * 10], "float")
    write("rgb", ".pnm", [u8(3, 4, 3)], "uint8")
    # The files MCT.write makes, from a real packed mesh.
    try:
        sys.path.insert(0, os.path.join(HERE, "..", "..", "python"))
        import meshcolors as mc
        p = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], np.float32)
        mesh = mc.Mesh(p, [3, 3], np.array([0, 1, 2, 0, 2, 3], np.int32), p[[0, 1, 2, 0, 2, 3], :2].copy())
        mct = mc.pack(mesh, mc.sample(mesh, mc.Image(u8(8, 8, 3)), "point", 2))
        for name in mct.write(tmp):
            files["mct_" + os.path.basename(name)] = open(name, "rb").read()
    except ImportError:
        pass
    # Damaged files: truncated halves, a PNG with a bad checksum.
    for name in ("rgba8.png", "rgb.jpg", "tiled_mips.exr", "subimages_float.tif"):
        files["truncated_" + name] = files[name][: len(files[name]) // 2]
    bad = bytearray(files["rgba8.png"])
    bad[40] ^= 0xFF
    files["badcrc_rgba8.png"] = bytes(bad)
    return files


def main():
    core_dir = os.path.join(HERE, "corpus", "core")
    image_dir = os.path.join(HERE, "corpus", "image")
    os.makedirs(core_dir, exist_ok=True)
    os.makedirs(image_dir, exist_ok=True)
    for name, data in core_seeds().items():
        with open(os.path.join(core_dir, name), "wb") as f:
            f.write(data)
    with tempfile.TemporaryDirectory() as tmp:
        for k, (name, data) in enumerate(sorted(image_seeds(tmp).items())):
            ext = os.path.splitext(name)[1]
            with open(os.path.join(image_dir, name.replace(".", "_")), "wb") as f:
                f.write(image_prefix(ext if ext in EXTENSIONS else ".png", k) + data)
    print(f"{len(os.listdir(core_dir))} core seeds, {len(os.listdir(image_dir))} image seeds")


if __name__ == "__main__":
    main()
