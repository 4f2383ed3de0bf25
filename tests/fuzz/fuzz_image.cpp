// libFuzzer harness for image decoding and the mesh color texture's reference sampler (issue 12):
// bytes -> an image file (any format OpenImageIO reads, chosen by one byte) -> read_image and
// read_texture (bounded by max_bytes), then the decoded images as the texture images of a small
// packed mesh -> sample_texture and texture_seam_error at fuzzed queries. Damaged files must throw
// IOError / ResourceError (caught here); a crash, a sanitizer report, an uncaught exception, or a
// non-finite sample from finite images is a finding.
//
// Input layout: byte 0 picks the extension, bytes 1..24 the queries, the rest is the file.
// Seeds (real small files with that prefix): tests/fuzz/corpus/image, made by make_corpus.py.
//
//   build-asan/fuzz_image -max_total_time=20 build-asan/fuzz-corpus-image tests/fuzz/corpus/image
#include <OpenImageIO/imageio.h>
#include <fcntl.h>
#include <unistd.h>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <vector>

#include "meshcolors/meshcolors.h"
#include "meshcolors/texture.h"
#include "test_helpers.h"

using namespace meshcolors;

namespace {

const char* const kExtensions[] = {".png", ".jpg", ".exr", ".tif", ".tga", ".bmp", ".hdr", ".pnm"};

// A 2x2 grid of triangles plus one quad, packed once: the texture whose images the fuzz replaces.
struct Fixture {
  testing::MeshData d;
  Mesh mesh;
  MeshColorTexture texture;
  Fixture() {
    for (int y = 0; y <= 2; ++y)
      for (int x = 0; x <= 3; ++x) d.positions.insert(d.positions.end(), {float(x), float(y), 0.0f});
    auto id = [](int x, int y) { return uint32_t(y * 4 + x); };
    auto corner = [&](uint32_t v) {
      d.corners.push_back(v);
      d.uvs.push_back(d.positions[3 * v] / 3.0f);
      d.uvs.push_back(d.positions[3 * v + 1] / 2.0f);
    };
    for (int y = 0; y < 2; ++y)
      for (int x = 0; x < 2; ++x) {
        d.sizes.insert(d.sizes.end(), {3, 3});
        for (uint32_t v : {id(x, y), id(x + 1, y), id(x + 1, y + 1), id(x, y), id(x + 1, y + 1), id(x, y + 1)}) corner(v);
      }
    d.sizes.push_back(4);
    for (uint32_t v : {id(2, 0), id(3, 0), id(3, 1), id(2, 1)}) corner(v);
    mesh = build_mesh(d.input());
    std::vector<uint8_t> r(mesh.face_count());
    for (size_t f = 0; f < r.size(); ++f) r[f] = uint8_t(1 + f % 3);
    MeshColors c = allocate_colors(mesh, r.data(), size_t(64) << 20);
    for (size_t k = 0; k < c.colors.size(); ++k) c.colors[k] = (k % 4 == 3) ? 1.0f : float((k * 37) % 101) / 100.0f;
    TextureOptions o;
    o.threads = 1;
    texture = pack_texture(mesh, c, o);
  }
};

const Fixture& fixture() {
  static const Fixture f;
  return f;
}

std::string scratch(const char* ext) {
  const char* dir = access("/dev/shm", W_OK) == 0 ? "/dev/shm" : "/tmp";
  return std::string(dir) + "/meshcolors_fuzz_image_" + std::to_string(long(getpid())) + ext;
}

bool all_finite(const std::vector<TextureImage>& images) {
  for (const TextureImage& im : images)
    for (float v : im.texels)
      if (!std::isfinite(v)) return false;
  return true;
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  OIIO::attribute("threads", 1);
  OIIO::attribute("exr_threads", 1);
  (void)fixture();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 25) return 0;
  const char* ext = kExtensions[data[0] % (sizeof(kExtensions) / sizeof(kExtensions[0]))];
  const uint8_t* q = data + 1;
  const std::string path = scratch(ext);
  {
    const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
    if (fd < 0) return 0;
    const ssize_t n = ::write(fd, data + 25, size - 25);
    ::close(fd);
    if (n != ssize_t(size - 25)) return 0;
  }
  const size_t limit = size_t(64) << 20;
  try {
    const Image im = read_image(path, nullptr, Wrap(q[0] % 3), limit);
    if (im.width <= 0 || im.height <= 0 || !im.texels) std::abort();
    for (size_t k = 0; k < size_t(im.width) * im.height * 4; ++k)
      if (!std::isfinite(im.texels[k])) std::abort();  // documented: non-finite texels read as 0
    float out[4];
    sample_bilinear(im, (int(q[1]) - 128) / 16.0, (int(q[2]) - 128) / 16.0, out);
    for (float v : out)
      if (!std::isfinite(v)) std::abort();
  } catch (const Error&) {
  }

  std::vector<TextureImage> images;
  int real = 0;
  try {
    images = read_texture(path, &real, limit);
    if (images.empty() || real < 1 || real > int(images.size())) std::abort();
  } catch (const Error&) {
    ::unlink(path.c_str());
    return 0;
  }
  ::unlink(path.c_str());

  // The decoded images as a texture's images: any size, any count, the sampler must stay inside.
  const Fixture& fx = fixture();
  const TextureContainer container = TextureContainer(q[3] % 3);
  const TextureFilter filter = TextureFilter(q[4] % 3);
  uint32_t faces[4];
  float coords[8], lods[4], out[16];
  for (int k = 0; k < 4; ++k) {
    faces[k] = q[5 + k] % fx.mesh.face_count();
    coords[2 * k] = (int(q[9 + 2 * k]) - 32) / 192.0f;
    coords[2 * k + 1] = (int(q[10 + 2 * k]) - 32) / 192.0f;
    const uint8_t b = q[17 + k];
    lods[k] = b == 255 ? NAN : b == 254 ? INFINITY : b / 32.0f;
  }
  try {
    sample_texture(fx.mesh, fx.texture, images.data(), images.size(), container, faces, coords, lods, 4, filter, out, 1);
    if (all_finite(images))
      for (float v : out)
        if (!std::isfinite(v)) std::abort();
    const double seam = texture_seam_error(fx.mesh, fx.texture, images.data(), images.size(), container,
                                           q[21] % fx.texture.level_count, 1 + q[22] % 3, 1, q[23] & 1);
    if (all_finite(images) && !std::isfinite(seam)) std::abort();
  } catch (const Error&) {
  }
  return 0;
}
