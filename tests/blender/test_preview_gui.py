"""The viewport preview under Xvfb: it draws, the modes differ, and the drawn pixels agree with
the CPU reference (mesh_colors.io.reference, the shader's numpy twin) at ~2000 chosen pixels.
The .blend is passed on the command line, so no splash screen covers the view."""
import pytest

from conftest import XVFB, core_has_pack, data_file, requires_blender, requires_core, run_blender

pytestmark = [requires_blender, requires_core,
              pytest.mark.skipif(XVFB is None, reason="xvfb-run is not installed (apt install xvfb)"),
              pytest.mark.skipif(not core_has_pack(), reason="the core has no meshcolors.pack yet")]


@pytest.fixture(scope="module")
def gui(tmp_path_factory):
    d = tmp_path_factory.mktemp("gui")
    prep, _ = run_blender("bg_prepare.py", [d / "p.json", data_file("spot", "spot_triangulated.obj"),
                                            data_file("spot", "spot_texture.png"), d / "spot.blend"])
    assert prep["figures"]["status"] == "done", prep["figures"]
    res, proc = run_blender("gui_preview.py", [d / "g.json", prep["object"], d / "shots"], blend=str(d / "spot.blend"),
                            gui=True, timeout=180)
    res["dir"] = str(d)
    res["log"] = proc.stdout + proc.stderr
    print("\npreview:", res["diff"], res["agreement"], res["lod"], res.get("lod_far"), res.get("levels"))
    return res


def test_preview_draws(gui):
    assert gui["start"] == ["FINISHED"] and gui["shader_error"] is None
    assert gui["diff"]["OFF-BILINEAR"] > 1.0           # the overlay replaced the solid shading
    assert gui["pixels_checked"] > 500


def test_panel_draws_without_error(gui):
    assert "Traceback" not in gui["log"], gui["log"][-3000:]


def test_modes_differ(gui):
    d = gui["diff"]
    assert d["NEAREST-BILINEAR"] > 0.02
    assert d["FACE_R-BILINEAR"] > 1.0 and d["MIP_LEVEL-BILINEAR"] > 1.0 and d["SEAMS-BILINEAR"] > 0.2


def test_bilinear_and_nearest_match_reference(gui):
    a = gui["agreement"]
    assert a["BILINEAR"]["within_2"] >= 0.98, a["BILINEAR"]
    assert a["NEAREST"]["within_2"] >= 0.95, a["NEAREST"]  # ties at texel borders may flip


def test_trilinear_matches_reference(gui):
    a = gui["agreement"]["TRILINEAR"]
    # the GPU's derivatives are per 2x2 pixel quad, the reference's per pixel: allow a few misses
    assert a["within_2"] >= 0.9 and a["median"] <= 1.0, a
    if gui["lod"]["max"] > 1.0 and gui.get("levels", 1) > 1:
        assert gui["diff"]["BILINEAR-TRILINEAR"] > 0.02


def test_far_view_picks_coarser_levels(gui):
    """Issue 14: spot at the density policy (r_f 2..7) has the full chain, 8 levels, not the 3 that
    stopped at the smallest r_f; seen 12 times farther away the trilinear mode filters levels past
    the old last one, and the drawn pixels still agree with the numpy twin of the shader."""
    assert gui["levels"] >= 6, gui["levels"]
    near, far = gui["lod"], gui["lod_far"]
    assert far["mean"] >= near["mean"] + 2.0, (near, far)
    assert far["max"] > 3.0, far                     # beyond L = min r_f = 2 of the old layout
    assert gui["diff"]["MIP_LEVEL-MIP_LEVEL_FAR"] > 1.0
    a = gui["agreement"]["TRILINEAR_FAR"]
    assert gui["pixels_checked_far"] > 100 and a["within_2"] >= 0.85 and a["median"] <= 1.0, a


@pytest.fixture(scope="module")
def modal(tmp_path_factory):
    d = tmp_path_factory.mktemp("modal")
    prep, _ = run_blender("bg_prepare.py", [d / "p.json", data_file("spot", "spot_triangulated.obj"),
                                            data_file("spot", "spot_texture.png"), d / "spot.blend", "--no-convert"])
    res, _ = run_blender("gui_modal.py", [d / "g.json", prep["object"]], blend=str(d / "spot.blend"), gui=True,
                         timeout=180)
    print("\nmodal:", {k: res[k] for k in ("invoke", "fractions", "stages", "cancel", "cancel_seconds")})
    return res


def test_modal_convert_progress_and_undo(modal):
    assert modal["invoke"] == ["RUNNING_MODAL"] and modal["running_after_invoke"]
    assert modal["converted"]["prop"] and "MeshColors" in modal["converted"]["uvs"]
    assert len(modal["fractions"]) >= 2 and modal["stages"]
    assert modal["after_undo"] == modal["before"]        # Ctrl+Z takes the whole conversion back


def test_cancel_leaves_object_as_it_was(modal):
    assert modal["invoke_slow"] == ["RUNNING_MODAL"]
    assert modal["cancel"] == ["FINISHED"], modal["cancel"]
    assert modal["after_cancel"] == modal["before"]
    assert "cancelled" in modal["cancel_last_run"]
    # Latency is the core's: it first calls progress only after its set-up phase (5.6 s at r = 7 on
    # spot on 2 cores, measured here); the add-on stops at that first call.
    assert modal["cancel_seconds"] < 40
