// Mesh color storage (SPEC 1) and its evaluation (SPEC 2).
#include <algorithm>
#include <string>

#include "texture_internal.h"
#include "big_buffer.h"
#include "lattice.h"
#include "parallel.h"

namespace meshcolors {

size_t count_samples(const Mesh& mesh, const uint8_t* face_r) {
  size_t n = mesh.vertex_count;
  for (size_t e = 0; e < mesh.edge_count(); ++e) {
    int r = kMaxLevel;
    for (uint32_t s = mesh.edge_side_first[e]; s < mesh.edge_side_first[e + 1]; ++s)
      r = std::min(r, int(std::min<uint8_t>(face_r[mesh.edge_sides[s] / 4], kMaxLevel)));
    n += level_segments(r) - 1;
  }
  for (size_t f = 0; f < mesh.face_count(); ++f)
    n += interior_count(mesh.face_size(f), level_segments(std::min<int>(face_r[f], kMaxLevel)));
  return n;
}

MeshColors color_structure(const Mesh& mesh, const uint8_t* face_r) {
  const size_t F = mesh.face_count(), E = mesh.edge_count();
  MeshColors mc;
  mc.vertex_count = mesh.vertex_count;
  mc.face_r.assign(face_r, face_r + F);
  for (size_t f = 0; f < F; ++f)
    if (mc.face_r[f] > kMaxLevel)
      throw Error("face " + std::to_string(f) + " has level r = " + std::to_string(int(mc.face_r[f])) +
                  "; the largest is " + std::to_string(kMaxLevel));
  mc.edge_r.assign(E, uint8_t(kMaxLevel));
  for (size_t e = 0; e < E; ++e)
    for (uint32_t s = mesh.edge_side_first[e]; s < mesh.edge_side_first[e + 1]; ++s)
      mc.edge_r[e] = std::min(mc.edge_r[e], mc.face_r[mesh.edge_sides[s] / 4]);
  mc.edge_first.assign(E + 1, 0);
  for (size_t e = 0; e < E; ++e) mc.edge_first[e + 1] = mc.edge_first[e] + level_segments(mc.edge_r[e]) - 1;
  mc.face_first.assign(F + 1, 0);
  for (size_t f = 0; f < F; ++f)
    mc.face_first[f + 1] = mc.face_first[f] + interior_count(mesh.face_size(f), level_segments(mc.face_r[f]));
  return mc;
}

MeshColors allocate_colors(const Mesh& mesh, const uint8_t* face_r, size_t max_bytes, int threads) {
  MeshColors mc = color_structure(mesh, face_r);
  const uint64_t samples = mc.face_base() + mc.face_first[mesh.face_count()];
  const double bytes = double(samples) * 16.0;
  if (bytes > double(max_bytes))
    throw ResourceError("mesh colors would need " + std::to_string(samples) + " samples (" +
                        std::to_string(bytes / double(1 << 30)) + " GiB), over the limit of " +
                        std::to_string(double(max_bytes) / double(1 << 30)) + " GiB; lower the resolution");
  // The zero fill faulted every 4 KiB page in on one thread: on spot at density (42 MB) that was
  // about a fifth of the point sampler's time (perf); reserve_faulted takes huge pages instead.
  reserve_faulted(mc.colors, samples * 4, threads);
  mc.colors.assign(samples * 4, 0.0f);
  return mc;
}

void check_colors(const Mesh& mesh, const MeshColors& colors) {
  const size_t F = mesh.face_count(), E = mesh.edge_count();
  auto fail = [](const std::string& why) { throw Error("these mesh colors do not belong to this mesh: " + why); };
  if (colors.vertex_count != mesh.vertex_count) fail("another vertex count");
  if (colors.face_r.size() != F || colors.face_first.size() != F + 1) fail("another face count");
  if (colors.edge_r.size() != E || colors.edge_first.size() != E + 1) fail("another edge count");
  if (colors.face_first[0] != 0 || colors.edge_first[0] != 0) fail("offsets do not start at 0");
  for (size_t f = 0; f < F; ++f) {
    if (colors.face_r[f] > kMaxLevel) fail("face " + std::to_string(f) + " has a level above " + std::to_string(kMaxLevel));
    if (colors.face_first[f + 1] - colors.face_first[f] !=
        interior_count(mesh.face_size(f), level_segments(colors.face_r[f])))
      fail("face " + std::to_string(f) + " has the wrong number of interior samples");
  }
  for (size_t e = 0; e < E; ++e) {
    uint8_t r = uint8_t(kMaxLevel);
    for (uint32_t s = mesh.edge_side_first[e]; s < mesh.edge_side_first[e + 1]; ++s)
      r = std::min(r, colors.face_r[mesh.edge_sides[s] / 4]);
    if (colors.edge_r[e] != r) fail("edge " + std::to_string(e) + " is not at the lowest level of its faces");
    if (colors.edge_first[e + 1] - colors.edge_first[e] != level_segments(r) - 1)
      fail("edge " + std::to_string(e) + " has the wrong number of samples");
  }
  if (colors.colors.size() != 4 * (colors.face_base() + colors.face_first[F])) fail("the storage has another size");
}

bool same_topology(const Mesh& a, const Mesh& b) {
  if (&a == &b) return true;
  if (a.vertex_count != b.vertex_count || a.face_first != b.face_first || a.edge_vertices != b.edge_vertices ||
      a.face_edges != b.face_edges)
    return false;
  for (size_t c = 0; c < a.face_corners.size(); ++c)
    if (a.corner_vertices[a.face_corners[c]] != b.corner_vertices[b.face_corners[c]]) return false;
  return true;
}

void evaluate(const Mesh& mesh, const MeshColors& colors, const uint32_t* faces, const float* coords,
              size_t count, Filter filter, float* out, int threads) {
  const size_t F = mesh.face_count();
  check_colors(mesh, colors);
  for (size_t q = 0; q < count; ++q)
    if (faces[q] >= F)
      throw Error("face index out of range at query " + std::to_string(q) + " (" + std::to_string(faces[q]) +
                  " >= " + std::to_string(F) + ")");
  const float* samples = colors.colors.data();
  parallel_for(count, 1024, threads, [&](size_t begin, size_t end) {
    for (size_t q = begin; q < end; ++q) {
      const size_t f = faces[q];
      const uint32_t size = mesh.face_size(f), S = level_segments(colors.face_r[f]);
      evaluate_lattice(size, S, coords[2 * q], coords[2 * q + 1], filter,
                       [&](uint32_t i, uint32_t j, float v[4]) { slot_value(mesh, colors, samples, f, i, j, v); },
                       out + 4 * q);
    }
  });
}

}  // namespace meshcolors
