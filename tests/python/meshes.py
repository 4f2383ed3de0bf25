"""Small meshes made in code for the Python tests."""
import numpy as np


def grid(n=4, quads=False, uv_scale=1.0, uv_offset=0.0):
    """An n x n grid on the unit square (z = 0), UV = offset + scale * (x, y)."""
    xs = np.linspace(0, 1, n + 1, dtype=np.float32)
    X, Y = np.meshgrid(xs, xs)
    positions = np.stack([X.ravel(), Y.ravel(), np.zeros(X.size, np.float32)], 1).astype(np.float32)
    vid = lambda x, y: y * (n + 1) + x  # noqa: E731
    sizes, corners = [], []
    for y in range(n):
        for x in range(n):
            a, b, c, d = vid(x, y), vid(x + 1, y), vid(x + 1, y + 1), vid(x, y + 1)
            if quads:
                sizes.append(4)
                corners += [a, b, c, d]
            else:
                sizes += [3, 3]
                corners += [a, b, c, a, c, d]
    corners = np.array(corners, np.int32)
    uvs = (uv_offset + uv_scale * positions[corners, :2]).astype(np.float32)
    return positions, np.array(sizes, np.int32), corners, uvs


def cube():
    """A closed cube of 6 quads, each face its own UV island (seams on every edge)."""
    p = np.array([[x, y, z] for z in (0, 1) for y in (0, 1) for x in (0, 1)], np.float32)
    quads = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]]
    corners = np.array(sum(quads, []), np.int32)
    island = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], np.float32) * 0.3
    uvs = np.concatenate([island + [0.05 + 0.32 * (k % 3), 0.05 + 0.5 * (k // 3)] for k in range(6)]).astype(np.float32)
    return p, np.full(6, 4, np.int32), corners, uvs


def noise_image(w=64, h=64, seed=0, channels=3):
    rng = np.random.default_rng(seed)
    return (rng.random((h, w, channels)) * 255).astype(np.uint8)


def model():
    """(Mesh, Image): a 6x6 triangle grid and a cube of quads in one mesh, RGBA noise texture,
    for tests that need a small complete MCT (several levels, triangles and quads)."""
    import meshcolors as mc
    p1, s1, c1, u1 = grid(6)
    p2, s2, c2, u2 = cube()
    p2 = p2 + np.float32(2)
    positions = np.concatenate([p1, p2]).astype(np.float32)
    corners = np.concatenate([c1, c2 + len(p1)]).astype(np.int32)
    mesh = mc.Mesh(positions, np.concatenate([s1, s2]).astype(np.int32), corners,
                   np.concatenate([u1 * 0.5, u2 * 0.5 + 0.5]).astype(np.float32))
    img = noise_image(48, 40, seed=3, channels=4)
    img[..., 3] = np.clip(img[..., 3], 64, 255)
    return mesh, mc.Image(img, "srgb")
