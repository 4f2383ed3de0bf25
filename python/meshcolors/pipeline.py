"""The whole job in one call: sample mesh colors from the UV textures, measure them, pack them
into a mesh color texture. The Blender add-on, the command-line converter, the demo and the
benchmarks all run this.

    result = meshcolors.convert(mesh, [image], SampleOptions(method="fit"), TextureOptions())
    result.texture.write("out/")             # MCT files
    result.figures()                         # flat dict for JSON / reports

    maps = meshcolors.convert_maps([("base_color", mesh, [color]), ("roughness", mesh, [rough])])
    maps.maps["roughness"].texture           # one MCT per map, all in the same layout
"""
from __future__ import annotations

import time
from typing import Callable, Dict, Optional, Sequence, Union

import numpy as np

from . import _core
from ._core import Cancelled, Image, Mesh, MeshColors, SampleOptions, TextureError, TextureOptions
from ._options import check_progress, options_with
from .texture import MCT, pack

# Share of the progress range each stage reports in (sampling dominates: measured on spot at the
# density policy, sample 0.40 s, texture_error 0.03 s, pack 0.06 s with the old 3-level chain;
# the full 8-level chain of issue 14 packs in about 0.4 s, most of it the extra mip levels).
_STAGES = (("sampling", 0.0, 0.8), ("measuring", 0.8, 0.85), ("packing", 0.85, 1.0))

StageProgress = Optional[Callable[[float, str], Optional[bool]]]


class Conversion:
    """What convert() returns: the sampled mesh colors, their texture-space error (None when not
    measured), the mesh color texture, and the seconds of each stage."""

    def __init__(self, colors: MeshColors, error: Optional[TextureError], texture: MCT, seconds: Dict[str, float]):
        self.colors = colors
        self.error = error
        self.texture = texture
        self.seconds = seconds

    def figures(self) -> Dict[str, object]:
        """Flat {name: number} of everything worth reporting: samples, levels, error, texture
        size and stats (mct_*), seconds per stage."""
        r = np.asarray(self.colors.face_r)
        w, h = (int(v) for v in self.texture.level_sizes[0])
        aw, ah = self.texture.atlas_size
        f = {"samples": int(self.colors.sample_count), "faces": int(self.colors.mesh.input_face_count),
             "r_min": int(r.min()), "r_max": int(r.max()), "r_mean": float(r.mean()),
             "mct_levels": self.texture.levels, "mct_chain_levels": self.texture.chain_levels, "mct_width": w, "mct_height": h,
             "mct_atlas_width": int(aw), "mct_atlas_height": int(ah), "mct_blocks": self.texture.block_count}
        if self.error is not None:
            f.update(error_rmse=self.error.rmse, error_psnr=self.error.psnr, error_max=self.error.max_abs)
        for k, v in self.texture.stats.as_dict().items():
            f["mct_" + k] = v
        f.update({k + "_seconds": v for k, v in self.seconds.items()})
        return f

    def __repr__(self) -> str:
        e = "" if self.error is None else f", PSNR {self.error.psnr:.2f} dB"
        return f"<Conversion {self.colors.sample_count} samples{e}, {self.texture!r}>"


def _stage(progress: StageProgress, name: str, lo: float, hi: float):
    if progress is None:
        return None
    return lambda f: progress(lo + (hi - lo) * float(f), name) is not False


def _check(progress: StageProgress, fraction: float, name: str):
    if progress is not None and progress(fraction, name) is False:
        raise Cancelled(f"cancelled before {name}")


def convert(mesh: Mesh, images: Union[Image, Sequence[Image]], sample_options: Optional[SampleOptions] = None,
            texture_options: Optional[TextureOptions] = None, *, measure: bool = True,
            progress: StageProgress = None, **overrides) -> Conversion:
    """Sample (SPEC 4), measure (SPEC 6, when `measure`) and pack (SPEC 5) in one call.

    sample_options / texture_options: SampleOptions / TextureOptions (None: the defaults);
        keyword overrides go to whichever of the two has an option of that name (threads and
        max_bytes go to both), e.g. convert(mesh, images, method="fit", max_size=8192).
    progress: progress(fraction, stage) with stage "sampling", "measuring" or "packing" and
        fraction of the whole call; return False to cancel (meshcolors.Cancelled).
    Raises what sample() and pack() raise.
    """
    s_over = {k: v for k, v in overrides.items() if k in SampleOptions.fields}
    t_over = {k: v for k, v in overrides.items() if k in TextureOptions.fields}
    unknown = set(overrides) - set(s_over) - set(t_over)
    if unknown:
        raise ValueError(f"convert: no option named {', '.join(sorted(unknown))} (SampleOptions: "
                         f"{', '.join(SampleOptions.fields)}; TextureOptions: {', '.join(TextureOptions.fields)})")
    check_progress(progress)
    so = options_with(SampleOptions, sample_options, s_over)
    to = options_with(TextureOptions, texture_options, t_over)
    return _convert_with_levels(mesh, images, so, to, None, measure, progress)


class MapConversion:
    """What convert_maps() returns: one Conversion per map (same face levels, same packed
    layout: corner u_s, face u_d, layout_r and UVs are equal for every map), in input order."""

    def __init__(self, maps: "Dict[str, Conversion]", face_r: np.ndarray, seconds: Dict[str, float]):
        self.maps = maps
        self.face_r = face_r
        self.seconds = seconds

    @property
    def stored_bytes(self) -> int:
        """Bytes of what the conversion stores, all maps together: the mesh colors (float32 RGBA
        per sample) plus each map's level-0 texture (float32 RGBA per texel)."""
        total = 0
        for c in self.maps.values():
            w, h = (int(v) for v in c.texture.level_sizes[0])
            total += 16 * int(c.colors.sample_count) + 16 * w * h
        return total

    def figures(self) -> Dict[str, object]:
        """{"maps": {name: Conversion.figures()}, "stored_bytes": ..., seconds}."""
        return {"maps": {k: c.figures() for k, c in self.maps.items()}, "map_count": len(self.maps),
                "stored_bytes": self.stored_bytes, **{k + "_seconds": v for k, v in self.seconds.items()}}

    def __repr__(self) -> str:
        parts = ", ".join(f"{k}: {c.colors.sample_count} samples" + ("" if c.error is None else f" {c.error.psnr:.2f} dB")
                          for k, c in self.maps.items())
        return f"<MapConversion {parts}; {self.stored_bytes} bytes>"


def same_layout(a: MCT, b: MCT) -> bool:
    """Whether two mesh color textures place every face in the same texels (u_s, u_d, layout_r,
    level sizes): one UV map reads both."""
    return (np.array_equal(a.corner_us, b.corner_us) and np.array_equal(a.face_ud, b.face_ud)
            and np.array_equal(a.layout_r, b.layout_r) and np.array_equal(a.level_sizes, b.level_sizes))


def convert_maps(maps, sample_options: Optional[SampleOptions] = None,
                 texture_options: Optional[TextureOptions] = None, *, measure: bool = True,
                 progress: StageProgress = None, **overrides) -> MapConversion:
    """Several maps of one mesh (base color, roughness, normal, ...) converted into ONE layout.

    maps: sequence of (name, mesh, images): every mesh has the same faces and corners (each map
        may read its own UVs, face images and, for normal maps, tangents); names are unique.
    Per face r = the largest of the levels each map's resolution policy chooses (the most
    detailed map decides), then every map is sampled with those levels and packed with the same
    TextureOptions, so blocks and UVs are identical (checked: RuntimeError otherwise).
    progress(fraction, stage) over all maps, stage "levels" or "<stage> <name>"; False cancels.
    Keyword overrides as in convert(). Raises what convert() raises, ValueError on bad maps.
    """
    maps = list(maps)
    if not maps:
        raise ValueError("convert_maps: no maps")
    names = [m[0] for m in maps]
    if len(set(names)) != len(names):
        raise ValueError(f"convert_maps: map names repeat: {names}")
    first = maps[0][1]
    for name, mesh, _ in maps[1:]:
        if (mesh.face_count != first.face_count or not np.array_equal(mesh.face_sizes, first.face_sizes)
                or not np.array_equal(mesh.corner_vertices, first.corner_vertices)):
            raise ValueError(f"convert_maps: map {name!r} has other faces or corners than map {names[0]!r}")
    s_over = {k: v for k, v in overrides.items() if k in SampleOptions.fields}
    t_over = {k: v for k, v in overrides.items() if k in TextureOptions.fields}
    unknown = set(overrides) - set(s_over) - set(t_over)
    if unknown:
        raise ValueError(f"convert_maps: no option named {', '.join(sorted(unknown))}")
    check_progress(progress)
    so = options_with(SampleOptions, sample_options, s_over)
    to = options_with(TextureOptions, texture_options, t_over)
    t0 = time.perf_counter()
    # 5% for choosing levels (a cheap pass over the texels of each map); the maps share the rest.
    _check(progress, 0.0, "levels")
    face_r = None
    for k, (name, mesh, images) in enumerate(maps):
        r = np.asarray(_core._choose_levels(mesh, images, so))
        face_r = r if face_r is None else np.maximum(face_r, r)
        _check(progress, 0.05 * (k + 1) / len(maps), "levels")
    seconds = {"levels": time.perf_counter() - t0}
    out = {}
    share = 0.95 / len(maps)
    for k, (name, mesh, images) in enumerate(maps):
        lo = 0.05 + k * share
        sub = None if progress is None else (lambda f, st, lo=lo, name=name: progress(lo + share * f, f"{st} {name}"))
        out[name] = _convert_with_levels(mesh, images, so, to, face_r, measure, sub)
        if k and not same_layout(out[names[0]].texture, out[name].texture):
            raise RuntimeError(f"convert_maps: map {name!r} packed into another layout than {names[0]!r}")
    seconds["total"] = time.perf_counter() - t0
    return MapConversion(out, face_r.astype(np.int32), seconds)


def _convert_with_levels(mesh, images, so, to, face_r, measure, progress) -> Conversion:
    """convert() with the given per-face levels (None: the resolution policy's)."""
    seconds = {}
    t0 = time.perf_counter()
    _check(progress, 0.0, "sampling")
    colors = _core._sample(mesh, images, so, face_r, _stage(progress, *_STAGES[0]))
    t1 = time.perf_counter()
    seconds["sample"] = t1 - t0
    error = None
    if measure:
        _check(progress, _STAGES[1][1], "measuring")
        error = _core.texture_error(mesh, images, colors, so.threads)
        seconds["measure"] = time.perf_counter() - t1
    t2 = time.perf_counter()
    _check(progress, _STAGES[2][1], "packing")
    texture = pack(mesh, colors, to, progress=_stage(progress, *_STAGES[2]))
    seconds["pack"] = time.perf_counter() - t2
    _check(progress, 1.0, "packing")
    seconds["total"] = time.perf_counter() - t0
    return Conversion(colors, error, texture, seconds)
