"""All methods (point, area, fit) and resolution policies (density, fixed, error target) through
the add-on, from scripts and from the operator with the panel's settings."""
import pytest

from conftest import core_has_pack, requires_blender, requires_core, run_blender

pytestmark = [requires_blender, requires_core,
              pytest.mark.skipif(not core_has_pack(), reason="the core has no meshcolors.pack yet")]


@pytest.fixture(scope="module")
def methods(tmp_path_factory):
    d = tmp_path_factory.mktemp("methods")
    res, _ = run_blender("bg_methods.py", [d / "r.json"])
    for k, v in res["convert_object"].items():
        print(k, v)
    return res


def test_every_method_and_policy(methods):
    r = methods["convert_object"]
    for k, v in r.items():
        assert v["status"] == "done", (k, v)
    for m in ("point", "area", "fit"):
        assert r[m + "/fixed"]["r_min"] == r[m + "/fixed"]["r_max"] == 3
    # at equal resolution fit <= area <= point in error (higher PSNR), as SPEC 4 expects
    assert r["fit/fixed"]["error_psnr"] >= r["area/fixed"]["error_psnr"] - 0.05
    assert r["area/fixed"]["error_psnr"] >= r["point/fixed"]["error_psnr"] - 0.05


def test_operator_uses_panel_settings(methods):
    assert methods["op"] == ["FINISHED"]
    f = methods["op_figures"]
    assert f["method"] == "fit" and f["resolution"] == "rmse:4.0"


def test_bad_options_raise_clearly(methods):
    assert "method must be one of" in methods["bad_option"]
    assert "unknown option 'colour'" in methods["unknown_option"]
