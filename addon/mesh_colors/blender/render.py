"""Cycles renders of the original and the converted material from the same cameras, and their
PSNR (8-bit sRGB, over the pixels the objects cover). Used by tests and scripts/convert.py.

Small and fast on purpose: 128 px, 16 samples, fixed seed (both renders trace the same paths,
so their difference is the material's), no denoising (Debian's Cycles fails with it on).
"""
import json
import math
import os

import bpy
import numpy as np
from mathutils import Vector

from .. import compat
from ..io.pipeline import psnr
from . import store


def _bounds(objs):
    pts = [o.matrix_world @ Vector(c) for o in objs for c in o.bound_box]
    lo = Vector((min(p.x for p in pts), min(p.y for p in pts), min(p.z for p in pts)))
    hi = Vector((max(p.x for p in pts), max(p.y for p in pts), max(p.z for p in pts)))
    return (lo + hi) / 2, max((hi - lo).length / 2, 1e-3)


def _swap(objs, which):
    for o in objs:
        info = o.get(store.PROP)
        names = list(info["originals"]) if which == "original" else json.loads(info[which])
        conv = json.loads(info["converted"])
        for k, slot in enumerate(o.material_slots):
            if k < len(conv) and conv[k]:
                slot.link = 'OBJECT'
                slot.material = bpy.data.materials.get(names[k])


def _load_png(path):
    img = bpy.data.images.load(path, check_existing=False)
    try:
        a = store.image_pixels(img).copy()
    finally:
        bpy.data.images.remove(img)
    return a


# A grazing sun (10 degrees above the horizon) and a dim world: the light that shows normal maps
# (under the default sun and white world a bump pattern hardly changes the image).
RAKING = dict(sun_rotation=(1.4, 0.0, 0.5), sun_energy=5.0, world_strength=0.15)


def render_compare(objs, outdir, size=128, samples=16, cameras=3, prefix=None, sun_rotation=(0.6, 0.2, 0.8),
                   sun_energy=3.0, world_strength=1.0, variant="converted"):
    """Render each camera with the original and with the converted materials; returns a dict
    with per-camera PSNR (masked to the objects) and the file names. The light: one sun
    (Euler rotation, energy) and a white world of the given strength (RAKING: a grazing sun).
    variant: the material names of obj["mesh_colors"] to compare with the originals
    ("converted"; tests compare other variants stored under another key)."""
    scene = bpy.context.scene
    os.makedirs(outdir, exist_ok=True)
    objs = [o for o in objs if o.get(store.PROP) is not None]
    if not objs:
        raise ValueError("no converted objects to render")
    prefix = prefix or bpy.path.clean_name(objs[0].name)
    r = scene.render
    cy = scene.cycles
    cycles_keys = [k for k in ("samples", "use_denoising", "use_preview_denoising", "seed", "device",
                               "use_adaptive_sampling") if hasattr(cy, k)]
    saved = dict(engine=r.engine, x=r.resolution_x, y=r.resolution_y, pct=r.resolution_percentage,
                 camera=scene.camera, path=r.filepath, transparent=r.film_transparent,
                 view=scene.view_settings.view_transform, look=scene.view_settings.look, world=scene.world,
                 image=compat.save_image_settings(r.image_settings),
                 cycles=[(k, getattr(cy, k)) for k in cycles_keys])
    r.engine = 'CYCLES'
    scene.cycles.samples = samples
    scene.cycles.use_denoising = False
    if hasattr(scene.cycles, "use_preview_denoising"):
        scene.cycles.use_preview_denoising = False
    scene.cycles.seed = 0
    scene.cycles.device = 'CPU'
    if hasattr(scene.cycles, "use_adaptive_sampling"):
        scene.cycles.use_adaptive_sampling = False
    r.resolution_x = r.resolution_y = size
    r.resolution_percentage = 100
    r.film_transparent = True
    compat.set_still_format(r.image_settings, 'PNG', 'RGBA', '8')  # media_type first on 5.0+
    scene.view_settings.view_transform = 'Standard'
    scene.view_settings.look = 'None'
    world = bpy.data.worlds.new("MeshColors render world")
    bg = compat.ensure_nodes(world).nodes.get("Background")
    bg.inputs["Color"].default_value = (1, 1, 1, 1)
    bg.inputs["Strength"].default_value = world_strength
    scene.world = world
    created = []
    centre, radius = _bounds(objs)
    sun = bpy.data.objects.new("MeshColors sun", bpy.data.lights.new("MeshColors sun", 'SUN'))
    sun.data.energy = sun_energy
    sun.rotation_euler = sun_rotation
    scene.collection.objects.link(sun)
    created.append(sun)
    out = {"cameras": [], "psnr": [], "files": []}
    try:
        for k in range(cameras):
            cam = bpy.data.objects.new("MeshColors cam %d" % k, bpy.data.cameras.new("MeshColors cam %d" % k))
            scene.collection.objects.link(cam)
            created.append(cam)
            az = 2 * math.pi * k / cameras + 0.4
            el = 0.35
            d = radius * 3.2  # fits the bounding sphere in the 50 mm lens (half angle 19.8 deg)
            cam.location = centre + Vector((d * math.cos(az) * math.cos(el), d * math.sin(az) * math.cos(el),
                                            d * math.sin(el)))
            cam.rotation_euler = (centre - cam.location).to_track_quat('-Z', 'Y').to_euler()
            cam.data.lens = 50
            scene.camera = cam
            imgs = {}
            for which in ("original", variant):
                _swap(objs, which)
                path = os.path.join(outdir, "%s_cam%d_%s.png" % (prefix, k, which))
                r.filepath = path
                bpy.ops.render.render(write_still=True)
                imgs[which] = _load_png(path)
                out["files"].append(path)
            a, b = imgs["original"], imgs[variant]
            mask = (a[:, :, 3] > 0.5) | (b[:, :, 3] > 0.5)
            p = psnr(a[mask][:, :3] * 255.0, b[mask][:, :3] * 255.0, 255.0) if mask.any() else float("nan")
            out["psnr"].append(p)
            out["cameras"].append({"camera": k, "psnr": p, "pixels": int(mask.sum())})
    finally:
        _swap(objs, "converted")
        for o in created:
            data = o.data
            bpy.data.objects.remove(o)
            if isinstance(data, bpy.types.Camera):
                bpy.data.cameras.remove(data)
            elif isinstance(data, bpy.types.Light):
                bpy.data.lights.remove(data)
        scene.world = saved["world"]
        bpy.data.worlds.remove(world)
        r.engine = saved["engine"]
        r.resolution_x, r.resolution_y, r.resolution_percentage = saved["x"], saved["y"], saved["pct"]
        scene.camera = saved["camera"]
        r.filepath = saved["path"]
        r.film_transparent = saved["transparent"]
        scene.view_settings.view_transform = saved["view"]
        scene.view_settings.look = saved["look"]
        compat.restore_image_settings(r.image_settings, saved["image"])
        for k, v in saved["cycles"]:
            setattr(cy, k, v)
    finite = [p for p in out["psnr"] if math.isfinite(p)]
    out["psnr_min"] = min(finite) if finite else float("nan")
    out["psnr_mean"] = float(np.mean(finite)) if finite else float("nan")
    return out
