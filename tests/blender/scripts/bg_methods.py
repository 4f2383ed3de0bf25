"""Every method and resolution policy through convert_object and the operator (demo torus).
ARGS: OUT.json"""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _prelude import RESULT, bpy, run  # noqa: E402

import mesh_colors  # noqa: E402
from mesh_colors.blender import demo, store  # noqa: E402


def main():
    bpy.ops.wm.read_factory_settings(use_empty=True)
    torus = demo.demo_scene()[1]
    out = {}
    for method in ("point", "area", "fit"):
        for name, res in (("density", "density"), ("fixed", 3), ("error", "rmse:3.0")):
            f = mesh_colors.convert_object(torus, method=method, resolution=res)
            out["%s/%s" % (method, name)] = {k: f.get(k) for k in (
                "status", "message", "samples", "total_seconds", "error_psnr", "r_min", "r_max")}
    RESULT["convert_object"] = out
    for o in bpy.context.scene.objects:
        o.select_set(o == torus)
    bpy.context.view_layer.objects.active = torus
    sc = bpy.context.scene.mesh_colors
    sc.method, sc.resolution, sc.rmse = 'FIT', 'RMSE', 4.0
    RESULT["op"] = list(bpy.ops.mesh_colors.convert())
    RESULT["op_figures"] = store.figures_of(torus)
    try:
        mesh_colors.convert_object(torus, method="nope")
        RESULT["bad_option"] = None
    except ValueError as exc:
        RESULT["bad_option"] = str(exc)
    try:
        mesh_colors.convert_object(torus, colour="red")
        RESULT["unknown_option"] = None
    except ValueError as exc:
        RESULT["unknown_option"] = str(exc)


run(main)
