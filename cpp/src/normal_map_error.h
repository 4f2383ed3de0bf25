// Internal: measuring a tangent normal map's texels (texture_error and the error-target policy).
#pragma once

#include "error_measure.h"
#include "normal_map.h"
#include "raster.h"

namespace meshcolors {

// For the texels whose centres face f covers (for_each_covered_texel with exact_limit, samples),
// each texel decoded with the face's tangent frame at its centre into the object-space codes the
// samplers store, against slot's lattice at S segments evaluated there (linear), on the code
// scale (ErrorSum::add_codes). Returns the stride, as for_each_covered_texel does.
// Out of line (noinline), so that the callers' color loops compile as they did without it
// (inlined next to them it cost the color path +0.7% instructions for the error target on spot).
template <class Slot>
[[gnu::noinline]] uint64_t normal_map_texels(const Mesh& mesh, size_t f, uint32_t S, const Image& image,
                                             const Slot& slot, ErrorSum& sum, uint64_t exact_limit,
                                             uint64_t samples) {
  const uint32_t size = mesh.face_size(f);
  const FaceTangentFrame frame = face_tangent_frame(mesh, f);
  return for_each_covered_texel(mesh, f, image, [&](int tx, int ty, double x, double y) {
    float value[4];
    evaluate_lattice(size, S, float(x), float(y), Filter::Linear, slot, value);
    const float* t = &image.texels[(size_t(ty) * image.width + tx) * 4];
    float source[4] = {t[0], t[1], t[2], t[3]};
    decode_tangent_normal(frame, float(x), float(y), source);
    sum.add_codes(source, value);
  }, exact_limit, samples);
}

}  // namespace meshcolors
