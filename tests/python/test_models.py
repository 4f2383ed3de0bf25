"""Convergence and method ordering on the shared test models (skipped when they are absent)."""
import numpy as np
import pytest

import meshcolors as mc


@pytest.fixture(scope="module")
def spot_errors(spot):
    mesh, image = spot
    table = {}
    for r in range(0, 6):
        for method in ("point", "area", "fit"):
            colors = mc.sample(mesh, [image], method=method, resolution=r)
            table[method, r] = mc.texture_error(mesh, [image], colors)
    return table


def test_error_falls_as_r_rises(spot_errors):
    for method in ("point", "area", "fit"):
        rmse = [spot_errors[method, r].rmse for r in range(6)]
        assert all(b < a for a, b in zip(rmse, rmse[1:])), (method, rmse)
        assert rmse[5] < rmse[0] / 10


def test_fit_area_point_ordering(spot_errors):
    for r in range(6):
        p, a, f = (spot_errors[m, r] for m in ("point", "area", "fit"))
        # In linear light, the measure fit minimises, the order is strict: fit <= area <= point.
        assert f.rmse_linear <= a.rmse_linear <= p.rmse_linear, r
        # On the 8-bit sRGB scale area still beats point everywhere; fit, the optimum in linear
        # light, comes within 2.5% of area at low r (sRGB weighs dark errors more) and wins above.
        assert a.rmse <= p.rmse, r
        assert f.rmse <= p.rmse, r
        assert f.rmse <= a.rmse * 1.025, r
    assert spot_errors["fit", 5].rmse < spot_errors["area", 5].rmse


def test_spot_has_shared_seams(spot):
    mesh, image = spot
    colors = mc.sample(mesh, [image], method="area", resolution=3)
    assert mesh.boundary_edges == 0 and mesh.nonmanifold_edges == 0
    S = 8
    assert colors.sample_count == mesh.vertex_count + mesh.edge_count * (S - 1) + mesh.face_count * (S - 1) * (S - 2) // 2
    # Both faces of each edge give the same colors along it.
    faces, coords, other_faces, other_coords = edge_queries(mesh, steps=5)
    a = colors.evaluate(faces, coords)
    b = colors.evaluate(other_faces, other_coords)
    assert np.abs(a - b).max() < 1e-6


def edge_queries(mesh, steps):
    """Face coordinates along every interior edge from each of its two triangles."""
    fc = mesh.face_corners.reshape(-1, 3)
    verts = mesh.corner_vertices[fc]
    table = {}
    for f in range(mesh.face_count):
        for k in range(3):
            a, b = int(verts[f, k]), int(verts[f, (k + 1) % 3])
            table.setdefault((min(a, b), max(a, b)), []).append((f, k, a < b))
    t = np.linspace(0, 1, steps + 2)[1:-1]
    out = [[], [], [], []]

    def coords(k, s):
        return np.stack([[s, 0 * s], [1 - s, s], [0 * s, 1 - s]][k], 1)

    for sides in table.values():
        if len(sides) != 2:
            continue
        (f0, k0, fw0), (f1, k1, fw1) = sides
        s0 = t if fw0 else 1 - t
        s1 = t if fw1 else 1 - t
        out[0].append(np.full(len(t), f0))
        out[1].append(coords(k0, s0))
        out[2].append(np.full(len(t), f1))
        out[3].append(coords(k1, s1))
    return (np.concatenate(out[0]).astype(np.uint32), np.concatenate(out[1]).astype(np.float32),
            np.concatenate(out[2]).astype(np.uint32), np.concatenate(out[3]).astype(np.float32))


def test_blub_quads_and_policies(blub_quads):
    mesh, image = blub_quads
    assert set(mesh.face_sizes) == {4}
    dens = mc.sample(mesh, [image], method="area", resolution="density", max_r=6)
    target = mc.sample(mesh, [image], method="area", resolution=mc.ErrorTarget(rmse=3.0), max_r=6)
    e_d = mc.texture_error(mesh, [image], dens)
    e_t = mc.texture_error(mesh, [image], target)
    assert e_d.rmse < 3.0
    assert target.sample_count < dens.sample_count
    assert e_t.rmse < 4.5
