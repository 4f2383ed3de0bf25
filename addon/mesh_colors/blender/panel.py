"""The "Mesh Colors" sidebar panel (3D View > Sidebar > Mesh Colors)."""
import json

import bpy

from ..core import status as core_status
from . import store


def _wrap(layout, text, icon='NONE', width=60):
    words, line, first = text.split(), "", True
    for w in words:
        if len(line) + len(w) + 1 > width:
            layout.label(text=line, icon=icon if first or icon == 'NONE' else 'BLANK1')
            line, first = w, False
        else:
            line = (line + " " + w).strip()
    if line:
        layout.label(text=line, icon=icon if first or icon == 'NONE' else 'BLANK1')


def _chars(context):
    """Characters that fit across the sidebar (labels are cut, not wrapped, by Blender)."""
    try:
        scale = context.preferences.view.ui_scale
        return max(18, int(context.region.width / (8.0 * scale)) - 4)
    except AttributeError:
        return 30


class MESH_COLORS_PT_panel(bpy.types.Panel):
    bl_label = "Mesh Colors"
    bl_space_type = 'VIEW_3D'
    bl_region_type = 'UI'
    bl_category = "Mesh Colors"

    def draw(self, context):
        layout = self.layout
        ok, msg = core_status()
        if not ok:
            box = layout.box()
            box.alert = True
            box.label(text="Core not loaded", icon='ERROR')
            _wrap(box, msg, icon='NONE', width=_chars(context))  # says so where no build exists
            return
        s = context.scene.mesh_colors
        col = layout.column(align=True)
        col.prop(s, "method")
        col.prop(s, "resolution")
        if s.resolution == 'FIXED':
            col.prop(s, "fixed_r")
        elif s.resolution == 'RMSE':
            col.prop(s, "rmse")
        col.prop(s, "max_r")
        col.prop(s, "threads")
        row = layout.row(align=True)
        row.prop(s, "measure_error")
        row.prop(s, "half_float")
        row = layout.row()
        row.prop(s, "triangulate_ngons")
        row.prop(s, "evaluated_mesh")
        layout.prop(s, "force")
        from .operators import is_converting
        if is_converting():
            layout.operator("mesh_colors.cancel", icon='CANCEL')
        else:
            layout.operator("mesh_colors.convert", icon='TEXTURE')
        layout.operator("mesh_colors.restore", icon='LOOP_BACK')

        box = layout.box()
        box.label(text="Preview", icon='SHADING_TEXTURE')
        box.prop(s, "preview_mode", text="")
        box.prop(s, "lod_bias")
        from . import preview
        box.operator("mesh_colors.preview", text="Stop Preview" if preview.is_running() else "Start Preview",
                     depress=preview.is_running())

        box = layout.box()
        box.prop(s, "export_dir")
        box.prop(s, "export_files")
        box.operator("mesh_colors.export", icon='EXPORT').directory = s.export_dir

        obj = context.active_object
        figs = store.figures_of(obj) if obj is not None else None
        if figs:
            box = layout.box()
            box.label(text="%s" % obj.name, icon='OBJECT_DATA')
            self._figures(box, figs)
        if s.last_run:
            run = json.loads(s.last_run)
            box = layout.box()
            box.label(text="Last run: %d converted, %.2f s" % (len(run.get("converted", {})), run.get("seconds", 0)))
            for name in run.get("unchanged", []):
                box.label(text="%s: unchanged" % name, icon='CHECKMARK')
            for m in run.get("skipped", []):
                _wrap(box, m, icon='ERROR', width=_chars(context))
            for m in run.get("warnings", []):
                _wrap(box, m, icon='MODIFIER', width=_chars(context))

    @staticmethod
    def _figures(box, f):
        col = box.column(align=True)
        col.label(text="Samples: %s" % format(int(f.get("samples", 0)), ","))
        col.label(text="Seconds: %.3f (sampling %.3f)" % (f.get("total_seconds", 0), f.get("sample_seconds", 0)))
        if "error_psnr" in f:
            col.label(text="Texture PSNR: %.2f dB (RMSE %.2f)" % (f["error_psnr"], f.get("error_rmse", 0)))
        maps = f.get("maps", {})
        if len(maps) > 1:  # issue 11: every map of the material, one layout
            for name, m in maps.items():
                p = m.get("error_psnr")
                col.label(text="  %s: %s" % (name, "%.2f dB" % p if p is not None else "-"))
            col.label(text="Stored: %.1f MB (all maps)" % (f.get("stored_bytes", 0) / 1e6))
        if "mct_texel_efficiency" in f:
            col.label(text="Texel efficiency: %.1f%%" % (100 * f["mct_texel_efficiency"]))
        if "mct_paired_fraction" in f:
            col.label(text="Paired triangles: %.1f%%" % (100 * f["mct_paired_fraction"]))
        col.label(text="Texture: %d x %d" % (f.get("mct_width", 0), f.get("mct_height", 0)))
        col.label(text="r: %d..%d (mean %.2f)" % (f.get("r_min", 0), f.get("r_max", 0), f.get("r_mean", 0)))


classes = (MESH_COLORS_PT_panel,)
