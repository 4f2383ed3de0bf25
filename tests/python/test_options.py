"""The typed boundary: SampleOptions / TextureOptions and the result structs are the C++ ones,
their defaults live in the C++ headers only, values are converted strictly, and every caller
(the Python functions, the pipeline, the add-on's settings, the demo's command line) reads them."""
import inspect
import os
import re
import sys

import numpy as np
import pytest

import meshcolors as mc
from meshes import cube, noise_image

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def header_defaults(header, struct):
    """{field: default text} of `struct` in a public header (the `type name = value;` lines)."""
    text = open(os.path.join(REPO, "cpp", "include", "meshcolors", header)).read()
    body = re.search(r"struct %s \{(.*?)\n\};" % struct, text, re.S).group(1)
    return {m.group(2): m.group(3).strip() for m in
            re.finditer(r"^\s*(\w[\w:<>]*)\s+(\w+)\s*=\s*([^;]+);", body, re.M)}


def cpp_value(text):
    """A C++ default initializer as Python sees it."""
    text = text.strip()
    m = re.fullmatch(r"size_t\((\d+)\)\s*<<\s*(\d+)", text)
    if m:
        return int(m.group(1)) << int(m.group(2))
    m = re.fullmatch(r"([\d.]+)\s*/\s*([\d.]+)", text)
    if m:
        return float(m.group(1)) / float(m.group(2))
    if text in ("true", "false"):
        return text == "true"
    if text.startswith(("Method::", "Weighting::", "Policy::")):
        return text.split("::")[1].lower()
    return float(text) if any(c in text for c in ".e") else int(text)


def test_every_default_is_the_cpp_one():
    cpp = header_defaults("meshcolors.h", "SampleOptions")
    o = mc.SampleOptions()
    checked = 0
    for name in mc.SampleOptions.fields:
        if name == "resolution":  # policy + fixed_r + target_rmse in C++
            assert cpp_value(cpp["policy"]) == "auto" and o.resolution == "auto"
            continue
        assert getattr(o, name) == pytest.approx(cpp_value(cpp[name])), name
        checked += 1
    t = mc.TextureOptions()
    cpp_t = header_defaults("texture.h", "TextureOptions")
    for name in mc.TextureOptions.fields:
        want = cpp_value(cpp_t[name])
        got = getattr(t, name)
        assert (got is None and want == -1) if name == "max_level" else got == pytest.approx(want), name
        checked += 1
    assert checked == len(mc.SampleOptions.fields) - 1 + len(mc.TextureOptions.fields)


def test_python_functions_restate_no_default():
    for fn in (mc.sample, mc.pack, mc.convert):
        for p in inspect.signature(fn).parameters.values():
            assert p.name not in mc.SampleOptions.fields + mc.TextureOptions.fields, (fn.__name__, p.name)


def test_consumers_read_the_core_defaults(monkeypatch):
    """Changing the C++ default is the only edit needed: the add-on's pipeline settings and the
    demo's command line take whatever meshcolors.SampleOptions() says."""
    real = mc.SampleOptions

    class Changed(real):
        def __init__(self, **kw):
            super().__init__(**dict({"max_r": 5, "method": "fit", "resolution": 3}, **kw))

    monkeypatch.setattr(mc, "SampleOptions", Changed)
    sys.path.insert(0, os.path.join(REPO, "addon"))
    try:
        from mesh_colors.io import pipeline
        s = pipeline.default_settings()
        assert (s.sample.max_r, s.sample.method, s.sample.resolution) == (5, "fit", 3)
    finally:
        sys.path.remove(os.path.join(REPO, "addon"))
    import meshcolors.demo as demo
    monkeypatch.setattr(demo, "SampleOptions", Changed)
    seen = {}
    monkeypatch.setattr(demo, "convert", lambda mesh, images, options: seen.setdefault("o", options) and 1 / 0)
    with pytest.raises(ZeroDivisionError):
        demo.main([])
    assert (seen["o"].max_r, seen["o"].method, seen["o"].resolution) == (5, "fit", 3)


@pytest.mark.parametrize("value,policy", [(4, 4), (np.int64(3), 3), (np.uint8(2), 2), ("5", 5), ("density", "density"),
                                          ("auto", "auto"), ("rmse:2", "rmse:2.0"), ("rmse:0.5", "rmse:0.5"),
                                          (mc.ErrorTarget(1.5), "rmse:1.5")])
def test_one_spelling_of_the_resolution(value, policy):
    assert mc.SampleOptions(resolution=value).resolution == policy
    assert str(mc.ErrorTarget(1.5)) == "rmse:1.5"


@pytest.mark.parametrize("value", ["error:2", "fixed", "Auto", "rmse:", "rmse:x", 2.5, True, None, "11", 11, -1, [4]])
def test_bad_resolutions_are_value_errors(value):
    with pytest.raises(ValueError):
        mc.SampleOptions(resolution=value)


@pytest.mark.parametrize("name,value", [("max_r", 0.7), ("max_r", True), ("max_r", "8"), ("max_r", 2 ** 40),
                                        ("threads", -1), ("fit_iterations", np.float64(3.0)),
                                        ("density_scale", "1"), ("density_scale", 0.0), ("density_scale", float("nan")),
                                        ("method", "Area"), ("method", 1), ("weighting", "screen"),
                                        ("sample_budget", 0.0), ("sample_budget", float("inf")),
                                        ("max_bytes", 0), ("no_such_option", 1)])
def test_bad_sample_options_are_value_errors(name, value):
    with pytest.raises(ValueError):
        mc.SampleOptions(**{name: value})
    o = mc.SampleOptions()
    with pytest.raises((ValueError, AttributeError)):
        setattr(o, name, value)
    assert o == mc.SampleOptions()  # a failed assignment changes nothing


@pytest.mark.parametrize("name,value", [("max_size", 1), ("exact", 1), ("adjust_8bit", "yes"), ("adjust_margin", 0.5),
                                        ("max_level", 11), ("max_level", 1.0), ("matching_effort", -1)])
def test_bad_texture_options_are_value_errors(name, value):
    with pytest.raises(ValueError):
        mc.TextureOptions(**{name: value})


def test_numpy_scalars_are_taken():
    o = mc.SampleOptions(max_r=np.int32(6), density_scale=np.float32(0.5), threads=np.int64(1))
    assert (o.max_r, o.density_scale, o.threads) == (6, 0.5, 1)
    assert mc.TextureOptions(exact=np.bool_(True), max_level=np.int16(2)).exact is True


def test_options_are_values():
    o = mc.SampleOptions(method="fit")
    p = o.replace(max_r=4)
    assert o.max_r == mc.SampleOptions().max_r and p.max_r == 4 and p.method == "fit"
    assert repr(o).startswith("SampleOptions(method='fit', resolution='auto'")
    assert eval(repr(o), {"SampleOptions": mc.SampleOptions}) == o
    assert o.as_dict()["method"] == "fit" and set(o.as_dict()) == set(mc.SampleOptions.fields)
    t = mc.TextureOptions(max_level=None)
    assert eval(repr(t), {"TextureOptions": mc.TextureOptions}) == t


def test_sample_and_pack_take_options_and_overrides():
    mesh = mc.Mesh(*cube())
    img = mc.Image(noise_image())
    o = mc.SampleOptions(method="point", resolution=2)
    a = mc.sample(mesh, [img], o)
    b = mc.sample(mesh, [img], o, resolution=3)
    c = mc.sample(mesh, [img], method="point", resolution=2)
    assert o.resolution == 2  # overrides never change the caller's options
    assert set(a.face_r) == {2} and set(b.face_r) == {3}
    assert np.array_equal(a.colors, c.colors)
    assert isinstance(a.stats, mc.SampleStats) and a.stats.samples == a.sample_count
    with pytest.raises(ValueError):
        mc.sample(mesh, [img], "point")  # the third argument is a SampleOptions, not a method
    t = mc.pack(mesh, a, mc.TextureOptions(max_size=64))
    assert isinstance(t.stats, mc.TextureStats) and t.stats.triangles == 0 and t.stats.quads == 6
    assert t.stats.as_dict()["quads"] == 6 and "quads=6" in repr(t.stats)
    e = mc.texture_error(mesh, [img], a)
    assert isinstance(e, mc.TextureError) and e.rmse >= 0 and e.as_dict()["texels"] == e.texels


def test_convert_runs_the_three_stages_with_progress_and_cancel():
    mesh = mc.Mesh(*cube())
    img = mc.Image(noise_image())
    stages = []
    r = mc.convert(mesh, [img], resolution=3, max_size=256, progress=lambda f, s: stages.append((f, s)))
    assert [s for _, s in stages if _ in (0.0,)][0] == "sampling"
    assert {s for _, s in stages} == {"sampling", "measuring", "packing"}
    assert all(b[0] >= a[0] for a, b in zip(stages, stages[1:])) and stages[-1][0] == pytest.approx(1.0)
    assert r.error is not None and r.texture.levels == 4 and set(r.seconds) == {"sample", "measure", "pack", "total"}
    f = r.figures()
    assert f["samples"] == r.colors.sample_count and f["mct_quads"] == 6 and f["error_psnr"] == r.error.psnr
    for stop_at in ("sampling", "measuring", "packing"):
        with pytest.raises(mc.Cancelled):
            mc.convert(mesh, [img], resolution=3, progress=lambda f, s: s != stop_at)
    with pytest.raises(ValueError):
        mc.convert(mesh, [img], no_such_option=1)
    for call in (lambda: mc.convert(mesh, [img], progress=1), lambda: mc.sample(mesh, [img], progress="x"),
                 lambda: mc.pack(mesh, r.colors, progress=0.5)):
        with pytest.raises(ValueError):
            call()
    assert mc.convert(mesh, [img], measure=False).error is None
