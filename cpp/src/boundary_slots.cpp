// The boundary slots of each face's lattice kept apart from the interior ones, and their maps to
// the stored vertex and edge samples, for the point and area samplers (issue 13).
//
// Interior slots map one to one to a face's own stored samples, so the samplers write them
// straight into the storage; only the boundary slots (size x S per face) need the seam's
// averaging (point) or the transpose of the slot -> sample map (area). Keeping them in a compact
// buffer instead of full slot arrays and the CSR gather saves the slot arrays' allocation and
// passes and the gather's construction: on spot at density, 1 thread, the point sampler went from
// 982 M to 240 M instructions (bench/kernels.py).
#include <algorithm>

#include "parallel.h"
#include "sampling.h"

namespace meshcolors {

std::vector<uint64_t> boundary_offsets(const Mesh& mesh, const MeshColors& colors) {
  const size_t F = mesh.face_count();
  std::vector<uint64_t> first(F + 1, 0);
  for (size_t f = 0; f < F; ++f) first[f + 1] = first[f] + uint64_t(mesh.face_size(f)) * level_segments(colors.face_r[f]);
  return first;
}

namespace {

// The stored sample(s) behind boundary slot (k, pos) of face f (sample_ref on its lattice point).
inline SampleRef boundary_ref(const Mesh& mesh, const MeshColors& colors, size_t f, uint32_t S, uint32_t k, uint32_t pos) {
  uint32_t i, j;
  edge_lattice(mesh.face_size(f), S, k, pos, &i, &j);
  return sample_ref(mesh, colors, f, i, j);
}

}  // namespace

void average_coincident_slots(const Mesh& mesh, MeshColors& colors, const std::vector<uint64_t>& first,
                              const float* slots, int threads) {
  float* out = colors.colors.data();
  // Vertices: the corner slot of every face corner there (all coincide with the vertex).
  parallel_for(mesh.vertex_count, 4096, threads, [&](size_t begin, size_t end) {
    for (size_t v = begin; v < end; ++v) {
      double acc[4] = {0, 0, 0, 0};
      const uint32_t n = mesh.vertex_corner_first[v + 1] - mesh.vertex_corner_first[v];
      for (uint32_t c = mesh.vertex_corner_first[v]; c < mesh.vertex_corner_first[v + 1]; ++c) {
        const size_t f = mesh.vertex_corners[c] / 4;
        const uint32_t k = mesh.vertex_corners[c] % 4, S = level_segments(colors.face_r[f]);
        const float* in = slots + 4 * (first[f] + uint64_t(k) * S);
        for (int ch = 0; ch < 4; ++ch) acc[ch] += in[ch];
      }
      for (int ch = 0; ch < 4; ++ch) out[4 * v + ch] = n ? float(acc[ch]) / float(n) : 0.0f;
    }
  });
  // Edge samples: the slot of each side's face that sits on it (every ratio-th of a finer face).
  // Per side its first slot and step along the edge are taken once per edge, not per sample (the
  // same slots summed in the same side order, so the same sums): on spot at density the edge
  // pass went from ~26 M to ~8 M instructions (bench/kernels.py, point).
  parallel_for(mesh.edge_count(), 1024, threads, [&](size_t begin, size_t end) {
    constexpr uint32_t kSides = 8;  // edges with more sides (non-manifold fans) take the loop below
    const float* from[kSides];
    int64_t step[kSides];
    for (size_t e = begin; e < end; ++e) {
      const uint32_t Se = level_segments(colors.edge_r[e]), a = mesh.edge_vertices[2 * e];
      const uint32_t s0 = mesh.edge_side_first[e], s1 = mesh.edge_side_first[e + 1], n = s1 - s0;
      float* o = out + 4 * (colors.edge_base() + colors.edge_first[e]);
      if (n <= kSides) {
        for (uint32_t s = 0; s < n; ++s) {
          const size_t f = mesh.edge_sides[s0 + s] / 4;
          const uint32_t k = mesh.edge_sides[s0 + s] % 4, S = level_segments(colors.face_r[f]), ratio = S / Se;
          const float* edge = slots + 4 * (first[f] + uint64_t(k) * S);
          // Sample t sits at pos = t * ratio from the edge's lower vertex a, S - t * ratio from b.
          if (mesh.vertex(f, k) == a) from[s] = edge, step[s] = 4 * int64_t(ratio);
          else from[s] = edge + 4 * uint64_t(S), step[s] = -4 * int64_t(ratio);
        }
        const float fn = float(n);
        for (uint32_t t = 1; t < Se; ++t, o += 4) {
          double acc[4] = {0, 0, 0, 0};
          for (uint32_t s = 0; s < n; ++s) {
            const float* in = from[s] + int64_t(t) * step[s];
            for (int ch = 0; ch < 4; ++ch) acc[ch] += in[ch];
          }
          for (int ch = 0; ch < 4; ++ch) o[ch] = float(acc[ch]) / fn;
        }
        continue;
      }
      for (uint32_t t = 1; t < Se; ++t, o += 4) {
        double acc[4] = {0, 0, 0, 0};
        for (uint32_t s = s0; s < s1; ++s) {
          const size_t f = mesh.edge_sides[s] / 4;
          const uint32_t k = mesh.edge_sides[s] % 4, S = level_segments(colors.face_r[f]);
          const uint32_t x = t * (S / Se), pos = mesh.vertex(f, k) == a ? x : S - x;
          const float* in = slots + 4 * (first[f] + uint64_t(k) * S + pos);
          for (int ch = 0; ch < 4; ++ch) acc[ch] += in[ch];
        }
        for (int ch = 0; ch < 4; ++ch) o[ch] = float(acc[ch]) / float(n);
      }
    }
  });
}

void gather_boundary_slots(const Mesh& mesh, const MeshColors& colors, const std::vector<uint64_t>& first,
                           const float* num, const float* den, float* out_num, float* out_den, int threads) {
  // Each boundary slot adds its value x weight to the one or two samples sample_ref gives it.
  // Vertex v collects its corner slots and, along each face edge at that corner that is coarser
  // than the face, the slots before the edge's first sample. In the fixed order of the mesh's
  // corner and side lists, so the sums do not depend on the thread count.
  parallel_for(mesh.vertex_count, 4096, threads, [&](size_t begin, size_t end) {
    for (size_t v = begin; v < end; ++v) {
      double acc[5] = {0, 0, 0, 0, 0};
      auto add = [&](size_t f, uint32_t S, uint32_t k, uint32_t pos) {
        const SampleRef ref = boundary_ref(mesh, colors, f, S, k, pos);
        const uint64_t slot = first[f] + uint64_t(k) * S + pos;
        for (int r = 0; r < ref.count; ++r)
          if (ref.index[r] == v) {
            const double w = ref.weight[r];
            for (int ch = 0; ch < 4; ++ch) acc[ch] += w * num[4 * slot + ch];
            acc[4] += w * den[slot];
          }
      };
      for (uint32_t c = mesh.vertex_corner_first[v]; c < mesh.vertex_corner_first[v + 1]; ++c) {
        const size_t f = mesh.vertex_corners[c] / 4;
        const uint32_t k = mesh.vertex_corners[c] % 4, size = mesh.face_size(f), S = level_segments(colors.face_r[f]);
        const uint32_t prev = (k + size - 1) % size;
        const uint32_t ratio_k = S / level_segments(colors.edge_r[mesh.face_edges[mesh.face_first[f] + k]]);
        const uint32_t ratio_p = S / level_segments(colors.edge_r[mesh.face_edges[mesh.face_first[f] + prev]]);
        add(f, S, k, 0);
        for (uint32_t pos = 1; pos < ratio_k; ++pos) add(f, S, k, pos);
        for (uint32_t pos = S - ratio_p + 1; pos < S; ++pos) add(f, S, prev, pos);
      }
      for (int ch = 0; ch < 4; ++ch) out_num[4 * v + ch] = float(acc[ch]);
      out_den[v] = float(acc[4]);
    }
  });
  // Edge samples: every non-corner slot of each side's face edge, into a per-edge accumulator.
  parallel_for(mesh.edge_count(), 256, threads, [&](size_t begin, size_t end) {
    std::vector<double> acc;
    for (size_t e = begin; e < end; ++e) {
      const uint32_t Se = level_segments(colors.edge_r[e]);
      if (Se < 2) continue;
      const uint64_t base = colors.edge_base() + colors.edge_first[e];
      acc.assign(size_t(5) * (Se - 1), 0.0);
      const uint32_t lower = mesh.edge_vertices[2 * e];
      auto add = [&](uint32_t t, double w, uint64_t slot) {  // edge sample t in [1, Se)
        if (t == 0 || t >= Se) return;  // a vertex: gathered above
        double* a = acc.data() + 5 * (t - 1);
        for (int ch = 0; ch < 4; ++ch) a[ch] += w * num[4 * slot + ch];
        a[4] += w * den[slot];
      };
      for (uint32_t s = mesh.edge_side_first[e]; s < mesh.edge_side_first[e + 1]; ++s) {
        const size_t f = mesh.edge_sides[s] / 4;
        const uint32_t k = mesh.edge_sides[s] % 4, S = level_segments(colors.face_r[f]), ratio = S / Se;
        const bool forward = mesh.vertex(f, k) == lower;
        // sample_ref's arithmetic: position x from the lower vertex, sample t = x / ratio and the
        // next one blended by rem / ratio.
        for (uint32_t pos = 1; pos < S; ++pos) {
          const uint32_t x = forward ? pos : S - pos, t = x / ratio, rem = x % ratio;
          const uint64_t slot = first[f] + uint64_t(k) * S + pos;
          if (rem == 0) {
            add(t, 1.0, slot);
          } else {
            const float w = float(rem) / float(ratio);
            add(t, double(1 - w), slot);
            add(t + 1, double(w), slot);
          }
        }
      }
      for (uint32_t t = 0; t + 1 < Se; ++t) {
        for (int ch = 0; ch < 4; ++ch) out_num[4 * (base + t) + ch] = float(acc[5 * t + ch]);
        out_den[base + t] = float(acc[5 * t + 4]);
      }
    }
  });
}

}  // namespace meshcolors
