"""The whole job in one call: sample mesh colors from the UV textures, measure them, pack them
into a mesh color texture. The Blender add-on, the command-line converter, the demo and the
benchmarks all run this.

    result = meshcolors.convert(mesh, [image], SampleOptions(method="fit"), TextureOptions())
    result.texture.write("out/")             # MCT files
    result.figures()                         # flat dict for JSON / reports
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
    seconds = {}
    t0 = time.perf_counter()
    _check(progress, 0.0, "sampling")
    colors = _core._sample(mesh, images, so, None, _stage(progress, *_STAGES[0]))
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
    _check(progress, 1.0, "packing")  # every stage reports its end; a False here still cancels
    seconds["total"] = time.perf_counter() - t0
    return Conversion(colors, error, texture, seconds)
