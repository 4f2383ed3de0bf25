"""Settings stored on the scene (bpy.types.Scene.mesh_colors).

The conversion options take their defaults from the core (meshcolors.SampleOptions()): change a
default in cpp/include/meshcolors/meshcolors.h and the panel follows. Without the core the panel
only shows why it did not load, so the placeholders below are never used for a conversion.
"""
import bpy
from bpy.props import BoolProperty, EnumProperty, FloatProperty, IntProperty, StringProperty

from ..core import mc

_D = mc.SampleOptions() if mc is not None else None


def _default(name, placeholder):
    return getattr(_D, name) if _D is not None else placeholder


def _resolution_default():
    r = _default("resolution", "auto")
    return ('FIXED' if isinstance(r, int) else 'RMSE' if str(r).startswith("rmse:") else
            'DENSITY' if r == "density" else 'AUTO')


def _redraw(self, context):
    for win in getattr(context.window_manager, "windows", []):
        for area in win.screen.areas:
            if area.type == 'VIEW_3D':
                area.tag_redraw()


class MeshColorsSettings(bpy.types.PropertyGroup):
    method: EnumProperty(
        name="Method", default=_default("method", "area").upper(),
        items=[('AREA', "area", "Point samples plus the hat-function average of what they miss"),
               ('POINT', "point", "One bilinear tap per sample"),
               ('FIT', "fit", "L2-optimal colors (conjugate gradients from area)")])
    # The resolution is spelled as everywhere else: an int r, "density", "auto" or "rmse:X".
    resolution: EnumProperty(
        name="Resolution", default=_resolution_default(),
        items=[('AUTO', "auto", "The fewest samples for the core's error target, at most its sample budget per "
                                "covered source texel"),
               ('DENSITY', "density", "Per face, from the source texture's texel density"),
               ('FIXED', "r (fixed)", "One resolution S = 2^r for every face"),
               ('RMSE', "rmse:X (error target)", "The fewest samples whose estimated texture-space RMSE is at most X")])
    fixed_r: IntProperty(name="r", default=_default("fixed_r", 0), min=0, max=10,
                         description="Segments per edge S = 2^r")
    rmse: FloatProperty(name="X (RMSE)", default=_default("target_rmse", 1.0), min=0.01, max=64.0,
                        description="Error target on the 8-bit sRGB scale")
    max_r: IntProperty(name="Max r", default=_default("max_r", 0), min=0, max=10)
    threads: IntProperty(name="Threads", default=_default("threads", 0), min=0, max=256, description="0: all cores")
    measure_error: BoolProperty(name="Measure error", default=True,
                                description="Compute the texture-space error (RMSE/PSNR) after sampling")
    half_float: BoolProperty(name="Half float", default=True,
                             description="Store the images in the .blend as half float (level 0, and the "
                             "samples where stored apart: half the bytes, render within 1e-3 of 32-bit); off: 32-bit float")
    triangulate_ngons: BoolProperty(name="Triangulate n-gons", default=True,
                                    description="Triangulate faces with more than 4 sides in the converted "
                                    "object's mesh (quads stay quads; same undo step); off: skip such objects")
    evaluated_mesh: BoolProperty(name="Evaluated mesh", default=False,
                                 description="Apply the modifier stack (Subdivision, Mirror, Array, ...) into "
                                 "the object's mesh first, as the viewport shows it (same undo step); off: the "
                                 "base mesh is converted")
    force: BoolProperty(name="Force", default=False, description="Convert even when nothing changed")
    preview_mode: EnumProperty(
        name="Preview", default='BILINEAR', update=_redraw,
        items=[('NEAREST', "Nearest", "Nearest texel of the level-0 texture"),
               ('BILINEAR', "Bilinear", "Bilinear filtering of level 0"),
               ('TRILINEAR', "Trilinear", "Trilinear on the mip atlas with 4D coordinates"),
               ('FACE_R', "Face resolution", "Debug: per-face r"),
               ('MIP_LEVEL', "Mip level", "Debug: the mip level chosen per pixel"),
               ('SEAMS', "Edge seams", "Debug: face edges over the bilinear result")])
    lod_bias: FloatProperty(name="LOD bias", default=0.0, min=-4, max=8, update=_redraw)
    export_dir: StringProperty(name="Folder", subtype='DIR_PATH', default="//mesh_colors")
    # export.FILES; the default is export.DEFAULT_FILES (level 0 and the atlas)
    export_files: EnumProperty(
        name="Files", options={'ENUM_FLAG'}, default={'base.png', 'atlas.png'},
        items=[('base.png', "base.png", "Level 0, 8-bit sRGB (what a renderer samples)"),
               ('atlas.png', "atlas.png", "All levels in one image, 8-bit sRGB (trilinear filtering)"),
               ('chain.exr', "chain.exr", "Half-float EXR, the levels as real MIP levels"),
               ('chain.tif', "chain.tif", "32-bit float TIFF, one subimage per level (large)")])
    last_run: StringProperty(name="Last run", default="")

    def resolution_value(self, kind=None):
        """The resolution in the core's spelling: r, "density", "auto" or "rmse:X"."""
        kind = kind or self.resolution
        if kind == 'FIXED':
            return int(self.fixed_r)
        if kind == 'RMSE':
            return "rmse:%r" % float(self.rmse)
        return "auto" if kind == 'AUTO' else "density"

    def options(self):
        """The panel's choices as convert options (meshcolors.SampleOptions fields and the
        add-on's own flags)."""
        return {"method": self.method.lower(), "resolution": self.resolution_value(), "max_r": int(self.max_r),
                "threads": int(self.threads), "measure_error": bool(self.measure_error),
                "half_float": bool(self.half_float), "triangulate_ngons": bool(self.triangulate_ngons),
                "evaluated_mesh": bool(self.evaluated_mesh)}
