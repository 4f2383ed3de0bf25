"""The built-in default input, made here: a UV sphere with a painted texture (no download).
meshcolors.demo runs the main job on it; the Blender add-on's demo scene uses it too."""
import numpy as np


def sphere(rings: int = 48, segments: int = 96):
    """A UV sphere of quads (triangles at the poles) with a seam along u = 0/1: returns the
    Mesh arrays (positions, face_sizes, corner_vertices, corner_uvs)."""
    theta = np.linspace(0, np.pi, rings + 1)
    phi = np.linspace(0, 2 * np.pi, segments, endpoint=False)
    # Poles are single vertices; ring k (1..rings-1) has `segments` vertices.
    ring_pos = [np.array([[0, 0, 1.0]])]
    for k in range(1, rings):
        t = theta[k]
        ring_pos.append(np.stack([np.sin(t) * np.cos(phi), np.sin(t) * np.sin(phi), np.full_like(phi, np.cos(t))], 1))
    ring_pos.append(np.array([[0, 0, -1.0]]))
    positions = np.concatenate(ring_pos).astype(np.float32)

    def vid(k, s):
        if k == 0:
            return 0
        if k == rings:
            return 1 + (rings - 1) * segments
        return 1 + (k - 1) * segments + (s % segments)

    sizes, corners, uvs = [], [], []
    for k in range(rings):
        for s in range(segments):
            u0, u1 = s / segments, (s + 1) / segments
            v0, v1 = 1 - k / rings, 1 - (k + 1) / rings
            quad = [(k, s, u0, v0), (k + 1, s, u0, v1), (k + 1, s + 1, u1, v1), (k, s + 1, u1, v0)]
            if k == 0:
                quad = [quad[0], quad[1], quad[2]]
                quad[0] = (0, s, (u0 + u1) / 2, v0)
            elif k == rings - 1:
                quad = [quad[0], quad[1], quad[3]]
                quad[1] = (rings, s, (u0 + u1) / 2, v1)
            sizes.append(len(quad))
            for kk, ss, u, v in quad:
                corners.append(vid(kk, ss))
                uvs.append((u, v))
    return positions, np.array(sizes, np.int32), np.array(corners, np.int32), np.array(uvs, np.float32)


def painted_texture(width: int = 512, height: int = 256) -> np.ndarray:
    """An sRGB uint8 texture with smooth gradients, soft spots and a few sharp stripes."""
    y, x = np.mgrid[0:height, 0:width].astype(np.float32)
    u, v = (x + 0.5) / width, 1 - (y + 0.5) / height
    r = 0.5 + 0.4 * np.sin(2 * np.pi * u * 3) * np.cos(np.pi * v * 2)
    g = 0.5 + 0.35 * np.cos(2 * np.pi * (u * 2 + v))
    b = 0.3 + 0.6 * v
    spots = np.exp(-(((u * 8) % 1 - 0.5) ** 2 + ((v * 4) % 1 - 0.5) ** 2) / 0.02)
    stripes = ((u * 24).astype(int) % 6 == 0) & (v > 0.7)
    rgb = np.stack([r + 0.4 * spots, g - 0.3 * spots, b], -1)
    rgb[stripes] = (0.95, 0.9, 0.2)
    return (np.clip(rgb, 0, 1) * 255 + 0.5).astype(np.uint8)
