// Addressing of each face's lattice in the shared sample storage (SPEC 1), and the two maps
// between faces' lattice slots and stored samples that every sampler uses.
#include "lattice.h"

#include <algorithm>

#include "parallel.h"

namespace meshcolors {

bool boundary_position(uint32_t size, uint32_t S, uint32_t i, uint32_t j, uint32_t* edge_k, uint32_t* pos) {
  if (j == 0) return *edge_k = 0, *pos = i, true;
  if (size == 3) {
    if (i + j == S) return *edge_k = 1, *pos = j, true;
    if (i == 0) return *edge_k = 2, *pos = S - j, true;
    return false;
  }
  if (i == S) return *edge_k = 1, *pos = j, true;
  if (j == S) return *edge_k = 2, *pos = S - i, true;
  if (i == 0) return *edge_k = 3, *pos = S - j, true;
  return false;
}

SampleRef sample_ref(const Mesh& mesh, const MeshColors& colors, size_t f, uint32_t i, uint32_t j) {
  const uint32_t size = mesh.face_size(f);
  const uint32_t S = level_segments(colors.face_r[f]);
  SampleRef ref;
  uint32_t k, pos;
  if (!boundary_position(size, S, i, j, &k, &pos)) {
    ref.index[0] = colors.face_base() + colors.face_first[f] + interior_index(size, S, i, j);
    return ref;
  }
  const uint32_t p = mesh.vertex(f, k), q = mesh.vertex(f, (k + 1) % size);
  if (pos == 0) return ref.index[0] = p, ref;
  if (pos == S) return ref.index[0] = q, ref;
  const uint32_t e = mesh.face_edges[mesh.face_first[f] + k];
  const uint32_t a = mesh.edge_vertices[2 * e], b = mesh.edge_vertices[2 * e + 1];
  const uint32_t x = (p == a) ? pos : S - pos;  // in face segments, from the edge's lower vertex
  const uint32_t Se = level_segments(colors.edge_r[e]);
  const uint32_t ratio = S / Se;
  const uint32_t t = x / ratio, rem = x % ratio;
  auto edge_sample = [&](uint32_t t) -> uint64_t {
    if (t == 0) return a;
    if (t == Se) return b;
    return colors.edge_base() + colors.edge_first[e] + (t - 1);
  };
  ref.index[0] = edge_sample(t);
  if (rem == 0) return ref;
  const float w = float(rem) / float(ratio);
  ref.count = 2;
  ref.weight[0] = 1 - w;
  ref.index[1] = edge_sample(t + 1);
  ref.weight[1] = w;
  return ref;
}

std::vector<uint64_t> slot_offsets(const Mesh& mesh, const MeshColors& colors) {
  const size_t F = mesh.face_count();
  std::vector<uint64_t> offsets(F + 1, 0);
  for (size_t f = 0; f < F; ++f)
    offsets[f + 1] = offsets[f] + slot_count(mesh.face_size(f), level_segments(colors.face_r[f]));
  return offsets;
}

BoundaryGather build_boundary_gather(const Mesh& mesh, const MeshColors& colors,
                                     const std::vector<uint64_t>& offsets, int threads) {
  const size_t F = mesh.face_count();
  const uint64_t N = colors.face_base();
  // Each boundary slot once: (edge k, position 0..S-1) walks a face's boundary.
  auto for_each_boundary = [&](size_t f, auto&& emit) {
    const uint32_t size = mesh.face_size(f), S = level_segments(colors.face_r[f]);
    for (uint32_t k = 0; k < size; ++k)
      for (uint32_t pos = 0; pos < S; ++pos) {
        uint32_t i, j;
        edge_lattice(size, S, k, pos, &i, &j);
        const SampleRef ref = sample_ref(mesh, colors, f, i, j);
        const uint64_t slot = offsets[f] + slot_index(size, S, i, j);
        for (int r = 0; r < ref.count; ++r) emit(ref.index[r], slot, ref.weight[r]);
      }
  };
  // Entries in face order, filled in parallel at per-face offsets...
  std::vector<uint64_t> face_first(F + 1, 0);
  parallel_for(F, 1024, threads, [&](size_t begin, size_t end) {
    for (size_t f = begin; f < end; ++f) {
      uint64_t n = 0;
      for_each_boundary(f, [&](uint64_t, uint64_t, float) { ++n; });
      face_first[f + 1] = n;
    }
  });
  for (size_t f = 0; f < F; ++f) face_first[f + 1] += face_first[f];
  const uint64_t E = face_first[F];
  std::vector<uint64_t> sample(E), slot(E);
  std::vector<float> weight(E);
  parallel_for(F, 1024, threads, [&](size_t begin, size_t end) {
    for (size_t f = begin; f < end; ++f) {
      uint64_t at = face_first[f];
      for_each_boundary(f, [&](uint64_t s, uint64_t sl, float w) { sample[at] = s, slot[at] = sl, weight[at] = w, ++at; });
    }
  });
  // ...then a stable counting sort by stored sample, so each sample's entries stay in face order.
  BoundaryGather g;
  g.first.assign(N + 1, 0);
  for (uint64_t e = 0; e < E; ++e) ++g.first[sample[e] + 1];
  for (uint64_t s = 0; s < N; ++s) g.first[s + 1] += g.first[s];
  g.slot.resize(E);
  g.weight.resize(E);
  std::vector<uint64_t> fill(g.first.begin(), g.first.end() - 1);
  for (uint64_t e = 0; e < E; ++e) {
    const uint64_t at = fill[sample[e]]++;
    g.slot[at] = slot[e];
    g.weight[at] = weight[e];
  }
  return g;
}

void scatter_to_slots(const Mesh& mesh, const MeshColors& colors, const std::vector<uint64_t>& offsets,
                      const float* samples, float* slots, int threads) {
  parallel_for(mesh.face_count(), 64, threads, [&](size_t begin, size_t end) {
    for (size_t f = begin; f < end; ++f) {
      const uint32_t size = mesh.face_size(f), S = level_segments(colors.face_r[f]);
      float* out = slots + 4 * offsets[f];
      const uint64_t interior = colors.face_base() + colors.face_first[f];
      uint64_t next_interior = 0;
      for (uint32_t j = 0; j <= S; ++j) {
        const uint32_t row = size == 3 ? S - j : S;
        for (uint32_t i = 0; i <= row; ++i, out += 4) {
          uint32_t k, pos;
          if (!boundary_position(size, S, i, j, &k, &pos)) {
            const float* in = samples + 4 * (interior + next_interior++);
            for (int c = 0; c < 4; ++c) out[c] = in[c];
            continue;
          }
          slot_value(mesh, colors, samples, f, i, j, out);
        }
      }
    }
  });
}

void gather_from_slots(const Mesh& mesh, const MeshColors& colors, const std::vector<uint64_t>& offsets,
                       const BoundaryGather& g, const float* slots, float* samples, int threads,
                       int channels, bool coincident_only) {
  const uint64_t N = colors.face_base();
  parallel_for(N, 4096, threads, [&](size_t begin, size_t end) {
    for (size_t s = begin; s < end; ++s) {
      double acc[4] = {0, 0, 0, 0};
      for (uint64_t e = g.first[s]; e < g.first[s + 1]; ++e) {
        const float w = g.weight[e];
        if (coincident_only && w < 1) continue;
        const float* in = slots + channels * g.slot[e];
        for (int c = 0; c < channels; ++c) acc[c] += double(w) * in[c];
      }
      for (int c = 0; c < channels; ++c) samples[channels * s + c] = float(acc[c]);
    }
  });
  parallel_for(mesh.face_count(), 64, threads, [&](size_t begin, size_t end) {
    for (size_t f = begin; f < end; ++f) {
      const uint32_t size = mesh.face_size(f), S = level_segments(colors.face_r[f]);
      if (S < 2) continue;
      float* out = samples + channels * (N + colors.face_first[f]);
      for (uint32_t j = 1; j < S; ++j) {
        const uint32_t row_end = size == 3 ? S - j : S;
        const float* in = slots + channels * (offsets[f] + slot_index(size, S, 1, j));
        const size_t n = size_t(row_end - 1) * channels;
        std::copy(in, in + n, out);
        out += n;
      }
    }
  });
}

glm::dvec2 face_uv(const Mesh& mesh, size_t f, double x, double y) {
  auto T = [&](uint32_t k) {
    const float* t = mesh.uv(mesh.corner(f, k));
    return glm::dvec2(t[0], t[1]);
  };
  if (mesh.face_size(f) == 3) return T(0) + x * (T(1) - T(0)) + y * (T(2) - T(0));
  return (1 - x) * (1 - y) * T(0) + x * (1 - y) * T(1) + x * y * T(2) + (1 - x) * y * T(3);
}

}  // namespace meshcolors
