"""Command-line converter: textured model in, mesh color textures + renders + figures out.

  blender -b --python scripts/convert.py -- [INPUT] OUTDIR [options]
  blender -b --python scripts/convert.py                 # built-in demo model -> out/demo

INPUT: .obj (+.mtl), .gltf/.glb, .fbx, .ply or .blend. Every mesh whose material has an image on
a Principled BSDF input is converted; an .obj without .mtl gets --texture (or the one image beside
it). Every other image-textured Principled input (roughness, metallic, normal, emission, ...)
converts into the same layout, its texture PSNR printed per map. Writes OUTDIR/<name>.blend (its
images half float; --float32 for 32-bit), OUTDIR/mct/ (texture files: --export, default base.png
and atlas.png, per map), OUTDIR/renders/ (Cycles, original
and converted from the same cameras), OUTDIR/<name>_figures.json. Exit status 0 when at least one
object was converted, 2 when none, 1 on an error.
"""
import argparse
import glob
import json
import math
import os
import sys
import time
import traceback

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
IMAGE_EXT = (".png", ".jpg", ".jpeg", ".tga", ".tif", ".tiff", ".exr", ".bmp")


def _args():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    ap = argparse.ArgumentParser(prog="blender -b --python scripts/convert.py --", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("paths", nargs="*", help="[INPUT] OUTDIR")
    # Unset options take the core's defaults (meshcolors.SampleOptions).
    ap.add_argument("--method", choices=("area", "point", "fit"), help="default: the core's (area)")
    ap.add_argument("--resolution",
                    help="an int r | auto | density | rmse:X (error target, 8-bit sRGB scale); default: the core's (auto)")
    ap.add_argument("--max-r", type=int, help="cap on r for auto, density and rmse:X; default: the core's")
    ap.add_argument("--density-scale", type=float,
                    help="density (and auto's faces of few texels): S_f >= scale x texels per face edge; default: the core's (1). Magnified "
                    "low-resolution textures (pixel art) need more: 8 for Linear, 32 for Closest")
    ap.add_argument("--threads", type=int, help="0: all cores (default)")
    ap.add_argument("--no-triangulate", action="store_true",
                    help="skip objects with n-gons instead of triangulating them (quads stay quads either way)")
    ap.add_argument("--evaluated", action="store_true",
                    help="convert the evaluated mesh: apply the modifier stack (Subdivision, Mirror, Array, ...) first")
    ap.add_argument("--float32", action="store_true",
                    help="store the images in the .blend as 32-bit float (default: half float, half the size)")
    ap.add_argument("--export", default="base,atlas",
                    help="texture files to write, comma-separated from base (base.png), atlas (atlas.png), "
                    "exr (chain.exr, half, MIP levels), tif (chain.tif, float, one subimage per level), or all; "
                    "default base,atlas; none: no files")
    ap.add_argument("--texture", help="image for meshes that have UVs but no textured material (.obj without .mtl)")
    ap.add_argument("--size", type=int, default=160, help="render size in pixels")
    ap.add_argument("--samples", type=int, default=16, help="Cycles samples per pixel")
    ap.add_argument("--cameras", type=int, default=3)
    ap.add_argument("--no-render", action="store_true")
    ap.add_argument("--raking", action="store_true",
                    help="render under a grazing sun and a dim world (shows normal maps) instead of the default light")
    a = ap.parse_args(argv)
    if len(a.paths) > 2:
        ap.error("expected [INPUT] OUTDIR")
    names = {"base": "base.png", "atlas": "atlas.png", "exr": "chain.exr", "tif": "chain.tif"}
    asked = [w.strip() for w in a.export.split(",") if w.strip()]
    if asked == ["all"]:
        asked = list(names)
    elif asked == ["none"]:
        asked = []
    bad = [w for w in asked if w not in names]
    if bad:
        ap.error("--export: unknown file %r (base, atlas, exr, tif, all or none)" % bad[0])
    a.export_files = [names[w] for w in names if w in asked]
    if len(a.paths) == 2:
        a.input, a.outdir = a.paths
    elif len(a.paths) == 1 and os.path.isfile(a.paths[0]):
        a.input, a.outdir = a.paths[0], os.path.join(os.getcwd(), "out", os.path.splitext(os.path.basename(a.paths[0]))[0])
    else:
        a.input = None
        a.outdir = a.paths[0] if a.paths else os.path.join(os.getcwd(), "out", "demo")
    return a


def _setup_paths():
    """The add-on from this checkout; its core vendored (build_addon.py --vendor) or python/.
    MESHCOLORS_PYTHONPATH (os.pathsep-separated) is searched first for the core."""
    sys.path.insert(0, os.path.join(ROOT, "addon"))
    vendored = os.path.join(ROOT, "addon", "mesh_colors", "meshcolors")
    if not os.path.exists(vendored) and os.path.isdir(os.path.join(ROOT, "python", "meshcolors")):
        sys.path.insert(1, os.path.join(ROOT, "python"))
    extra = os.environ.get("MESHCOLORS_PYTHONPATH")
    if extra:
        for p in reversed(extra.split(os.pathsep)):
            sys.path.insert(0, p)
        os.environ["MESHCOLORS_ADDON_NO_VENDORED"] = "1"


def _numpy_compat():
    """Blender 3.4/3.5's glTF importer uses aliases removed in numpy 1.24; 3.6+ does not, and
    there numpy is left alone (mesh_colors.compat.numpy_aliases_for_old_gltf, inlined here)."""
    import bpy
    if bpy.app.version >= (3, 6, 0):
        return
    import numpy as np
    for name, typ in (("bool", bool), ("int", int), ("float", float), ("object", object), ("str", str)):
        if name not in np.__dict__:
            setattr(np, name, typ)


def import_file(bpy, path):
    ext = os.path.splitext(path)[1].lower()
    if not os.path.isfile(path):
        raise SystemExit("input not found: %s" % path)
    if ext == ".blend":
        bpy.ops.wm.open_mainfile(filepath=path)
        return
    if ext == ".obj":
        if "obj_import" in dir(bpy.ops.wm):
            bpy.ops.wm.obj_import(filepath=path)
        else:
            bpy.ops.import_scene.obj(filepath=path)
    elif ext in (".gltf", ".glb"):
        _numpy_compat()
        bpy.ops.import_scene.gltf(filepath=path)
    elif ext == ".fbx":
        bpy.ops.import_scene.fbx(filepath=path)
    elif ext == ".ply":
        if "ply_import" in dir(bpy.ops.wm):
            bpy.ops.wm.ply_import(filepath=path)
        else:
            bpy.ops.import_mesh.ply(filepath=path)
    else:
        raise SystemExit("unsupported input format %s (obj, gltf, glb, fbx, ply, blend)" % ext)


def _guess_texture(path):
    folder = os.path.dirname(os.path.abspath(path))
    images = sorted(f for f in glob.glob(os.path.join(folder, "*")) if f.lower().endswith(IMAGE_EXT))
    if len(images) == 1:
        return images[0]
    stem = os.path.splitext(os.path.basename(path))[0].split("_")[0].lower()
    same = [f for f in images if os.path.basename(f).lower().startswith(stem)]
    return same[0] if len(same) == 1 else None


def texture_untextured(bpy, objs, texture):
    """Give meshes with UVs but no image-textured material a Principled material with `texture`."""
    from mesh_colors.blender import demo, extract
    img = None
    done = []
    for o in objs:
        if o.type != 'MESH' or not o.data.uv_layers:
            continue
        if any(extract.find_base_color_image(s.material)[1] is not None for s in o.material_slots):
            continue
        if img is None:
            img = bpy.data.images.load(texture)
        mat = demo.textured_material(os.path.splitext(os.path.basename(texture))[0], img)
        if o.material_slots:
            for s in o.material_slots:
                s.material = mat
        else:
            o.data.materials.append(mat)
        done.append(o.name)
    return done


def main():
    a = _args()
    _setup_paths()
    import bpy
    import mesh_colors
    try:
        mesh_colors.register()
    except ValueError:
        pass  # already registered (enabled add-on)
    ok, msg = mesh_colors.core_status()
    if not ok:
        print("ERROR: " + msg)
        sys.exit(1)
    from mesh_colors.blender import render, export, demo
    os.makedirs(a.outdir, exist_ok=True)
    t0 = time.perf_counter()
    if a.input is None:
        bpy.ops.wm.read_factory_settings(use_empty=True)
        objs = demo.demo_scene()
        name = "demo"
    else:
        if not a.input.lower().endswith(".blend"):
            bpy.ops.wm.read_factory_settings(use_empty=True)
        import_file(bpy, a.input)
        name = bpy.path.clean_name(os.path.splitext(os.path.basename(a.input))[0])
        objs = [o for o in bpy.context.scene.objects if o.type == 'MESH']
        tex = a.texture or (_guess_texture(a.input) if a.input.lower().endswith(".obj") else None)
        if tex:
            added = texture_untextured(bpy, objs, tex)
            if added:
                print("textured %s with %s" % (", ".join(added), tex))
    import_seconds = time.perf_counter() - t0
    given = dict(method=a.method, resolution=a.resolution, max_r=a.max_r, threads=a.threads,
                 density_scale=a.density_scale)
    opts = {k: v for k, v in given.items() if v is not None}
    opts["triangulate_ngons"] = not a.no_triangulate
    opts["evaluated_mesh"] = bool(a.evaluated)
    opts["half_float"] = not a.float32
    summary = {"input": a.input or "built-in demo", "outdir": os.path.abspath(a.outdir),
               "blender": bpy.app.version_string, "import_seconds": import_seconds, "options": opts,
               "objects": {}, "skipped": [], "renders": None}
    converted = []
    t = time.perf_counter()
    for o in objs:
        try:
            f = mesh_colors.convert_object(o, force=True, **opts)
        except Exception as exc:  # noqa: BLE001 - reported, the next object still runs
            f = {"status": "failed", "message": "%s: %s" % (o.name, exc)}
            traceback.print_exc()
        if f["status"] == "done":
            converted.append(o)
            summary["objects"][o.name] = f
            print("converted %s" % f["message"])
        else:
            summary["skipped"].append(f["message"])
            print("skipped %s" % f["message"])
        for w in f.get("warnings", []):
            print("warning: " + w)
    summary["convert_seconds"] = time.perf_counter() - t
    files = []
    if converted:
        mct_dir = os.path.join(a.outdir, "mct")
        t = time.perf_counter()
        if a.export_files:
            for o in converted:
                files += export.export_object(o, mct_dir, files=a.export_files)
        summary["export_seconds"] = time.perf_counter() - t
        if not a.no_render:
            t = time.perf_counter()
            summary["renders"] = render.render_compare(converted, os.path.join(a.outdir, "renders"),
                                                       size=a.size, samples=a.samples, cameras=a.cameras,
                                                       prefix=name, **(render.RAKING if a.raking else {}))
            summary["renders"]["seconds"] = time.perf_counter() - t
    blend = os.path.join(a.outdir, name + ".blend")
    t = time.perf_counter()
    bpy.ops.wm.save_as_mainfile(filepath=os.path.abspath(blend))  # packed EXRs are compressed already
    summary["save_seconds"] = time.perf_counter() - t
    summary["blend"] = os.path.abspath(blend)
    summary["mct_files"] = files
    summary["seconds"] = time.perf_counter() - t0
    fig = os.path.join(a.outdir, name + "_figures.json")
    with open(fig, "w") as fh:
        json.dump(summary, fh, indent=1, default=lambda x: None if isinstance(x, float) and not math.isfinite(x) else str(x))
    print("\n== Mesh Colors: %d converted, %d skipped, %.1f s" % (len(converted), len(summary["skipped"]), summary["seconds"]))
    for n, f in summary["objects"].items():
        print("  %-24s samples %9d  %.3f s  texture PSNR %s dB  texel eff %s  zero-area faces %d" % (
            n, f.get("samples", 0), f.get("total_seconds", 0), "%.2f" % f["error_psnr"] if "error_psnr" in f else "-",
            "%.1f%%" % (100 * f["mct_texel_efficiency"]) if "mct_texel_efficiency" in f else "-",
            f.get("degenerate_faces", 0)))
        for m, mf in f.get("maps", {}).items():
            print("  %-24s map %-22s samples %9d  texture PSNR %s dB" % (
                "", m, mf.get("samples", 0), "%.2f" % mf["error_psnr"] if mf.get("error_psnr") is not None else "-"))
        if "stored_bytes" in f:
            print("  %-24s stored bytes %d (all maps: float32 mesh colors + level-0 textures)" % ("", f["stored_bytes"]))
        for c in f.get("changes", []):
            print("  %-24s %s" % ("", c))
    if summary["renders"]:
        print("  render PSNR (original vs converted, Cycles %d spp): %s dB" % (
            a.samples, ", ".join("%.2f" % p for p in summary["renders"]["psnr"])))
    print("  blend:   %s\n  figures: %s\n  textures: %s\n  renders: %s" % (
        summary["blend"], os.path.abspath(fig), os.path.abspath(os.path.join(a.outdir, "mct")),
        os.path.abspath(os.path.join(a.outdir, "renders"))))
    sys.exit(0 if converted else 2)


if __name__ == "__main__":
    try:
        main()
    except SystemExit:
        raise
    except Exception:  # noqa: BLE001
        traceback.print_exc()
        sys.exit(1)
