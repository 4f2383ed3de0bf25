"""A numpy twin of the preview shader's filtering (host-free): what the viewport overlay computes
for a fragment, given its 4D coordinate. Used by the GUI tests to predict pixels (tests/blender/scripts), and checked
against the core's reference sampler (``MCT.sample``) where that exists.

Coordinates are in texels of the image as stored bottom row first (GPU convention: texel (x, y)
covers [x, x+1) x [y, y+1), centre at +0.5).
"""
import numpy as np


def fetch(img, ix, iy):
    h, w = img.shape[:2]
    return img[np.clip(iy, 0, h - 1), np.clip(ix, 0, w - 1)]


def nearest(img, p):
    p = np.asarray(p, np.float64)
    return fetch(img, np.floor(p[:, 0]).astype(int), np.floor(p[:, 1]).astype(int))


def bilinear(img, p):
    q = np.asarray(p, np.float64) - 0.5
    fl = np.floor(q)
    i = fl.astype(int)
    f = q - fl
    fx, fy = f[:, 0:1], f[:, 1:2]
    a = fetch(img, i[:, 0], i[:, 1]) * (1 - fx) + fetch(img, i[:, 0] + 1, i[:, 1]) * fx
    b = fetch(img, i[:, 0], i[:, 1] + 1) * (1 - fx) + fetch(img, i[:, 0] + 1, i[:, 1] + 1) * fx
    return a * (1 - fy) + b * fy


def level_pos(us, ud, offsets, level, ud_scale=1.0, block_r=None):
    """u_s / 2^min(level, block_r) + u_d * ud_scale + the level's offset (block_r None: no clamp)."""
    off = np.asarray(offsets, np.float64)[level]
    lf = level if block_r is None else np.minimum(level, np.asarray(block_r, np.float64))[:, None]
    return np.asarray(us, np.float64) / (2.0 ** lf) + np.asarray(ud, np.float64) * ud_scale + off


def trilinear(img, us, ud, offsets, lod, ud_scale=1.0, block_r=None):
    n = len(offsets)
    lod = np.clip(np.asarray(lod, np.float64), 0.0, n - 1)
    l0 = np.floor(lod).astype(int)
    l1 = np.minimum(l0 + 1, n - 1)
    t = (lod - l0)[:, None]
    out = np.zeros((len(lod), img.shape[2]))
    for l in np.unique(np.concatenate([l0, l1])):
        m0, m1 = l0 == l, l1 == l
        br0 = None if block_r is None else np.asarray(block_r)[m0]
        br1 = None if block_r is None else np.asarray(block_r)[m1]
        if m0.any():
            out[m0] += (1 - t[m0]) * bilinear(img, level_pos(us[m0], ud[m0], offsets, l, ud_scale, br0))
        if m1.any():
            out[m1] += t[m1] * bilinear(img, level_pos(us[m1], ud[m1], offsets, l, ud_scale, br1))
    return out


def to_srgb(c):
    c = np.clip(np.asarray(c, np.float64), 0.0, 1.0)
    return np.where(c <= 0.0031308, c * 12.92, 1.055 * np.power(c, 1 / 2.4) - 0.055)


def display(rgba):
    """Premultiplied linear RGBA -> the sRGB RGB the shader writes (alpha dropped)."""
    rgba = np.asarray(rgba, np.float64)
    a = rgba[:, 3:4]
    rgb = np.where(a > 0, rgba[:, :3] / np.where(a > 0, a, 1), rgba[:, :3])
    return to_srgb(rgb)
