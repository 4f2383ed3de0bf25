// meshcolors: mesh colors sampled from UV textures.
//
// C. Yuksel, J. Keyser, D. House, "Mesh Colors", ACM TOG 29(2), 2010.
// Conventions (SPEC.md section 1), in short:
//  - S = segments per edge, S_f = 2^r_f with r_f in [0, kMaxLevel]; r_f = 0 is vertex colors only.
//  - Triangle lattice (i, j), i, j >= 0, i + j <= S, sits at P0 + (i/S)(P1-P0) + (j/S)(P2-P0).
//    A query's barycentrics are (b1, b2), the weights of corners 1 and 2.
//  - Quad lattice (i, j) in [0,S]^2, bilinear in corners P0 (0,0), P1 (S,0), P2 (S,S), P3 (0,S);
//    a query's coordinates are (u, v) in [0,1]^2.
//  - Shared storage, no duplicates: V vertex colors, then per edge S_e - 1 colors ordered from the
//    lower vertex index to the higher, then per face its interior colors, row by row (j outer,
//    i inner, both from 1). Each edge stores S_e = min of the S_f of all faces that use it (also
//    for non-manifold edges with 3+ faces), and a finer face interpolates its boundary linearly
//    from the coarser edge, so the surface is continuous across every edge.
//  - Colors are linear-light RGBA float, alpha premultiplied.
//  - UV origin is the bottom-left of the image (OpenGL, Blender, OBJ); texel centres at +0.5.
//
// All entry points throw meshcolors::Error (or a subclass) on bad input; none crashes or hangs.
// Plain data in and out: pointers, counts and strides. build_mesh copies the caller's positions,
// UVs and corner indices (validating the copy), so the caller may change or free them afterwards.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace meshcolors {

constexpr int kMaxLevel = 10;  // largest r_f: S_f = 1024

// ---------------------------------------------------------------------------------------------
// Errors
struct Error : std::runtime_error {  // invalid input (Python: ValueError)
  using std::runtime_error::runtime_error;
};
struct ResourceError : Error {  // the request would not fit in memory (Python: MemoryError)
  using Error::Error;
};
struct IOError : Error {  // a file could not be read or written (Python: OSError)
  using Error::Error;
};
struct Cancelled : Error {  // the progress callback asked to stop (Python: meshcolors.Cancelled)
  using Error::Error;
};

// Progress callback: fraction of the whole call done, in [0, 1]. Called from any worker thread,
// never two at once, at most about 200 times per call. Return false to cancel: the call then
// throws Cancelled. An exception thrown by the callback cancels and is rethrown by the call.
using ProgressFn = std::function<bool(double fraction)>;

// ---------------------------------------------------------------------------------------------
// Mesh: validated input plus topology (edges, adjacency).

struct MeshInput {
  const float* positions = nullptr;  // vertex_count points, position_stride floats apart
  size_t vertex_count = 0;
  size_t position_stride = 3;
  const uint32_t* face_sizes = nullptr;  // face_count sizes, each >= 3
  size_t face_count = 0;
  const uint32_t* corner_vertices = nullptr;  // corner_count = sum of face_sizes
  size_t corner_count = 0;
  const float* corner_uvs = nullptr;  // corner_count UVs, uv_stride floats apart
  size_t uv_stride = 2;
  const int32_t* face_image = nullptr;  // optional: image index per input face (default 0)
  // Optional, both or neither (for tangent-space normal maps, Image::normal_map): per corner the
  // tangent xyz and bitangent sign of the UV map the normal maps were painted for (Blender's
  // MikkTSpace loop.tangent, loop.bitangent_sign), and the shading normal (Blender's corner
  // normals). Finite values; neither is normalized or checked further (Cycles does not either).
  const float* corner_tangents = nullptr;  // corner_count x 4, tangent_stride floats apart
  size_t tangent_stride = 4;
  const float* corner_normals = nullptr;   // corner_count x 3, normal_stride floats apart
  size_t normal_stride = 3;
  // Faces of zero area in 3D or in UV throw unless this is set; when set, they are kept with a
  // tiny weight in area integrals (their samples come from their neighbours) and counted.
  bool allow_degenerate = false;
};

// Faces with more than 4 corners are triangulated: as a fan from their first corner when the
// polygon is convex in its plane and no fan triangle has zero area (the common case), otherwise
// by ear clipping in the polygon's plane, which makes no zero-area triangle where the polygon
// allows it; triangles and quads are kept. Internal face f comes from input face
// face_source[f]. Throws Error on: an empty mesh, NaN/inf positions or UVs, a corner index out
// of range, a face using one vertex twice, a face size < 3, sizes not adding up to corner_count,
// a face_image < 0, only one of corner_tangents / corner_normals, NaN/inf in them, and (unless
// allow_degenerate) faces of zero area in 3D or UV.
struct Mesh {
  // Views of the mesh's own copies of the input arrays (position_stride 3, uv_stride 2); the
  // storage is shared by copies of the Mesh and never changes after build_mesh.
  std::shared_ptr<const std::vector<float>> position_storage, uv_storage;
  std::shared_ptr<const std::vector<uint32_t>> corner_storage;
  const float* positions = nullptr;
  size_t vertex_count = 0;
  size_t position_stride = 3;
  const uint32_t* corner_vertices = nullptr;
  const float* corner_uvs = nullptr;
  size_t uv_stride = 2;
  size_t corner_count = 0;
  size_t input_face_count = 0;
  // The tangent frame per input corner (MeshInput::corner_tangents / corner_normals), 4 and 3
  // floats per corner; both null when none was given. Internal faces index corners as the UVs do.
  std::shared_ptr<const std::vector<float>> tangent_storage, normal_storage;
  const float* corner_tangents = nullptr;
  const float* corner_normals = nullptr;

  // Internal faces (triangles and quads). Face f has corners face_corners[face_first[f] ..
  // face_first[f+1]), indices into the input corner arrays.
  std::vector<uint32_t> face_first;
  std::vector<uint32_t> face_corners;
  std::vector<uint32_t> face_source;
  std::vector<int32_t> face_image;

  // Edges: vertices (a, b) with a < b. face_edges[face_first[f] + k] is the edge from corner k
  // to corner k+1 of face f.
  std::vector<uint32_t> edge_vertices;  // 2 per edge
  std::vector<uint32_t> face_edges;
  // Edge -> faces using it, as "sides" f * 4 + k (CSR).
  std::vector<uint32_t> edge_side_first;
  std::vector<uint32_t> edge_sides;
  // Vertex -> internal face corners, as f * 4 + k (CSR).
  std::vector<uint32_t> vertex_corner_first;
  std::vector<uint32_t> vertex_corners;

  size_t degenerate_faces = 0;   // zero area in 3D or UV (only with allow_degenerate)
  size_t boundary_edges = 0;     // used by one face
  size_t nonmanifold_edges = 0;  // used by 3+ faces
  size_t ngons_triangulated = 0;

  size_t face_count() const { return face_first.empty() ? 0 : face_first.size() - 1; }
  size_t edge_count() const { return edge_vertices.size() / 2; }
  uint32_t face_size(size_t f) const { return face_first[f + 1] - face_first[f]; }
  uint32_t corner(size_t f, uint32_t k) const { return face_corners[face_first[f] + k]; }
  uint32_t vertex(size_t f, uint32_t k) const { return corner_vertices[corner(f, k)]; }
  const float* position(uint32_t v) const { return positions + size_t(v) * position_stride; }
  const float* uv(uint32_t c) const { return corner_uvs + size_t(c) * uv_stride; }
  bool has_tangents() const { return corner_tangents != nullptr; }
};

Mesh build_mesh(const MeshInput& input);

// ---------------------------------------------------------------------------------------------
// Images: linear-light premultiplied RGBA float, row 0 at the top of the picture.

// Per axis (glTF samplers set S and T apart). Clamp is Blender's "Extend". Clip is Blender's
// "Clip": outside the image is black, transparent for an image with an alpha channel and opaque
// for one without (what Cycles' Color output shows: an opaque image fades to black at its border,
// an image with alpha keeps its color there and fades its alpha).
enum class Wrap { Repeat, Mirror, Clamp, Clip };
enum class ColorSpace { SRGB, Linear };
// How a tap between texel centres is filtered (Blender's Image Texture interpolation, as Cycles
// does it): Linear is bilinear, Closest the texel under the point (floor(u * width)), Cubic the
// uniform cubic B-spline on 4x4 texels (Cycles' "Cubic" and "Smart").
enum class Interpolation { Linear, Closest, Cubic };
// The space taps are interpolated in. Linear: linear light (premultiplied), the default.
// Encoded: the sRGB codes of an sRGB image (alpha-premultiplied codes, decoded after the
// interpolation), which is what Cycles does with 8-bit sRGB images; float images are filtered in
// linear light there. Texel centres are the same either way; only in-between taps differ.
enum class FilterSpace { Linear, Encoded };
// What an image's texels mean. None: colors or plain data. Tangent: tangent-space normals
// encoded as c = 0.5 n + 0.5 (linear, non-color). Every sampler decodes each tap of a Tangent
// image in the mesh's tangent frame (Mesh::corner_tangents) interpolated at the tap's position
// in its face, as Cycles' Normal Map node does (T, N interpolated from the corners, barycentric
// or bilinear; B = sign cross(N, T); n = normalize(x T + y B + z N), (x, y, z) = 2c - 1), and
// stores object-space normals encoded 0.5 n + 0.5 (what a Normal Map node in Object Space
// reads: normalize(2c - 1)). Alpha passes through (premultiplied: rgb / a is decoded).
// Samples average decoded normals (the filter) and are not renormalized (normal_map.h says why).
enum class NormalMap { None, Tangent };

// Copies share the texel storage.
struct Image {
  int width = 0;
  int height = 0;
  Wrap wrap_u = Wrap::Repeat;  // along u (columns)
  Wrap wrap_v = Wrap::Repeat;  // along v (rows)
  Interpolation interpolation = Interpolation::Linear;
  FilterSpace filter_space = FilterSpace::Linear;  // set through set_filtering()
  ColorSpace space = ColorSpace::Linear;           // of the source values (set by make_image*)
  NormalMap normal_map = NormalMap::None;          // set through set_normal_map()
  bool has_alpha = false;                          // the source had an alpha channel (2 or 4)
  const float* texels = nullptr;      // width * height * 4, owned by `storage`
  std::shared_ptr<const std::vector<float>> storage;
  // FilterSpace::Encoded: the sRGB-encoded, premultiplied texels taps interpolate (else null).
  const float* encoded = nullptr;
  std::shared_ptr<const std::vector<float>> encoded_storage;
  float min_value[4] = {0, 0, 0, 0};  // per channel, over all texels (the fit's clamp range)
  float max_value[4] = {1, 1, 1, 1};
};

// From interleaved pixels with 1 (gray), 2 (gray, alpha), 3 (RGB) or 4 (RGBA) channels, rows
// row_stride elements apart (0: width * channels). Values of an SRGB image are decoded with the
// sRGB transfer function (alpha stays linear); alpha is then premultiplied. Throws Error on
// sizes <= 0 or > 65536, a bad channel count, or NaN/infinite values (also values that pass the
// float range once decoded and premultiplied).
Image make_image(const float* pixels, int width, int height, int channels, size_t row_stride,
                 ColorSpace space, Wrap wrap);
Image make_image_u8(const uint8_t* pixels, int width, int height, int channels, size_t row_stride,
                    ColorSpace space, Wrap wrap);
// 16-bit codes, v / 65535 before the decode.
Image make_image_u16(const uint16_t* pixels, int width, int height, int channels, size_t row_stride,
                     ColorSpace space, Wrap wrap);

// Reads any file OpenImageIO reads. The color space comes from the file's metadata
// (oiio:ColorSpace); where it says nothing, 8- and 16-bit files are sRGB and float files linear.
// `space_override` (when not null) forces it. NaN and infinite texels of float files read as 0.
// Throws IOError when the file is missing, unreadable or damaged (truncated files included: any
// error or warning the decoder reports is an IOError, never a half-decoded image), and
// ResourceError when the header's size would need more than max_bytes (decode buffer and the
// RGBA float texels), checked from the header before anything is allocated.
Image read_image(const std::string& path, const ColorSpace* space_override, Wrap wrap,
                 size_t max_bytes = size_t(8) << 30);

// Sets how taps filter the image: the interpolation and (for FilterSpace::Encoded, which needs
// an sRGB image: Linear images ignore it) the encoded copy of the texels. Returns the image.
Image& set_filtering(Image& image, Interpolation interpolation, FilterSpace space);

// Marks the image as a normal map of the given kind (NormalMap says what that means). Throws
// Error for an sRGB image (normal maps are non-color data: their codes must stay linear).
// Returns the image.
Image& set_normal_map(Image& image, NormalMap kind);

// Tap at UV (origin bottom-left), honouring the image's wrap modes, interpolation and filter
// space. Writes 4 floats (linear light, premultiplied).
void sample_bilinear(const Image& image, double u, double v, float out[4]);

// ---------------------------------------------------------------------------------------------
// Mesh colors

struct MeshColors {
  size_t vertex_count = 0;
  std::vector<uint8_t> face_r;       // per internal face
  std::vector<uint8_t> edge_r;       // per edge: min over its faces
  std::vector<uint64_t> edge_first;  // E+1 offsets (in samples) inside the edge block
  std::vector<uint64_t> face_first;  // F+1 offsets (in samples) inside the face block
  std::vector<float> colors;         // 4 floats per sample: vertices, then edges, then faces

  size_t sample_count() const { return colors.size() / 4; }
  uint64_t edge_base() const { return vertex_count; }
  uint64_t face_base() const { return vertex_count + (edge_first.empty() ? 0 : edge_first.back()); }
};

// Throws Error unless `colors` fit `mesh`: one level (<= kMaxLevel) and the matching interior
// sample count per face, each edge at the lowest level of its faces with its sample count, and
// storage of exactly that size. Every function that takes a mesh and colors calls it, so colors
// that pass can be read safely with this mesh.
void check_colors(const Mesh& mesh, const MeshColors& colors);

// Whether two meshes share their topology: vertex count, faces (internal, with their corners'
// vertices in order) and edges. Colors made for one then mean the same on the other.
bool same_topology(const Mesh& a, const Mesh& b);

// Number of stored samples for the given per-face levels (nothing allocated).
size_t count_samples(const Mesh& mesh, const uint8_t* face_r);

// Storage for the given per-face levels (all colors zero). Throws Error on r > kMaxLevel and
// ResourceError when the samples would need more than max_bytes. `threads` fault the storage's
// pages in (large storage only); the contents do not depend on it.
MeshColors allocate_colors(const Mesh& mesh, const uint8_t* face_r, size_t max_bytes, int threads = 1);

enum class Filter { Nearest, Linear };

// Evaluates the mesh colors at count queries (face, coordinates): for triangles (b1, b2), for
// quads (u, v), 2 floats per query. Coordinates outside the face are clamped onto it; NaN
// coordinates give NaN. Linear is piecewise linear on the lattice triangles (bilinear on quad
// cells), nearest returns the lattice sample of the cell corner with the largest weight. The cell
// lookup is integer-exact. Throws Error on a face index out of range. Writes 4 floats per query.
void evaluate(const Mesh& mesh, const MeshColors& colors, const uint32_t* faces,
              const float* coords, size_t count, Filter filter, float* out, int threads = 0);

// Mip level `level` >= 0 of the mesh colors (SPEC 3): S_f,l = max(S_f >> l, 1), the samples at
// even lattice indices, computed level by level with full weighting: interior samples take 1/4
// of the centre and 1/8 of each of the six triangle-lattice neighbours (quads: 1/4, 1/8 x 4,
// 1/16 x 4); edge samples (1/4, 1/2, 1/4) along their edge only, so every copy of an edge agrees;
// a vertex of valence n takes 2/(n+2) of itself and 1/(n+2) of the nearest sample along each of
// its edges. Past the vertex-color level the same vertex rule keeps smoothing the vertex colors,
// so every level is defined.
MeshColors mip_level(const Mesh& mesh, const MeshColors& colors, int level, int threads = 0);

// ---------------------------------------------------------------------------------------------
// Sampling from UV textures (SPEC 4)

// Average is SPEC 4's plain hat-function average, kept for comparison (area is better).
enum class Method { Point, Area, Fit, Average };
enum class Policy { Fixed, Density, ErrorTarget, Auto };
// The measure area and fit integrate with. Texture: source texels (UV area x image size), so
// fit minimises exactly the texture-space error of SPEC 6 and area sits between point and fit
// in it. Surface: 3D surface area, which weighs faces by their size on screen instead.
enum class Weighting { Texture, Surface };

struct SampleOptions {
  Method method = Method::Area;
  // Auto: 1.25x the covered texels on spot at RMSE 1.08 (density: 5.1x at 1.06), and every case
  // of tests/blender/test_real_models.py renders >= 40 dB (faces of few texels keep density).
  Policy policy = Policy::Auto;
  int fixed_r = 4;             // Policy::Fixed: r for every face
  int max_r = 8;               // cap for Density, ErrorTarget and Auto (<= kMaxLevel)
  double density_scale = 1.0;  // Density: S_f >= scale * longest UV edge in source texels; Auto: above 1, faces of
                               // < 32 texel centres take that density level (a magnified texture, e.g. pixel art)
  double target_rmse = 0.85;   // ErrorTarget, Auto: the mesh's texture-space RMSE, 8-bit sRGB scale (normal maps: code scale)
  double sample_budget = 1.5;  // Auto: at most this many samples per covered source texel (a face counts >= 32)
  double supersample = 1.0;    // area/fit quadrature cells per source texel along a lattice cell
  int max_quadrature = 64;     // cap on quadrature subdivisions per lattice cell edge
  Weighting weighting = Weighting::Texture;
  int fit_iterations = 100;    // Fit: conjugate-gradient iteration cap
  double fit_tolerance = 1e-5; // Fit: stop when |residual| / |rhs| is below this in every channel
  int threads = 0;             // 0: hardware concurrency; results do not depend on it
  size_t max_bytes = size_t(8) << 30;  // ResourceError above this much working memory
  ProgressFn progress;
};

// Throws Error when an option is out of range (every entry point that takes the options checks).
void validate(const SampleOptions& options);

struct SampleStats {
  size_t samples = 0;
  double seconds = 0;
  int fit_iterations = 0;
  double fit_residual = 0;  // largest relative residual over the channels at the end (0 when fit_iterations = 0: the area colors)
  size_t clamped = 0;       // channel values the fit clamped into the source's range
};

// Chooses per-face levels by the options' policy (SPEC 4). Writes mesh.face_count() levels.
void choose_levels(const Mesh& mesh, const Image* images, size_t image_count,
                   const SampleOptions& options, uint8_t* face_r_out);

// Mesh colors sampled from the images (face f reads images[mesh.face_image[f]]).
// Tangent normal maps (Image::normal_map) need mesh.has_tangents() (Error otherwise); their
// samples are object-space normals, clamped to the encoding's range [0, 1].
// point: one bilinear tap per sample and face, averaged over the faces that share the sample;
// area: the point samples plus the hat-function average of what they miss (one Jacobi step of
// the L2 projection; sample_area.cpp says why), clamped to the images' range;
// fit: the L2-optimal colors (M c = b, conjugate gradients warm-started from area), clamped to
// the images' range. Area and fit integrate with options.weighting. Throws Error when a face's image index is out of range.
MeshColors sample(const Mesh& mesh, const Image* images, size_t image_count,
                  const SampleOptions& options, SampleStats* stats = nullptr);

// Same with levels chosen by the caller (mesh.face_count() values).
MeshColors sample_with_levels(const Mesh& mesh, const Image* images, size_t image_count,
                              const uint8_t* face_r, const SampleOptions& options,
                              SampleStats* stats = nullptr);

// ---------------------------------------------------------------------------------------------
// Measures (SPEC 6)

struct TextureError {
  double rmse = 0;     // over RGB of every covered texel, 8-bit sRGB scale
  double psnr = 0;     // 20 log10(255 / rmse); +inf when rmse is 0
  double max_abs = 0;  // largest channel difference, 8-bit sRGB scale
  double rmse_linear = 0;  // the same texels in linear light (premultiplied) x 255: fit's objective
  size_t texels = 0;   // texel-face pairs compared
  // Faces whose footprint's bounding box holds more than 2^22 texel centres are measured on a
  // regular subsample of about 2^18 of them, each standing for its share of the face.
  size_t faces_subsampled = 0;
  // Faces beyond 2^52 texels (no texel position is exact there): not measured. When nothing
  // could be measured because of them, rmse, rmse_linear and psnr are NaN (never a perfect 0).
  size_t faces_skipped = 0;
};

// For every source texel whose centre a face covers in UV space (wrapped into the image), the
// texel's value against the mesh colors evaluated (linear filter) at the same surface point.
// For a tangent normal map the texel is first decoded with the tangent frame at its centre's
// surface point into the object-space encoding the samplers store, and the codes are compared
// as they are (8-bit code scale 255 c, no sRGB curve: the data is non-color) in rmse, psnr and
// max_abs alike. Throws Error when the colors do not fit the mesh (check_colors) and when a
// normal map is measured on a mesh without tangents.
TextureError texture_error(const Mesh& mesh, const Image* images, size_t image_count,
                           const MeshColors& colors, int threads = 0);

}  // namespace meshcolors

