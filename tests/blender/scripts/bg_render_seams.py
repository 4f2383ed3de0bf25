"""Seams in an actual Cycles render: an orthographic close-up of a converted mesh rendered with one
sample per pixel at the pixel centre (filter width 0.01) into the diffuse-color pass (the base
color itself: no lighting, no noise), compared per pixel with the mesh colors evaluated (core,
linear filter) and with the MCT reference sampler (bilinear, base image) at the surface point
under the pixel centre. Done for the level 0
the add-on stores, as 32-bit float and as half float (the default), and for an 8-bit sRGB PNG of
the same layout (which Cycles filters in sRGB space), split
into pixels near a face edge and interior ones.
ARGS: OUT.json MODEL.obj TEXTURE.png WORKDIR"""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _prelude import ARGS, RESULT, bpy, import_obj, np, run, textured_material  # noqa: E402

import mesh_colors  # noqa: E402
from mathutils import Vector  # noqa: E402
from mesh_colors.blender import export, store  # noqa: E402

SIZE = 160


def render_diffcol(scene, path):
    scene.render.filepath = path
    bpy.ops.render.render(write_still=True)
    import OpenImageIO as oiio
    inp = oiio.ImageInput.open(path)
    spec = inp.spec()
    names = list(spec.channelnames)
    px = inp.read_image(oiio.FLOAT)
    inp.close()
    idx = [next(i for i, n in enumerate(names) if n.endswith("DiffCol." + c)) for c in "RGB"]
    return px[:, :, idx]


def main():
    model, texture, work = ARGS[1], ARGS[2], ARGS[3]
    os.makedirs(work, exist_ok=True)
    bpy.ops.wm.read_factory_settings(use_empty=True)
    obj = import_obj(model)
    obj.data.materials.append(textured_material("source", texture))
    # 32-bit: level 0 packed again from the stored samples is then the conversion's own, exactly
    # (test_export_stored.py); its half-float copy is what the default (half_float) stores
    f = mesh_colors.convert_object(obj, resolution=3, measure_error=False, half_float=False)
    RESULT["status"] = f["status"]
    mct = export.stored_texture(obj, for_files=False)  # the layout of the images in the .blend
    colors = mct.colors
    scene = bpy.context.scene
    # an orthographic close-up of the flank
    centre = sum((obj.matrix_world @ Vector(c) for c in obj.bound_box), Vector()) / 8
    cam = bpy.data.objects.new("cam", bpy.data.cameras.new("cam"))
    scene.collection.objects.link(cam)
    cam.data.type = 'ORTHO'
    cam.data.ortho_scale = 0.25
    cam.location = centre + Vector((0, -3, 0.1))
    cam.rotation_euler = (Vector((0, 1, 0))).to_track_quat('-Z', 'Y').to_euler()
    scene.camera = cam
    r = scene.render
    r.engine = 'CYCLES'
    scene.cycles.samples = 1
    scene.cycles.use_denoising = False
    scene.cycles.use_adaptive_sampling = False
    scene.cycles.filter_width = 0.01
    scene.cycles.device = 'CPU'
    r.resolution_x = r.resolution_y = SIZE
    r.resolution_percentage = 100
    r.film_transparent = True
    r.image_settings.file_format = 'OPEN_EXR_MULTILAYER'
    r.image_settings.color_depth = '32'
    bpy.context.view_layer.use_pass_diffuse_color = True

    # the surface point under every pixel centre
    bpy.context.view_layer.update()  # matrix_world of the new camera
    frame = [cam.matrix_world @ v for v in cam.data.view_frame(scene=scene)]  # tr, br, bl, tl
    tr, br, bl, tl = frame
    d = (cam.matrix_world.to_3x3() @ Vector((0, 0, -1))).normalized()
    inv = obj.matrix_world.inverted()
    me = obj.data
    co = np.empty(len(me.vertices) * 3, np.float32)
    me.vertices.foreach_get("co", co)
    co = co.reshape(-1, 3)
    cv = np.empty(len(me.loops), np.int32)
    me.loops.foreach_get("vertex_index", cv)
    rows = []
    for j in range(SIZE):
        v = 1 - (j + 0.5) / SIZE
        for i in range(SIZE):
            u = (i + 0.5) / SIZE
            p = bl + (br - bl) * u + (tl - bl) * v
            ok, loc, nrm, face = obj.ray_cast(inv @ (p - d * 5), inv.to_3x3() @ d)
            if not ok:
                continue
            P = co[cv[3 * face:3 * face + 3]]
            loc = np.array(loc)
            T = np.stack([P[1] - P[0], P[2] - P[0]], 1)
            b, *_ = np.linalg.lstsq(T, loc - P[0], rcond=None)
            rows.append((j, i, face, b[0], b[1]))
    rows = np.array(rows)
    jj, ii, faces = rows[:, 0].astype(int), rows[:, 1].astype(int), rows[:, 2].astype(np.uint32)
    bc = np.clip(rows[:, 3:5], 0, 1).astype(np.float32)
    ref_lattice = colors.evaluate(faces, bc, "linear")[:, :3]
    ref_float = mct.sample(faces, bc, None, filter="bilinear", container="base")[:, :3]
    ref_u8 = mct.sample(faces, bc, None, filter="bilinear", container="base", u8=True)[:, :3]
    ref = ref_float
    b0 = 1 - bc.sum(1)
    edge_dist = np.minimum(np.minimum(bc[:, 0], bc[:, 1]), b0) * 8  # in lattice cells (S = 8)
    near = edge_dist < 1.0
    interior = edge_dist > 1.0
    RESULT["pixels"] = int(len(rows))
    RESULT["near_edge_pixels"] = int(near.sum())

    # the level 0 the add-on stores as 32-bit float and as half float (the default), then an 8-bit
    # sRGB PNG of the same layout
    info = obj[store.PROP]
    f32 = bpy.data.images[info["image"]]
    f16 = store.float_image("seams half", mct.level(0), half=True)
    RESULT["half_vs_float32_texels"] = float(np.abs(store.image_pixels(f16) - store.image_pixels(f32)).max())
    png = os.path.join(work, "base8.png")
    mct.write(png)
    img8 = bpy.data.images.load(png)
    img8.colorspace_settings.name = "sRGB"
    out = {}
    for name, img in (("float32", f32), ("half", f16), ("u8_srgb", img8)):
        for slot in obj.material_slots:
            for n in slot.material.node_tree.nodes:
                if n.type == 'TEX_IMAGE':
                    n.image = img
        px = render_diffcol(scene, os.path.join(work, "diffcol_%s.exr" % name))
        got = px[jj, ii]
        rr = ref_u8 if name == "u8_srgb" else ref_float
        if os.environ.get("MC_DEBUG"):
            dbg = np.zeros((SIZE, SIZE, 3), np.float32)
            dbg[jj, ii] = ref
            np.save(os.path.join(work, "ref.npy"), dbg)
            np.save(os.path.join(work, "got_%s.npy" % name), px)
        e = np.abs(got - rr).max(1)
        el = np.abs(got - ref_lattice).max(1)
        out[name] = {"max_near_edge": float(e[near].max()), "max_interior": float(e[interior].max()),
                     "p99_near_edge": float(np.percentile(e[near], 99)), "mean": float(e.mean()),
                     "vs_lattice_mean": float(el.mean()), "vs_lattice_max": float(el.max())}
    RESULT["render_vs_mesh_colors"] = out


run(main)
