// Mesh colors: storage, evaluation, sampling exactness, seams, non-uniform resolution, mips.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <random>

#include "lattice.h"
#include "sampling.h"
#include "test_helpers.h"

using namespace meshcolors;
using namespace meshcolors::testing;

namespace {

// Face coordinates of parameter t along face edge k (from corner k to corner k+1).
void edge_coords(uint32_t size, uint32_t k, float t, float* x, float* y) {
  if (size == 3) {
    const float c[3][2] = {{t, 0}, {1 - t, t}, {0, 1 - t}};
    *x = c[k][0], *y = c[k][1];
  } else {
    const float c[4][2] = {{t, 0}, {1, t}, {1 - t, 1}, {0, 1 - t}};
    *x = c[k][0], *y = c[k][1];
  }
}

// Largest difference between the two faces of every interior edge, each evaluated from its own
// face at `steps` points along the edge.
float max_edge_jump(const Mesh& mesh, const MeshColors& colors, int steps) {
  float worst = 0;
  for (size_t e = 0; e < mesh.edge_count(); ++e) {
    const uint32_t first = mesh.edge_side_first[e], last = mesh.edge_side_first[e + 1];
    for (uint32_t s = first + 1; s < last; ++s) {
      const uint32_t sides[2] = {mesh.edge_sides[first], mesh.edge_sides[s]};
      for (int q = 0; q <= steps; ++q) {
        const float t = float(q) / steps;  // from the edge's lower vertex
        float value[2][4];
        for (int side = 0; side < 2; ++side) {
          const uint32_t f = sides[side] / 4, k = sides[side] % 4;
          const bool forward = mesh.vertex(f, k) == mesh.edge_vertices[2 * e];
          float x, y;
          edge_coords(mesh.face_size(f), k, forward ? t : 1 - t, &x, &y);
          const float xy[2] = {x, y};
          evaluate(mesh, colors, &f, xy, 1, Filter::Linear, value[side], 1);
        }
        for (int c = 0; c < 4; ++c) worst = std::max(worst, std::abs(value[0][c] - value[1][c]));
      }
    }
  }
  return worst;
}

void fill_random(MeshColors& colors, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0, 1);
  for (float& v : colors.colors) v = u(rng);
}

}  // namespace

TEST(Lattice, SlotAndInteriorIndexing) {
  for (uint32_t size : {3u, 4u})
    for (uint32_t S : {1u, 2u, 4u, 8u}) {
      uint64_t slot = 0, interior = 0;
      for (uint32_t j = 0; j <= S; ++j)
        for (uint32_t i = 0; i <= (size == 3 ? S - j : S); ++i) {
          EXPECT_EQ(slot_index(size, S, i, j), slot++);
          uint32_t k, pos;
          if (!boundary_position(size, S, i, j, &k, &pos)) EXPECT_EQ(interior_index(size, S, i, j), interior++);
        }
      EXPECT_EQ(slot, slot_count(size, S));
      EXPECT_EQ(interior, interior_count(size, S));
    }
}

TEST(Colors, StorageHasNoDuplicates) {
  MeshData d = grid(3, false);
  Mesh m = build_mesh(d.input());
  std::vector<uint8_t> r(m.face_count(), 3);
  MeshColors c = allocate_colors(m, r.data(), size_t(1) << 30);
  // V + (S-1) per edge + (S-1)(S-2)/2 per face: every lattice point of the mesh exactly once.
  EXPECT_EQ(c.sample_count(), m.vertex_count + m.edge_count() * 7 + m.face_count() * 21);
  // Every stored sample is referenced by some face slot, each slot by exactly one sample.
  std::vector<int> used(c.sample_count(), 0);
  for (size_t f = 0; f < m.face_count(); ++f)
    for (uint32_t j = 0; j <= 8; ++j)
      for (uint32_t i = 0; i + j <= 8; ++i) {
        SampleRef ref = sample_ref(m, c, f, i, j);
        ASSERT_EQ(ref.count, 1);
        used[ref.index[0]]++;
      }
  for (size_t s = 0; s < c.sample_count(); ++s) EXPECT_GT(used[s], 0) << s;
}

TEST(Colors, EvaluateReturnsStoredSamplesAndIsIntegerExact) {
  MeshData d = grid(2, false);
  Mesh m = build_mesh(d.input());
  std::vector<uint8_t> r(m.face_count(), 2);
  MeshColors c = allocate_colors(m, r.data(), size_t(1) << 30);
  fill_random(c, 1);
  for (size_t f = 0; f < m.face_count(); ++f)
    for (uint32_t j = 0; j <= 4; ++j)
      for (uint32_t i = 0; i + j <= 4; ++i) {
        const uint32_t face = uint32_t(f);
        const float xy[2] = {i / 4.0f, j / 4.0f};
        float lin[4], near[4];
        evaluate(m, c, &face, xy, 1, Filter::Linear, lin);
        evaluate(m, c, &face, xy, 1, Filter::Nearest, near);
        const float* stored = &c.colors[4 * sample_ref(m, c, f, i, j).index[0]];
        for (int ch = 0; ch < 4; ++ch) {
          EXPECT_NEAR(lin[ch], stored[ch], 1e-6f);
          EXPECT_EQ(near[ch], stored[ch]);
        }
      }
  // Coordinates on and past the long edge, and NaN, never leave the face.
  const uint32_t face = 0;
  const float odd[] = {0.5f, 0.5f, 1.0f, 1e-9f, 2.0f, 3.0f, -1.0f, 0.25f, NAN, 0.1f};
  float out[20];
  const uint32_t zeros[5] = {0, 0, 0, 0, 0};
  evaluate(m, c, zeros, odd, 5, Filter::Linear, out);
  for (int k = 0; k < 16; ++k) EXPECT_TRUE(std::isfinite(out[k]));
  EXPECT_TRUE(std::isnan(out[16]));
  const uint32_t bad = uint32_t(m.face_count());
  EXPECT_THROW(evaluate(m, c, &bad, odd, 1, Filter::Linear, out), Error);
  (void)face;
}

// A texture affine in UV over each face is reproduced to float precision by every method at
// every resolution (flat faces, affine UVs, UVs inside the texel-centre range).
class Exactness : public ::testing::TestWithParam<std::tuple<bool, Method>> {};

TEST_P(Exactness, AffineTextureReproduced) {
  const bool quads = std::get<0>(GetParam());
  const Method method = std::get<1>(GetParam());
  MeshData d = grid(3, quads, 0.8f, 0.1f);
  Mesh m = build_mesh(d.input());
  Image image = affine_image(64, 64);
  for (int r = 0; r <= 4; ++r) {
    SampleOptions o;
    o.method = method;
    o.policy = Policy::Fixed;
    o.fixed_r = r;
    o.fit_tolerance = 1e-7;
    MeshColors c = sample(m, &image, 1, o);
    std::mt19937 rng(r);
    std::uniform_real_distribution<float> u(0, 1);
    float worst = 0;
    for (size_t f = 0; f < m.face_count(); ++f)
      for (int q = 0; q < 40; ++q) {
        float x = u(rng), y = u(rng);
        if (!quads && x + y > 1) x = 1 - x, y = 1 - y;
        if (q < 3) x = q == 1, y = q == 2;  // the corners too
        const uint32_t face = uint32_t(f);
        const float xy[2] = {x, y};
        float got[4], want[4];
        evaluate(m, c, &face, xy, 1, Filter::Linear, got);
        const glm::dvec2 uv = face_uv(m, f, x, y);
        affine_value(uv.x, uv.y, want);
        for (int ch = 0; ch < 4; ++ch) worst = std::max(worst, std::abs(got[ch] - want[ch]));
      }
    EXPECT_LT(worst, method == Method::Fit ? 2e-5f : 2e-6f) << "r = " << r;
  }
}

INSTANTIATE_TEST_SUITE_P(AllMethods, Exactness,
                         ::testing::Combine(::testing::Bool(), ::testing::Values(Method::Point, Method::Area, Method::Fit)));

// A mesh cut into UV islands: vertices and edges are stored once and both faces of every edge
// agree, whatever the UVs on either side.
TEST(Colors, SeamsAreSharedAndContinuous) {
  MeshData d = grid(4, false);
  for (size_t c = 0; c < d.corners.size(); ++c) {
    // Faces of the right half read a mirrored, shifted island of the texture.
    const size_t face = c / 3;
    const float* p = &d.positions[3 * d.corners[c]];
    const bool right = (d.positions[3 * d.corners[face * 3]] + d.positions[3 * d.corners[face * 3 + 1]] +
                        d.positions[3 * d.corners[face * 3 + 2]]) / 3 > 0.5f;
    if (right) d.uvs[2 * c] = 1.9f - p[0], d.uvs[2 * c + 1] = 0.3f + 0.5f * p[1];
  }
  Mesh m = build_mesh(d.input());
  std::mt19937 rng(7);
  Image image = noise_image(32, 32, 3, rng, ColorSpace::SRGB);
  for (Method method : {Method::Point, Method::Area, Method::Fit}) {
    SampleOptions o;
    o.method = method;
    o.policy = Policy::Fixed;
    o.fixed_r = 3;
    MeshColors c = sample(m, &image, 1, o);
    EXPECT_EQ(c.sample_count(), m.vertex_count + m.edge_count() * 7 + m.face_count() * 21);
    EXPECT_LT(max_edge_jump(m, c, 64), 1e-6f);
  }
}

// The area sampler's compact-boundary path (boundary_slots.cpp, the fused point taps, the
// per-edge seam gather) against the full-slot reference it replaced: point colors scattered to
// every face's slots, hat_integrals' residuals through the CSR gather, c = point + r / mass.
// Mixed levels (coarse shared edges with blended slots), seams, faces reaching past the image
// (wrap, the slow taps) and faces inside it (the fast taps), triangles and quads.
TEST(Colors, AreaMatchesTheFullSlotReference) {
  for (bool quads : {false, true}) {
    MeshData d = grid(6, quads, 1.3f, -0.1f);
    for (size_t c = 0; c < d.corners.size(); ++c)  // the right half: another UV island
      if (d.positions[3 * d.corners[c]] > 0.5f && c % 2) d.uvs[2 * c] += 0.01f;
    Mesh m = build_mesh(d.input());
    std::mt19937 rng(11);
    Image image = noise_image(48, 40, 4, rng, ColorSpace::Linear);
    std::vector<uint8_t> r = random_levels(m, 5, rng);
    SampleOptions o;
    o.method = Method::Area;
    o.threads = 2;
    const MeshColors got = sample_with_levels(m, &image, 1, r.data(), o);

    MeshColors colors = allocate_colors(m, r.data(), size_t(1) << 30);
    Progress progress(nullptr);
    SampleContext ctx{m, &image, o, colors, slot_offsets(m, colors), {}, progress, 2};
    ctx.gather = build_boundary_gather(m, colors, ctx.offsets, 2);
    sample_point(ctx);
    std::vector<float> slots(4 * ctx.slot_total()), res, mass;
    scatter_to_slots(m, colors, ctx.offsets, colors.colors.data(), slots.data(), 2);
    hat_integrals(ctx, slots.data(), res, mass);
    ASSERT_EQ(got.colors.size(), colors.colors.size());
    float worst = 0;
    for (size_t s = 0; s < mass.size(); ++s)
      for (int ch = 0; ch < 4; ++ch) {
        float want = colors.colors[4 * s + ch] + (mass[s] > 0 ? res[4 * s + ch] / mass[s] : 0.0f);
        want = std::clamp(want, image.min_value[ch], image.max_value[ch]);
        worst = std::max(worst, std::abs(got.colors[4 * s + ch] - want));
      }
    EXPECT_LT(worst, 1e-5f) << (quads ? "quads" : "triangles");
  }
}

TEST(Colors, NonUniformResolutionIsContinuous) {
  for (bool quads : {false, true}) {
    MeshData d = grid(5, quads);
    Mesh m = build_mesh(d.input());
    std::mt19937 rng(3);
    std::vector<uint8_t> r = random_levels(m, 5, rng);
    MeshColors c = allocate_colors(m, r.data(), size_t(1) << 30);
    fill_random(c, 2);
    for (size_t e = 0; e < m.edge_count(); ++e) {
      uint8_t lo = 255;
      for (uint32_t s = m.edge_side_first[e]; s < m.edge_side_first[e + 1]; ++s) lo = std::min(lo, r[m.edge_sides[s] / 4]);
      EXPECT_EQ(c.edge_r[e], lo);
    }
    EXPECT_LT(max_edge_jump(m, c, 97), 1e-6f);
    // The same after sampling a real texture with mixed levels.
    Image image = affine_image(16, 16);
    SampleOptions o;
    MeshColors s = sample_with_levels(m, &image, 1, r.data(), o);
    EXPECT_LT(max_edge_jump(m, s, 97), 1e-6f);
  }
}

TEST(Colors, DeterministicWhateverTheThreadCount) {
  MeshData d = grid(12, false);
  Mesh m = build_mesh(d.input());
  std::mt19937 rng(5);
  Image image = noise_image(64, 64, 4, rng, ColorSpace::SRGB);
  for (Method method : {Method::Point, Method::Area, Method::Fit}) {
    SampleOptions o;
    o.method = method;
    o.threads = 1;
    MeshColors a = sample(m, &image, 1, o);
    o.threads = 3;
    MeshColors b = sample(m, &image, 1, o);
    ASSERT_EQ(a.colors.size(), b.colors.size());
    EXPECT_EQ(0, std::memcmp(a.colors.data(), b.colors.data(), a.colors.size() * sizeof(float)));
  }
}

TEST(Mip, SampleCountsAndFilter) {
  MeshData d = grid(3, false);
  Mesh m = build_mesh(d.input());
  std::vector<uint8_t> r(m.face_count());
  for (size_t f = 0; f < r.size(); ++f) r[f] = uint8_t(2 + f % 2);  // S = 4 and 8
  MeshColors c = allocate_colors(m, r.data(), size_t(1) << 30);
  fill_random(c, 9);
  for (int level = 0; level <= 5; ++level) {
    MeshColors ml = mip_level(m, c, level);
    size_t expected = m.vertex_count;
    for (size_t e = 0; e < m.edge_count(); ++e) expected += (1u << std::max(int(c.edge_r[e]) - level, 0)) - 1;
    for (size_t f = 0; f < m.face_count(); ++f) expected += interior_count(3, 1u << std::max(int(r[f]) - level, 0));
    EXPECT_EQ(ml.sample_count(), expected) << level;
    EXPECT_LT(max_edge_jump(m, ml, 33), 1e-6f) << level;
  }
  // The filter, on one level step: edge samples (1/4, 1/2, 1/4) along the edge; interior samples
  // 1/4 centre + 1/8 of six neighbours; vertices 2/(n+2) + 1/(n+2) per edge neighbour.
  MeshColors m1 = mip_level(m, c, 1);
  for (size_t e = 0; e < m.edge_count(); ++e) {
    const uint32_t Se = 1u << c.edge_r[e];
    if (Se < 4) continue;
    const float* fine = &c.colors[4 * (c.edge_base() + c.edge_first[e])];
    const float* coarse = &m1.colors[4 * (m1.edge_base() + m1.edge_first[e])];
    EXPECT_NEAR(coarse[0], 0.25f * fine[0] + 0.5f * fine[4] + 0.25f * fine[8], 1e-6f);
  }
  for (size_t f = 0; f < m.face_count(); ++f) {
    if (r[f] != 3) continue;  // S = 8 -> 4: coarse interior (1,1) sits at fine (2,2)
    auto fine = [&](uint32_t i, uint32_t j) {
      SampleRef ref = sample_ref(m, c, f, i, j);
      float v = 0;
      for (int k = 0; k < ref.count; ++k) v += ref.weight[k] * c.colors[4 * ref.index[k]];
      return v;
    };
    const float want = 0.25f * fine(2, 2) + 0.125f * (fine(3, 2) + fine(1, 2) + fine(2, 3) + fine(2, 1) + fine(3, 1) + fine(1, 3));
    EXPECT_NEAR(m1.colors[4 * (m1.face_base() + m1.face_first[f])], want, 1e-6f);
  }
  // Constant colors stay constant at every level (the weights sum to one), past vertex colors too.
  std::fill(c.colors.begin(), c.colors.end(), 0.25f);
  MeshColors deep = mip_level(m, c, 7);
  for (float v : deep.colors) EXPECT_NEAR(v, 0.25f, 1e-6f);
  EXPECT_THROW(mip_level(m, c, -1), Error);
}

TEST(Mip, PastVertexColorsKeepsSmoothing) {
  MeshData d = grid(4, false);
  Mesh m = build_mesh(d.input());
  std::vector<uint8_t> r(m.face_count(), 1);
  MeshColors c = allocate_colors(m, r.data(), size_t(1) << 30);
  fill_random(c, 4);
  auto spread = [](const MeshColors& x) {
    float lo = 1e9f, hi = -1e9f;
    for (size_t v = 0; v < x.vertex_count; ++v) lo = std::min(lo, x.colors[4 * v]), hi = std::max(hi, x.colors[4 * v]);
    return hi - lo;
  };
  float previous = spread(mip_level(m, c, 1));
  for (int level = 2; level <= 6; ++level) {
    const float now = spread(mip_level(m, c, level));
    EXPECT_LE(now, previous + 1e-7f);
    previous = now;
  }
  EXPECT_LT(previous, spread(c));
}

TEST(Colors, RejectsBadRequests) {
  MeshData d = grid(2, false);
  Mesh m = build_mesh(d.input());
  std::vector<uint8_t> r(m.face_count(), 11);
  EXPECT_THROW(allocate_colors(m, r.data(), size_t(1) << 30), Error);
  std::fill(r.begin(), r.end(), 10);
  EXPECT_THROW(allocate_colors(m, r.data(), size_t(1) << 20), ResourceError);
  Image image = affine_image(4, 4);
  SampleOptions o;
  o.policy = Policy::Fixed;
  o.fixed_r = 10;
  o.max_bytes = size_t(1) << 20;
  EXPECT_THROW(sample(m, &image, 1, o), ResourceError);
  o.fixed_r = 2;
  o.max_r = 12;
  EXPECT_THROW(sample(m, &image, 1, o), Error);
  o.max_r = 8;
  EXPECT_THROW(sample(m, &image, 0, o), Error);
  d.images.assign(m.face_count(), 1);
  Mesh m2 = build_mesh(d.input());
  EXPECT_THROW(sample(m2, &image, 1, o), Error);
}

TEST(Colors, ProgressAndCancel) {
  MeshData d = grid(8, false);
  Mesh m = build_mesh(d.input());
  Image image = affine_image(32, 32);
  SampleOptions o;
  std::vector<double> seen;
  o.progress = [&](double f) {
    seen.push_back(f);
    return true;
  };
  sample(m, &image, 1, o);
  ASSERT_FALSE(seen.empty());
  EXPECT_TRUE(std::is_sorted(seen.begin(), seen.end()));
  EXPECT_DOUBLE_EQ(seen.back(), 1.0);
  o.progress = [](double) { return false; };
  EXPECT_THROW(sample(m, &image, 1, o), Cancelled);
  o.progress = [](double) -> bool { throw std::runtime_error("boom"); };
  EXPECT_THROW(sample(m, &image, 1, o), std::runtime_error);
}
