"""Reading what a conversion needs from Blender data (main thread only).

Mesh arrays come from ``foreach_get`` straight into numpy (no per-element Python loops).
The base-color image of each material is found by walking upstream from the Principled BSDF's
"Base Color" input through any chain of nodes (reroutes, Mix, Hue/Saturation, groups are not
entered) to the first Image Texture node; the chain itself stays in the converted material.
"""
import numpy as np

from .. import compat
from ..io.pipeline import ImageData, MeshData

UV_NAME = "MeshColors"


def is_source_uv(name):
    """Whether a UV map may be read as a source: not the converter's own "MeshColors" nor any of
    its "mc_*" attributes (Blender 3.5+ lists every 2D-vector corner attribute as a UV map)."""
    return name != UV_NAME and not name.startswith("mc_")


class Skip(Exception):
    """The object cannot be converted; the message names the reason for the report."""


def _linked_from(socket):
    if not socket.is_linked:
        return None
    link = socket.links[0]
    if getattr(link, "is_muted", False) or not getattr(link, "is_valid", True):
        return None
    return link.from_node


def _output_surface_shader(tree):
    outs = [n for n in tree.nodes if n.type == 'OUTPUT_MATERIAL']
    active = [n for n in outs if getattr(n, "is_active_output", False)] or outs
    for out in active:
        surf = out.inputs.get("Surface")
        if surf is not None:
            n = _linked_from(surf)
            if n is not None:
                return n
    return None


def find_principled(mat):
    if not compat.uses_nodes(mat):
        return None
    tree = mat.node_tree
    start = _output_surface_shader(tree)
    # breadth-first from the output through shader mixes to a Principled BSDF
    seen, queue = set(), [start] if start is not None else []
    while queue:
        n = queue.pop(0)
        if n is None or n.name in seen:
            continue
        seen.add(n.name)
        if n.type == 'BSDF_PRINCIPLED':
            return n
        for s in n.inputs:
            m = _linked_from(s)
            if m is not None:
                queue.append(m)
    for n in tree.nodes:  # no output wired: any Principled
        if n.type == 'BSDF_PRINCIPLED':
            return n
    return None


def find_base_color_image(mat):
    """(principled, image_node) for a material; image_node None when none feeds Base Color."""
    bsdf = find_principled(mat)
    if bsdf is None:
        return None, None
    sock = bsdf.inputs.get("Base Color")
    seen, queue = set(), []
    n = _linked_from(sock) if sock is not None else None
    if n is not None:
        queue.append(n)
    while queue:
        n = queue.pop(0)
        if n.name in seen:
            continue
        seen.add(n.name)
        if n.type == 'TEX_IMAGE' and n.image is not None:
            return bsdf, n
        for s in n.inputs:
            if s.type in ('RGBA', 'VECTOR', 'VALUE') and s.name not in ("Vector",):
                m = _linked_from(s)
                if m is not None:
                    queue.append(m)
    return bsdf, None


def image_uv_map(mesh, node):
    """Name of the UV map an Image Texture node reads, or raise Skip for unsupported mappings."""
    vec = node.inputs.get("Vector")
    src = _linked_from(vec) if vec is not None else None
    while src is not None and src.type == 'REROUTE':
        src = _linked_from(src.inputs[0])
    if src is None:
        return image_uv_map_default(mesh)
    if src.type == 'UVMAP':
        name = src.uv_map
        if not name:
            return image_uv_map_default(mesh)
        if name not in mesh.uv_layers:
            raise Skip("UV map %r used by image node %r does not exist" % (name, node.name))
        if not is_source_uv(name):
            raise Skip("image node %r reads UV map %r, which the converter itself wrote; point its UV Map "
                       "node at the model's own UVs" % (node.name, name))
        return name
    if src.type == 'TEX_COORD':
        return image_uv_map_default(mesh)
    raise Skip("image node %r reads coordinates from a %s node (only UV maps are supported)"
               % (node.name, src.bl_idname))


def image_uv_map_default(mesh):
    """The active render UV map, else the first one; never MeshColors or mc_* (is_source_uv)."""
    for uv in mesh.uv_layers:
        if uv.active_render and is_source_uv(uv.name):
            return uv.name
    others = [uv.name for uv in mesh.uv_layers if is_source_uv(uv.name)]
    return others[0] if others else None


def _colorspace(img):
    """'linear' or 'srgb' for the core: is_data first (4.0 renamed the colour spaces), then the
    name (compat.is_data_colorspace); float images are linear."""
    if img.is_float or compat.is_data_colorspace(img):
        return "linear"
    return "srgb"


WRAP = {"REPEAT": "repeat", "EXTEND": "clamp", "CLIP": "clamp", "MIRROR": "mirror"}


def read_image(img, node=None, use_alpha=False):
    """ImageData from a bpy image (pixels via foreach_get, flipped so row 0 is the top)."""
    if img.source not in ('FILE', 'GENERATED'):
        raise Skip("image %r is a %s (only single images are supported)" % (img.name, img.source))
    w, h = img.size[:]
    if w == 0 or h == 0 or not img.has_data and len(img.pixels) == 0:
        path = img.filepath_from_user() if img.filepath else "(no file)"
        raise Skip("image %r could not be loaded (missing or unreadable file: %s)" % (img.name, path))
    n = w * h * img.channels
    buf = np.empty(n, np.float32)
    img.pixels.foreach_get(buf)
    a = buf.reshape(h, w, img.channels)[::-1]
    if not use_alpha and a.shape[2] == 4:
        a = a[:, :, :3]
    cs = _colorspace(img)
    if not img.is_float:
        a = np.round(np.clip(a, 0.0, 1.0) * 255.0).astype(np.uint8)
    a = np.ascontiguousarray(a)
    wrap = WRAP.get(node.extension, "repeat") if node is not None else "repeat"
    return ImageData(name=img.name, array=a, colorspace=cs, wrap=wrap)


def constant_image(name, rgba):
    a = np.asarray(rgba, np.float32)[:3].reshape(1, 1, 3)
    return ImageData(name=name, array=np.ascontiguousarray(a), colorspace="linear", wrap="repeat")


def source_materials(obj):
    """The materials to read from: the originals remembered by an earlier conversion, else the
    object's current ones."""
    info = obj.get("mesh_colors")
    originals = list(info.get("originals", [])) if info is not None else []
    out = []
    for k, slot in enumerate(obj.material_slots):
        mat = None
        if k < len(originals) and originals[k]:
            import bpy
            mat = bpy.data.materials.get(originals[k])
        if mat is None:
            mat = slot.material
        out.append(mat)
    return out


class Extracted:
    def __init__(self):
        self.mesh_data = None
        self.images = []
        self.slot_nodes = []       # per slot: image node name converted (or None)
        self.materials = []        # per slot: source material
        self.uv_maps = []          # per slot: UV map name
        self.warnings = []


def extract(obj):
    """Extracted data of a mesh object, or raise Skip with the reason."""
    if obj.type != 'MESH':
        raise Skip("not a mesh")
    me = obj.data
    if obj.library is not None or me.library is not None:
        raise Skip("linked from a library (make it local first)")
    if len(me.polygons) == 0:
        raise Skip("mesh has no faces")
    if not [uv for uv in me.uv_layers if is_source_uv(uv.name)]:
        raise Skip("mesh has no UV map")
    ex = Extracted()
    mats = source_materials(obj)
    if not mats:
        raise Skip("no material (needs a Principled BSDF with an image texture on Base Color)")
    image_index = {}
    slot_image = []
    for k, mat in enumerate(mats):
        bsdf, node = find_base_color_image(mat)
        ex.materials.append(mat)
        if node is None:
            ex.slot_nodes.append(None)
            ex.uv_maps.append(image_uv_map_default(me))
            if bsdf is not None:
                col = bsdf.inputs["Base Color"].default_value[:]
            elif mat is not None:
                col = mat.diffuse_color[:]
            else:
                col = (0.8, 0.8, 0.8, 1.0)
            slot_image.append(("const", tuple(round(c, 6) for c in col)))
            continue
        ex.slot_nodes.append(node.name)
        ex.uv_maps.append(image_uv_map(me, node))
        alpha_used = bsdf.inputs.get("Alpha") is not None and bsdf.inputs["Alpha"].is_linked
        slot_image.append(("img", node.image.name, node.extension, alpha_used))
    if all(n is None for n in ex.slot_nodes):
        raise Skip("no material has an image texture feeding Principled BSDF Base Color")
    for key in slot_image:
        if key in image_index:
            continue
        if key[0] == "const":
            image_index[key] = len(ex.images)
            ex.images.append(constant_image("constant", key[1]))
        else:
            import bpy
            img = bpy.data.images[key[1]]

            class _N:
                extension = key[2]
            image_index[key] = len(ex.images)
            ex.images.append(read_image(img, _N, use_alpha=key[3]))
    slot_to_image = np.array([image_index[k] for k in slot_image], np.int32)

    nv, nf, nc = len(me.vertices), len(me.polygons), len(me.loops)
    pos = np.empty(nv * 3, np.float32)
    me.vertices.foreach_get("co", pos)
    sizes = np.empty(nf, np.int32)
    me.polygons.foreach_get("loop_total", sizes)
    starts = np.empty(nf, np.int32)
    me.polygons.foreach_get("loop_start", starts)
    if np.any(starts != np.concatenate([[0], np.cumsum(sizes)[:-1]])):
        raise Skip("face corners are not stored in order (unusual mesh); apply a Sort/Recalculate first")
    cv = np.empty(nc, np.int32)
    me.loops.foreach_get("vertex_index", cv)
    mi = np.empty(nf, np.int32)
    me.polygons.foreach_get("material_index", mi)
    mi = np.clip(mi, 0, len(mats) - 1)
    corner_slot = np.repeat(mi, sizes)
    uvs = np.zeros((nc, 2), np.float32)
    cache = {}
    for k, name in enumerate(ex.uv_maps):
        if name is None:
            continue
        if name not in cache:
            b = np.empty(nc * 2, np.float32)
            me.uv_layers[name].data.foreach_get("uv", b)
            cache[name] = b.reshape(nc, 2)
        sel = corner_slot == k
        uvs[sel] = cache[name][sel]
    ngons = int(np.count_nonzero(sizes > 4))
    if ngons:
        raise Skip("%d n-gon(s) (faces with more than 4 sides): triangulate them first "
                   "(Face > Triangulate Faces)" % ngons)
    if obj.modifiers:
        kinds = sorted({m.type for m in obj.modifiers if (m.show_render or m.show_viewport)
                        and not compat.is_harmless_modifier(m)})
        topo = [k for k in kinds if k not in ("ARMATURE", "HOOK", "DISPLACE", "SMOOTH", "CORRECTIVE_SMOOTH",
                                              "LAPLACIANSMOOTH", "CAST", "SIMPLE_DEFORM", "WARP", "WAVE",
                                              "MESH_DEFORM", "LATTICE", "CURVE", "SHRINKWRAP", "SURFACE_DEFORM",
                                              "TRIANGULATE")]
        if topo:
            ex.warnings.append("%s: converted the base mesh; modifier(s) %s change topology and interpolate "
                               "the MeshColors UVs, which smears and breaks the result (apply them first)"
                               % (obj.name, ", ".join(topo)))
        elif kinds:
            ex.warnings.append("%s: converted the base mesh; deform modifiers (%s) keep it valid"
                               % (obj.name, ", ".join(kinds)))
    ex.mesh_data = MeshData(name=obj.name, positions=pos.reshape(nv, 3), face_sizes=sizes,
                            corner_vertices=cv, corner_uvs=uvs, face_image=slot_to_image[mi])
    return ex
