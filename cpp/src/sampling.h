// Internal: pieces the samplers share.
#pragma once

#include <vector>

#include "lattice.h"
#include "parallel.h"
#include "quadrature.h"

namespace meshcolors {

// Everything a sampler needs about one call: the mesh, its images, the storage being filled and
// the slot maps.
struct SampleContext {
  const Mesh& mesh;
  const Image* images;
  const SampleOptions& options;
  MeshColors& colors;
  std::vector<uint64_t> offsets;  // per-face slot offsets
  BoundaryGather gather;          // built only for the methods that use full slot arrays (fit, average)
  Progress& progress;
  int threads;
  double weight_scale = 1.0;  // every quadrature and mass weight is multiplied by it (weight_scale())
  size_t slot_total() const { return offsets.back(); }
};

// Hat-function integrals of one face at S segments into that face's own slots: num (4 per slot)
// gets the integral of hat x (texture - linear interpolation of `base`), or of hat x texture
// when base is null; den (1 per slot) the integral of hat (the lumped mass). Both overwritten.
// Used by the area and fit samplers and by the error-target policy (on a single face).
void integrate_face(const Mesh& mesh, size_t f, uint32_t S, const Image& image, const SampleOptions& options,
                    const float* base, float* num, float* den, double weight_scale = 1.0);

// The same for every face, gathered onto the stored samples (4 channels, and 1 for the mass).
void hat_integrals(SampleContext& ctx, const float* base_slots, std::vector<float>& b, std::vector<float>& mass);

// Compact boundary slots (boundary_slots.cpp): face f's lattice slot at position pos in [0, S)
// along its edge k (corners are position 0 of the edge starting there) is first[f] + k * S + pos,
// first = boundary_offsets() (F + 1 entries).
std::vector<uint64_t> boundary_offsets(const Mesh& mesh, const MeshColors& colors);
// Index of lattice slot (i, j) among face's boundary slots (k * S + pos), or -1 for an interior one.
inline int64_t boundary_slot(uint32_t size, uint32_t S, uint32_t i, uint32_t j) {
  if (j == 0) return i;
  if (size == 3) {
    if (i + j == S) return int64_t(S) + j;
    if (i == 0) return 2 * int64_t(S) + (S - j);
    return -1;
  }
  if (i == S) return int64_t(S) + j;
  if (j == S) return 2 * int64_t(S) + (S - i);
  if (i == 0) return 3 * int64_t(S) + (S - j);
  return -1;
}
// Point: every vertex and edge sample of colors = the mean of the boundary slots (4 floats each)
// that sit exactly on it.
void average_coincident_slots(const Mesh& mesh, MeshColors& colors, const std::vector<uint64_t>& first,
                              const float* slots, int threads);
// Area: for every vertex and edge sample s < face_base(), out_num[4 s..] / out_den[s] = the sums of
// the boundary slots' num (4 floats) / den (1) times their weight in that sample (P^T).
void gather_boundary_slots(const Mesh& mesh, const MeshColors& colors, const std::vector<uint64_t>& first,
                           const float* num, const float* den, float* out_num, float* out_den, int threads);

// Point colors into ctx.colors: one bilinear tap per lattice slot; interior slots straight into
// the storage, boundary slots averaged per stored sample.
void sample_point(SampleContext& ctx);

// Area colors into ctx.colors (sample_area.cpp says how). Returns the point colors it started
// from; optionally hands out the residual integrals and the lumped mass (for fit).
std::vector<float> sample_area(SampleContext& ctx, std::vector<float>* residual, std::vector<float>* mass);

// y = M x, the lattice's mass matrix in the options' measure.
void apply_mass(SampleContext& ctx, const std::vector<float>& x, std::vector<float>& y);

// Fit: solves M c = b from the colors already in ctx.colors (conjugate gradients, lumped-mass
// preconditioner).
void sample_fit(SampleContext& ctx, const std::vector<float>& b, const std::vector<float>& mass, SampleStats& stats);

}  // namespace meshcolors
