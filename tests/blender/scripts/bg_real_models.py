"""Issue 10: models as real files have them, all generated here (no downloads), each converted
by the add-on and rendered original vs converted in Cycles; each also written as a file
(.glb/.obj/.blend) for the command-line converter.

Cases: zero_area (a few faces of zero area in UV, one of zero area in 3D), ngons (convex,
concave and collinear-cornered polygons; with triangulation and without), gltf_wrap (a glTF
exported by Blender with a MIRRORED_REPEAT x CLAMP sampler, imported back), mapping (a Mapping
node with scale, rotation and offset), modifiers (Mirror + Subdivision, evaluated mesh),
pixel_closest / pixel_linear (a 16x16 pixel-art texture, Closest / Linear, on a boat-like hull
with UVs outside [0, 1]).
ARGS: OUT.json WORKDIR [CASE ...]"""
import math
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import _prelude  # noqa: E402
from _prelude import ARGS, RESULT, bpy, np, run, snapshot  # noqa: E402

import bmesh  # noqa: E402
import mesh_colors  # noqa: E402
from mesh_colors.blender import demo, render  # noqa: E402

WORK = ARGS[1]
ONLY = set(ARGS[2:])
RENDER = dict(size=96, samples=8, cameras=2)


def numpy_compat():
    """Blender 3.4's glTF importer uses aliases removed in numpy 1.24."""
    for name, typ in (("bool", bool), ("int", int), ("float", float), ("object", object), ("str", str)):
        if name not in np.__dict__:
            setattr(np, name, typ)


def fresh():
    bpy.ops.wm.read_factory_settings(use_empty=True)


def save_png(name, rgb):
    return _prelude.save_png(WORK, name, rgb)


def smooth_texture(n=128, seed=0):
    y, x = np.mgrid[0:n, 0:n] / n
    r = 0.5 + 0.4 * np.sin(2 * math.pi * (2 * x + seed))
    g = 0.5 + 0.4 * np.cos(2 * math.pi * (3 * y + x))
    b = 0.5 + 0.4 * np.sin(2 * math.pi * (x * y * 4 + seed))
    return np.clip(np.dstack([r, g, b]), 0, 1)


def pixel_art(n=16, seed=3):
    palette = np.array([[0.9, 0.2, 0.1], [0.1, 0.5, 0.9], [0.95, 0.85, 0.2], [0.1, 0.6, 0.2],
                        [0.15, 0.1, 0.2], [0.95, 0.95, 0.9]])
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, len(palette), (n // 2, n // 2)).repeat(2, 0).repeat(2, 1)
    idx[rng.random((n, n)) < 0.25] = rng.integers(0, len(palette))
    return palette[idx]


def material(name, image, chain=None, interpolation='Linear', extension='REPEAT'):
    mat = demo.textured_material(name, image)
    tex = next(n for n in mat.node_tree.nodes if n.type == 'TEX_IMAGE')
    tex.interpolation = interpolation
    tex.extension = extension
    if chain is not None:
        chain(mat.node_tree, tex)
    return mat


def uv_sphere(name, segments=24, rings=12, scale=(1, 1, 1)):
    bpy.ops.mesh.primitive_uv_sphere_add(segments=segments, ring_count=rings, radius=1.0)
    obj = bpy.context.active_object
    obj.name = name
    obj.scale = scale
    bpy.ops.object.transform_apply(scale=True)
    return obj


def uvs_of(me):
    a = np.empty(len(me.loops) * 2, np.float32)
    me.uv_layers.active.data.foreach_get("uv", a)
    return a.reshape(-1, 2)


def set_uvs(me, uv):
    me.uv_layers.active.data.foreach_set("uv", np.asarray(uv, np.float32).ravel())


def export_glb(obj, path):
    bpy.ops.object.select_all(action='DESELECT')
    obj.select_set(True)
    bpy.ops.export_scene.gltf(filepath=path, export_format='GLB', use_selection=True)
    return path


def import_glb(path):
    numpy_compat()
    before = set(bpy.data.objects)
    bpy.ops.import_scene.gltf(filepath=path)
    return [o for o in bpy.data.objects if o not in before and o.type == 'MESH'][0]


def check_and_render(case, obj, render_options=None, **options):
    """Convert, record figures, render original vs converted."""
    t = time.perf_counter()
    f = mesh_colors.convert_object(obj, force=True, **options)
    wall = time.perf_counter() - t
    out = {"options": options, "render_options": dict(RENDER, **(render_options or {})), "status": f["status"], "message": f["message"], "warnings": f.get("warnings", []),
           "changes": f.get("changes", []), "wall_seconds": wall,
           "samples": f.get("samples"), "seconds": f.get("total_seconds"),
           "texture_psnr": f.get("error_psnr"), "degenerate_faces": f.get("degenerate_faces"),
           "face_sizes": sorted(set(p.loop_total for p in obj.data.polygons))}
    if f["status"] == "done":
        from mesh_colors.blender import export
        level0 = np.asarray(export.stored_texture(obj, for_files=False).level(0))
        out["texels_finite"] = bool(np.isfinite(level0).all())
        r = render.render_compare([obj], os.path.join(WORK, "renders", case), prefix=case,
                                  **dict(RENDER, **(render_options or {})))
        out["render_psnr"] = r["psnr"]
        out["render_pixels"] = [c["pixels"] for c in r["cameras"]]
    RESULT.setdefault("cases", {})[case] = out
    return out


# --- cases --------------------------------------------------------------------------------------

def case_zero_area():
    fresh()
    obj = uv_sphere("zero_area", segments=64, rings=32)
    me = obj.data
    img = save_png("zero_area_tex", smooth_texture(128, 0))
    me.materials.append(material("zero_area", img))
    uv = uvs_of(me)
    starts = np.array([p.loop_start for p in me.polygons])
    picked = [300, 301, 700, 1100, 1101, 1500]
    for f in picked:  # all corners of the face at one UV: zero area in UV
        p = me.polygons[f]
        uv[p.loop_start:p.loop_start + p.loop_total] = uv[starts[f]]
    set_uvs(me, uv)
    # one more triangle, of zero area in 3D (collinear corners), with its own UVs
    bm = bmesh.new()
    bm.from_mesh(me)
    vs = [bm.verts.new((x, 0.0, 1.3)) for x in (0.0, 0.1, 0.25)]
    face = bm.faces.new(vs)
    layer = bm.loops.layers.uv.active
    for loop, u in zip(face.loops, ((0.1, 0.1), (0.2, 0.1), (0.15, 0.3))):
        loop[layer].uv = u
    bm.to_mesh(me)
    bm.free()
    RESULT["zero_area_faces"] = len(picked) + 1
    export_glb(obj, os.path.join(WORK, "zero_area.glb"))
    check_and_render("zero_area", obj)


POLYGONS = {
    "convex_hexagon": [(math.cos(a), math.sin(a)) for a in np.linspace(0, 2 * math.pi, 7)[:-1]],
    "concave_L": [(0, 0), (2, 0), (2, 0.8), (0.8, 0.8), (0.8, 2), (0, 2)],
    "concave_star": [((1.0 if k % 2 == 0 else 0.45) * math.cos(k * math.pi / 5),
                      (1.0 if k % 2 == 0 else 0.45) * math.sin(k * math.pi / 5)) for k in range(10)],
    # a convex pentagon with three collinear corners: a fan from corner 1 makes a zero-area triangle
    "collinear": [(2, 1), (1, 1), (0, 1), (0, 0), (2, 0)],
    "quad": [(0, 0), (1.5, 0), (1.5, 1.2), (0, 1.2)],
    "triangle": [(0, 0), (1.5, 0), (0.7, 1.2)],
}


def ngon_object(name):
    bm = bmesh.new()
    layer = bm.loops.layers.uv.new("UVMap")
    x0 = 0.0
    for k, (key, pts) in enumerate(POLYGONS.items()):
        pts = np.array(pts, float)
        pts -= pts.min(0)
        off = np.array([x0 + (k % 3) * 0.0, 0.0])
        row = k // 3
        off = np.array([(k % 3) * 2.6, row * 2.6])
        vs = [bm.verts.new((p[0] + off[0], p[1] + off[1], 0.0)) for p in pts]
        face = bm.faces.new(vs)
        for loop in face.loops:
            co = loop.vert.co
            loop[layer].uv = (co.x * 0.18 + 0.05, co.y * 0.18 + 0.05)
    me = bpy.data.meshes.new(name)
    bm.to_mesh(me)
    bm.free()
    obj = bpy.data.objects.new(name, me)
    bpy.context.scene.collection.objects.link(obj)
    bpy.context.view_layer.objects.active = obj
    return obj


def case_ngons():
    fresh()
    obj = ngon_object("ngons")
    img = save_png("ngons_tex", smooth_texture(128, 1))
    obj.data.materials.append(material("ngons", img))
    RESULT["ngon_input_face_sizes"] = [p.loop_total for p in obj.data.polygons]
    bpy.ops.object.select_all(action='DESELECT')
    obj.select_set(True)
    bpy.ops.wm.obj_export(filepath=os.path.join(WORK, "ngons.obj"), export_selected_objects=True,
                          export_materials=True, path_mode='COPY', export_triangulated_mesh=False,
                          forward_axis='Y', up_axis='Z')
    # without triangulation: skipped, nothing changed
    before = snapshot(obj)
    f = mesh_colors.convert_object(obj, triangulate_ngons=False)
    RESULT["ngons_skip"] = {"status": f["status"], "message": f["message"],
                            "unchanged": snapshot(obj) == before}
    # the operator: default on, one undo step
    bpy.ops.object.select_all(action='DESELECT')
    obj.select_set(True)
    bpy.context.view_layer.objects.active = obj
    core = mesh_colors.core.mc
    out = check_and_render("ngons", obj)
    # the triangulation made no zero-area triangle (the core counts them)
    me = obj.data
    from mesh_colors.blender import extract
    ex = extract.extract(obj)
    d = ex.mesh_data
    mesh = core.Mesh(d.positions, d.face_sizes, d.corner_vertices, d.corner_uvs, allow_degenerate=True)
    out["core_degenerate_after_triangulation"] = int(mesh.degenerate_faces)
    out["faces_after"] = len(me.polygons)
    # the operator (default: triangulate) and its one undo step
    op = ngon_object("ngons_op")
    op.data.materials.append(bpy.data.materials["ngons"])
    for o in bpy.context.scene.objects:
        o.select_set(o.name == "ngons_op")
    bpy.context.view_layer.objects.active = op
    bpy.ops.ed.undo_push(message="before conversion")
    res = {"op": list(bpy.ops.mesh_colors.convert())}
    op = bpy.data.objects["ngons_op"]
    res["sizes_converted"] = sorted(set(p.loop_total for p in op.data.polygons))
    res["converted"] = op.get("mesh_colors") is not None
    # In background mode Blender pushes no undo step for an operator called from Python (see
    # bg_convert.py); push the step the UI would push, then undo it.
    if not bpy.ops.ed.undo.poll():
        bpy.ops.ed.undo_push(message="Convert to Mesh Colors")
    bpy.ops.ed.undo()
    op = bpy.data.objects["ngons_op"]
    res["sizes_undone"] = [p.loop_total for p in op.data.polygons]
    res["converted_undone"] = op.get("mesh_colors") is not None
    RESULT["ngons_operator"] = res


def wrap_chain(tree, tex, modes=("mirror", None)):
    """The glTF importer's emulation of wrap modes per axis (default MIRRORED_REPEAT in S and,
    with the image on Extend, CLAMP in T): the exporter recognises it and writes that sampler."""
    uvn = tree.nodes.new("ShaderNodeUVMap")
    uvn.uv_map = "UVMap"
    sep = tree.nodes.new("ShaderNodeSeparateXYZ")
    com = tree.nodes.new("ShaderNodeCombineXYZ")
    tree.links.new(uvn.outputs["UV"], sep.inputs[0])
    for axis, mode in zip("XY", modes):
        if mode is None:
            tree.links.new(sep.outputs[axis], com.inputs[axis])
            continue
        m = tree.nodes.new("ShaderNodeMath")
        if mode == "mirror":
            m.operation = 'PINGPONG'
            m.inputs[1].default_value = 1.0
        else:
            m.operation = 'WRAP'
            m.inputs[1].default_value = 0.0
            m.inputs[2].default_value = 1.0
        tree.links.new(sep.outputs[axis], m.inputs[0])
        tree.links.new(m.outputs[0], com.inputs[axis])
    tree.links.new(com.outputs[0], tex.inputs["Vector"])


def gltf_roundtrip(case, uv_scale, uv_offset, texture, wraps):
    """A sphere whose image node wraps per axis through the glTF importer's node chain: exported
    to .glb by Blender, imported back (the importer builds the emulation), converted, rendered."""
    fresh()
    obj = uv_sphere(case)
    me = obj.data
    set_uvs(me, uvs_of(me) * np.array(uv_scale) - np.array(uv_offset))  # outside [0, 1] both ways
    img = save_png(case + "_tex", texture)
    me.materials.append(material(case, img, extension='EXTEND', chain=lambda t, x: wrap_chain(t, x, wraps)))
    path = export_glb(obj, os.path.join(WORK, case + ".glb"))
    fresh()
    obj = import_glb(path)
    mat = obj.material_slots[0].material
    RESULT[case + "_nodes"] = sorted(n.bl_idname + ("/" + n.operation if n.type == 'MATH' else "")
                                     for n in mat.node_tree.nodes)
    out = check_and_render(case, obj)
    from mesh_colors.blender import extract
    out["core_wrap"] = [im.wrap for im in extract.extract(obj).images]


def case_gltf_wrap():
    """MIRRORED_REPEAT in S, CLAMP_TO_EDGE in T."""
    gltf_roundtrip("gltf_wrap", (2.6, 1.6), (0.8, 0.3), smooth_texture(128, 2), ("mirror", None))


def case_gltf_repeat_mirror():
    """REPEAT in S and MIRRORED_REPEAT in T: the importer's Math Wrap and Ping-Pong nodes."""
    gltf_roundtrip("gltf_repeat_mirror", (2.2, 2.4), (0.6, 0.7), smooth_texture(128, 8), ("repeat", "mirror"))


def mapping_chain(tree, tex, kind='POINT'):
    uvn = tree.nodes.new("ShaderNodeUVMap")
    uvn.uv_map = "UVMap"
    mp = tree.nodes.new("ShaderNodeMapping")
    mp.vector_type = kind
    mp.inputs["Location"].default_value = (0.15, -0.2, 0.0)
    mp.inputs["Rotation"].default_value = (0.0, 0.0, 0.6)
    mp.inputs["Scale"].default_value = (2.0, 1.5, 1.0)
    tree.links.new(uvn.outputs["UV"], mp.inputs["Vector"])
    tree.links.new(mp.outputs["Vector"], tex.inputs["Vector"])


def case_mapping():
    fresh()
    obj = uv_sphere("mapping")
    img = save_png("mapping_tex", smooth_texture(128, 3))
    obj.data.materials.append(material("mapping", img, chain=mapping_chain))
    export_glb(obj, os.path.join(WORK, "mapping.glb"))
    check_and_render("mapping", obj)


def case_mapping_texture():
    """Type Texture (the inverse transform) and two Mapping nodes in a row (Vector type first)."""
    fresh()
    obj = uv_sphere("mapping_texture")
    img = save_png("mapping_texture_tex", smooth_texture(128, 6))

    def chain(tree, tex):
        mapping_chain(tree, tex, 'TEXTURE')
        first = next(n for n in tree.nodes if n.type == 'MAPPING')
        uvn = next(n for n in tree.nodes if n.type == 'UVMAP')
        vec = tree.nodes.new("ShaderNodeMapping")
        vec.vector_type = 'VECTOR'
        vec.inputs["Rotation"].default_value = (0.0, 0.0, -0.3)
        vec.inputs["Scale"].default_value = (0.8, 1.3, 1.0)
        tree.links.new(uvn.outputs["UV"], vec.inputs["Vector"])
        tree.links.new(vec.outputs["Vector"], first.inputs["Vector"])
    obj.data.materials.append(material("mapping_texture", img, chain=chain))
    # The maps magnify the texture (fewer texels per face): at density_scale 1 density measured
    # 39.2 dB on one camera (the other 61.7), at density_scale 2 43.6 dB: resolution, not the map.
    # The default 'auto' holds these faces (10-22 texels each) at their density level, so the
    # scale reaches them too (67.1 / 43.6 dB; auto judging them by its estimate under its budget
    # of 1.5 samples per texel: 51.3 / 38.3).
    check_and_render("mapping_texture", obj, density_scale=2.0)


def case_modifiers():
    fresh()
    obj = uv_sphere("modifiers", segments=16, rings=8)
    me = obj.data
    bm = bmesh.new()
    bm.from_mesh(me)
    bmesh.ops.delete(bm, geom=[v for v in bm.verts if v.co.x < -1e-4], context='VERTS')
    bm.to_mesh(me)
    bm.free()
    img = save_png("modifiers_tex", smooth_texture(128, 4))
    me.materials.append(material("modifiers", img))
    mirror = obj.modifiers.new("Mirror", 'MIRROR')
    mirror.use_clip = True
    sub = obj.modifiers.new("Subdivision", 'SUBSURF')
    sub.levels = sub.render_levels = 1
    bpy.ops.wm.save_as_mainfile(filepath=os.path.join(WORK, "modifiers.blend"), copy=True)
    # without the option: the base mesh, with the warning
    f = mesh_colors.convert_object(obj, force=True)
    RESULT["modifiers_base"] = {"status": f["status"], "warnings": f.get("warnings", []),
                                "modifiers": [m.type for m in obj.modifiers]}
    mesh_colors.blender.store.restore(obj)
    out = check_and_render("modifiers", obj, evaluated_mesh=True)
    out["modifiers_left"] = [m.type for m in obj.modifiers]
    out["faces"] = len(obj.data.polygons)


def case_array_solidify():
    """Array + Solidify (rim faces whose UVs collapse to zero area), evaluated mesh."""
    fresh()
    bpy.ops.mesh.primitive_grid_add(x_subdivisions=6, y_subdivisions=6, size=1.0)
    obj = bpy.context.active_object
    obj.name = "array_solidify"
    img = save_png("array_solidify_tex", smooth_texture(128, 7))
    obj.data.materials.append(material("array_solidify", img))
    arr = obj.modifiers.new("Array", 'ARRAY')
    arr.count = 3
    arr.relative_offset_displace = (1.1, 0.0, 0.0)
    sol = obj.modifiers.new("Solidify", 'SOLIDIFY')
    sol.thickness = 0.15
    bpy.ops.wm.save_as_mainfile(filepath=os.path.join(WORK, "array_solidify.blend"), copy=True)
    out = check_and_render("array_solidify", obj, evaluated_mesh=True)
    out["modifiers_left"] = [m.type for m in obj.modifiers]
    out["faces"] = len(obj.data.polygons)


def case_extension_cubic(case, extension):
    """The Image Texture's own extension (Extend, or Clip: black outside [0, 1], fading at the
    border as Cycles shows an image without alpha) and Cubic interpolation, with UVs partly
    outside the image; a .blend for the CLI (glTF has neither Clip nor Cubic)."""
    fresh()
    obj = uv_sphere(case)
    me = obj.data
    set_uvs(me, (uvs_of(me) - 0.5) * np.array([1.3, 1.25]) + 0.5)
    img = save_png(case + "_tex", smooth_texture(64, 5))
    me.materials.append(material(case, img, interpolation='Cubic', extension=extension))
    bpy.ops.wm.save_as_mainfile(filepath=os.path.join(WORK, case + ".blend"), copy=True)
    out = check_and_render(case, obj)
    from mesh_colors.blender import extract
    ex = extract.extract(obj)
    out["core_image"] = [[im.wrap, im.interpolation, im.filter_space] for im in ex.images]


def boat(name):
    """A hull: the lower part of a stretched UV sphere, UVs stretched outside [0, 1]."""
    obj = uv_sphere(name, segments=32, rings=16, scale=(2.2, 0.7, 0.55))
    me = obj.data
    bm = bmesh.new()
    bm.from_mesh(me)
    bmesh.ops.delete(bm, geom=[v for v in bm.verts if v.co.z > 0.12], context='VERTS')
    bm.to_mesh(me)
    bm.free()
    set_uvs(me, uvs_of(me) * np.array([3.0, 2.0]) - np.array([0.5, 0.25]))
    return obj


# A 16x16 texture magnified on a hull whose faces each cover ~1.5 texels: density at scale 1
# (about one lattice cell per texel) cannot follow Linear's kinks at texel centres nor Closest's
# steps at texel edges (render PSNR 25 and 20 dB, measured), so these cases ask for a denser
# lattice: density_scale 8 (Linear) and 32 (Closest, steps blur over one lattice cell: the error
# falls only linearly with the cell size), and Closest renders with 64 samples (each sample that
# lands in a blurred band differs by up to a whole step; fewer samples leave that as noise).
# The default 'auto' holds faces of so few texels at their density level, so density_scale sets
# them (auto judging them by its estimate under 1.5 samples per texel rendered 22.7 / 22.6 dB
# Linear and 20.3 / 19.7 Closest).
PIXEL = {"pixel_linear": ('Linear', dict(density_scale=8.0), {}),
         "pixel_closest": ('Closest', dict(density_scale=32.0, max_r=10), dict(samples=64))}


def case_pixel(case):
    interpolation, options, render_options = PIXEL[case]
    fresh()
    obj = boat(case)
    img = save_png(case + "_tex", pixel_art(16))
    obj.data.materials.append(material(case, img, interpolation=interpolation))
    export_glb(obj, os.path.join(WORK, case + ".glb"))
    check_and_render(case, obj, render_options=render_options, **options)


CASES = {
    "zero_area": case_zero_area,
    "ngons": case_ngons,
    "gltf_wrap": case_gltf_wrap,
    "gltf_repeat_mirror": case_gltf_repeat_mirror,
    "mapping": case_mapping,
    "mapping_texture": case_mapping_texture,
    "modifiers": case_modifiers,
    "array_solidify": case_array_solidify,
    "extend_cubic": lambda: case_extension_cubic("extend_cubic", 'EXTEND'),
    "clip_cubic": lambda: case_extension_cubic("clip_cubic", 'CLIP'),
    "pixel_closest": lambda: case_pixel("pixel_closest"),
    "pixel_linear": lambda: case_pixel("pixel_linear"),
}


def main():
    os.makedirs(WORK, exist_ok=True)
    for name, fn in CASES.items():
        if ONLY and name not in ONLY:
            continue
        t = time.perf_counter()
        fn()
        RESULT.setdefault("case_seconds", {})[name] = time.perf_counter() - t


run(main)
