// Texture-space error of a conversion (SPEC 6): every source texel the mesh covers against the
// mesh colors evaluated (linear) at the same surface point, on the 8-bit sRGB scale (normal maps:
// decoded into object space at the texel centre, on the code scale).
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "error_measure.h"
#include "normal_map_error.h"
#include "parallel.h"
#include "raster.h"

namespace meshcolors {

namespace {

// One face's lattice as texture_error reads it: slot_value()'s values, with the boundary slots
// (vertices, edges, blends on a coarser edge) computed once per face into `boundary` (edge k,
// position 0..S) and the interior slots read in place. sample_ref() per lattice tap was 4.0G of
// the 19.3G instructions of texture_error on the 4096^2 scan (15.2M texels at S = 64 and 128);
// with evaluate() below and Srgb8Cache the call is 10.1G (1 thread, callgrind).
class FaceLattice {
 public:
  FaceLattice(const Mesh& mesh, const MeshColors& colors, const float* samples, size_t f, std::vector<float>& boundary)
      : size_(mesh.face_size(f)), S_(level_segments(colors.face_r[f])),
        interior_(samples + 4 * (colors.face_base() + colors.face_first[f])) {
    boundary.resize(size_t(size_) * (S_ + 1) * 4);
    for (uint32_t k = 0; k < size_; ++k)
      for (uint32_t pos = 0; pos <= S_; ++pos) {
        uint32_t i, j;
        edge_lattice(size_, S_, k, pos, &i, &j);
        slot_value(mesh, colors, samples, f, i, j, &boundary[(size_t(k) * (S_ + 1) + pos) * 4]);
      }
    boundary_ = boundary.data();
  }
  uint32_t size() const { return size_; }
  uint32_t segments() const { return S_; }

  // slot_value(i, j): 0 + 1 * s of an interior sample, as slot_value sums it (the boundary values
  // are slot_value's own, which that leaves as they are: a sum from +0 is never -0).
  void slot(uint32_t i, uint32_t j, float v[4]) const {
    const float* s = at(i, j);
    for (int c = 0; c < 4; ++c) v[c] = 0.0f + 1.0f * s[c];
  }

  // evaluate_lattice(size, S, xf, yf, Filter::Linear, slot, out), the same operations in the same
  // order, for the raster's coordinates (finite): floor is the conversion's truncation there
  // (X, Y >= 0; floor was a libm call per coordinate), and the cell's three or four slots are
  // addressed directly when all are interior.
  void evaluate(float xf, float yf, float out[4]) const {
    if (std::isnan(xf) || std::isnan(yf)) {
      for (int c = 0; c < 4; ++c) out[c] = std::numeric_limits<float>::quiet_NaN();
      return;
    }
    double x = std::clamp(double(xf), 0.0, 1.0), y = std::clamp(double(yf), 0.0, 1.0);
    const uint32_t S = S_;
    const float* p[4];
    double w[4];
    int n;
    if (size_ == 3) {
      if (x + y > 1) {
        const double s = x + y;
        x /= s;
        y /= s;
      }
      const double X = x * S, Y = y * S;
      const int64_t Si = S;
      const int64_t i = std::min<int64_t>(int64_t(X), Si - 1);
      const int64_t j = std::min<int64_t>(int64_t(Y), Si - 1 - i);
      const double fx = X - double(i), fy = Y - double(j);
      const uint32_t a = uint32_t(i), b = uint32_t(j);
      n = 3;
      if (i + j == Si - 1 || fx + fy <= 1) {
        w[0] = 1 - fx - fy, w[1] = fx, w[2] = fy;
        if (a >= 1 && b >= 1 && a + b + 1 <= S - 1) {
          const float* r0 = row(b);
          p[0] = r0 + 4 * (a - 1), p[1] = r0 + 4 * a, p[2] = row(b + 1) + 4 * (a - 1);
        } else {
          p[0] = at(a, b), p[1] = at(a + 1, b), p[2] = at(a, b + 1);
        }
      } else {
        w[0] = fx + fy - 1, w[1] = 1 - fx, w[2] = 1 - fy;
        if (a >= 1 && b >= 1 && a + b + 2 <= S - 1) {
          const float* r1 = row(b + 1);
          p[0] = r1 + 4 * a, p[1] = r1 + 4 * (a - 1), p[2] = row(b) + 4 * a;
        } else {
          p[0] = at(a + 1, b + 1), p[1] = at(a, b + 1), p[2] = at(a + 1, b);
        }
      }
    } else {
      x = std::min(x, 1.0);
      y = std::min(y, 1.0);
      const double X = x * S, Y = y * S;
      const int64_t i = std::min<int64_t>(int64_t(X), int64_t(S) - 1);
      const int64_t j = std::min<int64_t>(int64_t(Y), int64_t(S) - 1);
      const double fx = X - double(i), fy = Y - double(j);
      const uint32_t a = uint32_t(i), b = uint32_t(j);
      n = 4;
      w[0] = (1 - fx) * (1 - fy), w[1] = fx * (1 - fy), w[2] = fx * fy, w[3] = (1 - fx) * fy;
      if (a >= 1 && b >= 1 && a + 1 <= S - 1 && b + 1 <= S - 1) {
        const float *r0 = row(b), *r1 = row(b + 1);
        p[0] = r0 + 4 * (a - 1), p[1] = r0 + 4 * a, p[2] = r1 + 4 * a, p[3] = r1 + 4 * (a - 1);
      } else {
        p[0] = at(a, b), p[1] = at(a + 1, b), p[2] = at(a + 1, b + 1), p[3] = at(a, b + 1);
      }
    }
    double total = 0;
    for (int k = 0; k < n; ++k) total += (w[k] = std::max(w[k], 0.0));
    float acc[4] = {0, 0, 0, 0};  // a local sum (out may alias the samples for the compiler)
    for (int k = 0; k < n; ++k) {
      if (w[k] == 0) continue;
      const float wk = float(w[k] / total);
      for (int c = 0; c < 4; ++c) acc[c] += wk * (0.0f + 1.0f * p[k][c]);
    }
    for (int c = 0; c < 4; ++c) out[c] = acc[c];
  }

 private:
  // Interior slot (1, j) (interior_index's row start).
  const float* row(uint32_t j) const { return interior_ + 4 * interior_index(size_, S_, 1, j); }
  // Slot (i, j)'s stored value: boundary_position()'s cases, inline.
  const float* at(uint32_t i, uint32_t j) const {
    const uint32_t S = S_;
    uint32_t k, pos;
    if (j == 0) k = 0, pos = i;
    else if (size_ == 3 ? i + j == S : i == S) k = 1, pos = j;
    else if (size_ == 3 ? i == 0 : j == S) k = 2, pos = size_ == 3 ? S - j : S - i;
    else if (size_ == 4 && i == 0) k = 3, pos = S - j;
    else return interior_ + 4 * interior_index(size_, S, i, j);
    return boundary_ + (size_t(k) * (S + 1) + pos) * 4;
  }
  uint32_t size_, S_;
  const float* interior_;
  const float* boundary_ = nullptr;
};

}  // namespace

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
    Srgb8Cache source_srgb8;
    std::vector<float> boundary;
    for (size_t f = begin; f < end; ++f) {
      const Image& im = images[mesh.face_image[f]];
      const FaceLattice lattice(mesh, colors, samples, f, boundary);
      auto slot = [&](uint32_t i, uint32_t j, float v[4]) { lattice.slot(i, j, v); };
      // Faces over kMaxFaceTexels: a regular subsample, each texel standing for stride^2.
      if (im.normal_map == NormalMap::Tangent) {  // decoded at the texel centre, on the code scale
        strides[f] = normal_map_texels(mesh, f, lattice.segments(), im, slot, per_face[f], kMaxFaceTexels, kFaceTexelSamples);
        continue;
      }
      strides[f] = for_each_covered_texel(mesh, f, im, [&](int tx, int ty, double x, double y) {
        float value[4], source[3];
        lattice.evaluate(float(x), float(y), value);
        const float* t = &im.texels[(size_t(ty) * im.width + tx) * 4];
        source_srgb8(t, source);
        per_face[f].add_srgb8(source, t, value);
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
