// Internal: quadrature over a face's lattice cells, for the area and fit samplers (SPEC 4).
// Each lattice cell larger than a texel is cut into n x n sub-cells, about one per texel, each
// taking its centroid; smaller cells take their own centroid.
#pragma once

#include <algorithm>
#include <cmath>
#include <vector>

#include "lattice.h"
#include "texel_fetch.h"

namespace meshcolors {

struct QuadPoint {
  float s, t, w;  // position in the unit cell, weight (sums to 1 over the cell)
};

// Points of one cell for n subdivisions.
std::vector<QuadPoint> triangle_cell_rule(int n);
std::vector<QuadPoint> quad_cell_rule(int n);
// Degree-2 (triangles: 3 points per sub-triangle) and degree-3 (quads: 2x2 Gauss per sub-cell)
// rules on n x n sub-cells.
std::vector<QuadPoint> triangle_cell_rule_degree2(int n);
std::vector<QuadPoint> quad_cell_rule_degree3(int n);
// 2x2 Gauss points of the unit cell (exact for the bicubic integrands of a quad's mass matrix).
std::vector<QuadPoint> quad_gauss_rule();
// The rule for a face with `size` corners and n subdivisions (0 as 1), built once per thread
// and reused: a centroid per sub-cell, or, with exact_quadratic, 3 points per sub-triangle
// (degree 2) and 2x2 Gauss per quad sub-cell, for integrands that do not vanish on the lattice.
const std::vector<QuadPoint>& cell_rule(uint32_t size, int n, bool exact_quadratic);

// The rule for face f at S segments: cells no longer than 1/supersample texels take their
// centroid, larger cells are cut into n x n sub-cells (n about supersample x the cell's length
// in texels, at most max_quadrature, and at most 2^20 points per face, so absurd UVs stay
// bounded), each taking its centroid.
struct QuadratureRule {
  const std::vector<QuadPoint>* points;
  int subdivisions;  // 0 for the centroid rule
};
// exact_quadratic picks the degree-2 rule (plain hat averages: the average method and the
// error-target estimate); residual integrals use centroids.
QuadratureRule face_rule(const Mesh& mesh, size_t f, uint32_t S, const Image& image, const SampleOptions& options,
                         bool exact_quadratic);

// Area element dA / (dx dy) of face f at face coordinates (x, y) in the chosen measure: 3D
// surface, or texels of `image` (UV area x width x height). Constant on triangles.
double area_element(const Mesh& mesh, size_t f, double x, double y, Weighting weighting, const Image& image);

// The power of two every quadrature weight of a call is multiplied by: 1 unless the largest area
// element of any face passes 2^64 (UV extents of about 2^32 texels or more, 3D areas past 1e19),
// then small enough that weights and their sums stay far from float overflow (3.4e38). Ratios of
// weights, all that area and fit depend on, are unchanged (a power of two is exact). Computed on
// `threads` threads (SampleOptions::threads); the result does not depend on them (a minimum).
double weight_scale(const Mesh& mesh, const Image* images, Weighting weighting, int threads = 1);
// The same for face f alone (the error-target estimate works face by face).
double face_weight_scale(const Mesh& mesh, size_t f, const Image& image, Weighting weighting);

// Longest edge of face f in texels of `image`.
double face_texel_extent(const Mesh& mesh, size_t f, const Image& image);

// Calls visit(slot_indices[], phi[], count, weight, lx, ly, x, y) for every quadrature point of
// face f at S segments: the lattice slots (indices inside the face) whose hats are non-zero there,
// their values, the point's weight (area element in the chosen measure, never below a tiny
// positive floor so that faces of zero area still contribute; multiplied by `scale`, see
// weight_scale), its texel coordinates in `frame` and its face coordinates (triangle: b1, b2;
// quad: u, v; what a normal map's tangent frame is interpolated with).
template <class Visit>
void for_each_quadrature_point(const Mesh& mesh, size_t f, uint32_t S, const std::vector<QuadPoint>& rule,
                               Weighting weighting, const Image& image, const TexelFrame& frame,
                               const Visit& visit, double scale = 1.0) {
  const uint32_t size = mesh.face_size(f);
  auto T = [&](uint32_t k) {  // corner k in local texel coordinates
    const float* t = mesh.uv(mesh.corner(f, k));
    glm::vec2 l;
    frame.local(image, t[0], t[1], &l.x, &l.y);
    return l;
  };
  const double tiny = 1e-30;
  uint64_t slots[4];
  float phi[4];
  if (size == 3) {
    const glm::vec2 t0 = T(0), t1 = T(1) - t0, t2 = T(2) - t0;
    const float invS = 1.0f / float(S);
    const double cell_area = std::max(scale * area_element(mesh, f, 0, 0, weighting, image) / (2.0 * S * S), tiny);
    for (uint32_t j = 0; j < S; ++j)
      for (uint32_t i = 0; i + j < S; ++i) {
        for (int inverted = 0; inverted < 2; ++inverted) {
          if (inverted && i + j + 2 > S) continue;
          if (!inverted) {
            slots[0] = slot_index(3, S, i, j), slots[1] = slot_index(3, S, i + 1, j), slots[2] = slot_index(3, S, i, j + 1);
          } else {
            slots[0] = slot_index(3, S, i + 1, j + 1), slots[1] = slot_index(3, S, i, j + 1),
            slots[2] = slot_index(3, S, i + 1, j);
          }
          // Cell origin and axes in texels: points are origin + s * a + t * b.
          const float ci = inverted ? float(i + 1) : float(i), cj = inverted ? float(j + 1) : float(j);
          const float sign = inverted ? -invS : invS;
          const glm::vec2 origin = t0 + (ci * invS) * t1 + (cj * invS) * t2;
          const glm::vec2 a = sign * t1, b = sign * t2;
          for (const QuadPoint& q : rule) {
            const glm::vec2 p = origin + q.s * a + q.t * b;
            phi[0] = 1 - q.s - q.t, phi[1] = q.s, phi[2] = q.t;
            visit(slots, phi, 3, cell_area * q.w, p.x, p.y, ci * invS + sign * q.s, cj * invS + sign * q.t);
          }
        }
      }
    return;
  }
  const glm::vec2 u0 = T(0), u1 = T(1), u2 = T(2), u3 = T(3);
  const double inv = 1.0 / (double(S) * S);
  for (uint32_t j = 0; j < S; ++j)
    for (uint32_t i = 0; i < S; ++i) {
      slots[0] = slot_index(4, S, i, j), slots[1] = slot_index(4, S, i + 1, j);
      slots[2] = slot_index(4, S, i + 1, j + 1), slots[3] = slot_index(4, S, i, j + 1);
      for (const QuadPoint& q : rule) {
        const double x = (i + q.s) / double(S), y = (j + q.t) / double(S);
        const double J = scale * area_element(mesh, f, x, y, weighting, image);
        const float fx = float(x), fy = float(y);
        const glm::vec2 uv = (1 - fx) * (1 - fy) * u0 + fx * (1 - fy) * u1 + fx * fy * u2 + (1 - fx) * fy * u3;
        phi[0] = (1 - q.s) * (1 - q.t), phi[1] = q.s * (1 - q.t), phi[2] = q.s * q.t, phi[3] = (1 - q.s) * q.t;
        visit(slots, phi, 4, std::max(J * inv, tiny) * q.w, uv.x, uv.y, fx, fy);
      }
    }
}

}  // namespace meshcolors
