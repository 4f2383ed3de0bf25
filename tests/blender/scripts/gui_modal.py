"""GUI (xvfb): the interactive convert operator runs modal with the core on a worker thread,
reports progress, is undoable, and cancels (mesh_colors.cancel, what Esc does) leaving the object
as it was. ARGS: OUT.json OBJECT_NAME"""
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _prelude import ARGS, RESULT, bpy, snapshot, write  # noqa: E402

from mesh_colors.blender import operators  # noqa: E402

OBJ = ARGS[1]
st = {"step": 0, "t": time.time(), "fractions": [], "stages": set()}


def ctx():
    win = bpy.context.window_manager.windows[0]
    area = next(a for a in win.screen.areas if a.type == 'VIEW_3D')
    region = next(r for r in area.regions if r.type == 'WINDOW')
    return dict(window=win, area=area, region=region)


def watch():
    for jobs in operators._running:
        for j in jobs:
            st["fractions"].append(j.fraction)
            if j.stage:
                st["stages"].add(j.stage)


def tick():
    try:
        return step()
    except Exception:  # noqa: BLE001
        import traceback
        RESULT["traceback"] = traceback.format_exc()
        write()
        bpy.ops.wm.quit_blender()
        return None


def step():
    if time.time() - st["t"] > 120:
        raise RuntimeError("timed out at step %d" % st["step"])
    s = st["step"]
    with bpy.context.temp_override(**ctx()):
        obj = bpy.data.objects[OBJ]
        if s == 0:
            for o in bpy.context.scene.objects:
                o.select_set(o.name == OBJ)
            bpy.context.view_layer.objects.active = obj
            RESULT["before"] = snapshot(obj)
            bpy.ops.ed.undo_push(message="ready")
            # r = 6 (12M samples on spot, about a second in all): at density the
            # faster kernels (issue 13) finish spot's sampling between two polls, so the progress
            # seen would be one fraction.
            RESULT["invoke"] = list(bpy.ops.mesh_colors.convert('INVOKE_DEFAULT', method='AREA', resolution='FIXED',
                                                                fixed_r=6))
            RESULT["running_after_invoke"] = operators.is_converting()
            st["step"] = 1
            return 0.05
        if s == 1:
            watch()
            if operators.is_converting():
                return 0.02
            RESULT["converted"] = snapshot(obj)
            RESULT["last_run"] = bpy.context.scene.mesh_colors.last_run
            RESULT["fractions"] = sorted(set(round(f, 3) for f in st["fractions"]))
            RESULT["stages"] = sorted(st["stages"])
            bpy.ops.ed.undo()
            st["step"] = 2
            return 0.3
        if s == 2:
            RESULT["after_undo"] = snapshot(bpy.data.objects[OBJ])
            obj = bpy.data.objects[OBJ]
            for o in bpy.context.scene.objects:
                o.select_set(o.name == OBJ)
            bpy.context.view_layer.objects.active = obj
            RESULT["invoke_slow"] = list(bpy.ops.mesh_colors.convert('INVOKE_DEFAULT', method='AREA',
                                                                     resolution='FIXED', fixed_r=7))
            st["step"] = 3
            st["t_cancel"] = time.time()
            return 0.3
        if s == 3:
            RESULT["cancel"] = list(bpy.ops.mesh_colors.cancel()) if operators.is_converting() else "already done"
            st["step"] = 4
            return 0.1
        if s == 4:
            if operators.is_converting():
                return 0.1
            RESULT["cancel_seconds"] = time.time() - st["t_cancel"]
            RESULT["after_cancel"] = snapshot(bpy.data.objects[OBJ])
            RESULT["cancel_last_run"] = bpy.context.scene.mesh_colors.last_run
            write()
            bpy.ops.wm.quit_blender()
            return None


bpy.app.timers.register(tick, first_interval=1.0)
