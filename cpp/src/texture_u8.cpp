// 8-bit images of a mesh color texture (C. Yuksel, "Mesh Color Textures", HPG 2017): texels
// rounded to sRGB codes (straight alpha), then the texels made of other texels (interpolated
// boundary texels, extra texels c3 = c1 + c2 - c0) recomputed from the rounded ones, level by
// level; the containers (base, chain, atlas) are made of the levels' 8-bit images.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <string>

#include "big_buffer.h"
#include "parallel.h"
#include "srgb.h"
#include "texture_internal.h"

namespace meshcolors {

namespace {

// The definition: 8-bit code of a linear value (color: through the sRGB curve).
uint8_t encode_channel_exact(float v, bool color) {
  v = std::clamp(v, 0.0f, 1.0f);
  if (color) v = linear_to_srgb(v);
  return uint8_t(std::lround(std::clamp(v, 0.0f, 1.0f) * 255.0f));
}

// encode_channel_exact by table, for the tens of millions of texels of an export (a powf per
// channel made texture_u8 most of a 4096^2 scan's export, issue 13): begin[k] is the smallest
// float whose color code is k, found by bisection on the float's bits; bucket[i] is the code of
// the smallest float whose bits >> 15 are i (v in [0, 1]: 8 mantissa bits, buckets narrower than
// a code, so the code of v is bucket[i] or a few more, up to the next begin[] above v). The color
// encoding is monotone in v: checked against encode_channel_exact for every float in [0, 1]
// (1,065,353,217 values, all equal; the check is in the commit that added the tables).
// decode[] and linear[] are the decodings of the 256 codes.
constexpr uint32_t kOneBits = 0x3f800000u, kBucketShift = 15;
struct SrgbTables {
  float begin[257];
  uint8_t bucket[(kOneBits >> kBucketShift) + 1];
  float decode[256], linear[256];
  SrgbTables() {
    begin[0] = 0;
    begin[256] = std::numeric_limits<float>::infinity();
    for (int k = 1; k < 256; ++k) {
      uint32_t lo = 0, hi = kOneBits;  // code(1.0f) = 255 >= k
      while (lo < hi) {
        const uint32_t mid = lo + (hi - lo) / 2;
        float x;
        std::memcpy(&x, &mid, 4);
        if (encode_channel_exact(x, true) >= k) hi = mid;
        else lo = mid + 1;
      }
      std::memcpy(&begin[k], &lo, 4);
    }
    for (uint32_t i = 0; i <= (kOneBits >> kBucketShift); ++i) {
      const uint32_t bits = i << kBucketShift;
      float x;
      std::memcpy(&x, &bits, 4);
      bucket[i] = encode_channel_exact(x, true);
    }
    for (int q = 0; q < 256; ++q) {
      linear[q] = float(q) / 255.0f;
      decode[q] = srgb_to_linear(linear[q]);
    }
  }
};
const SrgbTables& srgb_tables() {
  static const SrgbTables t;
  return t;
}

inline uint8_t encode_color(const SrgbTables& t, float v) {
  if (!(v > 0)) return 0;  // NaN and negatives: code 0, as encode_channel_exact
  if (!(v < 1)) return 255;
  uint32_t bits;
  std::memcpy(&bits, &v, 4);
  int k = t.bucket[bits >> kBucketShift];
  // A bucket is narrower than a code (its width is 2^-8 of v, a code's at least 2^-7 of v on
  // [0, 1]), so one step without a branch nearly always lands: the loop's exit was a
  // mispredicted branch per noisy channel.
  k += t.begin[k + 1] <= v;
  while (t.begin[k + 1] <= v) ++k;
  return uint8_t(k);
}

uint8_t encode_channel(float v, bool color) {
  return color ? encode_color(srgb_tables(), v) : encode_channel_exact(v, false);
}
float decode_channel(uint8_t q, bool color) {
  return color ? srgb_tables().decode[q] : srgb_tables().linear[q];
}

// texture_u8()'s rounding of one premultiplied linear texel. Alpha exactly 1 (opaque: nearly
// every texel a block holds) and exactly 0 (the empty texels between blocks) are the general
// case's own results without its division and rounding calls: v / 1 is v, and alpha 0 gives
// color 0 (the a > 0 test) and code 0.
inline void encode_texel(const SrgbTables& t, const float* v, uint8_t* out) {
  if (v[3] == 1.0f) {
    for (int c = 0; c < 3; ++c) out[c] = encode_color(t, v[c]);
    out[3] = 255;
    return;
  }
  if (v[3] == 0.0f) {
    out[0] = out[1] = out[2] = out[3] = 0;
    return;
  }
  const float a = std::clamp(v[3], 0.0f, 1.0f);
  for (int c = 0; c < 3; ++c) out[c] = encode_color(t, a > 0 ? v[c] / a : 0.0f);
  out[3] = encode_channel_exact(a, false);
}

// The 8-bit image of level l (texture_u8 of chain level l unpadded, for any level).
ImageU8 level_u8(const MeshColorTexture& t, int l, int threads) {
  const TextureImage& img = t.levels.at(size_t(l));
  ImageU8 out;
  out.width = img.width, out.height = img.height;
  const int W = img.width, H = img.height;
  const size_t n = size_t(W) * size_t(H);
  reserve_faulted(out.rgba, 4 * n, threads);  // first touch by every thread
  out.rgba.resize(4 * n);
  const SrgbTables& tab = srgb_tables();
  parallel_for(n, size_t(1) << 16, threads, [&](size_t k0, size_t k1) {  // texels independent
    for (size_t k = k0; k < k1; ++k) encode_texel(tab, &img.texels[4 * k], &out.rgba[4 * k]);
  });
  // Interpolated boundary texels and extra texels again from the rounded samples they are made
  // of, so that what a GPU filters (the decoded 8-bit values) on the two sides of an edge comes
  // from the same rounded samples, up to the rounding of the recomputed texel itself.
  auto at = [&](uint32_t x, uint32_t y) { return &out.rgba[(size_t(H - 1 - y) * W + x) * 4]; };
  for (const InterpTexel& e : t.texel_rules->interps[l]) {
    uint8_t* v = at(e.x, e.y);
    const uint8_t *a = at(e.xa, e.ya), *b = at(e.xb, e.yb);
    for (int c = 0; c < 4; ++c) {
      const bool color = c < 3;
      v[c] = encode_channel((1 - e.w) * decode_channel(a[c], color) + e.w * decode_channel(b[c], color), color);
    }
  }
  for (const ExtraTexel& e : t.texel_rules->extras[l]) {
    uint8_t* c3 = at(e.x, e.y);
    const uint8_t *c0 = at(e.x0, e.y0), *c1 = at(e.x1, e.y1), *c2 = at(e.x2, e.y2);
    for (int c = 0; c < 4; ++c) {
      const bool color = c < 3;
      const float v = decode_channel(c1[c], color) + decode_channel(c2[c], color) - decode_channel(c0[c], color);
      c3[c] = encode_channel(v, color);
    }
  }
  return out;
}

void check_chain_level(const MeshColorTexture& t, TextureContainer container, int level) {
  if (container == TextureContainer::Chain && (level < 0 || level >= t.chain_level_count))
    throw Error("texture level out of range (the chain holds " + std::to_string(t.chain_level_count) + ")");
}

}  // namespace

void decode_u8_texel(const uint8_t* q, float out[4]) {
  const SrgbTables& t = srgb_tables();
  const float a = t.linear[q[3]];
  for (int c = 0; c < 3; ++c) out[c] = t.decode[q[c]] * a;
  out[3] = a;
}

U8Frame::U8Frame(const MeshColorTexture& t, const std::vector<ImageU8>& levels, TextureContainer container, int level,
                 bool padded) {
  check_chain_level(t, container, level);
  if (levels.size() != size_t(t.level_count)) throw Error("texture_u8: the 8-bit levels are not this texture's");
  auto add = [&](int l, int ox, int oy) {
    const ImageU8& img = levels[size_t(l)];
    if (img.width != t.level_width[l] || img.height != t.level_height[l] || img.rgba.size() != size_t(img.width) * img.height * 4)
      throw Error("texture_u8: the 8-bit levels are not this texture's");
    pieces.push_back({&img, ox, height - oy - img.height});
  };
  if (container == TextureContainer::Atlas) {
    width = t.atlas_width, height = t.atlas_height;
    for (int l = 0; l < t.level_count; ++l) add(l, t.atlas_offset[2 * l], t.atlas_offset[2 * l + 1]);
    return;
  }
  const int l = container == TextureContainer::Base ? 0 : level;
  const bool pad = container == TextureContainer::Chain && padded;
  width = pad ? t.chain_level_width(l) : t.level_width[l];
  height = pad ? t.chain_level_height(l) : t.level_height[l];
  add(l, 0, 0);
}

const uint8_t* U8Frame::row(int y, uint8_t* scratch) const {
  const size_t stride = size_t(width) * 4;
  const Piece* only = nullptr;
  int covering = 0;
  for (const Piece& p : pieces)
    if (y >= p.top && y < p.top + p.img->height && p.img->height > 0 && p.img->width > 0) ++covering, only = &p;
  if (covering == 1 && only->x == 0 && only->img->width == width)  // one level spans the row: in place
    return &only->img->rgba[size_t(y - only->top) * stride];
  std::memset(scratch, 0, stride);
  for (const Piece& p : pieces)
    if (y >= p.top && y < p.top + p.img->height)
      std::memcpy(scratch + size_t(p.x) * 4, &p.img->rgba[size_t(y - p.top) * p.img->width * 4], size_t(p.img->width) * 4);
  return scratch;
}

std::vector<ImageU8> texture_u8_levels(const MeshColorTexture& t, int threads, int count) {
  std::vector<ImageU8> out(size_t(t.level_count));
  const int n = count < 0 ? t.level_count : std::min(count, t.level_count);
  for (int l = 0; l < n; ++l) out[size_t(l)] = level_u8(t, l, threads);
  return out;
}

std::vector<uint8_t> texture_u8(const MeshColorTexture& t, const std::vector<ImageU8>& levels, TextureContainer container,
                                int level, int* width, int* height, bool padded) {
  const U8Frame frame(t, levels, container, level, padded);
  const size_t stride = size_t(frame.width) * 4;
  std::vector<uint8_t> out(stride * frame.height);
  parallel_for(size_t(frame.height), 64, 0, [&](size_t y0, size_t y1) {
    for (size_t y = y0; y < y1; ++y) {
      uint8_t* dst = &out[y * stride];
      const uint8_t* src = frame.row(int(y), dst);
      if (src != dst) std::memcpy(dst, src, stride);
    }
  });
  *width = frame.width;
  *height = frame.height;
  return out;
}

std::vector<uint8_t> texture_u8(const MeshColorTexture& t, TextureContainer container, int level, int* width,
                                int* height, bool padded) {
  check_chain_level(t, container, level);
  // Only the levels the image holds are encoded; level 0 and unpadded chain levels come as they are.
  const int l = container == TextureContainer::Base ? 0 : level;
  if (container != TextureContainer::Atlas && !(container == TextureContainer::Chain && padded)) {
    ImageU8 img = level_u8(t, l, 0);
    *width = img.width;
    *height = img.height;
    return std::move(img.rgba);
  }
  std::vector<ImageU8> levels(size_t(t.level_count));  // a padded chain level reads level l alone
  for (int k = 0; k < t.level_count; ++k)
    if (container == TextureContainer::Atlas || k == l) levels[size_t(k)] = level_u8(t, k, 0);
  return texture_u8(t, levels, container, level, width, height, padded);
}

TextureImage decode_u8(const uint8_t* rgba, int width, int height) {
  if (width <= 0 || height <= 0 || !rgba) throw Error("decode_u8: empty image");
  TextureImage img;
  img.width = width;
  img.height = height;
  img.texels.resize(size_t(width) * height * 4);
  for (size_t k = 0; k < size_t(width) * height; ++k) decode_u8_texel(&rgba[4 * k], &img.texels[4 * k]);
  return img;
}

std::vector<TextureImage> texture_images_u8(const MeshColorTexture& t, TextureContainer container) {
  std::vector<TextureImage> out;
  const int n = container == TextureContainer::Chain ? t.chain_level_count : 1;
  for (int l = 0; l < n; ++l) {
    int w = 0, h = 0;
    const std::vector<uint8_t> px = texture_u8(t, container, l, &w, &h, false);
    out.push_back(decode_u8(px.data(), w, h));
  }
  return out;
}

}  // namespace meshcolors
