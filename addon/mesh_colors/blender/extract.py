"""Reading what a conversion needs from Blender data (main thread only).

Mesh arrays come from ``foreach_get`` straight into numpy (no per-element Python loops).
The base-color image of each material is found by walking upstream from the Principled BSDF's
"Base Color" input through any chain of nodes (reroutes, Mix, Hue/Saturation, groups are not
entered) to the first Image Texture node; the chain itself stays in the converted material.
The other inputs' images (roughness, normal, ...) the same way, in maps.py.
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


def upstream_image(socket):
    """The first Image Texture node (with an image) upstream of an input socket, breadth-first
    through any chain of nodes (reroutes, Mix, Hue/Saturation, Separate Color, ...; groups are
    not entered; coordinate inputs named "Vector" are not followed), or None."""
    seen, queue = set(), []
    n = _linked_from(socket) if socket is not None else None
    if n is not None:
        queue.append(n)
    while queue:
        n = queue.pop(0)
        if n.name in seen:
            continue
        seen.add(n.name)
        if n.type == 'TEX_IMAGE' and n.image is not None:
            return n
        for s in n.inputs:
            if s.type in ('RGBA', 'VECTOR', 'VALUE') and s.name not in ("Vector",):
                m = _linked_from(s)
                if m is not None:
                    queue.append(m)
    return None


def find_base_color_image(mat):
    """(principled, image_node) for a material; image_node None when none feeds Base Color."""
    bsdf = find_principled(mat)
    if bsdf is None:
        return None, None
    return bsdf, upstream_image(bsdf.inputs.get("Base Color"))


def _source(socket):
    """(node, output socket) feeding an input socket, through reroutes and muted nodes (their
    internal pass-through links), or (None, None)."""
    if socket is None or not socket.is_linked:
        return None, None
    link = socket.links[0]
    if getattr(link, "is_muted", False) or not getattr(link, "is_valid", True):
        return None, None
    node, out = link.from_node, link.from_socket
    for _ in range(256):  # bounded: a node tree has no cycles, but stay safe
        if node.type == 'REROUTE':
            nxt = node.inputs[0]
        elif getattr(node, "mute", False):
            nxt = next((l.from_socket for l in node.internal_links if l.to_socket == out), None)
        else:
            return node, out
        if nxt is None:
            return None, None
        if not nxt.is_linked:
            return None, None
        link = nxt.links[0]
        if getattr(link, "is_muted", False):
            return None, None
        node, out = link.from_node, link.from_socket
    return None, None


def _animated(node, inputs):
    """Name of the first of `inputs` (sockets of node) that is driven or keyframed, else None."""
    tree = node.id_data
    ad = getattr(tree, "animation_data", None)
    if ad is None:
        return None
    curves = list(ad.drivers) + (list(ad.action.fcurves) if ad.action is not None else [])
    for sock in inputs:
        path = sock.path_from_id()
        if any(fc.data_path.startswith(path) for fc in curves):
            return sock.name
    return None


def _constant_inputs(node, socks, what):
    for sock in socks:
        if sock.is_linked:
            raise Skip("%s reads %s node %r whose %r input is fed by another node (only constant "
                       "values are supported)" % (what, node.bl_idname, node.name, sock.name))
    driven = _animated(node, socks)
    if driven is not None:
        raise Skip("%s reads %s node %r whose %r input is driven or animated (only constant values "
                   "are supported)" % (what, node.bl_idname, node.name, driven))


def mapping_matrix(node, what):
    """4x4 affine matrix of a Mapping node acting on (u, v, 0, 1) (Cycles' svm_mapping)."""
    from mathutils import Euler, Matrix
    _constant_inputs(node, [node.inputs[n] for n in ("Location", "Rotation", "Scale") if n in node.inputs], what)
    kind = node.vector_type
    loc = np.array(node.inputs["Location"].default_value[:], np.float64) if "Location" in node.inputs else np.zeros(3)
    rot = np.array(Euler(node.inputs["Rotation"].default_value[:], 'XYZ').to_matrix(), np.float64)
    scale = np.array(node.inputs["Scale"].default_value[:], np.float64)
    m = np.eye(4)
    if kind == 'POINT':      # R (S p) + L
        m[:3, :3] = rot @ np.diag(scale)
        m[:3, 3] = loc
    elif kind == 'VECTOR':   # R (S p)
        m[:3, :3] = rot @ np.diag(scale)
    elif kind == 'TEXTURE':  # R^T (p - L) / S, safe_divide: 0 where S is 0
        inv = np.array([1.0 / x if x != 0 else 0.0 for x in scale])
        m[:3, :3] = np.diag(inv) @ rot.T
        m[:3, 3] = -(np.diag(inv) @ rot.T @ loc)
    else:
        raise Skip("%s reads Mapping node %r of type %s (normalised: not an affine map of the UVs; "
                   "Point, Texture and Vector are supported)" % (what, node.name, kind))
    return m


def _axis_wrap(socket, axis, what):
    """(separate_node, wrap or None) of one input of the glTF importer's Combine XYZ: a Math Wrap
    (0..1: repeat), Ping-Pong (scale 1: mirror) or Clamp (0..1: clamp) node, or nothing (the
    image's extension), fed by the matching output of a Separate XYZ."""
    node, out = _source(socket)
    mode = None
    if node is not None and node.type == 'MATH':
        op = node.operation
        _constant_inputs(node, list(node.inputs[1:3]), what)
        if op == 'WRAP' and sorted([node.inputs[1].default_value, node.inputs[2].default_value]) == [0.0, 1.0]:
            mode = "repeat"
        elif op == 'PINGPONG' and node.inputs[1].default_value == 1.0:
            mode = "mirror"
        else:
            raise Skip("%s reads Math node %r (%s) on its %s coordinate (only Wrap 0..1 and Ping-Pong 1, "
                       "the glTF importer's wrap emulation, are supported)" % (what, node.name, op, "UV"[axis]))
        if node.use_clamp:
            raise Skip("%s reads Math node %r with Clamp on (not a wrap mode)" % (what, node.name))
        node, out = _source(node.inputs[0])
    elif node is not None and node.type == 'CLAMP':
        _constant_inputs(node, [node.inputs["Min"], node.inputs["Max"]], what)
        if node.inputs["Min"].default_value != 0.0 or node.inputs["Max"].default_value != 1.0:
            raise Skip("%s reads Clamp node %r with a range other than 0..1" % (what, node.name))
        mode = "clamp"
        node, out = _source(node.inputs["Value"])
    if node is None or node.type != 'SEPXYZ' or out.name != "XYZ"[axis]:
        raise Skip("%s reads a Combine XYZ whose %s input is not the %s output of a Separate XYZ "
                   "(%s)" % (what, "XY"[axis], "XY"[axis], "nothing" if node is None else "node %r" % node.name))
    return node, mode


class UVChain:
    """What an Image Texture's Vector input does to the UVs: the UV map, an affine matrix (or
    None) and the per-axis wrap emulated by nodes (None: the image's extension)."""
    def __init__(self, uv_map, matrix=None, wrap=(None, None)):
        self.uv_map, self.matrix, self.wrap = uv_map, matrix, tuple(wrap)

    def key(self):
        m = None if self.matrix is None else tuple(round(float(x), 9) for x in self.matrix.ravel())
        return (self.uv_map, m, self.wrap)


def image_uv_chain(mesh, node):
    """UVChain of an Image Texture node, or raise Skip naming the node that is not understood.
    Understood: UV Map and Texture Coordinate (UV output) nodes, Mapping nodes (Point, Texture,
    Vector; constant inputs), and the glTF importer's wrap emulation (Separate XYZ -> Math
    Wrap / Ping-Pong or nothing -> Combine XYZ) after the mappings."""
    what = "image node %r" % node.name
    matrix = np.eye(4)
    after = False   # a Mapping between the wrap emulation and the image
    wrap = [None, None]
    emulated = False
    src, out = _source(node.inputs.get("Vector"))
    for _ in range(64):
        if src is None:
            uv = image_uv_map_default(mesh)
            break
        if src.type == 'UVMAP':
            uv = src.uv_map or image_uv_map_default(mesh)
            if src.uv_map and src.uv_map not in mesh.uv_layers:
                raise Skip("UV map %r used by image node %r does not exist" % (src.uv_map, node.name))
            if src.uv_map and not is_source_uv(src.uv_map):
                raise Skip("image node %r reads UV map %r, which the converter itself wrote; point its UV Map "
                           "node at the model's own UVs" % (node.name, src.uv_map))
            break
        if src.type == 'TEX_COORD':
            if out.name != "UV":
                raise Skip("%s reads the %r output of Texture Coordinate node %r (procedural "
                           "coordinates; only UV is supported)" % (what, out.name, src.name))
            uv = image_uv_map_default(mesh)
            break
        if src.type == 'MAPPING':
            matrix = matrix @ mapping_matrix(src, what)
            after = True
            src, out = _source(src.inputs["Vector"])
            continue
        if src.type == 'COMBXYZ' and not emulated:
            seps = [_axis_wrap(src.inputs[a], a, what) for a in (0, 1)]
            if seps[0][0] != seps[1][0]:
                raise Skip("%s reads a Combine XYZ %r fed by two different Separate XYZ nodes" % (what, src.name))
            wrap = [seps[0][1], seps[1][1]]
            if after and any(w is not None for w in wrap):
                raise Skip("%s: Mapping node between the wrap emulation (Combine XYZ %r) and the image "
                           "(the wrap would not act on the final UVs)" % (what, src.name))
            emulated = True
            src, out = _source(seps[0][0].inputs[0])
            continue
        raise Skip("%s reads coordinates from %s node %r (supported: UV Map, Mapping, and the glTF "
                   "wrap emulation Separate XYZ -> Math Wrap/Ping-Pong -> Combine XYZ)"
                   % (what, src.bl_idname, src.name))
    else:
        raise Skip("%s: coordinate chain too long" % what)
    ident = np.allclose(matrix, np.eye(4), rtol=0, atol=0)
    return UVChain(uv, None if ident else matrix, wrap)


def image_uv_map(mesh, node):
    """Name of the UV map an Image Texture node reads, or raise Skip for unsupported mappings."""
    return image_uv_chain(mesh, node).uv_map


def apply_matrix(uvs, matrix):
    """Corner UVs (C,2) through a 4x4 affine matrix acting on (u, v, 0, 1); exact, since an
    affine map commutes with the linear interpolation of UVs inside a face."""
    m = np.asarray(matrix, np.float64)
    u = uvs.astype(np.float64)
    out = u @ m[:2, :2].T + m[:2, 3]
    return out.astype(np.float32)


def image_uv_map_default(mesh):
    """The active render UV map, else the first one; never MeshColors or mc_* (is_source_uv)."""
    for uv in mesh.uv_layers:
        if uv.active_render and is_source_uv(uv.name):
            return uv.name
    others = [uv.name for uv in mesh.uv_layers if is_source_uv(uv.name)]
    return others[0] if others else None


def mesh_arrays(me):
    """(positions (V,3) float32, face_sizes (F,) int32, corner_vertices (C,) int32) of a mesh."""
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
    return pos.reshape(nv, 3), sizes, cv


def uv_array(me, name):
    """(C, 2) float32 corner UVs of one UV map."""
    b = np.empty(len(me.loops) * 2, np.float32)
    me.uv_layers[name].data.foreach_get("uv", b)
    return b.reshape(-1, 2)


def _colorspace(img):
    """'linear' or 'srgb' for the core: is_data first (4.0 renamed the colour spaces), then the
    name (compat.is_data_colorspace); float images are linear."""
    if img.is_float or compat.is_data_colorspace(img):
        return "linear"
    return "srgb"


WRAP = {"REPEAT": "repeat", "EXTEND": "clamp", "CLIP": "clip", "MIRROR": "mirror"}
# Cycles: Smart is Cubic (kernel image lookup); Closest for pixel art.
INTERPOLATION = {"Linear": "linear", "Closest": "closest", "Cubic": "cubic", "Smart": "cubic"}


def read_image(img, node=None, use_alpha=False, wrap=None, interpolation=None):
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
    if not img.is_float:
        # the 8-bit codes back, in place (the same float32 operations as round(clip(a) * 255),
        # without a full-size temporary per step: 4096^2 RGBA 0.8-1.1 -> 0.4 s CPU)
        np.clip(buf, 0.0, 1.0, out=buf)
        buf *= np.float32(255.0)
        np.rint(buf, out=buf)
    a = buf.reshape(h, w, img.channels)[::-1]
    if not use_alpha and a.shape[2] == 4:
        a = a[:, :, :3]
    cs = _colorspace(img)
    a = np.ascontiguousarray(a, dtype=None if img.is_float else np.uint8)
    if wrap is None:
        wrap = WRAP.get(node.extension, "repeat") if node is not None else "repeat"
    if interpolation is None:
        interpolation = INTERPOLATION.get(getattr(node, "interpolation", "Linear"), "linear")
    # Cycles filters 8-bit sRGB images in their codes and float images in linear light.
    filter_space = "encoded" if (not img.is_float and cs == "srgb") else "linear"
    return ImageData(name=img.name, array=a, colorspace=cs, wrap=wrap, interpolation=interpolation,
                     filter_space=filter_space)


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
        self.uv_matrices = []      # per slot: 4x4 affine matrix of Mapping nodes (or None)
        self.warnings = []
        self.ngons = 0             # faces with more than 4 sides
        self.maps = []             # io.pipeline.MapData of the other inputs' images (blender/maps.py)
        self.map_info = []         # per map: {"name", "nodes" per slot, "normal_nodes", "data", "normal_map"}


def count_ngons(me):
    sizes = np.empty(len(me.polygons), np.int32)
    me.polygons.foreach_get("loop_total", sizes)
    return int(np.count_nonzero(sizes > 4))


def extract(obj, allow_ngons=False):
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
            ex.uv_matrices.append(None)
            if bsdf is not None:
                col = bsdf.inputs["Base Color"].default_value[:]
            elif mat is not None:
                col = mat.diffuse_color[:]
            else:
                col = (0.8, 0.8, 0.8, 1.0)
            slot_image.append(("const", tuple(round(c, 6) for c in col)))
            continue
        ex.slot_nodes.append(node.name)
        chain = image_uv_chain(me, node)
        ex.uv_maps.append(chain.uv_map)
        ex.uv_matrices.append(chain.matrix)
        alpha_used = bsdf.inputs.get("Alpha") is not None and bsdf.inputs["Alpha"].is_linked
        ext = WRAP.get(node.extension, "repeat")
        wrap = tuple(w if w is not None else ext for w in chain.wrap)
        wrap = wrap[0] if wrap[0] == wrap[1] else wrap
        interp = INTERPOLATION.get(node.interpolation, "linear")
        slot_image.append(("img", node.image.name, wrap, alpha_used, interp))
    for key in slot_image:
        if key in image_index:
            continue
        if key[0] == "const":
            image_index[key] = len(ex.images)
            ex.images.append(constant_image("constant", key[1]))
        else:
            import bpy
            img = bpy.data.images[key[1]]
            image_index[key] = len(ex.images)
            ex.images.append(read_image(img, None, use_alpha=key[3], wrap=key[2], interpolation=key[4]))
    slot_to_image = np.array([image_index[k] for k in slot_image], np.int32)

    pos, sizes, cv = mesh_arrays(me)
    nf, nc = len(sizes), len(cv)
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
            cache[name] = uv_array(me, name)
        sel = corner_slot == k
        if ex.uv_matrices[k] is not None:
            uvs[sel] = apply_matrix(cache[name][sel], ex.uv_matrices[k])
        else:
            uvs[sel] = cache[name][sel]
    ngons = int(np.count_nonzero(sizes > 4))
    ex.ngons = ngons
    from . import maps  # the other inputs' images (issue 11)
    ex.maps, ex.map_info, notes = maps.extract_maps(obj, mats, ex.slot_nodes, mi, sizes, uvs, ngons)
    ex.warnings += ["%s: %s" % (obj.name, n) for n in notes]
    if all(n is None for n in ex.slot_nodes) and not ex.maps:
        raise Skip("no material has an image texture feeding a Principled BSDF input (Base Color, Roughness, "
                   "Normal, ...)")
    if ngons and not allow_ngons:
        raise Skip("%d n-gon(s) (faces with more than 4 sides) and n-gon triangulation is off: "
                   "turn on \"Triangulate n-gons\" or triangulate them first (Face > Triangulate Faces)" % ngons)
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
    ex.mesh_data = MeshData(name=obj.name, positions=pos, face_sizes=sizes,
                            corner_vertices=cv, corner_uvs=uvs, face_image=slot_to_image[mi])
    return ex
