// Tangent-space normal maps: decoded in the mesh's tangent frame into object-space codes.
#include <gtest/gtest.h>

#include <cmath>

#include <glm/glm.hpp>

#include "lattice.h"
#include "test_helpers.h"

using namespace meshcolors;
using namespace meshcolors::testing;

namespace {

// A tangent-space field (unit vectors): x vanishes on u = 0.5, where the frame mirrors.
glm::dvec3 field(double u, double v) {
  const double pi = 3.14159265358979323846;
  return glm::normalize(glm::dvec3(0.45 * std::sin(4 * pi * u) * std::cos(2 * pi * v),
                                   0.35 * std::cos(4 * pi * u) * std::sin(2 * pi * v), 1.0));
}

Image field_image(int size, bool flat = false) {
  std::vector<float> px(size_t(size) * size * 3);
  for (int y = 0; y < size; ++y)
    for (int x = 0; x < size; ++x) {
      const glm::dvec3 n = flat ? glm::dvec3(0, 0, 1) : field((x + 0.5) / size, 1.0 - (y + 0.5) / size);
      for (int c = 0; c < 3; ++c) px[(size_t(y) * size + x) * 3 + c] = float(0.5 * n[c] + 0.5);
    }
  Image im = make_image(px.data(), size, size, 3, 0, ColorSpace::Linear, Wrap::Clamp);
  return set_normal_map(im, NormalMap::Tangent);
}

// The grid of test_helpers with UVs inside the map's border, the right half mirrored in u
// (tangent reversed, bitangent sign -1), and a frame that turns from vertex to vertex: the
// tangent rotates in the plane, the normal tilts with x.
struct FramedGrid {
  MeshData data;
  std::vector<float> tangents, normals;
  Mesh mesh() const {
    MeshInput in = data.input();
    in.corner_tangents = tangents.data();
    in.corner_normals = normals.data();
    return build_mesh(in);
  }
};
FramedGrid framed_grid(int n, bool quads) {
  FramedGrid g{grid(n, quads), {}, {}};
  const size_t corners = g.data.corners.size();
  // Faces are n^2 quads or 2 n^2 triangles in grid order: a face's column from its first corner's
  // vertex is ambiguous on the mirror line, so the half is taken from the face's centroid.
  size_t c = 0;
  for (size_t f = 0; f < g.data.sizes.size(); ++f) {
    double cx = 0;
    for (uint32_t k = 0; k < g.data.sizes[f]; ++k) cx += g.data.positions[3 * g.data.corners[c + k]];
    const bool right = cx / g.data.sizes[f] > 0.5;
    for (uint32_t k = 0; k < g.data.sizes[f]; ++k, ++c) {
      const float* p = &g.data.positions[3 * g.data.corners[c]];
      const double x = p[0], y = p[1];
      g.data.uvs[2 * c] = float(0.1 + 0.8 * (right ? 1 - x : x));
      g.data.uvs[2 * c + 1] = float(0.1 + 0.8 * y);
      const double a = 0.6 * x + 0.4 * y;
      const double s = right ? -1 : 1;
      g.tangents.insert(g.tangents.end(), {float(s * std::cos(a)), float(s * std::sin(a)), 0.0f, float(s)});
      const glm::dvec3 nn = glm::normalize(glm::dvec3(0.5 * (x - 0.5), 0.0, 1.0));
      g.normals.insert(g.normals.end(), {float(nn.x), float(nn.y), float(nn.z)});
    }
  }
  EXPECT_EQ(c, corners);
  return g;
}

// Cycles' decode of the analytic field at face coordinates (x, y), in double.
glm::dvec3 expected(const Mesh& m, size_t f, double x, double y, bool flat = false) {
  const uint32_t size = m.face_size(f);
  double w[4];
  if (size == 3) w[0] = 1 - x - y, w[1] = x, w[2] = y, w[3] = 0;
  else w[0] = (1 - x) * (1 - y), w[1] = x * (1 - y), w[2] = x * y, w[3] = (1 - x) * y;
  glm::dvec3 T(0), N(0);
  glm::dvec2 uv(0);
  double s = 0;
  for (uint32_t k = 0; k < size; ++k) {
    const uint32_t c = m.corner(f, k);
    const float *t = m.corner_tangents + 4 * c, *n = m.corner_normals + 3 * c, *u = m.uv(c);
    T += w[k] * glm::dvec3(t[0], t[1], t[2]);
    s += w[k] * t[3];
    N += w[k] * glm::dvec3(n[0], n[1], n[2]);
    uv += w[k] * glm::dvec2(u[0], u[1]);
  }
  const glm::dvec3 ts = flat ? glm::dvec3(0, 0, 1) : field(uv.x, uv.y);
  return glm::normalize(ts.x * T + ts.y * s * glm::cross(N, T) + ts.z * N);
}

// Largest code difference between the colors at every lattice point and the expected normal.
double lattice_error(const Mesh& m, const MeshColors& colors, bool flat = false) {
  double worst = 0;
  for (size_t f = 0; f < m.face_count(); ++f) {
    const uint32_t S = level_segments(colors.face_r[f]), size = m.face_size(f);
    for (uint32_t j = 0; j <= S; ++j)
      for (uint32_t i = 0; i <= (size == 3 ? S - j : S); ++i) {
        const uint32_t face = uint32_t(f);
        const float xy[2] = {float(i) / S, float(j) / S};
        float out[4];
        evaluate(m, colors, &face, xy, 1, Filter::Linear, out, 1);
        const glm::dvec3 e = expected(m, f, xy[0], xy[1], flat);
        for (int c = 0; c < 3; ++c) worst = std::max(worst, std::abs(out[c] - (0.5 * e[c] + 0.5)));
        EXPECT_FLOAT_EQ(out[3], 1.0f);
      }
  }
  return worst;
}

}  // namespace

TEST(NormalMap, PointSamplesAreTheDecodedField) {
  for (bool quads : {true, false}) {
    const Mesh m = framed_grid(8, quads).mesh();
    const Image im = field_image(256);
    const MeshColors colors = sample(m, &im, 1, fixed_options(Method::Point, 3, 0));
    // Bilinear filtering of the map is all that separates them (measured 6.7e-5 on the Python
    // test's mesh); a missing decode or sign is off by more than 0.1.
    EXPECT_LT(lattice_error(m, colors), 3e-4) << quads;
  }
}

TEST(NormalMap, FlatMapIsTheInterpolatedNormal) {
  const Mesh m = framed_grid(6, true).mesh();
  const Image flat = field_image(16, true);
  EXPECT_LT(lattice_error(m, sample(m, &flat, 1, fixed_options(Method::Point, 2, 0)), true), 1e-6);
}

TEST(NormalMap, FiltersDecodeAndMeasureInObjectSpace) {
  const Mesh m = framed_grid(8, false).mesh();
  const Image im = field_image(256);
  for (Method method : {Method::Area, Method::Fit}) {
    const MeshColors colors = sample(m, &im, 1, fixed_options(method, 3, 0));
    EXPECT_LT(lattice_error(m, colors), 2e-3);
    const TextureError e = texture_error(m, &im, 1, colors);
    EXPECT_GT(e.psnr, 60.0);
    EXPECT_GT(e.texels, 10000u);
  }
  // Coarser sampling measures worse: the error is the decoded one, not a constant.
  EXPECT_LT(texture_error(m, &im, 1, sample(m, &im, 1, fixed_options(Method::Area, 1, 0))).psnr,
            texture_error(m, &im, 1, sample(m, &im, 1, fixed_options(Method::Area, 3, 0))).psnr - 10);
}

TEST(NormalMap, ThreadCountDoesNotMatter) {
  const Mesh m = framed_grid(8, false).mesh();
  const Image im = field_image(64);
  for (Method method : {Method::Point, Method::Area, Method::Fit, Method::Average}) {
    const MeshColors a = sample(m, &im, 1, fixed_options(method, 3, 1)), b = sample(m, &im, 1, fixed_options(method, 3, 2));
    EXPECT_EQ(a.colors, b.colors);
  }
  SampleOptions o;
  o.policy = Policy::ErrorTarget;
  o.target_rmse = 1.0;
  std::vector<uint8_t> r1(m.face_count()), r2(m.face_count());
  o.threads = 1;
  choose_levels(m, &im, 1, o, r1.data());
  o.threads = 2;
  choose_levels(m, &im, 1, o, r2.data());
  EXPECT_EQ(r1, r2);
  EXPECT_GT(*std::max_element(r1.begin(), r1.end()), 0);  // the bumps need refinement somewhere
}

TEST(NormalMap, OrdinaryImagesIgnoreTheFrame) {
  const FramedGrid g = framed_grid(6, false);
  const Mesh framed = g.mesh(), plain = build_mesh(g.data.input());
  const Image im = affine_image(32, 32);
  for (Method method : {Method::Point, Method::Area, Method::Fit, Method::Average})
    EXPECT_EQ(sample(framed, &im, 1, fixed_options(method, 2, 0)).colors, sample(plain, &im, 1, fixed_options(method, 2, 0)).colors);
}

TEST(NormalMap, BadInputThrows) {
  const FramedGrid g = framed_grid(2, true);
  const Mesh plain = build_mesh(g.data.input());
  const Image im = field_image(8);
  EXPECT_THROW(sample(plain, &im, 1, fixed_options(Method::Point, 1, 0)), Error);
  std::vector<uint8_t> r(plain.face_count());
  EXPECT_THROW(choose_levels(plain, &im, 1, SampleOptions{}, r.data()), Error);
  const Mesh framed = g.mesh();
  const MeshColors colors = sample(framed, &im, 1, fixed_options(Method::Point, 1, 0));
  EXPECT_THROW(texture_error(plain, &im, 1, colors), Error);
  EXPECT_NO_THROW(texture_error(framed, &im, 1, colors));

  MeshInput in = g.data.input();
  in.corner_tangents = g.tangents.data();
  EXPECT_THROW(build_mesh(in), Error);  // tangents without normals
  std::vector<float> bad = g.normals;
  bad[7] = NAN;
  in.corner_normals = bad.data();
  EXPECT_THROW(build_mesh(in), Error);

  std::vector<float> px(4 * 4 * 3, 0.5f);
  Image srgb = make_image(px.data(), 4, 4, 3, 0, ColorSpace::SRGB, Wrap::Repeat);
  EXPECT_THROW(set_normal_map(srgb, NormalMap::Tangent), Error);
  EXPECT_NO_THROW(set_normal_map(srgb, NormalMap::None));
}
