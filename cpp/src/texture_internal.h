// Internal: what the mesh color texture files share (C. Yuksel, "Mesh Color Textures",
// HPG 2017): where a face's lattice lands in texel space, and how a texel is made of stored
// samples.
#pragma once

#include <algorithm>
#include <cstdint>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "lattice.h"
#include "meshcolors/meshcolors.h"
#include "meshcolors/texture.h"
#include "parallel.h"

namespace meshcolors {

// An extra texel of one level: (x, y) in level texels (y up), c3 = c1 + c2 - c0.
struct ExtraTexel {
  uint32_t x, y, x0, y0, x1, y1, x2, y2;
};
// A boundary texel of a face whose edge is coarser (non-uniform resolution, or a face laid out
// finer than its colors): (x, y) = (1 - w) * texel (xa, ya) + w * texel (xb, yb), both the
// edge's own samples in the same block.
struct InterpTexel {
  uint32_t x, y, xa, ya, xb, yb;
  float w;
};

struct TextureTexelRules {
  std::vector<std::vector<ExtraTexel>> extras;    // per level
  std::vector<std::vector<InterpTexel>> interps;  // per level
};

// Maximum matching of the faces given as a dual graph (CSR adjacency, symmetric): mate[v] is the
// matched neighbour or -1. Greedy (Karp-Sipser: degree-1 vertices first) then augmenting paths
// with blossoms (Edmonds), one search per unmatched vertex, at most `budget` edge visits in all.
// Returns false when the budget ran out (the matching is then valid but maybe not maximum).
bool maximum_matching(const std::vector<uint32_t>& first, const std::vector<uint32_t>& adjacency,
                      std::vector<int32_t>& mate, uint64_t budget);

// Number of blocks claiming each texel (a block claims its faces' lattice texels and extra
// texels) of one image of a container, row 0 at top; `owner` (optional) receives the last block
// id claiming each texel, -1 for none.
std::vector<int32_t> texture_claims(const Mesh& mesh, const MeshColorTexture& texture,
                                    TextureContainer container, int level,
                                    std::vector<int32_t>* owner = nullptr);

// The level whose block face f uses in level l: min(l, layout_r[f]). A block shrinks with the
// levels until its lattice is one segment (vertex colors, level layout_r[f]) and keeps that block
// at every coarser level, so its 4D position is u_s / 2^min(l, layout_r[f]) + u_d (SPEC 5).
inline int face_level(const MeshColorTexture& t, size_t f, int level) {
  return std::min<int>(level, t.layout_r[f]);
}

// Texel (x from the left, y up from the bottom) of layout lattice (i, j) of face f in level l
// (level-local, no container offset). i, j may step one past the lattice (extra texels).
inline void lattice_texel(const Mesh& mesh, const MeshColorTexture& t, size_t f, int level, int64_t i,
                          int64_t j, int64_t* x, int64_t* y) {
  const float* us = &t.corner_us[2 * size_t(mesh.face_first[f])];
  const FacePlacement& p = t.faces[f];
  const int lf = face_level(t, f, level);
  *x = (int64_t(us[0]) >> lf) + int64_t(t.face_ud[2 * f] - 0.5f) + i * p.d1[0] + j * p.d2[0];
  *y = (int64_t(us[1]) >> lf) + int64_t(t.face_ud[2 * f + 1] - 0.5f) + i * p.d1[1] + j * p.d2[1];
}

// Block segments of face f in level l: 2^(layout_r[f] - min(l, layout_r[f])), at least 1.
inline uint32_t layout_segments(const MeshColorTexture& t, size_t f, int level) {
  return (1u << t.layout_r[f]) >> face_level(t, f, level);
}

// A texel as a linear combination of stored samples (weights sum to 1).
struct TexelRef {
  uint64_t index[8];
  float weight[8];
  int count = 0;
};

// Layout lattice (i, j) of face f at S_l segments, on the face's own level colors (whose
// lattice may be coarser: then linear interpolation, exact at these dyadic positions).
TexelRef texel_ref(const Mesh& mesh, const MeshColors& colors, size_t f, uint32_t S_l, uint32_t i, uint32_t j);

inline void texel_value(const TexelRef& r, const float* samples, float out[4]) {
  for (int c = 0; c < 4; ++c) out[c] = 0;
  for (int k = 0; k < r.count; ++k)
    for (int c = 0; c < 4; ++c) out[c] += r.weight[k] * samples[4 * r.index[k] + c];
}

// decode_u8()'s linear premultiplied value of one 8-bit sRGB straight-alpha texel (4 bytes).
void decode_u8_texel(const uint8_t* rgba, float out[4]);

// One image of a container as rows of the levels' 8-bit images (texture_u8_levels()): each level
// at its place, zero texels elsewhere, the bytes texture_u8() gives. Throws Error when `levels`
// (the ones the image holds) do not match the texture's level sizes.
struct U8Frame {
  struct Piece {
    const ImageU8* img;
    int x, top;  // its first column, and its first row counted from the top of the frame
  };
  int width = 0, height = 0;
  std::vector<Piece> pieces;
  U8Frame(const MeshColorTexture& t, const std::vector<ImageU8>& levels, TextureContainer container, int level,
          bool padded);
  // Row y (from the top), width * 4 bytes: in place where one level spans the whole row, else
  // composed into `scratch` (width * 4 bytes) and that returned.
  const uint8_t* row(int y, uint8_t* scratch) const;
};

// texture_fill.cpp: fills t.levels, t.level_colors, t.extras, t.interps, t.level_samples from
// the level-0 colors (adjusted when asked) once the layout is in place.
// Files: `bytes` written to `path` through a temporary file next to it (every write() and the
// close() checked, then renamed over `path`), so a full disk or any I/O error is an IOError and
// leaves neither a truncated `path` nor the temporary behind.
void write_file(const std::string& path, const unsigned char* bytes, size_t size);
// The same for a file given as pieces (written in order, none joined).
void write_file(const std::string& path, const std::vector<std::pair<const unsigned char*, size_t>>& pieces);
// Testing only: the next writes fail with ENOSPC once this many bytes of a file are written
// (-1: off, the default). Lets the tests fill the disk without a small filesystem.
void set_write_fault_for_testing(long long bytes);

void fill_texture(const Mesh& mesh, const TextureOptions& options, MeshColors colors, MeshColorTexture& t,
                  Progress& progress);

// pack_texture() itself with layout_hook null. With a hook (sample_texels.cpp), `input` holds the
// levels and offsets alone (color_structure: no storage), and the hook gets the layout and the
// level-0 colors' structure (after any lowering to fit max_size) in place of the fill: the very
// layout pack_texture() makes, without its images. The texture returned then has no images.
using LayoutHook = std::function<void(const MeshColors& colors, const MeshColorTexture& t)>;
// samples (not null, no hook): `input` is a color_structure and its colors are these
// (sample_count x 4 floats), copied into the texture's level-0 colors; Error on a non-finite one.
MeshColorTexture pack_or_lay_out(const Mesh& mesh, const MeshColors& input, const TextureOptions& options,
                                 const LayoutHook* layout_hook, const float* samples = nullptr);
// Colors' levels and offsets alone (no storage): what the layout needs.
MeshColors color_structure(const Mesh& mesh, const uint8_t* face_r);

}  // namespace meshcolors
