"""GUI (run under xvfb-run with a .blend on the command line): the preview overlay draws; the
pixels of nearest, bilinear and trilinear differ as expected and agree with the CPU reference at
chosen pixels. The region's framebuffer is read in a POST_PIXEL handler (after the overlay).
ARGS: OUT.json OBJECT_NAME SHOT_DIR"""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _prelude import ARGS, RESULT, bpy, np, write  # noqa: E402

import gpu  # noqa: E402
from bpy_extras import view3d_utils  # noqa: E402
from mathutils import geometry  # noqa: E402

from mesh_colors.blender import preview, store  # noqa: E402
import shader_reference as ref  # noqa: E402 (the shader's numpy twin, beside this script)

OBJ = ARGS[1]
SHOTS = ARGS[2]
MODES = ["NEAREST", "BILINEAR", "TRILINEAR", "FACE_R", "MIP_LEVEL", "SEAMS"]
# Then the far view (the view distance FAR times larger): trilinear must pick coarser levels.
FAR = 12.0
CAPTURES = [(m, m, False) for m in MODES] + [("TRILINEAR_FAR", "TRILINEAR", True), ("MIP_LEVEL_FAR", "MIP_LEVEL", True)]
captured = {}
state = {"step": 0, "want": None, "frames": 0}


def grab():
    if state["want"] is None:
        return
    region = bpy.context.region
    fb = gpu.state.active_framebuffer_get()
    buf = fb.read_color(0, 0, region.width, region.height, 4, 0, 'UBYTE')
    try:
        a = np.frombuffer(buf, np.uint8).copy()
    except (TypeError, BufferError, ValueError):
        buf.dimensions = region.width * region.height * 4
        a = np.array(buf.to_list(), np.uint8)
    captured[state["want"]] = a.reshape(region.height, region.width, 4)
    state["want"] = None


def view():
    for win in bpy.context.window_manager.windows:
        for area in win.screen.areas:
            if area.type == 'VIEW_3D':
                region = next(r for r in area.regions if r.type == 'WINDOW')
                return win, area, region
    raise RuntimeError("no 3D view")


def save_png(path, rgba):
    img = bpy.data.images.new(os.path.basename(path), rgba.shape[1], rgba.shape[0], alpha=True)
    img.pixels.foreach_set((rgba.astype(np.float32) / 255.0).ravel())
    img.filepath_raw = path
    img.file_format = 'PNG'
    img.save()
    bpy.data.images.remove(img)


def predictions(region, rv3d, obj, step=7):
    """Reference colors at chosen pixels: a grid of pixels whose ray hits the interior of a face."""
    a = preview.preview_arrays(obj)
    me = obj.data
    n = len(me.loop_triangles)
    poly = np.empty(n, np.int32)
    me.loop_triangles.foreach_get("polygon_index", poly)
    tris_of = {}
    for t, p in enumerate(poly):
        tris_of.setdefault(int(p), []).append(t)
    pos = a["pos"].reshape(n, 3, 3)
    us = a["us"].reshape(n, 3, 2)
    ud = a["ud"].reshape(n, 3, 2)[:, 0]
    block_r = a["block_r"].reshape(n, 3)[:, 0]
    inv = obj.matrix_world.inverted()
    img = store.image_pixels(a["image"])[::-1].astype(np.float64)  # bottom row first, like the GPU texture

    def us_at(t, px, py):
        o = view3d_utils.region_2d_to_origin_3d(region, rv3d, (px, py))
        d = view3d_utils.region_2d_to_vector_3d(region, rv3d, (px, py))
        o, d = inv @ o, (inv.to_3x3() @ d).normalized()
        P = [pos[t, k] for k in range(3)]
        from mathutils import Vector
        P = [Vector(p) for p in P]
        hit = geometry.intersect_line_plane(o, o + d, P[0], (P[1] - P[0]).cross(P[2] - P[0]))
        if hit is None:
            return None, None
        b = geometry.barycentric_transform(hit, P[0], P[1], P[2], Vector((1, 0, 0)), Vector((0, 1, 0)),
                                           Vector((0, 0, 1)))
        return np.array(b), (b[0] * us[t, 0] + b[1] * us[t, 1] + b[2] * us[t, 2])

    rows = []
    for y in range(step // 2, region.height, step):
        for x in range(step // 2, region.width, step):
            px, py = x + 0.5, y + 0.5
            o = view3d_utils.region_2d_to_origin_3d(region, rv3d, (px, py))
            d = view3d_utils.region_2d_to_vector_3d(region, rv3d, (px, py))
            ok, loc, nrm, face = obj.ray_cast(inv @ o, (inv.to_3x3() @ d).normalized())
            if not ok:
                continue
            for t in tris_of.get(face, []):
                b, u = us_at(t, px, py)
                if b is None or b.min() < 0.03:
                    continue
                _, ux = us_at(t, px + 1, py)
                _, uy = us_at(t, px, py + 1)
                rho = max(np.linalg.norm(ux - u), np.linalg.norm(uy - u))
                rows.append((x, y, t, u[0], u[1], ud[t, 0], ud[t, 1], rho, block_r[t]))
                break
    rows = np.array(rows, np.float64)
    xs, ys = rows[:, 0].astype(int), rows[:, 1].astype(int)
    u, udd, rho = rows[:, 3:5], rows[:, 5:7], rows[:, 7]
    bias = bpy.context.scene.mesh_colors.lod_bias
    lod = np.log2(np.maximum(rho, 1e-8)) + bias
    offs = a["offsets"]
    s = a["ud_scale"]
    RESULT["levels"] = int(len(offs))
    block_r = rows[:, 8]
    pred = {
        "NEAREST": ref.display(ref.nearest(img, ref.level_pos(u, udd, offs, 0, s))),
        "BILINEAR": ref.display(ref.bilinear(img, ref.level_pos(u, udd, offs, 0, s))),
        "TRILINEAR": ref.display(ref.trilinear(img, u, udd, offs, lod, s, block_r)),
    }
    return xs, ys, pred, lod


def tick():
    win, area, region = view()
    st = state["step"]
    with bpy.context.temp_override(window=win, area=area, region=region):
        if st == 0:
            space = area.spaces[0]
            space.shading.type = 'SOLID'
            space.overlay.show_overlays = False
            # draw the add-on's panel in the sidebar's default tab, so a draw error would show
            from mesh_colors.blender import panel
            bpy.utils.unregister_class(panel.MESH_COLORS_PT_panel)
            panel.MESH_COLORS_PT_panel.bl_category = "Item"
            bpy.utils.register_class(panel.MESH_COLORS_PT_panel)
            space.show_region_ui = True
            obj = bpy.data.objects[OBJ]
            for o in bpy.context.scene.objects:
                o.select_set(o == obj)
            bpy.context.view_layer.objects.active = obj
            bpy.ops.view3d.view_selected()
            state["handle"] = bpy.types.SpaceView3D.draw_handler_add(grab, (), 'WINDOW', 'POST_PIXEL')
            RESULT["start"] = list(bpy.ops.mesh_colors.preview(action='START', mode=MODES[0]))
            RESULT["shader_error"] = preview._shader_error
            state["step"] = 1
            return 0.5
        k = st - 1
        if k < len(CAPTURES):
            name, mode, far = CAPTURES[k]
            rv3d = area.spaces[0].region_3d
            if "near_distance" not in state:
                state["near_distance"] = rv3d.view_distance
            want_d = state["near_distance"] * (FAR if far else 1.0)
            if abs(rv3d.view_distance - want_d) > 1e-6:
                rv3d.view_distance = want_d
                area.tag_redraw()
                return 0.3
            if state["want"] is None and name not in captured:
                bpy.context.scene.mesh_colors.preview_mode = mode  # the update callback redraws
                state["want"] = name
                area.tag_redraw()
                return 0.3
            if name in captured:
                state["step"] += 1
                return 0.05
            area.tag_redraw()
            return 0.2
        area.spaces[0].region_3d.view_distance = state["near_distance"]
        # all captured: off image, compare
        bpy.ops.mesh_colors.preview(action='STOP')
        state["want"] = "OFF"
        area.tag_redraw()
        state["step"] = 100
        return 0.5
    return None


def finish():
    win, area, region = view()
    if "OFF" not in captured:
        area.tag_redraw()
        return 0.2
    try:
        with bpy.context.temp_override(window=win, area=area, region=region):
            analyse(region, area.spaces[0].region_3d)
    except Exception:  # noqa: BLE001
        import traceback
        RESULT["traceback"] = traceback.format_exc()
    write()
    bpy.ops.wm.quit_blender()
    return None


def analyse(region, rv3d):
    os.makedirs(SHOTS, exist_ok=True)
    for m, a in captured.items():
        save_png(os.path.join(SHOTS, "preview_%s.png" % m.lower()), a)
    c = {m: captured[m][:, :, :3].astype(np.float64) for m in captured}
    RESULT["region"] = [region.width, region.height]

    def diff(a, b):
        return float(np.abs(c[a] - c[b]).mean())
    RESULT["diff"] = {"%s-%s" % (a, b): diff(a, b) for a, b in
                      [("NEAREST", "BILINEAR"), ("BILINEAR", "TRILINEAR"), ("NEAREST", "TRILINEAR"),
                       ("OFF", "BILINEAR"), ("FACE_R", "BILINEAR"), ("MIP_LEVEL", "BILINEAR"),
                       ("SEAMS", "BILINEAR")]}
    obj = bpy.data.objects[OBJ]
    xs, ys, pred, lod = predictions(region, rv3d, obj)
    RESULT["pixels_checked"] = int(len(xs))
    RESULT["lod"] = {"min": float(lod.min()), "max": float(lod.max()), "mean": float(lod.mean())}
    # The far view, predicted from the same geometry seen FAR times farther away.
    near = rv3d.view_distance
    rv3d.view_distance = near * FAR
    rv3d.update()
    fxs, fys, fpred, flod = predictions(region, rv3d, obj, step=2)
    rv3d.view_distance = near
    rv3d.update()
    RESULT["pixels_checked_far"] = int(len(fxs))
    RESULT["lod_far"] = {"min": float(flod.min()), "max": float(flod.max()), "mean": float(flod.mean()),
                         "histogram": np.bincount(np.clip(np.floor(flod), 0, 64).astype(int)).tolist()}
    RESULT["diff"]["MIP_LEVEL-MIP_LEVEL_FAR"] = float(np.abs(c["MIP_LEVEL"] - c["MIP_LEVEL_FAR"]).mean())
    RESULT["agreement"] = {}
    checks = [(m, p, xs, ys) for m, p in pred.items()] + [("TRILINEAR_FAR", fpred["TRILINEAR"], fxs, fys)]
    for m, p, xs, ys in checks:
        got = c[m][ys, xs] / 255.0
        e = np.abs(got - p).max(axis=1) * 255.0
        RESULT.setdefault("samples", {})[m] = [[int(xs[i]), int(ys[i])] + list(np.round(got[i] * 255, 1)) + list(np.round(p[i] * 255, 1)) for i in range(0, len(xs), max(1, len(xs) // 8))]
        RESULT["agreement"][m] = {"median": float(np.median(e)), "p90": float(np.percentile(e, 90)),
                                  "max": float(e.max()), "within_2": float(np.mean(e <= 2.0))}


def run_all():
    r = tick()
    if r is None and state["step"] == 100:
        return None
    return r


import time  # noqa: E402
T0 = time.time()


def driver():
    if time.time() - T0 > 60:
        RESULT["traceback"] = "timed out waiting for the viewport (step %d, captured %s)" % (state["step"], sorted(captured))
        write()
        bpy.ops.wm.quit_blender()
        return None
    if state["step"] >= 100:
        bpy.app.timers.register(finish, first_interval=0.3)
        return None
    return tick() or 0.2


bpy.app.timers.register(driver, first_interval=1.0)
