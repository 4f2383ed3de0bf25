// Internal: the sRGB transfer function (IEC 61966-2-1).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "meshcolors/meshcolors.h"

namespace meshcolors {

// The exact curves (std::pow): the image loaders' tables and conversions. The encoded taps'
// decode, one per tap, is srgb_decode.h's table instead.
inline float srgb_to_linear(float v) {
  return v <= 0.04045f ? v / 12.92f : std::pow((v + 0.055f) / 1.055f, 2.4f);
}
inline float linear_to_srgb(float v) {
  if (!(v > 0)) return 0;
  return v <= 0.0031308f ? v * 12.92f : 1.055f * std::pow(v, 1.0f / 2.4f) - 0.055f;
}

// Whether taps of `im` interpolate its encoded copy (then decode_encoded each tap, srgb_decode.h).
inline bool filters_encoded(const Image& im) {
  return im.filter_space == FilterSpace::Encoded && im.encoded != nullptr;
}

// Texel index along an axis of n texels after the wrap mode (defined in image.cpp).
// Clip gives -1 outside the image (no texel there).
int wrap_texel(int64_t i, int n, Wrap wrap);

// A tap at texel-space point (gx + fx, gy + fy), texel centres at integers, fx and fy in [0, 1):
// the image's interpolation, wrap modes and filter space (defined in image.cpp).
void fetch_filtered(const Image& im, int64_t gx, int64_t gy, float fx, float fy, float out[4]);

}  // namespace meshcolors
