"""Mesh Colors: convert UV-textured models to mesh colors and seam-free mesh color textures.

Legacy add-on metadata (bl_info) for Blender 3.x/4.0/4.1 and blender_manifest.toml for the
extension system of 4.2+ sit side by side. The compiled ``meshcolors`` package is vendored in
this folder by scripts/build_addon.py; when it is missing or built for another Python, the add-on
still registers and its panel says what is wrong (no traceback).

Scripts: ``mesh_colors.convert_object(obj, **options)`` returns the figures as a dict.
"""

bl_info = {
    "name": "Mesh Colors",
    "author": "meshcolors project",
    "version": (0, 1, 0),
    "blender": (3, 4, 0),
    "location": "View3D > Sidebar > Mesh Colors",
    "description": "Convert UV-textured meshes to seam-free mesh color textures; preview their filtering",
    "category": "Material",
}


def convert_object(obj, force=False, **options):
    """Convert one mesh object; see mesh_colors.blender.convert.convert_object."""
    from .blender.convert import convert_object as _convert_object
    return _convert_object(obj, force=force, **options)


def core_status():
    """(ok, message): whether the compiled meshcolors package loads in this Blender."""
    from .core import status
    return status()


def register():
    from . import blender
    blender.register()
    ok, msg = core_status()
    if not ok:
        print("Mesh Colors: " + msg)


def unregister():
    from . import blender
    blender.unregister()
