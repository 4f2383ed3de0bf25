"""Tangent-space normal maps (issue 11): how close the sampled object-space normals come to the
analytic field decoded with the same frame, per method and r, on the bent, half-mirrored grid of
tests/python/test_normal_maps.py (8 x 8 faces, a 256^2 map).

    PYTHONPATH=python python3 bench/normal_map_accuracy.py

Prints per (mesh, r, method): the largest code error at the lattice points, the PSNR (8-bit code
scale) against the analytic normal at 200 random points per face, and texture_error's PSNR (source
texels decoded at their centres), which should track the analytic one.
"""
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "python"))
import meshcolors as mc  # noqa: E402
import test_normal_maps as t  # noqa: E402

image = t.field_image(256)
for quads in (True, False):
    mesh = t.make_mesh(8, quads)
    rng = np.random.default_rng(0)
    qf = np.repeat(np.arange(mesh.face_count), 200)
    qc = rng.random((len(qf), 2)).astype(np.float32)
    if not quads:
        flip = qc.sum(1) > 1
        qc[flip] = 1 - qc[flip]
    want_random = 0.5 * t.expected_object_normals(mesh, qf, qc) + 0.5
    for r in (1, 2, 3, 4, 5):
        faces, coords = t.lattice_queries(mesh, r)
        want = 0.5 * t.expected_object_normals(mesh, faces, coords) + 0.5
        for method in ("point", "area", "fit"):
            c = mc.sample(mesh, [image], method=method, resolution=r)
            lattice = np.abs(c.evaluate(faces, coords)[:, :3] - want).max()
            d = 255 * (c.evaluate(qf, qc)[:, :3] - want_random)
            psnr = 20 * np.log10(255 / np.sqrt((d ** 2).mean()))
            e = mc.texture_error(mesh, [image], c)
            print(f"{'quads' if quads else 'tris ':5} r={r} {method:5}  lattice max {lattice:.2e}  "
                  f"analytic PSNR {psnr:6.2f} dB  texture_error PSNR {e.psnr:6.2f} dB")
