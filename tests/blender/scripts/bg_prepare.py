"""Converts an OBJ + texture (density, area) and saves the .blend (for the GUI tests).
ARGS: OUT.json MODEL.obj TEXTURE.png SAVE.blend [--no-convert]"""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _prelude import ARGS, RESULT, bpy, import_obj, run, textured_material  # noqa: E402

import mesh_colors  # noqa: E402


def main():
    bpy.ops.wm.read_factory_settings(use_empty=True)
    obj = import_obj(ARGS[1])
    obj.data.materials.append(textured_material("source", ARGS[2]))
    if "--no-convert" not in ARGS:
        RESULT["figures"] = mesh_colors.convert_object(obj, resolution="density")  # the GUI tests check its r_f 2..7
    RESULT["object"] = obj.name
    bpy.ops.wm.save_as_mainfile(filepath=ARGS[3])


run(main)
