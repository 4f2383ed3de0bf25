// Source images: decoding to linear-light premultiplied RGBA, wrap modes, bilinear taps.
#include <algorithm>
#include <cmath>
#include <string>

#include "meshcolors/meshcolors.h"
#include "srgb.h"
#include "srgb_decode.h"

namespace meshcolors {

namespace {

template <class T, class Decode>
Image make(const T* pixels, int width, int height, int channels, size_t row_stride, Wrap wrap,
           const Decode& decode) {
  if (!pixels) throw Error("image pixels must not be null");
  if (width <= 0 || height <= 0 || width > 65536 || height > 65536)
    throw Error("image size " + std::to_string(width) + "x" + std::to_string(height) +
                " is out of range (1 to 65536 on each side)");
  if (channels < 1 || channels > 4) throw Error("images need 1 to 4 channels, not " + std::to_string(channels));
  if (row_stride == 0) row_stride = size_t(width) * channels;
  Image im;
  im.width = width;
  im.height = height;
  im.wrap_u = im.wrap_v = wrap;
  im.has_alpha = channels == 2 || channels == 4;
  auto storage = std::make_shared<std::vector<float>>(size_t(width) * height * 4);
  im.storage = storage;
  im.texels = storage->data();
  for (int c = 0; c < 4; ++c) im.min_value[c] = INFINITY, im.max_value[c] = -INFINITY;
  for (int y = 0; y < height; ++y) {
    const T* row = pixels + size_t(y) * row_stride;
    for (int x = 0; x < width; ++x) {
      const T* p = row + size_t(x) * channels;
      float rgba[4];
      const bool gray = channels <= 2;
      for (int c = 0; c < 3; ++c) rgba[c] = decode(p[gray ? 0 : c], false);
      rgba[3] = (channels == 2 || channels == 4) ? decode(p[channels - 1], true) : 1.0f;
      for (int c = 0; c < 3; ++c) rgba[c] *= rgba[3];
      // After decoding and premultiplying: finite values can overflow there (3e38 x 3e38).
      for (int c = 0; c < 4; ++c)
        if (!std::isfinite(rgba[c]))
          throw Error("image contains a NaN or infinite value at pixel (" + std::to_string(x) + ", " + std::to_string(y) +
                      ") (or one past float range once decoded and premultiplied)");
      float* out = &(*storage)[(size_t(y) * width + x) * 4];
      for (int c = 0; c < 4; ++c) {
        out[c] = rgba[c];
        im.min_value[c] = std::min(im.min_value[c], rgba[c]);
        im.max_value[c] = std::max(im.max_value[c], rgba[c]);
      }
    }
  }
  return im;
}

// Texel index after wrapping; coordinates arrive as 64-bit integers (UVs far outside [0,1]).
// Clip returns -1 outside the image (a transparent black texel).
inline int wrap_index(int64_t i, int n, Wrap wrap) {
  switch (wrap) {
    case Wrap::Clamp:
      return int(std::clamp<int64_t>(i, 0, n - 1));
    case Wrap::Clip:
      return (i < 0 || i >= n) ? -1 : int(i);
    case Wrap::Mirror: {
      int64_t m = i % (2 * int64_t(n));
      if (m < 0) m += 2 * int64_t(n);
      return int(m < n ? m : 2 * int64_t(n) - 1 - m);
    }
    case Wrap::Repeat:
    default: {
      int64_t m = i % n;
      return int(m < 0 ? m + n : m);
    }
  }
}

// Clip's texel outside the image: transparent black for images with alpha, else opaque black.
const float kTransparentBlack[4] = {0, 0, 0, 0};
const float kOpaqueBlack[4] = {0, 0, 0, 1};

inline const float* texel_at(const float* texels, int width, int x, int y, const float* outside) {
  if (x < 0 || y < 0) return outside;
  return texels + 4 * (size_t(y) * size_t(width) + size_t(x));
}

// Uniform cubic B-spline weights at fraction t (Cycles' Cubic).
inline void bspline_weights(float t, float w[4]) {
  w[0] = (((-1.0f / 6.0f) * t + 0.5f) * t - 0.5f) * t + 1.0f / 6.0f;
  w[1] = ((0.5f * t - 1.0f) * t) * t + 2.0f / 3.0f;
  w[2] = ((-0.5f * t + 0.5f) * t + 0.5f) * t + 1.0f / 6.0f;
  w[3] = (1.0f / 6.0f) * t * t * t;
}

}  // namespace

Image make_image(const float* pixels, int width, int height, int channels, size_t row_stride,
                 ColorSpace space, Wrap wrap) {
  const bool srgb = space == ColorSpace::SRGB;
  Image im = make(pixels, width, height, channels, row_stride, wrap, [srgb](float v, bool alpha) {
    return (srgb && !alpha) ? srgb_to_linear(v) : v;
  });
  im.space = space;
  return im;
}

Image make_image_u8(const uint8_t* pixels, int width, int height, int channels, size_t row_stride,
                    ColorSpace space, Wrap wrap) {
  float lut[256];
  for (int k = 0; k < 256; ++k) lut[k] = space == ColorSpace::SRGB ? srgb_to_linear(k / 255.0f) : k / 255.0f;
  Image im = make(pixels, width, height, channels, row_stride, wrap, [&lut](uint8_t v, bool alpha) {
    return alpha ? v / 255.0f : lut[v];
  });
  im.space = space;
  return im;
}

Image make_image_u16(const uint16_t* pixels, int width, int height, int channels, size_t row_stride,
                     ColorSpace space, Wrap wrap) {
  const bool srgb = space == ColorSpace::SRGB;
  Image im = make(pixels, width, height, channels, row_stride, wrap, [srgb](uint16_t v, bool alpha) {
    const float f = v / 65535.0f;
    return (srgb && !alpha) ? srgb_to_linear(f) : f;
  });
  im.space = space;
  return im;
}

void fetch_filtered(const Image& im, int64_t gx, int64_t gy, float fx, float fy, float out[4]) {
  const int W = im.width, H = im.height;
  const float* outside = im.has_alpha ? kTransparentBlack : kOpaqueBlack;
  if (im.interpolation == Interpolation::Closest) {
    // The texel under the point: floor(u * width), texel centres at +0.5.
    const int x = wrap_index(gx + (fx >= 0.5f), W, im.wrap_u), y = wrap_index(gy + (fy >= 0.5f), H, im.wrap_v);
    const float* t = texel_at(im.texels, W, x, y, outside);
    for (int k = 0; k < 4; ++k) out[k] = t[k];
    return;
  }
  const bool encoded = filters_encoded(im);
  const float* src = encoded ? im.encoded : im.texels;
  if (im.interpolation == Interpolation::Cubic) {
    float wx[4], wy[4];
    bspline_weights(fx, wx);
    bspline_weights(fy, wy);
    int xs[4], ys[4];
    for (int k = 0; k < 4; ++k) xs[k] = wrap_index(gx - 1 + k, W, im.wrap_u), ys[k] = wrap_index(gy - 1 + k, H, im.wrap_v);
    float acc[4] = {0, 0, 0, 0};
    for (int j = 0; j < 4; ++j) {
      float row[4] = {0, 0, 0, 0};
      for (int i = 0; i < 4; ++i) {
        const float* t = texel_at(src, W, xs[i], ys[j], outside);
        for (int k = 0; k < 4; ++k) row[k] += wx[i] * t[k];
      }
      for (int k = 0; k < 4; ++k) acc[k] += wy[j] * row[k];
    }
    for (int k = 0; k < 4; ++k) out[k] = acc[k];
  } else {
    const int x0 = wrap_index(gx, W, im.wrap_u), x1 = wrap_index(gx + 1, W, im.wrap_u);
    const int y0 = wrap_index(gy, H, im.wrap_v), y1 = wrap_index(gy + 1, H, im.wrap_v);
    const float *a = texel_at(src, W, x0, y0, outside), *b = texel_at(src, W, x1, y0, outside);
    const float *c = texel_at(src, W, x0, y1, outside), *d = texel_at(src, W, x1, y1, outside);
    for (int k = 0; k < 4; ++k) {
      const float top = a[k] + fx * (b[k] - a[k]);
      const float bottom = c[k] + fx * (d[k] - c[k]);
      out[k] = top + fy * (bottom - top);
    }
  }
  if (encoded) decode_encoded(out);
}

Image& set_filtering(Image& im, Interpolation interpolation, FilterSpace space) {
  im.interpolation = interpolation;
  im.filter_space = space;
  im.encoded = nullptr;
  im.encoded_storage.reset();
  if (space == FilterSpace::Encoded && im.space == ColorSpace::SRGB && im.texels != nullptr) {
    const size_t n = size_t(im.width) * size_t(im.height);
    auto enc = std::make_shared<std::vector<float>>(n * 4);
    for (size_t k = 0; k < n; ++k) {
      const float* t = im.texels + 4 * k;
      float* e = &(*enc)[4 * k];
      const float a = t[3];
      for (int c = 0; c < 3; ++c) e[c] = a > 0 ? linear_to_srgb(t[c] / a) * a : 0.0f;
      e[3] = a;
    }
    im.encoded_storage = enc;
    im.encoded = enc->data();
  }
  return im;
}

void sample_bilinear(const Image& im, double u, double v, float out[4]) {
  // Texel centres at +0.5; v = 0 is the bottom row of the picture, which is row height-1.
  double x = u * im.width - 0.5, y = (1.0 - v) * im.height - 0.5;
  if (!std::isfinite(x) || !std::isfinite(y)) {
    for (int c = 0; c < 4; ++c) out[c] = NAN;
    return;
  }
  // Beyond +-2^52 texels a double has no fraction left; keep the index in range of int64.
  x = std::clamp(x, -4.0e15, 4.0e15);
  y = std::clamp(y, -4.0e15, 4.0e15);
  const double fx0 = std::floor(x), fy0 = std::floor(y);
  fetch_filtered(im, int64_t(fx0), int64_t(fy0), float(x - fx0), float(y - fy0), out);
}

int wrap_texel(int64_t i, int n, Wrap wrap) { return wrap_index(i, n, wrap); }

}  // namespace meshcolors
