"""Writing float images for Blender to load: via OpenImageIO when importable (PIZ compression),
otherwise a tiny scanline OpenEXR writer (numpy + zlib, float or half, RGBA, ZIP compression, 16
scanlines per block), so the add-on works in official Blender builds whose Python has no
OpenImageIO. Both lossless. The file is packed into the .blend as it is."""
import struct
import zlib

import numpy as np


def _attr(name, typ, data):
    return name.encode() + b"\0" + typ.encode() + b"\0" + struct.pack("<i", len(data)) + data


ZIP_LINES = 16  # OpenEXR's ZIP_COMPRESSION: zlib over blocks of 16 scanlines
# Noisy half RGBA (a scan's texels, 2048 x 1024): level 1 gives 0.488 of the raw bytes in 1.04 s,
# level 4 0.480 in 1.76 s (loaded 2-core machine).
ZLIB_LEVEL = 1


def _zip_block(raw):
    """OpenEXR's ZIP transform of one block's bytes: even/odd bytes split, then a delta predictor
    (d = b[i] - b[i-1] + 128 mod 256), zlib-compressed; the raw bytes when that is not smaller."""
    b = np.frombuffer(raw, np.uint8)
    t = np.concatenate([b[0::2], b[1::2]])
    d = t.copy()
    d[1:] = (t[1:].astype(np.int16) - t[:-1].astype(np.int16) + 128).astype(np.uint8)
    z = zlib.compress(d.tobytes(), ZLIB_LEVEL)
    return z if len(z) < len(raw) else raw


def write_exr_numpy(path, array, half=False, compress=True):
    """array HxWx4 (row 0 = top), written as an RGBA scanline EXR, ZIP-compressed (or, with
    compress=False, uncompressed)."""
    a = np.ascontiguousarray(np.asarray(array, np.float32))
    if a.ndim != 3 or a.shape[2] not in (3, 4):
        raise ValueError("expected HxWx3/4")
    h, w, c = a.shape
    names = ["A", "B", "G", "R"] if c == 4 else ["B", "G", "R"]
    chan_index = {"R": 0, "G": 1, "B": 2, "A": 3}
    ptype = 1 if half else 2  # 1 HALF, 2 FLOAT
    chl = b"".join(n.encode() + b"\0" + struct.pack("<iB3xii", ptype, 0, 1, 1) for n in names) + b"\0"
    header = b"\x76\x2f\x31\x01" + struct.pack("<i", 2)
    header += _attr("channels", "chlist", chl)
    header += _attr("compression", "compression", b"\3" if compress else b"\0")
    box = struct.pack("<iiii", 0, 0, w - 1, h - 1)
    header += _attr("dataWindow", "box2i", box)
    header += _attr("displayWindow", "box2i", box)
    header += _attr("lineOrder", "lineOrder", b"\0")
    header += _attr("pixelAspectRatio", "float", struct.pack("<f", 1.0))
    header += _attr("screenWindowCenter", "v2f", struct.pack("<ff", 0.0, 0.0))
    header += _attr("screenWindowWidth", "float", struct.pack("<f", 1.0))
    header += b"\0"
    dt = np.float16 if half else np.float32
    lines = ZIP_LINES if compress else 1
    nblocks = -(-h // lines)
    chunks = []
    for k in range(nblocks):  # converted per block: no second full-size copy of the image
        y0, y1 = k * lines, min(h, (k + 1) * lines)
        planes = np.stack([a[y0:y1, :, chan_index[n]] for n in names], axis=1).astype("<" + np.dtype(dt).char)
        raw = planes.tobytes()  # lines, channels, pixels
        data = _zip_block(raw) if compress else raw
        chunks.append(struct.pack("<ii", y0, len(data)) + data)
    offsets = len(header) + 8 * nblocks + np.cumsum([0] + [len(ch) for ch in chunks[:-1]], dtype=np.int64)
    with open(path, "wb") as f:
        f.write(header)
        f.write(offsets.astype("<u8").tobytes())
        for ch in chunks:
            f.write(ch)


def write_exr(path, array, half=False):
    """Write HxWx4 float (row 0 = top) to an OpenEXR file; OpenImageIO if available."""
    a = np.ascontiguousarray(np.asarray(array, np.float32))
    try:
        import OpenImageIO as oiio
    except Exception:  # noqa: BLE001
        oiio = None
    if oiio is not None:
        spec = oiio.ImageSpec(a.shape[1], a.shape[0], a.shape[2], "half" if half else "float")
        # PIZ (lossless wavelet + Huffman): on noisy half RGBA 0.465 of the raw bytes in 0.51 s;
        # ZIP 0.480 in 0.83 s; none 1.0 in 0.22 s (2048 x 1024, OIIO 2.4, loaded 2-core machine)
        spec.attribute("compression", "piz")
        out = oiio.ImageOutput.create(path)
        if out is not None and out.open(path, spec):
            ok = out.write_image(a)
            out.close()
            if ok:
                return path
    write_exr_numpy(path, a, half=half)
    return path
