"""Shared by the Blender-side test scripts: paths, add-on registration, result file, helpers.

Run as: blender -b --factory-startup [file.blend] --python-exit-code 1 --python SCRIPT -- OUT.json [ARGS...]
"""
import hashlib
import json
import math
import os
import sys
import traceback

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
DATA = os.path.join(REPO, "tests", "data")
ARGS = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
OUT = ARGS[0] if ARGS else None

sys.path.insert(0, os.path.join(REPO, "addon"))
if os.environ.get("MESHCOLORS_TEST_NO_CORE") != "1":
    if os.path.isdir(os.path.join(REPO, "python", "meshcolors")):
        sys.path.insert(1, os.path.join(REPO, "python"))
    if os.environ.get("MESHCOLORS_PYTHONPATH"):
        sys.path.insert(0, os.environ["MESHCOLORS_PYTHONPATH"])
        os.environ["MESHCOLORS_ADDON_NO_VENDORED"] = "1"

import bpy  # noqa: E402
import numpy as np  # noqa: E402

import mesh_colors  # noqa: E402

try:
    mesh_colors.register()
except ValueError:
    pass

RESULT = {}


def finite(x):
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: finite(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [finite(v) for v in x]
    if isinstance(x, (np.floating, np.integer)):
        return finite(x.item())
    return x


def write():
    if OUT:
        with open(OUT, "w") as f:
            json.dump(finite(RESULT), f, indent=1, default=str)


def run(main):
    try:
        main()
    except Exception:  # noqa: BLE001
        RESULT["traceback"] = traceback.format_exc()
        write()
        raise
    write()


def save_png(folder, name, rgb, data=False):
    """An 8-bit PNG on disk (rgb: HxWx3 floats in [0, 1], row 0 at the top), loaded back from
    folder/name.png; data: tagged Non-Color (else sRGB)."""
    h, w = rgb.shape[:2]
    img = bpy.data.images.new(name, w, h, alpha=False)
    px = np.ones((h, w, 4), np.float32)
    px[:, :, :3] = rgb[::-1]
    img.pixels.foreach_set(px.ravel())
    path = os.path.join(folder, name + ".png")
    img.filepath_raw = path
    img.file_format = 'PNG'
    img.save()
    bpy.data.images.remove(img)
    img = bpy.data.images.load(path)
    if data:
        img.colorspace_settings.name = "Non-Color"
    return img


def textured_material(name, image_path, missing_ok=False):
    from mesh_colors.blender.demo import textured_material as tm
    img = bpy.data.images.load(image_path, check_existing=True) if os.path.exists(image_path) or not missing_ok \
        else bpy.data.images.new(os.path.basename(image_path), 1, 1)
    if missing_ok and not os.path.exists(image_path):
        img.source = 'FILE'
        img.filepath = image_path
        img.reload()
    return tm(name, img)


def import_obj(path):
    before = set(bpy.data.objects)
    if "obj_import" in dir(bpy.ops.wm):
        bpy.ops.wm.obj_import(filepath=path)
    else:
        bpy.ops.import_scene.obj(filepath=path)
    new = [o for o in bpy.data.objects if o not in before]
    return new[0]


def snapshot(obj):
    """A digest of everything a conversion must not change (plus what it adds)."""
    me = obj.data
    h = hashlib.sha1()
    for coll, attr, n in ((me.vertices, "co", 3), (me.loops, "vertex_index", 1), (me.polygons, "material_index", 1)):
        a = np.empty(len(coll) * n, np.float64)
        coll.foreach_get(attr, a)
        h.update(a.tobytes())
    uvs = {}
    for uv in me.uv_layers:
        a = np.empty(len(me.loops) * 2, np.float32)
        uv.data.foreach_get("uv", a)
        uvs[uv.name] = hashlib.sha1(a.tobytes()).hexdigest()
    mats = []
    for m in me.materials:
        if m is None:
            mats.append(None)
            continue
        nodes = sorted((n.name, n.bl_idname, getattr(getattr(n, "image", None), "name", None),
                        getattr(n, "interpolation", None)) for n in m.node_tree.nodes) if m.use_nodes else []
        links = sorted((l.from_node.name, l.from_socket.identifier, l.to_node.name, l.to_socket.identifier)
                       for l in m.node_tree.links) if m.use_nodes else []
        mats.append([m.name, nodes, links])
    return {"geometry": h.hexdigest(), "uvs": uvs,
            "active_uv": me.uv_layers.active.name if me.uv_layers.active else None,
            "render_uv": next((u.name for u in me.uv_layers if u.active_render), None),
            "mesh_materials": json.dumps(mats),
            "slots": [(s.link, s.material.name if s.material else None) for s in obj.material_slots],
            "attributes": sorted(a.name for a in me.attributes),
            "prop": obj.get("mesh_colors") is not None}
