// Numerical stability under stress (issue 5): slivers, extreme coordinates and UVs, r up to 10,
// 1x1 and 16384x1 textures, saturated and HDR colors, badly conditioned fits, mixed and
// non-manifold meshes. Every case checks that the outputs are finite, inside the clamp range of
// the source (the union of the images' min_value..max_value), and, where the exact answer is
// known, within the documented bound of it. Sizes are small: the suite runs in a few seconds
// (Release) and stays bounded under ASan; a hang would trip ctest's timeout.
//
// Bounds used below (8-bit sRGB scale unless said otherwise):
//  - a constant source is reproduced by every method at every r: RMSE <= 1e-3;
//  - a source affine in UV over the faces is reproduced by point, area and fit: RMSE <= 0.05
//    (float rounding only; SPEC 4 / sample_area.cpp: exact for affine textures);
//  - shifting UVs by an integer (repeat wrap) or scaling 3D positions by 1e-8 .. 1e8 changes no
//    sample by more than 1e-5 (linear) for Texture weighting, 1e-4 for Surface weighting;
//  - the fit never does worse than the area colors it starts from in its own objective
//    (rmse_linear): fit <= area * 1.001 + 1e-3;
//  - colors inside the source range: area and fit (clamped) to 1e-5 of the range, point and
//    average (unclamped convex combinations summed in float) to 1e-4;
//  - mesh colors are continuous across every edge (manifold or not): <= 1e-5 linear;
//  - a packed float texture reproduces every lattice sample (<= 1e-5 relative to the range) and
//    has a seam error <= 1e-5 relative to the range, also on non-manifold meshes.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "lattice.h"
#include "test_helpers.h"

using namespace meshcolors;
using namespace meshcolors::testing;

namespace {

const Method kMethods[] = {Method::Point, Method::Area, Method::Fit, Method::Average};
const char* name(Method m) {
  switch (m) {
    case Method::Point: return "point";
    case Method::Area: return "area";
    case Method::Fit: return "fit";
    default: return "average";
  }
}

// One triangle (positions p, UVs uv: 9 and 6 floats).
MeshData triangle(std::vector<float> p, std::vector<float> uv) {
  MeshData m;
  m.positions = std::move(p);
  m.uvs = std::move(uv);
  m.sizes = {3};
  m.corners = {0, 1, 2};
  return m;
}

Image constant_image(int w, int h, float r, float g, float b, float a = 1.0f) {
  std::vector<float> px(size_t(w) * h * 4);
  for (size_t k = 0; k < px.size(); k += 4) px[k] = r, px[k + 1] = g, px[k + 2] = b, px[k + 3] = a;
  return make_image(px.data(), w, h, 4, 0, ColorSpace::Linear, Wrap::Repeat);
}

Image random_image(int w, int h, uint32_t seed, float scale = 1.0f, bool saturated = false, Wrap wrap = Wrap::Repeat) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  std::vector<float> px(size_t(w) * h * 4);
  for (size_t k = 0; k < px.size(); k += 4) {
    for (int c = 0; c < 3; ++c) {
      const float x = u(rng);
      px[k + c] = saturated ? (x < 0.5f ? 0.0f : 1.0f) : scale * x * x * x * x;  // HDR: heavy tail
    }
    px[k + 3] = 1.0f;
  }
  return make_image(px.data(), w, h, 4, 0, ColorSpace::Linear, wrap);
}

// Every color finite and inside the union of the images' ranges (tolerance relative to it).
// Vertices no face uses (`mesh` given) are skipped: their color is not defined by the source.
void expect_finite_in_range(const MeshColors& c, const std::vector<Image>& images, const std::string& what,
                            const Mesh* mesh = nullptr, float rel_tol = 1e-5f) {
  float lo[4], hi[4];
  for (int k = 0; k < 4; ++k) lo[k] = INFINITY, hi[k] = -INFINITY;
  for (const Image& im : images)
    for (int k = 0; k < 4; ++k) lo[k] = std::min(lo[k], im.min_value[k]), hi[k] = std::max(hi[k], im.max_value[k]);
  size_t bad = 0, out = 0;
  std::string first;
  for (size_t s = 0; s < c.sample_count(); ++s) {
    if (mesh && s < mesh->vertex_count && mesh->vertex_corner_first[s + 1] == mesh->vertex_corner_first[s]) continue;
    for (int k = 0; k < 4; ++k) {
      const float v = c.colors[4 * s + k];
      if (!std::isfinite(v)) ++bad;
      const float tol = rel_tol * std::max(1.0f, hi[k] - lo[k]);
      if (v < lo[k] - tol || v > hi[k] + tol) {
        if (!out++) first = "sample " + std::to_string(s) + " channel " + std::to_string(k) + " = " + std::to_string(v);
      }
    }
  }
  EXPECT_EQ(bad, 0u) << what << ": non-finite colors";
  EXPECT_EQ(out, 0u) << what << ": colors outside the source range, first " << first;
}

// Largest difference between the two sides of every edge (mesh colors, linear filter), at
// 2S + 1 points along each edge.
double edge_discontinuity(const Mesh& mesh, const MeshColors& c) {
  static const float tri[3][2] = {{0, 0}, {1, 0}, {0, 1}};
  static const float quad[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  auto corner = [&](size_t f, uint32_t k) { return mesh.face_size(f) == 3 ? tri[k] : quad[k]; };
  double worst = 0;
  for (size_t e = 0; e < mesh.edge_count(); ++e) {
    const uint32_t b = mesh.edge_side_first[e], n = mesh.edge_side_first[e + 1] - b;
    if (n < 2) continue;
    const uint32_t va = mesh.edge_vertices[2 * e];
    const int S = 2 << c.edge_r[e];
    std::vector<float> ref;
    for (uint32_t s = 0; s < n; ++s) {
      const uint32_t f = mesh.edge_sides[b + s] / 4, k = mesh.edge_sides[b + s] % 4, n_c = mesh.face_size(f);
      const bool forward = mesh.vertex(f, k) == va;
      std::vector<uint32_t> faces;
      std::vector<float> coords;
      for (int i = 0; i <= S; ++i) {
        const float t = forward ? float(i) / S : 1.0f - float(i) / S;
        const float* p = corner(f, k);
        const float* q = corner(f, (k + 1) % n_c);
        faces.push_back(uint32_t(f));
        coords.push_back(p[0] + t * (q[0] - p[0]));
        coords.push_back(p[1] + t * (q[1] - p[1]));
      }
      std::vector<float> out(faces.size() * 4);
      evaluate(mesh, c, faces.data(), coords.data(), faces.size(), Filter::Linear, out.data(), 1);
      if (s == 0)
        ref = out;
      else
        for (size_t k2 = 0; k2 < out.size(); ++k2) worst = std::max(worst, double(std::fabs(out[k2] - ref[k2])));
    }
  }
  return worst;
}

// Packs (float, no 8-bit adjustment unless asked) and checks the reference sampler reproduces
// every level-0 lattice sample and the float seam error at every level, both relative to `range`.
void check_pack(const Mesh& mesh, const MeshColors& colors, double range, const std::string& what,
                bool adjust_8bit = false) {
  TextureOptions o;
  o.adjust_8bit = adjust_8bit;
  o.threads = 2;
  const MeshColorTexture t = pack_texture(mesh, colors, o);
  for (const TextureImage& im : t.levels)
    for (float v : im.texels) ASSERT_TRUE(std::isfinite(v)) << what;
  const std::vector<TextureImage> images = texture_images(t, TextureContainer::Chain);
  const MeshColors& c = t.level_colors[0];
  std::vector<uint32_t> faces;
  std::vector<float> coords;
  for (size_t f = 0; f < mesh.face_count(); ++f) {
    const uint32_t size = mesh.face_size(f), S = level_segments(c.face_r[f]);
    const uint32_t step = std::max<uint32_t>(1, S / 16);  // a sub-lattice at large r
    for (uint32_t j = 0; j <= S; j += step)
      for (uint32_t i = 0; i <= (size == 3 ? S - j : S); i += step) {
        faces.push_back(uint32_t(f));
        coords.push_back(float(i) / S);
        coords.push_back(float(j) / S);
      }
  }
  std::vector<float> got(faces.size() * 4), want(faces.size() * 4);
  sample_texture(mesh, t, images.data(), images.size(), TextureContainer::Chain, faces.data(), coords.data(), nullptr,
                 faces.size(), TextureFilter::Bilinear, got.data(), 2);
  evaluate(mesh, c, faces.data(), coords.data(), faces.size(), Filter::Linear, want.data(), 2);
  double worst = 0;
  for (size_t k = 0; k < got.size(); ++k) worst = std::max(worst, double(std::fabs(got[k] - want[k])));
  EXPECT_LE(worst, 1e-5 * range) << what << ": reference sampler vs mesh colors";
  for (int l = 0; l < t.level_count; ++l) {
    const double seam = texture_seam_error(mesh, t, images.data(), images.size(), TextureContainer::Chain, l, 2, 2);
    EXPECT_TRUE(std::isfinite(seam)) << what;
    EXPECT_LE(seam, 1e-5 * range) << what << ": seam error at level " << l;
  }
}

// Every method at the given levels: finite, in range, and (when max_rmse >= 0) error bounded.
void run_all(const MeshData& d, const std::vector<Image>& images, std::vector<int> levels, double max_rmse,
             const std::string& what, bool allow_degenerate = false, Weighting weighting = Weighting::Texture) {
  MeshInput in = d.input();
  in.allow_degenerate = allow_degenerate;
  const Mesh mesh = build_mesh(in);
  for (Method m : kMethods)
    for (int r : levels) {
      SampleOptions o = fixed_options(m, r, 2);
      o.weighting = weighting;
      SampleStats st;
      const MeshColors c = sample(mesh, images.data(), images.size(), o, &st);
      const std::string label = what + " " + name(m) + " r=" + std::to_string(r);
      // Area and fit are clamped into the range; point and average are convex combinations
      // summed in float (up to 2^20 quadrature points a face): 1e-4 of the range for rounding.
      const bool clamped = m == Method::Area || m == Method::Fit;
      expect_finite_in_range(c, images, label, &mesh, clamped ? 1e-5f : 1e-4f);
      EXPECT_LE(st.fit_iterations, o.fit_iterations) << label;
      const TextureError e = texture_error(mesh, images.data(), images.size(), c, 2);
      EXPECT_TRUE(std::isfinite(e.rmse) && std::isfinite(e.max_abs)) << label;
      if (max_rmse >= 0 && m != Method::Average) EXPECT_LE(e.rmse, max_rmse) << label;
      EXPECT_LE(edge_discontinuity(mesh, c), 1e-5) << label;
    }
}

// A float linear image affine in u only (any height): rgb = (0.1 + 0.8u, 0.9 - 0.7u, 0.5).
Image ramp_u(int w, int h, Wrap wrap = Wrap::Clamp) {
  std::vector<float> px(size_t(w) * h * 4);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const float u = (x + 0.5f) / w;
      float* p = &px[(size_t(y) * w + x) * 4];
      p[0] = 0.1f + 0.8f * u, p[1] = 0.9f - 0.7f * u, p[2] = 0.5f, p[3] = 1.0f;
    }
  return make_image(px.data(), w, h, 4, 0, ColorSpace::Linear, wrap);
}

}  // namespace

// Triangles with an angle down to 1e-6 rad, in 3D and in UV, alone and as a fan around one
// vertex (high valence): on an affine texture every method but the plain average stays exact.
TEST(Stress, Slivers) {
  const std::vector<Image> affine = {affine_image(64, 64)};
  for (double angle : {1e-2, 1e-4, 1e-6}) {
    const float t = float(std::tan(angle));
    // Inside the texture's covered texels: UV = 3D xy (an affine map), the sliver along x.
    MeshData d = triangle({0.05f, 0.5f, 0, 0.95f, 0.5f, 0, 0.95f, 0.5f + t, 0},
                          {0.05f, 0.5f, 0.95f, 0.5f, 0.95f, 0.5f + t});
    run_all(d, affine, {0, 3, 6}, 0.05, "sliver " + std::to_string(angle));
    run_all(d, affine, {0, 4}, 0.05, "sliver surface " + std::to_string(angle), false, Weighting::Surface);
  }
  // A fan of 64 slivers of 1e-6 rad plus one ordinary triangle closing it, all sharing vertex 0.
  MeshData fan;
  fan.positions = {0.5f, 0.5f, 0};
  const int n = 64;
  for (int k = 0; k <= n; ++k) {
    const double a = 1e-6 * k;
    fan.positions.insert(fan.positions.end(), {float(0.5 + 0.45 * std::cos(a)), float(0.5 + 0.45 * std::sin(a)), 0});
  }
  fan.positions.insert(fan.positions.end(), {0.5f, 0.95f, 0});
  for (int k = 0; k < n + 1; ++k) {
    fan.sizes.push_back(3);
    fan.corners.insert(fan.corners.end(), {0u, uint32_t(1 + k), uint32_t(2 + k)});
  }
  for (uint32_t v : fan.corners) fan.uvs.insert(fan.uvs.end(), {fan.positions[3 * v], fan.positions[3 * v + 1]});
  // Neighbouring sliver vertices may round to the same float: those faces are degenerate.
  run_all(fan, affine, {0, 2, 5}, 0.05, "sliver fan", true);
}

// 3D coordinates from 1e-8 to 1e8: texture weighting ignores the scale; surface weighting is
// scale invariant; both give the same colors as at scale 1.
TEST(Stress, CoordinateScales) {
  const std::vector<Image> img = {random_image(32, 32, 7)};
  const MeshData base = grid(3, false);
  for (Weighting w : {Weighting::Texture, Weighting::Surface})
    for (Method m : {Method::Area, Method::Fit, Method::Point}) {
      SampleOptions o = fixed_options(m, 3, 2);
      o.weighting = w;
      const Mesh m1 = build_mesh(base.input());
      const MeshColors ref = sample(m1, img.data(), 1, o);
      for (double s : {1e-8, 1e-4, 1e4, 1e8}) {
        MeshData d = base;
        for (float& p : d.positions) p = float(p * s);
        const Mesh ms = build_mesh(d.input());
        const MeshColors c = sample(ms, img.data(), 1, o);
        expect_finite_in_range(c, img, "scale");
        ASSERT_EQ(c.colors.size(), ref.colors.size());
        double worst = 0;
        for (size_t k = 0; k < c.colors.size(); ++k) worst = std::max(worst, double(std::fabs(c.colors[k] - ref.colors[k])));
        EXPECT_LE(worst, w == Weighting::Texture ? 1e-5 : 1e-4) << name(m) << " scale " << s;
      }
    }
  // One mesh spanning 1e-8 .. 1e8 at once (a fan whose triangles grow by 1e4 per step).
  MeshData fan;
  fan.positions = {0, 0, 0};
  for (int k = 0; k <= 4; ++k) {
    const double rad = std::pow(10.0, -8 + 4 * k), a = 0.3 * k;
    fan.positions.insert(fan.positions.end(), {float(rad * std::cos(a)), float(rad * std::sin(a)), 0});
  }
  for (uint32_t k = 0; k < 4; ++k) {
    fan.sizes.push_back(3);
    fan.corners.insert(fan.corners.end(), {0u, 1 + k, 2 + k});
  }
  const float uvs[6][2] = {{0.5f, 0.5f}, {0.9f, 0.5f}, {0.8f, 0.8f}, {0.5f, 0.9f}, {0.2f, 0.8f}, {0.1f, 0.5f}};
  for (uint32_t v : fan.corners) fan.uvs.insert(fan.uvs.end(), {uvs[v][0], uvs[v][1]});
  run_all(fan, {affine_image(32, 32)}, {0, 3}, 0.05, "1e-8..1e8 fan texture", true);
  run_all(fan, {affine_image(32, 32)}, {0, 3}, 0.05, "1e-8..1e8 fan surface", true, Weighting::Surface);
}

// UVs around 1e6 (float spacing 1/16) on a repeat texture give the same colors as at the origin;
// UVs near float limits (|uv| ~ 3e7, spacing 2; faces spanning millions of repeats) and tiny
// UV faces (1e-7 wide) stay finite, in range and bounded in time.
TEST(Stress, FarAndExtremeUVs) {
  const std::vector<Image> img = {random_image(16, 16, 3)};
  const MeshData near = grid(4, false, 1.0f, 0.0f);  // UVs multiples of 1/4: exact at 1e6 too
  for (float offset : {1e6f, -1e6f, 4e6f})
    for (Method m : kMethods) {
      const MeshData far = grid(4, false, 1.0f, offset);
      const SampleOptions o = fixed_options(m, 3, 2);
      const Mesh a = build_mesh(near.input()), b = build_mesh(far.input());
      const MeshColors ca = sample(a, img.data(), 1, o), cb = sample(b, img.data(), 1, o);
      double worst = 0;
      for (size_t k = 0; k < ca.colors.size(); ++k) worst = std::max(worst, double(std::fabs(ca.colors[k] - cb.colors[k])));
      EXPECT_LE(worst, 1e-5) << name(m) << " UV offset " << offset;
      const TextureError ea = texture_error(a, img.data(), 1, ca, 2), eb = texture_error(b, img.data(), 1, cb, 2);
      EXPECT_EQ(ea.texels, eb.texels) << name(m) << " UV offset " << offset;
      EXPECT_NEAR(ea.rmse, eb.rmse, 1e-3) << name(m) << " UV offset " << offset;
    }
  const auto t0 = std::chrono::steady_clock::now();
  // Huge faces near the float limit: millions of repeats per face.
  MeshData huge = triangle({0, 0, 0, 1, 0, 0, 0, 1, 0}, {-3e7f, 1e7f, 3e7f, 1e7f, 0.0f, 3e7f});
  run_all(huge, img, {0, 3}, -1, "UVs ~3e7");
  // The same on a 16384-wide image: offsets of ~5e11 texels from the face's texel frame (once
  // an out-of-range float-to-int conversion in fetch_bilinear, found by UBSan + fuzz_core).
  run_all(huge, {ramp_u(16384, 1, Wrap::Repeat)}, {0, 2}, -1, "UVs ~3e7 on 16384x1");
  // A face whose UV spans only 1e-7 (smaller than float spacing near 1 allows many samples).
  MeshData tiny = triangle({0, 0, 0, 1, 0, 0, 0, 1, 0}, {0.5f, 0.5f, 0.5f + 1e-7f, 0.5f, 0.5f, 0.5f + 1e-7f});
  run_all(tiny, img, {0, 5}, -1, "UV 1e-7 wide");
  // The same far out: 1e6 + a few ulps.
  MeshData tiny_far = triangle({0, 0, 0, 1, 0, 0, 0, 1, 0}, {1e6f, 1e6f, 1e6f + 0.0625f, 1e6f, 1e6f, 1e6f + 0.125f});
  run_all(tiny_far, img, {0, 5}, -1, "UV few ulps at 1e6");
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_LT(seconds, 60.0);  // bounded quadrature (2^20 points per face at most)
}

// r up to 10 on a tiny mesh (one triangle and one quad sharing an edge): exact on an affine
// texture, mips down to level 12 defined, packing at r = 10 reproduces the samples.
TEST(Stress, MaxLevel) {
  MeshData d;
  d.positions = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0, 2, 0.5f, 0};
  d.sizes = {4, 3};
  d.corners = {0, 1, 2, 3, 1, 4, 2};
  for (uint32_t v : d.corners) d.uvs.insert(d.uvs.end(), {0.05f + 0.4f * d.positions[3 * v], 0.05f + 0.9f * d.positions[3 * v + 1]});
  const std::vector<Image> img = {affine_image(64, 64)};
  const Mesh mesh = build_mesh(d.input());
  for (Method m : {Method::Point, Method::Area, Method::Fit}) {
    const MeshColors c = sample(mesh, img.data(), 1, fixed_options(m, kMaxLevel, 2));
    expect_finite_in_range(c, img, std::string("r=10 ") + name(m));
    const TextureError e = texture_error(mesh, img.data(), 1, c, 2);
    EXPECT_LE(e.rmse, 0.05) << name(m);
    EXPECT_LE(edge_discontinuity(mesh, c), 1e-5);
    if (m == Method::Area) {
      for (int l : {1, 5, 10, 12}) expect_finite_in_range(mip_level(mesh, c, l, 2), img, "mip " + std::to_string(l));
      check_pack(mesh, c, 1.0, "pack r=10");
    }
  }
  SampleOptions bad = fixed_options(Method::Area, kMaxLevel + 1, 2);
  EXPECT_THROW(sample(mesh, img.data(), 1, bad), Error);
}

// 1x1 and 16384x1 textures under every method and policy.
TEST(Stress, DegenerateTextureSizes) {
  const MeshData d = grid(2, false);
  const std::vector<Image> one = {constant_image(1, 1, 0.8f, 0.1f, 0.3f, 1.0f)};
  run_all(d, one, {0, 2, 5}, 1e-3, "1x1");
  const std::vector<Image> one_alpha = {constant_image(1, 1, 0.2f, 0.1f, 0.05f, 0.25f)};
  run_all(d, one_alpha, {0, 3}, 1e-3, "1x1 alpha");
  // 16384 x 1, affine in u: exact for point/area/fit (clamp wrap keeps it affine to the edges).
  const std::vector<Image> wide = {ramp_u(16384, 1)};
  MeshData g = grid(2, false);
  for (size_t k = 1; k < g.uvs.size(); k += 2) g.uvs[k] = 0.5f;  // collapse v: zero UV area
  run_all(d, wide, {0, 2}, 0.05, "16384x1");
  const Mesh mesh = build_mesh(d.input());
  for (Policy p : {Policy::Density, Policy::ErrorTarget})
    for (Method m : kMethods) {
      SampleOptions o = fixed_options(m, 0, 2);
      o.policy = p;
      o.target_rmse = 0.5;
      o.max_r = 5;
      const MeshColors c = sample(mesh, wide.data(), 1, o);
      expect_finite_in_range(c, wide, "16384x1 policy");
      for (uint8_t r : c.face_r) EXPECT_LE(int(r), o.max_r);
      if (m != Method::Average) EXPECT_LE(texture_error(mesh, wide.data(), 1, c, 2).rmse, 0.5);
    }
  // Faces of zero UV area on the strip are refused, or kept with allow_degenerate.
  EXPECT_THROW(build_mesh(g.input()), Error);
  run_all(g, wide, {0, 2}, -1, "16384x1 zero UV area", true);
}

// Saturated 0/1 sources and HDR float sources up to 1e4: clamped to the source range, the fit
// bounded, packing seam-free in float; the 8-bit adjustment bounded and reported.
TEST(Stress, SaturatedAndHdrColors) {
  const MeshData d = grid(3, false);
  const Mesh mesh = build_mesh(d.input());
  for (bool hdr : {false, true}) {
    const std::vector<Image> img = {random_image(32, 32, 11, hdr ? 1e4f : 1.0f, !hdr, Wrap::Clamp)};
    const double range = hdr ? 1e4 : 1.0;
    run_all(d, img, {0, 3, 5}, -1, hdr ? "HDR" : "saturated");
    for (Method m : kMethods) {
      SampleOptions o = fixed_options(m, 4, 2);
      o.policy = Policy::ErrorTarget;
      o.target_rmse = 1.0;
      const MeshColors c = sample(mesh, img.data(), 1, o);
      expect_finite_in_range(c, img, std::string(hdr ? "HDR" : "saturated") + " error target " + name(m));
      check_pack(mesh, c, range, hdr ? "HDR pack" : "saturated pack");
      TextureOptions to;
      to.adjust_8bit = true;
      to.threads = 2;
      const MeshColorTexture t = pack_texture(mesh, c, to);
      EXPECT_TRUE(std::isfinite(t.stats.max_adjustment));
      EXPECT_LE(t.stats.adjust_iterations, to.adjust_iterations);
      for (float v : t.level_colors[0].colors) ASSERT_TRUE(std::isfinite(v));
    }
  }
  // sRGB 8-bit sources at 0 and 255 exactly.
  std::vector<uint8_t> px(8 * 8 * 4);
  for (size_t k = 0; k < px.size(); ++k) px[k] = (k % 4 == 3) ? 255 : ((k / 4 + k / 32) % 2 ? 255 : 0);
  const std::vector<Image> u8 = {make_image_u8(px.data(), 8, 8, 4, 0, ColorSpace::SRGB, Wrap::Repeat)};
  run_all(d, u8, {0, 4}, -1, "u8 checker");
}

// The fit on badly conditioned meshes: neighbouring faces whose areas differ by 1e6 (in 3D and
// in UV), with both weightings: bounded iterations, finite, in range, and never worse than area
// in its own objective (texture weighting).
TEST(Stress, FitBadlyConditioned) {
  const std::vector<Image> img = {random_image(64, 64, 5)};
  MeshData d;
  const int n = 8;
  std::vector<double> xs = {0};
  for (int k = 0; k < n; ++k) xs.push_back(xs.back() + std::pow(10.0, k % 2 ? 3.0 : -3.0));
  for (double x : xs) d.positions.insert(d.positions.end(), {float(x / xs.back()), 0, 0, float(x / xs.back()), 1, 0});
  for (int k = 0; k < n; ++k) {
    const uint32_t a = 2 * k, b = 2 * k + 2, c = 2 * k + 3, e = 2 * k + 1;
    d.sizes.insert(d.sizes.end(), {3, 3});
    d.corners.insert(d.corners.end(), {a, b, c, a, c, e});
  }
  for (uint32_t v : d.corners) d.uvs.insert(d.uvs.end(), {d.positions[3 * v], d.positions[3 * v + 1]});
  for (Weighting w : {Weighting::Texture, Weighting::Surface}) {
    run_all(d, img, {0, 2, 5}, -1, w == Weighting::Texture ? "ill-conditioned" : "ill-conditioned surface", true, w);
    MeshInput in = d.input();
    in.allow_degenerate = true;
    const Mesh mesh = build_mesh(in);
    for (int r : {0, 2, 4, 6}) {
      SampleOptions oa = fixed_options(Method::Area, r, 2), of = fixed_options(Method::Fit, r, 2);
      oa.weighting = of.weighting = w;
      of.fit_iterations = 50;
      SampleStats st;
      const MeshColors ca = sample(mesh, img.data(), 1, oa), cf = sample(mesh, img.data(), 1, of, &st);
      EXPECT_LE(st.fit_iterations, 50);
      EXPECT_TRUE(std::isfinite(st.fit_residual));
      if (w == Weighting::Texture) {
        const double ea = texture_error(mesh, img.data(), 1, ca, 2).rmse_linear;
        const double ef = texture_error(mesh, img.data(), 1, cf, 2).rmse_linear;
        EXPECT_LE(ef, ea * 1.001 + 1e-3) << "r=" << r;
      }
      check_pack(mesh, cf, 1.0, "ill-conditioned pack r=" + std::to_string(r));
    }
  }
  // Cancel after the first progress report: the call throws Cancelled instead of running on.
  SampleOptions o = fixed_options(Method::Fit, 6, 2);
  o.progress = [](double f) { return f <= 0.0; };
  const MeshData g4 = grid(4, false);  // the Mesh keeps views of these arrays
  const Mesh mesh = build_mesh(g4.input());
  EXPECT_THROW(sample(mesh, img.data(), 1, o), Cancelled);
}

// Mixed and non-manifold meshes: triangles, quads and an n-gon; an edge shared by three
// triangles; a bowtie vertex (9: the pentagon's fan and a separate fan meet there only); an unused
// vertex; two images. Continuous mesh colors, and a packed
// texture without seams (a non-manifold edge must not be the shared diagonal of a pair: the
// diagonal filters bilinearly, the third face's block linearly).
TEST(Stress, MixedAndNonManifold) {
  MeshData d;
  d.positions = {0, 0, 0,  1, 0, 0,  0.5f, 1, 0,  0.5f, -1, 0,  0.5f, 0, 1,       // 0..4: fin of 3
                 2, 0, 0,  2, 1, 0,  1, 1, 0,                                      // 5..7: quad
                 3, 0, 0,  3, 1, 0,  2.5f, 1.5f, 0,                                // 8..10: pentagon
                 4, 0, 0,  4, 1, 0,  5, -1, 0,  5, 2, 0,                           // 11..14: bowtie at 9
                 9, 9, 9};                                                         // 15: unused
  const std::vector<std::vector<uint32_t>> faces = {{0, 1, 2}, {1, 0, 3}, {0, 1, 4}, {1, 5, 6, 7},
                                                    {5, 8, 9, 10, 6}, {9, 8, 11}, {9, 12, 14}, {12, 13, 14}};
  std::mt19937 rng(1);
  std::uniform_real_distribution<float> u(0.05f, 0.95f);
  for (size_t f = 0; f < faces.size(); ++f) {
    d.sizes.push_back(uint32_t(faces[f].size()));
    d.images.push_back(int32_t(f % 2));
    // Each face its own UV island (a regular polygon), so every edge is a UV seam.
    const float cx = 0.15f + 0.23f * (f % 4), cy = 0.25f + 0.5f * (f / 4);
    for (size_t k = 0; k < faces[f].size(); ++k) {
      d.corners.push_back(faces[f][k]);
      const double a = 2 * M_PI * k / faces[f].size();
      d.uvs.insert(d.uvs.end(), {cx + 0.1f * float(std::cos(a)), cy + 0.1f * float(std::sin(a))});
    }
  }
  (void)u;
  const std::vector<Image> img = {random_image(32, 32, 21), random_image(16, 48, 22, 1.0f, true)};
  const Mesh mesh = build_mesh(d.input());
  EXPECT_EQ(mesh.nonmanifold_edges, 1u);
  EXPECT_EQ(mesh.ngons_triangulated, 1u);
  run_all(d, img, {0, 1, 3, 5}, -1, "mixed");
  for (Method m : kMethods)
    for (Policy p : {Policy::Fixed, Policy::Density, Policy::ErrorTarget}) {
      SampleOptions o = fixed_options(m, 2, 2);
      o.policy = p;
      o.target_rmse = 4.0;
      const MeshColors c = sample(mesh, img.data(), img.size(), o);
      expect_finite_in_range(c, img, "mixed policy", &mesh);
      EXPECT_LE(edge_discontinuity(mesh, c), 1e-5) << name(m);
      check_pack(mesh, c, 1.0, std::string("mixed pack ") + name(m) + " policy " + std::to_string(int(p)));
    }
  // Every face of one uniform level with random colors: the texture reproduces it seam-free.
  for (int r : {0, 1, 2, 3, 4}) {
    std::vector<uint8_t> levels(mesh.face_count(), uint8_t(r));
    MeshColors c = allocate_colors(mesh, levels.data(), size_t(1) << 28);
    for (size_t k = 0; k < c.colors.size(); ++k) c.colors[k] = (k % 4 == 3) ? 1.0f : u(rng);
    check_pack(mesh, c, 1.0, "non-manifold random r=" + std::to_string(r));
  }
}

// Zero-area faces kept with allow_degenerate (in 3D, in UV, both), next to ordinary ones.
TEST(Stress, DegenerateFacesKept) {
  MeshData d = grid(2, false);
  // Collapse vertex 4 (the centre) onto vertex 1 in 3D and UV: face (1, 4, 3) has zero area.
  d.positions[3 * 4] = d.positions[3 * 1];
  d.positions[3 * 4 + 1] = d.positions[3 * 1 + 1];
  for (size_t c = 0; c < d.corners.size(); ++c)
    if (d.corners[c] == 4) d.uvs[2 * c] = d.positions[3 * 1], d.uvs[2 * c + 1] = d.positions[3 * 1 + 1];
  EXPECT_THROW(build_mesh(d.input()), Error);
  run_all(d, {affine_image(16, 16)}, {0, 3}, -1, "degenerate", true);
  run_all(d, {affine_image(16, 16)}, {0, 3}, -1, "degenerate surface", true, Weighting::Surface);
}
