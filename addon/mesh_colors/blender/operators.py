"""Operators: mesh_colors.convert, restore, export (preview lives in preview.py)."""
import json
import threading
import time

import bpy
from bpy.props import BoolProperty, EnumProperty, IntProperty

from ..core import CoreUnavailable, require, status as core_status
from . import convert, store


def _core_poll(cls, context):
    ok, msg = core_status()
    if not ok:
        cls.poll_message_set(msg)  # also where no build exists for this platform
    return ok


def _targets(context):
    objs = [o for o in context.selected_objects if o.type == 'MESH']
    if not objs and context.active_object is not None and context.active_object.type == 'MESH':
        objs = [context.active_object]
    return objs


def _summarise(context, jobs, figures_by_obj, seconds):
    skipped = [j.message for j in jobs if j.status in ("skipped", "failed", "cancelled")]
    unchanged = [j.obj_name for j in jobs if j.status == "unchanged"]
    done = [j.obj_name for j in jobs if j.status == "done"]
    warnings = [w for j in jobs for w in j.warnings]
    run = {"converted": figures_by_obj, "skipped": skipped, "unchanged": unchanged,
           "warnings": warnings, "seconds": seconds}
    context.scene.mesh_colors.last_run = json.dumps(run)
    return done, skipped, unchanged, warnings


def _report(op, done, skipped, unchanged, warnings, jobs):
    for j in jobs:
        if j.status == "done":
            op.report({'INFO'}, j.message)
    for w in warnings:
        op.report({'WARNING'}, w)
    for s in skipped:
        op.report({'WARNING'}, "Skipped " + s)
    if unchanged:
        op.report({'INFO'}, "Unchanged, nothing to do: " + ", ".join(unchanged))
    if not done and not unchanged and not skipped:
        op.report({'WARNING'}, "No mesh objects selected")


_running = []  # job lists of the conversions running in the background (modal operators)


def is_converting():
    return bool(_running)


class MESH_COLORS_OT_cancel(bpy.types.Operator):
    """Cancel the running Mesh Colors conversion (same as Esc)"""
    bl_idname = "mesh_colors.cancel"
    bl_label = "Cancel Conversion"

    @classmethod
    def poll(cls, context):
        return is_converting()

    def execute(self, context):
        for jobs in _running:
            for j in jobs:
                j.cancel = True
        return {'FINISHED'}


class MESH_COLORS_OT_convert(bpy.types.Operator):
    """Convert the selected textured meshes to mesh color textures (keeps the originals)"""
    bl_idname = "mesh_colors.convert"
    bl_label = "Convert to Mesh Colors"
    bl_options = {'REGISTER', 'UNDO'}

    method: EnumProperty(name="Method", items=[('SCENE', "Scene settings", ""), ('AREA', "Area", ""),
                                               ('POINT', "Point", ""), ('FIT', "Fit", "")], default='SCENE')
    resolution: EnumProperty(name="Resolution", items=[('SCENE', "Scene settings", ""), ('AUTO', "auto", ""), ('DENSITY', "density", ""),
                                                       ('FIXED', "r (fixed)", ""), ('RMSE', "rmse:X (error target)", "")],
                             default='SCENE')
    fixed_r: IntProperty(name="r", default=-1, min=-1, max=10, description="-1: scene setting")
    ngons: EnumProperty(name="N-gons", default='SCENE',
                        items=[('SCENE', "Scene settings", ""),
                               ('TRIANGULATE', "Triangulate", "Triangulate faces with more than 4 sides in "
                                "the object's mesh (quads stay quads), in the same undo step"),
                               ('SKIP', "Skip object", "Skip objects that have n-gons")])
    modifiers: EnumProperty(name="Modifiers", default='SCENE',
                            items=[('SCENE', "Scene settings", ""),
                                   ('EVALUATED', "Evaluated mesh", "Apply the modifier stack into the "
                                    "object's mesh first, in the same undo step"),
                                   ('BASE', "Base mesh", "Convert the base mesh (topology-changing "
                                    "modifiers then break the result: a warning says so)")])
    force: BoolProperty(name="Force", default=False)

    @classmethod
    def poll(cls, context):
        return _core_poll(cls, context)

    def _settings(self, context):
        s = context.scene.mesh_colors
        opts = {}
        if self.method != 'SCENE':
            opts["method"] = self.method.lower()
        kind = s.resolution if self.resolution == 'SCENE' else self.resolution
        if self.fixed_r >= 0:
            kind, opts["fixed_r"] = 'FIXED', self.fixed_r
        opts["resolution"] = int(opts.get("fixed_r", s.fixed_r)) if kind == 'FIXED' else s.resolution_value(kind)
        if self.ngons != 'SCENE':
            opts["triangulate_ngons"] = self.ngons == 'TRIANGULATE'
        if self.modifiers != 'SCENE':
            opts["evaluated_mesh"] = self.modifiers == 'EVALUATED'
        return convert.settings_from(s, **opts)

    def _prepare(self, context):
        try:
            require()
            settings = self._settings(context)
        except (CoreUnavailable, ValueError, TypeError) as exc:
            self.report({'ERROR'}, str(exc))
            return None
        force = self.force or context.scene.mesh_colors.force
        return [convert.prepare(o, settings, force=force) for o in _targets(context)]

    def execute(self, context):
        t = time.perf_counter()
        jobs = self._prepare(context)
        if jobs is None:
            return {'CANCELLED'}
        figs = {}
        for job in jobs:
            convert.run(job)
            if job.status == "converted":
                figs[job.obj_name] = convert.finish(job, bpy.data.objects[job.obj_name])
        return self._end(context, jobs, figs, time.perf_counter() - t)

    def _end(self, context, jobs, figs, seconds):
        done, skipped, unchanged, warnings = _summarise(context, jobs, figs, seconds)
        _report(self, done, skipped, unchanged, warnings, jobs)
        # An object whose mesh was prepared (n-gons triangulated, modifiers applied) changed even
        # when its conversion then failed: FINISHED, so that change is an undo step of its own.
        changed = any(getattr(j, "changes", None) for j in jobs)
        return {'FINISHED'} if done or changed else {'CANCELLED'}

    # --- interactive: the core on a worker thread, progress + Esc from a timer -----------------
    def invoke(self, context, event):
        if bpy.app.background or context.window is None:
            return self.execute(context)
        self._t0 = time.perf_counter()
        self._jobs = self._prepare(context)
        if self._jobs is None:
            return {'CANCELLED'}
        pending = [j for j in self._jobs if j.status == "pending"]
        if not pending:
            return self._end(context, self._jobs, {}, 0.0)
        self._thread = threading.Thread(target=self._work, args=(pending,), daemon=True)
        self._thread.start()
        _running.append(self._jobs)
        wm = context.window_manager
        self._timer = wm.event_timer_add(0.1, window=context.window)
        wm.progress_begin(0, 1000)
        wm.modal_handler_add(self)
        return {'RUNNING_MODAL'}

    @staticmethod
    def _work(jobs):
        for job in jobs:
            if any(j.cancel for j in jobs):
                job.status, job.message = "cancelled", "%s: cancelled" % job.obj_name
                continue
            convert.run(job)

    def modal(self, context, event):
        if event.type == 'ESC' and event.value == 'PRESS':
            for j in self._jobs:
                j.cancel = True
            context.workspace.status_text_set("Mesh Colors: cancelling...")
            return {'RUNNING_MODAL'}
        if event.type != 'TIMER':
            return {'PASS_THROUGH'}
        pending = [j for j in self._jobs if j.digest is not None and j.status not in ("unchanged", "skipped")]
        n = max(len(pending), 1)
        done = sum(1 for j in pending if j.status != "pending")
        cur = next((j for j in pending if j.status == "pending"), None)
        frac = (done + (cur.fraction if cur else 0.0)) / n
        context.window_manager.progress_update(int(frac * 1000))
        if cur is not None:
            context.workspace.status_text_set("Mesh Colors: %s %s %d%% (Esc cancels)"
                                              % (cur.obj_name, cur.stage, int(frac * 100)))
        if self._thread.is_alive():
            return {'RUNNING_MODAL'}
        wm = context.window_manager
        if self._jobs in _running:
            _running.remove(self._jobs)
        wm.event_timer_remove(self._timer)
        wm.progress_end()
        context.workspace.status_text_set(None)
        figs = {}
        for job in self._jobs:
            obj = bpy.data.objects.get(job.obj_name)
            if job.status == "converted" and obj is not None:
                figs[job.obj_name] = convert.finish(job, obj)
        return self._end(context, self._jobs, figs, time.perf_counter() - self._t0)


class MESH_COLORS_OT_restore(bpy.types.Operator):
    """Put the original materials back on the selected converted objects"""
    bl_idname = "mesh_colors.restore"
    bl_label = "Restore Original Materials"
    bl_options = {'REGISTER', 'UNDO'}

    def execute(self, context):
        n = sum(1 for o in _targets(context) if store.restore(o))
        self.report({'INFO'}, "Restored %d object(s)" % n)
        return {'FINISHED'} if n else {'CANCELLED'}


class MESH_COLORS_OT_export(bpy.types.Operator):
    """Write the mesh color texture files of the selected converted objects to a folder"""
    bl_idname = "mesh_colors.export"
    bl_label = "Export Mesh Color Textures"

    directory: bpy.props.StringProperty(subtype='DIR_PATH', default="")

    def execute(self, context):
        from . import export
        folder = self.directory or context.scene.mesh_colors.export_dir
        if folder.startswith("//") and not bpy.data.filepath:
            self.report({'ERROR'}, "Save the .blend first, or choose an absolute export folder")
            return {'CANCELLED'}
        folder = bpy.path.abspath(folder)
        objs = [o for o in _targets(context) if o.get(store.PROP) is not None]
        if not objs:
            self.report({'WARNING'}, "No converted object selected")
            return {'CANCELLED'}
        try:
            which = [f for f in export.FILES if f in context.scene.mesh_colors.export_files]
            files = [f for o in objs for f in export.export_object(o, folder, files=which)]
        except (OSError, ValueError, CoreUnavailable) as exc:
            self.report({'ERROR'}, "Export failed: %s" % exc)
            return {'CANCELLED'}
        self.report({'INFO'}, "Wrote %d file(s) to %s" % (len(files), folder))
        return {'FINISHED'}


classes = (MESH_COLORS_OT_convert, MESH_COLORS_OT_cancel, MESH_COLORS_OT_restore, MESH_COLORS_OT_export)
