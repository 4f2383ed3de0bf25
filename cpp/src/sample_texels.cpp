// Where the stored samples of mesh colors lie in level 0 of their mesh color texture (C. Yuksel,
// "Mesh Color Textures", HPG 2017): the texels that hold a sample as it is, so that a level-0
// image alone stores the mesh colors (the Blender add-on keeps only that image and this map).
#include <atomic>
#include <cstdint>
#include <limits>

#include "texture_internal.h"

namespace meshcolors {

namespace {

// out[s] = min(out[s], texel). Faces write shared vertex and edge samples concurrently; a minimum
// does not depend on the order, so the result is the same on any number of threads.
inline void store_min(int64_t* out, uint64_t s, int64_t texel) {
  static_assert(sizeof(std::atomic<int64_t>) == sizeof(int64_t) && std::atomic<int64_t>::is_always_lock_free,
                "int64_t slots are used as atomics in place");
  std::atomic<int64_t>& a = reinterpret_cast<std::atomic<int64_t>&>(out[s]);
  int64_t old = a.load(std::memory_order_relaxed);
  while (texel < old && !a.compare_exchange_weak(old, texel, std::memory_order_relaxed)) {
  }
}

// The level-0 texels of every face that write_level() (texture_fill.cpp) makes a plain copy of
// one sample of `colors` (the level-0 colors after lowering): corners, boundary texels on an
// edge sample (not those between two samples of a coarser edge) and the interior. `input` is the
// structure of the caller's colors: a sample of `colors` is one of those as it is only when its
// vertex, edge or face kept its level (lower_largest() copies those, the rest comes from mip
// level 1). No later write covers these texels: blocks do not overlap, a shared diagonal is
// written once with the same samples from either face, and a face's extra texels (c3 = c1 + c2 -
// c0, written after) lie one past its diagonal, outside every lattice (texture_claims()).
void level0_copies(const Mesh& mesh, const MeshColors& input, const MeshColors& colors, const MeshColorTexture& t,
                   int threads, int64_t* out) {
  const int64_t W = t.level_width.at(0), H = t.level_height.at(0);
  const uint64_t in_edges = input.edge_base(), in_faces = input.face_base();
  parallel_for(mesh.face_count(), 256, threads, [&](size_t begin, size_t end) {
    for (size_t f = begin; f < end; ++f) {
      const uint32_t size = mesh.face_size(f), S = layout_segments(t, f, 0);
      // Level 0 always holds each face's own lattice (layout_r = the colors' r), as write_level's
      // direct path: no texel of a face is interpolated from a coarser face lattice.
      if (level_segments(colors.face_r[f]) != S) throw Error("internal: level 0 is not at the faces' own levels");
      int64_t x0, y0;
      lattice_texel(mesh, t, f, 0, 0, 0, &x0, &y0);
      const FacePlacement& p = t.faces[f];
      auto skip = [&](uint32_t i, uint32_t j) {  // as write_level: the pair's first face writes the diagonal
        return p.shared_edge >= 0 && (p.shared_edge == 0 ? j == 0 : p.shared_edge == 1 ? i + j == S : i == 0);
      };
      auto texel = [&](uint32_t i, uint32_t j) -> int64_t {
        const int64_t x = x0 + int64_t(i) * p.d1[0] + int64_t(j) * p.d2[0];
        const int64_t y = y0 + int64_t(i) * p.d1[1] + int64_t(j) * p.d2[1];
        return (H - 1 - y) * W + x;
      };
      for (uint32_t k = 0; k < size; ++k) {
        uint32_t i, j;
        edge_lattice(size, S, k, 0, &i, &j);  // corner k: position 0 of the edge leaving it
        if (!skip(i, j)) store_min(out, mesh.vertex(f, k), texel(i, j));
      }
      if (S == 1) continue;
      for (uint32_t k = 0; k < size; ++k) {
        const uint32_t pv = mesh.vertex(f, k), e = mesh.face_edges[mesh.face_first[f] + k];
        if (colors.edge_r[e] != input.edge_r[e]) continue;  // lowered: its samples are mip level 1's
        const uint32_t a = mesh.edge_vertices[2 * e];
        const uint32_t Se = level_segments(colors.edge_r[e]), ratio = S / Se;
        const uint64_t edge0 = in_edges + input.edge_first[e];
        for (uint32_t pos = 1; pos < S; ++pos) {
          const uint32_t x = pv == a ? pos : S - pos;
          if (x % ratio) continue;  // between two samples of a coarser edge
          uint32_t i, j;
          edge_lattice(size, S, k, pos, &i, &j);
          if (!skip(i, j)) store_min(out, edge0 + (x / ratio - 1), texel(i, j));
        }
      }
      if (colors.face_r[f] != input.face_r[f]) continue;
      const uint64_t face0 = in_faces + input.face_first[f];
      for (uint32_t j = 1; j + 1 <= S; ++j) {
        const uint32_t last = size == 3 ? S - j - 1 : S - 1;
        // An interior sample is this face's alone and lies at one texel: a plain store (the
        // compare-exchange of shared samples was most of this loop's time).
        int64_t* row = out + face0 + interior_index(size, S, 1, j);
        const int64_t t0 = texel(1, j), step = texel(2, j) - t0;
        for (uint32_t i = 1; i <= last; ++i) row[i - 1] = t0 + int64_t(i - 1) * step;
      }
    }
  });
}

}  // namespace

// The layout is pack_texture()'s own (pack_or_lay_out with a hook in place of the fill), so
// lowering to fit max_size and every placement rule come out the same by construction, from the
// levels alone (no colors: 8 bytes per sample, the result). On the 4096^2 scan at auto (22.8M
// samples, 2 threads): 0.16 s and 174 MB, against 5.8-7.4 s and 1684 MB for the index codes'
// pack and matching it replaces (and 0.5 s, 869 MB with a zero colors array packed as colors).
void sample_texels(const Mesh& mesh, const uint8_t* face_r, const TextureOptions& options, int64_t* out) {
  const MeshColors input = color_structure(mesh, face_r);
  const uint64_t n = input.face_base() + input.face_first.back();
  parallel_for(n, uint64_t(1) << 20, options.threads, [&](size_t begin, size_t end) {
    std::fill(out + begin, out + end, std::numeric_limits<int64_t>::max());
  });
  TextureOptions o = options;
  o.progress = nullptr;
  const LayoutHook hook = [&](const MeshColors& colors, const MeshColorTexture& t) {
    level0_copies(mesh, input, colors, t, o.threads, out);
  };
  pack_or_lay_out(mesh, input, o, &hook);
  parallel_for(n, uint64_t(1) << 20, options.threads, [&](size_t begin, size_t end) {
    for (size_t s = begin; s < end; ++s)
      if (out[s] == std::numeric_limits<int64_t>::max()) out[s] = -1;
  });
}

}  // namespace meshcolors
