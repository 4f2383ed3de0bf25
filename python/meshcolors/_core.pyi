"""Type stub for the compiled core (meshcolors._core): mesh, images, sampling, evaluation.
The mesh color texture part is stubbed in texture.pyi."""
from typing import Callable, Dict, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

MAX_LEVEL: int

class Cancelled(RuntimeError):
    """Raised when a progress callback returns False."""

class Mesh:
    """A validated triangle/quad mesh with UVs and its topology (n-gons fan-triangulated)."""
    def __init__(self, positions: npt.ArrayLike, face_sizes: npt.ArrayLike, corner_vertices: npt.ArrayLike,
                 corner_uvs: npt.ArrayLike, face_image: Optional[npt.ArrayLike] = None,
                 allow_degenerate: bool = False, *, corner_tangents: Optional[npt.ArrayLike] = None,
                 corner_normals: Optional[npt.ArrayLike] = None) -> None: ...
    # corner_tangents (C, 4): tangent xyz + bitangent sign (MikkTSpace of the normal maps' UV map);
    # corner_normals (C, 3): shading normals. Both or neither; for Image(normal_map="tangent").
    @property
    def has_tangents(self) -> bool: ...
    @property
    def corner_tangents(self) -> Optional[np.ndarray]: ...  # (C, 4) float32 view, or None
    @property
    def corner_normals(self) -> Optional[np.ndarray]: ...   # (C, 3) float32 view, or None
    @property
    def vertex_count(self) -> int: ...
    @property
    def face_count(self) -> int: ...
    @property
    def input_face_count(self) -> int: ...
    @property
    def corner_count(self) -> int: ...
    @property
    def edge_count(self) -> int: ...
    @property
    def edges(self) -> np.ndarray: ...          # (E, 2) uint32, lower vertex first
    @property
    def face_sizes(self) -> np.ndarray: ...     # (F,) 3 or 4, internal faces
    @property
    def face_first(self) -> np.ndarray: ...     # (F+1,) offsets into face_corners
    @property
    def face_corners(self) -> np.ndarray: ...   # input corner per internal face corner
    @property
    def face_edges(self) -> np.ndarray: ...     # edge per internal face corner (corner k -> k+1)
    @property
    def face_source(self) -> np.ndarray: ...    # input face per internal face
    @property
    def face_image(self) -> np.ndarray: ...
    @property
    def degenerate_faces(self) -> int: ...
    @property
    def boundary_edges(self) -> int: ...
    @property
    def nonmanifold_edges(self) -> int: ...
    @property
    def ngons_triangulated(self) -> int: ...
    @property
    def positions(self) -> np.ndarray: ...
    @property
    def corner_vertices(self) -> np.ndarray: ...
    @property
    def corner_uvs(self) -> np.ndarray: ...

class Image:
    """A source texture: linear-light premultiplied RGBA float32, row 0 at the top."""
    # colorspace None: "srgb", or "linear" for a normal map ("srgb" with a normal map: ValueError).
    # normal_map "tangent": tangent-space normals 0.5 n + 0.5, sampled into object-space normals.
    def __init__(self, array: npt.ArrayLike, colorspace: Optional[str] = None,
                 wrap: Union[str, Tuple[str, str]] = "repeat", interpolation: str = "linear",
                 filter_space: str = "linear", normal_map: Optional[str] = None) -> None: ...
    @staticmethod
    def read(path: str, colorspace: Optional[str] = None, wrap: Union[str, Tuple[str, str]] = "repeat",
             interpolation: str = "linear", filter_space: str = "linear", max_bytes: int = 8 << 30,
             normal_map: Optional[str] = None) -> "Image": ...
    @property
    def normal_map(self) -> Optional[str]: ...  # None or "tangent"
    @property
    def width(self) -> int: ...
    @property
    def height(self) -> int: ...
    @property
    def wrap(self) -> Union[str, Tuple[str, str]]: ...
    @property
    def interpolation(self) -> str: ...
    @property
    def filter_space(self) -> str: ...
    @property
    def pixels(self) -> np.ndarray: ...         # (H, W, 4) float32 view
    def sample(self, uv: npt.ArrayLike) -> np.ndarray: ...

class MeshColors:
    """Mesh colors: vertex, edge and face samples (linear premultiplied RGBA float32)."""
    @property
    def mesh(self) -> Mesh: ...
    @property
    def colors(self) -> np.ndarray: ...         # (N, 4), all samples
    @property
    def vertex_colors(self) -> np.ndarray: ...
    @property
    def edge_colors(self) -> np.ndarray: ...
    @property
    def face_colors(self) -> np.ndarray: ...
    @property
    def face_r(self) -> np.ndarray: ...
    @property
    def edge_r(self) -> np.ndarray: ...
    @property
    def edge_first(self) -> np.ndarray: ...
    @property
    def face_first(self) -> np.ndarray: ...
    @property
    def sample_count(self) -> int: ...
    @property
    def stats(self) -> "SampleStats": ...
    def evaluate(self, faces: npt.ArrayLike, coords: npt.ArrayLike, filter: str = "linear",
                 threads: int = 0) -> np.ndarray: ...
    def mip(self, level: int, threads: int = 0) -> "MeshColors": ...

class SampleOptions:
    """Options of sample(); defaults are the C++ ones. Assignment validates (ValueError)."""
    fields: Tuple[str, ...]
    method: str                 # "area" | "point" | "fit" | "average"
    resolution: Union[int, str]  # r | "auto" (default) | "density" | "rmse:X"
    fixed_r: int
    target_rmse: float
    max_r: int
    density_scale: float
    supersample: float
    max_quadrature: int
    weighting: str              # "texture" | "surface"
    fit_iterations: int
    fit_tolerance: float
    threads: int
    max_bytes: int
    def __init__(self, **options: object) -> None: ...
    def replace(self, **options: object) -> "SampleOptions": ...
    def as_dict(self) -> Dict[str, object]: ...

class TextureOptions:
    """Options of pack(); defaults are the C++ ones. Assignment validates (ValueError)."""
    fields: Tuple[str, ...]
    max_level: Optional[int]
    max_size: int
    exact: bool
    adjust_8bit: bool
    adjust_iterations: int
    adjust_margin: float
    matching_effort: int
    threads: int
    max_bytes: int
    def __init__(self, **options: object) -> None: ...
    def replace(self, **options: object) -> "TextureOptions": ...
    def as_dict(self) -> Dict[str, object]: ...

class SampleStats:
    samples: int
    seconds: float
    fit_iterations: int
    fit_residual: float
    clamped: int
    def as_dict(self) -> Dict[str, object]: ...

class TextureStats:
    triangles: int
    quads: int
    paired_triangles: int
    paired_fraction: float
    matching_maximum: bool
    shared_pairs: int
    unshared_pairs: int
    lone_triangles: int
    quad_blocks: int
    lowered_faces: int
    lowered_steps: int
    texel_efficiency: float
    texel_efficiency_level0_chain: float
    texel_efficiency_chain: float
    texel_efficiency_atlas: float
    max_adjustment: float
    adjust_iterations: int
    unresolved_extras: int
    adjusted_samples: int
    seconds: float
    pairing_seconds: float
    layout_seconds: float
    fill_seconds: float
    mip_seconds: float
    def as_dict(self) -> Dict[str, object]: ...

class TextureError:
    rmse: float
    psnr: float
    max_abs: float
    rmse_linear: float
    texels: int
    faces_skipped: int
    def as_dict(self) -> Dict[str, object]: ...

HAS_OPENIMAGEIO: bool

def _sample(mesh: Mesh, images: Union[Image, Sequence[Image]], options: SampleOptions,
            face_r: Optional[npt.ArrayLike] = None,
            progress: Optional[Callable[[float], Optional[bool]]] = None) -> MeshColors: ...

def _choose_levels(mesh: Mesh, images: Union[Image, Sequence[Image]], options: SampleOptions) -> np.ndarray: ...

def texture_error(mesh: Mesh, images: Union[Image, Sequence[Image]], colors: MeshColors,
                  threads: int = 0) -> TextureError: ...
