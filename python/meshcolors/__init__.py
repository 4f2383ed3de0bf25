"""meshcolors: mesh colors (Yuksel 2010) sampled from UV textures, and mesh color textures
(Yuksel 2017) that GPU texture hardware filters with no seams.

Plain numpy in and out. The conventions (S = 2**r segments per edge, lattice order, linear-light
premultiplied RGBA, UV origin bottom-left) are those of SPEC.md and cpp/include/meshcolors.

    mesh = meshcolors.Mesh(positions, face_sizes, corner_vertices, corner_uvs)
    image = meshcolors.Image.read("texture.png")
    colors = meshcolors.sample(mesh, [image])            # area method, auto policy
    meshcolors.texture_error(mesh, [image], colors)      # {'rmse': ..., 'psnr': ...}
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Optional, Sequence, Union

from . import _core
from ._core import (HAS_OPENIMAGEIO, MAX_LEVEL, Cancelled, Image, Mesh, MeshColors, SampleOptions, SampleStats,  # noqa: F401
                    TextureError, TextureOptions, TextureStats)
from ._options import check_progress, options_with
from ._version import __version__  # noqa: F401
from .obj import load_obj  # noqa: F401

__all__ = ["Mesh", "Image", "MeshColors", "SampleOptions", "SampleStats", "TextureOptions", "TextureStats",
           "TextureError", "ErrorTarget", "Cancelled", "sample", "texture_error", "load_obj", "MAX_LEVEL",
           "HAS_OPENIMAGEIO"]

Progress = Optional[Callable[[float], Optional[bool]]]


@dataclass(frozen=True)
class ErrorTarget:
    """Resolution policy: the fewest samples (per face S_f = 2**r, r <= max_r and no finer than
    the source's texel density) whose estimated texture-space RMSE of the mesh, 8-bit sRGB scale,
    is at most `rmse` (a tangent normal map: of its decoded object-space codes, on the 8-bit code scale).
    Faces whose content is flat get S = 1. The same as resolution="rmse:<rmse>"."""
    rmse: float = 2.0

    def __str__(self) -> str:
        return f"rmse:{float(self.rmse)!r}"


def sample(mesh: Mesh, images: Union[Image, Sequence[Image]], options: Optional[SampleOptions] = None, *,
           face_r=None, progress: Progress = None, **overrides) -> MeshColors:
    """Mesh colors sampled from UV textures (SPEC 4).

    options: a SampleOptions (None: the defaults); keyword overrides change single options,
        e.g. sample(mesh, [image], method="fit", resolution="rmse:1.5"). SampleOptions' fields
        and defaults are the C++ ones (help(meshcolors.SampleOptions)):
        method "area" (default) | "point" | "fit" | "average";
        resolution an int r | "auto" (default) | "density" | "rmse:X" (or ErrorTarget(rmse=X)).
    face_r: explicit per-internal-face levels (overrides the resolution policy).
    images: one Image or a list; face f reads images[mesh.face_image[f]].
    progress: called with the fraction done, from worker threads; return False to cancel
        (raises meshcolors.Cancelled). An exception it raises cancels and propagates.
    The GIL is released while working; results do not depend on options.threads.
    Raises ValueError on bad arguments, MemoryError when the result would exceed max_bytes.
    """
    return _core._sample(mesh, images, options_with(SampleOptions, options, overrides), face_r,
                         check_progress(progress))


def texture_error(mesh: Mesh, images: Union[Image, Sequence[Image]], colors: MeshColors,
                  threads: int = 0) -> TextureError:
    """Texture-space error (SPEC 6): every source texel whose centre a face covers in UV space,
    against the mesh colors evaluated (linear) at the same surface point, on the 8-bit sRGB
    scale (an image with normal_map="tangent": the texel decoded into object space with the
    tangent frame at its centre, on the 8-bit code scale). Returns a TextureError (rmse, psnr, max_abs, rmse_linear, texels, faces_skipped)."""
    return _core.texture_error(mesh, images, colors, threads)


# Mesh color textures: packing, the reference sampler, files; the whole pipeline.
from .texture import *  # noqa: F401,F403,E402
from . import texture as _texture  # noqa: E402
from .pipeline import Conversion, MapConversion, convert, convert_maps, same_layout  # noqa: E402,F401
from . import demo_model  # noqa: E402,F401 - the built-in default input

__all__ += list(getattr(_texture, "__all__", [])) + ["Conversion", "MapConversion", "convert", "convert_maps", "same_layout"]
