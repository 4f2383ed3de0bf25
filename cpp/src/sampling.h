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
  BoundaryGather gather;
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

void sample_point(SampleContext& ctx);

// Area colors into ctx.colors (sample_area.cpp says how). Returns the point colors it started
// from; optionally hands out the residual integrals and the lumped mass (for fit).
std::vector<float> sample_area(SampleContext& ctx, std::vector<float>* residual, std::vector<float>* mass);

// y = M x, the lattice's mass matrix in the options' measure.
void apply_mass(SampleContext& ctx, const std::vector<float>& x, std::vector<float>& y);

// Fit: solves M c = b, b = M c_point + residual, given area's outputs: the point colors, the
// residual integrals and the lumped mass, with the area colors (c_point + residual / mass) in
// ctx.colors (conjugate gradients from the point colors, first direction area's correction,
// lumped-mass preconditioner). `point`, `residual` and `mass` (inverted) are overwritten.
void sample_fit(SampleContext& ctx, std::vector<float>& point, std::vector<float>& residual,
                std::vector<float>& mass, SampleStats& stats);

}  // namespace meshcolors
