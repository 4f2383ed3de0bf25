"""Issue 11: a whole PBR material converts. A smooth UV sphere whose Principled BSDF reads five
generated images: base color, roughness, metallic (Non-Color), a tangent-space normal map (a
bump pattern: the gradient of a height field in UV space, so it lives in the tangent frame the
mesh's own MikkTSpace tangents span) and emission. Written as .glb (Blender's glTF exporter: it
merges roughness and metallic into one metallicRoughness image) for the command-line test, then
converted, rendered original vs converted under a raking light, and original vs the same
material with a flat normal map (the bumps must show).
ARGS: OUT.json WORKDIR"""
import json
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import _prelude  # noqa: E402
from _prelude import ARGS, RESULT, bpy, np, run  # noqa: E402

import mesh_colors  # noqa: E402
from mesh_colors.blender import export, maps, render, store  # noqa: E402

WORK = ARGS[1]
RENDER = dict(size=96, samples=8, cameras=2, **render.RAKING)
N = 128  # texels per image side


def save_png(name, rgb, data):
    return _prelude.save_png(WORK, name, rgb, data)


def grid():
    y, x = np.mgrid[0:N, 0:N]
    return (x + 0.5) / N, 1.0 - (y + 0.5) / N  # u, v of each texel (row 0 = top = v near 1)


def textures():
    u, v = grid()
    base = np.dstack([0.5 + 0.35 * np.sin(2 * math.pi * (2 * u)), 0.5 + 0.3 * np.cos(2 * math.pi * (u + 2 * v)),
                      0.45 + 0.3 * np.sin(2 * math.pi * 3 * v)])
    rough = 0.45 + 0.3 * np.sin(2 * math.pi * (3 * u + v))
    metal = 0.5 + 0.45 * np.cos(2 * math.pi * 2 * v) * np.sin(2 * math.pi * u)
    emit = np.dstack([0.3 + 0.3 * np.sin(2 * math.pi * 4 * u) ** 2, 0.1 * np.ones_like(u), 0.2 * np.ones_like(u)])
    # height h = sin(2 pi 8 u) sin(2 pi 5 v) / (2 pi 8); tangent-space normal (-dh/du, -dh/dv, 1)
    # with the strength a: bumps the raking light shows.
    a = 0.35
    fu, fv = 8, 5
    dhdu = np.cos(2 * math.pi * fu * u) * np.sin(2 * math.pi * fv * v)
    dhdv = (fv / fu) * np.sin(2 * math.pi * fu * u) * np.cos(2 * math.pi * fv * v)
    n = np.dstack([-a * dhdu, -a * dhdv, np.ones_like(u)])
    n /= np.linalg.norm(n, axis=2, keepdims=True)
    return {"base": (base, False), "rough": (np.dstack([rough] * 3), True), "metal": (np.dstack([metal] * 3), True),
            "normal": (0.5 * n + 0.5, True), "emit": (emit, False)}


def principled_socket(bsdf, *names):
    return next(bsdf.inputs[n] for n in names if n in bsdf.inputs)


def pbr_material(name, images):
    mat = bpy.data.materials.new(name)
    mat.use_nodes = True
    tree = mat.node_tree
    bsdf = next(n for n in tree.nodes if n.type == 'BSDF_PRINCIPLED')
    uvn = tree.nodes.new("ShaderNodeUVMap")
    uvn.uv_map = "UVMap"

    def tex(img, y):
        t = tree.nodes.new("ShaderNodeTexImage")
        t.image = img
        t.location = (-500, y)
        tree.links.new(uvn.outputs["UV"], t.inputs["Vector"])
        return t
    tree.links.new(tex(images["base"], 400).outputs["Color"], bsdf.inputs["Base Color"])
    tree.links.new(tex(images["rough"], 100).outputs["Color"], bsdf.inputs["Roughness"])
    tree.links.new(tex(images["metal"], -200).outputs["Color"], bsdf.inputs["Metallic"])
    nm = tree.nodes.new("ShaderNodeNormalMap")
    nm.space = 'TANGENT'
    nm.uv_map = "UVMap"
    tree.links.new(tex(images["normal"], -500).outputs["Color"], nm.inputs["Color"])
    tree.links.new(nm.outputs["Normal"], bsdf.inputs["Normal"])
    tree.links.new(tex(images["emit"], -800).outputs["Color"], principled_socket(bsdf, "Emission Color", "Emission"))
    if "Emission Strength" in bsdf.inputs:
        bsdf.inputs["Emission Strength"].default_value = 1.0
    return mat


def flat_variant(obj):
    """A copy of the original material whose Normal Map reads a flat (0.5, 0.5, 1) normal,
    stored as the "flat" variant render_compare compares with the original."""
    info = obj[store.PROP]
    src = bpy.data.materials[list(info["originals"])[0]]
    flat = src.copy()
    flat.name = src.name + " flat"
    nm = next(n for n in flat.node_tree.nodes if n.type == 'NORMAL_MAP')
    for link in list(nm.inputs["Color"].links):
        flat.node_tree.links.remove(link)
    nm.inputs["Color"].default_value = (0.5, 0.5, 1.0, 1.0)
    info["flat"] = json.dumps([flat.name])
    return flat


def main():
    os.makedirs(WORK, exist_ok=True)
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.mesh.primitive_uv_sphere_add(segments=32, ring_count=16, radius=1.0)
    obj = bpy.context.active_object
    obj.name = "pbr"
    bpy.ops.object.shade_smooth()
    images = {k: save_png("pbr_" + k, a, d) for k, (a, d) in textures().items()}
    mat = pbr_material("pbr", images)
    obj.data.materials.append(mat)
    bpy.ops.object.select_all(action='DESELECT')
    obj.select_set(True)
    bpy.ops.export_scene.gltf(filepath=os.path.join(WORK, "pbr.glb"), export_format='GLB', use_selection=True)

    f = mesh_colors.convert_object(obj, force=True)
    RESULT["status"], RESULT["message"] = f["status"], f["message"]
    RESULT["warnings"] = f.get("warnings", [])
    if f["status"] != "done":
        return
    RESULT["maps"] = f.get("maps", {})
    RESULT["stored_bytes"] = f.get("stored_bytes")
    conv = obj.material_slots[0].material
    RESULT["converted_material"] = conv.name
    RESULT["image_nodes"] = sorted((n.name, n.image.name, n.image.colorspace_settings.name)
                                   for n in conv.node_tree.nodes if n.type == 'TEX_IMAGE')
    RESULT["on_original_uvs"] = maps.nodes_on_original_uvs(conv, "MeshColors")
    RESULT["normal_map_space"] = [n.space for n in conv.node_tree.nodes if n.type == 'NORMAL_MAP']
    RESULT["original_on_original_uvs"] = maps.nodes_on_original_uvs(mat, "MeshColors")
    RESULT["stored_maps"] = export.stored_maps(obj)
    files = export.export_object(obj, os.path.join(WORK, "mct"))
    RESULT["export_dirs"] = sorted({os.path.basename(os.path.dirname(p)) for p in files})
    RESULT["export_files"] = sorted(os.path.relpath(p, os.path.join(WORK, "mct")) for p in files)
    # the first map's stored samples give back its level-0 image (export packs from stored data)
    name = RESULT["stored_maps"][0]
    img = bpy.data.images["MC pbr %s" % name]
    stored = store.image_pixels(img)
    again = np.asarray(export.stored_texture(obj, for_files=False, map_name=name).level(0))
    RESULT["stored_map_max_diff"] = float(np.abs(stored[..., :4] - again).max())
    base = np.asarray(export.stored_texture(obj, for_files=False).level(0))
    RESULT["other_map_max_diff"] = float(np.abs(base[..., :3] - again[..., :3]).max())  # a different map
    r = render.render_compare([obj], os.path.join(WORK, "renders"), prefix="pbr", **RENDER)
    RESULT["render_psnr"] = r["psnr"]
    RESULT["render_pixels"] = [c["pixels"] for c in r["cameras"]]
    flat_variant(obj)
    r = render.render_compare([obj], os.path.join(WORK, "renders"), prefix="pbr_flat", variant="flat", **RENDER)
    RESULT["flat_psnr"] = r["psnr"]
    rough_only(images["rough"])


def rough_only(img):
    """A material whose only image is on Roughness (Base Color a constant): still converted."""
    bpy.ops.mesh.primitive_uv_sphere_add(segments=16, ring_count=8, radius=1.0, location=(4, 0, 0))
    obj = bpy.context.active_object
    obj.name = "rough_only"
    mat = bpy.data.materials.new("rough_only")
    mat.use_nodes = True
    tree = mat.node_tree
    bsdf = next(n for n in tree.nodes if n.type == 'BSDF_PRINCIPLED')
    t = tree.nodes.new("ShaderNodeTexImage")
    t.image = img
    tree.links.new(t.outputs["Color"], bsdf.inputs["Roughness"])
    obj.data.materials.append(mat)
    f = mesh_colors.convert_object(obj, force=True)
    conv = obj.material_slots[0].material
    RESULT["rough_only"] = {"status": f["status"], "message": f["message"], "maps": list(f.get("maps", {})),
                            "converted": conv.name != mat.name,
                            "on_original_uvs": maps.nodes_on_original_uvs(conv, "MeshColors")}


run(main)
