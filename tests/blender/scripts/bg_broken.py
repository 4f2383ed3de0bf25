"""Broken inputs: each gives a report naming the object, no traceback, and the scene as it was.
ARGS: OUT.json TEXTURE.png"""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _prelude import ARGS, RESULT, bpy, np, run, snapshot, textured_material  # noqa: E402

import mesh_colors  # noqa: E402


def mesh_object(name, verts, faces, uv=True):
    me = bpy.data.meshes.new(name)
    me.from_pydata(verts, [], faces)
    if uv:
        layer = me.uv_layers.new(name="UVMap")
        co = np.array(verts, np.float32)
        loops = np.empty(len(me.loops), np.int32)
        me.loops.foreach_get("vertex_index", loops)
        uvs = (co[loops][:, :2] - co[:, :2].min(0)) / max(np.ptp(co[:, :2], 0).max(), 1e-6)
        layer.data.foreach_set("uv", uvs.astype(np.float32).ravel())
    me.update()
    o = bpy.data.objects.new(name, me)
    bpy.context.scene.collection.objects.link(o)
    return o


def main():
    texture = ARGS[1]
    bpy.ops.wm.read_factory_settings(use_empty=True)
    good = textured_material("good", texture)
    missing = textured_material("missing", "/nonexistent/missing_texture.png", missing_ok=True)
    plain = bpy.data.materials.new("plain")
    quad = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)]
    objs = {}
    objs["no_uvs"] = mesh_object("no_uvs", quad, [(0, 1, 2, 3)], uv=False)
    objs["no_uvs"].data.materials.append(good)
    objs["missing_image"] = mesh_object("missing_image", quad, [(0, 1, 2, 3)])
    objs["missing_image"].data.materials.append(missing)
    objs["no_image"] = mesh_object("no_image", quad, [(0, 1, 2, 3)])
    objs["no_image"].data.materials.append(plain)
    objs["no_material"] = mesh_object("no_material", quad, [(0, 1, 2, 3)])
    pent = [(np.cos(a), np.sin(a), 0) for a in np.linspace(0, 2 * np.pi, 6)[:-1]]
    objs["ngon"] = mesh_object("ngon", pent, [(0, 1, 2, 3, 4)])
    objs["ngon"].data.materials.append(good)
    # non-manifold: three triangles on one edge
    nm = [(0, 0, 0), (1, 0, 0), (0.5, 1, 0), (0.5, -1, 0), (0.5, 0, 1)]
    objs["nonmanifold"] = mesh_object("nonmanifold", nm, [(0, 1, 2), (1, 0, 3), (0, 1, 4)])
    objs["nonmanifold"].data.materials.append(good)
    objs["nan_vertex"] = mesh_object("nan_vertex", [(0, 0, 0), (1, 0, 0), (float("nan"), 1, 0)], [(0, 1, 2)])
    objs["nan_vertex"].data.materials.append(good)
    objs["degenerate"] = mesh_object("degenerate", [(0, 0, 0), (1, 0, 0), (2, 0, 0)], [(0, 1, 2)])
    objs["degenerate"].data.materials.append(good)
    sub = mesh_object("with_subsurf", quad + [(0.5, 0.5, 0.3)], [(0, 1, 4), (1, 2, 4), (2, 3, 4), (3, 0, 4)])
    sub.data.materials.append(good)
    sub.modifiers.new("Subdivision", 'SUBSURF')
    dfm = mesh_object("with_armature", quad + [(0.5, 0.5, 0.3)], [(0, 1, 4), (1, 2, 4), (2, 3, 4), (3, 0, 4)])
    dfm.data.materials.append(good)
    dfm.modifiers.new("Displace", 'DISPLACE')
    two = mesh_object("two_materials", quad, [(0, 1, 2), (0, 2, 3)])
    other = textured_material("other", ARGS[2] if len(ARGS) > 2 else texture)
    two.data.materials.append(good)
    two.data.materials.append(other)
    two.data.polygons[1].material_index = 1
    # image coordinates the converter does not understand: the reason names the node
    proc = textured_material("procedural", texture)
    tex = next(n for n in proc.node_tree.nodes if n.type == 'TEX_IMAGE')
    tc = proc.node_tree.nodes.new("ShaderNodeTexCoord")
    tc.name = "Coords"
    proc.node_tree.links.new(tc.outputs["Generated"], tex.inputs["Vector"])
    objs["procedural"] = mesh_object("procedural", quad, [(0, 1, 2, 3)])
    objs["procedural"].data.materials.append(proc)
    drv = textured_material("driven", texture)
    tex = next(n for n in drv.node_tree.nodes if n.type == 'TEX_IMAGE')
    mp = drv.node_tree.nodes.new("ShaderNodeMapping")
    mp.name = "Driven Mapping"
    drv.node_tree.links.new(mp.outputs["Vector"], tex.inputs["Vector"])
    fc = mp.inputs["Scale"].driver_add("default_value", 0)
    fc.driver.expression = "2.0"
    objs["driven"] = mesh_object("driven", quad, [(0, 1, 2, 3)])
    objs["driven"].data.materials.append(drv)
    objs["not_a_mesh"] = bpy.data.objects.new("empty", None)
    bpy.context.scene.collection.objects.link(objs["not_a_mesh"])

    f = mesh_colors.convert_object(two)
    RESULT["two_materials"] = {"status": f["status"], "slots": [s.material.name for s in two.material_slots],
                               "mesh": [m.name for m in two.data.materials],
                               "images": [next(n.image.name for n in s.material.node_tree.nodes if n.type == 'TEX_IMAGE')
                                          for s in two.material_slots]}
    two.select_set(False)
    RESULT["modifiers"] = {}
    for o in (sub, dfm):
        f = mesh_colors.convert_object(o)
        RESULT["modifiers"][o.name] = {"status": f["status"], "warnings": f["warnings"]}
        o.select_set(False)
    before = {k: snapshot(o) for k, o in objs.items() if o.type == 'MESH'}
    RESULT["convert_object"] = {}
    for k, o in objs.items():
        try:
            # n-gons are triangulated by default; "ngon" checks the skip when that is off
            f = mesh_colors.convert_object(o, triangulate_ngons=(k != "ngon"))
            RESULT["convert_object"][k] = {"status": f["status"], "message": f["message"]}
        except Exception as exc:  # noqa: BLE001
            RESULT["convert_object"][k] = {"status": "exception", "message": "%s: %s" % (type(exc).__name__, exc)}
    after = {k: snapshot(o) for k, o in objs.items() if o.type == 'MESH'}
    RESULT["unchanged_after_skip"] = {k: before[k] == after[k] for k in before}
    # the operator over all of them at once: reports, no exception
    for o in bpy.context.scene.objects:
        o.select_set(o.name not in ("nonmanifold", "with_subsurf", "with_armature", "two_materials"))
    try:
        RESULT["operator"] = list(bpy.ops.mesh_colors.convert(ngons='SKIP'))
    except Exception as exc:  # noqa: BLE001
        RESULT["operator"] = "exception: %s" % exc
    import json
    RESULT["last_run"] = json.loads(bpy.context.scene.mesh_colors.last_run or "{}")
    after2 = {k: snapshot(o) for k, o in objs.items() if o.type == 'MESH'}
    RESULT["unchanged_after_operator"] = {k: before[k] == after2[k] for k in before if k != "nonmanifold"}


run(main)
