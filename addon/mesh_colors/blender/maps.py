"""The other image maps of a material (issue 11): every image-textured input of the Principled
BSDF besides Base Color (Alpha, Roughness, Metallic, Emission Color, Specular, Coat, Sheen, and
Normal through a Normal Map node), read into io.pipeline.MapData so they convert into the base
color's layout.

- One map per image node, not per input: a glTF metallic-roughness image feeding Roughness and
  Metallic through Separate Color is one map "Roughness+Metallic"; the node is re-pointed at the
  converted image and the nodes after it stay. An input whose image node is the base color's
  (Alpha from the base color image) needs no map of its own.
- Data inputs are not colours: the converted image is stored linear and read as Non-Color (the
  source is decoded as Blender decodes it, so the render matches whatever its colour space).
- Tangent-space normal maps: the texels are decoded with the MikkTSpace tangents of the Normal
  Map node's UV map (as Cycles does) into object-space normals, which are stored; the node is
  switched to Object Space. Object space, not re-encoding for the MeshColors UVs: mesh colors
  keep one value per edge and vertex sample, shared by the faces around it, but the MeshColors UVs
  orient each block on its own, so neighbouring faces have different tangent frames and one
  tangent-space value cannot serve both; object-space normals are frame-free. They are exact on
  the rest shape and wrong under deformation (armatures, shape keys), which the report warns about.
"""
import numpy as np

from .. import compat
from ..io.pipeline import MapData
from . import extract


# Modifiers that move vertices (object-space normals do not follow them).
DEFORMING = {"ARMATURE", "HOOK", "DISPLACE", "SMOOTH", "CORRECTIVE_SMOOTH", "LAPLACIANSMOOTH", "CAST",
             "SIMPLE_DEFORM", "WARP", "WAVE", "MESH_DEFORM", "LATTICE", "CURVE", "SHRINKWRAP", "SURFACE_DEFORM"}


class Found:
    """What feeds one Principled input of one material: the image node, and for Normal the
    Normal Map node and its space."""
    def __init__(self, image_node, normal_node=None):
        self.image_node, self.normal_node = image_node, normal_node


def input_images(bsdf, warnings, mat_name):
    """{label: Found} of the image-textured inputs of a Principled BSDF (Base Color included)."""
    out = {}
    for label, names, _ in compat.PRINCIPLED_MAPS:
        sock = compat.principled_input(bsdf, names)
        if sock is None or not sock.is_linked:
            continue
        if label == "Normal":
            src, _ = extract._source(sock)
            if src is None:
                continue
            if src.type != 'NORMAL_MAP':
                if extract.upstream_image(sock) is not None:
                    warnings.append("material %r: Normal reads %s node %r, not a Normal Map node: its image keeps "
                                    "the original UVs" % (mat_name, src.bl_idname, src.name))
                continue
            node = extract.upstream_image(src.inputs.get("Color"))
            if node is not None:
                out[label] = Found(node, src)
            continue
        node = extract.upstream_image(sock)
        if node is not None:
            out[label] = Found(node)
    return out


def _groups(per_slot):
    """Inputs that share an image node in any slot form one map (union of the inputs).
    per_slot: list (per slot) of {label: Found}. Returns [(labels, [node name or None per slot])].
    Raises extract.Skip when one map would need two different image nodes in one slot."""
    labels = [l for l, _, _ in compat.PRINCIPLED_MAPS if any(l in s for s in per_slot)]
    parent = {l: l for l in labels}

    def root(l):
        while parent[l] != l:
            l = parent[l]
        return l
    for s in per_slot:
        by_node = {}
        for l, f in s.items():
            by_node.setdefault(f.image_node.name, []).append(l)
        for ls in by_node.values():
            for l in ls[1:]:
                parent[root(l)] = root(ls[0])
    groups = {}
    for l in labels:
        groups.setdefault(root(l), []).append(l)
    out = []
    for ls in groups.values():
        nodes = []
        for k, s in enumerate(per_slot):
            names = {s[l].image_node.name for l in ls if l in s}
            if len(names) > 1:
                raise extract.Skip("material slot %d: inputs %s read the image nodes %s, which other materials "
                                   "share among these inputs (one image per map and slot is supported)"
                                   % (k, "+".join(ls), ", ".join(sorted(names))))
            nodes.append(names.pop() if names else None)
        out.append((ls, nodes))
    return out


def _images_of(me, mats, nodes, use_alpha_of):
    """(images, face-image index per slot, UV per slot): one ImageData per distinct (image, wrap,
    alpha, interpolation) among the slots' nodes; slots without a node read a constant."""
    images, index, slot_image, chains = [], {}, [], []
    for k, name in enumerate(nodes):
        if name is None:
            key = ("const",)
            chains.append(None)
        else:
            node = mats[k].node_tree.nodes[name]
            chain = extract.image_uv_chain(me, node)
            chains.append(chain)
            ext = extract.WRAP.get(node.extension, "repeat")
            wrap = tuple(w if w is not None else ext for w in chain.wrap)
            wrap = wrap[0] if wrap[0] == wrap[1] else wrap
            key = ("img", node.image.name, wrap, use_alpha_of(node),
                   extract.INTERPOLATION.get(node.interpolation, "linear"))
        if key not in index:
            index[key] = len(images)
            if key[0] == "const":
                images.append(extract.constant_image("constant", (0.0, 0.0, 0.0)))
            else:
                import bpy
                images.append(extract.read_image(bpy.data.images[key[1]], None, use_alpha=key[3], wrap=key[2],
                                                 interpolation=key[4]))
        slot_image.append(index[key])
    return images, np.array(slot_image, np.int32), chains


def _corner_uvs(me, chains, corner_slot, fallback):
    uvs = np.array(fallback, np.float32, copy=True)
    cache = {}
    for k, chain in enumerate(chains):
        if chain is None or chain.uv_map is None:
            continue
        if chain.uv_map not in cache:
            cache[chain.uv_map] = extract.uv_array(me, chain.uv_map)
        sel = corner_slot == k
        uvs[sel] = (extract.apply_matrix(cache[chain.uv_map][sel], chain.matrix) if chain.matrix is not None
                    else cache[chain.uv_map][sel])
    return uvs


def _tangent_frame(me, normal_nodes, corner_slot):
    """(tangents (C,4), normals (C,3)): per slot the MikkTSpace tangents of its Normal Map
    node's UV map (the active render UV map when the node names none)."""
    tangents = np.zeros((len(me.loops), 4), np.float32)
    cache = {}
    for k, nm in enumerate(normal_nodes):
        if nm is None:
            continue
        uv = nm.uv_map or extract.image_uv_map_default(me)
        if uv is None or uv not in me.uv_layers:
            raise extract.Skip("Normal Map node %r reads UV map %r, which does not exist" % (nm.name, nm.uv_map))
        if uv not in cache:
            try:
                cache[uv] = compat.corner_tangents(me, uv)
            except RuntimeError as exc:
                raise extract.Skip("cannot compute the tangents of UV map %r: %s" % (uv, exc))
        sel = corner_slot == k
        tangents[sel] = cache[uv][sel]
    first = next(iter(cache.values()))
    unset = ~np.any(tangents[:, :3] != 0, axis=1)   # slots without a normal map: any valid frame
    tangents[unset] = first[unset]
    return tangents, compat.corner_normals(me)


def extract_maps(obj, mats, base_nodes, mi, sizes, base_uvs, ngons):
    """(maps, per-map slot info, warnings) of an object's materials besides what Base Color's image
    node gives. mats: source material per slot; base_nodes: per slot the base color image node
    name (None); mi: (F,) slot per face; base_uvs: the base color map's corner UVs (slots without
    an image reuse them); ngons: tangents are left out while the mesh still has n-gons (the caller
    triangulates and extracts again)."""
    me = obj.data
    warnings = []
    per_slot = []
    for k, mat in enumerate(mats):
        bsdf = extract.find_principled(mat)
        found = input_images(bsdf, warnings, mat.name) if bsdf is not None else {}
        base = base_nodes[k]
        per_slot.append({l: f for l, f in found.items()
                         if l != "Base Color" and (base is None or f.image_node.name != base)})
    corner_slot = np.repeat(mi, sizes)
    maps, info = [], []
    color_labels = {l for l, _, c in compat.PRINCIPLED_MAPS if c}
    for labels, nodes in _groups(per_slot):
        slot_found = [next((s[l] for l in labels if l in s), None) for s in per_slot]
        normal_nodes = [f.normal_node if f is not None else None for f in slot_found]
        tangent = [n for n in normal_nodes if n is not None and n.space == 'TANGENT']
        if tangent and len(tangent) != len([n for n in normal_nodes if n is not None]):
            raise extract.Skip("the Normal Map nodes of the materials mix Tangent Space with other spaces "
                               "(one space per map is supported)")
        images, slot_image, chains = _images_of(me, mats, nodes, lambda n: n.outputs["Alpha"].is_linked)
        m = MapData(name="+".join(labels), corner_uvs=_corner_uvs(me, chains, corner_slot, base_uvs),
                    face_image=slot_image[mi], images=images,
                    data=not any(l in color_labels for l in labels) and not any(im.array.ndim == 3 and im.array.shape[2] == 4
                                                                              for im in images))
        if tangent:
            m.normal_map = "tangent"
            deform = sorted({d.type for d in obj.modifiers if d.type in DEFORMING and (d.show_render or d.show_viewport)})
            if deform or obj.find_armature() is not None or (me.shape_keys is not None and len(me.shape_keys.key_blocks) > 1):
                warnings.append("the normal map %r is stored in object space (Normal Map node set to Object Space): "
                                "right on the rest shape only; the deformation (%s) turns the bumps wrong"
                                % (m.name, ", ".join(deform) or "armature or shape keys"))
            if not ngons:
                m.corner_tangents, m.corner_normals = _tangent_frame(me, normal_nodes, corner_slot)
        maps.append(m)
        info.append({"name": m.name, "nodes": nodes,
                     "normal_nodes": [n.name if n is not None else None for n in normal_nodes],
                     "data": m.data, "normal_map": m.normal_map})
    return maps, info, warnings


def nodes_on_original_uvs(mat, uv_name):
    """Names of the Image Texture nodes of a material that do not read `uv_name` (the converted
    material should have none)."""
    out = []
    for n in mat.node_tree.nodes:
        if n.type != 'TEX_IMAGE':
            continue
        src, _ = extract._source(n.inputs.get("Vector"))
        if src is None or src.type != 'UVMAP' or src.uv_map != uv_name:
            out.append(n.name)
    return out
