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
  glm::vec2 lo = c[0], hi = c[0];
  for (uint32_t k = 1; k < size; ++k) lo = glm::min(lo, c[k]), hi = glm::max(hi, c[k]);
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
  } else if (face_inside(image, frame, lo.x, lo.y, hi.x, hi.y)) {
    const int64_t origin = frame.y0 * image.width + frame.x0;
    if (size == 3 && interior) {
      // A triangle's interior rows four taps at a time (fetch_inside_x4), each point the same
      // start + (i / S) e1 as walk's: the point call on spot at density, 1 thread, 241.7 M -> 197.7 M
      // instructions (bench/kernels.py; point_taps itself ~201 M -> ~163 M).
      const float* texels = image.texels;
      const int64_t width = image.width;
      auto one = [&](uint32_t i, uint32_t j, float* out) {
        const glm::vec2 p = face_point(c, size, float(i) * invS, float(j) * invS);
        fetch_inside(texels, width, origin, p.x, p.y, out);
      };
      const glm::vec2 e1 = c[1] - c[0], e2 = c[2] - c[0];
      const f4 lane = {0, 1, 2, 3};
      for (uint32_t j = 0; j <= S; ++j) {
        const uint32_t row = S - j;
        if (j == 0 || j == S) {
          if (bnd)
            for (uint32_t i = 0; i <= row; ++i) one(i, j, bnd + 4 * boundary_slot(3, S, i, j));
          continue;
        }
        if (bnd) one(0, j, bnd + 4 * boundary_slot(3, S, 0, j));
        const glm::vec2 start = c[0] + (float(j) * invS) * e2;
        // Lanes past the row's end tap the row's start (inside the face) and are not stored.
        for (uint32_t i = 1; i < row; i += 4) {
          const f4 I = float(i) + lane;
          const i4 valid = float(row) > I;
          const f4 s = I * invS;
          const f4 X = valid ? start.x + s * e1.x : start.x, Y = valid ? start.y + s * e1.y : start.y;
          f4 v[4];
          fetch_inside_x4(texels, width, origin, X, Y, v);
          const uint32_t n = std::min<uint32_t>(4, row - i);
          for (uint32_t k = 0; k < n; ++k) store4(interior + 4 * (i - 1 + k), v[k]);
        }
        interior += next_row(j);
        if (bnd) one(row, j, bnd + 4 * boundary_slot(3, S, row, j));
      }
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
