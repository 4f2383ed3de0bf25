// Internal: fast bilinear taps in a face's local texel frame.
// Per face, texel coordinates are split into a 64-bit integer origin and a small float offset,
// so UVs far from the origin (1e6 and beyond) keep their sub-texel precision while the inner
// loops stay in float. Texel centres are at integer coordinates in this frame (the -0.5 of the
// usual convention is folded into the origin).
#pragma once

#include <cmath>
#include <cstdint>
#include <cstring>

#include <glm/glm.hpp>

#include "meshcolors/meshcolors.h"
#include "simd4.h"
#include "srgb.h"
#include "srgb_decode.h"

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

// Face f's frame (its origin the texel under the first corner's UV, so every tap of the face has
// small local coordinates) and its corners in that frame, c[0 .. face_size).
inline TexelFrame face_texel_corners(const Mesh& mesh, size_t f, const Image& image, glm::vec2* c) {
  const float* t0 = mesh.uv(mesh.corner(f, 0));
  const TexelFrame frame = texel_frame(image, t0[0], t0[1]);
  for (uint32_t k = 0; k < mesh.face_size(f); ++k) {
    const float* t = mesh.uv(mesh.corner(f, k));
    frame.local(image, t[0], t[1], &c[k].x, &c[k].y);
  }
  return frame;
}

// The point at face coordinates (x, y) of a face of `size` corners c (as face_texel_corners gives
// them): barycentric on a triangle (x, y the weights of corners 1 and 2), bilinear on a quad.
inline glm::vec2 face_point(const glm::vec2* c, uint32_t size, float x, float y) {
  return size == 3 ? c[0] + x * (c[1] - c[0]) + y * (c[2] - c[0])
                   : (1 - x) * (1 - y) * c[0] + x * (1 - y) * c[1] + x * y * c[2] + (1 - x) * y * c[3];
}

inline void fetch_bilinear(const Image& im, const TexelFrame& frame, float lx, float ly, float out[4]) {
  // Offsets past 2^30 texels (a face spanning more than that in UV, where float holds no texel
  // precision anyway) are clamped, so the int conversion below stays defined (also for NaN).
  // (Comparisons, not fmin/fmax: those are libm calls here, 20 instructions of a ~190 tap.)
  lx = lx > -0x1p30f ? (lx < 0x1p30f ? lx : 0x1p30f) : -0x1p30f;  // NaN -> -2^30
  ly = ly > -0x1p30f ? (ly < 0x1p30f ? ly : 0x1p30f) : -0x1p30f;
  int ix = int(lx), iy = int(ly);
  ix -= lx < float(ix);  // floor without a libm call
  iy -= ly < float(iy);
  const float fx = lx - float(ix), fy = ly - float(iy);
  const int64_t gx = frame.x0 + ix, gy = frame.y0 + iy;
  if (im.interpolation != Interpolation::Linear) {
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
  // An encoded image's taps too (fetch_filtered's bilinear on its encoded copy, then its decode:
  // the same operations, so the same values).
  const bool encoded = filters_encoded(im);
  const float* src = encoded ? im.encoded : im.texels;
  const size_t w = size_t(im.width);
  const float* a = src + 4 * (size_t(y0) * w + x0);
  const float* b = src + 4 * (size_t(y0) * w + x1);
  const float* c = src + 4 * (size_t(y1) * w + x0);
  const float* d = src + 4 * (size_t(y1) * w + x1);
  for (int k = 0; k < 4; ++k) {
    const float top = a[k] + fx * (b[k] - a[k]);
    const float bottom = c[k] + fx * (d[k] - c[k]);
    out[k] = top + fy * (bottom - top);
  }
  if (encoded) decode_encoded(out);
}

// The fast path of a face (issue 13): a Linear image, and every point of the face (its local
// corners' bounding box, lo and hi, in `frame`) a margin inside the texel centres' square
// [0, width - 1] x [0, height - 1], so no tap needs a wrap or a clip. Taps of such a face may use
// fetch_inside on tap_texels(im), then decode_encoded where filters_encoded(im) (InsideTaps4 does
// both). The margin (1/64 texel) is far above the rounding of points interpolated between the
// corners (faces are at most 65536 texels across here).
inline bool face_inside(const Image& im, const TexelFrame& frame, float lo_x, float lo_y, float hi_x, float hi_y) {
  if (im.interpolation != Interpolation::Linear) return false;
  constexpr double margin = 1.0 / 64;
  return double(lo_x) + double(frame.x0) >= margin && double(lo_y) + double(frame.y0) >= margin &&
         double(hi_x) + double(frame.x0) <= im.width - 1 - margin &&
         double(hi_y) + double(frame.y0) <= im.height - 1 - margin;
}

// face_inside for a face whose corners in `frame` are c[0 .. size) (face_texel_corners): their
// bounding box, taken corner by corner from c[0].
inline bool corners_inside(const Image& im, const TexelFrame& frame, const glm::vec2* c, uint32_t size) {
  glm::vec2 lo = c[0], hi = c[0];
  for (uint32_t k = 1; k < size; ++k) lo = glm::min(lo, c[k]), hi = glm::max(hi, c[k]);
  return face_inside(im, frame, lo.x, lo.y, hi.x, hi.y);
}

// The texels a Linear image's taps interpolate: the encoded copy of a FilterSpace::Encoded image
// (each tap then decoded: decode_encoded), else the linear texels.
inline const float* tap_texels(const Image& im) { return filters_encoded(im) ? im.encoded : im.texels; }

// fetch_bilinear for a face that face_inside accepted: no clamp, wrap or filter test per tap.
// `origin` is the texel index of the frame's origin, frame.y0 * width + frame.x0 (the taps'
// texel indices are origin + iy * width + ix, all inside the image). Same values as
// fetch_bilinear.
inline f4 fetch_inside4(const float* texels, int64_t width, int64_t origin, float lx, float ly) {
  int ix = int(lx), iy = int(ly);
  ix -= lx < float(ix);
  iy -= ly < float(iy);
  const float fx = lx - float(ix), fy = ly - float(iy);
  const float* a = texels + 4 * (origin + int64_t(iy) * width + ix);
  const float* c = a + 4 * width;
  const f4 A = load4(a), B = load4(a + 4), C = load4(c), D = load4(c + 4);
  const f4 top = A + fx * (B - A), bottom = C + fx * (D - C);
  return top + fy * (bottom - top);
}
inline void fetch_inside(const float* texels, int64_t width, int64_t origin, float lx, float ly, float* out) {
  store4(out, fetch_inside4(texels, width, origin, lx, ly));
}

// Four fetch_inside4 taps at once, at (X[k], Y[k]), into out[k]: the floors, fractions and
// texel indices of the four points computed in vector lanes (cvttps2dq and friends) instead of
// one scalar chain per tap; lane for lane the same arithmetic, so the same values as four
// fetch_inside4 calls. Every lane must be a point of a face that face_inside accepted (callers
// put a safe point of the face in the lanes they do not use). Where the lanes are used at once
// (the point rows, the multi-point residual) it takes fewer instructions than four scalar taps; in
// the centroid residual, which consumes the taps one by one, it took more (sample_area.cpp).
inline void fetch_inside_x4(const float* texels, int64_t width, int64_t origin, f4 X, f4 Y, f4 out[4]) {
  i4 ix = __builtin_convertvector(X, i4), iy = __builtin_convertvector(Y, i4);  // truncation = int(x)
  ix += X < __builtin_convertvector(ix, f4);  // -1 in the lanes below their truncation: floor
  iy += Y < __builtin_convertvector(iy, f4);
  const f4 FX = X - __builtin_convertvector(ix, f4), FY = Y - __builtin_convertvector(iy, f4);
  const int64_t row = 4 * width;
  for (int k = 0; k < 4; ++k) {
    const float* a = texels + 4 * (origin + int64_t(iy[k]) * width + ix[k]);
    const float* c = a + row;
    const f4 A = load4(a), B = load4(a + 4), C = load4(c), D = load4(c + 4);
    const float fx = FX[k], fy = FY[k];
    const f4 top = A + fx * (B - A), bottom = C + fx * (D - C);
    out[k] = top + fy * (bottom - top);
  }
}

// Whether fetch_inside_x4_small may tap `im`: every float index of its texels (4 per texel) fits
// in int32, so the taps' indices are computed in vector lanes.
inline bool small_texels(const Image& im) { return 4.0 * double(im.width) * double(im.height) < 2147483648.0; }

// fetch_inside_x4 for an image that small_texels accepts: the texel indices too in vector lanes
// (origin4 = 4 * origin, width4 = 4 * width: float indices), so each tap's address is one lane
// read instead of a scalar multiply-add chain per tap (that chain was ~14 of a tap's ~50
// instructions in the point rows on spot). The same taps, so the same values as fetch_inside_x4.
inline void fetch_inside_x4_small(const float* texels, int32_t width4, int32_t origin4, f4 X, f4 Y, f4 out[4]) {
  i4 ix = __builtin_convertvector(X, i4), iy = __builtin_convertvector(Y, i4);  // truncation = int(x)
  ix += X < __builtin_convertvector(ix, f4);  // -1 in the lanes below their truncation: floor
  iy += Y < __builtin_convertvector(iy, f4);
  const f4 FX = X - __builtin_convertvector(ix, f4), FY = Y - __builtin_convertvector(iy, f4);
  // Inside the image, so every index is in [0, 4 * width * height) and fits (small_texels).
  const u4 index = (u4)(origin4 + iy * width4 + ix * 4);
  for (int k = 0; k < 4; ++k) {
    const float* a = texels + index[k];
    const float* c = a + width4;
    const f4 A = load4(a), B = load4(a + 4), C = load4(c), D = load4(c + 4);
    const float fx = FX[k], fy = FY[k];
    const f4 top = A + fx * (B - A), bottom = C + fx * (D - C);
    out[k] = top + fy * (bottom - top);
  }
}

// Four inside taps in one face's window (texels at `origin` of image `im`, which face_inside
// accepted): fetch_inside_x4_small where small_texels allows it, else fetch_inside_x4; Encoded
// (for an image that filters_encoded) on its encoded copy, each tap then decoded
// (decode_encoded_x4). The small choice is made once per face, the encoded one by the caller (a
// template argument: a test per call cost the linear point call on spot 146.5 M -> 153.2 M
// instructions); the same taps and values as fetch_bilinear's.
template <bool Encoded = false>
struct InsideTaps4 {
  const float* texels;
  int64_t width, origin;
  int32_t width4, origin4;
  bool small;
  InsideTaps4(const Image& im, int64_t origin_)
      : texels(Encoded ? im.encoded : im.texels), width(im.width), origin(origin_), width4(int32_t(4 * im.width)),
        origin4(int32_t(4 * origin_)), small(small_texels(im)) {}
  __attribute__((always_inline)) void operator()(f4 X, f4 Y, f4 out[4]) const {
    if (small) fetch_inside_x4_small(texels, width4, origin4, X, Y, out);
    else fetch_inside_x4(texels, width, origin, X, Y, out);
    if (Encoded) decode_encoded_x4(out);
  }
};

// One inside tap (fetch_inside) of image `im` for a face that face_inside accepted, decoded
// where the image filters encoded: fetch_bilinear's value.
inline void fetch_inside_decoded(const Image& im, int64_t origin, float lx, float ly, float* out) {
  if (!filters_encoded(im)) return fetch_inside(im.texels, im.width, origin, lx, ly, out);
  store4(out, decode_encoded4(fetch_inside4(im.encoded, im.width, origin, lx, ly)));
}

}  // namespace meshcolors
