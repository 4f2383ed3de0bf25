"""The 8-bit images of a mesh color texture, made once (MCT.eight_bit()): what the PNG files hold
and a renderer filters after loading them, for writing base.png and atlas.png and measuring the
8-bit seam from the same encoded texels.

    eight = mct.eight_bit()
    mct.write("out/", files=["base.png", "atlas.png"], eight_bit=eight)
    eight.seam_error(0, "base")      # = mct.seam_error(0, "base", u8=True)

Every level is encoded once (rounded to sRGB codes, then the extra and interpolated boundary
texels recomputed from the rounded ones); the base image is level 0 and the atlas is made of
the levels. On the generated 4096^2 scan (bench/output_size.py) the export encoded level 0 three
times (base.png, atlas.png, the seam check) and built a float atlas and a float copy of the
8-bit base image (943 MB of fresh memory) before this.
"""
from __future__ import annotations

import os
from typing import Union

import numpy as np

__all__ = ["MCT8"]


class MCT8:
    """8-bit sRGB RGBA images (straight alpha, row 0 at top) of every level of an MCT."""

    def __init__(self, mct, core):
        self.mct = mct
        self._core = core

    def u8(self, container: str = "base", level: int = 0) -> np.ndarray:
        """One image of a container, as MCT.u8 gives it (the same bytes)."""
        return self._core.u8(container, int(level))

    def seam_error(self, level: int = 0, container: str = "chain", points_per_segment: int = 4,
                   threads: int = 0) -> float:
        """MCT.seam_error(level, container, u8=True) of these images: the same figure, each texel
        decoded where the filter reads it."""
        return float(self._core.seam_error(int(level), container, int(points_per_segment), int(threads)))

    def write_png(self, path: Union[str, os.PathLike], container: str = "base") -> str:
        """The PNG MCT.write(path, container) writes (the same bytes); returns the path."""
        p = os.fspath(path)
        self._core.write_png(p, container)
        return p
