"""mesh_colors.preview: a viewport overlay that draws converted objects with their MCT through a
custom GPU shader (``gpu.shader.create_from_info``; no ``bgl``).

Filtering is done in the shader with ``texelFetch`` so it is exactly what the CPU reference
sampler does: nearest and bilinear on level 0, trilinear with 4D coordinates on the mip atlas
(position at level l = u_s / 2^min(l, r_f) + u_d + atlas offset of l, r_f the face's block
resolution: a block stops shrinking at vertex colors; texel centres at +0.5, level from the
screen-space derivatives of u_s), plus debug views: per-face r, chosen mip level, face edges.
Draws only in a GUI session (the gpu module does not work in ``blender -b``).
"""
import json

import bpy
import numpy as np

from . import store

MODES = {'NEAREST': 0, 'BILINEAR': 1, 'TRILINEAR': 2, 'FACE_R': 3, 'MIP_LEVEL': 4, 'SEAMS': 5}

_handle = None
_shader = None
_shader_error = None
_cache = {}

VERT = """
void main()
{
  v_us = us;
  v_ud = ud;
  v_r = r;
  v_block_r = block_r;
  v_bary = bary;
  gl_Position = modelViewProjection * vec4(pos, 1.0);
  gl_Position.z -= 4e-5 * gl_Position.w;
}
"""

FRAG = """
vec4 fetch_at(ivec2 p)
{
  ivec2 sz = textureSize(atlas, 0);
  return texelFetch(atlas, clamp(p, ivec2(0), sz - 1), 0);
}
vec4 mc_nearest(vec2 p) { return fetch_at(ivec2(floor(p))); }
vec4 mc_bilinear(vec2 p)
{
  vec2 q = p - 0.5;
  vec2 fl = floor(q);
  ivec2 i = ivec2(fl);
  vec2 f = q - fl;
  vec4 a = mix(fetch_at(i), fetch_at(i + ivec2(1, 0)), f.x);
  vec4 b = mix(fetch_at(i + ivec2(0, 1)), fetch_at(i + ivec2(1, 1)), f.x);
  return mix(a, b, f.y);
}
vec2 level_pos(int l)
{
  vec4 off = texelFetch(offsets, ivec2(l, 0), 0);
  /* a block shrinks until its face is at vertex colors (level r_f), then keeps its size */
  int lf = min(l, int(floor(v_block_r + 0.5)));
  return v_us / exp2(float(lf)) + v_ud * off.z + off.xy;
}
vec3 ramp(float t)
{
  t = clamp(t, 0.0, 1.0);
  return clamp(vec3(1.5 - abs(4.0 * t - 3.0), 1.5 - abs(4.0 * t - 2.0), 1.5 - abs(4.0 * t - 1.0)), 0.0, 1.0);
}
vec3 to_srgb(vec3 c)
{
  c = clamp(c, 0.0, 1.0);
  return mix(c * 12.92, 1.055 * pow(c, vec3(1.0 / 2.4)) - 0.055, step(0.0031308, c));
}
void main()
{
  vec2 dx = dFdx(v_us), dy = dFdy(v_us);
  float rho = max(length(dx), length(dy));
  float lod = clamp(log2(max(rho, 1e-8)) + lod_bias, 0.0, float(levels - 1));
  vec4 c = vec4(0.0);
  vec3 rgb;
  if (mode == 0) { c = mc_nearest(level_pos(0)); }
  else if (mode == 1 || mode == 5) { c = mc_bilinear(level_pos(0)); }
  else if (mode == 2) {
    int l0 = int(floor(lod));
    int l1 = min(l0 + 1, levels - 1);
    c = mix(mc_bilinear(level_pos(l0)), mc_bilinear(level_pos(l1)), lod - float(l0));
  }
  if (mode == 3) { rgb = pow(ramp(v_r / 8.0), vec3(2.2)); }
  else if (mode == 4) { rgb = pow(ramp(lod / max(float(levels - 1), 1.0)), vec3(2.2)); }
  else { rgb = c.a > 0.0 ? c.rgb / c.a : c.rgb; }
  if (mode == 5) {
    float e = min(v_bary.x, min(v_bary.y, v_bary.z));
    float w = fwidth(e);
    rgb = mix(vec3(1.0, 0.0, 0.03), rgb, smoothstep(0.0, 1.5 * w, e));
  }
  /* Linear light out: the viewport's framebuffer is sRGB-encoded on write (Blender 3.x). Where
     Blender provides blender_srgb_to_framebuffer_space, go through it instead. */
#ifdef USE_FB_SPACE
  fragColor = blender_srgb_to_framebuffer_space(vec4(to_srgb(rgb), 1.0));
#else
  fragColor = vec4(clamp(rgb, 0.0, 1.0), 1.0);
#endif
}
"""


def _create_shader():
    import gpu
    errors = []
    for use_fb_space in (True, False):
        try:
            iface = gpu.types.GPUStageInterfaceInfo("mesh_colors_iface")
            iface.smooth('VEC2', "v_us")
            iface.smooth('VEC2', "v_ud")
            iface.smooth('FLOAT', "v_r")
            iface.smooth('FLOAT', "v_block_r")
            iface.smooth('VEC3', "v_bary")
            info = gpu.types.GPUShaderCreateInfo()
            info.push_constant('MAT4', "modelViewProjection")
            info.push_constant('INT', "mode")
            info.push_constant('INT', "levels")
            info.push_constant('FLOAT', "lod_bias")
            info.sampler(0, 'FLOAT_2D', "atlas")
            info.sampler(1, 'FLOAT_2D', "offsets")
            info.vertex_in(0, 'VEC3', "pos")
            info.vertex_in(1, 'VEC2', "us")
            info.vertex_in(2, 'VEC2', "ud")
            info.vertex_in(3, 'FLOAT', "r")
            info.vertex_in(4, 'VEC3', "bary")
            info.vertex_in(5, 'FLOAT', "block_r")
            info.vertex_out(iface)
            info.fragment_out(0, 'VEC4', "fragColor")
            if use_fb_space:
                info.define("USE_FB_SPACE")
            info.vertex_source(VERT)
            info.fragment_source(FRAG)
            return gpu.shader.create_from_info(info), use_fb_space
        except Exception as exc:  # noqa: BLE001 - try the next variant
            errors.append(str(exc))
    raise RuntimeError("Mesh Colors preview shader failed to compile: " + " | ".join(errors))


def shader():
    global _shader, _shader_error
    if _shader is None and _shader_error is None:
        try:
            _shader = _create_shader()[0]
        except Exception as exc:  # noqa: BLE001
            _shader_error = str(exc)
    return _shader


ATLAS_KEY = "mesh_colors_atlas_of"  # custom property: the conversion hash an atlas image was made for


def atlas_image(obj):
    """The mip atlas image of a converted object for the preview, or None when it cannot be had
    (the object was not converted with samples, or its mesh changed since: the preview then draws
    level 0 only). The conversion does not store the atlas (store.py ATLAS_NOTE): it is packed
    again here from the stored samples, as export does, once per conversion and session, into an
    unpacked float image that has no users, so saving the .blend does not write it. An atlas that
    an older version packed into the .blend is used as it is."""
    info = obj[store.PROP]
    name = info.get("atlas", "") or ""
    img = bpy.data.images.get(name) if name else None
    if img is not None and (img.packed_file is not None or img.get(ATLAS_KEY) == info.get("hash")):
        return img
    from . import export
    try:
        mct = export.stored_texture(obj, for_files=False)
    except ValueError as exc:
        print("Mesh Colors preview: %s: no mip atlas (%s); drawing level 0 only" % (obj.name, exc))
        return None
    a = mct.atlas()
    h, w = a.shape[:2]
    if img is not None:
        bpy.data.images.remove(img)
    img = bpy.data.images.new(name or "MC %s atlas" % obj.name, w, h, alpha=True, float_buffer=True)
    cs = store.linear_colorspace_name()
    if cs:
        img.colorspace_settings.name = cs
    img.alpha_mode = 'PREMUL'
    img.pixels.foreach_set(np.ascontiguousarray(a[::-1], np.float32).ravel())
    img[ATLAS_KEY] = info.get("hash")
    return img


def preview_arrays(obj):
    """Per-triangle-corner arrays for the preview batch (numpy; also used by tests).

    Coordinates are returned in the GPU texture's convention (y up from the bottom row)."""
    me = obj.data
    info = obj[store.PROP]
    me.calc_loop_triangles()
    lt = me.loop_triangles
    n = len(lt)
    loops = np.empty(n * 3, np.int32)
    lt.foreach_get("loops", loops)
    poly = np.empty(n, np.int32)
    lt.foreach_get("polygon_index", poly)
    co = np.empty(len(me.vertices) * 3, np.float32)
    me.vertices.foreach_get("co", co)
    cv = np.empty(len(me.loops), np.int32)
    me.loops.foreach_get("vertex_index", cv)
    pos = co.reshape(-1, 3)[cv[loops]]
    atlas_img = atlas_image(obj) if "mc_u_s" in me.attributes and "mc_u_d" in me.attributes else None
    level0 = bpy.data.images[info["image"]]
    layout = json.loads(info.get("preview_layout", "{}") or "{}")
    nl = len(me.loops)
    if atlas_img is not None and "mc_u_s" in me.attributes and "mc_u_d" in me.attributes and layout:
        us = np.empty(nl * 3, np.float32)  # a 3D vector: a 2D corner attribute would be a UV map
        me.attributes["mc_u_s"].data.foreach_get("vector", us)
        ud = np.empty(len(me.polygons) * 2, np.float32)
        me.attributes["mc_u_d"].data.foreach_get("vector", ud)
        us, ud = us.reshape(-1, 3)[:, :2], ud.reshape(-1, 2)
        us = us[loops]
        ud = ud[poly].repeat(3, axis=0)
        offsets = np.array(layout["offsets"], np.float32).reshape(-1, 2)
        tex_img = atlas_img
        ud_scale = 1.0
    else:  # level 0 only: the MeshColors UVs in level-0 texels
        uv = np.empty(nl * 2, np.float32)
        me.uv_layers[store.UV_NAME].data.foreach_get("uv", uv)
        w, h = level0.size[:]
        us = (uv.reshape(-1, 2) * np.array([w, h], np.float32))[loops]
        ud = np.zeros_like(us)
        offsets = np.zeros((1, 2), np.float32)
        tex_img = level0
        ud_scale = 0.0
    r = np.zeros(n * 3, np.float32)
    if "mc_r" in me.attributes:
        rr = np.empty(len(me.polygons), np.int32)
        me.attributes["mc_r"].data.foreach_get("value", rr)
        r = rr[poly].repeat(3).astype(np.float32)
    # The level where each face's block stops shrinking (u_s / 2^min(l, block_r) + u_d). Objects
    # converted before blocks kept their size have no attribute: their layout shrinks every block
    # at every stored level, which a large block_r reproduces.
    block_r = np.full(n * 3, 64.0, np.float32)
    if "mc_block_r" in me.attributes:
        br = np.empty(len(me.polygons), np.int32)
        me.attributes["mc_block_r"].data.foreach_get("value", br)
        block_r = br[poly].repeat(3).astype(np.float32)
    bary = np.tile(np.eye(3, dtype=np.float32), (n, 1))
    return dict(pos=pos, us=np.ascontiguousarray(us, np.float32), ud=np.ascontiguousarray(ud, np.float32),
                r=r, block_r=block_r, bary=bary, offsets=offsets, ud_scale=ud_scale, image=tex_img)


def _entry(obj):
    import gpu
    from gpu_extras.batch import batch_for_shader
    info = obj[store.PROP]
    key = (info.get("hash"), info.get("image"), info.get("atlas"), obj.data.name)
    e = _cache.get(obj.name)
    if e is not None and e["key"] == key:
        return e
    a = preview_arrays(obj)
    sh = shader()
    batch = batch_for_shader(sh, 'TRIS', {k: a[k] for k in ("pos", "us", "ud", "r", "bary", "block_r")})
    offs = a["offsets"]
    nlev = len(offs)
    buf = np.zeros((nlev, 4), np.float32)
    buf[:, :2] = offs
    buf[:, 2] = a["ud_scale"]
    off_tex = gpu.types.GPUTexture((nlev, 1), format='RGBA32F',
                                   data=gpu.types.Buffer('FLOAT', nlev * 4, buf.ravel().tolist()))
    img = a["image"]
    if hasattr(img, "use_half_precision"):
        img.use_half_precision = False
    e = dict(key=key, batch=batch, offsets=off_tex, levels=nlev, image=img.name)
    _cache[obj.name] = e
    return e


_reported = set()


def _draw():
    import gpu
    context = bpy.context
    sh = shader()
    if sh is None:
        if _shader_error not in _reported:
            _reported.add(_shader_error)
            print(_shader_error)
        return
    s = context.scene.mesh_colors
    rv3d = context.region_data
    if rv3d is None:
        return
    gpu.state.depth_test_set('LESS_EQUAL')
    gpu.state.depth_mask_set(True)
    try:
        for obj in context.visible_objects:
            if obj.type != 'MESH' or obj.get(store.PROP) is None:
                continue
            try:
                e = _entry(obj)
                img = bpy.data.images[e["image"]]
                tex = gpu.texture.from_image(img)
            except Exception as exc:  # noqa: BLE001 - report once, keep drawing the others
                msg = "Mesh Colors preview: %s: %s" % (obj.name, exc)
                if msg not in _reported:
                    _reported.add(msg)
                    print(msg)
                continue
            sh.bind()
            sh.uniform_float("modelViewProjection", rv3d.perspective_matrix @ obj.matrix_world)
            sh.uniform_int("mode", MODES.get(s.preview_mode, 1))
            sh.uniform_int("levels", e["levels"])
            sh.uniform_float("lod_bias", s.lod_bias)
            sh.uniform_sampler("atlas", tex)
            sh.uniform_sampler("offsets", e["offsets"])
            e["batch"].draw(sh)
    finally:
        gpu.state.depth_test_set('NONE')
        gpu.state.depth_mask_set(False)


def is_running():
    return _handle is not None


def start():
    global _handle
    if _handle is None:
        _handle = bpy.types.SpaceView3D.draw_handler_add(_draw, (), 'WINDOW', 'POST_VIEW')


def stop():
    global _handle
    if _handle is not None:
        bpy.types.SpaceView3D.draw_handler_remove(_handle, 'WINDOW')
        _handle = None
    _cache.clear()


def _redraw_all(context):
    for win in context.window_manager.windows:
        for area in win.screen.areas:
            if area.type == 'VIEW_3D':
                area.tag_redraw()


class MESH_COLORS_OT_preview(bpy.types.Operator):
    """Draw converted objects through the mesh color texture shader (toggle)"""
    bl_idname = "mesh_colors.preview"
    bl_label = "Mesh Colors Preview"

    action: bpy.props.EnumProperty(items=[('TOGGLE', "Toggle", ""), ('START', "Start", ""), ('STOP', "Stop", "")],
                                   default='TOGGLE')
    mode: bpy.props.EnumProperty(items=[('KEEP', "Keep", "")] + [(k, k.title(), "") for k in MODES], default='KEEP')

    def execute(self, context):
        if bpy.app.background:
            self.report({'WARNING'}, "The preview needs a window (the gpu module does not draw in background mode)")
            return {'CANCELLED'}
        if self.mode != 'KEEP':
            context.scene.mesh_colors.preview_mode = self.mode
        if self.action == 'STOP' or (self.action == 'TOGGLE' and is_running()):
            stop()
        else:
            if shader() is None:
                self.report({'ERROR'}, _shader_error or "shader unavailable")
                return {'CANCELLED'}
            start()
        _redraw_all(context)
        return {'FINISHED'}


classes = (MESH_COLORS_OT_preview,)
