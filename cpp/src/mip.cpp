// Mip levels of mesh colors (SPEC 3; Yuksel et al. 2010, section 4.3): level l keeps the samples
// at even lattice indices of level l-1 (S halves, down to 1), each filtered with full weighting,
// the hat of the coarse sample on the fine lattice. Edges filter along themselves only, so both
// faces of an edge see the same coarse samples; vertices use a valence-aware hat that also keeps
// smoothing vertex colors past the level where every face is down to S = 1.
#include <algorithm>
#include <string>

#include "big_buffer.h"
#include "lattice.h"
#include "mip.h"
#include "parallel.h"

namespace meshcolors {


// Vertex v's distinct edges: ve.edges[ve.first[v] .. ve.first[v + 1]), ascending.
VertexEdges vertex_edges(const Mesh& mesh, int threads) {
  const size_t V = mesh.vertex_count;
  VertexEdges ve;
  // Each corner names two edges: sorted and deduplicated in place within the vertex's 2 x corners
  // span of one buffer, then compacted (no per-vertex vectors: 500k of them at 1M triangles).
  std::vector<uint32_t> span(2 * size_t(mesh.vertex_corner_first[V]));
  std::vector<uint32_t> count(V);
  parallel_for(V, 1024, threads, [&](size_t begin, size_t end) {
    for (size_t v = begin; v < end; ++v) {
      uint32_t* e = span.data() + 2 * size_t(mesh.vertex_corner_first[v]);
      uint32_t n = 0;
      for (uint32_t c = mesh.vertex_corner_first[v]; c < mesh.vertex_corner_first[v + 1]; ++c) {
        const uint32_t f = mesh.vertex_corners[c] / 4, k = mesh.vertex_corners[c] % 4, m = mesh.face_size(f);
        e[n++] = mesh.face_edges[mesh.face_first[f] + k];
        e[n++] = mesh.face_edges[mesh.face_first[f] + (k + m - 1) % m];
      }
      std::sort(e, e + n);
      count[v] = uint32_t(std::unique(e, e + n) - e);
    }
  });
  ve.first.assign(V + 1, 0);
  for (size_t v = 0; v < V; ++v) ve.first[v + 1] = ve.first[v] + count[v];
  ve.edges.resize(ve.first[V]);
  parallel_for(V, 1024, threads, [&](size_t begin, size_t end) {
    for (size_t v = begin; v < end; ++v) {
      const uint32_t* e = span.data() + 2 * size_t(mesh.vertex_corner_first[v]);
      std::copy(e, e + count[v], ve.edges.data() + ve.first[v]);
    }
  });
  return ve;
}

MeshColors mip_step(const Mesh& mesh, const MeshColors& fine, const VertexEdges& ve, int threads) {
  const size_t F = mesh.face_count(), E = mesh.edge_count(), V = mesh.vertex_count;
  // The coarse levels without allocate_colors()'s pass over every edge's faces: an edge's level
  // is the least of its faces', and r -> max(r - 1, 0) keeps that order, so the coarse edge is
  // the fine one stepped down alike (that pass and its checks were 0.31G instructions over the
  // 3 steps of the 1M-triangle grid, issue 13 goal 6). Every sample is written below.
  MeshColors coarse;
  coarse.vertex_count = V;
  coarse.face_r.resize(F);
  coarse.edge_r.resize(E);
  for (size_t f = 0; f < F; ++f) coarse.face_r[f] = fine.face_r[f] ? uint8_t(fine.face_r[f] - 1) : 0;
  for (size_t e = 0; e < E; ++e) coarse.edge_r[e] = fine.edge_r[e] ? uint8_t(fine.edge_r[e] - 1) : 0;
  coarse.edge_first.resize(E + 1);
  coarse.edge_first[0] = 0;
  for (size_t e = 0; e < E; ++e) coarse.edge_first[e + 1] = coarse.edge_first[e] + level_segments(coarse.edge_r[e]) - 1;
  coarse.face_first.resize(F + 1);
  coarse.face_first[0] = 0;
  for (size_t f = 0; f < F; ++f)
    coarse.face_first[f + 1] = coarse.face_first[f] + interior_count(mesh.face_size(f), level_segments(coarse.face_r[f]));
  const size_t samples = coarse.face_base() + coarse.face_first[F];
  reserve_faulted(coarse.colors, samples * 4, threads);
  coarse.colors.assign(samples * 4, 0.0f);
  const float* in = fine.colors.data();
  float* out = coarse.colors.data();
  auto edge_sample = [&](size_t e, uint32_t t, uint32_t Se) -> const float* {  // fine edge lattice
    if (t == 0) return in + 4 * size_t(mesh.edge_vertices[2 * e]);
    if (t == Se) return in + 4 * size_t(mesh.edge_vertices[2 * e + 1]);
    return in + 4 * (fine.edge_base() + fine.edge_first[e] + t - 1);
  };

  // Vertices: 2/(n+2) of itself, 1/(n+2) of the nearest sample along each of its n edges.
  parallel_for(V, 1024, threads, [&](size_t begin, size_t end) {
    for (size_t v = begin; v < end; ++v) {
      const float n = float(ve.first[v + 1] - ve.first[v]);
      double acc[4];
      for (int c = 0; c < 4; ++c) acc[c] = 2.0 / (n + 2) * in[4 * v + c];
      for (uint32_t k = ve.first[v]; k < ve.first[v + 1]; ++k) {
        const uint32_t e = ve.edges[k];
        const uint32_t Se = level_segments(fine.edge_r[e]);
        const float* nb = edge_sample(e, mesh.edge_vertices[2 * e] == v ? 1 : Se - 1, Se);
        for (int c = 0; c < 4; ++c) acc[c] += 1.0 / (n + 2) * nb[c];
      }
      for (int c = 0; c < 4; ++c) out[4 * v + c] = float(acc[c]);
    }
  });

  // Edges: (1/4, 1/2, 1/4) along the edge.
  parallel_for(E, 1024, threads, [&](size_t begin, size_t end) {
    for (size_t e = begin; e < end; ++e) {
      const uint32_t Se = level_segments(fine.edge_r[e]), Sc = level_segments(coarse.edge_r[e]);
      if (Sc < 2) continue;
      for (uint32_t t = 1; t < Sc; ++t) {
        const float *a = edge_sample(e, 2 * t - 1, Se), *b = edge_sample(e, 2 * t, Se), *d = edge_sample(e, 2 * t + 1, Se);
        float* o = out + 4 * (coarse.edge_base() + coarse.edge_first[e] + t - 1);
        for (int c = 0; c < 4; ++c) o[c] = 0.25f * a[c] + 0.5f * b[c] + 0.25f * d[c];
      }
    }
  });

  // Face interiors: the 2D hat on the fine lattice. A coarse interior sample (I, J) sits at
  // fine (2I, 2J) with 1 <= I, J and I + J < Sc (triangles) or I, J < Sc (quads), so its hat's
  // neighbours (i +- 1, j +- 1) all have 1 <= i, j and i + j <= S - 1 (triangles) or i, j <= S - 1
  // (quads): every tap is a fine interior sample, read in place. No slot copy of the lattice
  // (it was 200 MB, scattered and page-faulted once per level, on spot at r = 6).
  parallel_for(F, 64, threads, [&](size_t begin, size_t end) {
    for (size_t f = begin; f < end; ++f) {
      const uint32_t size = mesh.face_size(f), S = level_segments(fine.face_r[f]), Sc = level_segments(coarse.face_r[f]);
      if (Sc < 2) continue;
      const float* s = in + 4 * (fine.face_base() + fine.face_first[f]);
      // Fine interior row j from its slot (1, j): the taps by row pointer, the sums as written
      // (interior_index per tap and the per-channel size test were 240M of spot r = 6's 1.06G
      // pack instructions, callgrind, 1 thread).
      auto row = [&](uint32_t j) { return s + 4 * interior_index(size, S, 1, j); };
      float* o = out + 4 * (coarse.face_base() + coarse.face_first[f]);
      for (uint32_t J = 1; J < Sc; ++J) {
        const uint32_t j = 2 * J;
        const float *rm = row(j - 1), *r0 = row(j), *rp = row(j + 1);  // rows j - 1, j, j + 1
        const uint32_t end = size == 3 ? Sc - J : Sc;
        for (uint32_t I = 1; I < end; ++I, o += 4) {
          const uint32_t i = 2 * I;
          // Slot (i + d, row) is row + 4 * (i - 1 + d).
          const float *c0 = r0 + 4 * (i - 1), *cm = rm + 4 * (i - 1), *cp = rp + 4 * (i - 1);
          float v[4];
          if (size == 3) {
            for (int c = 0; c < 4; ++c)
              v[c] = 0.25f * c0[c] + 0.125f * (c0[4 + c] + c0[c - 4] + cp[c] + cm[c] + cm[4 + c] + cp[c - 4]);
          } else {
            for (int c = 0; c < 4; ++c)
              v[c] = 0.25f * c0[c] + 0.125f * (c0[4 + c] + c0[c - 4] + cp[c] + cm[c]) +
                     0.0625f * (cp[4 + c] + cp[c - 4] + cm[4 + c] + cm[c - 4]);
          }
          for (int c = 0; c < 4; ++c) o[c] = v[c];
        }
      }
    }
  });
  return coarse;
}

MeshColors mip_level(const Mesh& mesh, const MeshColors& colors, int level, int threads) {
  if (level < 0 || level > 64) throw Error("mip level " + std::to_string(level) + " is out of range [0, 64]");
  check_colors(mesh, colors);
  if (level == 0) return colors;
  const VertexEdges ve = vertex_edges(mesh, threads);
  MeshColors current = mip_step(mesh, colors, ve, threads);
  for (int l = 1; l < level; ++l) current = mip_step(mesh, current, ve, threads);
  return current;
}

}  // namespace meshcolors
