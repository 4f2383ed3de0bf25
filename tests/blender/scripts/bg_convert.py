"""Background conversion of a textured OBJ (spot, blub quads): figures, what the object got, the
original left alone, Cycles render PSNR, unchanged re-run, the operator route, undo.
ARGS: OUT.json MODEL.obj TEXTURE.png RENDER_DIR [SAVE.blend]"""
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _prelude import ARGS, RESULT, bpy, np, run, snapshot, textured_material, import_obj  # noqa: E402

import mesh_colors  # noqa: E402
from mesh_colors.blender import render, store  # noqa: E402


def main():
    model, texture, render_dir = ARGS[1], ARGS[2], ARGS[3]
    save = ARGS[4] if len(ARGS) > 4 else None
    bpy.ops.wm.read_factory_settings(use_empty=True)
    obj = import_obj(model)
    obj.data.materials.append(textured_material("source", texture))
    RESULT["faces"] = len(obj.data.polygons)
    RESULT["face_sizes"] = sorted(set(p.loop_total for p in obj.data.polygons))
    before = snapshot(obj)
    RESULT["core"] = mesh_colors.core_status()

    t = time.perf_counter()
    f = mesh_colors.convert_object(obj)
    RESULT["convert_wall_seconds"] = time.perf_counter() - t
    RESULT["figures"] = f
    after = snapshot(obj)
    RESULT["before"], RESULT["after"] = before, after
    me = obj.data
    RESULT["uv_layers"] = [u.name for u in me.uv_layers]
    RESULT["attributes"] = {a.name: [a.domain, a.data_type, len(a.data)] for a in me.attributes
                            if a.name.startswith("mc_")}
    slot_mat = obj.material_slots[0].material
    RESULT["slot_material"] = slot_mat.name
    RESULT["mesh_material"] = me.materials[0].name
    tex = next(n for n in slot_mat.node_tree.nodes if n.type == 'TEX_IMAGE')
    img = tex.image
    RESULT["converted_node"] = {
        "image": img.name, "interpolation": tex.interpolation, "extension": tex.extension,
        "uv_map": tex.inputs["Vector"].links[0].from_node.uv_map if tex.inputs["Vector"].is_linked else None,
        "packed": img.packed_file is not None, "is_float": img.is_float,
        "colorspace": img.colorspace_settings.name, "size": list(img.size)}
    # the packed texels are the core's level 0, exactly
    res_l0 = store.image_pixels(img)
    RESULT["texel_roundtrip_max"] = None
    from mesh_colors.blender import export
    l0 = np.asarray(export.stored_texture(obj, for_files=False).level(0), np.float32)
    if l0.shape == res_l0.shape:
        RESULT["texel_roundtrip_max"] = float(np.abs(l0 - res_l0).max())
    RESULT["stored_half"] = bool(obj[store.PROP].get("half_float", False))

    t = time.perf_counter()
    RESULT["render"] = render.render_compare([obj], render_dir, size=128, samples=16, cameras=3)
    RESULT["render_seconds"] = time.perf_counter() - t
    RESULT["after_render"] = snapshot(obj)

    bpy.context.view_layer.objects.active = obj
    obj.select_set(True)
    export_dir = os.path.join(render_dir, "export")
    RESULT["export_op"] = list(bpy.ops.mesh_colors.export(directory=export_dir))
    RESULT["export_files"] = sorted(os.path.relpath(os.path.join(dp, f), export_dir)
                                    for dp, _, fs in os.walk(export_dir) for f in fs)
    again = mesh_colors.convert_object(obj)
    RESULT["rerun"] = {"status": again["status"], "message": again["message"]}
    RESULT["op_unchanged"] = list(bpy.ops.mesh_colors.convert())
    RESULT["op_unchanged_last_run"] = bpy.context.scene.mesh_colors.last_run
    RESULT["op_fixed"] = list(bpy.ops.mesh_colors.convert(resolution='FIXED', fixed_r=2))
    RESULT["op_fixed_figures"] = store.figures_of(obj)
    if save:
        bpy.ops.wm.save_as_mainfile(filepath=save)

    RESULT["restore_op"] = list(bpy.ops.mesh_colors.restore())
    RESULT["restored_slot"] = obj.material_slots[0].material.name
    RESULT["restored_link"] = obj.material_slots[0].link
    again = mesh_colors.convert_object(obj, resolution=2)
    RESULT["after_restore_rerun"] = again["status"]
    RESULT["after_restore_slot"] = obj.material_slots[0].material.name

    # undo: a fresh copy of the source object, converted by the operator, then undone
    dup = obj.copy()
    dup.data = obj.data.copy()
    dup.name = "undo_me"
    for k in list(dup.keys()):
        del dup[k]
    for s in dup.material_slots:
        s.material = None
        s.link = 'DATA'
    me2 = dup.data
    for n in [u.name for u in me2.uv_layers if u.name == "MeshColors"]:
        me2.uv_layers.remove(me2.uv_layers[n])
    for n in [a.name for a in me2.attributes if a.name.startswith("mc_")]:
        me2.attributes.remove(me2.attributes[n])
    bpy.context.scene.collection.objects.link(dup)
    for o in bpy.context.scene.objects:
        o.select_set(o.name == "undo_me")
    bpy.context.view_layer.objects.active = dup
    undo_before = snapshot(dup)
    bpy.ops.ed.undo_push(message="before conversion")
    RESULT["undo_op"] = list(bpy.ops.mesh_colors.convert(resolution='FIXED', fixed_r=1))
    RESULT["undo_converted"] = snapshot(bpy.data.objects["undo_me"])
    # In background mode Blender pushes no undo step for an operator called from Python (the
    # first push after a file load only starts the stack); push the step the UI would push.
    RESULT["op_pushed_undo"] = bool(bpy.ops.ed.undo.poll())
    if not RESULT["op_pushed_undo"]:
        bpy.ops.ed.undo_push(message="Convert to Mesh Colors")
    bpy.ops.ed.undo()
    RESULT["undo_before"] = undo_before
    RESULT["undo_after"] = snapshot(bpy.data.objects["undo_me"])


run(main)
