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
  // Area without fit: clamp each written sample per channel into [clamp_lo, clamp_hi] (NaN to lo)
  // and count the changed channels in `clamped`.
  bool clamp = false;
  float clamp_lo[4] = {0, 0, 0, 0}, clamp_hi[4] = {0, 0, 0, 0};
  size_t clamped = 0;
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
// Calls visit(k, pos, value4) for every boundary slot of face f (edge k, pos in [0, S)) with the
// value slot_value gives it from `samples` (4 floats per stored sample), the same arithmetic,
// but with the edge's lookups done once per edge instead of per slot.
template <class Visit>
void boundary_values(const Mesh& mesh, const MeshColors& colors, size_t f, const float* samples, const Visit& visit) {
  const uint32_t size = mesh.face_size(f), S = level_segments(colors.face_r[f]);
  for (uint32_t k = 0; k < size; ++k) {
    const uint32_t p = mesh.vertex(f, k), e = mesh.face_edges[mesh.face_first[f] + k];
    const uint32_t a = mesh.edge_vertices[2 * e], b = mesh.edge_vertices[2 * e + 1];
    const uint32_t Se = level_segments(colors.edge_r[e]), ratio = S / Se;
    const float* edge = samples + 4 * (colors.edge_base() + colors.edge_first[e]);
    auto at = [&](uint32_t t) { return t == 0 ? samples + 4 * size_t(a) : t == Se ? samples + 4 * size_t(b) : edge + 4 * size_t(t - 1); };
    visit(k, 0, samples + 4 * size_t(p));
    for (uint32_t pos = 1; pos < S; ++pos) {
      const uint32_t x = p == a ? pos : S - pos, t = x / ratio, rem = x % ratio;
      float v[4];
      if (rem == 0) {
        const float* s0 = at(t);
        for (int ch = 0; ch < 4; ++ch) v[ch] = 0.0f + 1.0f * s0[ch];
      } else {
        const float w = float(rem) / float(ratio), w0 = 1 - w;
        const float *s0 = at(t), *s1 = at(t + 1);
        for (int ch = 0; ch < 4; ++ch) v[ch] = (0.0f + w0 * s0[ch]) + w * s1[ch];
      }
      visit(k, pos, v);
    }
  }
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
// The point taps of face f: interior slots into `interior` (4 floats each, in the face's interior
// sample order; with in_slots, each at its slot in the face's full slot array instead),
// boundary slots into `boundary` (4 floats at k * S + pos); either may be null (those taps are
// skipped).
void point_taps(const Mesh& mesh, const MeshColors& colors, const Image* images, size_t f, float* interior,
                float* boundary, bool in_slots = false);
// The point colors of the vertex and edge samples only (the seam), into ctx.colors.
void point_seam(SampleContext& ctx);

// Area colors into ctx.colors (sample_area.cpp says how). With `residual` or `mass` (for fit) it
// hands out the residual integrals and the lumped mass instead and leaves the point colors they
// were taken at in ctx.colors. Returns an empty vector.
std::vector<float> sample_area(SampleContext& ctx, std::vector<float>* residual, std::vector<float>* mass);

// y = M x, the lattice's mass matrix in the options' measure.
void apply_mass(SampleContext& ctx, const std::vector<float>& x, std::vector<float>& y);

// Fit: solves M c = b, b = M c_point + residual, given area's outputs: the point colors in
// ctx.colors, the residual integrals and the lumped mass (conjugate gradients from the point
// colors, first direction area's correction, lumped-mass preconditioner; with fit_iterations <= 0
// the area colors c_point + residual / mass), then clamped per channel into [ctx.clamp_lo,
// ctx.clamp_hi] (NaN to lo; stats.clamped counts the changed channels). `residual` and `mass`
// (inverted) are overwritten.
void sample_fit(SampleContext& ctx, std::vector<float>& residual, std::vector<float>& mass, SampleStats& stats);

}  // namespace meshcolors
