// Mesh validation, n-gon triangulation and topology (edges, edge sides, vertex corners).
#include <algorithm>
#include <cmath>
#include <string>

#include "lattice.h"

namespace meshcolors {

namespace {

std::string at(const char* what, size_t index) { return std::string(what) + " " + std::to_string(index); }

// Twice the area of a polygon's fan (3D), in double.
double area3(const float* a, const float* b, const float* c) {
  glm::dvec3 p(a[0], a[1], a[2]), q(b[0], b[1], b[2]), r(c[0], c[1], c[2]);
  return glm::length(glm::cross(q - p, r - p));
}
double area2(const float* a, const float* b, const float* c) {
  return std::abs((double(b[0]) - a[0]) * (double(c[1]) - a[1]) -
                  (double(b[1]) - a[1]) * (double(c[0]) - a[0]));
}
double length2_3(const float* a, const float* b) {
  glm::dvec3 d(double(b[0]) - a[0], double(b[1]) - a[1], double(b[2]) - a[2]);
  return glm::dot(d, d);
}
double length2_2(const float* a, const float* b) {
  glm::dvec2 d(double(b[0]) - a[0], double(b[1]) - a[1]);
  return glm::dot(d, d);
}

// Triangulates polygon corners [first, first + n) (n >= 5) into n - 2 triangles, written as
// corner offsets (3 per triangle) into `out`, all in the polygon's winding. Convex polygons whose
// fan from corner 0 has no zero-area triangle keep that fan (the common case, and the rule before
// ear clipping existed). Otherwise ears are clipped in the polygon's plane (Newell normal, the
// dominant axis dropped): a corner is an ear when it turns strictly convex and no other corner
// that is not strictly convex lies in its triangle; when no ear is left (self-intersecting or
// degenerate input), the most convex corner is clipped. Ear tests only look at the non-convex
// corners, so convex polygons with a few collinear corners cost O(n); polygons with many reflex
// corners (n x reflex > 2^26) keep the fan, which bounds the cost.
void triangulate_polygon(const Mesh& m, size_t first, uint32_t n, std::vector<uint32_t>& out) {
  out.clear();
  auto fan = [&] {
    out.clear();
    for (uint32_t k = 1; k + 1 < n; ++k) out.insert(out.end(), {0u, k, k + 1});
  };
  std::vector<glm::dvec3> p(n);
  for (uint32_t k = 0; k < n; ++k) {
    const float* q = m.position(m.corner_vertices[first + k]);
    p[k] = glm::dvec3(q[0], q[1], q[2]);
  }
  glm::dvec3 normal(0.0);
  for (uint32_t k = 0; k < n; ++k) {
    const glm::dvec3 &a = p[k], &b = p[(k + 1) % n];
    normal += glm::dvec3((a.y - b.y) * (a.z + b.z), (a.z - b.z) * (a.x + b.x), (a.x - b.x) * (a.y + b.y));
  }
  const glm::dvec3 an = glm::abs(normal);
  if (!(an.x + an.y + an.z > 0) || !std::isfinite(an.x + an.y + an.z)) return fan();
  const int axis = an.x >= an.y && an.x >= an.z ? 0 : an.y >= an.z ? 1 : 2;
  const double sign = normal[axis] > 0 ? 1.0 : -1.0;
  std::vector<glm::dvec2> q(n);
  for (uint32_t k = 0; k < n; ++k)
    q[k] = axis == 0 ? glm::dvec2(p[k].y, p[k].z) : axis == 1 ? glm::dvec2(p[k].z, p[k].x) : glm::dvec2(p[k].x, p[k].y);
  // Twice the signed area of (a, b, c) in the polygon's orientation, and whether it is clearly
  // positive (relative to the triangle's size, as the zero-area check of build_mesh).
  auto turn = [&](uint32_t a, uint32_t b, uint32_t c) {
    const glm::dvec2 u = q[b] - q[a], v = q[c] - q[a];
    return sign * (u.x * v.y - u.y * v.x);
  };
  auto convex = [&](uint32_t a, uint32_t b, uint32_t c) {
    const double t = turn(a, b, c);
    const double l = std::max({glm::dot(q[b] - q[a], q[b] - q[a]), glm::dot(q[c] - q[b], q[c] - q[b]),
                               glm::dot(q[a] - q[c], q[a] - q[c])});
    return t > 1e-9 * l;
  };
  bool fan_ok = true;
  for (uint32_t k = 0; k < n && fan_ok; ++k) fan_ok = turn((k + n - 1) % n, k, (k + 1) % n) >= 0;
  for (uint32_t k = 1; k + 1 < n && fan_ok; ++k) fan_ok = convex(0, k, k + 1);
  if (fan_ok) return fan();

  std::vector<uint32_t> prev(n), next(n);
  for (uint32_t k = 0; k < n; ++k) prev[k] = (k + n - 1) % n, next[k] = (k + 1) % n;
  std::vector<uint8_t> alive(n, 1);
  auto is_convex = [&](uint32_t v) { return convex(prev[v], v, next[v]); };
  std::vector<uint32_t> blockers;  // corners that are not strictly convex: only they can lie in an ear
  for (uint32_t k = 0; k < n; ++k)
    if (!is_convex(k)) blockers.push_back(k);
  if (uint64_t(n) * blockers.size() > (uint64_t(1) << 26)) return fan();
  auto inside = [&](uint32_t x, uint32_t a, uint32_t b, uint32_t c) {
    return turn(a, b, x) >= 0 && turn(b, c, x) >= 0 && turn(c, a, x) >= 0;
  };
  auto is_ear = [&](uint32_t v) {
    const uint32_t a = prev[v], c = next[v];
    if (!convex(a, v, c)) return false;
    for (uint32_t x : blockers)
      if (alive[x] && x != a && x != v && x != c && inside(x, a, v, c)) return false;
    return true;
  };
  uint32_t remaining = n, v = 1, misses = 0;
  auto clip = [&](uint32_t e) {
    out.insert(out.end(), {prev[e], e, next[e]});
    alive[e] = 0;
    next[prev[e]] = next[e];
    prev[next[e]] = prev[e];
    --remaining;
    misses = 0;
  };
  while (remaining > 3) {
    if (is_ear(v)) {
      const uint32_t back = prev[v];
      clip(v);
      v = back;  // its turn changed: test it again
      continue;
    }
    v = next[v];
    if (++misses < remaining) continue;
    // No ear in a whole round: clip the most convex corner (or any, when all are flat).
    uint32_t best = v;
    double best_turn = -INFINITY;
    for (uint32_t k = 0, w = v; k < remaining; ++k, w = next[w]) {
      const double t = turn(prev[w], w, next[w]);
      if (t > best_turn) best_turn = t, best = w;
    }
    const uint32_t back = prev[best];
    clip(best);
    v = back;
  }
  out.insert(out.end(), {prev[v], v, next[v]});
}

}  // namespace

Mesh build_mesh(const MeshInput& in) {
  if (in.vertex_count == 0 || in.face_count == 0) throw Error("empty mesh: it needs at least one vertex and one face");
  if (!in.positions || !in.face_sizes || !in.corner_vertices || !in.corner_uvs)
    throw Error("mesh arrays must not be null");
  if (in.position_stride < 3 || in.uv_stride < 2) throw Error("position stride must be >= 3 and UV stride >= 2");
  if (!in.corner_tangents != !in.corner_normals)
    throw Error("corner_tangents and corner_normals go together: give both (the tangent frame) or neither");
  if (in.corner_tangents && (in.tangent_stride < 4 || in.normal_stride < 3))
    throw Error("tangent stride must be >= 4 and normal stride >= 3");
  if (in.vertex_count >= (size_t(1) << 31) || in.corner_count >= (size_t(1) << 31) / 2)
    throw ResourceError("mesh too large: at most 2^31 vertices and 2^30 corners");

  // The mesh keeps its own copies (validated below, never the caller's arrays, which may change).
  Mesh m;
  {
    auto positions = std::make_shared<std::vector<float>>(3 * in.vertex_count);
    for (size_t v = 0; v < in.vertex_count; ++v)
      for (int k = 0; k < 3; ++k) (*positions)[3 * v + k] = in.positions[v * in.position_stride + k];
    auto uvs = std::make_shared<std::vector<float>>(2 * in.corner_count);
    for (size_t c = 0; c < in.corner_count; ++c)
      for (int k = 0; k < 2; ++k) (*uvs)[2 * c + k] = in.corner_uvs[c * in.uv_stride + k];
    auto corners = std::make_shared<std::vector<uint32_t>>(in.corner_vertices, in.corner_vertices + in.corner_count);
    m.positions = positions->data();
    m.corner_uvs = uvs->data();
    m.corner_vertices = corners->data();
    m.position_storage = std::move(positions);
    m.uv_storage = std::move(uvs);
    m.corner_storage = std::move(corners);
    if (in.corner_tangents) {  // checked before anything is built on them
      auto tangents = std::make_shared<std::vector<float>>(4 * in.corner_count);
      auto normals = std::make_shared<std::vector<float>>(3 * in.corner_count);
      for (size_t c = 0; c < in.corner_count; ++c) {
        for (int k = 0; k < 4; ++k) (*tangents)[4 * c + k] = in.corner_tangents[c * in.tangent_stride + k];
        for (int k = 0; k < 3; ++k) (*normals)[3 * c + k] = in.corner_normals[c * in.normal_stride + k];
        for (int k = 0; k < 4; ++k)
          if (!std::isfinite((*tangents)[4 * c + k])) throw Error(at("non-finite tangent at corner", c));
        for (int k = 0; k < 3; ++k)
          if (!std::isfinite((*normals)[3 * c + k])) throw Error(at("non-finite normal at corner", c));
      }
      m.corner_tangents = tangents->data();
      m.corner_normals = normals->data();
      m.tangent_storage = std::move(tangents);
      m.normal_storage = std::move(normals);
    }
  }
  m.vertex_count = in.vertex_count;
  m.position_stride = 3;
  m.uv_stride = 2;
  m.corner_count = in.corner_count;
  m.input_face_count = in.face_count;

  for (size_t v = 0; v < in.vertex_count; ++v) {
    const float* p = m.position(uint32_t(v));
    if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2]))
      throw Error(at("non-finite position at vertex", v));
  }
  uint64_t total = 0;
  for (size_t f = 0; f < in.face_count; ++f) {
    if (in.face_sizes[f] < 3) throw Error(at("face with fewer than 3 corners: face", f));
    total += in.face_sizes[f];
  }
  if (total != in.corner_count)
    throw Error("face sizes add up to " + std::to_string(total) + " corners but " +
                std::to_string(in.corner_count) + " corners were given");
  const uint32_t* corner_vertices = m.corner_vertices;
  for (size_t c = 0; c < in.corner_count; ++c) {
    if (corner_vertices[c] >= in.vertex_count)
      throw Error(at("corner vertex index out of range at corner", c) + " (" +
                  std::to_string(corner_vertices[c]) + " >= " + std::to_string(in.vertex_count) + ")");
    const float* t = m.uv(uint32_t(c));
    if (!std::isfinite(t[0]) || !std::isfinite(t[1])) throw Error(at("non-finite UV at corner", c));
  }

  // Faces: triangles and quads as they are, larger polygons triangulated (triangulate_polygon).
  m.face_first.reserve(in.face_count + 1);
  m.face_first.push_back(0);
  size_t first = 0;
  std::vector<uint32_t> sorted;
  std::vector<uint32_t> triangles;
  for (size_t f = 0; f < in.face_count; ++f) {
    const uint32_t n = in.face_sizes[f];
    // A vertex used twice: pairwise for small faces, by sorting for large polygons (n log n).
    uint32_t repeated = UINT32_MAX;
    if (n <= 16) {
      for (uint32_t a = 0; a < n && repeated == UINT32_MAX; ++a)
        for (uint32_t b = a + 1; b < n; ++b)
          if (corner_vertices[first + a] == corner_vertices[first + b]) {
            repeated = corner_vertices[first + a];
            break;
          }
    } else {
      sorted.assign(corner_vertices + first, corner_vertices + first + n);
      std::sort(sorted.begin(), sorted.end());
      const auto it = std::adjacent_find(sorted.begin(), sorted.end());
      if (it != sorted.end()) repeated = *it;
    }
    if (repeated != UINT32_MAX)
      throw Error(at("face uses the same vertex twice: face", f) + " (vertex " + std::to_string(repeated) + ")");
    if (in.face_image && in.face_image[f] < 0) throw Error(at("negative image index at face", f));
    const int32_t image = in.face_image ? in.face_image[f] : 0;
    auto add = [&](std::initializer_list<size_t> corners) {
      for (size_t c : corners) m.face_corners.push_back(uint32_t(c));
      m.face_first.push_back(uint32_t(m.face_corners.size()));
      m.face_source.push_back(uint32_t(f));
      m.face_image.push_back(image);
    };
    if (n == 3) add({first, first + 1, first + 2});
    else if (n == 4) add({first, first + 1, first + 2, first + 3});
    else {
      ++m.ngons_triangulated;
      triangulate_polygon(m, first, n, triangles);
      for (size_t t = 0; t + 2 < triangles.size(); t += 3)
        add({first + triangles[t], first + triangles[t + 1], first + triangles[t + 2]});
    }
    first += n;
  }

  // Degenerate faces: zero area in 3D or in UV, relative to the face's own size.
  const size_t F = m.face_count();
  for (size_t f = 0; f < F; ++f) {
    const uint32_t n = m.face_size(f);
    double a3 = 0, a2 = 0, l3 = 0, l2 = 0;
    for (uint32_t k = 1; k + 1 < n; ++k) {
      a3 += area3(m.position(m.vertex(f, 0)), m.position(m.vertex(f, k)), m.position(m.vertex(f, k + 1)));
      a2 += area2(m.uv(m.corner(f, 0)), m.uv(m.corner(f, k)), m.uv(m.corner(f, k + 1)));
    }
    for (uint32_t k = 0; k < n; ++k) {
      l3 = std::max(l3, length2_3(m.position(m.vertex(f, k)), m.position(m.vertex(f, (k + 1) % n))));
      l2 = std::max(l2, length2_2(m.uv(m.corner(f, k)), m.uv(m.corner(f, (k + 1) % n))));
    }
    const bool flat3 = !(a3 > 1e-12 * l3) || !(a3 > 0);
    const bool flat2 = !(a2 > 1e-12 * l2) || !(a2 > 0);
    if (flat3 || flat2) {
      if (!in.allow_degenerate)
        throw Error(at("input face", m.face_source[f]) + " has zero area" + (flat3 ? " in 3D" : " in UV") +
                    " (pass allow_degenerate=True to keep such faces)");
      ++m.degenerate_faces;
    }
  }

  // Edges: sort (vertex pair, side) so edge numbering and side order are deterministic.
  struct Side {
    uint64_t key;
    uint32_t side;
  };
  std::vector<Side> sides;
  sides.reserve(m.face_corners.size());
  m.face_edges.resize(m.face_corners.size());
  for (size_t f = 0; f < F; ++f) {
    const uint32_t n = m.face_size(f);
    for (uint32_t k = 0; k < n; ++k) {
      uint64_t a = m.vertex(f, k), b = m.vertex(f, (k + 1) % n);
      if (a > b) std::swap(a, b);
      sides.push_back({(a << 32) | b, uint32_t(f * 4 + k)});
    }
  }
  std::sort(sides.begin(), sides.end(), [](const Side& x, const Side& y) {
    return x.key < y.key || (x.key == y.key && x.side < y.side);
  });
  m.edge_side_first.push_back(0);
  for (size_t s = 0; s < sides.size(); ++s) {
    if (s == 0 || sides[s].key != sides[s - 1].key) {
      if (s) m.edge_side_first.push_back(uint32_t(s));
      m.edge_vertices.push_back(uint32_t(sides[s].key >> 32));
      m.edge_vertices.push_back(uint32_t(sides[s].key & 0xffffffffu));
    }
    const uint32_t f = sides[s].side / 4, k = sides[s].side % 4;
    m.face_edges[m.face_first[f] + k] = uint32_t(m.edge_vertices.size() / 2 - 1);
    m.edge_sides.push_back(sides[s].side);
  }
  m.edge_side_first.push_back(uint32_t(sides.size()));
  for (size_t e = 0; e < m.edge_count(); ++e) {
    const uint32_t count = m.edge_side_first[e + 1] - m.edge_side_first[e];
    if (count == 1) ++m.boundary_edges;
    if (count > 2) ++m.nonmanifold_edges;
  }

  // Vertex -> corners (counting sort keeps face order).
  m.vertex_corner_first.assign(m.vertex_count + 1, 0);
  for (size_t f = 0; f < F; ++f)
    for (uint32_t k = 0; k < m.face_size(f); ++k) ++m.vertex_corner_first[m.vertex(f, k) + 1];
  for (size_t v = 0; v < m.vertex_count; ++v) m.vertex_corner_first[v + 1] += m.vertex_corner_first[v];
  m.vertex_corners.resize(m.face_corners.size());
  std::vector<uint32_t> fill(m.vertex_corner_first.begin(), m.vertex_corner_first.end() - 1);
  for (size_t f = 0; f < F; ++f)
    for (uint32_t k = 0; k < m.face_size(f); ++k) m.vertex_corners[fill[m.vertex(f, k)]++] = uint32_t(f * 4 + k);
  return m;
}

}  // namespace meshcolors
