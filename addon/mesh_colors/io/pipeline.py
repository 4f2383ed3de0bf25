"""The add-on's conversion without bpy: Blender's arrays in, the arrays to store out.

The work itself is ``meshcolors.convert`` (sample, measure, pack); this module only maps what
the add-on holds (arrays read with foreach_get, the panel's options) onto it, and its result onto
what store.py writes into the .blend. ``content_hash`` is the key of the "unchanged re-run" check.
"""
import hashlib
from dataclasses import dataclass, field

import numpy as np

from ..core import require

PIPELINE_VERSION = 3


@dataclass
class MeshData:
    """A mesh as the core takes it (the arrays come from foreach_get)."""
    name: str
    positions: np.ndarray        # (V,3) float32
    face_sizes: np.ndarray       # (F,) int32, 3 or 4 (n-gons are triangulated or refused before this)
    corner_vertices: np.ndarray  # (C,) int32
    corner_uvs: np.ndarray       # (C,2) float32
    face_image: np.ndarray       # (F,) int32


@dataclass
class ImageData:
    name: str
    array: np.ndarray            # HxWxC, row 0 = top; uint8 or float32
    colorspace: str = "srgb"
    wrap: object = "repeat"      # a name, or (u, v) names: repeat | mirror | clamp | clip
    interpolation: str = "linear"  # linear | closest | cubic (the Image Texture's, as Cycles filters)
    filter_space: str = "linear"   # encoded: taps interpolate sRGB codes (Cycles, 8-bit sRGB images)


@dataclass
class MapData:
    """One more map of the mesh (issue 11): a Principled BSDF input's images, sampled into the
    same layout as the base color. Same faces and corners as the MeshData; its own UVs and face
    images (each material slot's image node of that input, a constant where a slot has none)."""
    name: str                    # the inputs it feeds, e.g. "Roughness+Metallic"
    corner_uvs: np.ndarray       # (C,2) float32
    face_image: np.ndarray       # (F,) int32 into images
    images: list                 # ImageData
    data: bool = False           # numbers, not colours: stored linear, read as Non-Color
    normal_map: str = ""         # "tangent": decoded with the tangents into object space
    corner_tangents: np.ndarray = None  # (C,4) MikkTSpace xyz + bitangent sign (tangent maps)
    corner_normals: np.ndarray = None   # (C,3)


@dataclass
class Settings:
    """What a conversion is asked to do: the core's options plus what only the add-on does."""
    sample: object               # meshcolors.SampleOptions
    texture: object              # meshcolors.TextureOptions
    measure_error: bool = True   # texture-space error after sampling (figures)
    # The images in the .blend (level 0; samples where stored apart) as half instead of 32-bit float (half
    # the raw bytes); the render's seam stays <= 1e-3 (measured, blender/store.py HALF_NOTE).
    half_float: bool = True
    # Blender-side preparation of the converted object (blender/convert.py, one undo step):
    triangulate_ngons: bool = True   # triangulate faces with more than 4 sides (quads stay); else skip
    evaluated_mesh: bool = False     # apply the modifier stack into the object's mesh first

    def key(self):
        """What the result depends on (threads does not: results are deterministic)."""
        return "%r|%r|%d|%d" % (self.sample.replace(threads=0), self.texture.replace(threads=0),
                                self.measure_error, self.half_float)

    # the add-on's own flags (not core options), each True or False
    FLAGS = ("measure_error", "half_float", "triangulate_ngons", "evaluated_mesh")


def default_settings(**overrides):
    """Settings from the core's defaults, the add-on's choice for textures in the .blend
    (float images: no 8-bit adjustment, see TextureOptions.adjust_8bit), and `overrides`:
    names of SampleOptions or TextureOptions fields, measure_error, half_float, triangulate_ngons,
    evaluated_mesh."""
    mc = require()
    s = Settings(mc.SampleOptions(), mc.TextureOptions(adjust_8bit=False))
    for k, v in overrides.items():
        if k in Settings.FLAGS:
            if not isinstance(v, (bool, np.bool_)):
                raise ValueError("%s must be True or False, not %r" % (k, v))
            setattr(s, k, bool(v))
        elif k in mc.SampleOptions.fields:
            s.sample = s.sample.replace(**{k: v})
        elif k in mc.TextureOptions.fields:
            s.texture = s.texture.replace(**{k: v})
        else:
            raise ValueError("unknown option %r (known: %s, %s)"
                             % (k, ", ".join(mc.SampleOptions.fields + mc.TextureOptions.fields), ", ".join(Settings.FLAGS)))
    return s


def content_hash(mesh_data, images, settings, maps=()):
    h = hashlib.blake2b(digest_size=20)
    h.update(("v%d|" % PIPELINE_VERSION).encode())
    h.update(settings.key().encode())
    for a in (mesh_data.positions, mesh_data.face_sizes, mesh_data.corner_vertices,
              mesh_data.corner_uvs, mesh_data.face_image):
        a = np.ascontiguousarray(a)
        h.update(str((a.dtype.str, a.shape)).encode())
        h.update(a.tobytes())
    for im in images:
        a = np.ascontiguousarray(im.array)
        h.update(str((a.dtype.str, a.shape, im.colorspace, im.wrap, im.interpolation, im.filter_space)).encode())
        h.update(a.tobytes())
    for m in maps:
        h.update(("map|%s|%d|%s" % (m.name, m.data, m.normal_map)).encode())
        for a in (m.corner_uvs, m.face_image, m.corner_tangents, m.corner_normals):
            if a is not None:
                h.update(np.ascontiguousarray(a).tobytes())
        for im in m.images:
            a = np.ascontiguousarray(im.array)
            h.update(str((a.dtype.str, a.shape, im.colorspace, im.wrap, im.interpolation, im.filter_space)).encode())
            h.update(a.tobytes())
    return h.hexdigest()


def topology_hash(face_sizes, corner_vertices):
    """Key of what export needs unchanged since the conversion: the faces and their corners."""
    h = hashlib.blake2b(digest_size=16)
    for a in (face_sizes, corner_vertices):
        h.update(np.ascontiguousarray(a, np.int32).tobytes())
    return h.hexdigest()


@dataclass
class Result:
    """What store.py writes. Per-corner and per-face arrays are per input corner and face (the
    core keeps triangles and quads as they are)."""
    uv: np.ndarray               # (C,2) level-0 UV into level0, origin bottom-left
    level0: np.ndarray           # HxWx4 float32 linear premultiplied, row 0 top
    atlas_offsets: list          # per level (x, y) texel offsets in the atlas, y up
    level_sizes: list            # per level (w, h)
    u_s: np.ndarray              # (C,2) per corner, level-0 texels
    u_d: np.ndarray              # (F,2) per face
    face_r: np.ndarray           # (F,) int32 level of each face's colors
    block_r: np.ndarray          # (F,) int32 block resolution log2: position u_s/2^min(l, block_r) + u_d
    samples: np.ndarray          # (N,4) float32 the sampled mesh colors (what export packs again)
    figures: dict = field(default_factory=dict)
    texture: object = None       # the meshcolors.MCT (tests compare against its sampler)
    maps: list = field(default_factory=list)  # MapResult per MapData, same layout as the above

    @property
    def atlas(self):
        """The mip atlas HxWx4 (row 0 top), made when asked: the .blend does not store it (the
        preview packs it again from the samples, blender/store.py ATLAS_NOTE), and on the 4096^2
        scan at density it is 6063 x 14356 texels, 1.4 GB as float."""
        return self.texture.atlas()


@dataclass
class MapResult:
    """One more map's result: its level-0 image and samples in the base color's layout."""
    name: str
    level0: np.ndarray           # HxWx4 float32, row 0 top
    samples: np.ndarray          # (N,4) float32
    data: bool
    normal_map: str
    figures: dict


def core_mesh(mc, mesh_data, allow_degenerate=False):
    return mc.Mesh(mesh_data.positions, mesh_data.face_sizes, mesh_data.corner_vertices, mesh_data.corner_uvs,
                   face_image=mesh_data.face_image, allow_degenerate=allow_degenerate)


def srgb_decode(a):
    """8-bit or float sRGB codes to linear float32 (the IEC 61966-2-1 curve; alpha as it is)."""
    x = a.astype(np.float32) / (255.0 if a.dtype == np.uint8 else 1.0)
    c = x[..., :3] if x.ndim == 3 else x  # colour channels only, alpha stays
    c[...] = np.where(c <= 0.04045, c / 12.92, ((np.maximum(c, 0) + 0.055) / 1.055) ** 2.4)
    return np.ascontiguousarray(x)


def _core_images(mc, images, normal_map=""):
    extra = {"normal_map": normal_map} if normal_map else {}
    out = []
    for im in images:
        array, cs, fs = im.array, im.colorspace, im.filter_space
        if normal_map and cs == "srgb":
            # A normal map tagged sRGB (a mistake, but what Blender renders: it decodes the
            # texels first); the core takes normal maps as data only, so decode here.
            array, cs, fs = srgb_decode(array), "linear", "linear"
        out.append(mc.Image(array, colorspace=cs, wrap=im.wrap, interpolation=im.interpolation,
                            filter_space=fs, **extra))
    return out


def map_figures(f):
    """The per-map figures worth a report line."""
    keys = ("samples", "error_psnr", "error_rmse", "r_max", "r_mean", "mct_width", "mct_height")
    return {k: f[k] for k in keys if k in f}


def _samples(colors):
    """(N, 4) float32 samples of a meshcolors.MeshColors: its own read-only view (which keeps
    it alive), not a copy (4096^2 scan, 22.5M samples: 0.96 s and 360 MB for np.array)."""
    return np.asarray(colors.colors, np.float32)


def convert(mesh_data, images, settings, progress=None, maps=()):
    """meshcolors.convert on the add-on's arrays (the base color), and with `maps` (MapData)
    meshcolors.convert_maps: every map in the base color's layout, levels from the most
    detailed map. progress(fraction, stage) -> False cancels (meshcolors.Cancelled)."""
    mc = require()
    if progress is not None and progress(0.0, "reading") is False:
        raise mc.Cancelled("cancelled before reading")
    # Zero-area faces (in 3D or UV) are kept: their samples come from their neighbours; counted.
    mesh = core_mesh(mc, mesh_data, allow_degenerate=True)
    if mesh.face_count != len(mesh_data.face_sizes):
        raise ValueError("the core split faces of this mesh (n-gons): triangulate them first")
    if mesh.degenerate_faces >= mesh.face_count:
        raise ValueError("no face has area (all %d faces are zero-area in 3D or in UV)" % mesh.face_count)
    imgs = _core_images(mc, images)
    figures = {"object": mesh_data.name, "method": settings.sample.method,
               "resolution": str(settings.sample.resolution), "degenerate_faces": int(mesh.degenerate_faces)}
    extra = []
    if not maps:
        conv = mc.convert(mesh, imgs, settings.sample, settings.texture, measure=settings.measure_error,
                          progress=progress)
    else:
        todo = [("Base Color", mesh, imgs)]
        for m in maps:
            tangents = {} if m.normal_map != "tangent" else dict(corner_tangents=m.corner_tangents,
                                                                 corner_normals=m.corner_normals)
            mm = mc.Mesh(mesh_data.positions, mesh_data.face_sizes, mesh_data.corner_vertices, m.corner_uvs,
                         face_image=m.face_image, allow_degenerate=True, **tangents)
            todo.append((m.name, mm, _core_images(mc, m.images, m.normal_map)))
        multi = mc.convert_maps(todo, settings.sample, settings.texture, measure=settings.measure_error,
                                progress=progress)
        conv = multi.maps["Base Color"]
        figures["stored_bytes"] = multi.stored_bytes
        figures["maps"] = {}
        for (name, _, _), m in zip(todo, [None] + list(maps)):
            c = multi.maps[name]
            mf = map_figures(c.figures())
            figures["maps"][name] = mf
            if m is not None:
                extra.append(MapResult(name=name, level0=c.texture.level(0),
                                       samples=_samples(c.colors), data=m.data,
                                       normal_map=m.normal_map, figures=mf))
    mct = conv.texture
    figures.update(conv.figures())
    if not maps:
        w, h = (int(v) for v in mct.level_sizes[0])
        figures["stored_bytes"] = 16 * int(conv.colors.sample_count) + 16 * w * h
        figures["maps"] = {"Base Color": map_figures(figures)}
    return Result(uv=np.ascontiguousarray(mct.uv), level0=mct.level(0),
                  atlas_offsets=[tuple(int(x) for x in o) for o in mct.atlas_offsets],
                  level_sizes=[tuple(int(x) for x in o) for o in mct.level_sizes],
                  u_s=np.ascontiguousarray(mct.corner_us), u_d=np.ascontiguousarray(mct.face_ud),
                  face_r=np.asarray(conv.colors.face_r).astype(np.int32),
                  block_r=np.asarray(mct.layout_r).astype(np.int32),
                  samples=_samples(conv.colors), figures=figures, texture=mct, maps=extra)


def repack(mesh_data, face_r, samples, texture_options):
    """The mesh color texture of stored mesh colors (export packs them with adjust_8bit for
    8-bit files). Deterministic: the result depends only on what is stored. The corner UVs of
    mesh_data only need to be valid (packing reads the topology), so the stored level-0 UVs do."""
    mc = require()
    mesh = core_mesh(mc, mesh_data, allow_degenerate=True)
    return mc.pack_samples(mesh, face_r, samples, texture_options)  # = pack(colors_from_array(...)), one copy


def psnr(a, b, peak=1.0):
    """PSNR of two arrays on a scale with the given peak (inf when equal)."""
    a = np.asarray(a, np.float64)
    b = np.asarray(b, np.float64)
    mse = float(np.mean((a - b) ** 2))
    if mse == 0.0:
        return float("inf")
    return float(10.0 * np.log10(peak * peak / mse))
