// The point sampler (SPEC 4): one bilinear tap of the source at each sample's UV in each face
// that holds it; a sample with several UV images (on a seam, at a vertex) averages its taps.
// Interior taps go straight into the storage, boundary taps into the compact boundary slots
// (boundary_slots.cpp), then averaged per vertex and edge sample: no full slot array, no gather
// map (spot at density, 1 thread: 982 M -> 239 M instructions, bench/kernels.py).
#include <algorithm>
#include <memory>

#include "normal_map.h"
#include "sampling.h"
#include "texel_fetch.h"

namespace meshcolors {

void point_taps(const Mesh& mesh, const MeshColors& colors, const Image* images, size_t f, float* interior, float* bnd,
                bool in_slots) {
  const uint32_t size = mesh.face_size(f), S = level_segments(colors.face_r[f]);
  // Where interior row j starts: the face's interior sample order, or its slot in a full slot
  // array (row 1 at slot_index(size, S, 1, 1), each next row a row of slots further).
  if (interior && in_slots) interior += 4 * slot_index(size, S, 1, 1);
  auto next_row = [&](uint32_t j) {  // the step from interior row j's start to row j + 1's
    return 4 * uint64_t(in_slots ? (size == 3 ? S + 1 - j : S + 1) : (size == 3 ? S - j - 1 : S - 1));
  };
  const Image& image = images[mesh.face_image[f]];
  glm::vec2 c[4];
  const TexelFrame frame = face_texel_corners(mesh, f, image, c);
  const float invS = 1.0f / float(S);
  // The lattice walk, with the tap chosen once per face (no wrap tests inside the image).
  // decode: a normal map's taps are decoded in the face's tangent frame at their face coordinates;
  // ordinary images walk with a decode that compiles to nothing.
  auto walk = [&](auto&& fetch, const auto& decode) {
    auto tap = [&](uint32_t i, uint32_t j, float* out) {
      const float x = float(i) * invS, y = float(j) * invS;
      const glm::vec2 p = face_point(c, size, x, y);
      fetch(p.x, p.y, out);
      decode(x, y, out);
    };
    for (uint32_t j = 0; j <= S; ++j) {
      const uint32_t row = size == 3 ? S - j : S;
      if (j == 0 || j == S) {
        if (bnd)
          for (uint32_t i = 0; i <= row; ++i) tap(i, j, bnd + 4 * boundary_slot(size, S, i, j));
        continue;
      }
      if (bnd) tap(0, j, bnd + 4 * boundary_slot(size, S, 0, j));
      float* const row_begin = interior;
      if (!interior) {
      } else if (size == 3) {  // interior run of a triangle row: p = (c0 + y e2) + x e1
        const glm::vec2 e1 = c[1] - c[0], start = c[0] + (float(j) * invS) * (c[2] - c[0]);
        for (uint32_t i = 1; i < row; ++i, interior += 4) {
          const glm::vec2 p = start + (float(i) * invS) * e1;
          fetch(p.x, p.y, interior);
          decode(float(i) * invS, float(j) * invS, interior);
        }
      } else {
        for (uint32_t i = 1; i < row; ++i, interior += 4) tap(i, j, interior);
      }
      if (interior) interior = row_begin + next_row(j);
      if (bnd) tap(row, j, bnd + 4 * boundary_slot(size, S, row, j));
    }
  };
  auto general = [&](float x, float y, float* out) { fetch_bilinear(image, frame, x, y, out); };
  if (image.normal_map == NormalMap::Tangent) {
    walk(general, TangentDecode{face_tangent_frame(mesh, f)});
  } else if (corners_inside(image, frame, c, size)) {
    const int64_t origin = frame.y0 * image.width + frame.x0;
    if (size == 3) {
      // A triangle four taps at a time (fetch_inside_x4, with the indices in lanes where the
      // image allows: fetch_inside_x4_small), each point the same arithmetic as walk's: the
      // interior rows' start + (i / S) e1, the boundary's face_point. The point call on spot at
      // density, 1 thread: 241.7 M -> 197.7 M instructions with the interior rows in fours,
      // -> ~150 M with the boundary too and the indices in lanes (bench/kernels.py).
      // (An encoded image's taps decoded: InsideTaps4<true>, chosen once per face.)
      auto triangle = [&](const auto& x4) {
        const glm::vec2 e1 = c[1] - c[0], e2 = c[2] - c[0];
        const f4 lane = {0, 1, 2, 3};
        if (bnd) {
          // Boundary slot k * S + p: (p, 0) on edge 0, (S - p, p) on edge 1, (0, S - p) on edge 2,
          // at face_point's (c0 + x e1) + y e2. Lanes past the edge's end repeat its last point.
          const f4 last = {float(S - 1), float(S - 1), float(S - 1), float(S - 1)}, zero = {0, 0, 0, 0};
          const f4 fS = zero + float(S);
          for (uint32_t k = 0; k < 3; ++k)
            for (uint32_t p = 0; p < S; p += 4) {
              f4 P = float(p) + lane;
              P = P < last ? P : last;
              const f4 a = k == 0 ? P : k == 1 ? fS - P : zero, b = k == 0 ? zero : k == 1 ? P : fS - P;
              const f4 x = a * invS, y = b * invS;
              f4 v[4];
              x4((c[0].x + x * e1.x) + y * e2.x, (c[0].y + x * e1.y) + y * e2.y, v);
              float* out = bnd + 4 * (k * S + p);
              if (p + 4 <= S) {
                store4(out, v[0]), store4(out + 4, v[1]), store4(out + 8, v[2]), store4(out + 12, v[3]);
              } else {
                for (uint32_t m = 0; m < S - p; ++m) store4(out + 4 * m, v[m]);
              }
            }
        }
        if (!interior) return;
        for (uint32_t j = 1; j < S; ++j) {
          const uint32_t row = S - j;
          const glm::vec2 start = c[0] + (float(j) * invS) * e2;
          // Lanes past the row's end repeat its last point (inside the face) and are not stored.
          const f4 last = {float(row - 1), float(row - 1), float(row - 1), float(row - 1)};
          for (uint32_t i = 1; i < row; i += 4) {
            f4 I = float(i) + lane;
            I = I < last ? I : last;
            const f4 s = I * invS;
            f4 v[4];
            x4(start.x + s * e1.x, start.y + s * e1.y, v);
            float* out = interior + 4 * (i - 1);
            if (i + 4 <= row) {
              store4(out, v[0]), store4(out + 4, v[1]), store4(out + 8, v[2]), store4(out + 12, v[3]);
            } else {
              for (uint32_t k = 0; k < row - i; ++k) store4(out + 4 * k, v[k]);
            }
          }
          interior += next_row(j);
        }
      };
      if (filters_encoded(image)) triangle(InsideTaps4<true>(image, origin));
      else triangle(InsideTaps4<false>(image, origin));
      return;
    }
    if (filters_encoded(image)) {
      walk([&](float x, float y, float* out) { fetch_inside_decoded(image, origin, x, y, out); }, NoDecode{});
      return;
    }
    walk([&](float x, float y, float* out) { fetch_inside(image.texels, image.width, origin, x, y, out); }, NoDecode{});
  } else {
    walk(general, NoDecode{});
  }
}

void point_seam(SampleContext& ctx) {
  const std::vector<uint64_t> first = boundary_offsets(ctx.mesh, ctx.colors);
  // Every boundary slot is written before it is read: no need to zero it.
  std::unique_ptr<float[]> boundary(new float[4 * first.back() + 4]);
  ctx.progress.phase(0.0, 1.0);
  parallel_for(ctx.mesh.face_count(), 64, ctx.threads, [&](size_t begin, size_t end) {
    for (size_t f = begin; f < end; ++f)
      point_taps(ctx.mesh, ctx.colors, ctx.images, f, nullptr, boundary.get() + 4 * first[f]);
  }, &ctx.progress);
  ctx.progress.check();
  average_coincident_slots(ctx.mesh, ctx.colors, first, boundary.get(), ctx.threads);
}

void sample_point(SampleContext& ctx) {
  const std::vector<uint64_t> first = boundary_offsets(ctx.mesh, ctx.colors);
  std::unique_ptr<float[]> boundary(new float[4 * first.back() + 4]);
  float* interior = ctx.colors.colors.data() + 4 * ctx.colors.face_base();
  ctx.progress.phase(0.0, 1.0);
  parallel_for(ctx.mesh.face_count(), 64, ctx.threads, [&](size_t begin, size_t end) {
    for (size_t f = begin; f < end; ++f)
      point_taps(ctx.mesh, ctx.colors, ctx.images, f, interior + 4 * ctx.colors.face_first[f],
                 boundary.get() + 4 * first[f]);
  }, &ctx.progress);
  ctx.progress.check();
  average_coincident_slots(ctx.mesh, ctx.colors, first, boundary.get(), ctx.threads);
}

}  // namespace meshcolors
