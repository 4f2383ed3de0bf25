// The fit sampler's mass product (sample_fit.cpp) against its definition, cell by cell.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>

#include "sampling.h"
#include "test_helpers.h"

using namespace meshcolors;
using namespace meshcolors::testing;

// y = M x: every lattice cell of every face adds its local mass A/12 [2 1 1; 1 2 1; 1 1 2] times
// the slot values (read through coarser edges), scattered back through the same slot -> sample
// weights. apply_mass writes interior slots as a stencil and only walks the boundary cells, so
// mixed levels (coarse edges next to fine faces, S = 1, 2) exercise every branch of it.
TEST(Fit, TriangleMassProductMatchesCellByCell) {
  MeshData d = grid(5, false);
  Mesh m = build_mesh(d.input());
  std::mt19937 rng(11);
  std::vector<uint8_t> r = random_levels(m, 6, rng);
  MeshColors colors = allocate_colors(m, r.data(), size_t(1) << 30);
  Image image = affine_image(16, 16);
  SampleOptions o;
  Progress progress(nullptr);
  SampleContext ctx{m, &image, o, colors, slot_offsets(m, colors), {}, progress, 2};
  ctx.weight_scale = weight_scale(m, &image, o.weighting);
  ctx.gather = build_boundary_gather(m, colors, ctx.offsets, 2);
  const size_t N = colors.sample_count();
  std::vector<float> x(4 * N), y;
  std::uniform_real_distribution<float> u(-1, 1);
  for (float& v : x) v = u(rng);
  apply_mass(ctx, x, y);
  std::vector<double> ref(4 * N, 0.0);
  for (size_t f = 0; f < m.face_count(); ++f) {
    const uint32_t S = level_segments(colors.face_r[f]);
    const double A =
        std::max(ctx.weight_scale * area_element(m, f, 0, 0, o.weighting, image) / (2.0 * S * S), 1e-30) / 12.0;
    auto cell = [&](const uint32_t (&ij)[3][2]) {
      float v[3][4];
      for (int a = 0; a < 3; ++a) slot_value(m, colors, x.data(), f, ij[a][0], ij[a][1], v[a]);
      for (int a = 0; a < 3; ++a) {
        const SampleRef s = sample_ref(m, colors, f, ij[a][0], ij[a][1]);
        for (int c = 0; c < 4; ++c) {
          const double local = A * (2.0 * v[a][c] + v[(a + 1) % 3][c] + v[(a + 2) % 3][c]);
          for (int k = 0; k < s.count; ++k) ref[4 * s.index[k] + c] += s.weight[k] * local;
        }
      }
    };
    for (uint32_t j = 0; j < S; ++j)
      for (uint32_t i = 0; i + j < S; ++i) {
        cell({{i, j}, {i + 1, j}, {i, j + 1}});
        if (i + j + 2 <= S) cell({{i + 1, j + 1}, {i, j + 1}, {i + 1, j}});
      }
  }
  double scale = 0, worst = 0;
  for (size_t k = 0; k < 4 * N; ++k) scale = std::max(scale, std::abs(ref[k]));
  for (size_t k = 0; k < 4 * N; ++k) worst = std::max(worst, std::abs(ref[k] - y[k]));
  ASSERT_GT(scale, 0);
  EXPECT_LT(worst, 1e-5 * scale);
}

// The one-pass CG (sample_fit.cpp) sums its dot products per face in face order and per chunk in
// chunk order: bit-identical colors for any thread count, also on quads (cell-by-cell product),
// mixed levels (coarse edges, S = 1, 2 faces) and surface weighting, where the iteration count
// comes from the dot-product expansion; and the iteration stops at the tolerance.
TEST(Fit, MixedLevelsAndQuadsAreThreadIndependent) {
  for (bool quads : {false, true}) {
    MeshData d = grid(6, quads);
    Mesh m = build_mesh(d.input());
    std::mt19937 rng(23);
    std::vector<uint8_t> r = random_levels(m, 5, rng);
    Image image = noise_image(48, 48, 4, rng, ColorSpace::SRGB);
    SampleOptions o;
    o.method = Method::Fit;
    o.weighting = Weighting::Surface;
    SampleStats s1, s3;
    o.threads = 1;
    const MeshColors a = sample_with_levels(m, &image, 1, r.data(), o, &s1);
    o.threads = 3;
    const MeshColors b = sample_with_levels(m, &image, 1, r.data(), o, &s3);
    ASSERT_EQ(a.colors.size(), b.colors.size());
    EXPECT_EQ(0, std::memcmp(a.colors.data(), b.colors.data(), a.colors.size() * sizeof(float))) << quads;
    EXPECT_EQ(s1.fit_iterations, s3.fit_iterations);
    EXPECT_GT(s1.fit_iterations, 1) << quads;
    EXPECT_LT(s1.fit_iterations, o.fit_iterations) << quads;
    EXPECT_LE(s1.fit_residual, o.fit_tolerance) << quads;
  }
}
