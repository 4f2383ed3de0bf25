// Resolution policies (SPEC 4): fixed, density (from the source texel density of each face) and
// error target (per face, the smallest S_f whose reconstruction error is under a threshold, so
// faces whose content is flat get S = 1).
#include <algorithm>
#include <cmath>
#include <string>

#include "error_measure.h"
#include "normal_map_error.h"
#include "raster.h"
#include "sampling.h"

namespace meshcolors {

namespace {

int density_level(const Mesh& mesh, size_t f, const Image& image, const SampleOptions& o) {
  const double texels = face_texel_extent(mesh, f, image) * o.density_scale;
  if (!(texels > 1)) return 0;
  const int r = int(std::ceil(std::log2(std::min(texels, 1e9)) - 1e-9));
  return std::clamp(r, 0, o.max_r);
}

// Texel centres the error-target estimate visits per face and level at most: larger footprints
// are measured on a regular subsample (for_each_covered_texel), so the cost per face is bounded.
constexpr uint64_t kEstimateTexels = uint64_t(1) << 18;

// RMSE of face f alone at S segments, its lattice from the face-restricted area integrals;
// +inf when the face covers texels but none could be visited (beyond 2^52 texels, or a sliver
// between the subsample's grid points): unknown, so the caller does not take it for flat.
// kNormalMap: the image is a tangent normal map, measured as texture_error does (each texel
// decoded at its centre, on the code scale).
template <bool kNormalMap>
double face_error(const Mesh& mesh, size_t f, uint32_t S, const Image& image, const SampleOptions& o,
                  std::vector<float>& num, std::vector<float>& den) {
  const uint32_t size = mesh.face_size(f);
  const uint64_t n = slot_count(size, S);
  num.resize(4 * n);
  den.resize(n);
  integrate_face(mesh, f, S, image, o, nullptr, num.data(), den.data(), face_weight_scale(mesh, f, image, o.weighting));
  for (uint64_t s = 0; s < n; ++s)
    for (int c = 0; c < 4; ++c) num[4 * s + c] = den[s] > 0 ? num[4 * s + c] / den[s] : 0.0f;
  ErrorSum sum;
  auto slot = [&](uint32_t i, uint32_t j, float v[4]) {
    const float* p = &num[4 * slot_index(size, S, i, j)];
    for (int c = 0; c < 4; ++c) v[c] = p[c];
  };
  uint64_t stride;
  if constexpr (kNormalMap) {
    stride = normal_map_texels(mesh, f, S, image, slot, sum, kEstimateTexels, kEstimateTexels);
  } else {
    stride = for_each_covered_texel(mesh, f, image, [&](int tx, int ty, double x, double y) {
      float value[4];
      evaluate_lattice(size, S, float(x), float(y), Filter::Linear, slot, value);
      sum.add(&image.texels[(size_t(ty) * image.width + tx) * 4], value);
    }, kEstimateTexels, kEstimateTexels);
  }
  if (sum.texels == 0 && stride != 1) return INFINITY;
  return sum.rmse();
}

// Out of line: with the normal-map measure inlined next to the color one, the color path compiled
// worse (+0.7% instructions for point at rmse:2 on spot, callgrind); this way -0.05% (noise).
[[gnu::noinline]] double normal_map_face_error(const Mesh& mesh, size_t f, uint32_t S, const Image& image,
                                               const SampleOptions& o, std::vector<float>& num,
                                               std::vector<float>& den) {
  return face_error<true>(mesh, f, S, image, o, num, den);
}

}  // namespace

void validate(const SampleOptions& o) {
  auto range = [](const char* name, int v, int lo, int hi) {
    if (v < lo || v > hi)
      throw Error(std::string(name) + " = " + std::to_string(v) + " is out of range [" + std::to_string(lo) + ", " +
                  std::to_string(hi) + "]");
  };
  range("r", o.fixed_r, 0, kMaxLevel);
  range("max_r", o.max_r, 0, kMaxLevel);
  range("max_quadrature", o.max_quadrature, 1, 1024);
  range("fit_iterations", o.fit_iterations, 0, 100000);
  range("threads", o.threads, 0, 65536);
  if (!(o.density_scale > 0) || !std::isfinite(o.density_scale)) throw Error("density_scale must be finite and > 0");
  if (!(o.target_rmse >= 0) || !std::isfinite(o.target_rmse)) throw Error("the error target must be finite and >= 0");
  if (!(o.supersample > 0) || !std::isfinite(o.supersample) || o.supersample > 64)
    throw Error("supersample must be in (0, 64]");
  if (!(o.fit_tolerance >= 0) || !std::isfinite(o.fit_tolerance)) throw Error("fit_tolerance must be finite and >= 0");
}

void validate_images(const Mesh& mesh, const Image* images, size_t image_count) {
  if (image_count == 0 || !images) throw Error("at least one image is needed");
  for (size_t f = 0; f < mesh.face_count(); ++f)
    if (size_t(mesh.face_image[f]) >= image_count)
      throw Error("face " + std::to_string(mesh.face_source[f]) + " uses image " + std::to_string(mesh.face_image[f]) +
                  " but only " + std::to_string(image_count) + " images were given");
  check_normal_maps(mesh, images, image_count);
}

void choose_levels_with_progress(const Mesh& mesh, const Image* images, size_t image_count, const SampleOptions& o,
                                 uint8_t* out, Progress& progress) {
  validate(o);
  validate_images(mesh, images, image_count);
  const size_t F = mesh.face_count();
  if (o.policy == Policy::Fixed) {
    std::fill(out, out + F, uint8_t(o.fixed_r));
    return;
  }
  if (o.policy == Policy::Density) {
    for (size_t f = 0; f < F; ++f) out[f] = uint8_t(density_level(mesh, f, images[mesh.face_image[f]], o));
    return;
  }
  progress.phase(0, 1);
  progress.report(0, 1);  // a first call (and a chance to cancel) before any face is measured
  progress.check();
  // One face per chunk: a face costs up to (max_r + 1) x (1024^2 quadrature sub-cells + 2^18 texels),
  // so progress (and a cancel) gets through after every face. Each face's level depends on that
  // face only, so the chunking does not change the result.
  parallel_for(F, 1, o.threads, [&](size_t begin, size_t end) {
    std::vector<float> num, den;
    for (size_t f = begin; f < end; ++f) {
      const Image& image = images[mesh.face_image[f]];
      const int hi = density_level(mesh, f, image, o);
      int r = 0;
      const bool normal_map = image.normal_map == NormalMap::Tangent;
      while (r < hi && !progress.cancelled() &&
             (normal_map ? normal_map_face_error(mesh, f, level_segments(r), image, o, num, den)
                         : face_error<false>(mesh, f, level_segments(r), image, o, num, den)) > o.target_rmse)
        ++r;
      out[f] = uint8_t(r);
    }
  }, &progress);
  progress.check();
}

void choose_levels(const Mesh& mesh, const Image* images, size_t image_count, const SampleOptions& options,
                   uint8_t* face_r_out) {
  Progress progress(&options.progress);
  choose_levels_with_progress(mesh, images, image_count, options, face_r_out, progress);
}

}  // namespace meshcolors
