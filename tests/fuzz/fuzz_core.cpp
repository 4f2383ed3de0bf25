// libFuzzer harness over the core API (issue 5): bytes -> mesh arrays, options and a tiny image
// -> build_mesh, sample, evaluate, mip_level, texture_error, pack_texture, the reference sampler
// and the seam error. Invalid input must throw meshcolors::Error (caught here); anything else
// (a crash, a sanitizer report, an uncaught exception, a non-finite output from finite input)
// is a finding. Sizes are kept tiny so each input runs in milliseconds.
//
//   cmake -S . -B build-fuzz -DCMAKE_CXX_COMPILER=clang++ -DMESHCOLORS_FUZZ=ON -DMESHCOLORS_PYTHON=OFF -DMESHCOLORS_TESTS=OFF
//   cmake --build build-fuzz -j2 --target fuzz_core && build-fuzz/fuzz_core -max_total_time=60 corpus tests/fuzz/corpus/core
// Seeds (real small meshes in this byte format): tests/fuzz/corpus/core, made by make_corpus.py.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "meshcolors/meshcolors.h"
#include "meshcolors/texture.h"

using namespace meshcolors;

namespace {

struct Reader {
  const uint8_t* p;
  size_t n;
  uint8_t u8() {
    if (!n) return 0;
    --n;
    return *p++;
  }
  uint16_t u16() { return uint16_t(u8() | (u8() << 8)); }
  // Mostly ordinary values, sometimes extreme ones (the stress cases), never NaN unless asked.
  float coord() {
    const uint8_t kind = u8();
    const float base = (int(u16()) - 32768) / 8192.0f;  // [-4, 4)
    switch (kind % 16) {
      case 0: return base * 1e6f;
      case 1: return base * 1e-6f;
      case 2: return 1e6f + base;
      case 3: return base * 3e7f;
      case 4: return (kind & 16) ? NAN : INFINITY;  // must be rejected
      default: return base;
    }
  }
};

void check_finite(const float* v, size_t n) {
  for (size_t k = 0; k < n; ++k)
    if (!std::isfinite(v[k])) std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  Reader in{data, size};
  const uint32_t V = 3 + in.u8() % 10, F = 1 + in.u8() % 8;
  std::vector<float> pos(3 * V);
  for (float& x : pos) x = in.coord();
  std::vector<uint32_t> sizes, corners;
  std::vector<float> uvs;
  std::vector<int32_t> face_image;
  for (uint32_t f = 0; f < F; ++f) {
    const uint32_t s = 3 + in.u8() % 3;  // triangles, quads, pentagons
    sizes.push_back(s);
    face_image.push_back(in.u8() % 3 == 0 ? 1 : 0);
    for (uint32_t k = 0; k < s; ++k) {
      corners.push_back(in.u8() % (V + 1));  // sometimes out of range
      uvs.push_back(in.coord() * 0.25f);
      uvs.push_back(in.coord() * 0.25f);
    }
  }
  const uint8_t flags = in.u8();
  MeshInput mi;
  mi.positions = pos.data();
  mi.vertex_count = V;
  mi.face_sizes = sizes.data();
  mi.face_count = F;
  mi.corner_vertices = corners.data();
  mi.corner_count = corners.size();
  mi.corner_uvs = uvs.data();
  mi.face_image = face_image.data();
  mi.allow_degenerate = flags & 1;

  // Two tiny images: w x h in 1..8 (or 16384 x 1), LDR or HDR, any wrap per axis, interpolation and filter space.
  std::vector<Image> images;
  try {
    for (int i = 0; i < 2; ++i) {
      const uint8_t dims = in.u8();
      const int w = (dims == 255) ? 16384 : 1 + dims % 8, h = (dims == 255) ? 1 : 1 + (dims / 8) % 8;
      const bool hdr = in.u8() & 1;
      std::vector<float> px(size_t(w) * h * 4);
      for (size_t k = 0; k < px.size(); ++k) {
        const float x = in.u8() / 255.0f;
        px[k] = (hdr && k % 4 != 3) ? x * x * 1e4f : x;
      }
      const uint8_t mode = in.u8();  // wrap per axis (4 modes each), interpolation, filter space
      images.push_back(make_image(px.data(), w, h, 4, 0, (flags & 2) ? ColorSpace::SRGB : ColorSpace::Linear,
                                  Wrap(mode % 4)));
      images.back().wrap_v = Wrap((mode / 4) % 4);
      set_filtering(images.back(), Interpolation((mode / 16) % 3),
                    (mode & 128) ? FilterSpace::Encoded : FilterSpace::Linear);
    }
  } catch (const Error&) {
    return 0;
  }

  try {
    const Mesh mesh = build_mesh(mi);
    SampleOptions o;
    const uint8_t m = in.u8();
    o.method = Method(m % 4);
    o.policy = Policy((m / 4) % 3);
    o.fixed_r = in.u8() % 6;
    o.max_r = in.u8() % 6;
    o.target_rmse = 0.5 + in.u8() / 16.0;
    o.weighting = (m & 64) ? Weighting::Surface : Weighting::Texture;
    o.fit_iterations = 1 + in.u8() % 40;
    o.max_quadrature = 1 + in.u8() % 16;
    o.threads = 1 + (m >> 7);
    o.max_bytes = size_t(64) << 20;
    SampleStats st;
    const MeshColors c = sample(mesh, images.data(), images.size(), o, &st);
    check_finite(c.colors.data(), c.colors.size());

    // Evaluate at a few queries, some outside the face (clamped onto it).
    std::vector<uint32_t> faces;
    std::vector<float> coords;
    for (int q = 0; q < 8; ++q) {
      faces.push_back(in.u8() % mesh.face_count());
      coords.push_back((int(in.u8()) - 32) / 192.0f);
      coords.push_back((int(in.u8()) - 32) / 192.0f);
    }
    std::vector<float> out(4 * faces.size());
    evaluate(mesh, c, faces.data(), coords.data(), faces.size(), (flags & 4) ? Filter::Nearest : Filter::Linear,
             out.data(), 1);
    check_finite(out.data(), out.size());

    const MeshColors mip = mip_level(mesh, c, in.u8() % 8, 1);
    check_finite(mip.colors.data(), mip.colors.size());
    // texture_error walks up to 2^22 texel centres per face by design (larger faces are
    // subsampled): ~30 faces at that bound took 85 s under ASan, past the fuzz timeout. Inputs
    // whose UV boxes hold more than 2^22 texel centres in all skip it (the walk's cost is bounded,
    // not a hang; its correctness on big faces is tested in tests/python/test_robustness.py).
    double footprint = 0;
    for (size_t f = 0; f < mesh.face_count(); ++f) {
      double lo[2] = {INFINITY, INFINITY}, hi[2] = {-INFINITY, -INFINITY};
      for (uint32_t k = 0; k < mesh.face_size(f); ++k)
        for (int a = 0; a < 2; ++a) {
          const double v = mesh.uv(mesh.corner(f, k))[a];
          lo[a] = std::min(lo[a], v), hi[a] = std::max(hi[a], v);
        }
      const Image& im = images[size_t(mesh.face_image[f]) < images.size() ? mesh.face_image[f] : 0];
      footprint += std::min(double(1 << 22), ((hi[0] - lo[0]) * im.width + 1) * ((hi[1] - lo[1]) * im.height + 1));
    }
    if (footprint <= double(1 << 22)) {
      const TextureError e = texture_error(mesh, images.data(), images.size(), c, 1);
      // NaN only when nothing could be measured because some face lies past 2^52 texels.
      if (!std::isfinite(e.rmse) && !(std::isnan(e.rmse) && e.faces_skipped > 0 && e.texels == 0)) std::abort();
    }

    TextureOptions to;
    to.adjust_8bit = flags & 8;
    to.max_level = (flags & 16) ? int(in.u8() % 6) : -1;
    to.max_size = (flags & 32) ? 64 : 4096;
    to.threads = 1;
    to.max_bytes = size_t(64) << 20;
    const MeshColorTexture t = pack_texture(mesh, c, to);
    const TextureContainer container = TextureContainer(in.u8() % 3);
    const std::vector<TextureImage> timg = texture_images(t, container);
    std::vector<float> lods(faces.size());
    for (float& l : lods) {
      const uint8_t b = in.u8();
      l = b == 255 ? NAN : b == 254 ? INFINITY : b == 253 ? -1e30f : b / 32.0f;
    }
    sample_texture(mesh, t, timg.data(), timg.size(), container, faces.data(), coords.data(), lods.data(), faces.size(),
                   TextureFilter(in.u8() % 3), out.data(), 1);
    for (size_t q = 0; q < faces.size(); ++q)  // a NaN level of detail gives NaN (documented)
      if (!std::isnan(lods[q])) check_finite(out.data() + 4 * q, 4);
    {
      const double seam = texture_seam_error(mesh, t, timg.data(), timg.size(), container, 0, 2, 1);
      if (!std::isfinite(seam)) std::abort();
      // Float textures are seam-free (SPEC 6), relative to the largest source value.
      double range = 1;
      for (const Image& im : images)
        for (int k = 0; k < 4; ++k) range = std::max(range, double(im.max_value[k]));
      if (seam > 1e-4 * range) std::abort();
    }
    int w, h;
    const std::vector<uint8_t> px = texture_u8(t, TextureContainer::Atlas, 0, &w, &h);
    (void)px;
  } catch (const Error&) {
    // invalid input, resource limits: fine
  }
  return 0;
}
