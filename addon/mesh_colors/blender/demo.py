"""Building the built-in demo scene: a UV sphere with two materials (two generated images) and a
torus (quads) with a third, all with UV seams."""
import bpy
import numpy as np

from .. import compat
from ..core import mc
from ..io.demo import pattern


def _image(name, arr):
    h, w = arr.shape[:2]
    img = bpy.data.images.new(name, w, h, alpha=False)
    rgba = np.ones((h, w, 4), np.float32)
    rgba[:, :, :3] = arr[::-1].astype(np.float32) / 255.0
    img.pixels.foreach_set(rgba.ravel())
    img.pack()
    return img


def textured_material(name, image):
    mat = bpy.data.materials.new(name)
    nt = compat.ensure_nodes(mat)
    bsdf = next(n for n in nt.nodes if n.type == 'BSDF_PRINCIPLED')
    tex = nt.nodes.new("ShaderNodeTexImage")
    tex.image = image
    tex.location = (bsdf.location.x - 320, bsdf.location.y)
    nt.links.new(tex.outputs["Color"], bsdf.inputs["Base Color"])
    return mat


def demo_scene():
    """Adds the demo objects to the current scene; returns them."""
    coll = bpy.context.scene.collection
    objs = []
    bpy.ops.mesh.primitive_uv_sphere_add(segments=24, ring_count=12, radius=1.0, location=(-1.3, 0, 0))
    sphere = bpy.context.active_object
    sphere.name = "demo_sphere"
    m0 = textured_material("demo_a", _image("demo_a.png", pattern(512, 0)))
    m1 = textured_material("demo_b", _image("demo_b.png", pattern(256, 1)))
    sphere.data.materials.append(m0)
    sphere.data.materials.append(m1)
    me = sphere.data
    z = np.empty(len(me.polygons) * 3, np.float32)
    me.polygons.foreach_get("center", z)
    mi = (z.reshape(-1, 3)[:, 2] < 0).astype(np.int32)
    me.polygons.foreach_set("material_index", mi)
    me.update()
    objs.append(sphere)
    bpy.ops.mesh.primitive_torus_add(major_radius=0.8, minor_radius=0.3, major_segments=32, minor_segments=12,
                                     location=(1.3, 0, 0))
    torus = bpy.context.active_object
    torus.name = "demo_torus"
    torus.data.materials.append(textured_material("demo_c", _image("demo_c.png", pattern(256, 0))))
    objs.append(torus)
    painted = painted_sphere()
    if painted is not None:
        objs.append(painted)
    for o in objs:
        if o.name not in coll.objects and not o.users_collection:
            coll.objects.link(o)
    return objs


def mesh_from_arrays(name, positions, face_sizes, corner_vertices, corner_uvs):
    """A mesh object from the arrays meshcolors.Mesh takes (foreach_set, no Python loops)."""
    me = bpy.data.meshes.new(name)
    me.vertices.add(len(positions))
    me.vertices.foreach_set("co", np.ascontiguousarray(positions, np.float32).ravel())
    me.loops.add(len(corner_vertices))
    me.loops.foreach_set("vertex_index", np.ascontiguousarray(corner_vertices, np.int32))
    me.polygons.add(len(face_sizes))
    starts = np.concatenate([[0], np.cumsum(face_sizes)[:-1]]).astype(np.int32)
    me.polygons.foreach_set("loop_start", starts)
    if "loop_total" in me.polygons[0].bl_rna.properties and not me.polygons[0].bl_rna.properties["loop_total"].is_readonly:
        me.polygons.foreach_set("loop_total", np.ascontiguousarray(face_sizes, np.int32))
    uv = me.uv_layers.new(name="UVMap")
    uv.data.foreach_set("uv", np.ascontiguousarray(corner_uvs, np.float32).ravel())
    me.update(calc_edges=True)
    me.validate()
    obj = bpy.data.objects.new(name, me)
    bpy.context.scene.collection.objects.link(obj)
    return obj


def painted_sphere():
    """The core package's own demo input (meshcolors.demo_model: a UV sphere with a painted texture),
    or None without the core."""
    if mc is None:
        return None
    arrays = mc.demo_model.sphere()
    tex = mc.demo_model.painted_texture()
    obj = mesh_from_arrays("demo_painted", *arrays)
    obj.location = (0, 2.4, 0)
    obj.data.materials.append(textured_material("demo_painted", _image("demo_painted.png", np.asarray(tex)[:, :, :3])))
    return obj
