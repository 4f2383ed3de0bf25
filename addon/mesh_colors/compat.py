"""Blender API differences between 3.4 and 5.x, each behind a version or feature check.

- 5.0 deprecates ``Material.use_nodes`` / ``World.use_nodes`` (node trees always used):
  ``ensure_nodes`` / ``uses_nodes`` touch it only before 5.0.
- 5.0 adds ``ImageFormatSettings.media_type`` (IMAGE, MULTI_LAYER_IMAGE, VIDEO); with a scene set
  to video or multilayer output, assigning ``file_format = 'PNG'`` alone fails: ``set_still_format``
  sets media_type first; ``save_image_settings`` / ``restore_image_settings`` put them back.
- 4.0 renamed colour spaces (Linear -> Linear Rec.709, ...); ``is_data_colorspace`` asks
  ``colorspace_settings.is_data`` first, names only as a fallback.
- 3.4/3.5's glTF importer uses numpy aliases removed in numpy 1.24: ``numpy_aliases_for_old_gltf``
  restores them there only (never on 3.6+, where it would patch numpy for every add-on).
- 4.1 removed mesh auto smooth: old files and "Shade Auto Smooth" add a "Smooth by Angle"
  geometry-nodes modifier that only marks sharp edges: ``is_harmless_modifier``.
- 4.0 renamed Principled BSDF inputs (Emission -> Emission Color, Specular -> Specular IOR Level,
  Clearcoat -> Coat Weight, Sheen -> Sheen Weight): ``PRINCIPLED_MAPS`` / ``principled_input``.
- 4.1 removed ``Mesh.calc_normals_split`` (corner normals are always there, ``Mesh.corner_normals``):
  ``corner_normals`` and ``corner_tangents`` read either way.
"""
import bpy

V = bpy.app.version
NODES_ALWAYS = V >= (5, 0, 0)


def ensure_nodes(idblock):
    """Give a material/world a node tree (use_nodes before 5.0; always there from 5.0)."""
    if not NODES_ALWAYS and not idblock.use_nodes:
        idblock.use_nodes = True
    return idblock.node_tree


def uses_nodes(idblock):
    if idblock is None or idblock.node_tree is None:
        return False
    return True if NODES_ALWAYS else bool(idblock.use_nodes)


IMAGE_SETTINGS = ("media_type", "file_format", "color_mode", "color_depth", "compression", "exr_codec")


def save_image_settings(s):
    return [(k, getattr(s, k)) for k in IMAGE_SETTINGS if hasattr(s, k)]


def restore_image_settings(s, saved):
    for k, v in saved:  # media_type first: it decides which file formats are valid
        try:
            setattr(s, k, v)
        except (TypeError, ValueError, AttributeError):
            pass


def set_still_format(s, file_format='PNG', color_mode='RGBA', color_depth='8'):
    if hasattr(s, "media_type"):
        s.media_type = 'IMAGE'
    s.file_format = file_format
    s.color_mode = color_mode
    s.color_depth = color_depth


LINEAR_NAMES = ("non-color", "raw", "linear", "generic data", "acescg", "aces2065", "xyz", "scene_linear")


def is_data_colorspace(img):
    """True when the image's texels are not display colours (linear or data)."""
    cs = img.colorspace_settings
    if getattr(cs, "is_data", False):
        return True
    name = (cs.name or "").lower()
    if "srgb" in name or "display" in name or "filmic" in name or "agx" in name:
        return False
    return any(k in name for k in LINEAR_NAMES)


def numpy_aliases_for_old_gltf():
    """np.bool, np.int, ... for Blender < 3.6's glTF importer on numpy >= 1.24; nothing on 3.6+."""
    if V >= (3, 6, 0):
        return False
    import numpy as np
    for name, typ in (("bool", bool), ("int", int), ("float", float), ("object", object), ("str", str)):
        if name not in np.__dict__:
            setattr(np, name, typ)
    return True


SMOOTH_GROUPS = ("Smooth by Angle", "Auto Smooth")  # 4.1+ essentials asset; versioned old files


def is_harmless_modifier(m):
    """Modifiers that leave the base mesh's faces and corners as they are."""
    if m.type == 'NODES':
        g = m.node_group
        return g is not None and any(g.name == n or g.name.startswith(n + ".") for n in SMOOTH_GROUPS)
    return False


# (label, socket names newest first, colour input): the Principled BSDF inputs whose images are
# converted (issue 11). Colour inputs keep the image's colour space; the others are data.
PRINCIPLED_MAPS = (
    ("Base Color", ("Base Color",), True),
    ("Alpha", ("Alpha",), False),
    ("Roughness", ("Roughness",), False),
    ("Metallic", ("Metallic",), False),
    ("Emission Color", ("Emission Color", "Emission"), True),
    ("Specular", ("Specular IOR Level", "Specular"), False),
    ("Coat", ("Coat Weight", "Clearcoat"), False),
    ("Sheen", ("Sheen Weight", "Sheen"), False),
    ("Normal", ("Normal",), False),
)


def principled_input(bsdf, names):
    """The first input socket of a Principled BSDF named one of `names` (an input socket,
    never an output of the same name), or None."""
    for n in names:
        s = bsdf.inputs.get(n)
        if s is not None:
            return s
    return None


def corner_normals(me):
    """(C, 3) float32 corner ("split") normals as Cycles shades with them."""
    import numpy as np
    out = np.empty(len(me.loops) * 3, np.float32)
    if hasattr(me, "corner_normals"):  # 4.1+
        me.corner_normals.foreach_get("vector", out)
    else:
        me.calc_normals_split()
        me.loops.foreach_get("normal", out)
    return out.reshape(-1, 3)


def corner_tangents(me, uv_map):
    """(C, 4) float32 MikkTSpace tangents of one UV map (xyz, bitangent sign), as Cycles computes
    them for a tangent-space Normal Map node. Raises RuntimeError for n-gons (calc_tangents
    takes triangles and quads only)."""
    import numpy as np
    me.calc_tangents(uvmap=uv_map)
    try:
        t = np.empty(len(me.loops) * 3, np.float32)
        me.loops.foreach_get("tangent", t)
        sign = np.empty(len(me.loops), np.float32)
        me.loops.foreach_get("bitangent_sign", sign)
    finally:
        me.free_tangents()
    return np.ascontiguousarray(np.concatenate([t.reshape(-1, 3), sign[:, None]], axis=1))
