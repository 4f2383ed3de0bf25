// Internal: fast bilinear taps in a face's local texel frame.
// Per face, texel coordinates are split into a 64-bit integer origin and a small float offset,
// so UVs far from the origin (1e6 and beyond) keep their sub-texel precision while the inner
// loops stay in float. Texel centres are at integer coordinates in this frame (the -0.5 of the
// usual convention is folded into the origin).
#pragma once

#include <cmath>
#include <cstdint>

#include "srgb.h"

namespace meshcolors {

struct TexelFrame {
  int64_t x0 = 0, y0 = 0;  // integer origin in texels
  // Local texel coordinates of a UV, relative to the origin.
  void local(const Image& im, double u, double v, float* lx, float* ly) const {
    *lx = float(u * im.width - 0.5 - double(x0));
    *ly = float((1.0 - v) * im.height - 0.5 - double(y0));
  }
};

// A frame whose origin is the texel under UV (u, v), clamped to a range int64 holds.
inline TexelFrame texel_frame(const Image& im, double u, double v) {
  auto origin = [](double t) {
    if (!(t > -4e15)) t = -4e15;
    if (!(t < 4e15)) t = 4e15;
    return int64_t(std::floor(t));
  };
  TexelFrame f;
  f.x0 = origin(u * im.width - 0.5);
  f.y0 = origin((1.0 - v) * im.height - 0.5);
  return f;
}

inline void fetch_bilinear(const Image& im, const TexelFrame& frame, float lx, float ly, float out[4]) {
  // Offsets past 2^30 texels (a face spanning more than that in UV, where float holds no texel
  // precision anyway) are clamped, so the int conversion below stays defined (also for NaN).
  lx = std::fmin(std::fmax(lx, -0x1p30f), 0x1p30f);
  ly = std::fmin(std::fmax(ly, -0x1p30f), 0x1p30f);
  int ix = int(lx), iy = int(ly);
  ix -= lx < float(ix);  // floor without a libm call
  iy -= ly < float(iy);
  const float fx = lx - float(ix), fy = ly - float(iy);
  const int64_t gx = frame.x0 + ix, gy = frame.y0 + iy;
  if (im.interpolation != Interpolation::Linear || im.encoded != nullptr) {
    fetch_filtered(im, gx, gy, fx, fy, out);
    return;
  }
  int x0, x1, y0, y1;
  if (gx >= 0 && gx + 1 < im.width) x0 = int(gx), x1 = x0 + 1;
  else x0 = wrap_texel(gx, im.width, im.wrap_u), x1 = wrap_texel(gx + 1, im.width, im.wrap_u);
  if (gy >= 0 && gy + 1 < im.height) y0 = int(gy), y1 = y0 + 1;
  else y0 = wrap_texel(gy, im.height, im.wrap_v), y1 = wrap_texel(gy + 1, im.height, im.wrap_v);
  if ((x0 | x1 | y0 | y1) < 0) {  // Clip outside the image
    fetch_filtered(im, gx, gy, fx, fy, out);
    return;
  }
  const size_t w = size_t(im.width);
  const float* a = im.texels + 4 * (size_t(y0) * w + x0);
  const float* b = im.texels + 4 * (size_t(y0) * w + x1);
  const float* c = im.texels + 4 * (size_t(y1) * w + x0);
  const float* d = im.texels + 4 * (size_t(y1) * w + x1);
  for (int k = 0; k < 4; ++k) {
    const float top = a[k] + fx * (b[k] - a[k]);
    const float bottom = c[k] + fx * (d[k] - c[k]);
    out[k] = top + fy * (bottom - top);
  }
}

}  // namespace meshcolors
