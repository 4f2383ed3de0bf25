// Internal: comparing colors on the 8-bit sRGB scale (SPEC 6).
#pragma once

#include <algorithm>
#include <cstdint>
#include <cstring>

#include "srgb.h"

namespace meshcolors {

// Linear premultiplied RGBA -> straight sRGB RGB in [0, 255].
inline void to_srgb8(const float* rgba, float out[3]) {
  const float a = rgba[3];
  for (int c = 0; c < 3; ++c) {
    const float straight = a > 1e-6f ? rgba[c] / a : 0.0f;
    out[c] = 255.0f * linear_to_srgb(std::clamp(straight, 0.0f, 1.0f));
  }
}

// to_srgb8 of source texels, remembered by the straight value's bits (direct-mapped; the value is
// to_srgb8's own, so results are unchanged): an 8-bit source holds at most 256 values per
// channel, so nearly every source std::pow becomes a lookup. std::pow was 30% of texture_error's
// instructions on the 4096^2 scan (6 per texel, 3 of them on the source: 91.1M -> 46.0M calls).
class Srgb8Cache {
 public:
  Srgb8Cache() {
    const float none = code(bits_float(kEmpty));  // what a hit on the empty key must give
    for (int i = 0; i < kSize; ++i) key_[i] = kEmpty, value_[i] = none;
  }
  void operator()(const float* rgba, float out[3]) {
    const float a = rgba[3];
    for (int c = 0; c < 3; ++c) {
      const float straight = a > 1e-6f ? rgba[c] / a : 0.0f;
      uint32_t bits;
      std::memcpy(&bits, &straight, 4);
      const uint32_t i = (bits * 2654435761u) >> (32 - kBits);
      if (key_[i] != bits) key_[i] = bits, value_[i] = code(straight);
      out[c] = value_[i];
    }
  }

 private:
  static constexpr int kBits = 12, kSize = 1 << kBits;
  static constexpr uint32_t kEmpty = 0xFFFFFFFFu;
  static float bits_float(uint32_t b) {
    float v;
    std::memcpy(&v, &b, 4);
    return v;
  }
  static float code(float straight) { return 255.0f * linear_to_srgb(std::clamp(straight, 0.0f, 1.0f)); }  // to_srgb8's
  uint32_t key_[kSize];
  float value_[kSize];
};

// Linear premultiplied RGBA -> straight codes in [0, 255], no transfer curve (non-color data).
inline void to_code8(const float* rgba, float out[3]) {
  const float a = rgba[3];
  for (int c = 0; c < 3; ++c) out[c] = 255.0f * std::clamp(a > 1e-6f ? rgba[c] / a : 0.0f, 0.0f, 1.0f);
}

// linear_to_srgb x 255 through a 4096-interval table with linear interpolation (the error-target
// estimate converts every texel at every level; std::pow there cost more than the lattice work).
// Its largest deviation from the exact curve is below 0.05 on the 0..255 scale.
// srgb8_table() is the table (4098 entries, 255 x linear_to_srgb(i / 4096)); srgb8_lookup reads
// it, for loops that fetch the table once (the function-local static's guard, tested on every
// call, was 2% of the estimate on spot).
inline const float* srgb8_table() {
  struct Table {
    float t[4098];
    Table() {
      for (int i = 0; i <= 4097; ++i) t[i] = 255.0f * linear_to_srgb(std::min(1.0f, float(i) / 4096.0f));
    }
  };
  static const Table table;
  return table.t;
}
inline float srgb8_lookup(const float* table, float v) {
  if (!(v > 0)) return 0;
  if (v >= 1) return 255.0f;
  const float x = v * 4096.0f;
  const int i = int(x);
  return table[i] + (x - float(i)) * (table[i + 1] - table[i]);
}

// Squared difference summed over RGB on the code scale between a source texel already in straight
// codes [0, 255] and a linear premultiplied RGBA value (non-color data: a tangent normal map's
// decoded object-space codes, measured as ErrorSum::add_codes does; the sRGB-scale twin is the
// estimate's srgb_error4 in levels.cpp).
inline double code_error(const float* source_code8, const float* rgba) {
  float v[3];
  to_code8(rgba, v);
  double sum = 0;
  for (int c = 0; c < 3; ++c) {
    const double d = double(source_code8[c]) - double(v[c]);
    sum += d * d;
  }
  return sum;
}

struct ErrorSum {
  double squared = 0;         // over channels, sRGB scale
  double squared_linear = 0;  // over channels, linear light x 255 (what fit minimises)
  double max_abs = 0;
  size_t texels = 0;   // texels compared
  double weight = 0;   // texels they stand for (a subsampled face's texel stands for stride^2)
  void add(const float* source_rgba, const float* mesh_rgba, double w = 1.0) {
    add_encoded(source_rgba, mesh_rgba, w, to_srgb8);
  }
  // The same for non-color data (normal maps): straight codes x 255, compared as they are.
  void add_codes(const float* source_rgba, const float* mesh_rgba, double w = 1.0) {
    add_encoded(source_rgba, mesh_rgba, w, to_code8);
  }
  // add() with the source's sRGB codes given (to_srgb8 of source_rgba, e.g. from Srgb8Cache).
  void add_srgb8(const float* source_srgb8, const float* source_rgba, const float* mesh_rgba, double w = 1.0) {
    float b[3];
    to_srgb8(mesh_rgba, b);
    accumulate(source_srgb8, b, source_rgba, mesh_rgba, w);
  }
  template <class Encode>
  void add_encoded(const float* source_rgba, const float* mesh_rgba, double w, Encode encode) {
    float a[3], b[3];
    encode(source_rgba, a);
    encode(mesh_rgba, b);
    accumulate(a, b, source_rgba, mesh_rgba, w);
  }
  void accumulate(const float* a, const float* b, const float* source_rgba, const float* mesh_rgba, double w) {
    for (int c = 0; c < 3; ++c) {
      const double l = 255.0 * (double(source_rgba[c]) - mesh_rgba[c]);
      squared_linear += w * l * l;
      const double d = double(a[c]) - b[c];
      squared += w * d * d;
      max_abs = std::max(max_abs, std::abs(d));
    }
    ++texels;
    weight += w;
  }
  double rmse() const { return texels ? std::sqrt(squared / (3.0 * weight)) : 0.0; }
};

}  // namespace meshcolors
