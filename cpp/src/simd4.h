// Internal: four lanes as one value (GCC/Clang vector extensions), the type of the inside kernels
// (texel_fetch.h) and of the encoded taps' decode (srgb_decode.h).
#pragma once

#include <cstring>
#if defined(__SSE__)
#include <xmmintrin.h>
#endif

namespace meshcolors {

// Four channels as one value: GCC/Clang vector extensions (SSE registers on x86-64, NEON on
// arm64). The kernels were scalar and spilled without them (189 instructions per quadrature
// point on spot; see bench/kernels.py). Element-wise IEEE float, no contraction without an FMA
// target, so the results equal the scalar formulas.
#if defined(__GNUC__)
typedef float f4 __attribute__((vector_size(16)));
typedef int i4 __attribute__((vector_size(16)));
typedef unsigned u4 __attribute__((vector_size(16)));
#else
#error "meshcolors' kernels use GCC/Clang vector extensions (simd4.h)"
#endif
inline f4 load4(const float* p) {
  f4 v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
inline void store4(float* p, f4 v) { std::memcpy(p, &v, sizeof v); }

// a < b ? a : b and a > b ? a : b lane by lane (b where a lane is NaN): minps and maxps, which
// the compiler does not always find in the ternaries (cmpps, and, andn, or instead).
inline f4 min4(f4 a, f4 b) {
#if defined(__SSE__)
  return (f4)_mm_min_ps((__m128)a, (__m128)b);
#else
  return a < b ? a : b;
#endif
}
inline f4 max4(f4 a, f4 b) {
#if defined(__SSE__)
  return (f4)_mm_max_ps((__m128)a, (__m128)b);
#else
  return a > b ? a : b;
#endif
}

}  // namespace meshcolors
