"""Writing a conversion result into the blend data (main thread only).

What a converted object gets:
- image "MC <object>" (level-0 MCT, EXR packed into the .blend, linear, premultiplied), half
  float by default (Settings.half_float; 32-bit float without it), lossless PIZ/ZIP EXR
  (io/exr.py): see HALF_NOTE below. It holds a copy of every sampled mesh color, which is what
  export packs again (so files do not depend on anything kept in memory): meshcolors.sample_texels
  finds them (custom property "samples_in": "level0"; checked here, see ATLAS_NOTE). Where it
  does not hold them all (faces lowered to fit max_size) the samples are stored on their own in
  "MC <object> samples" (RGBA, one sample per texel in storage order, packed, same precision).
  The mip atlas of the viewport preview is not stored: it is made again from the samples when
  the preview first draws the object (preview.atlas_image);
- UV map "MeshColors" (level-0 UVs), corner attribute "mc_u_s" (a 3D vector (u_s, 0): a 2D
  corner attribute would be a UV map), face attributes "mc_u_d", "mc_r" and "mc_block_r" (4D
  coordinates, per-face resolution of the colors, and of the block: position in level l is
  u_s / 2^min(l, mc_block_r) + u_d);
- per material slot with a converted image: a copy of the original material, its base-color Image
  Texture switched to the MCT image, Linear interpolation, Extend, UV map "MeshColors"; the image
  nodes of its other maps (blender/maps.py) likewise to "MC <object> <map>" (data maps Non-Color,
  a tangent-space Normal Map node switched to Object Space), each map's samples in
  "MC <object> <map> samples" (custom property "maps" lists them). The slot is
  switched to an object-linked material, so the mesh's own material list (and the original
  material) are not touched; ``restore`` switches back.
- custom property "mesh_colors": hash, original material names, image names, figures.
"""
import hashlib
import json
import os
import tempfile
import time

import bpy
import numpy as np

from ..core import require
from ..io import pipeline
from ..io.exr import write_exr
from .extract import UV_NAME

PROP = "mesh_colors"


def linear_colorspace_name():
    items = bpy.types.ColorManagedInputColorspaceSettings.bl_rna.properties["name"].enum_items.keys()
    for name in ("Linear Rec.709", "Linear", "Non-Color"):
        if name in items:
            return name
    return None


# HALF_NOTE (issue 13, measured): half level 0 renders in Cycles within 1e-3 of the float
# reference at face edges (tests/blender/test_background.py, bg_render_seams.py); half samples
# change 0.06% of the 8-bit export's bytes by 1-2 codes (rounding flips; the seam is unchanged)
# and chain.exr by at most one half ulp. Packed bytes of the three images, spot at density (2.63M
# samples): 20.9 MB as 32-bit, 7.4 MB as half (PIZ both); bench/output_size.py for a 4096^2 scan.
# ATLAS_NOTE (issue 13, measured on bench/output_size.py's 4096^2 scan at density, 56.6M samples):
# the packed atlas was 309 MB of the 777 MB .blend (level 0 229 MB, samples 237 MB), and only the
# add-on's preview reads it; packing it again from the stored samples is what export does anyway.
# The samples image was another 237 MB (97 of 326 MB at auto): the same numbers as level 0's
# sample texels, which sample_texels finds again from the layout alone (store() checks that they
# give back every sample bit for bit before it leaves the samples image out). Measured, same
# scan at auto, with and without it, when sample_texels still packed index codes (load 1.4):
# .blend 99.0 MB against 195.7 MB, store 5.9 s against 2.9 s (the index pack and the check),
# export 5.8 s against 7.7 s. The core's sample_texels (layout only) now takes 0.07-0.16 s on
# this scan where the index codes took 5.8-7.4 s: store 1.69 s in all (texels 0.25, check 0.30,
# the EXR 1.14; bench/output_size.py, quiet machine).
SAMPLES_IN_LEVEL0 = True  # False: always store the samples image (tests compare both ways)


def float_image(name, array, half=False, data=False):
    """A float image from HxWx4 (row 0 top), packed into the .blend with exact texels. data:
    the texels are numbers, not colors (Non-Color, channels independent)."""
    old = bpy.data.images.get(name)
    fd, path = tempfile.mkstemp(suffix=".exr", prefix="meshcolors_")
    os.close(fd)
    try:
        write_exr(path, array, half=half)
        img = bpy.data.images.load(path, check_existing=False)
        img.pack()
    finally:
        try:
            os.remove(path)
        except OSError:
            pass
    cs = "Non-Color" if data else linear_colorspace_name()
    if cs:
        img.colorspace_settings.name = cs
    img.alpha_mode = 'CHANNEL_PACKED' if data else 'PREMUL'
    img.filepath_raw = "//" + bpy.path.clean_name(name) + ".exr"
    if old is not None:
        old.user_remap(img)
        bpy.data.images.remove(old)
    img.name = name
    return img


def image_pixels(img):
    """HxWx4 float32, row 0 top."""
    w, h = img.size[:]
    b = np.empty(w * h * img.channels, np.float32)
    img.pixels.foreach_get(b)
    return b.reshape(h, w, img.channels)[::-1]


SAMPLES_WIDTH = 4096  # texels per row of the samples image


def samples_image(name, samples, half=False):
    """The (N, 4) float32 samples as a data image: row-major from the top-left, zero padded;
    half: rounded to half float (what export then reads back, in this session as after a reload)."""
    n = len(samples)
    w = max(1, min(SAMPLES_WIDTH, n))
    h = max(1, -(-n // w))
    a = np.zeros((h * w, 4), np.float32)
    a[:n] = samples
    return float_image(name, a.reshape(h, w, 4), half=half, data=True)


def read_samples(img, count):
    """The samples stored by samples_image() (as the image holds them: half-rounded if half)."""
    px = image_pixels(img)
    if px.shape[2] != 4 or px.shape[0] * px.shape[1] < count:
        raise ValueError("image %r does not hold %d mesh color samples" % (img.name, count))
    return np.ascontiguousarray(px.reshape(-1, 4)[:count])


def _set_attr(me, name, dtype, domain, values):
    a = me.attributes.get(name)
    if a is not None and (a.data_type != dtype or a.domain != domain):
        me.attributes.remove(a)
        a = None
    if a is None:
        a = me.attributes.new(name, dtype, domain)
    field = "vector" if dtype in ('FLOAT2', 'FLOAT_VECTOR') else "value"
    a.data.foreach_set(field, np.ascontiguousarray(values).ravel())


def store_uv(me, uv):
    uvs = me.uv_layers
    active = uvs.active.name if uvs.active else None
    render = next((u.name for u in uvs if u.active_render), None)
    layer = uvs.get(UV_NAME)
    if layer is None:
        layer = uvs.new(name=UV_NAME, do_init=False)
        if layer is None:
            raise RuntimeError("cannot add another UV map (Blender allows 8)")
    layer.data.foreach_set("uv", np.ascontiguousarray(uv, np.float32).ravel())
    if active and active in uvs:
        uvs.active = uvs[active]
    if render and render in uvs:
        uvs[render].active_render = True


def converted_material(src, node_name, image, obj_name, extra=()):
    """A copy of `src` whose image node `node_name` (None: none) reads `image` and each node of
    `extra` ((node name, image, Normal Map node name or None)) its own image, all on the
    MeshColors UVs; a Normal Map node of a converted tangent-space map is set to Object Space."""
    mat = src.copy()
    mat.name = "%s MeshColors (%s)" % (src.name, obj_name)
    tree = mat.node_tree
    todo = ([(node_name, image, None)] if node_name is not None else []) + list(extra)
    uvn = tree.nodes.new("ShaderNodeUVMap")
    uvn.uv_map = UV_NAME
    uvn.name = uvn.label = "MeshColors UV"
    first = tree.nodes[todo[0][0]]
    uvn.location = (first.location.x - 220, first.location.y)
    for name, img, normal_node in todo:
        node = tree.nodes[name]
        node.image = img
        node.interpolation = 'Linear'
        node.extension = 'EXTEND'
        node.projection = 'FLAT'
        for link in list(node.inputs["Vector"].links):
            tree.links.remove(link)
        tree.links.new(uvn.outputs["UV"], node.inputs["Vector"])
        if normal_node is not None:
            tree.nodes[normal_node].space = 'OBJECT'
    mat["mesh_colors_source"] = src.name
    return mat


_texels = {}  # the last texels_of(): its key and texels


def texels_key(digest, topology, face_r, options):
    """What sample_texels' answer depends on, as stored: the conversion, the faces, the levels
    and the texture options (the corner UVs and positions do not change the layout)."""
    return (digest, topology, hashlib.blake2b(np.ascontiguousarray(face_r, np.int32).tobytes(), digest_size=16).hexdigest(),
            repr(options))


def texels_of(core_mesh, face_r, options, key):
    """meshcolors.sample_texels(core_mesh, face_r, options), remembered for one key: the
    conversion computes them to check level 0, and an export in the same session (of the base
    color and every other map) reuses them; a new session computes them again, the same (export
    depends only on what is stored: tested byte for byte after reopening)."""
    if _texels.get("key") != key:
        _texels.clear()
        t = require().sample_texels(core_mesh, face_r, options)
        _texels["texels"] = t.astype(np.int32) if len(t) and t.max() < 2 ** 31 else t  # half the memory
        _texels["key"] = key
    return _texels["texels"]


def level0_texels(result, settings, digest, topology):
    """sample_texels of a conversion's layout, or None where the core has none or
    SAMPLES_IN_LEVEL0 is off."""
    mc = require()
    if not SAMPLES_IN_LEVEL0 or not hasattr(mc, "sample_texels") or result.texture is None:
        return None
    options = stored_texture_options(settings)
    return texels_of(result.texture.mesh, result.face_r, options, texels_key(digest, topology, result.face_r, options))


def stored_texture_options(settings):
    """The TextureOptions as export reads them back from the custom property."""
    return require().TextureOptions(**json.loads(json.dumps(settings.texture.as_dict())))


CHUNK = 1 << 20  # elements per numpy step over samples: temporaries malloc reuses (no page faults)


def holds_samples(level0, samples, texels):
    """Whether the level-0 image (HxWx4, row 0 top) holds every sample, bit for bit, at texels."""
    if texels is None or len(texels) != len(samples) or not bool(np.all(texels >= 0)):
        return False
    px = level0.reshape(-1, 4)
    if len(texels) and int(texels.max()) >= len(px):
        return False
    # gathered and compared into buffers reused per chunk (the same float comparison as
    # array_equal): 4096^2 scan, 22.5M samples: 1.0-1.5 -> 0.4 s
    got = np.empty((min(CHUNK, len(samples)), 4), px.dtype)
    same = np.empty(got.shape, bool)
    for k in range(0, len(samples), CHUNK):
        t = texels[k:k + CHUNK]
        g = take_rows(px, t, got[:len(t)])
        if not np.equal(g, samples[k:k + len(t)], out=same[:len(t)]).all():
            return False
    return True


def take_rows(rows, index, out):
    """rows[index] into out, for an index known to be in range: np.take's mode='clip' writes
    into out directly (mode='raise' buffers it): 22.5M RGBA rows 0.36 -> 0.19 s CPU, fancy
    indexing 0.62 s."""
    return np.take(rows, index, axis=0, out=out, mode="clip")


def stored_samples(name, level0, samples, texels, half):
    """(samples image name or "", where the samples are: "level0" or "image"): no samples image
    when level 0 holds them all; an older one of that name is removed then."""
    if holds_samples(level0, samples, texels):
        old = bpy.data.images.get(name)  # an earlier conversion's
        if old is not None:
            bpy.data.images.remove(old)
        return "", "level0"
    smp = samples_image(name, samples, half=half)
    smp.use_fake_user = True
    return smp.name, "image"


def store_maps(obj, result, ex, settings, texels):
    """Images "MC <object> <map>" (and "MC <object> <map> samples" where level 0 does not hold
    them) of the other maps (issue 11); returns (per map the stored description, per slot
    [(node, image, normal node)])."""
    described, per_slot = [], [[] for _ in obj.material_slots]
    for m, info in zip(result.maps, ex.map_info):
        img = float_image("MC %s %s" % (obj.name, m.name), m.level0, half=settings.half_float, data=m.data)
        smp, where = stored_samples("MC %s %s samples" % (obj.name, m.name), m.level0, m.samples, texels,
                                    settings.half_float)
        described.append({"name": m.name, "image": img.name, "samples": smp, "samples_in": where,
                          "sample_count": int(len(m.samples)), "data": bool(m.data), "normal_map": m.normal_map})
        for k, node in enumerate(info["nodes"]):
            if node is not None and k < len(per_slot):
                nm = info["normal_nodes"][k] if m.normal_map == "tangent" else None
                per_slot[k].append((node, img, nm))
    return described, per_slot


STAGE_SECONDS = {}  # of the last store(): where its time goes (convert.finish reports them, not stored)


def store(obj, ex, result, digest, settings):
    """Apply a finished conversion to obj. Returns the figures dict."""
    STAGE_SECONDS.clear()
    t = time.perf_counter()
    me = obj.data
    prev = obj.get(PROP)
    prev_mats = json.loads(prev.get("converted", "[]")) if prev is not None else []
    half = settings.half_float
    img = float_image("MC %s" % obj.name, result.level0, half=half)
    STAGE_SECONDS["store_exr_seconds"] = time.perf_counter() - t
    atlas_name = "MC %s atlas" % obj.name
    for name in {atlas_name, prev.get("atlas", "") if prev is not None else ""}:
        old = bpy.data.images.get(name) if name else None
        if old is not None:  # an earlier conversion's (packed by older versions): the preview makes it again
            bpy.data.images.remove(old)
    topology = pipeline.topology_hash(ex.mesh_data.face_sizes, ex.mesh_data.corner_vertices)
    t = time.perf_counter()
    texels = level0_texels(result, settings, digest, topology)
    STAGE_SECONDS["store_texels_seconds"] = time.perf_counter() - t
    t = time.perf_counter()
    samples, samples_in = stored_samples("MC %s samples" % obj.name, result.level0, result.samples, texels, half)
    STAGE_SECONDS["store_check_seconds"] = time.perf_counter() - t
    store_uv(me, result.uv)
    us3 = np.zeros((len(result.u_s), 3), np.float32)
    us3[:, :2] = result.u_s
    _set_attr(me, "mc_u_s", 'FLOAT_VECTOR', 'CORNER', us3)
    _set_attr(me, "mc_u_d", 'FLOAT2', 'FACE', result.u_d)
    _set_attr(me, "mc_r", 'INT', 'FACE', result.face_r.astype(np.int32))
    _set_attr(me, "mc_block_r", 'INT', 'FACE', result.block_r.astype(np.int32))
    converted = []
    prev_links = json.loads(prev.get("links", "[]")) if prev is not None else []
    links = prev_links or [slot.link for slot in obj.material_slots]
    t = time.perf_counter()
    described, map_nodes = store_maps(obj, result, ex, settings, texels)
    STAGE_SECONDS["store_maps_seconds"] = time.perf_counter() - t
    for k, slot in enumerate(obj.material_slots):
        src, node = ex.materials[k], ex.slot_nodes[k]
        if src is None or (node is None and not map_nodes[k]):
            converted.append("")
            continue
        new = converted_material(src, node, img, obj.name, map_nodes[k])
        slot.link = 'OBJECT'
        slot.material = new
        converted.append(new.name)
    for name in prev_mats:  # materials of an earlier conversion no longer used
        m = bpy.data.materials.get(name)
        if m is not None and m.users == 0:
            bpy.data.materials.remove(m)
    figures = dict(result.figures)
    obj[PROP] = {
        "hash": digest,
        "originals": [m.name if m is not None else "" for m in ex.materials],
        "converted": json.dumps(converted),
        "links": json.dumps(links),
        "topology": topology,
        "image": img.name,
        "atlas": atlas_name,  # the name preview.atlas_image gives it (not stored in the .blend)
        "samples": samples,
        "samples_in": samples_in,
        "sample_count": int(len(result.samples)),
        "half_float": bool(half),
        "texture_options": json.dumps(settings.texture.as_dict()),
        "atlas_offsets": json.dumps(result.atlas_offsets),
        "level_sizes": json.dumps(result.level_sizes),
        "preview_layout": json.dumps({"offsets": result.atlas_offsets}),
        "figures": json.dumps(figures),
        "maps": json.dumps(described),
    }
    return figures


def is_current(obj, digest):
    info = obj.get(PROP)
    if info is None or info.get("hash") != digest:
        return False
    img = bpy.data.images.get(info.get("image", ""))
    if img is None or UV_NAME not in obj.data.uv_layers:
        return False
    conv = json.loads(info.get("converted", "[]"))
    for k, slot in enumerate(obj.material_slots):
        if k < len(conv) and conv[k] and (slot.material is None or slot.material.name != conv[k]):
            return False
    return True


def restore(obj):
    """Put the original materials back on obj (the converted data stays)."""
    info = obj.get(PROP)
    if info is None:
        return False
    links = json.loads(info.get("links", "[]"))
    originals = list(info.get("originals", []))
    conv = json.loads(info.get("converted", "[]"))
    for k, slot in enumerate(obj.material_slots):
        if k >= len(conv) or not conv[k]:
            continue
        if k < len(links) and links[k] == 'OBJECT':  # the original was object-linked itself
            slot.material = bpy.data.materials.get(originals[k]) if k < len(originals) else None
        else:
            slot.material = None
            slot.link = 'DATA'
    return True


def figures_of(obj):
    info = obj.get(PROP)
    if info is None:
        return None
    return json.loads(info.get("figures", "{}"))
