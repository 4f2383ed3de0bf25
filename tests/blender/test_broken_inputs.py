"""A broken input gives a report naming it, never a traceback, and leaves the scene as it was."""
import os

import pytest

from conftest import data_file, requires_blender, requires_core, run_blender

pytestmark = [requires_blender, requires_core]

EXPECT = {  # object -> words its report must contain
    "no_uvs": "no UV map",
    "missing_image": "could not be loaded",
    "no_image": "no material has an image",
    "no_material": "no material",
    "ngon": "n-gon",          # with triangulate_ngons=False (the default triangulates)
    "nan_vertex": "",
    "degenerate": "no face has area",  # the one face has zero area; a few such faces are kept
    "procedural": "'Coords'",  # the reason names the node
    "driven": "'Driven Mapping'",
}


@pytest.fixture(scope="module")
def broken(tmp_path_factory):
    d = tmp_path_factory.mktemp("broken")
    spot = data_file("spot", "spot_texture.png")
    blub = os.path.join(os.path.dirname(os.path.dirname(spot)), "blub", "blub_texture.png")
    res, _ = run_blender("bg_broken.py", [d / "r.json", spot, blub if os.path.exists(blub) else spot])
    return res


@pytest.mark.parametrize("name", sorted(EXPECT))
def test_reported_and_untouched(broken, name):
    r = broken["convert_object"][name]
    print(name, r)
    assert r["status"] in ("skipped", "failed"), r
    assert name in r["message"] and EXPECT[name] in r["message"], r
    assert broken["unchanged_after_skip"][name]
    assert broken["unchanged_after_operator"][name]
    assert any(name in m for m in broken["last_run"]["skipped"]), broken["last_run"]


def test_nonmanifold_handled(broken):
    r = broken["convert_object"]["nonmanifold"]
    print(r)
    assert r["status"] in ("done", "skipped", "failed")
    if r["status"] != "done":
        assert "nonmanifold" in r["message"]


def test_not_a_mesh(broken):
    assert broken["convert_object"]["not_a_mesh"]["status"] == "skipped"


def test_operator_no_exception(broken):
    assert broken["operator"] in (["FINISHED"], ["CANCELLED"]), broken["operator"]


def test_modifiers_warn(broken):
    sub = broken["modifiers"]["with_subsurf"]
    assert sub["status"] == "done"
    assert any("SUBSURF" in w and "apply them first" in w for w in sub["warnings"]), sub
    dfm = broken["modifiers"]["with_armature"]
    assert dfm["status"] == "done"
    assert any("keep it valid" in w for w in dfm["warnings"]), dfm


def test_two_materials_two_images(broken):
    t = broken["two_materials"]
    assert t["status"] == "done"
    assert t["mesh"] == ["good", "other"]                       # the mesh's own list is untouched
    assert all("MeshColors" in n for n in t["slots"])           # both slots converted
    assert t["images"][0] == t["images"][1] == "MC two_materials"  # one MCT holds both images
