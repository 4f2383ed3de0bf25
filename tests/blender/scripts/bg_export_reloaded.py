"""Export from a reloaded .blend: the files come from what the .blend stores.
ARGS: OUT.json FOLDER"""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _prelude import ARGS, RESULT, bpy, np, run  # noqa: E402

from mesh_colors.blender import export, store  # noqa: E402


def main():
    folder = ARGS[1]
    objs = [o for o in bpy.data.objects if o.get(store.PROP) is not None]
    for o in bpy.context.scene.objects:
        o.select_set(o in objs)
    bpy.context.view_layer.objects.active = objs[0]
    bpy.context.scene.mesh_colors.export_files = set(export.FILES)  # every file, not the default two
    RESULT["op"] = list(bpy.ops.mesh_colors.export(directory=folder))
    RESULT["files"] = sorted(os.listdir(folder))
    import OpenImageIO as oiio
    name = bpy.path.clean_name(objs[0].name)
    inp = oiio.ImageInput.open(os.path.join(folder, name, "chain.exr"))
    a = inp.read_image(oiio.FLOAT)
    inp.close()
    b = export.stored_texture(objs[0]).chain_level(0)
    RESULT["exr_max_difference"] = float(np.abs(a - b).max()) if a.shape == b.shape else None
    RESULT["listing"] = sorted(os.listdir(os.path.join(folder, name)))


run(main)
