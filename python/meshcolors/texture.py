"""Mesh color textures (C. Yuksel, "Mesh Color Textures", HPG 2017): mesh colors laid out in
ordinary images that GPU texture hardware filters bilinearly and trilinearly with no seams.

    mct = meshcolors.pack(mesh, colors)          # an MCT
    mct.uv                                       # (C, 2) level-0 UV per input corner
    mct.level(0)                                 # (H, W, 4) linear premultiplied float32
    mct.sample(faces, coords, lod, filter="trilinear")
    mct.write("out/")                            # base.png, atlas.png, chain.exr, chain.tif

Texture space: positions are in texels of a level, x right and y UP from the bottom of the
image, texel centres at +0.5, so UV = position / size (origin bottom-left, like input UVs);
images are numpy arrays with row 0 at the TOP. Each internal face corner has a scalable
coordinate `corner_us` (level-0 texels, a multiple of the face's block size) and each face a
constant offset `face_ud`; the corner's position in level l is u_s / 2**min(l, r_f) + u_d with
r_f = `layout_r[f]`: a block shrinks until it holds vertex colors (level r_f) and keeps that
2x2 block at coarser levels. A renderer needs (u_s, u_d, r_f) per face corner; see
cpp/include/meshcolors/texture.h and the README ("Mip chains").

Blocks: two triangles sharing an edge -> (S+1)x(S+1), the shared edge on the diagonal; two that
do not -> (S+4)x(S+1), each diagonal followed by extra texels c3 = c1 + c2 - c0 (two lone
(S+1)x(S+1) blocks for S <= 2); a quad -> (S+1)x(S+1). Pairs come from a maximum matching among
equal-resolution triangles.

Levels: the texture stores levels 0..L (`levels` = L + 1). L defaults to max r_f, where every face
is down to vertex colors (fewer only when the atlas would not fit max_size); a larger `max_level`
(pack) stores further levels of smoothed vertex colors. Past L a sampler clamps the level of
detail to L (GL_TEXTURE_MAX_LEVEL = L on a GPU).

Images of one layout, all with the same texel positions:
  - level(l): level l alone at its blocks' extent; level(0) is the "base" image, a normal UV
    atlas for any renderer with `uv`.
  - chain: level l padded to max(1, W >> l) x max(1, H >> l) for a real GPU mip chain. Level 0
    must be 2**l times as large as every coarser level's blocks (their +1 texels and the blocks
    at vertex colors do not shrink), so the chain wastes texels at level 0 (see stats) and holds
    the first `chain_levels` levels only: those for which that fits max_size.
  - atlas: one image with every level, level 0 at the bottom-left and levels 1..L in a column to
    its right (or a row above it), level l at `atlas_offsets[l]`, for renderers that cannot
    upload custom mip levels.

Corners: Mesh faces with more than 4 corners are fan-triangulated into internal faces
(mesh.face_source). Per-corner arrays here (`corner_us`, `corner_uv()`) are per INTERNAL face
corner, in mesh.face_first / mesh.face_corners order; `uv` is per INPUT corner: each corner of a
triangle or quad belongs to exactly one internal face, but a corner of an n-gon may lie in
several fan triangles, each in its own block; `uv` then holds the position from the first
internal face that uses it, which is right for that triangle only -- render n-gon meshes from
the triangulated faces with `corner_uv()` (or triangulate before packing).
"""
from __future__ import annotations

import os
import warnings
from typing import Callable, List, Optional, Sequence, Union

import numpy as np

from . import _core
from ._core import TextureOptions, TextureStats
from ._options import check_progress, options_with

from .texture_u8 import MCT8

__all__ = ["MCT", "MCT8", "pack", "pack_samples", "read_texture", "colors_from_array", "sample_count", "sample_texels"]

_CONTAINERS = ("chain", "atlas", "base")


def pack(mesh, colors, options: Optional[TextureOptions] = None, *,
         progress: Optional[Callable[[float], Optional[bool]]] = None, **overrides) -> "MCT":
    """Packs mesh colors into a mesh color texture (SPEC 5).

    options: a TextureOptions (None: the defaults); keyword overrides change single options,
        e.g. pack(mesh, colors, max_size=8192). Fields and defaults are the C++ ones
        (help(meshcolors.TextureOptions)):
        max_level: the coarsest level L stored (None: the smallest face level r_f, where the
            coarsest face is down to vertex colors); the texture then has L + 1 levels.
        max_size: largest width/height of any image. When the layout does not fit, the faces
            with the largest r are lowered one level at a time (their colors from mip level 1;
            stats.lowered_faces, and a RuntimeWarning says so) -- or, with exact=True, MemoryError.
        adjust_8bit: adjust the mesh colors of each level so every extra texel c3 = c1 + c2 - c0
            fits 8 bits, in the shared sample data so every copy of an edge stays identical;
            stats.max_adjustment. The float images hold the adjusted colors too.
        matching_effort: budget of the augmenting-path search, in visits per dual-graph edge.
    progress: called with the fraction done; return False to cancel (meshcolors.Cancelled).
    The GIL is released while working; results do not depend on options.threads.
    Raises ValueError on bad input, MemoryError when it cannot fit max_size or max_bytes.
    """
    o = options_with(TextureOptions, options, overrides)
    return _warn_lowered(MCT(_core._pack(mesh, colors, o, check_progress(progress))), o)


def pack_samples(mesh, face_r, samples, options: Optional[TextureOptions] = None, *,
                 progress: Optional[Callable[[float], Optional[bool]]] = None, **overrides) -> "MCT":
    """pack(mesh, colors_from_array(mesh, face_r, samples), options, ...): the same texture, the
    (N, 4) samples copied once into it instead of into MeshColors first and then into the texture
    (the export's repack of stored samples; 360 MB twice on a 4096^2 scan)."""
    o = options_with(TextureOptions, options, overrides)
    return _warn_lowered(MCT(_core._pack_samples(mesh, np.asarray(face_r, np.int64), np.asarray(samples, np.float32), o,
                                                 check_progress(progress))), o)


def _warn_lowered(mct, o):
    """The lowering warning of pack and pack_samples, pointed at their caller; returns mct."""
    s = mct.stats
    if s.lowered_steps:
        warnings.warn(f"pack: the texture did not fit max_size = {o.max_size}; lowered the largest faces' "
                      f"resolution {s.lowered_steps} time(s) ({s.lowered_faces} face-levels); pass exact=True "
                      "to get an error instead", RuntimeWarning, stacklevel=3)
    return mct


def colors_from_array(mesh, face_r, colors) -> "_core.MeshColors":
    """MeshColors for `mesh` with per-internal-face levels `face_r` and the (N, 4) linear
    premultiplied samples `colors` in storage order (vertices, edges, faces; see MeshColors).
    N must be the sample count of those levels (`sample_count(mesh, face_r)`)."""
    return _core._colors_from_array(mesh, np.asarray(face_r, np.int64), np.asarray(colors, np.float32))


def sample_count(mesh, face_r) -> int:
    """Number of stored samples of mesh colors with per-internal-face levels `face_r`."""
    return int(_core._sample_count(mesh, np.asarray(face_r, np.int64)))


def sample_texels(mesh, face_r, options: Optional[TextureOptions] = None) -> np.ndarray:
    """Where each stored sample of mesh colors with per-internal-face levels `face_r` lies in
    level 0 of their texture: (N,) int64 flat texel index (row-major, row 0 at the top) into
    pack(mesh, colors, options).level(0), for every colors of those levels (the layout does not
    depend on the colors): the first texel that holds the sample as it is (a copy), or -1 for a
    sample that no texel holds so (faces lowered to fit max_size). So level(0).reshape(-1, 4)[texels]
    gives the samples back, as exactly as that image holds them: a level-0 image is enough to store
    mesh colors.

    The core makes pack's layout alone and lists the texels its fill copies one sample into
    (extra texels c1 + c2 - c0 and interpolated ones are not copies): no images; memory: the
    result (8 bytes per sample) and, while it works, a zero colors array of these levels and pack's
    copy of it (16 bytes per sample each). The GIL is released while working; results do not
    depend on options.threads."""
    o = options_with(TextureOptions, options, {})
    return _core._sample_texels(mesh, np.asarray(face_r, np.int64), o)


def read_texture(path: Union[str, os.PathLike], all_levels: bool = False, max_bytes: int = 8 << 30) -> List[np.ndarray]:
    """Reads a texture file (any OpenImageIO format; written by MCT.write) as a list of (H, W, 4)
    linear premultiplied float32 images, row 0 at top: the MIP levels of an EXR, the subimages of a
    TIFF, the one image of a PNG (decoded from 8-bit sRGB, straight alpha premultiplied). EXR
    chains go down to 1x1; the levels past the texture's own (box-filtered padding) are dropped
    unless all_levels. Pass the list to MCT.sample(images=...). Raises OSError (also on a damaged or
    truncated file), MemoryError when the headers' sizes need more than max_bytes."""
    images, real = _core._read_texture(os.fspath(path), max_bytes)
    return list(images) if all_levels else list(images[:real])


class MCT:
    """A mesh color texture: the layout (4D coordinates), its images and its stats.
    Made by meshcolors.pack(); see the module docstring for the conventions."""

    def __init__(self, core):
        self._core = core

    # -- layout ------------------------------------------------------------------------------
    @property
    def mesh(self):
        """The Mesh this texture belongs to."""
        return self._core.mesh

    @property
    def levels(self) -> int:
        """Number of stored levels (L + 1); every one is in the atlas."""
        return int(self._core.level_count)

    @property
    def chain_levels(self) -> int:
        """Number of levels the GPU mip chain holds (<= levels: those that fit max_size)."""
        return int(self._core.chain_level_count)

    @property
    def corner_us(self) -> np.ndarray:
        """(Q, 2) float32 scalable coordinate u_s of every internal face corner (level-0 texels)."""
        return self._core.corner_us

    @property
    def u_s(self) -> np.ndarray:
        """Alias of corner_us."""
        return self._core.corner_us

    @property
    def face_ud(self) -> np.ndarray:
        """(F, 2) float32 constant offset u_d of every internal face (texels, includes the +0.5)."""
        return self._core.face_ud

    @property
    def u_d(self) -> np.ndarray:
        """Alias of face_ud."""
        return self._core.face_ud

    @property
    def r(self) -> np.ndarray:
        """(F,) uint8 level r_f of every internal face's colors (after any lowering)."""
        return self._core.face_r

    @property
    def layout_r(self) -> np.ndarray:
        """(F,) uint8 block resolution log2 r_f of every internal face: the face's block shrinks
        until level r_f and keeps its size after (position u_s / 2**min(l, r_f) + u_d)."""
        return self._core.layout_r

    @property
    def face_block(self) -> np.ndarray:
        """(F,) int32 block index of every internal face."""
        return self._core.face_block

    @property
    def level_sizes(self) -> np.ndarray:
        """(L+1, 2) int32 (width, height) of each level's blocks: the size of level(l)."""
        return self._core.level_sizes

    @property
    def chain_size(self):
        """(width, height) of the chain's level 0; level l is max(1, size >> l)."""
        return tuple(self._core.chain_size)

    @property
    def atlas_size(self):
        """(width, height) of the atlas."""
        return tuple(self._core.atlas_size)

    @property
    def atlas_offsets(self) -> np.ndarray:
        """(L+1, 2) int32 texel offset (x, y up from the bottom) of each level in the atlas."""
        return self._core.atlas_offsets

    @property
    def stats(self) -> TextureStats:
        """Packing figures (TextureStats): paired_fraction (triangles in shared-edge pairs),
        texel_efficiency (unique level-0 samples / texels of the base image; the atlas's level-0
        region is that image), texel_efficiency_level0_chain (against the chain's level 0),
        texel_efficiency_chain and texel_efficiency_atlas (all levels' unique samples / all texels
        of that container), max_adjustment, unresolved_extras, lowered_faces, block counts,
        seconds (and the phases')."""
        return self._core.stats

    @property
    def block_count(self) -> int:
        """Number of blocks in the layout."""
        return int(self._core.block_count)

    def _size(self, level: int, container: str):
        if container == "base":
            if level != 0:
                raise ValueError("the base image holds level 0 only")
            w, h = self.level_sizes[0]
        elif container == "chain":
            w, h = self.chain_size
            w, h = max(1, int(w) >> level), max(1, int(h) >> level)
        elif container == "atlas":
            w, h = self.atlas_size
        else:
            raise ValueError(f"container must be one of {_CONTAINERS}, not {container!r}")
        return int(w), int(h)

    def corner_position(self, level: int = 0, container: str = "base") -> np.ndarray:
        """(Q, 2) float64 texel position (y up) of every internal face corner in `level` of a
        container: u_s / 2**min(level, r_f) + u_d (+ the atlas offset)."""
        n = self.chain_levels if container == "chain" else self.levels
        if not 0 <= level < n:
            raise ValueError(f"level {level} is out of range [0, {n - 1}] of the {container}")
        self._size(level, container)
        first = np.asarray(self.mesh.face_first)
        face_of_corner = np.repeat(np.arange(len(first) - 1), np.diff(first))
        lf = np.minimum(level, self.layout_r.astype(np.int64))[face_of_corner]
        p = self.corner_us.astype(np.float64) / np.exp2(lf)[:, None] + self.face_ud[face_of_corner]
        if container == "atlas":
            p = p + self.atlas_offsets[level]
        return p

    def corner_uv(self, level: int = 0, container: str = "base") -> np.ndarray:
        """(Q, 2) float32 UV (origin bottom-left) of every internal face corner in `level` of a
        container ('base': level 0 as a plain UV atlas, the default)."""
        w, h = self._size(level, container)
        return (self.corner_position(level, container) / np.array([w, h], np.float64)).astype(np.float32)

    @property
    def uv(self) -> np.ndarray:
        """(C, 2) float32 level-0 UV per INPUT corner into level(0) (the base image), origin
        bottom-left. For n-gon corners shared by several fan triangles: the first one's."""
        per = self.corner_uv(0, "base")
        corners = np.asarray(self.mesh.face_corners)
        out = np.zeros((int(self.mesh.corner_count), 2), np.float32)
        # First internal corner wins: write in reverse so earlier ones overwrite later ones.
        out[corners[::-1]] = per[::-1]
        return out

    # -- images ------------------------------------------------------------------------------
    def level(self, l: int) -> np.ndarray:
        """Level l at its blocks' extent, (H, W, 4) float32 linear premultiplied, row 0 at top.
        level(0) is the base image that `uv` addresses."""
        return self._core.level_image(int(l))

    def chain(self) -> List[np.ndarray]:
        """The GPU mip chain: level l padded to max(1, W >> l) x max(1, H >> l)."""
        return [self._core.image("chain", l) for l in range(self.chain_levels)]

    def chain_level(self, l: int) -> np.ndarray:
        """Level l of the GPU mip chain (padded)."""
        return self._core.image("chain", int(l))

    def atlas(self) -> np.ndarray:
        """The single-level mip atlas (every level at atlas_offsets[l])."""
        return self._core.image("atlas", 0)

    def u8(self, container: str = "base", level: int = 0) -> np.ndarray:
        """8-bit sRGB RGBA (straight alpha, row 0 at top) of one image, as written to PNG: extra
        texels and interpolated boundary texels recomputed from the rounded samples."""
        return self._core.u8(container, int(level))

    def eight_bit(self, threads: int = 0) -> MCT8:
        """The 8-bit images of every level, encoded once: for writing several PNGs and measuring
        the 8-bit seam from the same texels (meshcolors.MCT8)."""
        return MCT8(self, self._core.eight_bit(int(threads)))

    @property
    def colors(self):
        """The level-0 MeshColors the texture holds (after lowering and the 8-bit adjustment)."""
        return self._core.level_colors(0)

    def level_colors(self, l: int):
        """The MeshColors level l holds."""
        return self._core.level_colors(int(l))

    # -- reference sampler -------------------------------------------------------------------
    def sample(self, faces, coords, lod=None, filter: str = "bilinear", container: str = "chain",
               images: Optional[Sequence[np.ndarray]] = None, u8: bool = False, threads: int = 0) -> np.ndarray:
        """What a GPU does with the texture, on the CPU: (n, 4) float32 at queries (internal face,
        coords: triangles (b1, b2), quads (u, v)).

        lod: None (level 0) or (n,) levels of detail. 'nearest' and 'bilinear' use the nearest
            level (GL_*_MIPMAP_NEAREST), 'trilinear' blends floor(lod) and the next level; lod is
            clamped to [0, levels - 1].
        container: 'chain' (one image per level), 'atlas' (one image, levels at their offsets),
            'base' (level 0 only). images: that container's images, e.g. from read_texture();
            default the texture's own (with u8=True: its 8-bit images, decoded).
        Texel centres at +0.5, clamp to edge; coordinates outside a face are clamped onto it."""
        faces = np.asarray(faces).reshape(-1)  # integers only, checked in range by the core (no wrap)
        coords = np.ascontiguousarray(coords, np.float32).reshape(-1, 2)
        if lod is not None:
            lod = np.ascontiguousarray(np.broadcast_to(np.asarray(lod, np.float32), faces.shape))
        if images is not None and isinstance(images, np.ndarray):
            images = [images]
        return self._core.sample(faces, coords, lod, filter, container, images, bool(u8), int(threads))

    def seam_error(self, level: int = 0, container: str = "chain", u8: bool = False, images=None,
                   points_per_segment: int = 4, threads: int = 0) -> float:
        """Seam error (SPEC 6) at one level: the largest difference between the two sides of every
        edge, each bilinearly filtered from its own face's block, at points_per_segment points per
        level segment. u8: on the 8-bit images, measured on the 8-bit sRGB code scale (1/255 = one
        code value); otherwise linear float."""
        return float(self._core.seam_error(int(level), container, images, bool(u8), int(points_per_segment),
                                           bool(u8), int(threads)))

    # -- files -------------------------------------------------------------------------------
    # The files a directory can receive, in the order they are written.
    FILES = ("base.png", "atlas.png", "chain.exr", "chain.tif")

    def write(self, path: Union[str, os.PathLike], container: Optional[str] = None,
              files: Optional[Sequence[str]] = None, eight_bit: Optional[MCT8] = None) -> List[str]:
        """Writes image files (OpenImageIO) and returns their paths.

        A path ending in .png writes 8-bit sRGB of the base image (container='atlas': the atlas);
        .exr: half, linear, the chain as real MIP levels (padded down to 1x1 for OpenEXR);
        .tif/.tiff: float, linear, one subimage per level. Any other path is a directory (made if
        needed) that receives `files`, names from MCT.FILES (default all of them: base.png,
        atlas.png, chain.exr, chain.tif), in that order. eight_bit: this texture's eight_bit()
        to write the PNGs from (the same bytes; default: made here, once for both PNGs of a
        directory). Raises OSError; ValueError for an unknown file name."""
        p = os.fspath(path)
        ext = os.path.splitext(p)[1].lower()
        if eight_bit is not None and eight_bit.mct is not self:
            raise ValueError("eight_bit belongs to another texture")
        if ext == ".png":
            if eight_bit is not None:
                return [eight_bit.write_png(p, container or "base")]
            self._core.write_png(p, container or "base")
            return [p]
        if ext == ".exr":
            self._core.write_exr(p)
            return [p]
        if ext in (".tif", ".tiff"):
            self._core.write_tiff(p)
            return [p]
        if ext:
            raise ValueError(f"unknown texture file type {ext!r} (use .png, .exr, .tif or a directory)")
        names = self.FILES if files is None else [str(f) for f in files]
        unknown = [f for f in names if f not in self.FILES]
        if unknown:
            raise ValueError(f"unknown texture file {unknown[0]!r} (known: {', '.join(self.FILES)})")
        os.makedirs(p, exist_ok=True)
        if eight_bit is None and "atlas.png" in names:  # the levels encoded once for both PNGs
            eight_bit = self.eight_bit()
        out = []
        for name in (f for f in self.FILES if f in names):
            q = os.path.join(p, name)
            if name in ("base.png", "atlas.png"):
                container = "base" if name == "base.png" else "atlas"
                if eight_bit is not None:
                    eight_bit.write_png(q, container)
                else:
                    self._core.write_png(q, container)
            elif name == "chain.exr":
                self._core.write_exr(q)
            else:
                self._core.write_tiff(q)
            out.append(q)
        return out

    def __repr__(self) -> str:
        w, h = (int(v) for v in self.level_sizes[0])
        s = self.stats
        return (f"<MCT {self.mesh.face_count} faces, {self.levels} levels, base {w}x{h}, "
                f"paired {s.paired_fraction:.1%}, efficiency {s.texel_efficiency:.1%}>")
