"""Issue 11: meshcolors.convert_maps puts several maps of one mesh into one shared layout."""
import numpy as np
import pytest

import meshcolors as mc
from meshes import grid, noise_image


def _maps(detail_in="rough"):
    """A 6x6 grid: a flat base color and a detailed roughness map (or the other way round),
    the roughness read through its own (shifted) UVs."""
    p, s, c, uv = grid(6)
    mesh = mc.Mesh(p, s, c, uv)
    mesh2 = mc.Mesh(p, s, c, (uv * 0.9 + 0.05).astype(np.float32))
    flat = mc.Image(np.full((64, 64, 3), 128, np.uint8), "srgb")
    busy = mc.Image(noise_image(128, 128, seed=1), "linear")
    if detail_in == "rough":
        return [("base_color", mesh, [flat]), ("roughness", mesh2, [busy])]
    return [("base_color", mesh, [busy]), ("roughness", mesh2, [flat])]


def test_levels_follow_the_most_detailed_map_and_layout_is_shared():
    maps = _maps("rough")
    own = {n: np.asarray(mc.sample(m, imgs, resolution="rmse:1.0").face_r) for n, m, imgs in maps}
    assert own["base_color"].max() < own["roughness"].max()  # the test means something
    res = mc.convert_maps(maps, resolution="rmse:1.0")
    assert list(res.maps) == ["base_color", "roughness"]
    np.testing.assert_array_equal(res.face_r, np.maximum(own["base_color"], own["roughness"]))
    a, b = res.maps["base_color"].texture, res.maps["roughness"].texture
    for c in res.maps.values():
        np.testing.assert_array_equal(np.asarray(c.colors.face_r), res.face_r)
    assert mc.same_layout(a, b)
    np.testing.assert_array_equal(a.uv, b.uv)
    np.testing.assert_array_equal(a.layout_r, b.layout_r)
    # the roughness map sampled at the shared levels equals sampling it alone with those levels
    n, m, imgs = maps[1]
    alone = mc.sample(m, imgs, resolution="rmse:1.0", face_r=res.face_r)
    np.testing.assert_array_equal(np.asarray(alone.colors), np.asarray(res.maps["roughness"].colors.colors))
    assert res.maps["roughness"].error.psnr > 20 and res.maps["base_color"].error.psnr > 40
    f = res.figures()
    assert set(f["maps"]) == {"base_color", "roughness"} and f["stored_bytes"] == res.stored_bytes
    w, h = a.level_sizes[0]
    assert res.stored_bytes == 2 * (16 * res.maps["base_color"].colors.sample_count + 16 * int(w) * int(h))


def test_same_result_whichever_map_is_detailed():
    """The shared levels do not depend on which map is listed first."""
    maps = _maps("base")
    r1 = mc.convert_maps(maps, resolution="rmse:1.0").face_r
    r2 = mc.convert_maps(maps[::-1], resolution="rmse:1.0").face_r
    np.testing.assert_array_equal(r1, r2)


def test_progress_covers_all_maps_and_cancels():
    seen = []
    mc.convert_maps(_maps(), progress=lambda f, st: seen.append((f, st)))
    assert seen[0][0] == 0.0 and seen[-1][0] == pytest.approx(1.0)
    assert any(st.endswith(" roughness") for _, st in seen) and any(st.endswith(" base_color") for _, st in seen)
    assert all(b[0] >= a[0] - 1e-9 for a, b in zip(seen, seen[1:]))  # monotone over the maps
    with pytest.raises(mc.Cancelled):
        mc.convert_maps(_maps(), progress=lambda f, st: not st.endswith("roughness"))


def test_bad_maps_are_refused():
    maps = _maps()
    with pytest.raises(ValueError, match="no maps"):
        mc.convert_maps([])
    with pytest.raises(ValueError, match="repeat"):
        mc.convert_maps([maps[0], maps[0]])
    p, s, c, uv = grid(5)
    with pytest.raises(ValueError, match="other faces"):
        mc.convert_maps([maps[0], ("other", mc.Mesh(p, s, c, uv), maps[1][2])])
    with pytest.raises(ValueError, match="no option"):
        mc.convert_maps(maps, nonsense=1)
