// Image taps: wrap per axis (and Clip), interpolation (closest, cubic B-spline) and the encoded
// filter space, through sample_bilinear and through the sampler's fast path (issue 10).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "meshcolors/meshcolors.h"
#include "meshcolors/texture.h"
#include "texel_fetch.h"

using namespace meshcolors;

namespace {

Image ramp_image(int w, int h, Wrap wrap) {
  std::vector<float> px(size_t(w) * h * 3);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      for (int c = 0; c < 3; ++c) px[(size_t(y) * w + x) * 3 + c] = float(x) / w + 0.01f * y;
  return make_image(px.data(), w, h, 3, 0, ColorSpace::Linear, wrap);
}

float tap(const Image& im, double u, double v) {
  float out[4];
  sample_bilinear(im, u, v, out);
  return out[0];
}

}  // namespace

TEST(Image, WrapPerAxis) {
  Image im = ramp_image(8, 8, Wrap::Mirror);
  im.wrap_v = Wrap::Clamp;
  EXPECT_FLOAT_EQ(tap(im, 1.7, 0.4), tap(im, 0.3, 0.4));    // mirrored in u
  EXPECT_FLOAT_EQ(tap(im, 0.3, 2.5), tap(im, 0.3, 1.0));    // clamped in v
  EXPECT_FLOAT_EQ(tap(im, 0.3, -3.0), tap(im, 0.3, 0.0));
  im.wrap_u = Wrap::Repeat;
  EXPECT_NEAR(tap(im, 1.3, 0.4), tap(im, 0.3, 0.4), 1e-6);
}

TEST(Image, ClipIsZeroOutside) {
  Image im = ramp_image(4, 4, Wrap::Clip);
  EXPECT_EQ(tap(im, 1.5, 0.5), 0.0f);
  EXPECT_EQ(tap(im, 0.5, -0.5), 0.0f);
  EXPECT_GT(tap(im, 0.5, 0.5), 0.0f);
  float out[4];
  sample_bilinear(im, -0.5, 0.5, out);
  EXPECT_EQ(out[3], 1.0f);  // no alpha channel: opaque black, as Cycles' Color output shows it
  const float rgba[4 * 4] = {1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1};
  Image with_alpha = make_image(rgba, 2, 2, 4, 0, ColorSpace::Linear, Wrap::Clip);
  sample_bilinear(with_alpha, -0.5, 0.5, out);
  EXPECT_EQ(out[3], 0.0f);  // with alpha: transparent
  sample_bilinear(with_alpha, 0.0, 0.5, out);  // on the border: half the alpha, premultiplied
  EXPECT_NEAR(out[3], 0.5f, 1e-6);
  EXPECT_NEAR(out[0], 0.5f, 1e-6);
}

TEST(Image, ClosestAndCubic) {
  Image im = ramp_image(8, 1, Wrap::Repeat);
  set_filtering(im, Interpolation::Closest, FilterSpace::Linear);
  for (double u : {0.01, 0.124, 0.126, 0.51, 0.99, 1.01, -0.01})
    EXPECT_FLOAT_EQ(tap(im, u, 0.5), float(std::fmod(std::floor(u * 8) + 8, 8.0) / 8)) << u;
  set_filtering(im, Interpolation::Cubic, FilterSpace::Linear);
  im.wrap_u = Wrap::Clamp;
  for (double u : {0.3, 0.4, 0.55, 0.6})  // a B-spline reproduces the linear ramp inside
    EXPECT_NEAR(tap(im, u, 0.5), u - 0.5 / 8, 1e-5) << u;
}

TEST(Image, EncodedFilterSpace) {
  const uint8_t px[6] = {0, 0, 0, 255, 255, 255};
  Image lin = make_image_u8(px, 2, 1, 3, 0, ColorSpace::SRGB, Wrap::Clamp);
  Image enc = lin;
  set_filtering(enc, Interpolation::Linear, FilterSpace::Encoded);
  ASSERT_NE(enc.encoded, nullptr);
  EXPECT_NEAR(tap(lin, 0.5, 0.5), 0.5f, 1e-6);
  const float half = std::pow((0.5f + 0.055f) / 1.055f, 2.4f);
  EXPECT_NEAR(tap(enc, 0.5, 0.5), half, 1e-5);
  EXPECT_NEAR(tap(enc, 0.25, 0.5), tap(lin, 0.25, 0.5), 1e-6);  // texel centres agree
  Image linear_source = ramp_image(2, 1, Wrap::Clamp);
  set_filtering(linear_source, Interpolation::Linear, FilterSpace::Encoded);
  EXPECT_EQ(linear_source.encoded, nullptr);  // only sRGB images have codes to filter
}

// An sRGB RGBA image of random codes filtered encoded (alpha 0, 255 and between among them).
Image random_encoded_image(int w, int h, Wrap wrap) {
  std::mt19937 rng(7);
  std::vector<uint8_t> px(size_t(w) * h * 4);
  for (size_t k = 0; k < px.size(); ++k) px[k] = uint8_t(rng() % 256);
  for (size_t k = 3; k < px.size(); k += 16) px[k] = 0;
  for (size_t k = 7; k < px.size(); k += 16) px[k] = 255;
  Image im = make_image_u8(px.data(), w, h, 4, 0, ColorSpace::SRGB, wrap);
  set_filtering(im, Interpolation::Linear, FilterSpace::Encoded);
  return im;
}

TEST(Image, EncodedInsideTapsEqualFetchFiltered) {
  // The inside kernels on an encoded image (fetch_inside_x4 / _small, then decode_encoded_x4;
  // fetch_inside_decoded; fetch_bilinear) give fetch_filtered's taps bit for bit.
  const Image im = random_encoded_image(37, 29, Wrap::Repeat);
  ASSERT_TRUE(filters_encoded(im));
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> ux(0.02f, 35.98f), uy(0.02f, 27.98f);
  const TexelFrame frame;  // origin 0: local coordinates are texel coordinates
  const InsideTaps4<true> x4(im, 0);
  for (int n = 0; n < 2000; ++n) {
    f4 X, Y;
    for (int k = 0; k < 4; ++k) X[k] = ux(rng), Y[k] = uy(rng);
    if (n == 0) X[1] = 3.0f, Y[1] = 5.0f;  // a texel centre: the taps' fractions 0
    f4 got[4], big[4];
    x4(X, Y, got);
    fetch_inside_x4(im.encoded, im.width, 0, X, Y, big);
    decode_encoded_x4(big);
    for (int k = 0; k < 4; ++k) {
      const int64_t gx = int64_t(std::floor(X[k])), gy = int64_t(std::floor(Y[k]));
      float want[4], one[4], general[4], g4[4], b4[4];
      fetch_filtered(im, gx, gy, X[k] - float(gx), Y[k] - float(gy), want);
      fetch_inside_decoded(im, 0, X[k], Y[k], one);
      fetch_bilinear(im, frame, X[k], Y[k], general);
      store4(g4, got[k]), store4(b4, big[k]);
      ASSERT_EQ(std::memcmp(want, g4, sizeof want), 0) << "InsideTaps4 at " << X[k] << ", " << Y[k];
      ASSERT_EQ(std::memcmp(want, b4, sizeof want), 0) << "fetch_inside_x4 at " << X[k] << ", " << Y[k];
      ASSERT_EQ(std::memcmp(want, one, sizeof want), 0) << "fetch_inside_decoded at " << X[k] << ", " << Y[k];
      ASSERT_EQ(std::memcmp(want, general, sizeof want), 0) << "fetch_bilinear at " << X[k] << ", " << Y[k];
    }
  }
}

TEST(Image, EncodedSamplerFastPathEqualsGeneralPath) {
  // A triangle and a quad inside an encoded image (the samplers' inside kernels), against the
  // same faces one image width to the right (Repeat: the same texels through the general taps,
  // the same local coordinates: UVs in 64ths). Point colors bit for bit. Area and fit: the
  // triangle's residual integrals take residual_triangle_inside (as on linear images), whose
  // per-cell sums round otherwise than the general walk's: within 1e-6 (measured here: area 2.5e-7, fit 4.9e-7).
  const float pos[15] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0, 2, 0.5f, 0};
  const uint32_t sizes[2] = {4, 3}, cv[7] = {0, 1, 2, 3, 1, 4, 2};
  const float uv[14] = {5 / 64.f, 6 / 64.f, 40 / 64.f, 3 / 64.f, 43 / 64.f, 37 / 64.f, 7 / 64.f, 41 / 64.f,
                        40 / 64.f, 3 / 64.f, 59 / 64.f, 20 / 64.f, 43 / 64.f, 37 / 64.f};
  float shifted[14];
  for (int k = 0; k < 14; ++k) shifted[k] = k % 2 == 0 ? uv[k] + 1.0f : uv[k];
  auto mesh_with = [&](const float* uvs) {
    MeshInput in;
    in.positions = pos, in.vertex_count = 5, in.face_sizes = sizes, in.face_count = 2;
    in.corner_vertices = cv, in.corner_count = 7, in.corner_uvs = uvs;
    return build_mesh(in);
  };
  const Mesh inside = mesh_with(uv), across = mesh_with(shifted);
  const Image im = random_encoded_image(64, 64, Wrap::Repeat);
  for (Method method : {Method::Point, Method::Area, Method::Fit})
    for (int r : {2, 6}) {
      SampleOptions o;
      o.method = method, o.policy = Policy::Fixed, o.fixed_r = r;
      const MeshColors a = sample(inside, &im, 1, o), b = sample(across, &im, 1, o);
      ASSERT_EQ(a.colors.size(), b.colors.size());
      if (method == Method::Point) {
        EXPECT_EQ(std::memcmp(a.colors.data(), b.colors.data(), a.colors.size() * sizeof(float)), 0) << "r = " << r;
        continue;
      }
      float worst = 0;
      for (size_t i = 0; i < a.colors.size(); ++i) worst = std::max(worst, std::fabs(a.colors[i] - b.colors[i]));
      EXPECT_LE(worst, 1e-6f) << "method " << int(method) << ", r = " << r;
    }
}

TEST(Image, SamplerUsesTheImageFiltering) {
  // One quad over the image, point sampled at r = 5: Closest gives the texel under each
  // sample, not the bilinear blend.
  const float pos[12] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0};
  const float uv[8] = {0, 0, 1, 0, 1, 1, 0, 1};
  const uint32_t sizes[1] = {4}, cv[4] = {0, 1, 2, 3};
  MeshInput in;
  in.positions = pos, in.vertex_count = 4, in.face_sizes = sizes, in.face_count = 1;
  in.corner_vertices = cv, in.corner_count = 4, in.corner_uvs = uv;
  Mesh mesh = build_mesh(in);
  Image im = ramp_image(4, 4, Wrap::Clamp);
  set_filtering(im, Interpolation::Closest, FilterSpace::Linear);
  SampleOptions o;
  o.method = Method::Point, o.policy = Policy::Fixed, o.fixed_r = 5;
  MeshColors c = sample(mesh, &im, 1, o);
  const uint32_t face[1] = {0};
  const float q[2] = {0.3f, 0.6f};  // texel column 1, off its centre
  float out[4];
  evaluate(mesh, c, face, q, 1, Filter::Linear, out);
  float want[4];
  sample_bilinear(im, 0.3, 0.6, want);
  EXPECT_NEAR(out[0], want[0], 1e-5);
  EXPECT_NEAR(out[0], 0.25f + 0.01f * 1, 1e-5);  // column 1 of 4, row 1 (v = 0.6 from the bottom)
}

// fuzz_image's out-of-memory input, rebuilt: an OpenEXR header whose first attribute declares
// 1,845,493,779 bytes in a 64-byte file. OpenEXR 3.1 allocated that much inside
// ImageInput::open (1.9 GB, 1.5 s); the header check refuses it first with a clear IOError.
TEST(ImageRead, ExrHeaderDeclaringMoreThanTheFileIsRefused) {
  std::string bytes = {'\x76', '\x2f', '\x31', '\x01', '\x02', '\x00', '\x00', '\x00'};
  bytes += std::string("capDate") + '\0' + "string" + '\0';
  const uint32_t size = 1845493779u;
  for (int k = 0; k < 4; ++k) bytes.push_back(char((size >> (8 * k)) & 0xff));
  bytes += "compression";
  const std::string path = testing::TempDir() + "damaged_header.exr";
  {
    std::FILE* f = std::fopen(path.c_str(), "wb");
    ASSERT_NE(f, nullptr);
    std::fwrite(bytes.data(), 1, bytes.size(), f);
    std::fclose(f);
  }
  for (int texture = 0; texture < 2; ++texture) {
    try {
      if (texture) {
        int real_levels = 0;
        meshcolors::read_texture(path, &real_levels, size_t(1) << 30);
      } else {
        meshcolors::read_image(path, nullptr, meshcolors::Wrap::Repeat, size_t(1) << 30);
      }
      FAIL() << "no error";
    } catch (const meshcolors::IOError& e) {
      EXPECT_NE(std::string(e.what()).find("damaged OpenEXR header: attribute 'capDate'"), std::string::npos) << e.what();
    }
  }
  std::remove(path.c_str());
}
