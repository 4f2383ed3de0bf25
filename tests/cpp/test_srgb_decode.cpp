// The encoded taps' decode (srgb_decode.h): its table against the sRGB curve in double, and
// srgb_to_linear's own values where it defers to it (the linear segment, above 1, NaN).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

#include "srgb_decode.h"

using namespace meshcolors;

namespace {

// The curve (IEC 61966-2-1) at float x, in double.
double curve(double x) { return x <= 0.04045 ? x / 12.92 : std::pow((x + 0.055) / 1.055, 2.4); }

// srgb_to_linear4 of each x, four at a time, the values rotated through the lanes.
std::vector<float> decode_all(const std::vector<float>& xs) {
  const float* table = srgb_decode_table();
  std::vector<float> out(xs.size());
  for (size_t k = 0; k < xs.size(); k += 4) {
    f4 x = {0, 0, 0, 0};
    const size_t n = std::min<size_t>(4, xs.size() - k);
    const size_t rot = (k / 4) % 4;
    for (size_t j = 0; j < n; ++j) x[(j + rot) % 4] = xs[k + j];
    const f4 r = srgb_to_linear4(table, x);
    for (size_t j = 0; j < n; ++j) out[k + j] = r[(j + rot) % 4];
  }
  return out;
}

void push_with_neighbours(std::vector<float>& xs, float x) {
  xs.push_back(x);
  float up = x, down = x;
  for (int j = 0; j < 3; ++j) {
    up = std::nextafter(up, 2.0f), down = std::nextafter(down, -1.0f);
    xs.push_back(up);
    if (down >= 0) xs.push_back(down);
  }
}

}  // namespace

TEST(SrgbDecode, MatchesCurve) {
  // 10M stratified points in [0, 1] (one uniform draw per stratum), every code k / 255 and every
  // table node i / 4080, each with its 3 float neighbours either side.
  std::vector<float> xs;
  const int strata = 10000000;
  xs.reserve(strata + 7 * (256 + SrgbDecodeTable::kSteps + 1));
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(0, 1);
  for (int s = 0; s < strata; ++s) xs.push_back(float((s + u(rng)) / strata));
  for (int k = 0; k <= 255; ++k) push_with_neighbours(xs, k / 255.0f);
  for (int i = 0; i <= SrgbDecodeTable::kSteps; ++i) push_with_neighbours(xs, float(i) / SrgbDecodeTable::kSteps);
  const std::vector<float> got = decode_all(xs);
  double max_abs = 0, max_rel = 0, at_abs = 0, at_rel = 0;
  for (size_t k = 0; k < xs.size(); ++k) {
    const float x = xs[k];
    if (!(x <= 1)) {  // a neighbour above 1: srgb_to_linear's value (below)
      ASSERT_EQ(got[k], srgb_to_linear(x)) << x;
      continue;
    }
    if (x <= 0.04045f) {  // the linear segment: srgb_to_linear's own division
      ASSERT_EQ(got[k], srgb_to_linear(x)) << x;
      continue;
    }
    const double want = curve(x), err = std::abs(double(got[k]) - want);
    if (err > max_abs) max_abs = err, at_abs = x;
    if (err / want > max_rel) max_rel = err / want, at_rel = x;
  }
  std::printf("srgb_to_linear4: max abs error %.3g at %.7g, max relative error above 0.04045 %.3g at %.7g\n",
              max_abs, at_abs, max_rel, at_rel);
  // Measured 8.0e-8: the node's rounding to float (half an ulp below 1: 3.0e-8), the sum's (3.0e-8)
  // and the interpolation's h^2 / 8 * max f'' (h = 1 / 4080, f'' <= 3.02: 2.3e-8), 8.3e-8 at most.
  EXPECT_LE(max_abs, 1e-7);
  // Measured 2.8e-6 just above 0.04045: the interpolation's 8.7e-9 on values of 0.0031.
  EXPECT_LE(max_rel, 3e-6);
}

TEST(SrgbDecode, CodesNearTheLoadersTable) {
  // At x = k / 255.0f the decode is within the loader's own error (srgb_to_linear in float, off
  // the curve by up to 1.9e-7 there) of the loader's table value.
  for (int k = 0; k <= 255; ++k) {
    const float x = k / 255.0f;
    const f4 r = srgb_to_linear4(srgb_decode_table(), f4{x, x, x, x});
    for (int j = 0; j < 4; ++j) EXPECT_NEAR(r[j], srgb_to_linear(x), 2.5e-7) << k;
    EXPECT_NEAR(double(srgb_to_linear(x)), curve(x), 2e-7) << k;
  }
}

TEST(SrgbDecode, OutsideTheTableIsTheExactCurve) {
  // Above 1 (an interpolated quotient's rounding, an sRGB float image's highlights), NaN, infinity,
  // zero and -0: srgb_to_linear's values, bit for bit, in any lane beside table lanes.
  const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
  const float odd[] = {std::nextafter(1.0f, 2.0f), 1.0000005f, 1.001f, 1.5f, 2.0f, 37.0f, 1e30f, inf, 0.0f, -0.0f, 1e-40f};
  for (float v : odd)
    for (int lane = 0; lane < 4; ++lane) {
      f4 x = {0.5f, 0.7f, 0.9f, 1.0f};
      x[lane] = v;
      const f4 r = srgb_to_linear4(srgb_decode_table(), x);
      const float want = srgb_to_linear(v), g = r[lane];
      EXPECT_EQ(std::memcmp(&g, &want, 4), 0) << v << " in lane " << lane;
    }
  f4 x = {0.5f, nan, 0.25f, 2.0f};
  const f4 r = srgb_to_linear4(srgb_decode_table(), x);
  EXPECT_TRUE(std::isnan(r[1]));
  EXPECT_EQ(r[3], srgb_to_linear(2.0f));
  EXPECT_EQ(srgb_to_linear4(srgb_decode_table(), f4{1, 1, 1, 1})[0], 1.0f);
}

TEST(SrgbDecode, DecodeEncodedOnTapsAndAlpha) {
  // decode_encoded, decode_encoded4 and decode_encoded_x4 agree bit for bit on premultiplied taps,
  // alpha 0 and NaN alpha giving colour 0, codes above alpha (rounding) taking the exact curve.
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(0, 1);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (int n = 0; n < 20000; ++n) {
    f4 taps[4];
    for (int k = 0; k < 4; ++k) {
      const float a = n % 7 == 0 && k == 1 ? 0.0f : n % 11 == 0 && k == 2 ? nan : u(rng);
      taps[k] = f4{u(rng) * a, u(rng) * a, n % 5 == 0 ? a * 1.0000001f : u(rng) * a, a};
    }
    f4 x4[4] = {taps[0], taps[1], taps[2], taps[3]};
    decode_encoded_x4(x4);
    for (int k = 0; k < 4; ++k) {
      float one[4], v4[4], b4[4];
      store4(one, taps[k]);
      decode_encoded(one);
      store4(v4, decode_encoded4(taps[k]));
      store4(b4, x4[k]);
      ASSERT_EQ(std::memcmp(one, v4, 12), 0) << n << " " << k;
      ASSERT_EQ(std::memcmp(one, b4, 12), 0) << n << " " << k;
      if (!(taps[k][3] > 0)) EXPECT_EQ(one[0], 0.0f);
    }
  }
}
