#pragma once

#include <algorithm>
#include <cmath>
#include <utility>

#include "srgb.h"

namespace meshcolors {

template <class Visit>
uint64_t for_each_covered_texel(const Mesh& mesh, size_t f, const Image& image, const Visit& visit,
                                uint64_t exact_limit, uint64_t samples) {
  const uint32_t size = mesh.face_size(f);
  const double W = image.width, H = image.height;
  glm::dvec2 c[4];
  double lo_x = INFINITY, lo_y = INFINITY, hi_x = -INFINITY, hi_y = -INFINITY;
  for (uint32_t k = 0; k < size; ++k) {
    const float* t = mesh.uv(mesh.corner(f, k));
    c[k] = glm::dvec2(double(t[0]) * W, (1.0 - double(t[1])) * H);
    lo_x = std::min(lo_x, c[k].x), hi_x = std::max(hi_x, c[k].x);
    lo_y = std::min(lo_y, c[k].y), hi_y = std::max(hi_y, c[k].y);
  }
  const double x0 = std::ceil(lo_x - 0.5), x1 = std::floor(hi_x - 0.5);
  const double y0 = std::ceil(lo_y - 0.5), y1 = std::floor(hi_y - 0.5);
  if (!(std::max({std::abs(lo_x), std::abs(hi_x), std::abs(lo_y), std::abs(hi_y)}) < 4503599627370496.0)) return 0;
  if (x1 < x0 || y1 < y0) return 1;
  const double box = (x1 - x0 + 1) * (y1 - y0 + 1);
  const double stride =
      box <= double(exact_limit) ? 1.0 : std::ceil(std::sqrt(box / double(std::max<uint64_t>(samples, 1))));
  // First multiple of the stride at or above v (the grid is anchored at 0, so a quad's two
  // triangles visit the same grid).
  auto grid = [stride](double v) { return stride == 1.0 ? v : std::ceil(v / stride) * stride; };
  auto cross = [](glm::dvec2 a, glm::dvec2 b) { return a.x * b.y - a.y * b.x; };
  // Triangle (a, b, d) of the footprint; `to_face` maps its barycentrics to face coordinates.
  auto raster = [&](glm::dvec2 a, glm::dvec2 b, glm::dvec2 d, bool skip_first_edge, auto&& to_face) {
    const double den = cross(b - a, d - a);
    if (den == 0) return;
    double tlo_x = std::min({a.x, b.x, d.x}), thi_x = std::max({a.x, b.x, d.x});
    double tlo_y = std::min({a.y, b.y, d.y}), thi_y = std::max({a.y, b.y, d.y});
    // Per row, only the span where the row crosses the triangle (the three barycentrics are
    // linear in x), widened by a margin far above their rounding, so the exact test below sees
    // the same centres as a walk over the whole bounding box would, at a cost of rows + span
    // instead of the box (slivers along a diagonal).
    const double s1 = (d.y - a.y) / den, s2 = -(b.y - a.y) / den, s0 = -(s1 + s2);  // d/dx of b1, b2, b0
    const double margin = 2.0 + 1e-7 * (thi_x - tlo_x);
    const double x_first = grid(std::ceil(tlo_x - 0.5)), x_last = std::floor(thi_x - 0.5);
    for (double py = grid(std::ceil(tlo_y - 0.5)); py <= std::floor(thi_y - 0.5); py += stride) {
      const glm::dvec2 q(x_first + 0.5, py + 0.5);
      const double f1 = cross(q - a, d - a) / den, f2 = cross(b - a, q - a) / den, f0 = 1 - f1 - f2;
      double lo = x_first, hi = x_last;
      bool empty = false;
      for (const auto& [f, slope] : {std::pair<double, double>{f0, s0}, {f1, s1}, {f2, s2}}) {
        if (slope > 0) lo = std::max(lo, x_first - f / slope - margin);
        else if (slope < 0) hi = std::min(hi, x_first - f / slope + margin);
        else if (f < -1e-9) empty = true;
      }
      if (empty || !(lo <= hi)) continue;
      const double start = lo <= x_first ? x_first : grid(std::ceil(lo));
      for (double px = start; px <= hi; px += stride) {
        const glm::dvec2 p(px + 0.5, py + 0.5);
        const double b1 = cross(p - a, d - a) / den, b2 = cross(b - a, p - a) / den;
        if (b1 < 0 || b2 < 0 || b1 + b2 > 1) continue;
        if (skip_first_edge && b2 == 0) continue;
        double x, y;
        to_face(b1, b2, &x, &y);
        // Every wrap mode keeps an index inside the image (wrap_texel is a call: 2 per texel).
        const int64_t ix = int64_t(px), iy = int64_t(py);
        const int tx = ix >= 0 && ix < image.width ? int(ix) : wrap_texel(ix, image.width, image.wrap_u);
        const int ty = iy >= 0 && iy < image.height ? int(iy) : wrap_texel(iy, image.height, image.wrap_v);
        if (tx >= 0 && ty >= 0) visit(tx, ty, x, y);  // Clip: no texel outside the image
      }
    }
  };
  if (size == 3) {
    raster(c[0], c[1], c[2], false, [](double b1, double b2, double* x, double* y) { *x = b1, *y = b2; });
    return uint64_t(stride);
  }
  // Quads: two triangles for coverage, then Newton on the bilinear map for (u, v).
  auto refine = [&](double gx, double gy, glm::dvec2 target, double* x, double* y) {
    double u = gx, v = gy;
    for (int it = 0; it < 6; ++it) {
      const glm::dvec2 q = (1 - u) * (1 - v) * c[0] + u * (1 - v) * c[1] + u * v * c[2] + (1 - u) * v * c[3];
      const glm::dvec2 du = (1 - v) * (c[1] - c[0]) + v * (c[2] - c[3]);
      const glm::dvec2 dv = (1 - u) * (c[3] - c[0]) + u * (c[2] - c[1]);
      const double det = cross(du, dv);
      if (!(std::abs(det) > 0)) break;
      const glm::dvec2 r = target - q;
      u += cross(r, dv) / det;
      v += cross(du, r) / det;
    }
    const bool ok = std::isfinite(u) && std::isfinite(v) && u > -1e-3 && u < 1 + 1e-3 && v > -1e-3 && v < 1 + 1e-3;
    *x = ok ? std::clamp(u, 0.0, 1.0) : gx;
    *y = ok ? std::clamp(v, 0.0, 1.0) : gy;
  };
  raster(c[0], c[1], c[2], false, [&](double b1, double b2, double* x, double* y) {
    const glm::dvec2 t = (1 - b1 - b2) * c[0] + b1 * c[1] + b2 * c[2];
    refine(b1 + b2, b2, t, x, y);
  });
  raster(c[0], c[2], c[3], true, [&](double b1, double b2, double* x, double* y) {
    const glm::dvec2 t = (1 - b1 - b2) * c[0] + b1 * c[2] + b2 * c[3];
    refine(b1, b1 + b2, t, x, y);
  });
  return uint64_t(stride);
}

}  // namespace meshcolors
