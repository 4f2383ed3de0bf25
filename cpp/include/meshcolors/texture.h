// meshcolors: mesh color textures (MCT).
//
// C. Yuksel, "Mesh Color Textures", HPG 2017. Mesh colors laid out in ordinary 2D images so
// that GPU texture hardware filters them bilinearly and trilinearly with no seam (SPEC 5).
//
// Texture space, in short:
//  - Positions are in texels of one level, x to the right and y UP from the bottom of the image
//    (so UV = position / size, origin bottom-left, like the input UVs); texel centres at +0.5.
//    Images themselves are stored row 0 at the TOP, like every Image of the core.
//  - 4D coordinates: every internal face corner has a scalable coordinate u_s (level-0 texels,
//    a multiple of the face's block resolution S_f = 2^r_f) and every face a constant offset u_d
//    (which includes the +0.5); the corner's position in level l is
//        u_s / 2^min(l, r_f) + u_d        (r_f = layout_r[f], the face's block resolution log2).
//    A block shrinks with the levels until its lattice is one segment (vertex colors, level r_f)
//    and keeps that 2x2 block (5x2 for an unshared pair) at every coarser level, holding that
//    level's colors (mip_level() keeps smoothing vertex colors); the faces still above their
//    coarsest lattice shrink around it. So one small face never shortens the chain (SPEC 5).
//  - What a renderer needs per face, beyond u_s per corner: u_d (2 numbers) and r_f (1 small
//    integer): a shader computes, for each level it filters, p = u_s * exp2(-min(l, r_f)) + u_d
//    (+ the atlas offset of l), then bilinear at p; trilinear blends levels floor(lod) and
//    floor(lod) + 1, each with its own p (one hardware trilinear fetch cannot do this: the two
//    levels are not the same coordinates scaled). A glTF / real-time consumer splits vertices per
//    face corner (u_s is per corner anyway) and carries (u_s, u_d, r_f) as vertex attributes, e.g.
//    TEXCOORD_0 = u_s, TEXCOORD_1 = u_d and r_f in a custom float attribute (_MC_BLOCK_R), with a
//    flat or constant-per-face interpolation. Level 0 alone needs none of it: UV = (u_s + u_d) /
//    size is a plain UV atlas.
//  - Blocks never overlap at any level: rows are placed largest first, and a block's left and
//    lower neighbours shrink at least as fast as it does (texture_layout.cpp).
//  - Blocks: a shared-edge triangle pair is (S+1)x(S+1) with the shared edge on the diagonal; an
//    unshared pair is (S+4)x(S+1): each triangle's diagonal is followed by a row of extra texels
//    c3 = c1 + c2 - c0, which makes bilinear filtering exactly linear along the diagonal; a quad
//    is (S+1)x(S+1); a lone triangle is (S+1)x(S+1) with its extra texels inside the square.
//    (For S <= 2 two lone blocks are used instead of an unshared pair: they are no wider.)
//  - Levels: the texture stores levels 0..L. Level l holds one mip_level() step of level l - 1
//    as stored, that is mip_level(mesh, colors, l) of the adjusted colors, adjusted again for
//    8 bits (TextureOptions::adjust_8bit); each face's block at 2^(r_f - min(l, r_f)) segments.
//    L (TextureOptions::max_level) defaults to max r_f: the level where every face is down to
//    vertex colors (past it nothing shrinks any more), lowered only where the atlas would not fit
//    max_size. A larger max_level stores further levels of smoothed vertex colors in the same
//    blocks. Past L a sampler clamps the level of detail to L (GL_TEXTURE_MAX_LEVEL = L).
//  - Containers from the same layout: a single-level mip atlas (level 0 at the bottom-left,
//    levels 1..L in a column to its right or a row above it, whichever is smaller; level l is at
//    atlas_offset[l]) that holds every level, and a true mip chain (level l is max(1, W >> l) by
//    max(1, H >> l), the blocks at the bottom-left) that holds the first chain_level_count of
//    them: a chain level must be 2^-l of level 0 while the blocks at vertex colors do not
//    shrink, so level 0 must be 4^l times as large as level l's blocks (4^L x 2 texels per
//    face pair at the bottom of a full chain); the chain keeps the levels for which that fits
//    max_size. The atlas and the "base" image (level 0 cropped to its blocks, a normal UV atlas
//    for any renderer) do not pay that.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "meshcolors/meshcolors.h"

namespace meshcolors {

struct TextureTexelRules;  // internal (cpp/src/texture_internal.h)

enum class TextureContainer { Chain, Atlas, Base };
enum class TextureFilter { Nearest, Bilinear, Trilinear };

struct TextureOptions {
  // The coarsest level stored, L (the texture has L + 1 levels); -1: max r_f (every face at
  // vertex colors), fewer only where the atlas would not fit max_size. Must be <= kMaxLevel.
  // Every level is in the atlas; the chain holds the first chain_level_count (those that fit).
  int max_level = -1;
  // Largest width and height of any image made (the chain's level 0, the atlas, the base).
  int max_size = 16384;
  // When the layout does not fit max_size: false lowers the resolution of the faces with the
  // largest r_f by one level at a time (their colors from mip level 1) until it fits; true
  // throws ResourceError instead.
  bool exact = false;
  // Adjust the mesh colors of each level so every extra texel c3 = c1 + c2 - c0 stays in
  // [margin, 1 - margin] (8-bit textures cannot store values outside [0, 1]); the change is
  // made in the shared sample data, so every copy of an edge stays identical. Float and half
  // outputs would not need it; the stored float texels hold the adjusted colors too.
  bool adjust_8bit = true;
  int adjust_iterations = 32;          // bound on the delta iteration (paper's delta / 3 rule)
  double adjust_margin = 2.0 / 255.0;  // leaves room for 8-bit rounding of c0, c1, c2
  // Augmenting-path search budget of the maximum matching, in visits per dual-graph edge.
  int matching_effort = 64;
  int threads = 0;                     // 0: hardware concurrency; results do not depend on it
  size_t max_bytes = size_t(8) << 30;  // ResourceError when the images would need more
  ProgressFn progress;
};

// Throws Error when an option is out of range (pack_texture checks too).
void validate(const TextureOptions& options);

struct TextureStats {
  size_t triangles = 0;
  size_t quads = 0;
  size_t paired_triangles = 0;  // in shared-edge pairs
  double paired_fraction = 0;   // paired_triangles / triangles (1 when there is none)
  bool matching_maximum = true; // false when the augmenting search ran out of budget
  size_t shared_pairs = 0, unshared_pairs = 0, lone_triangles = 0, quad_blocks = 0;
  size_t lowered_faces = 0;     // faces whose r was lowered to fit max_size (counted per step)
  int lowered_steps = 0;
  // Unique stored samples / texels.
  double texel_efficiency = 0;          // level 0 against the base image
  double texel_efficiency_level0_chain = 0;  // level 0 against the chain's level-0 image
  double texel_efficiency_chain = 0;    // the chain's levels against its images
  double texel_efficiency_atlas = 0;    // all levels against the atlas
  double max_adjustment = 0;            // largest change of any stored sample, any level
  int adjust_iterations = 0;            // most iterations any level needed
  size_t unresolved_extras = 0;         // extra texel channels still outside [0, 1]
  size_t adjusted_samples = 0;          // stored samples changed, all levels
  double seconds = 0, pairing_seconds = 0, layout_seconds = 0, fill_seconds = 0;
  double mip_seconds = 0;  // of fill_seconds: mip_level() of the core
};

// Where a face's lattice lands: texel centre of lattice (i, j) in level l is
// corner0_l + i * d1 + j * d2, with corner0_l = us0 / 2^min(l, r_f) + ud (d1, d2 unit steps,
// possibly diagonal or mirrored; they do not change with the level).
struct FacePlacement {
  int32_t block = -1;
  int8_t d1[2] = {0, 0}, d2[2] = {0, 0};
  bool extras = false;  // its edge 1 (lattice i + j = S) is an unshared diagonal
  int8_t shared_edge = -1;  // second face of a shared pair: its edge on the diagonal (the first face writes it)
};

// One image of a texture: linear-light premultiplied RGBA float, row 0 at the top.
struct TextureImage {
  int width = 0;
  int height = 0;
  std::vector<float> texels;  // width * height * 4
};

struct MeshColorTexture {
  int level_count = 0;               // L + 1: the levels stored (all in the atlas)
  int chain_level_count = 0;         // levels the chain container holds (<= level_count; fit max_size)
  // Per level, the mesh colors it holds; [0] is the level-0 colors after lowering (max_size)
  // and the 8-bit adjustment.
  std::vector<MeshColors> level_colors;
  std::vector<uint8_t> layout_r;     // per internal face: block resolution log2 r_f (= its colors' r)
  std::vector<float> corner_us;      // 2 per internal face corner (Mesh::face_first order)
  std::vector<float> face_ud;        // 2 per internal face
  std::vector<FacePlacement> faces;  // per internal face
  size_t block_count = 0;
  std::vector<int32_t> level_width, level_height;  // per level: the blocks' extent (base size)
  int chain_width = 0, chain_height = 0;           // level 0 of the chain
  std::vector<int32_t> atlas_offset;               // 2 per level, texels, bottom-left origin
  int atlas_width = 0, atlas_height = 0;
  // Per level, the image of its blocks alone (level_width x level_height): the chain level and
  // the atlas region without their padding (texture_image() adds it).
  std::vector<TextureImage> levels;
  // Per level, the texels made of other texels (extra texels c3 = c1 + c2 - c0, boundary texels
  // interpolated from a coarser edge): what an 8-bit writer recomputes after rounding.
  std::shared_ptr<const TextureTexelRules> texel_rules;
  std::vector<size_t> level_samples;               // unique stored samples per level
  TextureStats stats;

  const MeshColors& colors() const { return level_colors.at(0); }
  int chain_level_width(int l) const { return std::max(1, chain_width >> l); }
  int chain_level_height(int l) const { return std::max(1, chain_height >> l); }
};

// Packs the mesh colors into a mesh color texture. Throws Error on colors that do not belong to
// the mesh or bad options, ResourceError when the layout does not fit (exact) or needs more than
// max_bytes, Cancelled when the progress callback says stop.
MeshColorTexture pack_texture(const Mesh& mesh, const MeshColors& colors, const TextureOptions& options);
// pack_texture() of the mesh colors with per-internal-face levels face_r and these samples
// (sample_count x 4 floats in storage order, as MeshColors::colors): the same texture, the
// samples copied once, into its level-0 colors (made into MeshColors first, then packed, they
// were copied twice: 360 MB each on the 4096^2 scan's export, issue 13 goal 7). Throws Error on
// a sample count that is not these levels' or a non-finite sample, else as pack_texture.
MeshColorTexture pack_texture(const Mesh& mesh, const uint8_t* face_r, const float* samples, size_t sample_count,
                              const TextureOptions& options);

// Where each stored sample of mesh colors with per-internal-face levels face_r lies in level 0 of
// their texture: out[s] (count_samples(mesh, face_r) entries) = the smallest flat index (row-major,
// row 0 at the top) of a level-0 texel that pack_texture(mesh, colors, options) writes as an exact
// copy of sample s, for every colors of those levels (the layout does not depend on the colors),
// or -1 where no texel holds it as it is (faces or edges lowered to fit max_size; extra texels
// c3 = c1 + c2 - c0 and interpolated boundary texels are not copies). Makes the layout only.
// Throws as pack_texture does (Error, ResourceError); results do not depend on options.threads.
void sample_texels(const Mesh& mesh, const uint8_t* face_r, const TextureOptions& options, int64_t* out);

// One image of a container: Chain -> level `level` (< chain_level_count) at max(1, W >> l) x
// max(1, H >> l); Atlas -> the atlas (level ignored); Base -> level 0 at its blocks' extent
// (level ignored).
TextureImage texture_image(const MeshColorTexture& texture, TextureContainer container, int level);
// All images of a container: Chain -> chain_level_count images, Atlas -> { atlas }, Base -> { base }.
// Where a sampler wants Chain images, texture.levels serves as well (same positions, no padding).
std::vector<TextureImage> texture_images(const MeshColorTexture& texture, TextureContainer container);

// Size of level `level` of the container and the offset of its blocks (texels, y up).
void texture_level_frame(const MeshColorTexture& texture, TextureContainer container, int level,
                         int* width, int* height, int* offset_x, int* offset_y);

// 8-bit sRGB RGBA (straight alpha, row 0 at top) of one image of a container, as a renderer
// would store it: texels rounded; then every interpolated boundary texel recomputed from the
// rounded edge samples it lies between, and every extra texel from the rounded c0, c1, c2, in
// linear light (clamped), so that the two sides of an edge filter the same rounded samples.
// Straight alpha is what PNG stores; where alpha < 1 a GPU filters the straight values, so the
// 8-bit seam guarantee is for opaque (or constant-alpha) colors; float outputs stay premultiplied.
// With padded = false a Chain level comes at its blocks' extent (same positions, less memory).
std::vector<uint8_t> texture_u8(const MeshColorTexture& texture, TextureContainer container, int level,
                                int* width, int* height, bool padded = true);
// 8-bit sRGB RGBA (straight alpha, row 0 at top) of one level at its blocks' extent.
struct ImageU8 {
  int width = 0;
  int height = 0;
  std::vector<uint8_t> rgba;  // width * height * 4
};
// texture_u8() of every level at its blocks' extent (level l: what texture_u8 gives for chain
// level l unpadded, also past the chain), each level's texels encoded once: the base image is
// level 0, the chain levels and the atlas are made of these (texture_u8 below, the PNG writer,
// texture_seam_error_u8), so an export that writes base.png and atlas.png and measures the 8-bit
// seam encodes every texel once instead of three times. `threads` 0: all cores; the bytes do not
// depend on it. count >= 0: the first `count` levels only, the others left empty (0 x 0; what
// needs them throws Error).
std::vector<ImageU8> texture_u8_levels(const MeshColorTexture& texture, int threads = 0, int count = -1);
// texture_u8() of a container from the levels texture_u8_levels() gave: the same bytes.
std::vector<uint8_t> texture_u8(const MeshColorTexture& texture, const std::vector<ImageU8>& levels,
                                TextureContainer container, int level, int* width, int* height, bool padded = true);
// Decodes 8-bit sRGB straight-alpha RGBA into a linear premultiplied image.
TextureImage decode_u8(const uint8_t* rgba, int width, int height);
// What a renderer filters after loading the 8-bit file: texture_u8() of every image of a
// container (Chain levels at their blocks' extent, unpadded), decoded with decode_u8().
std::vector<TextureImage> texture_images_u8(const MeshColorTexture& texture, TextureContainer container);

// Reference sampler: what a GPU does with the texture. For count queries (face, coordinates
// (b1, b2) or (u, v), level of detail) writes 4 floats each. `images` are those of the
// container (texture_images(), or read back from a file), at least one; `lods` may be null
// (level 0). Nearest and Bilinear use level clamp(floor(lod + 0.5), 0, levels - 1)
// (GL_*_MIPMAP_NEAREST), Trilinear blends floor(lod) and the next level by the fraction (lod
// clamped into [0, levels - 1]; a NaN lod means level 0). Coordinates outside a face are clamped
// onto it, like evaluate(); NaN coordinates give NaN.
// Texels outside an image clamp to its edge. Throws Error on a face out of range.
void sample_texture(const Mesh& mesh, const MeshColorTexture& texture, const TextureImage* images,
                    size_t image_count, TextureContainer container, const uint32_t* faces,
                    const float* coords, const float* lods, size_t count, TextureFilter filter,
                    float* out, int threads = 0);

// Seam error (SPEC 6) at one level: the largest channel difference between the sides of every
// edge (each side bilinearly filtered from its own face's block at that level), at
// points_per_segment points per level segment of the finest side along each edge (and the ends).
// With srgb_scale the color channels are compared after sRGB encoding (the 8-bit code scale:
// 1/255 is one code value), alpha as is.
double texture_seam_error(const Mesh& mesh, const MeshColorTexture& texture, const TextureImage* images,
                          size_t image_count, TextureContainer container, int level,
                          int points_per_segment = 4, int threads = 0, bool srgb_scale = false);
// texture_seam_error() on the code scale of the 8-bit images texture_u8_levels() gave (Base:
// level 0, Chain: the levels unpadded, Atlas: composed), each texel decoded as decode_u8() does
// where the filter reads it, not the whole image first: the same figure as texture_seam_error()
// of texture_images_u8() with srgb_scale.
double texture_seam_error_u8(const Mesh& mesh, const MeshColorTexture& texture, const std::vector<ImageU8>& levels,
                             TextureContainer container, int level, int points_per_segment = 4, int threads = 0);

// Files (OpenImageIO). Writers encode the whole file in memory, then write it to a temporary file
// next to `path`, checking every write and the close, and rename it over `path`: an I/O error or
// a full disk throws IOError and leaves no partial file, and no disk I/O happens inside the
// codec libraries (OpenEXR could hang on a full disk).
// PNG: 8-bit sRGB of the Base image (level 0 as a plain UV atlas) or of the Atlas.
void write_texture_png(const std::string& path, const MeshColorTexture& texture, TextureContainer container);
// The same file from the levels texture_u8_levels() gave (the atlas's rows composed from them as
// they are deflated: no atlas-sized image).
void write_texture_png(const std::string& path, const MeshColorTexture& texture, const std::vector<ImageU8>& levels,
                       TextureContainer container);
// EXR: half, linear, premultiplied, tiled, with the chain as real mip levels. OpenEXR wants the
// chain down to 1x1: levels past the chain's are 2x2 box filtered from the one above (the sampler
// never uses them; the file's "meshcolors:levels" attribute says how many are real).
void write_texture_exr(const std::string& path, const MeshColorTexture& texture);
// TIFF: float, linear, premultiplied, one subimage per level of the chain.
void write_texture_tiff(const std::string& path, const MeshColorTexture& texture);
// Reads every MIP level (or, where there are none, every subimage) of a file as linear
// premultiplied float images, row 0 at top; 8-bit files are decoded from sRGB and their
// straight alpha premultiplied. `real_levels` (optional) receives "meshcolors:levels" when the
// file has it, else the number of images. Throws IOError (also on a damaged or truncated file:
// any error the decoder reports), ResourceError when the images would need more than max_bytes
// (checked from each header before its pixels are allocated).
std::vector<TextureImage> read_texture(const std::string& path, int* real_levels = nullptr,
                                       size_t max_bytes = size_t(8) << 30);

}  // namespace meshcolors
