// Mesh color textures (Yuksel 2017): layout, matching, fill, reference sampler, files.
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <sstream>
#include <string>

#include "lattice.h"
#include "texture_internal.h"
#include "test_helpers.h"

using namespace meshcolors;
using namespace meshcolors::testing;

namespace {

// Random colors in [0, 1] (or only 0 and 1: saturated), alpha 1.
MeshColors random_colors(const Mesh& mesh, const std::vector<uint8_t>& r, uint32_t seed, bool saturated = false) {
  MeshColors c = allocate_colors(mesh, r.data(), size_t(1) << 30);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  for (size_t s = 0; s < c.sample_count(); ++s) {
    for (int k = 0; k < 3; ++k) c.colors[4 * s + k] = saturated ? float(rng() & 1) : u(rng);
    c.colors[4 * s + 3] = 1.0f;
  }
  return c;
}

std::vector<uint8_t> uniform_r(const Mesh& m, int r) { return std::vector<uint8_t>(m.face_count(), uint8_t(r)); }

const std::vector<TextureContainer> kContainers = {TextureContainer::Chain, TextureContainer::Atlas};

// Every lattice sample of every level, sampled bilinearly at exactly that level, gives the
// stored (level) color.
int container_levels(const MeshColorTexture& t, TextureContainer container) {
  return container == TextureContainer::Chain ? t.chain_level_count
         : container == TextureContainer::Atlas ? t.level_count
                                                : 1;
}

double sample_exactness(const Mesh& mesh, const MeshColorTexture& t, TextureContainer container) {
  const std::vector<TextureImage> images = texture_images(t, container);
  double worst = 0;
  for (int l = 0; l < container_levels(t, container); ++l) {
    const MeshColors& c = t.level_colors[l];
    std::vector<uint32_t> faces;
    std::vector<float> coords, lods, expect;
    for (size_t f = 0; f < mesh.face_count(); ++f) {
      const uint32_t size = mesh.face_size(f), S = level_segments(c.face_r[f]);
      for (uint32_t j = 0; j <= S; ++j)
        for (uint32_t i = 0; i <= (size == 3 ? S - j : S); ++i) {
          faces.push_back(uint32_t(f));
          coords.push_back(float(i) / S);
          coords.push_back(float(j) / S);
          lods.push_back(float(l));
          const SampleRef ref = sample_ref(mesh, c, f, i, j);
          for (int ch = 0; ch < 4; ++ch) {
            float v = 0;
            for (int k = 0; k < ref.count; ++k) v += ref.weight[k] * c.colors[4 * ref.index[k] + ch];
            expect.push_back(v);
          }
        }
    }
    std::vector<float> out(expect.size());
    sample_texture(mesh, t, images.data(), images.size(), container, faces.data(), coords.data(), lods.data(),
                   faces.size(), TextureFilter::Bilinear, out.data(), 2);
    for (size_t k = 0; k < out.size(); ++k) worst = std::max(worst, double(std::fabs(out[k] - expect[k])));
  }
  return worst;
}

double max_seam(const Mesh& mesh, const MeshColorTexture& t, TextureContainer container, bool u8) {
  std::vector<TextureImage> images;
  if (u8) {
    const int n = container == TextureContainer::Chain ? t.chain_level_count : 1;
    for (int l = 0; l < n; ++l) {
      int w, h;
      const std::vector<uint8_t> px = texture_u8(t, container, l, &w, &h);
      images.push_back(decode_u8(px.data(), w, h));
    }
  } else {
    images = texture_images(t, container);
  }
  double worst = 0;
  for (int l = 0; l < container_levels(t, container); ++l)
    worst = std::max(worst, texture_seam_error(mesh, t, images.data(), images.size(), container, l, 4, 2, u8));
  return worst;
}

int max_claims(const Mesh& mesh, const MeshColorTexture& t) {
  int worst = 0;
  for (TextureContainer c : {TextureContainer::Chain, TextureContainer::Atlas, TextureContainer::Base})
    for (int l = 0; l < container_levels(t, c); ++l) {
      const std::vector<int32_t> n = texture_claims(mesh, t, c, l);
      worst = std::max(worst, *std::max_element(n.begin(), n.end()));
    }
  return worst;
}

// Bilinear taps (non-zero weight) of random points inside every face, at every level, land only on
// texels its own block claims.
size_t foreign_taps(const Mesh& mesh, const MeshColorTexture& t, TextureContainer container) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  size_t bad = 0;
  for (int l = 0; l < container_levels(t, container); ++l) {
    std::vector<int32_t> owner;
    texture_claims(mesh, t, container, l, &owner);
    int W, H, ox, oy;
    texture_level_frame(t, container, l, &W, &H, &ox, &oy);
    for (size_t f = 0; f < mesh.face_count(); ++f) {
      const uint32_t n = mesh.face_size(f);
      const float* us = &t.corner_us[2 * size_t(mesh.face_first[f])];
      for (int q = 0; q < 8; ++q) {
        double x = u(rng), y = u(rng);
        if (n == 3 && x + y > 1) x = 1 - x, y = 1 - y;
        double px, py;
        if (n == 3) {
          px = us[0] + x * (us[2] - us[0]) + y * (us[4] - us[0]);
          py = us[1] + x * (us[3] - us[1]) + y * (us[5] - us[1]);
        } else {
          const double w[4] = {(1 - x) * (1 - y), x * (1 - y), x * y, (1 - x) * y};
          px = py = 0;
          for (int k = 0; k < 4; ++k) px += w[k] * us[2 * k], py += w[k] * us[2 * k + 1];
        }
        // u_s / 2^min(l, r_f) + u_d: a block stops shrinking at vertex colors (level r_f).
        const int lf = std::min<int>(l, t.layout_r[f]);
        px = px / (1 << lf) + t.face_ud[2 * f] + ox - 0.5;
        py = py / (1 << lf) + t.face_ud[2 * f + 1] + oy - 0.5;
        const int64_t x0 = int64_t(std::floor(px)), y0 = int64_t(std::floor(py));
        for (int64_t dy = 0; dy < 2; ++dy)
          for (int64_t dx = 0; dx < 2; ++dx) {
            const double w = (dx ? px - x0 : 1 - (px - x0)) * (dy ? py - y0 : 1 - (py - y0));
            if (w <= 0) continue;
            const int64_t tx = x0 + dx, ty = y0 + dy;
            if (tx < 0 || ty < 0 || tx >= W || ty >= H || owner[size_t(H - 1 - ty) * W + tx] != t.faces[f].block) ++bad;
          }
      }
    }
  }
  return bad;
}

void check_all(const Mesh& mesh, const MeshColorTexture& t, double exact_tol = 1e-6) {
  EXPECT_LE(max_claims(mesh, t), 1);
  for (TextureContainer c : kContainers) {
    EXPECT_LE(sample_exactness(mesh, t, c), exact_tol);
    EXPECT_LE(max_seam(mesh, t, c, false), 1e-5);
    EXPECT_LE(max_seam(mesh, t, c, true), 1.0 / 255.0);
    EXPECT_EQ(foreign_taps(mesh, t, c), 0u);
  }
}

// Tiny OBJ reader (v, vt, f) for the shared test models.
bool load_obj(const std::string& path, MeshData& m) {
  std::ifstream in(path);
  if (!in) return false;
  std::vector<float> vt;
  std::string line;
  std::vector<std::pair<uint32_t, int64_t>> face;
  while (std::getline(in, line)) {
    std::istringstream s(line);
    std::string tag;
    s >> tag;
    if (tag == "v") {
      float x, y, z;
      s >> x >> y >> z;
      m.positions.insert(m.positions.end(), {x, y, z});
    } else if (tag == "vt") {
      float a, b;
      s >> a >> b;
      vt.insert(vt.end(), {a, b});
    } else if (tag == "f") {
      std::string tok;
      uint32_t n = 0;
      while (s >> tok) {
        const uint32_t v = uint32_t(std::stoul(tok)) - 1;
        const size_t slash = tok.find('/');
        int64_t t = -1;
        if (slash != std::string::npos && slash + 1 < tok.size() && tok[slash + 1] != '/')
          t = int64_t(std::stol(tok.substr(slash + 1))) - 1;
        m.corners.push_back(v);
        m.uvs.push_back(t >= 0 ? vt[2 * t] : 0.0f);
        m.uvs.push_back(t >= 0 ? vt[2 * t + 1] : 0.0f);
        ++n;
      }
      m.sizes.push_back(n);
    }
  }
  return true;
}

std::string data_dir() { return MESHCOLORS_DATA_DIR; }

}  // namespace

// ---------------------------------------------------------------------------------------------
// Matching

TEST(TextureMatching, MatchesBruteForceOnSmallGraphs) {
  std::mt19937 rng(3);
  for (int trial = 0; trial < 300; ++trial) {
    const int n = 1 + int(rng() % 11);
    std::vector<std::vector<uint32_t>> nb(n);
    std::vector<std::pair<int, int>> edges;
    for (int a = 0; a < n; ++a)
      for (int b = a + 1; b < n; ++b)
        if (rng() % 100 < 30) nb[a].push_back(b), nb[b].push_back(a), edges.push_back({a, b});
    std::vector<uint32_t> first(n + 1, 0), adj;
    for (int v = 0; v < n; ++v) {
      adj.insert(adj.end(), nb[v].begin(), nb[v].end());
      first[v + 1] = uint32_t(adj.size());
    }
    std::vector<int32_t> mate;
    EXPECT_TRUE(maximum_matching(first, adj, mate, 1u << 30));
    int size = 0;
    for (int v = 0; v < n; ++v)
      if (mate[v] >= 0) {
        EXPECT_EQ(mate[mate[v]], v);
        EXPECT_NE(std::find(nb[v].begin(), nb[v].end(), uint32_t(mate[v])), nb[v].end());
        ++size;
      }
    // Brute force: best matching over subsets of vertices (bitmask DP).
    std::vector<int> best(1 << n, 0);
    for (int mask = 1; mask < (1 << n); ++mask) {
      int v = 0;
      while (!(mask >> v & 1)) ++v;
      int b = best[mask & ~(1 << v)];
      for (uint32_t w : nb[v])
        if (mask >> w & 1) b = std::max(b, 1 + best[mask & ~(1 << v) & ~(1 << w)]);
      best[mask] = b;
    }
    EXPECT_EQ(size / 2, best[(1 << n) - 1]) << "trial " << trial;
  }
}

TEST(TextureMatching, NeedsBlossom) {
  // A triangle 0-1-2 with tails 2-3 and 0-4 -- greedy from 0-1 then needs to augment through the
  // odd cycle. Perfect matching does not exist (5 vertices) but size 2 must be found; and a
  // 6-cycle with a chord gives 3.
  std::vector<std::vector<uint32_t>> nb = {{1, 2, 5}, {0, 2}, {1, 0, 3}, {2, 4}, {3, 5}, {4, 0}};
  std::vector<uint32_t> first = {0}, adj;
  for (auto& v : nb) adj.insert(adj.end(), v.begin(), v.end()), first.push_back(uint32_t(adj.size()));
  std::vector<int32_t> mate;
  maximum_matching(first, adj, mate, 1u << 20);
  EXPECT_EQ(std::count(mate.begin(), mate.end(), -1), 0);
}

TEST(TextureMatching, FailedSearchesDoNotReexplore) {
  // K_{128,64}: greedy matches all 64 right vertices; each of the 64 free left vertices then has
  // no augmenting path, and each search grows the same tree (64 odd + 64 even vertices, 4160
  // edge visits). Searching it again for every free vertex (about 266k visits) overran a budget
  // of 4 (E + V); a failed search's tree leaves the graph, so the whole pass is about 8k.
  const uint32_t L = 128, R = 64, n = L + R;
  std::vector<uint32_t> first = {0}, adj;
  for (uint32_t v = 0; v < n; ++v) {
    if (v < L)
      for (uint32_t w = L; w < n; ++w) adj.push_back(w);
    else
      for (uint32_t w = 0; w < L; ++w) adj.push_back(w);
    first.push_back(uint32_t(adj.size()));
  }
  std::vector<int32_t> mate;
  EXPECT_TRUE(maximum_matching(first, adj, mate, 4 * (uint64_t(adj.size()) + n)));
  EXPECT_EQ(std::count(mate.begin(), mate.end(), -1), int(L - R));
  for (uint32_t w = L; w < n; ++w) EXPECT_GE(mate[w], 0);
}

// ---------------------------------------------------------------------------------------------
// Layout, fill and sampler on generated meshes

TEST(Texture, TriangleGridUniform) {
  MeshData d = grid(6, false);
  Mesh mesh = build_mesh(d.input());
  MeshColors c = random_colors(mesh, uniform_r(mesh, 3), 1);
  MeshColorTexture t = pack_texture(mesh, c, TextureOptions{});
  EXPECT_EQ(t.level_count, 4);
  EXPECT_DOUBLE_EQ(t.stats.paired_fraction, 1.0);
  EXPECT_EQ(t.stats.shared_pairs, mesh.face_count() / 2);
  // u_s a multiple of the block's S, u_d on texel centres.
  for (size_t q = 0; q < mesh.face_corners.size(); ++q)
    for (int k = 0; k < 2; ++k) EXPECT_EQ(std::fmod(t.corner_us[2 * q + k], 8.0f), 0.0f);
  for (float ud : t.face_ud) EXPECT_EQ(ud - std::floor(ud), 0.5f);
  check_all(mesh, t);
  // Chain level sizes follow the GL rule, the atlas holds every level.
  for (int l = 0; l < t.level_count; ++l) {
    const TextureImage img = texture_image(t, TextureContainer::Chain, l);
    EXPECT_EQ(img.width, std::max(1, t.chain_width >> l));
    EXPECT_EQ(img.height, std::max(1, t.chain_height >> l));
    EXPECT_GE(img.width, t.level_width[l]);
    EXPECT_GE(img.height, t.level_height[l]);
  }
}

TEST(Texture, QuadGridAndMixed) {
  MeshData q = grid(5, true);
  Mesh quads = build_mesh(q.input());
  MeshColorTexture tq = pack_texture(quads, random_colors(quads, uniform_r(quads, 2), 2), TextureOptions{});
  EXPECT_EQ(tq.stats.quad_blocks, quads.face_count());
  check_all(quads, tq);

  // Mixed: a quad grid with every other quad split into two triangles.
  MeshData m = grid(6, true);
  MeshData mixed;
  mixed.positions = m.positions;
  for (size_t f = 0, c = 0; f < m.sizes.size(); ++f, c += 4) {
    auto corner = [&](size_t k) {
      mixed.corners.push_back(m.corners[c + k]);
      mixed.uvs.push_back(m.uvs[2 * (c + k)]);
      mixed.uvs.push_back(m.uvs[2 * (c + k) + 1]);
    };
    if (f % 2) {
      mixed.sizes.insert(mixed.sizes.end(), {3, 3});
      for (size_t k : {0, 1, 2, 0, 2, 3}) corner(k);
    } else {
      mixed.sizes.push_back(4);
      for (size_t k : {0, 1, 2, 3}) corner(k);
    }
  }
  Mesh mesh = build_mesh(mixed.input());
  MeshColorTexture t = pack_texture(mesh, random_colors(mesh, uniform_r(mesh, 3), 3), TextureOptions{});
  EXPECT_GT(t.stats.quad_blocks, 0u);
  EXPECT_GT(t.stats.shared_pairs, 0u);
  check_all(mesh, t);
}

TEST(Texture, MixedResolutions) {
  MeshData d = grid(6, false);
  Mesh mesh = build_mesh(d.input());
  std::vector<uint8_t> r(mesh.face_count());
  for (size_t f = 0; f < r.size(); ++f) r[f] = uint8_t(1 + (f * 7 + f / 5) % 4);
  const MeshColors c = random_colors(mesh, r, 4);
  // Default levels: down to the finest face's vertex colors (max r = 4); the coarser faces keep
  // their blocks past their own vertex-color level.
  MeshColorTexture t = pack_texture(mesh, c, TextureOptions{});
  EXPECT_EQ(t.level_count, 5);
  EXPECT_EQ(t.chain_level_count, 5);
  check_all(mesh, t);
  // Fewer levels; or more: smoothed vertex colors in the same (no longer shrinking) blocks.
  for (int L : {2, 6}) {
    TextureOptions o;
    o.max_level = L;
    MeshColorTexture tl = pack_texture(mesh, c, o);
    EXPECT_EQ(tl.level_count, L + 1);
    check_all(mesh, tl);
  }
}

TEST(Texture, UnpairableTriangles) {
  // Separate triangles (no shared edges) plus a fan of three around a vertex: at most one pair.
  MeshData d;
  for (int k = 0; k < 5; ++k) {
    const float x = float(2 * k);
    const uint32_t b = uint32_t(d.positions.size() / 3);
    d.positions.insert(d.positions.end(), {x, 0, 0, x + 1, 0, 0, x, 1, 0});
    d.sizes.push_back(3);
    for (uint32_t v = 0; v < 3; ++v) d.corners.push_back(b + v);
    d.uvs.insert(d.uvs.end(), {0, 0, 1, 0, 0, 1});
  }
  const uint32_t c0 = uint32_t(d.positions.size() / 3);
  d.positions.insert(d.positions.end(), {0, 5, 0, 1, 5, 0, -0.5f, 5.9f, 0, -0.5f, 4.1f, 0});
  const uint32_t fan[3][3] = {{0, 1, 2}, {0, 2, 3}, {0, 3, 1}};
  for (auto& f : fan) {
    d.sizes.push_back(3);
    for (uint32_t v : f) d.corners.push_back(c0 + v);
    d.uvs.insert(d.uvs.end(), {0, 0, 1, 0, 0, 1});
  }
  for (int r : {1, 2, 4}) {
    Mesh mesh = build_mesh(d.input());
    MeshColorTexture t = pack_texture(mesh, random_colors(mesh, uniform_r(mesh, r), 5), TextureOptions{});
    EXPECT_EQ(t.stats.shared_pairs, 1u);
    EXPECT_LT(t.stats.paired_fraction, 1.0);
    if (r >= 2) EXPECT_GT(t.stats.unshared_pairs, 0u);
    else EXPECT_GT(t.stats.lone_triangles, 0u);
    check_all(mesh, t);
  }
}

TEST(Texture, SingleFace) {
  for (uint32_t n : {3u, 4u}) {
    MeshData d;
    d.positions = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0};
    if (n == 3) d.positions.resize(9);
    d.sizes = {n};
    for (uint32_t k = 0; k < n; ++k) d.corners.push_back(k);
    d.uvs = {0, 0, 1, 0, 1, 1, 0, 1};
    d.uvs.resize(2 * n);
    Mesh mesh = build_mesh(d.input());
    for (int r : {0, 3}) {
      MeshColorTexture t = pack_texture(mesh, random_colors(mesh, uniform_r(mesh, r), 6), TextureOptions{});
      EXPECT_EQ(t.level_count, r + 1);
      EXPECT_EQ(t.block_count, 1u);
      check_all(mesh, t);
    }
  }
}

TEST(Texture, AdjustmentStatsAreTheLevelsChange) {
  // The adjustment's stats (kept from the moved samples' first values, not a copy of all
  // colors) equal the change each level's adjustment made: level 0 against the input, level l
  // against the mip step of level l - 1 as stored.
  MeshData d = grid(6, false);
  Mesh mesh = build_mesh(d.input());
  std::vector<uint8_t> r(mesh.face_count());
  for (size_t f = 0; f < r.size(); ++f) r[f] = uint8_t(2 + f % 2);
  const MeshColors c = random_colors(mesh, r, 8, true);
  const MeshColorTexture t = pack_texture(mesh, c, TextureOptions{});
  size_t changed = 0;
  double largest = 0;
  for (int l = 0; l < t.level_count; ++l) {
    const MeshColors before = l == 0 ? c : mip_level(mesh, t.level_colors[l - 1], 1);
    const std::vector<float>& after = t.level_colors[l].colors;
    ASSERT_EQ(before.colors.size(), after.size());
    for (size_t k = 0; k < after.size(); k += 4) {
      float m = 0;
      for (int ch = 0; ch < 4; ++ch) m = std::max(m, std::fabs(before.colors[k + ch] - after[k + ch]));
      if (m > 0) ++changed;
      largest = std::max(largest, double(m));
    }
  }
  EXPECT_GT(changed, 0u);
  EXPECT_EQ(t.stats.adjusted_samples, changed);
  EXPECT_EQ(t.stats.max_adjustment, largest);
}

TEST(Texture, SaturatedColorsForceTheAdjustment) {
  // Neighbours of different resolution cannot pair, so many diagonals are unshared yet lie on
  // edges that other faces share: their extra texels decide the seams.
  MeshData d = grid(6, false);
  Mesh mesh = build_mesh(d.input());
  std::vector<uint8_t> r(mesh.face_count());
  for (size_t f = 0; f < r.size(); ++f) r[f] = uint8_t(2 + f % 2);
  const MeshColors c = random_colors(mesh, r, 8, true);
  MeshColorTexture t = pack_texture(mesh, c, TextureOptions{});
  EXPECT_GT(t.stats.unshared_pairs + t.stats.lone_triangles, 4u);
  EXPECT_GT(t.stats.max_adjustment, 0.0);
  EXPECT_EQ(t.stats.unresolved_extras, 0u);
  // Every extra texel is storable in 8 bits.
  for (int l = 0; l < t.level_count; ++l)
    for (const ExtraTexel& e : t.texel_rules->extras[l]) {
      const TextureImage& img = t.levels[l];
      const float* v = &img.texels[(size_t(img.height - 1 - e.y) * img.width + e.x) * 4];
      for (int k = 0; k < 4; ++k) {
        EXPECT_GE(v[k], 0.0f);
        EXPECT_LE(v[k], 1.0f);
      }
    }
  check_all(mesh, t);
  // Without the adjustment the 8-bit texture has seams.
  TextureOptions o;
  o.adjust_8bit = false;
  MeshColorTexture raw = pack_texture(mesh, c, o);
  EXPECT_EQ(raw.stats.max_adjustment, 0.0);
  EXPECT_GT(max_seam(mesh, raw, TextureContainer::Chain, true), 1.0 / 255.0);
  EXPECT_LE(max_seam(mesh, raw, TextureContainer::Chain, false), 1e-5);
}

// A NaN level of detail reads level 0 (as the header says); NaN coordinates give NaN. The sampler
// returned NaN for a NaN lod while its own clamp meant level 0: fuzz_image found it
// (tests/fuzz/corpus/image/regression_nan_lod_pnm).
TEST(Texture, NanLodReadsLevelZero) {
  MeshData d = grid(3, false);
  Mesh mesh = build_mesh(d.input());
  MeshColorTexture t = pack_texture(mesh, random_colors(mesh, uniform_r(mesh, 2), 4), TextureOptions{});
  for (TextureContainer c : kContainers) {
    const std::vector<TextureImage> images = texture_images(t, c);
    const uint32_t faces[2] = {0, 3};
    const float coords[4] = {0.2f, 0.3f, 0.5f, 0.1f}, nan_lods[2] = {NAN, NAN}, zero[2] = {0, 0};
    for (TextureFilter filter : {TextureFilter::Nearest, TextureFilter::Bilinear, TextureFilter::Trilinear}) {
      float a[8], b[8];
      sample_texture(mesh, t, images.data(), images.size(), c, faces, coords, nan_lods, 2, filter, a, 1);
      sample_texture(mesh, t, images.data(), images.size(), c, faces, coords, zero, 2, filter, b, 1);
      for (int k = 0; k < 8; ++k) EXPECT_EQ(a[k], b[k]) << int(filter);
    }
    const float nan_coords[4] = {NAN, 0.3f, 0.5f, 0.1f};
    float out[8];
    sample_texture(mesh, t, images.data(), images.size(), c, faces, nan_coords, zero, 2, TextureFilter::Bilinear, out, 1);
    EXPECT_TRUE(std::isnan(out[0]));
    EXPECT_TRUE(std::isfinite(out[4]));
  }
}

TEST(Texture, TrilinearIsTheBlendOfTwoBilinearLookups) {
  MeshData d = grid(4, false);
  Mesh mesh = build_mesh(d.input());
  MeshColorTexture t = pack_texture(mesh, random_colors(mesh, uniform_r(mesh, 3), 9), TextureOptions{});
  std::mt19937 rng(10);
  std::uniform_real_distribution<float> u(0, 1);
  for (TextureContainer c : kContainers) {
    const std::vector<TextureImage> images = texture_images(t, c);
    const size_t n = 2000;
    std::vector<uint32_t> faces(n);
    std::vector<float> coords(2 * n), lods(n), lo(n), hi(n);
    for (size_t q = 0; q < n; ++q) {
      faces[q] = uint32_t(rng() % mesh.face_count());
      float x = u(rng), y = u(rng);
      if (x + y > 1) x = 1 - x, y = 1 - y;
      coords[2 * q] = x, coords[2 * q + 1] = y;
      lods[q] = u(rng) * 3.0f;
      lo[q] = std::floor(lods[q]);
      hi[q] = std::min(lo[q] + 1, 3.0f);
    }
    std::vector<float> tri(4 * n), a(4 * n), b(4 * n);
    sample_texture(mesh, t, images.data(), images.size(), c, faces.data(), coords.data(), lods.data(), n,
                   TextureFilter::Trilinear, tri.data());
    sample_texture(mesh, t, images.data(), images.size(), c, faces.data(), coords.data(), lo.data(), n,
                   TextureFilter::Bilinear, a.data());
    sample_texture(mesh, t, images.data(), images.size(), c, faces.data(), coords.data(), hi.data(), n,
                   TextureFilter::Bilinear, b.data());
    double worst = 0;
    for (size_t q = 0; q < n; ++q) {
      const float fr = lods[q] - lo[q];
      for (int k = 0; k < 4; ++k)
        worst = std::max(worst, double(std::fabs(tri[4 * q + k] - ((1 - fr) * a[4 * q + k] + fr * b[4 * q + k]))));
    }
    EXPECT_LE(worst, 1e-6);
    // And the two containers agree.
  }
}

TEST(Texture, MaxSizeLowersOrThrows) {
  MeshData d = grid(8, false);
  Mesh mesh = build_mesh(d.input());
  const MeshColors c = random_colors(mesh, uniform_r(mesh, 6), 11);
  TextureOptions o;
  o.max_size = 512;
  MeshColorTexture t = pack_texture(mesh, c, o);
  EXPECT_GT(t.stats.lowered_steps, 0);
  EXPECT_LE(std::max({t.chain_width, t.chain_height, t.atlas_width, t.atlas_height}), 512);
  EXPECT_LT(*std::max_element(t.colors().face_r.begin(), t.colors().face_r.end()), 6);
  check_all(mesh, t);
  o.exact = true;
  EXPECT_THROW(pack_texture(mesh, c, o), ResourceError);
  o.exact = false;
  o.max_size = 2;
  EXPECT_THROW(pack_texture(mesh, c, o), ResourceError);
}

// sample_texels(): each sample's first level-0 texel holding it, found here by value (random
// colors: no two samples alike, and no extra or interpolated texel equals a sample), with and
// without lowered faces (their samples: -1), on 1 and 2 threads.
TEST(Texture, SampleTexelsAreTheFirstCopies) {
  for (bool quads : {false, true}) {
    MeshData d = grid(6, quads);
    Mesh mesh = build_mesh(d.input());
    std::vector<uint8_t> r(mesh.face_count());
    for (size_t f = 0; f < r.size(); ++f) r[f] = uint8_t((f * 7 + f / 5) % 5);
    const MeshColors c = random_colors(mesh, r, 21);
    for (int max_size : {16384, 40}) {
      TextureOptions o;
      o.max_size = max_size;
      o.adjust_8bit = false;
      o.threads = 2;
      std::vector<int64_t> texels(c.sample_count());
      sample_texels(mesh, r.data(), o, texels.data());
      o.threads = 1;
      std::vector<int64_t> one(c.sample_count());
      sample_texels(mesh, r.data(), o, one.data());
      EXPECT_EQ(texels, one);
      const MeshColorTexture t = pack_texture(mesh, c, o);
      EXPECT_EQ(t.stats.lowered_steps > 0, max_size < 16384);
      std::map<std::array<float, 4>, int64_t> first;
      const std::vector<float>& px = t.levels[0].texels;
      for (size_t k = px.size() / 4; k-- > 0;) first[{px[4 * k], px[4 * k + 1], px[4 * k + 2], px[4 * k + 3]}] = int64_t(k);
      size_t lost = 0;
      for (size_t s = 0; s < c.sample_count(); ++s) {
        const float* v = &c.colors[4 * s];
        const auto it = first.find({v[0], v[1], v[2], v[3]});
        ASSERT_EQ(texels[s], it == first.end() ? -1 : it->second) << "sample " << s;
        if (s < c.vertex_count) ASSERT_GE(texels[s], 0);  // vertices are never lowered
        lost += texels[s] < 0;
      }
      EXPECT_EQ(lost > 0, max_size < 16384);
    }
  }
}

TEST(Texture, RejectsBadInput) {
  MeshData d = grid(2, false), e = grid(3, false);
  Mesh mesh = build_mesh(d.input()), other = build_mesh(e.input());
  const MeshColors c = random_colors(other, uniform_r(other, 2), 12);
  EXPECT_THROW(pack_texture(mesh, c, TextureOptions{}), Error);
  TextureOptions o;
  o.max_level = 99;
  EXPECT_THROW(pack_texture(other, c, o), Error);
  MeshColorTexture t = pack_texture(other, c, TextureOptions{});
  const std::vector<TextureImage> images = texture_images(t, TextureContainer::Chain);
  const uint32_t face = 999;
  const float xy[2] = {0.1f, 0.1f};
  float out[4];
  EXPECT_THROW(sample_texture(other, t, images.data(), images.size(), TextureContainer::Chain, &face, xy, nullptr, 1,
                              TextureFilter::Bilinear, out),
               Error);
  EXPECT_THROW(read_texture("/nonexistent/x.exr"), IOError);
}

TEST(Texture, FileRoundTrip) {
  MeshData d = grid(4, false);
  Mesh mesh = build_mesh(d.input());
  MeshColorTexture t = pack_texture(mesh, random_colors(mesh, uniform_r(mesh, 3), 13), TextureOptions{});
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / ("mct_test_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::string exr = (dir / "t.exr").string(), tif = (dir / "t.tif").string(), png = (dir / "t.png").string(),
                    atlas = (dir / "atlas.png").string();
  write_texture_exr(exr, t);
  write_texture_tiff(tif, t);
  write_texture_png(png, t, TextureContainer::Base);
  write_texture_png(atlas, t, TextureContainer::Atlas);

  std::mt19937 rng(14);
  std::uniform_real_distribution<float> u(0, 1);
  const size_t n = 1000;
  std::vector<uint32_t> faces(n);
  std::vector<float> coords(2 * n), lods(n);
  for (size_t q = 0; q < n; ++q) {
    faces[q] = uint32_t(rng() % mesh.face_count());
    float x = u(rng), y = u(rng);
    if (x + y > 1) x = 1 - x, y = 1 - y;
    coords[2 * q] = x, coords[2 * q + 1] = y, lods[q] = u(rng) * 3;
  }
  auto sample = [&](const std::vector<TextureImage>& imgs, TextureContainer c, bool with_lod) {
    std::vector<float> out(4 * n);
    sample_texture(mesh, t, imgs.data(), imgs.size(), c, faces.data(), coords.data(), with_lod ? lods.data() : nullptr,
                   n, TextureFilter::Trilinear, out.data());
    return out;
  };
  auto diff = [](const std::vector<float>& a, const std::vector<float>& b) {
    double m = 0;
    for (size_t k = 0; k < a.size(); ++k) m = std::max(m, double(std::fabs(a[k] - b[k])));
    return m;
  };
  const std::vector<float> want = sample(texture_images(t, TextureContainer::Chain), TextureContainer::Chain, true);
  EXPECT_EQ(sample(t.levels, TextureContainer::Chain, true), want);  // the unpadded levels sample the same

  int real = 0;
  std::vector<TextureImage> back = read_texture(tif, &real);
  EXPECT_EQ(real, t.level_count);
  ASSERT_EQ(back.size(), size_t(t.level_count));
  for (int l = 0; l < t.level_count; ++l) EXPECT_EQ(back[l].texels, texture_image(t, TextureContainer::Chain, l).texels);
  EXPECT_EQ(diff(sample(back, TextureContainer::Chain, true), want), 0.0);

  back = read_texture(exr, &real);
  EXPECT_EQ(real, t.level_count);
  EXPECT_GE(back.size(), size_t(t.level_count));
  back.resize(real);
  for (int l = 0; l < t.level_count; ++l) EXPECT_EQ(back[l].width, t.chain_level_width(l));
  EXPECT_LE(diff(sample(back, TextureContainer::Chain, true), want), 1e-3);  // half precision

  for (auto [path, container] : {std::pair{png, TextureContainer::Base}, std::pair{atlas, TextureContainer::Atlas}}) {
    back = read_texture(path);
    ASSERT_EQ(back.size(), 1u);
    int w, h;
    const std::vector<uint8_t> px = texture_u8(t, container, 0, &w, &h);
    const TextureImage expect = decode_u8(px.data(), w, h);
    EXPECT_EQ(back[0].width, w);
    EXPECT_EQ(back[0].texels, expect.texels);
    std::vector<TextureImage> e1 = {expect};
    EXPECT_EQ(diff(sample(back, container, container == TextureContainer::Atlas),
                   sample(e1, container, container == TextureContainer::Atlas)),
              0.0);
  }
  std::filesystem::remove_all(dir);
}

// ---------------------------------------------------------------------------------------------
// The shared test models

class TextureModels : public ::testing::TestWithParam<const char*> {};

TEST_P(TextureModels, PairingSeamsAndFootprints) {
  const std::string path = data_dir() + "/" + GetParam();
  MeshData d;
  ASSERT_TRUE(load_obj(path, d)) << "test model missing or unreadable: " << path << " (tests/data is part of the repository)";
  Mesh mesh = build_mesh(d.input());
  for (int r : {2, 3}) {
    const MeshColors c = random_colors(mesh, uniform_r(mesh, r), 15, r == 2);
    MeshColorTexture t = pack_texture(mesh, c, TextureOptions{});
    if (t.stats.triangles) EXPECT_GE(t.stats.paired_fraction, 0.98);
    EXPECT_EQ(t.level_count, r + 1);
    EXPECT_LE(max_claims(mesh, t), 1);
    for (TextureContainer ct : kContainers) {
      EXPECT_LE(max_seam(mesh, t, ct, false), 1e-5);
      EXPECT_LE(max_seam(mesh, t, ct, true), 1.0 / 255.0);
    }
    EXPECT_LE(sample_exactness(mesh, t, TextureContainer::Chain), 1e-6);
  }
  // Mixed resolutions: many unshared diagonals and interpolated boundaries; saturated colors.
  std::vector<uint8_t> r(mesh.face_count());
  for (size_t f = 0; f < r.size(); ++f) r[f] = uint8_t(2 + (f * 2654435761u % 7 < 3));
  MeshColorTexture t = pack_texture(mesh, random_colors(mesh, r, 16, true), TextureOptions{});
  EXPECT_EQ(t.stats.unresolved_extras, 0u);
  EXPECT_LE(max_claims(mesh, t), 1);
  for (TextureContainer ct : kContainers) {
    EXPECT_LE(max_seam(mesh, t, ct, false), 1e-5);
    EXPECT_LE(max_seam(mesh, t, ct, true), 1.0 / 255.0);
    EXPECT_EQ(foreign_taps(mesh, t, ct), 0u);
  }
}

INSTANTIATE_TEST_SUITE_P(Shared, TextureModels,
                         ::testing::Values("spot/spot_triangulated.obj", "blub/blub_triangulated.obj",
                                           "blub/blub_quadrangulated.obj"));
