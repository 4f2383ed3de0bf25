// Mesh color texture files (C. Yuksel, "Mesh Color Textures", HPG 2017) with OpenImageIO:
// 8-bit sRGB PNG of the base or atlas image, half EXR with the chain as real MIP levels, float
// TIFF with one subimage per level; and reading any of them back.
// Built with MESHCOLORS_OIIO=OFF (the Blender build) the file functions throw IOError instead.
#ifndef MESHCOLORS_HAVE_OIIO
#define MESHCOLORS_HAVE_OIIO 1
#endif
#if MESHCOLORS_HAVE_OIIO
#include <OpenImageIO/imageio.h>
#endif

#include <algorithm>
#include <cmath>
#include <memory>
#include <string>

#include "srgb.h"
#include "texture_internal.h"

namespace meshcolors {

namespace {

uint8_t encode_channel(float v, bool color) {
  v = std::clamp(v, 0.0f, 1.0f);
  if (color) v = linear_to_srgb(v);
  return uint8_t(std::lround(std::clamp(v, 0.0f, 1.0f) * 255.0f));
}
float decode_channel(uint8_t q, bool color) {
  const float v = float(q) / 255.0f;
  return color ? srgb_to_linear(v) : v;
}

// The levels whose extra texels lie in a container image, with their offsets.
struct Part {
  int level, ox, oy;
};
std::vector<Part> parts(const MeshColorTexture& t, TextureContainer container, int level) {
  if (container == TextureContainer::Atlas) {
    std::vector<Part> p;
    for (int l = 0; l < t.level_count; ++l) p.push_back({l, t.atlas_offset[2 * l], t.atlas_offset[2 * l + 1]});
    return p;
  }
  return {{container == TextureContainer::Base ? 0 : level, 0, 0}};
}

#if MESHCOLORS_HAVE_OIIO
void write_all(std::unique_ptr<OIIO::ImageOutput>& out, const std::string& path) {
  if (!out->close()) throw IOError("cannot write '" + path + "': " + out->geterror());
}

std::unique_ptr<OIIO::ImageOutput> create(const std::string& path) {
  auto out = OIIO::ImageOutput::create(path);
  if (!out) throw IOError("cannot write '" + path + "': " + OIIO::geterror());
  return out;
}
#endif

}  // namespace

std::vector<uint8_t> texture_u8(const MeshColorTexture& t, TextureContainer container, int level, int* width,
                                int* height, bool padded) {
  if (container == TextureContainer::Chain && (level < 0 || level >= t.level_count))
    throw Error("texture level out of range");
  const TextureImage img = container == TextureContainer::Chain && !padded ? t.levels[level]
                                                                           : texture_image(t, container, level);
  const int W = img.width, H = img.height;
  std::vector<uint8_t> out(size_t(W) * H * 4);
  for (size_t k = 0; k < size_t(W) * H; ++k) {
    const float* v = &img.texels[4 * k];
    const float a = std::clamp(v[3], 0.0f, 1.0f);
    for (int c = 0; c < 3; ++c) out[4 * k + c] = encode_channel(a > 0 ? v[c] / a : 0.0f, true);
    out[4 * k + 3] = encode_channel(a, false);
  }
  // Interpolated boundary texels and extra texels again from the rounded samples they are made
  // of, so that what a GPU filters (the decoded 8-bit values) on the two sides of an edge comes
  // from the same rounded samples, up to the rounding of the recomputed texel itself.
  for (const Part& p : parts(t, container, level)) {
    auto at = [&](uint32_t x, uint32_t y) { return &out[(size_t(H - 1 - (y + p.oy)) * W + (x + p.ox)) * 4]; };
    for (const InterpTexel& e : t.interps[p.level]) {
      uint8_t* v = at(e.x, e.y);
      const uint8_t *a = at(e.xa, e.ya), *b = at(e.xb, e.yb);
      for (int c = 0; c < 4; ++c) {
        const bool color = c < 3;
        v[c] = encode_channel((1 - e.w) * decode_channel(a[c], color) + e.w * decode_channel(b[c], color), color);
      }
    }
    for (const ExtraTexel& e : t.extras[p.level]) {
      uint8_t* c3 = at(e.x, e.y);
      const uint8_t *c0 = at(e.x0, e.y0), *c1 = at(e.x1, e.y1), *c2 = at(e.x2, e.y2);
      for (int c = 0; c < 4; ++c) {
        const bool color = c < 3;
        const float v = decode_channel(c1[c], color) + decode_channel(c2[c], color) - decode_channel(c0[c], color);
        c3[c] = encode_channel(v, color);
      }
    }
  }
  *width = W;
  *height = H;
  return out;
}

TextureImage decode_u8(const uint8_t* rgba, int width, int height) {
  if (width <= 0 || height <= 0 || !rgba) throw Error("decode_u8: empty image");
  TextureImage img;
  img.width = width;
  img.height = height;
  
  img.texels.resize(size_t(width) * height * 4);
  for (size_t k = 0; k < size_t(width) * height; ++k) {
    const float a = decode_channel(rgba[4 * k + 3], false);
    for (int c = 0; c < 3; ++c) img.texels[4 * k + c] = decode_channel(rgba[4 * k + c], true) * a;
    img.texels[4 * k + 3] = a;
  }
  return img;
}

#if MESHCOLORS_HAVE_OIIO
void write_texture_png(const std::string& path, const MeshColorTexture& t, TextureContainer container) {
  if (container == TextureContainer::Chain) container = TextureContainer::Base;
  int W, H;
  const std::vector<uint8_t> px = texture_u8(t, container, 0, &W, &H);
  auto out = create(path);
  OIIO::ImageSpec spec(W, H, 4, OIIO::TypeDesc::UINT8);
  spec.attribute("oiio:ColorSpace", "sRGB");
  spec.attribute("oiio:UnassociatedAlpha", 1);  // the bytes are straight alpha already
  if (!out->open(path, spec) || !out->write_image(OIIO::TypeDesc::UINT8, px.data()))
    throw IOError("cannot write '" + path + "': " + out->geterror());
  write_all(out, path);
}

void write_texture_exr(const std::string& path, const MeshColorTexture& t) {
  auto out = create(path);
  if (!out->supports("mipmap")) throw IOError("'" + path + "': this format cannot hold MIP levels");
  // OpenEXR's chain goes down to 1x1 (round down): past L, 2x2 box filtering.
  std::vector<TextureImage> levels = texture_images(t, TextureContainer::Chain);
  while (levels.back().width > 1 || levels.back().height > 1) {
    const TextureImage& a = levels.back();
    TextureImage b;
    b.width = std::max(1, a.width / 2);
    b.height = std::max(1, a.height / 2);
    b.texels.assign(size_t(b.width) * b.height * 4, 0.0f);
    for (int y = 0; y < b.height; ++y)
      for (int x = 0; x < b.width; ++x)
        for (int c = 0; c < 4; ++c) {
          float s = 0;
          for (int dy = 0; dy < 2; ++dy)
            for (int dx = 0; dx < 2; ++dx) {
              const int sx = std::min(a.width - 1, 2 * x + dx), sy = std::min(a.height - 1, 2 * y + dy);
              s += a.texels[(size_t(sy) * a.width + sx) * 4 + c];
            }
          b.texels[(size_t(y) * b.width + x) * 4 + c] = s / 4;
        }
    levels.push_back(std::move(b));
  }
  for (size_t l = 0; l < levels.size(); ++l) {
    OIIO::ImageSpec spec(levels[l].width, levels[l].height, 4, OIIO::TypeDesc::HALF);
    spec.tile_width = spec.tile_height = 64;
    spec.attribute("textureformat", "Plain Texture");
    spec.attribute("openexr:levelmode", 1);     // MIPMAP_LEVELS
    spec.attribute("openexr:roundingmode", 0);  // ROUND_DOWN, as GL
    spec.attribute("oiio:ColorSpace", "Linear");
    spec.attribute("compression", "zip");
    spec.attribute("meshcolors:levels", t.level_count);
    const auto mode = l == 0 ? OIIO::ImageOutput::Create : OIIO::ImageOutput::AppendMIPLevel;
    if (!out->open(path, spec, mode) || !out->write_image(OIIO::TypeDesc::FLOAT, levels[l].texels.data()))
      throw IOError("cannot write '" + path + "': " + out->geterror());
  }
  write_all(out, path);
}

void write_texture_tiff(const std::string& path, const MeshColorTexture& t) {
  auto out = create(path);
  if (t.level_count > 1 && !out->supports("multiimage"))
    throw IOError("'" + path + "': this format cannot hold several subimages");
  for (int l = 0; l < t.level_count; ++l) {
    const TextureImage img = texture_image(t, TextureContainer::Chain, l);
    OIIO::ImageSpec spec(img.width, img.height, 4, OIIO::TypeDesc::FLOAT);
    spec.attribute("oiio:ColorSpace", "Linear");
    spec.attribute("compression", "zip");
    spec.attribute("meshcolors:levels", t.level_count);
    const auto mode = l == 0 ? OIIO::ImageOutput::Create : OIIO::ImageOutput::AppendSubimage;
    if (!out->open(path, spec, mode) || !out->write_image(OIIO::TypeDesc::FLOAT, img.texels.data()))
      throw IOError("cannot write '" + path + "': " + out->geterror());
  }
  write_all(out, path);
}

std::vector<TextureImage> read_texture(const std::string& path, int* real_levels) {
  OIIO::ImageSpec config;
  config.attribute("oiio:UnassociatedAlpha", 1);  // 8-bit files: raw straight alpha, decoded below
  auto in = OIIO::ImageInput::open(path, &config);
  if (!in) {
    const std::string why = OIIO::geterror();
    throw IOError("cannot read '" + path + "': " + (why.empty() ? "unknown error" : why));
  }
  std::vector<TextureImage> images;
  int declared = -1;
  for (int sub = 0; in->seek_subimage(sub, 0); ++sub) {
    for (int mip = 0; in->seek_subimage(sub, mip); ++mip) {
      const OIIO::ImageSpec& spec = in->spec();
      const int W = spec.width, H = spec.height, nc = spec.nchannels;
      if (W <= 0 || H <= 0 || W > (1 << 20) || H > (1 << 20) || nc < 1 || double(W) * H > 2e9)
        throw IOError("'" + path + "' has an unsupported size or channel count");
      if (declared < 0) declared = spec.get_int_attribute("meshcolors:levels", -1);
      const bool eight = spec.format == OIIO::TypeDesc::UINT8;
      std::vector<float> px(size_t(W) * H * nc);
      if (!in->read_image(sub, mip, 0, nc, OIIO::TypeDesc::FLOAT, px.data()))
        throw IOError("cannot read '" + path + "': " + in->geterror());
      TextureImage img;
      img.width = W, img.height = H, 
      img.texels.resize(size_t(W) * H * 4);
      for (size_t k = 0; k < size_t(W) * H; ++k) {
        float v[4] = {0, 0, 0, 1};
        const float* p = &px[k * nc];
        if (nc >= 3) v[0] = p[0], v[1] = p[1], v[2] = p[2];
        else v[0] = v[1] = v[2] = p[0];
        if (nc == 2) v[3] = p[1];
        if (nc >= 4) v[3] = p[3];
        if (eight) {  // sRGB, straight alpha: decode the exact byte values
          for (int c = 0; c < 4; ++c) v[c] = std::round(v[c] * 255.0f) / 255.0f;
          for (int c = 0; c < 3; ++c) v[c] = srgb_to_linear(v[c]) * v[3];
        }
        for (int c = 0; c < 4; ++c) img.texels[4 * k + c] = std::isnan(v[c]) ? 0.0f : v[c];
      }
      images.push_back(std::move(img));
    }
  }
  in->close();
  if (images.empty()) throw IOError("'" + path + "' holds no image");
  if (real_levels) *real_levels = declared > 0 ? std::min<int>(declared, int(images.size())) : int(images.size());
  return images;
}

#else  // !MESHCOLORS_HAVE_OIIO

namespace {
[[noreturn]] void no_oiio(const std::string& path) {
  throw IOError("cannot access '" + path + "': this meshcolors was built without OpenImageIO (the build for "
                "Blender), so it reads and writes no image files; pass pixels as arrays (Blender: the "
                "add-on saves images with Blender), or install the standalone package (pip install . "
                "with OpenImageIO)");
}
}  // namespace

void write_texture_png(const std::string& path, const MeshColorTexture&, TextureContainer) { no_oiio(path); }
void write_texture_exr(const std::string& path, const MeshColorTexture&) { no_oiio(path); }
void write_texture_tiff(const std::string& path, const MeshColorTexture&) { no_oiio(path); }
std::vector<TextureImage> read_texture(const std::string& path, int*) { no_oiio(path); }

#endif  // MESHCOLORS_HAVE_OIIO

}  // namespace meshcolors
