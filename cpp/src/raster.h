// Internal: the source texels whose centres a face covers in UV space (SPEC 6).
#pragma once

#include "lattice.h"

namespace meshcolors {

// texture_error: faces whose bounding box holds more texel centres than this are subsampled (a
// face over a 2048^2 texture's whole area: evaluating every texel costs seconds per face), on
// about kFaceTexelSamples centres (statistically far more than an RMSE needs).
constexpr uint64_t kMaxFaceTexels = uint64_t(1) << 22;
constexpr uint64_t kFaceTexelSamples = uint64_t(1) << 18;

// Calls visit(texel_x, texel_y, x, y) for the texel centres inside face f's UV footprint: the
// texel index wrapped by the image's wrap mode (row 0 at the top) and the face coordinates of
// the centre (triangle: b1, b2; quad: u, v). Texels on a quad's inner diagonal are visited once.
// Returns the stride s of the visited grid: 1 when the footprint's bounding box holds at most
// `exact_limit` centres (every covered centre is visited); otherwise only the centres whose x and
// y are multiples of s = ceil(sqrt(box / samples)) (about `samples` of the box, each standing
// for s^2 texels). Returns 0, visiting nothing, when the footprint lies beyond 2^52 texels
// (no texel position is exact there).
template <class Visit>
uint64_t for_each_covered_texel(const Mesh& mesh, size_t f, const Image& image, const Visit& visit,
                                uint64_t exact_limit = kMaxFaceTexels, uint64_t samples = kFaceTexelSamples);

}  // namespace meshcolors

#include "raster.inl"
