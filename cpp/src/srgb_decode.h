// Internal: the encoded taps' decode (FilterSpace::Encoded, the add-on's path for 8-bit sRGB
// images): premultiplied sRGB codes back to linear light through a table, not std::pow per
// channel (glibc's powf was 52% of the encoded point call on spot; issue 13). Callgrind, spot at
// density, 1 thread, bench/kernels.py --filter-space encoded: point 1,023.5M -> 323.6M
// instructions, area 4,660.5M -> 2,721.7M (the encoded area walk itself was ~2,400M: with the
// decode made free it took 2,404.5M; since then triangles take residual_triangle_inside, area
// 1,137.6M); colors within 4.8e-7 of the std::pow decode's.
#pragma once

#include <cmath>
#include <cstdint>
#if defined(__SSE__)
#include <xmmintrin.h>
#endif

#include "simd4.h"
#include "srgb.h"

namespace meshcolors {

// srgb_to_linear4's table: the curve's power segment ((x + 0.055) / 1.055)^2.4, in double rounded
// to float, at x = i / 4080 for i = 0 .. 4081 (4080 = 16 x 255: sixteen intervals per 8-bit code;
// node 4081, past 1, is the right end of the interval that 1 starts, read there with weight 0).
// 16 KB, L1-resident. Built once: a function-local static (thread-safe); callers fetch it once
// per call, not per channel.
struct SrgbDecodeTable {
  static constexpr int kSteps = 4080;
  float t[kSteps + 2];
  SrgbDecodeTable() {
    for (int i = 0; i <= kSteps + 1; ++i) t[i] = float(std::pow((double(i) / kSteps + 0.055) / 1.055, 2.4));
  }
};
inline const float* srgb_decode_table() {
  static const SrgbDecodeTable table;
  return table.t;
}

// srgb_to_linear4's rare lanes: r with srgb_to_linear(x) in the lanes of `mask`. Out of line, so
// the std::pow calls spill nothing on srgb_to_linear4's path.
__attribute__((noinline, cold)) inline f4 srgb_to_linear_lanes(f4 x, f4 r, i4 mask) {
  for (int k = 0; k < 4; ++k)
    if (mask[k]) r[k] = srgb_to_linear(x[k]);
  return r;
}

// srgb_to_linear of the four lanes of x, each >= 0, -0 or NaN (the decode's code / alpha after its
// max with 0), `table` = srgb_decode_table():
// - x <= 0.04045: x / 12.92, srgb_to_linear's linear segment (the same values);
// - 0.04045 < x <= 1: linear interpolation between the table's nodes around x;
// - x > 1 (an interpolated quotient's rounding, or an sRGB float image above 1) and NaN:
//   srgb_to_linear itself in those lanes (rare, so a lane test and no std::pow otherwise).
// Lane by lane, so every lane gives the same value for the same x: decode_encoded (the scalar
// taps) and the four-tap kernels stay bit-identical.
// The interval's fraction is x * 4080 - i exactly: x = xh + xl with xh x's 16 leading significant
// bits, so xh * 4080 (16 + 8 bits), xl * 4080 and xh * 4080 - i are exact floats and the sum is
// rounded once. The rounded product's own fraction (x * 4080 near 4080 keeps 12 fraction bits)
// is off by up to 2.4e-4 of an interval: with it the max abs error was 1.4e-7 (measured).
// Measured against the curve in double at x (test SrgbDecode.MatchesCurve: 10M stratified x in
// [0, 1], every k / 255, every node, 3 float neighbours of each): max abs error 8.0e-8 (the
// node's rounding, 3e-8, the sum's, 3e-8, and the interpolation's h^2/8 f'' = 2.3e-8 near 1);
// max relative error above 0.04045 2.8e-6, at x = 0.0406 (the interpolation's 8.7e-9 on a value
// of 0.0031). std::pow in float, the decode before: 2.4e-7 abs (the rounding of (x + 0.055) /
// 1.055, times 2.4), 4.0e-7 relative. At the codes x = k / 255.0f the decode is not exactly the
// loader's srgb_to_linear(k / 255.0f) (64 of 256 equal, the rest within 1.8e-7: that float pow's
// own error); interpolating the rounded fraction between nodes set to the loader's values would
// match it at the codes, at 2.7e-7 max abs error elsewhere (measured), so it was not taken.
inline f4 srgb_to_linear4(const float* table, f4 x) {
  const f4 zero = {0, 0, 0, 0}, one = {1, 1, 1, 1};
  const f4 xc = max4(min4(x, one), zero);  // NaN -> 1, -0 -> 0: an index in the table
  const i4 i = __builtin_convertvector(xc * float(SrgbDecodeTable::kSteps), i4);  // >= 0: floor
  const f4 xh = (f4)((i4)xc & -256), xl = xc - xh;  // -256: all but the 8 last mantissa bits
  const f4 f = (xh * float(SrgbDecodeTable::kSteps) - __builtin_convertvector(i, f4)) + xl * float(SrgbDecodeTable::kSteps);
  const u4 n = (u4)i;  // unsigned: the lane reads need no sign extension
#if defined(__SSE__)
  // Nodes n and n + 1 are adjacent: one 8-byte load per lane, then two shuffles split them.
  const __m128 p01 = _mm_loadh_pi(_mm_loadl_pi(_mm_setzero_ps(), (const __m64*)(table + n[0])), (const __m64*)(table + n[1]));
  const __m128 p23 = _mm_loadh_pi(_mm_loadl_pi(_mm_setzero_ps(), (const __m64*)(table + n[2])), (const __m64*)(table + n[3]));
  const f4 lo = (f4)_mm_shuffle_ps(p01, p23, _MM_SHUFFLE(2, 0, 2, 0));
  const f4 hi = (f4)_mm_shuffle_ps(p01, p23, _MM_SHUFFLE(3, 1, 3, 1));
#else
  const f4 lo = {table[n[0]], table[n[1]], table[n[2]], table[n[3]]};
  const f4 hi = {table[n[0] + 1], table[n[1] + 1], table[n[2] + 1], table[n[3] + 1]};
#endif
  f4 r = lo + f * (hi - lo);
  r = x <= 0.04045f ? x / 12.92f : r;
#if defined(__SSE__)
  const i4 exact = (i4)_mm_cmpnle_ps((__m128)x, (__m128)one);  // above 1, or NaN
  if (_mm_movemask_ps((__m128)exact)) r = srgb_to_linear_lanes(x, r, exact);
#else
  const i4 exact = ~(x <= one);  // above 1, or NaN
  if (exact[0] | exact[1] | exact[2] | exact[3]) r = srgb_to_linear_lanes(x, r, exact);
#endif
  return r;
}

// Premultiplied sRGB codes (a tap of Image::encoded) back to linear light, premultiplied: what
// fetch_filtered does to each tap of a FilterSpace::Encoded image (and fetch_bilinear's general
// tap). Colour = srgb_to_linear4(max(code / alpha, 0)) x alpha, 0 where !(alpha > 0); alpha kept.
inline void decode_encoded(float v[4]) {
  const float a = v[3];
  if (!(a > 0)) {
    v[0] = v[1] = v[2] = 0;
    return;
  }
  const f4 zero = {0, 0, 0, 0};
  const f4 x = max4(zero, f4{v[0] / a, v[1] / a, v[2] / a, 0});  // std::max(x, 0.0f), -0 and NaN kept
  const f4 r = srgb_to_linear4(srgb_decode_table(), x);
  for (int c = 0; c < 3; ++c) v[c] = r[c] * a;
}

// decode_encoded on a tap held in a vector (alpha in lane 3, kept): the same operations per
// channel, so the same values.
inline f4 decode_encoded4(f4 v) {
  const float a = v[3];
  if (!(a > 0)) return f4{0, 0, 0, a};
  const f4 zero = {0, 0, 0, 0};
  f4 x = max4(zero, v / a);  // std::max(x, 0.0f), -0 and NaN kept
  x = (f4)((i4)x & i4{-1, -1, -1, 0});  // alpha's lane: not decoded (0, the table's cheap lane)
  f4 r = srgb_to_linear4(srgb_decode_table(), x) * a;
  r[3] = a;
  return r;
}

// decode_encoded4 on four taps at once: the taps transposed to channel vectors, so each
// channel's division, max, decode and product take one vector operation for the four taps; lane
// for lane the same operations as decode_encoded, so the same values. Lanes of taps whose alpha
// is not > 0 decode 0 (not their NaN quotient, which would take srgb_to_linear4's exact lane).
inline void decode_encoded_x4(f4 v[4]) {
  f4 R = v[0], G = v[1], B = v[2], A = v[3];
#if defined(__SSE__)
  _MM_TRANSPOSE4_PS(R, G, B, A);
#else
  R = f4{v[0][0], v[1][0], v[2][0], v[3][0]}, G = f4{v[0][1], v[1][1], v[2][1], v[3][1]};
  B = f4{v[0][2], v[1][2], v[2][2], v[3][2]}, A = f4{v[0][3], v[1][3], v[2][3], v[3][3]};
#endif
  const float* table = srgb_decode_table();
  const f4 zero = {0, 0, 0, 0};
  const i4 live = A > zero;  // !(a > 0): the colour is 0 (NaN alpha included)
  f4 C[3] = {R, G, B};
  for (int c = 0; c < 3; ++c) {
    const f4 x = (f4)((i4)max4(zero, C[c] / A) & live);  // std::max(x, 0.0f); 0 in dead lanes
    C[c] = live ? srgb_to_linear4(table, x) * A : zero;
  }
  R = C[0], G = C[1], B = C[2];
#if defined(__SSE__)
  _MM_TRANSPOSE4_PS(R, G, B, A);
  v[0] = R, v[1] = G, v[2] = B, v[3] = A;
#else
  for (int k = 0; k < 4; ++k) v[k] = f4{R[k], G[k], B[k], A[k]};
#endif
}

}  // namespace meshcolors
