"""The built-in default input: a procedurally generated textured mesh (a UV sphere with a
painted texture made here), and the main job run on it.

    /usr/bin/python3 -m meshcolors.demo            (with PYTHONPATH=python from the repo)
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from . import Image, Mesh, SampleOptions, sample, texture_error
from .demo_model import painted_texture, sphere  # noqa: F401 (the demo's input)
from .pipeline import convert


def corner_floor(positions, sizes, corners, uvs, image) -> dict:
    """The floor of a one-color-per-corner method: the texture point-sampled at each corner
    and interpolated across the face (every corner gets its own vertex, r = 0)."""
    split = Mesh(positions[corners], sizes, np.arange(len(corners), dtype=np.int32), uvs)
    colors = sample(split, [image], method="point", resolution=0)
    return texture_error(split, [image], colors)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    defaults = SampleOptions()
    parser.add_argument("--method", default=defaults.method, choices=["point", "area", "fit"])
    parser.add_argument("--resolution", default=str(defaults.resolution), help="an int r, 'auto', 'density' or 'rmse:X'")
    parser.add_argument("--threads", type=int, default=defaults.threads)
    args = parser.parse_args(argv)
    options = SampleOptions(method=args.method, resolution=args.resolution, threads=args.threads)

    positions, sizes, corners, uvs = sphere()
    image = Image(painted_texture(), colorspace="srgb", wrap="repeat")
    mesh = Mesh(positions, sizes, corners, uvs)
    result = convert(mesh, [image], options)
    colors, err, mct = result.colors, result.error, result.texture
    floor = corner_floor(positions, sizes, corners, uvs, image)
    print(f"built-in model: UV sphere, {mesh.input_face_count} faces ({mesh.face_count} internal), "
          f"{mesh.vertex_count} vertices, texture {image.width}x{image.height}")
    print(f"method={options.method} resolution={options.resolution}: {colors.sample_count} samples, "
          f"levels r {int(colors.face_r.min())}..{int(colors.face_r.max())}, {result.seconds['sample']:.3f} s")
    print(f"texture-space error: RMSE {err.rmse:.3f} / PSNR {err.psnr:.2f} dB / max {err.max_abs:.1f} "
          f"(8-bit sRGB scale, {err.texels} texels)")
    print(f"one-color-per-corner floor: RMSE {floor.rmse:.3f} / PSNR {floor.psnr:.2f} dB "
          f"-> {floor.rmse / max(err.rmse, 1e-12):.1f}x lower error")
    print(f"mesh color texture: {mct!r}, packed in {result.seconds['pack']:.3f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
