// Small meshes and images built in code for the C++ tests.
#pragma once

#include <cmath>
#include <random>
#include <vector>

#include "meshcolors/meshcolors.h"
#include "meshcolors/texture.h"

namespace meshcolors::testing {

// Arrays a MeshInput points into, kept together.
struct MeshData {
  std::vector<float> positions, uvs;
  std::vector<uint32_t> sizes, corners;
  std::vector<int32_t> images;
  MeshInput input() const {
    MeshInput in;
    in.positions = positions.data();
    in.vertex_count = positions.size() / 3;
    in.face_sizes = sizes.data();
    in.face_count = sizes.size();
    in.corner_vertices = corners.data();
    in.corner_count = corners.size();
    in.corner_uvs = uvs.data();
    if (!images.empty()) in.face_image = images.data();
    return in;
  }
};

// Options for sampling every face at level r with `method` on `threads` threads (0: all cores).
inline SampleOptions fixed_options(Method method, int r, int threads) {
  SampleOptions o;
  o.method = method;
  o.policy = Policy::Fixed;
  o.fixed_r = r;
  o.threads = threads;
  return o;
}

// An n x n grid on the unit square in the plane z = 0, UV = (x, y), split into triangles (or
// kept as quads), with the diagonal direction alternating so vertices have mixed valence.
inline MeshData grid(int n, bool quads, float uv_scale = 1.0f, float uv_offset = 0.0f) {
  MeshData m;
  for (int y = 0; y <= n; ++y)
    for (int x = 0; x <= n; ++x) {
      m.positions.insert(m.positions.end(), {float(x) / n, float(y) / n, 0.0f});
    }
  auto id = [n](int x, int y) { return uint32_t(y * (n + 1) + x); };
  auto corner = [&](uint32_t v) {
    m.corners.push_back(v);
    m.uvs.push_back(uv_offset + uv_scale * m.positions[3 * v]);
    m.uvs.push_back(uv_offset + uv_scale * m.positions[3 * v + 1]);
  };
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) {
      const uint32_t a = id(x, y), b = id(x + 1, y), c = id(x + 1, y + 1), d = id(x, y + 1);
      if (quads) {
        m.sizes.push_back(4);
        for (uint32_t v : {a, b, c, d}) corner(v);
      } else if ((x + y) % 2) {
        m.sizes.insert(m.sizes.end(), {3, 3});
        for (uint32_t v : {a, b, c, a, c, d}) corner(v);
      } else {
        m.sizes.insert(m.sizes.end(), {3, 3});
        for (uint32_t v : {a, b, d, b, c, d}) corner(v);
      }
    }
  return m;
}

// A w x h image of uniform noise in [0, 1) from rng (so a caller that draws more from rng after
// it gets the same sequence as before).
inline Image noise_image(int w, int h, int channels, std::mt19937& rng, ColorSpace space) {
  std::vector<float> px(size_t(w) * h * channels);
  std::uniform_real_distribution<float> u(0, 1);
  for (float& v : px) v = u(rng);
  return make_image(px.data(), w, h, channels, 0, space, Wrap::Repeat);
}

// A level in [0, levels) per face of m, from rng.
inline std::vector<uint8_t> random_levels(const Mesh& m, int levels, std::mt19937& rng) {
  std::vector<uint8_t> r(m.face_count());
  for (auto& v : r) v = uint8_t(rng() % levels);
  return r;
}

// A float linear image whose value is affine in UV: rgb = (a + b u + c v) per channel.
inline Image affine_image(int w, int h) {
  std::vector<float> px(size_t(w) * h * 4);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const float u = (x + 0.5f) / w, v = 1.0f - (y + 0.5f) / h;
      float* p = &px[(size_t(y) * w + x) * 4];
      p[0] = 0.1f + 0.5f * u + 0.2f * v;
      p[1] = 0.8f - 0.3f * u + 0.1f * v;
      p[2] = 0.2f + 0.1f * u + 0.6f * v;
      p[3] = 1.0f;
    }
  return make_image(px.data(), w, h, 4, 0, ColorSpace::Linear, Wrap::Clamp);
}
inline void affine_value(double u, double v, float out[4]) {
  out[0] = float(0.1 + 0.5 * u + 0.2 * v);
  out[1] = float(0.8 - 0.3 * u + 0.1 * v);
  out[2] = float(0.2 + 0.1 * u + 0.6 * v);
  out[3] = 1.0f;
}

}  // namespace meshcolors::testing
