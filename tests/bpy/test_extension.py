"""The 4.2+ extension in an official Blender (bpy wheel): installed from its zip the way Blender
installs extensions, converting spot through the operator and the Python entry point, Cycles
renders of the original and the converted material (PSNR >= 40 dB), save, reload, restore,
export; and the Blender API changes since 3.4 (see each test)."""
import glob
import importlib
import json
import os
import subprocess
import sys
import warnings

import pytest

from conftest import BPY as bpy, cmake_version, data_file, extension_zip

RENDER = dict(size=96, samples=8, cameras=2)  # a few seconds per render on 2 cores
PSNR_FLOOR = 40.0


def sub(addon, name):
    """A submodule of the installed add-on (blender.demo, blender.extract, ...)."""
    return importlib.import_module(addon.__name__ + "." + name)


def spot(addon, name="spot", model=("spot", "spot_triangulated.obj", "spot_texture.png")):
    before = set(bpy.data.objects)
    bpy.ops.wm.obj_import(filepath=data_file(model[0], model[1]))
    obj = next(o for o in bpy.data.objects if o not in before)
    obj.name = name
    img = bpy.data.images.load(data_file(model[0], model[2]), check_existing=True)
    obj.data.materials.clear()
    obj.data.materials.append(sub(addon, "blender.demo").textured_material("%s source" % name, img))
    for o in bpy.context.view_layer.objects:
        o.select_set(False)
    obj.select_set(True)
    bpy.context.view_layer.objects.active = obj
    return obj


def test_zip_layout_and_blenders_own_validation():
    """The zip is what `blender --command extension build --split-platforms` makes (manifest at
    the root with [build.generated], the wheels under wheels/, no vendored core), and this
    Blender's own extension tool validates it."""
    import tomllib
    import zipfile
    z = extension_zip()
    names = zipfile.ZipFile(z).namelist()
    manifest = tomllib.loads(zipfile.ZipFile(z).read("blender_manifest.toml").decode())
    assert manifest["version"] == cmake_version() and manifest["id"] == "mesh_colors"
    assert manifest["build"]["generated"]["platforms"] == ["linux-x64"]
    wheels = manifest["wheels"]
    assert all(w.lstrip("./") in names for w in wheels), (wheels, names)
    tag = "cp%d%d" % sys.version_info[:2]
    assert any("-%s-%s-manylinux" % (tag, tag) in w for w in wheels), (tag, wheels)
    assert not any(n.startswith("meshcolors/") for n in names)
    cli = os.path.join(bpy.utils.system_resource('SCRIPTS'), "addons_core", "bl_pkg", "cli", "blender_ext.py")
    out = subprocess.run([sys.executable, cli, "validate", z], capture_output=True, text=True, timeout=120)
    print(out.stdout.strip())
    assert out.returncode == 0 and "Success" in out.stdout, out.stdout + out.stderr


def test_installed_as_an_extension(addon):
    """The add-on is bl_ext.user_default.mesh_colors; `import meshcolors` is the wheel Blender
    installed into the fresh user folder (no sys.path tricks), of the project's one version, and
    is the build for Blender (no OpenImageIO: file access raises a clear OSError)."""
    print("Blender %s, Python %s" % (bpy.app.version_string, sys.version.split()[0]))
    assert addon.__name__ == "bl_ext.user_default.mesh_colors"
    import meshcolors
    import numpy
    site = os.path.join(os.environ["BLENDER_USER_EXTENSIONS"], ".local")
    assert meshcolors.__file__.startswith(site), meshcolors.__file__
    assert meshcolors.__version__ == cmake_version()
    from meshcolors import _version
    assert _version.__version__ == cmake_version()
    ok, msg = addon.core_status()
    assert ok, msg
    print("core:", msg, "numpy", numpy.__version__)
    with pytest.raises(OSError, match="built without OpenImageIO"):
        meshcolors.Image.read(data_file("spot", "spot_texture.png"))
    so = glob.glob(os.path.join(os.path.dirname(meshcolors.__file__), "_core*.so"))
    assert len(so) == 1 and "cpython-%d%d" % sys.version_info[:2] in so[0]
    try:
        dyn = subprocess.run(["readelf", "-d", so[0]], capture_output=True, text=True).stdout
    except FileNotFoundError:
        dyn = ""
    if dyn:  # nothing but glibc: libstdc++/libgcc are linked in
        needed = sorted(l.split("[")[1].rstrip("]") for l in dyn.splitlines() if "(NEEDED)" in l)
        assert set(needed) <= {"libc.so.6", "libm.so.6", "ld-linux-x86-64.so.2", "libpthread.so.0"}, needed


def test_convert_spot_operator_render_save_reload_restore_export(scene, addon, outdir):
    obj = spot(addon)
    with warnings.catch_warnings():
        warnings.simplefilter("error", DeprecationWarning)  # 5.x: no deprecated API on this path
        res = bpy.ops.mesh_colors.convert()
    assert res == {'FINISHED'}, res
    figs = sub(addon, "blender.store").figures_of(obj)
    print("figures:", {k: figs.get(k) for k in ("samples", "texture_psnr", "seconds", "paired_fraction")})
    me = obj.data
    assert "MeshColors" in me.uv_layers and "mc_u_s" in me.attributes
    info = obj.get("mesh_colors")
    conv = json.loads(info["converted"])
    assert obj.material_slots[0].material.name == conv[0]

    r = bpy.context.scene.render
    before = (r.engine, r.image_settings.file_format, r.image_settings.color_mode, r.filepath,
              getattr(r.image_settings, "media_type", None))
    rc = sub(addon, "blender.render").render_compare([obj], os.path.join(outdir, "renders"), **RENDER)
    print("render PSNR per camera:", ["%.2f" % p for p in rc["psnr"]])
    assert rc["psnr_min"] >= PSNR_FLOOR, rc
    after = (r.engine, r.image_settings.file_format, r.image_settings.color_mode, r.filepath,
             getattr(r.image_settings, "media_type", None))
    assert after == before  # render settings it changed are put back

    # Export in this session: the core's own writers (this build has no OpenImageIO; the export
    # re-packs with the 8-bit adjustment). Blender reads what they wrote: chain.exr (half) and
    # chain.tif (float) hold the same level 0, base.png is RGBA 8-bit.
    live = os.path.join(outdir, "export_live")
    bpy.context.scene.mesh_colors.export_files = {"base.png", "atlas.png", "chain.exr", "chain.tif"}  # all
    assert bpy.ops.mesh_colors.export(directory=live) == {'FINISHED'}
    files = sorted(os.path.relpath(os.path.join(d, f), live) for d, _, fs in os.walk(live) for f in fs)
    print("exported in session:", files)
    for name in ("base.png", "atlas.png", "chain.exr", "chain.tif"):
        assert os.path.join("spot", name) in files, files
    pixels = sub(addon, "blender.store").image_pixels
    exr, tif, png = (bpy.data.images.load(os.path.join(live, "spot", n)) for n in ("chain.exr", "chain.tif", "base.png"))
    assert tuple(exr.size) == tuple(tif.size) and exr.size[0] > 0, (tuple(exr.size), tuple(tif.size))
    assert png.size[0] > 0 and png.channels == 4
    for img in (exr, tif):  # Blender guesses sRGB for float TIFF: read both files' values as they are
        img.colorspace_settings.name = "Non-Color"
    e, t = pixels(exr), pixels(tif)
    assert float(t[..., 3].max()) == 1.0 and float(t[..., :3].std()) > 0.01  # real content
    err = float(abs(e - t).max())
    print("chain.exr vs chain.tif level 0 (%d x %d): max difference %.2e" % (exr.size[0], exr.size[1], err))
    assert err <= 1e-3  # half precision on [0, 1]
    for img in (exr, tif, png):
        bpy.data.images.remove(img)

    blend = os.path.join(outdir, "spot.blend")
    bpy.ops.wm.save_as_mainfile(filepath=blend)
    bpy.ops.wm.open_mainfile(filepath=blend)
    assert "bl_ext.user_default.mesh_colors" in [a.module for a in bpy.context.preferences.addons]
    obj = bpy.data.objects["spot"]
    info = obj.get("mesh_colors")
    assert info is not None and bpy.data.images[info["image"]].packed_file is not None
    assert obj.material_slots[0].material.name == json.loads(info["converted"])[0]
    for o in bpy.context.view_layer.objects:
        o.select_set(o == obj)
    bpy.context.view_layer.objects.active = obj

    # Export from what the reloaded .blend stores: the same bytes as in the session.
    export_dir = os.path.join(outdir, "export")
    bpy.context.scene.mesh_colors.export_files = {"base.png", "atlas.png", "chain.exr", "chain.tif"}  # all
    assert bpy.ops.mesh_colors.export(directory=export_dir) == {'FINISHED'}
    files = sorted(os.listdir(export_dir))
    print("exported after reload:", files)
    assert "spot_mct.json" in files
    for name in ("base.png", "atlas.png", "chain.exr", "chain.tif"):
        a, b = (open(os.path.join(d, "spot", name), "rb").read() for d in (live, export_dir))
        assert a == b, name

    assert bpy.ops.mesh_colors.restore() == {'FINISHED'}
    assert obj.material_slots[0].material.name == "spot source"


def test_python_entry_point(scene, addon):
    """The README's scripting example, installed as an extension."""
    from bl_ext.user_default import mesh_colors  # the README's import for the extension
    assert mesh_colors is addon
    # repository-independent form (legacy add-on or any extension repository), as documented
    found = next(sys.modules[a.module] for a in bpy.context.preferences.addons
                 if a.module.rpartition(".")[2] == "mesh_colors")
    assert found is addon
    obj = spot(addon)
    f = mesh_colors.convert_object(obj, method="area", resolution=3)
    assert f["status"] == "done", f
    assert f["samples"] > 0
    print("entry point: %s, %d samples, texture PSNR %s" % (f["status"], f["samples"], f.get("texture_psnr")))
    again = mesh_colors.convert_object(obj, method="area", resolution=3)
    assert again["status"] == "unchanged", again


def test_blub_quads_entry_point_and_render(scene, addon, outdir):
    """blub as quads (kept as quads: (S+1)x(S+1) blocks) through the entry point, rendered."""
    obj = spot(addon, "blub", ("blub", "blub_quadrangulated.obj", "blub_texture.png"))
    assert {p.loop_total for p in obj.data.polygons} == {4}
    f = addon.convert_object(obj, method="area", resolution=3)
    assert f["status"] == "done", f
    rc = sub(addon, "blender.render").render_compare([obj], os.path.join(outdir, "r"), size=64, samples=4, cameras=1)
    print("blub: %d samples, render PSNR %.2f dB" % (f["samples"], rc["psnr_min"]))
    assert rc["psnr_min"] >= PSNR_FLOOR, rc


def test_mc_attributes_never_the_source_uv(scene, addon):
    """Since 3.5 every 2D-vector corner attribute is a UV map: after a conversion mc_u_s shows
    up in uv_layers. A forced re-conversion must read the original UVs, not MeshColors or mc_*,
    even when one of those is the active render UV map."""
    obj = spot(addon)
    f = addon.convert_object(obj, resolution=2)
    assert f["status"] == "done", f
    me = obj.data
    names = [u.name for u in me.uv_layers]
    print("uv_layers after conversion:", names)
    src = next(n for n in names if n != "MeshColors" and not n.startswith("mc_"))
    for n in names:
        if n.startswith("mc_") or n == "MeshColors":
            me.uv_layers[n].active_render = True
            ex = sub(addon, "blender.extract").extract(obj)
            assert ex.uv_maps == [src], (n, ex.uv_maps)
    assert sub(addon, "blender.extract").image_uv_map_default(me) == src


def test_smooth_by_angle_is_not_a_topology_change(scene, addon):
    """4.1 removed auto smooth: "Shade Auto Smooth" (and old files) add a "Smooth by Angle"
    geometry-nodes modifier, which only sets sharp edges; no "changes topology" warning for it,
    while a real topology modifier still warns."""
    obj = spot(addon)
    if bpy.app.version >= (4, 1, 0):
        res = bpy.ops.object.shade_auto_smooth()
        if res != {'FINISHED'}:
            # bpy (no window) loads the Essentials asset asynchronously and cancels ("Asset loading
            # is unfinished"): add what the operator adds, the same node group from the same file.
            path = os.path.join(bpy.utils.system_resource('DATAFILES'), "assets", "geometry_nodes",
                                "smooth_by_angle.blend")
            with bpy.data.libraries.load(path) as (src, dst):
                dst.node_groups = ["Smooth by Angle"]
            obj.modifiers.new("Smooth by Angle", 'NODES').node_group = dst.node_groups[0]
        mods = [(m.type, m.node_group.name if m.type == 'NODES' and m.node_group else None) for m in obj.modifiers]
        print("modifiers after Shade Auto Smooth:", mods)
        assert any(t == 'NODES' and g and g.startswith("Smooth by Angle") for t, g in mods), mods
    ex = sub(addon, "blender.extract").extract(obj)
    assert not any("topology" in w for w in ex.warnings), ex.warnings
    obj.modifiers.new("sub", 'SUBSURF')
    ex = sub(addon, "blender.extract").extract(obj)
    assert any("topology" in w and "SUBSURF" in w for w in ex.warnings), ex.warnings


def test_render_settings_with_video_output(scene, addon, outdir):
    """5.0 added image_settings.media_type: with the scene set to video (or multilayer) output,
    setting file_format alone fails. render_compare sets media_type first and puts back what it
    changed."""
    obj = spot(addon)
    assert addon.convert_object(obj, resolution=2)["status"] == "done"
    s = bpy.context.scene.render.image_settings
    if hasattr(s, "media_type"):
        s.media_type = 'VIDEO'
        before = (s.media_type, s.file_format)
    else:
        s.file_format = 'OPEN_EXR_MULTILAYER'
        before = (None, s.file_format)
    rc = sub(addon, "blender.render").render_compare([obj], os.path.join(outdir, "r"), size=48, samples=4, cameras=1)
    assert rc["psnr_min"] >= 30, rc
    assert (getattr(s, "media_type", None), s.file_format) == before


def test_material_api_has_no_deprecations(scene, addon):
    """5.0 deprecates Material.use_nodes (materials always use nodes): the add-on's own material
    code guards it by version."""
    with warnings.catch_warnings():
        warnings.simplefilter("error", DeprecationWarning)
        img = bpy.data.images.new("t", 4, 4)
        mat = sub(addon, "blender.demo").textured_material("m", img)
        assert sub(addon, "blender.extract").find_principled(mat) is not None
        bsdf, node = sub(addon, "blender.extract").find_base_color_image(mat)
        assert node is not None and node.image == img


def test_numpy_is_left_alone(addon):
    """The numpy alias shim (np.bool & co. for 3.4/3.5's glTF importer) is for < 3.6 only."""
    import numpy as np
    from bl_ext.user_default.mesh_colors import compat
    compat.numpy_aliases_for_old_gltf()
    if bpy.app.version >= (3, 6, 0):
        assert "bool" not in np.__dict__ or np.__dict__["bool"] is not bool


def test_no_core_platform_message(addon, monkeypatch):
    """Windows/macOS users get no wheel: the panel and the operators' tooltip say that no compiled
    core exists for their platform (not "build it with cmake"); on Linux x86-64 nothing is said."""
    import platform
    core = sub(addon, "core")
    assert core.platform_note() is None  # this machine: Linux x86-64
    for plat, machine, word in (("win32", "AMD64", "Windows"), ("darwin", "arm64", "macOS")):
        monkeypatch.setattr(sys, "platform", plat)
        monkeypatch.setattr(platform, "machine", lambda m=machine: m)
        note = core.platform_note()
        assert note.startswith("No compiled meshcolors core exists for %s" % word), note
        assert "cmake" not in note.lower()
        assert core.explain(ModuleNotFoundError("No module named 'meshcolors'")) == note  # what the panel shows
    monkeypatch.undo()


def test_principled_maps_on_4x_sockets(scene, addon):
    """Issue 11 on 4.x names (Emission Color, Specular IOR Level, Coat Weight, Sheen Weight: 4.0
    renamed them) and the 4.1+ corner normals: every input the add-on converts resolves, an image
    on each is found, the tangents read, and a roughness map converts into the base color's layout."""
    compat = sub(addon, "compat")
    maps = sub(addon, "blender.maps")
    obj = spot(addon)
    mat = obj.material_slots[0].material
    tree = mat.node_tree
    bsdf = sub(addon, "blender.extract").find_principled(mat)
    for label, names, _ in compat.PRINCIPLED_MAPS:
        assert compat.principled_input(bsdf, names) is not None, (label, names)
    img = bpy.data.images.load(data_file("spot", "spot_texture.png"), check_existing=True)
    for label, names, _ in compat.PRINCIPLED_MAPS[4:8]:
        t = tree.nodes.new("ShaderNodeTexImage")
        t.image = img
        tree.links.new(t.outputs["Color"], compat.principled_input(bsdf, names))
    found = maps.input_images(bsdf, [], mat.name)
    assert set(found) == {"Base Color", "Emission Color", "Specular", "Coat", "Sheen"}, found
    me = obj.data
    t = compat.corner_tangents(me, me.uv_layers[0].name)
    n = compat.corner_normals(me)
    assert t.shape == (len(me.loops), 4) and n.shape == (len(me.loops), 3)
    assert abs(float(abs(t[:, 3]).mean()) - 1.0) < 1e-6 and abs(float((n * n).sum(1).mean()) - 1.0) < 1e-3
    for l in list(tree.links):
        if l.to_node == bsdf and l.to_socket.name != "Base Color":
            tree.links.remove(l)
    rough = tree.nodes.new("ShaderNodeTexImage")
    rough.image = img
    tree.links.new(rough.outputs["Color"], bsdf.inputs["Roughness"])
    f = addon.convert_object(obj, resolution=2)
    assert f["status"] == "done" and list(f["maps"]) == ["Base Color", "Roughness"], f
    assert f["maps"]["Roughness"]["samples"] == f["maps"]["Base Color"]["samples"]
    assert sub(addon, "blender.export").stored_maps(obj) == ["Roughness"]
