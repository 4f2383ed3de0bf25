"""Export depends only on what the .blend stores: export right after the conversion, after a
rename, after saving and reopening the file (and, run a second time with the saved file on the
command line, in a new Blender) writes the same bytes; the 8-bit base PNG read back has no seam.
The preview's mip atlas is not stored: it is made again, the same, after reopening.
ARGS: OUT.json MODEL TEXTURE WORKDIR        (convert, export x3, save WORKDIR/stored.blend)
      OUT.json --reopen WORKDIR             (with stored.blend on the command line: export once)"""
import hashlib
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _prelude import ARGS, RESULT, bpy, import_obj, np, run, textured_material  # noqa: E402

import mesh_colors  # noqa: E402
from mesh_colors.blender import export, preview, store  # noqa: E402
from mesh_colors.core import mc  # noqa: E402


def digests(files):
    return {os.path.basename(f): hashlib.sha1(open(f, "rb").read()).hexdigest()
            for f in files if not f.endswith(".json")}


def export_to(obj, folder):
    return digests(export.export_object(obj, folder))


def atlas_check(obj):
    """The preview's atlas (not stored: made from the samples on demand): its digest and the
    largest difference of its level-0 region from the stored level-0 image, and whether its
    layout is the stored one."""
    info = obj[store.PROP]
    img = preview.atlas_image(obj)
    a = store.image_pixels(img)
    l0 = store.image_pixels(bpy.data.images[info["image"]])
    (x0, y0), (w, h) = json.loads(info["atlas_offsets"])[0], json.loads(info["level_sizes"])[0]
    region = a[a.shape[0] - y0 - h:a.shape[0] - y0, x0:x0 + w]
    mct = export.stored_texture(obj, for_files=False)
    return {"digest": hashlib.sha1(a.tobytes()).hexdigest(), "packed": img.packed_file is not None,
            "level0_max_difference": float(np.abs(region - l0).max()),
            "layout_as_stored": [list(map(int, o)) for o in mct.atlas_offsets] == json.loads(info["atlas_offsets"])
            and tuple(mct.atlas_size) == (a.shape[1], a.shape[0])}


def main():
    if ARGS[1] == "--reopen":
        work = ARGS[2]
        obj = bpy.data.objects["renamed"]
        RESULT["new_session"] = export_to(obj, os.path.join(work, "new_session"))
        return
    model, texture, work = ARGS[1], ARGS[2], ARGS[3]
    bpy.ops.wm.read_factory_settings(use_empty=True)
    obj = import_obj(model)
    obj.data.materials.append(textured_material("source", texture))
    f = mesh_colors.convert_object(obj, resolution=3, measure_error=False)
    RESULT["status"] = f["status"]
    RESULT["after_conversion"] = export_to(obj, os.path.join(work, "after_conversion"))
    RESULT["atlas_image_before_preview"] = obj[store.PROP]["atlas"] in bpy.data.images
    RESULT["atlas"] = atlas_check(obj)
    obj.name = "renamed"
    RESULT["after_rename"] = export_to(obj, os.path.join(work, "after_rename"))
    blend = os.path.join(work, "stored.blend")
    bpy.ops.wm.save_as_mainfile(filepath=blend)
    bpy.ops.wm.open_mainfile(filepath=blend)
    obj = bpy.data.objects["renamed"]
    RESULT["atlas_image_saved"] = obj[store.PROP]["atlas"] in bpy.data.images
    RESULT["atlas_after_reload"] = atlas_check(obj)
    folder = os.path.join(work, "after_reload")
    RESULT["after_reload"] = export_to(obj, folder)
    # the 8-bit level 0 as a renderer loads it: the reference sampler on the file's own texels
    mct = export.stored_texture(obj)
    png = mc.read_texture(os.path.join(folder, "renamed", "base.png"))
    RESULT["seam_u8_file"] = mct.seam_error(0, "base", u8=True, images=png)
    RESULT["seam_float"] = mct.seam_error(0, "base")
    # half float (the default) against 32-bit: packed bytes of the three images; 32-bit holds
    # level 0 exactly as packed again from the stored samples
    def packed(o):
        return sum(i.packed_file.size for i in bpy.data.images if i.packed_file is not None)
    RESULT["packed_half"] = packed(obj)
    RESULT["stored_half"] = bool(obj[store.PROP].get("half_float", False))
    g = mesh_colors.convert_object(obj, resolution=3, measure_error=False, half_float=False, force=True)
    RESULT["float32_status"] = g["status"]
    RESULT["packed_float32"] = packed(obj)
    RESULT["float32_stored_half"] = bool(obj[store.PROP].get("half_float", True))
    l0 = export.stored_texture(obj, for_files=False).level(0)
    px = store.image_pixels(bpy.data.images[obj[store.PROP]["image"]])
    RESULT["float32_level0_max_difference"] = float(np.abs(px - l0).max()) if px.shape == l0.shape else None
    RESULT["float32_export"] = export_to(obj, os.path.join(work, "float32"))
    RESULT["float32_atlas"] = atlas_check(obj)
    RESULT["samples_in"] = obj[store.PROP].get("samples_in")
    # the samples on their own (as before issue 13's level-0 reading) export the same bytes
    store.SAMPLES_IN_LEVEL0 = False
    try:
        mesh_colors.convert_object(obj, resolution=3, measure_error=False, half_float=False, force=True)
        RESULT["float32_samples_image"] = {"export": export_to(obj, os.path.join(work, "float32_image")),
                                           "samples_in": obj[store.PROP].get("samples_in")}
        mesh_colors.convert_object(obj, resolution=3, measure_error=False, force=True)
        RESULT["half_samples_image"] = {"export": export_to(obj, os.path.join(work, "half_image")),
                                        "samples_in": obj[store.PROP].get("samples_in"), "packed": packed(obj)}
        # mixed levels (coarser shared edges, interpolated boundary texels): the auto policy
        mesh_colors.convert_object(obj, resolution="auto", measure_error=False, force=True)
        RESULT["auto_samples_image"] = export_to(obj, os.path.join(work, "auto_image"))
    finally:
        store.SAMPLES_IN_LEVEL0 = True
    f = mesh_colors.convert_object(obj, resolution="auto", measure_error=False, force=True)
    RESULT["auto_levels"] = [f.get("r_min"), f.get("r_max")]
    RESULT["auto_level0"] = {"export": export_to(obj, os.path.join(work, "auto_level0")),
                             "samples_in": obj[store.PROP].get("samples_in")}
    # an edited mesh is refused with a reason, not exported from stale data
    obj.data.vertices[0].co.x += 0.0  # geometry may move (deformation keeps the layout valid)
    bpy.ops.object.mode_set(mode='EDIT') if False else None
    me = obj.data
    me.polygons[0].vertices = tuple(reversed(me.polygons[0].vertices[:]))  # corner order changed
    try:
        export.export_object(obj, os.path.join(work, "edited"))
        RESULT["edited_error"] = None
    except ValueError as exc:
        RESULT["edited_error"] = str(exc)


run(main)
