"""Conversion driver shared by the operator, ``convert_object`` and the command-line converter.

prepare(obj)      main thread: extract arrays (foreach_get), hash, decide skip/unchanged
run(job)          any thread: the core's work (no bpy)
finish(job)       main thread: store images, UVs, attributes, materials
"""
import time

from ..core import CoreUnavailable, require
from ..io import pipeline
from . import extract, store


class Job:
    def __init__(self, obj, settings):
        self.obj_name = obj.name
        self.settings = settings
        self.ex = None
        self.digest = None
        self.result = None
        self.status = "pending"   # pending | unchanged | skipped | converted | done | failed | cancelled
        self.message = ""
        self.warnings = []
        self.stage = ""
        self.fraction = 0.0
        self.cancel = False
        self.changes = []         # what preparing changed on the object (n-gons, modifiers)


def settings_from(props=None, **options):
    """pipeline.Settings from the scene's panel settings (props) and keyword options (names of
    meshcolors.SampleOptions / TextureOptions fields, measure_error, half_float)."""
    if props is not None:
        options = dict(props.options(), **options)
    return pipeline.default_settings(**options)


def _single_user_mesh(obj):
    """The object's own mesh (a copy when other objects share it), so preparing it changes
    nothing else; returns a note for the report or None."""
    me = obj.data
    if me.users > 1:
        obj.data = me.copy()
        return "its mesh %r was shared with other objects: it now has its own copy %r" % (me.name, obj.data.name)
    return None


def apply_modifiers(obj):
    """Apply the modifier stack (as the viewport evaluates it) into the object's mesh and remove
    the applied modifiers; returns the note for the report, or None when there was nothing."""
    import bpy
    active = [m for m in obj.modifiers if m.show_viewport]
    if not active:
        return None
    dg = bpy.context.evaluated_depsgraph_get()
    ev = obj.evaluated_get(dg)
    new = bpy.data.meshes.new_from_object(ev, preserve_all_data_layers=True, depsgraph=dg)
    old = obj.data
    new.name = old.name + " (evaluated)"
    obj.data = new
    names = [m.name for m in active]
    for m in active:
        obj.modifiers.remove(m)
    if old.users == 0:
        bpy.data.meshes.remove(old)
    return "applied modifier(s) %s into the mesh (convert the evaluated mesh)" % ", ".join(names)


def triangulate_ngons(obj):
    """Triangulate the faces with more than 4 sides (quads and triangles stay) with Blender's own
    polygon fill in the face plane (bmesh BEAUTY: ear clipping, then beauty edge flips; concave
    and collinear-cornered polygons come out without zero-area triangles, tested in
    test_real_models.py); returns the count."""
    import bmesh
    me = obj.data
    bm = bmesh.new()
    try:
        bm.from_mesh(me)
        faces = [f for f in bm.faces if len(f.verts) > 4]
        if faces:
            bmesh.ops.triangulate(bm, faces=faces, quad_method='BEAUTY', ngon_method='BEAUTY')
            bm.to_mesh(me)
            me.update()
        return len(faces)
    finally:
        bm.free()


def prepare(obj, settings, force=False):
    job = Job(obj, settings)
    if obj.mode == 'EDIT':
        job.status, job.message = "skipped", "%s: in Edit Mode (switch to Object Mode first)" % obj.name
        return job
    job.changes = []  # what preparing changed on the object (reported; part of the undo step)
    try:
        # First without changing anything, so an object skipped for another reason stays as it was.
        job.ex = extract.extract(obj, allow_ngons=True)
        modify = settings.evaluated_mesh and any(m.show_viewport for m in obj.modifiers)
        if job.ex.ngons and not settings.triangulate_ngons:
            extract.extract(obj)  # raises the n-gon Skip
        if modify or (job.ex.ngons and settings.triangulate_ngons):
            note = _single_user_mesh(obj)
            if note:
                job.changes.append(note)
            if modify:
                job.changes.append(apply_modifiers(obj))
            if settings.triangulate_ngons:
                n = triangulate_ngons(obj)
                if n:
                    job.changes.append("triangulated %d n-gon(s) (faces with more than 4 sides; quads kept)" % n)
            job.ex = extract.extract(obj)
    except extract.Skip as exc:
        job.status, job.message = "skipped", "%s: %s" % (obj.name, exc)
        return job
    job.warnings = ["%s: %s" % (obj.name, c) for c in job.changes] + list(job.ex.warnings)
    job.digest = pipeline.content_hash(job.ex.mesh_data, job.ex.images, settings, job.ex.maps)
    if not force and store.is_current(obj, job.digest):
        job.status = "unchanged"
        job.message = "%s: unchanged since the last conversion (mesh, images and settings), nothing to do" % obj.name
    return job


def run(job):
    """The core's work; safe on a worker thread (touches no bpy data)."""
    if job.status != "pending":
        return job
    mc = require()

    def progress(fraction, stage):
        job.stage, job.fraction = stage, fraction
        return not job.cancel
    try:
        job.result = pipeline.convert(job.ex.mesh_data, job.ex.images, job.settings, progress, maps=job.ex.maps)
        job.status = "converted"
    except mc.Cancelled:
        job.status, job.message = "cancelled", "%s: cancelled" % job.obj_name
    except (ValueError, OSError, MemoryError, RuntimeError) as exc:
        job.status, job.message = "failed", "%s: %s" % (job.obj_name, exc)
    except Exception as exc:  # noqa: BLE001 - never a traceback in the UI
        job.status, job.message = "failed", "%s: %s: %s" % (job.obj_name, type(exc).__name__, exc)
    return job


def finish(job, obj):
    if job.status != "converted":
        return None
    me = obj.data
    if (obj.mode != 'OBJECT' or len(me.loops) != len(job.result.uv)
            or len(me.polygons) != len(job.ex.mesh_data.face_sizes)):
        job.status = "failed"
        job.message = "%s: the mesh changed during the conversion (or is in Edit Mode); run it again" % obj.name
        return None
    t = time.perf_counter()
    try:
        figures = store.store(obj, job.ex, job.result, job.digest, job.settings)
    except (RuntimeError, ValueError, OSError, MemoryError) as exc:
        job.status, job.message = "failed", "%s: storing the result failed: %s" % (obj.name, exc)
        return None
    figures["store_seconds"] = time.perf_counter() - t
    figures.update(store.STAGE_SECONDS)  # its breakdown (bench/output_size.py prints every *_seconds)
    figures["warnings"] = job.warnings
    figures["changes"] = list(job.changes)
    job.result = None
    job.status = "done"
    job.message = "%s: %d samples in %.2f s%s" % (
        obj.name, figures.get("samples", 0), figures.get("total_seconds", 0.0),
        (", texture PSNR %.1f dB" % figures["error_psnr"]) if "error_psnr" in figures else "")
    if len(figures.get("maps", {})) > 1:
        job.message += "; %d maps (%s), %.1f MB stored" % (len(figures["maps"]), map_summary(figures),
                                                           figures.get("stored_bytes", 0) / 1e6)
    return figures


def map_summary(figures):
    """"Base Color 45.1 dB, Roughness 52.3 dB, ..." of a conversion's figures."""
    return ", ".join("%s %s" % (n, ("%.1f dB" % f["error_psnr"]) if f.get("error_psnr") is not None else "-")
                     for n, f in figures.get("maps", {}).items())


def convert_object(obj, force=False, **options):
    """Convert one object synchronously; returns a dict of figures with 'status' and 'message'.

    status: done | unchanged | skipped | failed | cancelled. Options are the fields of
    meshcolors.SampleOptions and meshcolors.TextureOptions (method, resolution as an int r,
    "density" or "rmse:X", max_r, max_size, threads, ...) plus measure_error, half_float,
    triangulate_ngons (default True: n-gons are triangulated in the object's mesh, else the
    object is skipped) and evaluated_mesh (default False: True applies the modifier stack first);
    what is not given takes the core's defaults (not the scene panel's).
    Raises mesh_colors.core.CoreUnavailable when the compiled package cannot be imported and
    ValueError on an unknown or bad option.
    """
    settings = settings_from(**options)
    job = prepare(obj, settings, force=force)
    run(job)
    figures = finish(job, obj) if job.status == "converted" else None
    out = dict(figures or {})
    if job.status == "unchanged":
        out.update(store.figures_of(obj) or {})
    out["status"] = job.status
    out["message"] = job.message
    out["warnings"] = job.warnings
    out["changes"] = list(job.changes)
    return out


__all__ = ["CoreUnavailable", "Job", "convert_object", "finish", "prepare", "run", "settings_from"]
