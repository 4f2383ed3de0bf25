// Internal: addressing of the mesh color lattice of each face (SPEC 1).
// A face's lattice slot (i, j) maps to one stored sample, or, on a boundary where the edge is
// coarser than the face, to a linear blend of two stored samples of that edge.
#pragma once

#include <glm/glm.hpp>

#include <cstdint>
#include <vector>

#include "meshcolors/meshcolors.h"

namespace meshcolors {

// Up to two (stored sample index, weight) pairs.
struct SampleRef {
  uint64_t index[2] = {0, 0};
  float weight[2] = {1, 0};
  int count = 1;
};

inline uint32_t level_segments(int r) { return 1u << r; }

// Number of lattice slots of a face with `size` corners at S segments.
inline uint64_t slot_count(uint32_t size, uint32_t S) {
  return size == 3 ? uint64_t(S + 1) * (S + 2) / 2 : uint64_t(S + 1) * (S + 1);
}
// Slot index of (i, j) inside a face's lattice: triangles row by row (j outer), row j holding
// S + 1 - j slots; quads row-major with S + 1 per row.
inline uint64_t slot_index(uint32_t size, uint32_t S, uint32_t i, uint32_t j) {
  if (size == 3) return uint64_t(j) * (S + 1) - uint64_t(j) * (j - 1) / 2 + i;
  return uint64_t(j) * (S + 1) + i;
}
// Interior samples of a face.
inline uint64_t interior_count(uint32_t size, uint32_t S) {
  if (S < 2) return 0;
  return size == 3 ? uint64_t(S - 1) * (S - 2) / 2 : uint64_t(S - 1) * (S - 1);
}
// Index of interior sample (i, j) inside the face's interior block.
inline uint64_t interior_index(uint32_t size, uint32_t S, uint32_t i, uint32_t j) {
  if (size == 3) return uint64_t(j - 1) * (S - 1) - uint64_t(j - 1) * j / 2 + (i - 1);
  return uint64_t(j - 1) * (S - 1) + (i - 1);
}

// Which face edge a boundary slot lies on and its position along that edge, counted in the
// face's segments from the edge's first corner. Returns false for interior slots. Corners map to
// (edge k, position 0) of the edge starting there.
bool boundary_position(uint32_t size, uint32_t S, uint32_t i, uint32_t j, uint32_t* edge_k,
                       uint32_t* pos);

// Lattice coordinates (i, j) of position `pos` along face edge k: boundary_position's inverse.
inline void edge_lattice(uint32_t size, uint32_t S, uint32_t k, uint32_t pos, uint32_t* i, uint32_t* j) {
  if (size == 3) {
    const uint32_t c[3][2] = {{pos, 0}, {S - pos, pos}, {0, S - pos}};
    *i = c[k][0], *j = c[k][1];
  } else {
    const uint32_t c[4][2] = {{pos, 0}, {S, pos}, {S - pos, S}, {0, S - pos}};
    *i = c[k][0], *j = c[k][1];
  }
}

// The stored sample(s) behind slot (i, j) of face f.
SampleRef sample_ref(const Mesh& mesh, const MeshColors& colors, size_t f, uint32_t i, uint32_t j);

// The value of slot (i, j) of face f: the stored sample, or the blend of two on a coarser edge.
// `samples` holds 4 floats per stored sample.
inline void slot_value(const Mesh& mesh, const MeshColors& colors, const float* samples, size_t f, uint32_t i,
                       uint32_t j, float out[4]) {
  const SampleRef ref = sample_ref(mesh, colors, f, i, j);
  for (int c = 0; c < 4; ++c) out[c] = 0;
  for (int r = 0; r < ref.count; ++r)
    for (int c = 0; c < 4; ++c) out[c] += ref.weight[r] * samples[4 * ref.index[r] + c];
}

// Position of a face's corner k lattice coordinates.
inline void corner_lattice(uint32_t size, uint32_t S, uint32_t k, uint32_t* i, uint32_t* j) {
  static const uint32_t tri[3][2] = {{0, 0}, {1, 0}, {0, 1}};
  static const uint32_t quad[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  const uint32_t* c = size == 3 ? tri[k] : quad[k];
  *i = c[0] * S;
  *j = c[1] * S;
}

// Offsets of every face's slots in one buffer holding all faces' lattices (F + 1 entries).
std::vector<uint64_t> slot_offsets(const Mesh& mesh, const MeshColors& colors);

// Transpose of the slot -> sample map for vertex and edge samples, CSR over stored sample index
// [0, face_base()): entries (global slot, weight). Interior samples map one to one and are not
// listed. Built once per call, in face order, so gathers are deterministic.
struct BoundaryGather {
  std::vector<uint64_t> first;  // face_base() + 1
  std::vector<uint64_t> slot;
  std::vector<float> weight;
};
BoundaryGather build_boundary_gather(const Mesh& mesh, const MeshColors& colors,
                                     const std::vector<uint64_t>& slot_offsets, int threads);

// slots[face slot] = P * samples (4 floats each), for all faces.
void scatter_to_slots(const Mesh& mesh, const MeshColors& colors,
                      const std::vector<uint64_t>& slot_offsets, const float* samples,
                      float* slots, int threads);

// samples = P^T * slots (4 floats each). With `coincident_only`, boundary entries of weight < 1
// (a finer face's slots between the coarse edge's samples) are ignored.
void gather_from_slots(const Mesh& mesh, const MeshColors& colors,
                       const std::vector<uint64_t>& slot_offsets, const BoundaryGather& gather,
                       const float* slots, float* samples, int threads, int channels = 4,
                       bool coincident_only = false);

// Evaluates one face at coordinates (x, y) (triangle: b1, b2; quad: u, v) from its lattice
// values, given through `slot_value(i, j, out4)`.
template <class SlotValue>
void evaluate_lattice(uint32_t size, uint32_t S, float x, float y, Filter filter,
                      const SlotValue& slot_value, float out[4]);

// Face geometry helpers.
glm::dvec2 face_uv(const Mesh& mesh, size_t f, double x, double y);        // UV

}  // namespace meshcolors

#include "lattice_eval.inl"
