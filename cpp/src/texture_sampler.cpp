// CPU reference sampler of a mesh color texture: what GPU texture hardware does with it
// (C. Yuksel, "Mesh Color Textures", HPG 2017, section 4: 4D coordinates u_s / 2^l + u_d, with
// l clamped per face to its block's last level, min(l, layout_r[f])),
// plus the measures built on it: seam error (SPEC 6) and block footprints.
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "srgb.h"
#include "texture_internal.h"

namespace meshcolors {

TextureImage texture_image(const MeshColorTexture& t, TextureContainer container, int level) {
  if (container == TextureContainer::Base) return t.levels.at(0);
  int W, H, ox, oy;
  texture_level_frame(t, container, container == TextureContainer::Atlas ? 0 : level, &W, &H, &ox, &oy);
  TextureImage img;
  img.width = W, img.height = H;
  img.texels.assign(size_t(W) * H * 4, 0.0f);
  // Copy each level's blocks (bottom-left origin) to its place.
  for (int l = 0; l < t.level_count; ++l) {
    if (container == TextureContainer::Chain && l != level) continue;
    const TextureImage& src = t.levels[l];
    const int dx = container == TextureContainer::Atlas ? t.atlas_offset[2 * l] : 0;
    const int dy = container == TextureContainer::Atlas ? t.atlas_offset[2 * l + 1] : 0;
    for (int y = 0; y < src.height; ++y) {
      const float* from = &src.texels[size_t(src.height - 1 - y) * src.width * 4];
      std::copy(from, from + size_t(src.width) * 4, &img.texels[(size_t(H - 1 - (y + dy)) * W + dx) * 4]);
    }
  }
  return img;
}

std::vector<TextureImage> texture_images(const MeshColorTexture& t, TextureContainer container) {
  if (container != TextureContainer::Chain) return {texture_image(t, container, 0)};
  std::vector<TextureImage> out;
  for (int l = 0; l < t.chain_level_count; ++l) out.push_back(texture_image(t, container, l));
  return out;
}

void texture_level_frame(const MeshColorTexture& t, TextureContainer container, int level, int* width, int* height,
                         int* ox, int* oy) {
  if (level < 0 || level >= t.level_count)
    throw Error("level " + std::to_string(level) + " is out of range [0, " + std::to_string(t.level_count - 1) + "]");
  *ox = *oy = 0;
  switch (container) {
    case TextureContainer::Chain:
      if (level >= t.chain_level_count)
        throw Error("level " + std::to_string(level) + " is not in the chain (it holds " +
                    std::to_string(t.chain_level_count) + " levels within max_size)");
      *width = t.chain_level_width(level), *height = t.chain_level_height(level);
      break;
    case TextureContainer::Atlas:
      *width = t.atlas_width, *height = t.atlas_height;
      *ox = t.atlas_offset[2 * level], *oy = t.atlas_offset[2 * level + 1];
      break;
    case TextureContainer::Base:
      if (level != 0) throw Error("the base image holds level 0 only");
      *width = t.level_width[0], *height = t.level_height[0];
      break;
  }
}

namespace {

// A texel of a float image, or of an 8-bit one decoded as decode_u8() does (the sampler filters
// the same values either way).
inline size_t texel_values(const TextureImage& img) { return img.texels.size(); }
inline size_t texel_values(const ImageU8& img) { return img.rgba.size(); }
inline void fetch_texel(const TextureImage& img, size_t k, float out[4]) {
  for (int c = 0; c < 4; ++c) out[c] = img.texels[4 * k + c];
}
inline void fetch_texel(const ImageU8& img, size_t k, float out[4]) { decode_u8_texel(&img.rgba[4 * k], out); }

template <class Img>
struct Sampler {
  const Mesh& mesh;
  const MeshColorTexture& t;
  const Img* images;
  size_t image_count;
  TextureContainer container;
  int levels;

  Sampler(const Mesh& m, const MeshColorTexture& tex, const Img* imgs, size_t n, TextureContainer c)
      : mesh(m), t(tex), images(imgs), image_count(n), container(c) {
    if (!imgs || n == 0) throw Error("sample_texture: no images");
    if (t.faces.size() != mesh.face_count()) throw Error("sample_texture: the texture does not belong to this mesh");
    for (size_t k = 0; k < n; ++k)
      if (imgs[k].width <= 0 || imgs[k].height <= 0 ||
          texel_values(imgs[k]) != size_t(imgs[k].width) * size_t(imgs[k].height) * 4)
        throw Error("sample_texture: image " + std::to_string(k) + " is malformed");
    levels = container == TextureContainer::Chain  ? int(std::min<size_t>(n, size_t(t.chain_level_count)))
             : container == TextureContainer::Atlas ? t.level_count
                                                    : 1;
  }

  const Img& image(int level) const { return container == TextureContainer::Chain ? images[level] : images[0]; }

  // Position (texel-centre units, y up) of face coordinates (x, y) in a level.
  void position(size_t f, double x, double y, int level, double* px, double* py) const {
    const uint32_t n = mesh.face_size(f);
    const float* us = &t.corner_us[2 * size_t(mesh.face_first[f])];
    double X, Y;
    if (n == 3) {
      X = us[0] + x * (double(us[2]) - us[0]) + y * (double(us[4]) - us[0]);
      Y = us[1] + x * (double(us[3]) - us[1]) + y * (double(us[5]) - us[1]);
    } else {
      const double w[4] = {(1 - x) * (1 - y), x * (1 - y), x * y, (1 - x) * y};
      X = Y = 0;
      for (int k = 0; k < 4; ++k) X += w[k] * us[2 * k], Y += w[k] * us[2 * k + 1];
    }
    const double scale = std::ldexp(1.0, -face_level(t, f, level));
    double ox = 0, oy = 0;
    if (container == TextureContainer::Atlas) ox = t.atlas_offset[2 * level], oy = t.atlas_offset[2 * level + 1];
    *px = X * scale + t.face_ud[2 * f] + ox;
    *py = Y * scale + t.face_ud[2 * f + 1] + oy;
  }

  static void texel(const Img& img, int64_t x, int64_t y, float out[4]) {
    x = std::clamp<int64_t>(x, 0, img.width - 1);
    y = std::clamp<int64_t>(y, 0, img.height - 1);
    fetch_texel(img, size_t(img.height - 1 - y) * img.width + size_t(x), out);
  }

  void bilinear(const Img& img, double px, double py, float out[4]) const {
    const double gx = px - 0.5, gy = py - 0.5;
    const double fx0 = std::floor(gx), fy0 = std::floor(gy);
    const int64_t x0 = int64_t(fx0), y0 = int64_t(fy0);
    const double fx = gx - fx0, fy = gy - fy0;
    const double w[4] = {(1 - fx) * (1 - fy), fx * (1 - fy), (1 - fx) * fy, fx * fy};
    const int64_t dx[4] = {0, 1, 0, 1}, dy[4] = {0, 0, 1, 1};
    double acc[4] = {0, 0, 0, 0};
    for (int k = 0; k < 4; ++k) {
      if (w[k] == 0) continue;  // never read a neighbour with no weight
      float v[4];
      texel(img, x0 + dx[k], y0 + dy[k], v);
      for (int c = 0; c < 4; ++c) acc[c] += w[k] * v[c];
    }
    for (int c = 0; c < 4; ++c) out[c] = float(acc[c]);
  }

  void at_level(size_t f, double x, double y, int level, bool nearest, float out[4]) const {
    double px, py;
    position(f, x, y, level, &px, &py);
    const Img& img = image(level);
    if (nearest) {
      texel(img, int64_t(std::floor(px)), int64_t(std::floor(py)), out);
    } else {
      bilinear(img, px, py, out);
    }
  }

  void sample(uint32_t f, float xf, float yf, float lod, bool has_lod, TextureFilter filter, float out[4]) const {
    if (f >= mesh.face_count()) throw Error("sample_texture: face " + std::to_string(f) + " is out of range");
    if (std::isnan(xf) || std::isnan(yf)) {
      for (int c = 0; c < 4; ++c) out[c] = std::numeric_limits<float>::quiet_NaN();
      return;
    }
    // Onto the face, as evaluate() does, so a query never filters another block.
    double x = std::max(double(xf), 0.0), y = std::max(double(yf), 0.0);
    if (mesh.face_size(f) == 3) {
      if (x + y > 1) {
        const double s = x + y;
        x /= s, y /= s;
      }
    } else {
      x = std::min(x, 1.0), y = std::min(y, 1.0);
    }
    const double top = levels - 1;
    const double d = has_lod && !std::isnan(lod) ? std::clamp(double(lod), 0.0, top) : 0.0;  // NaN: level 0
    if (filter != TextureFilter::Trilinear) {
      const int l = int(std::floor(d + 0.5));
      at_level(f, x, y, std::min(l, levels - 1), filter == TextureFilter::Nearest, out);
      return;
    }
    const int l0 = int(std::floor(d));
    const double frac = d - l0;
    at_level(f, x, y, l0, false, out);
    if (frac > 0 && l0 + 1 < levels) {
      float b[4];
      at_level(f, x, y, l0 + 1, false, b);
      for (int c = 0; c < 4; ++c) out[c] = float((1 - frac) * out[c] + frac * b[c]);
    }
  }
};

}  // namespace

void sample_texture(const Mesh& mesh, const MeshColorTexture& t, const TextureImage* images, size_t image_count,
                    TextureContainer container, const uint32_t* faces, const float* coords, const float* lods,
                    size_t count, TextureFilter filter, float* out, int threads) {
  if (count == 0) return;
  const Sampler<TextureImage> s(mesh, t, images, image_count, container);
  for (size_t q = 0; q < count; ++q)
    if (faces[q] >= mesh.face_count())
      throw Error("sample_texture: face " + std::to_string(faces[q]) + " is out of range");
  parallel_for(count, 4096, threads, [&](size_t begin, size_t end) {
    for (size_t q = begin; q < end; ++q)
      s.sample(faces[q], coords[2 * q], coords[2 * q + 1], lods ? lods[q] : 0.0f, lods != nullptr, filter, out + 4 * q);
  });
}

namespace {

// texture_seam_error()'s loop over the edges, on a sampler of either kind of image.
template <class Img>
double seam_error(const Mesh& mesh, const MeshColorTexture& t, const Sampler<Img>& s, int level, int points_per_segment,
                  int threads, bool srgb_scale) {
  if (level < 0 || level >= s.levels) throw Error("texture_seam_error: level out of range");
  if (points_per_segment < 1 || points_per_segment > 1024) throw Error("texture_seam_error: points out of range");
  static const double tri[3][2] = {{0, 0}, {1, 0}, {0, 1}};
  static const double quad[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  const size_t E = mesh.edge_count();
  std::vector<double> worst((E + 1023) / 1024, 0.0);
  parallel_for(E, 1024, threads, [&](size_t begin, size_t end) {
    double m = 0;
    for (size_t e = begin; e < end; ++e) {
      const uint32_t first = mesh.edge_side_first[e], last = mesh.edge_side_first[e + 1];
      if (last - first < 2) continue;
      const uint32_t a = mesh.edge_vertices[2 * e];
      uint32_t S = 1;
      for (uint32_t k = first; k < last; ++k) S = std::max(S, layout_segments(t, mesh.edge_sides[k] / 4, level));
      const uint32_t n = S * uint32_t(points_per_segment);
      // Coordinates of the point at parameter u (from vertex a) on side k.
      auto coords = [&](uint32_t side, double u, double* x, double* y) {
        const uint32_t f = side / 4, k = side % 4, size = mesh.face_size(f);
        const double tt = mesh.vertex(f, k) == a ? u : 1 - u;
        const double(*c)[2] = size == 3 ? tri : quad;
        const uint32_t k1 = (k + 1) % size;
        *x = c[k][0] + tt * (c[k1][0] - c[k][0]);
        *y = c[k][1] + tt * (c[k1][1] - c[k][1]);
      };
      for (uint32_t p = 0; p <= n; ++p) {
        const double u = double(p) / n;
        float ref[4];
        double x, y;
        coords(mesh.edge_sides[first], u, &x, &y);
        s.at_level(mesh.edge_sides[first] / 4, x, y, level, false, ref);
        for (uint32_t k = first + 1; k < last; ++k) {
          float v[4];
          coords(mesh.edge_sides[k], u, &x, &y);
          s.at_level(mesh.edge_sides[k] / 4, x, y, level, false, v);
          for (int c = 0; c < 4; ++c) {
            if (v[c] == ref[c]) continue;  // no difference (the encoding's powf was most of the loop)
            const bool enc = srgb_scale && c < 3;
            const float a = enc ? linear_to_srgb(v[c]) : v[c], b = enc ? linear_to_srgb(ref[c]) : ref[c];
            m = std::max(m, double(std::fabs(a - b)));
          }
        }
      }
    }
    worst[begin / 1024] = m;
  });
  double m = 0;
  for (double w : worst) m = std::max(m, w);
  return m;
}


}  // namespace

double texture_seam_error(const Mesh& mesh, const MeshColorTexture& t, const TextureImage* images, size_t image_count,
                          TextureContainer container, int level, int points_per_segment, int threads,
                          bool srgb_scale) {
  const Sampler<TextureImage> s(mesh, t, images, image_count, container);
  return seam_error(mesh, t, s, level, points_per_segment, threads, srgb_scale);
}

double texture_seam_error_u8(const Mesh& mesh, const MeshColorTexture& t, const std::vector<ImageU8>& levels,
                             TextureContainer container, int level, int points_per_segment, int threads) {
  if (levels.size() != size_t(t.level_count)) throw Error("texture_seam_error: the 8-bit levels are not this texture's");
  if (container == TextureContainer::Atlas) {  // the atlas composed, as texture_images_u8 gives it
    ImageU8 atlas;
    atlas.rgba = texture_u8(t, levels, container, 0, &atlas.width, &atlas.height);
    const Sampler<ImageU8> s(mesh, t, &atlas, 1, container);
    return seam_error(mesh, t, s, level, points_per_segment, threads, true);
  }
  // Base: level 0; Chain: the levels unpadded (texture_images_u8's), the chain's only.
  const size_t n = container == TextureContainer::Chain ? size_t(t.chain_level_count) : 1;
  for (size_t l = 0; l < n; ++l)  // the sizes texture_u8 checks
    if (levels[l].width != t.level_width[l] || levels[l].height != t.level_height[l])
      throw Error("texture_seam_error: the 8-bit levels are not this texture's");
  const Sampler<ImageU8> s(mesh, t, levels.data(), n, container);
  return seam_error(mesh, t, s, level, points_per_segment, threads, true);
}

std::vector<int32_t> texture_claims(const Mesh& mesh, const MeshColorTexture& t, TextureContainer container, int level,
                                    std::vector<int32_t>* owner_out) {
  int W, H, ox, oy;
  texture_level_frame(t, container, level, &W, &H, &ox, &oy);
  std::vector<int32_t> count(size_t(W) * H, 0), owner(size_t(W) * H, -1);
  std::vector<uint32_t> order(mesh.face_count());
  for (size_t f = 0; f < order.size(); ++f) order[f] = uint32_t(f);
  std::stable_sort(order.begin(), order.end(), [&](uint32_t a, uint32_t b) { return t.faces[a].block < t.faces[b].block; });
  auto claim = [&](int64_t x, int64_t y, int32_t block) {
    x += ox, y += oy;
    if (x < 0 || y < 0 || x >= W || y >= H)
      throw Error("texture_claims: block " + std::to_string(block) + " reaches outside the image");
    const size_t at = size_t(H - 1 - y) * W + size_t(x);
    if (owner[at] == block) return;  // the shared diagonal: one block, two faces
    owner[at] = block;
    ++count[at];
  };
  for (uint32_t f : order) {
    const int32_t block = t.faces[f].block;
    const uint32_t size = mesh.face_size(f), S = layout_segments(t, f, level);
    int64_t x, y;
    for (uint32_t j = 0; j <= S; ++j)
      for (uint32_t i = 0; i <= (size == 3 ? S - j : S); ++i) {
        lattice_texel(mesh, t, f, level, i, j, &x, &y);
        claim(x, y, block);
      }
    if (t.faces[f].extras)
      for (uint32_t i = 1; i <= S; ++i) {
        lattice_texel(mesh, t, f, level, i, S + 1 - i, &x, &y);
        claim(x, y, block);
      }
  }
  if (owner_out) *owner_out = std::move(owner);
  return count;
}

}  // namespace meshcolors
