"""mesh_colors.export: the mesh color texture files of a converted object.

Made from what the conversion stored in the .blend, never from memory: the mesh (its faces must
be unchanged since the conversion), the "MeshColors" UV map, the per-face levels (attribute
mc_r), the sampled mesh colors (read from the level-0 image "MC <object>" at the texels
meshcolors.sample_texels gives, or from "MC <object> samples" where the conversion stored them on
their own: store.py) and the texture options. The core
packs them again for 8-bit files (extra texels adjusted, then recomputed from the rounded
samples), so export right after a conversion, after renaming the object, after saving and
reloading the .blend, or in another Blender session writes the same bytes.

Into <folder>/<object>/, by the core's writers (OpenImageIO's, or in the build for Blender its
own small ones), the files asked for (FILES; default DEFAULT_FILES, the level-0 image and the
atlas): base.png and atlas.png (8-bit sRGB), chain.exr (half, real mip levels) and chain.tif
(float, one subimage per level). Always <object>_mct.json (figures, atlas offsets, level sizes,
files). The other maps of the material (issue 11) go into <folder>/<object> <map>/, the same
files in the same layout.
"""
import json
import os
import time

import bpy
import numpy as np

from ..core import require
from ..io import pipeline
from . import extract, store


STAGE_SECONDS = {}  # of the last stored_texture() (bench/output_size.py prints them)


def stored_maps(obj):
    """Names of the other maps a conversion stored (issue 11), in order; [] for base color only."""
    info = obj.get(store.PROP)
    return [m["name"] for m in json.loads(info.get("maps", "[]"))] if info is not None else []


def stored_texture(obj, for_files=True, map_name=None):
    """The meshcolors.MCT of a converted object, packed again from what is stored: for 8-bit
    files (for_files) or with the options of the images in the .blend; map_name: one of
    stored_maps(obj) instead of the base color. Raises ValueError when the object was not
    converted, its mesh changed since, or it has no such map."""
    mc = require()
    info = obj.get(store.PROP)
    if info is None or "samples" not in info:
        raise ValueError("%s: not converted (or converted by an older version): convert it first" % obj.name)
    me = obj.data
    pos, sizes, cv = extract.mesh_arrays(me)
    if pipeline.topology_hash(sizes, cv) != info.get("topology"):
        raise ValueError("%s: the mesh changed since it was converted: convert it again" % obj.name)
    if store.UV_NAME not in me.uv_layers or "mc_r" not in me.attributes:
        raise ValueError("%s: the MeshColors UV map or the mc_r attribute was removed: convert it again" % obj.name)
    stored = {"samples": info["samples"], "sample_count": info["sample_count"], "image": info.get("image", ""),
              "samples_in": info.get("samples_in", "image")}
    if map_name is not None:
        stored = next((m for m in json.loads(info.get("maps", "[]")) if m["name"] == map_name), None)
        if stored is None:
            raise ValueError("%s: no stored map %r (maps: %s)" % (obj.name, map_name, ", ".join(stored_maps(obj)) or "none"))
    face_r = np.empty(len(sizes), np.int32)
    me.attributes["mc_r"].data.foreach_get("value", face_r)
    md = pipeline.MeshData(obj.name, pos, sizes, cv, extract.uv_array(me, store.UV_NAME), np.zeros(len(sizes), np.int32))
    options = mc.TextureOptions(**json.loads(info["texture_options"]))
    t = time.perf_counter()
    count = int(stored["sample_count"])
    if stored.get("samples_in", "image") == "level0":
        img = bpy.data.images.get(stored.get("image", ""))
        if img is None:
            raise ValueError("%s: its level-0 image %r is missing: convert it again" % (obj.name, stored.get("image")))
        texels = level0_texels(md, face_r, options, info)
        if len(texels) != count or np.any(texels < 0):
            raise ValueError("%s: its level-0 image does not hold its %d samples: convert it again" % (obj.name, count))
        samples = pixels_at(img, texels)
    else:
        img = bpy.data.images.get(stored["samples"])
        if img is None:
            raise ValueError("%s: its samples image %r is missing: convert it again" % (obj.name, stored["samples"]))
        samples = store.read_samples(img, count)
    STAGE_SECONDS["read_samples"] = time.perf_counter() - t
    return pipeline.repack(md, face_r, samples, options.replace(adjust_8bit=True) if for_files else options)


def level0_texels(md, face_r, options, info):
    """meshcolors.sample_texels of the stored layout (store.texels_of: made once per conversion,
    levels and options, for the base color and every other map)."""
    mc = require()
    key = store.texels_key(info.get("hash"), info.get("topology"), face_r, options)
    return store.texels_of(pipeline.core_mesh(mc, md, allow_degenerate=True), face_r, options, key)


def pixels_at(img, texels):
    """(N, 4) float32 texels of an image at flat indices of its rows from the top (as
    sample_texels gives them), gathered from Blender's buffer (rows from the bottom) by flat
    index: no flipped copy of the whole image, and one row index per texel instead of a 2D
    fancy index on the flipped view (4096^2 scan, 22.5M samples: 2.0 -> 0.6 s)."""
    w, h = img.size[:]
    if img.channels != 4:
        raise ValueError("image %r has %d channels, not RGBA" % (img.name, img.channels))
    buf = np.empty(w * h * 4, np.float32)
    img.pixels.foreach_get(buf)
    rows = buf.reshape(-1, 4)
    if len(texels) and (int(texels.min()) < 0 or int(texels.max()) >= w * h):
        raise ValueError("image %r does not hold texel %d" % (img.name, int(texels.max())))
    it = np.int64 if 2 * w * h >= 1 << 31 else texels.dtype
    out = np.empty((len(texels), 4), np.float32)
    last = (h - 1) * w
    step = store.CHUNK
    for k in range(0, len(texels), step):  # in chunks: small temporaries (page faults were most of it)
        t = texels[k:k + step].astype(it)
        y = t // w
        t += last
        t -= 2 * w * y  # top row y is bottom row h - 1 - y, same column
        store.take_rows(rows, t, out[k:k + step])
    return out


# What export can write, and what it writes unless asked: every container on a 4096^2 scan was
# 810 MB and most of the 110 s export (issue 13); the level-0 image and the atlas are what a
# renderer and the preview use.
FILES = ("base.png", "atlas.png", "chain.exr", "chain.tif")
DEFAULT_FILES = ("base.png", "atlas.png")


def map_files(requested, data):
    """The files written for one map: as requested, except that a data map (roughness, metallic,
    normal: stored linear, read as Non-Color) gets chain.exr (linear half) in place of the 8-bit
    PNGs, which the core's writers always encode as sRGB: a Non-Color read of them would be wrong."""
    if not data:
        return list(requested)
    out = [f for f in requested if not f.endswith(".png")]
    if len(out) < len(requested) and "chain.exr" not in out:
        out.append("chain.exr")
    return out


def export_object(obj, folder, files=DEFAULT_FILES):
    """Writes the files of one converted object (names from FILES); returns their paths. Raises
    ValueError (not converted, or changed since; an unknown file name) and OSError (cannot
    write)."""
    unknown = [f for f in files if f not in FILES]
    if unknown or not files:
        raise ValueError("unknown export file %r (known: %s)" % (unknown[0] if unknown else "", ", ".join(FILES)))
    t0 = time.perf_counter()
    mct = stored_texture(obj)
    t1 = time.perf_counter()
    base = bpy.path.clean_name(obj.name)
    requested = list(files)
    # The 8-bit images once, for the PNGs and the seam figure (on the 4096^2 scan level 0 was
    # encoded three times, and a float atlas and a float copy of the 8-bit base image made).
    eight = mct.eight_bit()
    files = list(mct.write(os.path.join(folder, base), files=requested, eight_bit=eight))
    t2 = time.perf_counter()
    seam = eight.seam_error(0, "base")  # = mct.seam_error(0, "base", u8=True)
    del eight
    t3 = time.perf_counter()
    info = obj[store.PROP]
    meta = {"object": obj.name, "figures": json.loads(info.get("figures", "{}")),
            "atlas_offsets": [[int(x) for x in o] for o in mct.atlas_offsets],
            "level_sizes": [[int(x) for x in o] for o in mct.level_sizes],
            "seam_error_u8_base": seam,
            "files": [os.path.basename(f) for f in files]}
    data_maps = {m["name"] for m in json.loads(info.get("maps", "[]")) if m.get("data")}
    for name in stored_maps(obj):  # the other maps, same layout: <folder>/<object> <map>/
        sub = list(stored_texture(obj, map_name=name).write(os.path.join(folder, base + " " + bpy.path.clean_name(name)),
                                                            files=map_files(requested, name in data_maps)))
        meta.setdefault("maps", {})[name] = [os.path.relpath(f, folder) for f in sub]
        files += sub
    # where an export's time goes (read + pack again, write the files, the seam figure, the other maps)
    meta["seconds"] = dict(STAGE_SECONDS, stored_texture=t1 - t0, write=t2 - t1, seam_error=t3 - t2,
                           maps=time.perf_counter() - t3)
    p = os.path.join(folder, base + "_mct.json")
    with open(p, "w") as f:
        json.dump(meta, f, indent=1)
    return files + [p]
