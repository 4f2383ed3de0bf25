#include "quadrature.h"

#include <vector>

#include "parallel.h"

namespace meshcolors {

const std::vector<QuadPoint>& cell_rule(uint32_t size, int n, bool exact_quadratic) {
  // Rules are small and reused by every face: build each once (thread-safe static init).
  thread_local std::vector<std::vector<QuadPoint>> cache[4];
  auto& c = cache[(size == 3 ? 0 : 1) + (exact_quadratic ? 2 : 0)];
  if (size_t(n) >= c.size()) c.resize(size_t(n) + 1);
  if (c[size_t(n)].empty()) {
    const int m = std::max(n, 1);
    if (exact_quadratic) c[size_t(n)] = size == 3 ? triangle_cell_rule_degree2(m) : quad_cell_rule_degree3(m);
    else c[size_t(n)] = size == 3 ? triangle_cell_rule(m) : quad_cell_rule(m);
  }
  return c[size_t(n)];
}

std::vector<QuadPoint> triangle_cell_rule(int n) {
  // The centroid of each of the n^2 sub-triangles (exact for linear integrands). The samplers
  // integrate residuals (texture minus its lattice interpolation), which vanish for whatever
  // the lattice represents, so a higher-degree rule buys nothing but taps.
  std::vector<QuadPoint> rule;
  const float inv = 1.0f / n, w = 1.0f / (float(n) * n);
  for (int b = 0; b < n; ++b)
    for (int a = 0; a + b < n; ++a) {
      rule.push_back({(a + 1 / 3.0f) * inv, (b + 1 / 3.0f) * inv, w});
      if (a + b + 2 <= n) rule.push_back({(a + 2 / 3.0f) * inv, (b + 2 / 3.0f) * inv, w});
    }
  return rule;
}

std::vector<QuadPoint> quad_cell_rule(int n) {
  // The midpoint of each of the n^2 sub-cells.
  std::vector<QuadPoint> rule;
  const float inv = 1.0f / n, w = 1.0f / (float(n) * n);
  for (int b = 0; b < n; ++b)
    for (int a = 0; a < n; ++a) rule.push_back({(a + 0.5f) * inv, (b + 0.5f) * inv, w});
  return rule;
}

std::vector<QuadPoint> triangle_cell_rule_degree2(int n) {
  // (2/3, 1/6, 1/6) and its permutations on each sub-triangle, weight 1/3: exact for quadratics.
  std::vector<QuadPoint> rule;
  const float inv = 1.0f / n, w = 1.0f / (3.0f * n * n);
  const float bary[3][2] = {{1 / 6.0f, 1 / 6.0f}, {2 / 3.0f, 1 / 6.0f}, {1 / 6.0f, 2 / 3.0f}};
  for (int b = 0; b < n; ++b)
    for (int a = 0; a + b < n; ++a) {
      for (auto& p : bary) rule.push_back({(a + p[0]) * inv, (b + p[1]) * inv, w});
      if (a + b + 2 <= n)
        for (auto& p : bary) rule.push_back({(a + 1 - p[0]) * inv, (b + 1 - p[1]) * inv, w});
    }
  return rule;
}

std::vector<QuadPoint> quad_cell_rule_degree3(int n) {
  std::vector<QuadPoint> rule;
  const float g = 0.5f / std::sqrt(3.0f), inv = 1.0f / n, w = 1.0f / (4.0f * n * n);
  for (int b = 0; b < n; ++b)
    for (int a = 0; a < n; ++a)
      for (float dy : {-g, g})
        for (float dx : {-g, g}) rule.push_back({(a + 0.5f + dx) * inv, (b + 0.5f + dy) * inv, w});
  return rule;
}

std::vector<QuadPoint> quad_gauss_rule() {
  const float g = 0.5f / std::sqrt(3.0f);
  std::vector<QuadPoint> rule;
  for (float dy : {-g, g})
    for (float dx : {-g, g}) rule.push_back({0.5f + dx, 0.5f + dy, 0.25f});
  return rule;
}

double area_element(const Mesh& mesh, size_t f, double x, double y, Weighting weighting, const Image& image) {
  const uint32_t size = mesh.face_size(f);
  if (weighting == Weighting::Surface) {
    auto P = [&](uint32_t k) {
      const float* p = mesh.position(mesh.vertex(f, k));
      return glm::dvec3(p[0], p[1], p[2]);
    };
    glm::dvec3 du, dv;
    if (size == 3) du = P(1) - P(0), dv = P(2) - P(0);
    else du = (1 - y) * (P(1) - P(0)) + y * (P(2) - P(3)), dv = (1 - x) * (P(3) - P(0)) + x * (P(2) - P(1));
    return glm::length(glm::cross(du, dv));
  }
  auto T = [&](uint32_t k) {
    const float* t = mesh.uv(mesh.corner(f, k));
    return glm::dvec2(t[0], t[1]);
  };
  glm::dvec2 du, dv;
  if (size == 3) du = T(1) - T(0), dv = T(2) - T(0);
  else du = (1 - y) * (T(1) - T(0)) + y * (T(2) - T(3)), dv = (1 - x) * (T(3) - T(0)) + x * (T(2) - T(1));
  return std::abs(du.x * dv.y - du.y * dv.x) * double(image.width) * double(image.height);
}

double face_weight_scale(const Mesh& mesh, size_t f, const Image& image, Weighting weighting) {
  // The area element of a triangle is constant; a quad's is bilinear in (x, y): largest at a corner.
  double largest = 0;
  const int corners = mesh.face_size(f) == 3 ? 1 : 4;
  for (int k = 0; k < corners; ++k)
    largest = std::max(largest, area_element(mesh, f, k & 1, k >> 1, weighting, image));
  constexpr double limit = 18446744073709551616.0;  // 2^64
  if (!(largest > limit)) return 1.0;
  if (!std::isfinite(largest)) return std::ldexp(1.0, -960);
  return std::ldexp(1.0, 64 - std::ilogb(largest) - 1);
}

// A minimum over fixed chunks, taken in chunk order: every face's value is a positive power of
// two, so the result is the serial loop's whatever the threads. Serial, it was 35 M of the 105 M
// instructions sample()'s set-up ran on one thread on a quarter of bench/scale.py's 1M-triangle
// grid (callgrind, outside parallel_for).
double weight_scale(const Mesh& mesh, const Image* images, Weighting weighting, int threads) {
  constexpr size_t kGrain = 4096;
  const size_t F = mesh.face_count();
  std::vector<double> chunk((F + kGrain - 1) / kGrain, 1.0);
  parallel_for(F, kGrain, threads, [&](size_t begin, size_t end) {
    double scale = 1.0;
    for (size_t f = begin; f < end; ++f)
      scale = std::min(scale, face_weight_scale(mesh, f, images[mesh.face_image[f]], weighting));
    chunk[begin / kGrain] = scale;
  });
  double scale = 1.0;
  for (const double s : chunk) scale = std::min(scale, s);
  return scale;
}

double face_texel_extent(const Mesh& mesh, size_t f, const Image& image) {
  const uint32_t n = mesh.face_size(f);
  double longest = 0;
  for (uint32_t k = 0; k < n; ++k) {
    const float* a = mesh.uv(mesh.corner(f, k));
    const float* b = mesh.uv(mesh.corner(f, (k + 1) % n));
    const double dx = (double(b[0]) - a[0]) * image.width, dy = (double(b[1]) - a[1]) * image.height;
    longest = std::max(longest, std::sqrt(dx * dx + dy * dy));
  }
  return longest;
}

QuadratureRule face_rule(const Mesh& mesh, size_t f, uint32_t S, const Image& image, const SampleOptions& options,
                         bool exact_quadratic) {
  const double per_cell = face_texel_extent(mesh, f, image) / S * options.supersample;
  int n = 0;
  if (per_cell > 1) {
    double d = std::ceil(std::min(per_cell, 1e9));
    d = std::min(d, double(std::max(options.max_quadrature, 1)));
    d = std::min(d, std::max(1.0, std::floor(1024.0 / S)));
    n = int(d);
  }
  return {&cell_rule(mesh.face_size(f), n, exact_quadratic), n};
}

}  // namespace meshcolors
