// Source images: decoding to linear-light premultiplied RGBA, wrap modes, bilinear taps.
#include <algorithm>
#include <cmath>
#include <string>

#include "meshcolors/meshcolors.h"
#include "srgb.h"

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
  im.wrap = wrap;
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
inline int wrap_index(int64_t i, int n, Wrap wrap) {
  switch (wrap) {
    case Wrap::Clamp:
      return int(std::clamp<int64_t>(i, 0, n - 1));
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

}  // namespace

Image make_image(const float* pixels, int width, int height, int channels, size_t row_stride,
                 ColorSpace space, Wrap wrap) {
  const bool srgb = space == ColorSpace::SRGB;
  return make(pixels, width, height, channels, row_stride, wrap, [srgb](float v, bool alpha) {
    return (srgb && !alpha) ? srgb_to_linear(v) : v;
  });
}

Image make_image_u8(const uint8_t* pixels, int width, int height, int channels, size_t row_stride,
                    ColorSpace space, Wrap wrap) {
  float lut[256];
  for (int k = 0; k < 256; ++k) lut[k] = space == ColorSpace::SRGB ? srgb_to_linear(k / 255.0f) : k / 255.0f;
  return make(pixels, width, height, channels, row_stride, wrap, [&lut](uint8_t v, bool alpha) {
    return alpha ? v / 255.0f : lut[v];
  });
}

Image make_image_u16(const uint16_t* pixels, int width, int height, int channels, size_t row_stride,
                     ColorSpace space, Wrap wrap) {
  const bool srgb = space == ColorSpace::SRGB;
  return make(pixels, width, height, channels, row_stride, wrap, [srgb](uint16_t v, bool alpha) {
    const float f = v / 65535.0f;
    return (srgb && !alpha) ? srgb_to_linear(f) : f;
  });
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
  const float fx = float(x - fx0), fy = float(y - fy0);
  const int64_t ix = int64_t(fx0), iy = int64_t(fy0);
  int x0, x1, y0, y1;
  if (ix >= 0 && ix + 1 < im.width) x0 = int(ix), x1 = int(ix) + 1;  // the common case: no wrap
  else x0 = wrap_index(ix, im.width, im.wrap), x1 = wrap_index(ix + 1, im.width, im.wrap);
  if (iy >= 0 && iy + 1 < im.height) y0 = int(iy), y1 = int(iy) + 1;
  else y0 = wrap_index(iy, im.height, im.wrap), y1 = wrap_index(iy + 1, im.height, im.wrap);
  const float* t = im.texels;
  const size_t w = size_t(im.width);
  const float* a = t + 4 * (size_t(y0) * w + x0);
  const float* b = t + 4 * (size_t(y0) * w + x1);
  const float* c = t + 4 * (size_t(y1) * w + x0);
  const float* d = t + 4 * (size_t(y1) * w + x1);
  for (int k = 0; k < 4; ++k) {
    const float top = a[k] + fx * (b[k] - a[k]);
    const float bottom = c[k] + fx * (d[k] - c[k]);
    out[k] = top + fy * (bottom - top);
  }
}

int wrap_texel(int64_t i, int n, Wrap wrap) { return wrap_index(i, n, wrap); }

}  // namespace meshcolors
