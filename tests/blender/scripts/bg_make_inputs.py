"""Writes the built-in demo model as .glb and as .obj + .mtl + PNGs, for the converter tests.
ARGS: OUT.json FOLDER"""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _prelude import ARGS, RESULT, bpy, np, run  # noqa: E402


def main():
    folder = ARGS[1]
    os.makedirs(folder, exist_ok=True)
    from mesh_colors import compat
    compat.numpy_aliases_for_old_gltf()  # Blender < 3.6's glTF exporter/importer on numpy >= 1.24
    bpy.ops.wm.read_factory_settings(use_empty=True)
    from mesh_colors.blender import demo
    demo.demo_scene()
    for img in bpy.data.images:  # file-backed images for the exporters
        p = os.path.join(folder, img.name if img.name.endswith(".png") else img.name + ".png")
        img.filepath_raw = p
        img.file_format = 'PNG'
        img.save()
    glb = os.path.join(folder, "demo.glb")
    bpy.ops.export_scene.gltf(filepath=glb, export_format='GLB')
    obj = os.path.join(folder, "demo.obj")
    if "obj_export" in dir(bpy.ops.wm):
        bpy.ops.wm.obj_export(filepath=obj, export_materials=True, path_mode='RELATIVE')
    else:
        bpy.ops.export_scene.obj(filepath=obj, use_materials=True, path_mode='RELATIVE')
    RESULT["files"] = sorted(os.listdir(folder))


run(main)
