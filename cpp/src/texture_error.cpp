// Texture-space error of a conversion (SPEC 6): every source texel the mesh covers against the
// mesh colors evaluated (linear) at the same surface point, on the 8-bit sRGB scale (normal maps:
// decoded into object space at the texel centre, on the code scale).
#include <cmath>
#include <limits>

#include "error_measure.h"
#include "normal_map_error.h"
#include "parallel.h"
#include "raster.h"

namespace meshcolors {

TextureError texture_error(const Mesh& mesh, const Image* images, size_t image_count, const MeshColors& colors,
                           int threads) {
  const size_t F = mesh.face_count();
  check_colors(mesh, colors);
  for (size_t f = 0; f < F; ++f)
    if (size_t(mesh.face_image[f]) >= image_count)
      throw Error("face " + std::to_string(mesh.face_source[f]) + " uses image " + std::to_string(mesh.face_image[f]) +
                  " but only " + std::to_string(image_count) + " images were given");
  check_normal_maps(mesh, images, image_count);
  std::vector<ErrorSum> per_face(F);
  std::vector<uint64_t> strides(F, 1);
  const float* samples = colors.colors.data();
  parallel_for(F, 32, threads, [&](size_t begin, size_t end) {
    for (size_t f = begin; f < end; ++f) {
      const Image& im = images[mesh.face_image[f]];
      const uint32_t size = mesh.face_size(f), S = level_segments(colors.face_r[f]);
      auto slot = [&](uint32_t i, uint32_t j, float v[4]) { slot_value(mesh, colors, samples, f, i, j, v); };
      // Faces over kMaxFaceTexels: a regular subsample, each texel standing for stride^2.
      if (im.normal_map == NormalMap::Tangent) {  // decoded at the texel centre, on the code scale
        strides[f] = normal_map_texels(mesh, f, S, im, [&](uint32_t i, uint32_t j, float v[4]) {
          slot_value(mesh, colors, samples, f, i, j, v);
        }, per_face[f], kMaxFaceTexels, kFaceTexelSamples);
        continue;
      }
      strides[f] = for_each_covered_texel(mesh, f, im, [&](int tx, int ty, double x, double y) {
        float value[4];
        evaluate_lattice(size, S, float(x), float(y), Filter::Linear, slot, value);
        per_face[f].add(&im.texels[(size_t(ty) * im.width + tx) * 4], value);
      }, kMaxFaceTexels, kFaceTexelSamples);
    }
  });
  TextureError out;
  double squared = 0, squared_linear = 0, weight = 0;
  for (size_t f = 0; f < F; ++f) {
    const double s2 = double(strides[f]) * double(strides[f]);
    squared += s2 * per_face[f].squared;
    squared_linear += s2 * per_face[f].squared_linear;
    weight += s2 * per_face[f].weight;
    out.texels += per_face[f].texels;
    out.max_abs = std::max(out.max_abs, per_face[f].max_abs);
    out.faces_skipped += strides[f] == 0;
    out.faces_subsampled += strides[f] > 1;
  }
  // Nothing measured while some face could not be: not a perfect score, an unknown one.
  const double none = out.faces_skipped ? std::numeric_limits<double>::quiet_NaN() : 0.0;
  out.rmse = weight > 0 ? std::sqrt(squared / (3.0 * weight)) : none;
  out.rmse_linear = weight > 0 ? std::sqrt(squared_linear / (3.0 * weight)) : none;
  out.psnr = out.rmse > 0 ? 20.0 * std::log10(255.0 / out.rmse)
             : out.rmse == 0 ? std::numeric_limits<double>::infinity() : out.rmse;
  return out;
}

}  // namespace meshcolors
