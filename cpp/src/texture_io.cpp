// Mesh color texture files (C. Yuksel, "Mesh Color Textures", HPG 2017) with OpenImageIO:
// 8-bit sRGB PNG of the base or atlas image (own deflate encoder, png_encode.h), half EXR with the
// chain as real MIP levels, float TIFF with one subimage per level; and reading any of them back.
// Built with MESHCOLORS_OIIO=OFF (the Blender build) the writers are the small ones at the end of
// this file and reading files throws IOError.
#ifndef MESHCOLORS_HAVE_OIIO
#define MESHCOLORS_HAVE_OIIO 1
#endif
#if MESHCOLORS_HAVE_OIIO
#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>
#endif
#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <iterator>
#include <limits>
#include <memory>
#include <string>

#include "exr_header_check.h"
#include "parallel.h"
#include "png_encode.h"
#include "srgb.h"
#include "texture_internal.h"

namespace meshcolors {

namespace {

std::atomic<long long> g_write_fault{-1};

std::string temporary_name(const std::string& path) {
  static std::atomic<unsigned> counter{0};
  return path + ".tmp" + std::to_string(long(::getpid())) + "-" + std::to_string(counter++);
}

// OpenEXR's chain goes down to 1x1 (round down): past L, 2x2 box filtering.
std::vector<TextureImage> exr_chain(const MeshColorTexture& t) {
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
  return levels;
}

#if MESHCOLORS_HAVE_OIIO
// OpenImageIO encodes PNG and EXR into memory (no disk I/O inside OpenEXR or libpng, which on a
// full disk hang or report success); write_file() then puts the bytes on disk, every byte
// checked. TIFF cannot go through memory (OIIO 2.4's TIFF writer rewinds its output for every
// subimage): libtiff writes a temporary file next to the target (it checks its writes), which is
// renamed over the target only when everything succeeded.
struct Encoder {
  std::string path, temp;
  std::vector<unsigned char> bytes;
  OIIO::Filesystem::IOVecOutput proxy{bytes};
  std::unique_ptr<OIIO::ImageOutput> out;
  bool done = false;

  explicit Encoder(const std::string& p) : path(p) {
    out = OIIO::ImageOutput::create(path);
    if (!out) throw IOError("cannot write '" + path + "': " + OIIO::geterror());
    if (std::string(out->format_name()) == "tiff") {
      const size_t dot = path.find_last_of('.'), slash = path.find_last_of('/');
      const std::string ext = dot != std::string::npos && (slash == std::string::npos || dot > slash) ? path.substr(dot) : "";
      temp = temporary_name(path) + ext;
    } else if (!out->supports("ioproxy") || !out->set_ioproxy(&proxy)) {
      throw IOError("cannot write '" + path + "': this format cannot be encoded in memory");
    }
  }
  ~Encoder() {
    if (!done && !temp.empty()) {
      out.reset();
      ::unlink(temp.c_str());
    }
  }
  // The name to give OpenImageIO's open().
  const std::string& target() const { return temp.empty() ? path : temp; }
  void fail() const {
    std::string why = out->geterror();
    throw IOError("cannot write '" + path + "': " + (why.empty() ? "the encoder failed" : why));
  }
  void finish() {
    // The return values decide (libtiff 4.5 under OIIO 2.4 leaves a spurious Exif error message on
    // every multi-subimage TIFF).
    if (!out->close()) fail();
    if (temp.empty()) {
      write_file(path, bytes.data(), bytes.size());
    } else if (::rename(temp.c_str(), path.c_str()) != 0) {
      throw IOError("cannot write '" + path + "': " + std::strerror(errno));
    }
    done = true;
  }
};
#endif  // MESHCOLORS_HAVE_OIIO

// The levels' 8-bit images a PNG of the container holds (the base image: level 0 alone), the
// others left empty.
std::vector<ImageU8> png_levels(const MeshColorTexture& t, TextureContainer container) {
  if (container == TextureContainer::Atlas) return texture_u8_levels(t);
  std::vector<ImageU8> levels(size_t(t.level_count));
  int w = 0, h = 0;
  levels[0].rgba = texture_u8(t, TextureContainer::Base, 0, &w, &h);
  levels[0].width = w, levels[0].height = h;
  return levels;
}

}  // namespace

void set_write_fault_for_testing(long long bytes) { g_write_fault.store(bytes); }

void write_file(const std::string& path, const unsigned char* bytes, size_t size) {
  write_file(path, {{bytes, size}});
}

void write_file(const std::string& path, const std::vector<std::pair<const unsigned char*, size_t>>& pieces) {
  const std::string tmp = temporary_name(path);
  auto error = [&](int err) { return IOError("cannot write '" + path + "': " + std::strerror(err)); };
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
  if (fd < 0) throw error(errno);
  auto fail = [&](int err) {
    ::close(fd);
    ::unlink(tmp.c_str());
    throw error(err);
  };
  const long long fault = g_write_fault.load();
  size_t written = 0;  // bytes of the file so far (the fault counts from the file's start)
  for (const auto& [bytes, size] : pieces) {
    size_t done = 0;
    while (done < size) {
      size_t chunk = std::min<size_t>(size - done, size_t(1) << 20);
      if (fault >= 0) {
        if (written >= size_t(fault)) fail(ENOSPC);
        chunk = std::min(chunk, size_t(fault) - written);
      }
      const ssize_t k = ::write(fd, bytes + done, chunk);
      if (k < 0) {
        if (errno == EINTR) continue;
        fail(errno);
      }
      if (k == 0) fail(ENOSPC);
      done += size_t(k);
      written += size_t(k);
    }
  }
  if (::close(fd) != 0) {  // network filesystems report a full disk here
    const int err = errno;
    ::unlink(tmp.c_str());
    throw error(err);
  }
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    const int err = errno;
    ::unlink(tmp.c_str());
    throw error(err);
  }
}

#if MESHCOLORS_HAVE_OIIO
// Own encoder (own deflate, zlib's checksums, parallel bands), not OpenImageIO's (libpng,
// adaptive filters, level 6): slightly smaller and 5-10x faster per thread on a noisy scan,
// where the PNGs were a large part of a 110 s export (issue 13; figures in png_encode.h).
void write_texture_png(const std::string& path, const MeshColorTexture& t, const std::vector<ImageU8>& levels,
                       TextureContainer container) {
  if (container == TextureContainer::Chain) container = TextureContainer::Base;
  const U8Frame frame(t, levels, container, 0, true);
  write_file(path, encode_png_rows(frame.width, frame.height, 0, [&](int y, uint8_t* scratch) { return frame.row(y, scratch); }).pieces);
}

void write_texture_png(const std::string& path, const MeshColorTexture& t, TextureContainer container) {
  write_texture_png(path, t, png_levels(t, container), container);
}

// The time stamp written into EXR (capDate) and TIFF (DateTime) files. OIIO writes the clock's
// otherwise; fixed, the same texture gives the same bytes (export is reproducible, tested).
constexpr const char* kFixedDateTime = "1970:01:01 00:00:00";

void write_texture_exr(const std::string& path, const MeshColorTexture& t) {
  Encoder enc(path);
  auto& out = enc.out;
  if (!out->supports("mipmap")) throw IOError("'" + path + "': this format cannot hold MIP levels");
  const std::vector<TextureImage> levels = exr_chain(t);
  for (size_t l = 0; l < levels.size(); ++l) {
    OIIO::ImageSpec spec(levels[l].width, levels[l].height, 4, OIIO::TypeDesc::HALF);
    spec.tile_width = spec.tile_height = 64;
    spec.attribute("textureformat", "Plain Texture");
    spec.attribute("openexr:levelmode", 1);     // MIPMAP_LEVELS
    spec.attribute("openexr:roundingmode", 0);  // ROUND_DOWN, as GL
    spec.attribute("oiio:ColorSpace", "Linear");
    spec.attribute("compression", "zip");
    spec.attribute("meshcolors:levels", t.chain_level_count);
    spec.attribute("DateTime", kFixedDateTime);
    const auto mode = l == 0 ? OIIO::ImageOutput::Create : OIIO::ImageOutput::AppendMIPLevel;
    if (!out->open(enc.target(), spec, mode) || !out->write_image(OIIO::TypeDesc::FLOAT, levels[l].texels.data())) enc.fail();
  }
  enc.finish();
}

void write_texture_tiff(const std::string& path, const MeshColorTexture& t) {
  Encoder enc(path);
  auto& out = enc.out;
  if (t.chain_level_count > 1 && !out->supports("multiimage"))
    throw IOError("'" + path + "': this format cannot hold several subimages");
  for (int l = 0; l < t.chain_level_count; ++l) {
    const TextureImage img = texture_image(t, TextureContainer::Chain, l);
    OIIO::ImageSpec spec(img.width, img.height, 4, OIIO::TypeDesc::FLOAT);
    spec.attribute("oiio:ColorSpace", "Linear");
    spec.attribute("compression", "zip");
    spec.attribute("meshcolors:levels", t.chain_level_count);
    spec.attribute("DateTime", kFixedDateTime);
    const auto mode = l == 0 ? OIIO::ImageOutput::Create : OIIO::ImageOutput::AppendSubimage;
    if (!out->open(enc.target(), spec, mode) || !out->write_image(OIIO::TypeDesc::FLOAT, img.texels.data())) enc.fail();
  }
  enc.finish();
}

std::vector<TextureImage> read_texture(const std::string& path, int* real_levels, size_t max_bytes) {
  OIIO::ImageSpec config;
  config.attribute("oiio:UnassociatedAlpha", 1);  // 8-bit files: raw straight alpha, decoded below
  check_exr_header(path);
  auto in = OIIO::ImageInput::open(path, &config);
  if (!in) {
    const std::string why = OIIO::geterror();
    throw IOError("cannot read '" + path + "': " + (why.empty() ? "unknown error" : why));
  }
  std::vector<TextureImage> images;
  int declared = -1;
  double total = 0;  // bytes of the images so far, checked against max_bytes from each header
  auto damaged = [&](bool ok) {
    std::string why = in->geterror();
    if (ok && why.empty()) return;
    if (why.empty()) why = OIIO::geterror();
    throw IOError("cannot read '" + path + "': " + (why.empty() ? "the decoder failed" : why));
  };
  for (int sub = 0; in->seek_subimage(sub, 0); ++sub) {
    for (int mip = 0; in->seek_subimage(sub, mip); ++mip) {
      const OIIO::ImageSpec& spec = in->spec();
      const int W = spec.width, H = spec.height, nc = spec.nchannels;
      if (W <= 0 || H <= 0 || W > (1 << 20) || H > (1 << 20) || nc < 1 || nc > 1024)
        throw IOError("'" + path + "' has an unsupported size or channel count");
      // From the header, before the pixels are allocated: the decode buffer and the RGBA texels.
      total += double(W) * double(H) * 16.0;
      if (total + double(W) * double(H) * 4.0 * nc > double(max_bytes))
        throw ResourceError("'" + path + "' is " + std::to_string(W) + " x " + std::to_string(H) +
                            " and would need more than max_bytes = " +
                            std::to_string(double(max_bytes) / double(1 << 30)) + " GiB to read");
      if (double(W) * H > 2e9) throw IOError("'" + path + "' has an unsupported size");
      if (declared < 0) declared = spec.get_int_attribute("meshcolors:levels", -1);
      const bool eight = spec.format == OIIO::TypeDesc::UINT8;
      std::vector<float> px(size_t(W) * H * nc);
      (void)in->geterror();  // clear what seeking reported (the loops end on a failed seek)
      damaged(in->read_image(sub, mip, 0, nc, OIIO::TypeDesc::FLOAT, px.data()));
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
  (void)in->geterror();
  damaged(in->close());
  if (images.empty()) throw IOError("'" + path + "' holds no image");
  if (real_levels) *real_levels = declared > 0 ? std::min<int>(declared, int(images.size())) : int(images.size());
  return images;
}

#else  // !MESHCOLORS_HAVE_OIIO
// The build without OpenImageIO (for Blender) writes the three containers with its own small
// writers, so exporting works inside Blender too: PNG (8-bit RGBA, straight alpha, sRGB chunk,
// zlib "stored" blocks: uncompressed, no zlib needed), OpenEXR (tiled 64x64, HALF, uncompressed,
// MIPMAP_LEVELS, ROUND_DOWN, with the "meshcolors:levels" attribute), TIFF (32-bit float RGBA,
// associated alpha, uncompressed, one IFD per level). Reading files needs OpenImageIO.

namespace {

[[noreturn]] void no_oiio(const std::string& path) {
  throw IOError("cannot read '" + path + "': this meshcolors was built without OpenImageIO (the build for "
                "Blender), so it reads no image files; pass pixels as arrays (Blender: the add-on reads "
                "images with Blender), or install the standalone package (pip install . with OpenImageIO)");
}

// The file is made in memory and written by write_file(): every byte checked, a temporary file
// renamed over the target, so a full disk leaves no partial file (as with OpenImageIO).
class Writer {
 public:
  explicit Writer(const std::string& path) : path_(path) {}
  void bytes(const void* p, size_t n) {
    const unsigned char* b = static_cast<const unsigned char*>(p);
    const size_t overlap = std::min(n, buf_.size() - pos_);
    std::memcpy(buf_.data() + pos_, b, overlap);
    buf_.insert(buf_.end(), b + overlap, b + n);
    pos_ += n;
  }
  template <class T>
  void le(T v) {  // little-endian integer or float
    unsigned char b[sizeof(T)];
    std::memcpy(b, &v, sizeof(T));
    bytes(b, sizeof(T));  // x86-64 and aarch64 Linux are little-endian (static_assert below)
  }
  void be32(uint32_t v) {
    const unsigned char b[4] = {uint8_t(v >> 24), uint8_t(v >> 16), uint8_t(v >> 8), uint8_t(v)};
    bytes(b, 4);
  }
  void str0(const char* s) { bytes(s, std::strlen(s) + 1); }
  uint64_t pos() const { return pos_; }
  void seek(uint64_t p) { pos_ = size_t(std::min<uint64_t>(p, buf_.size())); }
  void close() { write_file(path_, buf_.data(), buf_.size()); }

 private:
  std::string path_;
  std::vector<unsigned char> buf_;
  size_t pos_ = 0;
};
static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "the file writers assume a little-endian CPU");

uint32_t crc32(const unsigned char* p, size_t n, uint32_t c = 0xffffffffu) {
  static uint32_t table[256];
  static bool init = false;
  if (!init) {
    for (uint32_t i = 0; i < 256; ++i) {
      uint32_t v = i;
      for (int k = 0; k < 8; ++k) v = v & 1 ? 0xedb88320u ^ (v >> 1) : v >> 1;
      table[i] = v;
    }
    init = true;
  }
  for (size_t i = 0; i < n; ++i) c = table[(c ^ p[i]) & 0xff] ^ (c >> 8);
  return c;
}

void png_chunk(Writer& w, const char* type, const std::vector<unsigned char>& data) {
  w.be32(uint32_t(data.size()));
  std::vector<unsigned char> td(type, type + 4);
  td.insert(td.end(), data.begin(), data.end());
  w.bytes(td.data(), td.size());
  w.be32(crc32(td.data(), td.size()) ^ 0xffffffffu);
}

uint16_t float_to_half(float f) {  // round to nearest even; overflow to inf; NaN stays NaN
  uint32_t x;
  std::memcpy(&x, &f, 4);
  const uint32_t sign = (x >> 16) & 0x8000u;
  const uint32_t absx = x & 0x7fffffffu;
  if (absx >= 0x7f800000u) return uint16_t(sign | 0x7c00u | (absx > 0x7f800000u ? 0x200u : 0u));
  if (absx >= 0x477ff000u) return uint16_t(sign | 0x7c00u);  // >= 65520: rounds to inf
  if (absx < 0x38800000u) {                                   // subnormal half (or zero)
    if (absx < 0x33000000u) return uint16_t(sign);            // < 2^-25: rounds to 0
    const uint32_t e = absx >> 23, m = (absx & 0x7fffffu) | 0x800000u;
    const int shift = int(126 - e);  // h = m * 2^(e - 126): the bits to drop
    const uint32_t dropped = m & ((1u << shift) - 1), half = 1u << (shift - 1);
    uint32_t h = m >> shift;
    if (dropped > half || (dropped == half && (h & 1))) ++h;
    return uint16_t(sign | h);
  }
  uint32_t h = ((absx - 0x38000000u) >> 13);
  const uint32_t dropped = absx & 0x1fffu;
  if (dropped > 0x1000u || (dropped == 0x1000u && (h & 1))) ++h;
  return uint16_t(sign | h);
}

// A PNG of W x H 8-bit RGBA texels px (row 0 at top).
void write_png_stored(const std::string& path, const std::vector<uint8_t>& px, int W, int H) {
  // zlib stream of stored deflate blocks over the filtered rows (filter 0 = none).
  const size_t row = size_t(W) * 4 + 1, raw_size = row * H;
  std::vector<unsigned char> z;
  z.reserve(raw_size + raw_size / 65535 * 5 + 16);
  z.push_back(0x78);
  z.push_back(0x01);
  uint32_t a1 = 1, a2 = 0;  // Adler-32
  std::vector<unsigned char> raw(raw_size);
  for (int y = 0; y < H; ++y) {
    raw[y * row] = 0;
    std::memcpy(&raw[y * row + 1], &px[size_t(y) * W * 4], size_t(W) * 4);
  }
  for (unsigned char c : raw) {
    a1 = (a1 + c) % 65521u;
    a2 = (a2 + a1) % 65521u;
  }
  for (size_t off = 0; off < raw_size || off == 0; off += 65535) {
    const size_t n = std::min<size_t>(65535, raw_size - off);
    z.push_back(off + n >= raw_size ? 1 : 0);
    z.push_back(uint8_t(n));
    z.push_back(uint8_t(n >> 8));
    z.push_back(uint8_t(~n));
    z.push_back(uint8_t(~n >> 8));
    z.insert(z.end(), raw.begin() + off, raw.begin() + off + n);
    if (raw_size == 0) break;
  }
  const uint32_t adler = (a2 << 16) | a1;
  for (int k = 3; k >= 0; --k) z.push_back(uint8_t(adler >> (8 * k)));
  Writer w(path);
  const unsigned char sig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  w.bytes(sig, 8);
  std::vector<unsigned char> ihdr = {uint8_t(W >> 24), uint8_t(W >> 16), uint8_t(W >> 8), uint8_t(W),
                                     uint8_t(H >> 24), uint8_t(H >> 16), uint8_t(H >> 8), uint8_t(H),
                                     8, 6, 0, 0, 0};
  png_chunk(w, "IHDR", ihdr);
  png_chunk(w, "sRGB", {0});
  png_chunk(w, "IDAT", z);
  png_chunk(w, "IEND", {});
  w.close();
}

}  // namespace

void write_texture_png(const std::string& path, const MeshColorTexture& t, const std::vector<ImageU8>& levels,
                       TextureContainer container) {
  if (container == TextureContainer::Chain) container = TextureContainer::Base;
  int W, H;
  const std::vector<uint8_t> px = texture_u8(t, levels, container, 0, &W, &H);
  write_png_stored(path, px, W, H);
}

void write_texture_png(const std::string& path, const MeshColorTexture& t, TextureContainer container) {
  write_texture_png(path, t, png_levels(t, container), container);
}

void write_texture_exr(const std::string& path, const MeshColorTexture& t) {
  const std::vector<TextureImage> levels = exr_chain(t);
  const int W = levels[0].width, H = levels[0].height, T = 64;
  for (size_t l = 0; l < levels.size(); ++l)  // ROUND_DOWN level sizes, as OpenEXR computes them
    if (levels[l].width != std::max(1, W >> l) || levels[l].height != std::max(1, H >> l))
      throw IOError("'" + path + "': level " + std::to_string(l) + " is not a round-down MIP level");
  Writer w(path);
  w.le<int32_t>(20000630);
  w.le<int32_t>(2 | 0x200);  // version 2, single-part tiled
  auto attr = [&](const char* name, const char* type, const void* data, int32_t n) {
    w.str0(name);
    w.str0(type);
    w.le<int32_t>(n);
    w.bytes(data, size_t(n));
  };
  std::vector<unsigned char> ch;
  for (const char* c : {"A", "B", "G", "R"}) {
    ch.push_back(uint8_t(c[0]));
    ch.push_back(0);
    const int32_t v[4] = {1 /*HALF*/, 0 /*pLinear + reserved*/, 1, 1};
    const unsigned char* b = reinterpret_cast<const unsigned char*>(v);
    ch.insert(ch.end(), b, b + 16);
  }
  ch.push_back(0);
  attr("channels", "chlist", ch.data(), int32_t(ch.size()));
  const unsigned char none = 0;
  attr("compression", "compression", &none, 1);
  const int32_t box[4] = {0, 0, W - 1, H - 1};
  attr("dataWindow", "box2i", box, 16);
  attr("displayWindow", "box2i", box, 16);
  attr("lineOrder", "lineOrder", &none, 1);
  const float one = 1.0f, centre[2] = {0, 0};
  attr("pixelAspectRatio", "float", &one, 4);
  attr("screenWindowCenter", "v2f", centre, 8);
  attr("screenWindowWidth", "float", &one, 4);
  unsigned char tiles[9];
  const uint32_t ts = T;
  std::memcpy(tiles, &ts, 4);
  std::memcpy(tiles + 4, &ts, 4);
  tiles[8] = 1;  // MIPMAP_LEVELS | ROUND_DOWN << 4
  attr("tiles", "tiledesc", tiles, 9);
  const int32_t real = t.chain_level_count;
  attr("meshcolors:levels", "int", &real, 4);
  w.bytes(&none, 1);  // end of header
  size_t ntiles = 0;
  for (const TextureImage& img : levels) ntiles += size_t((img.width + T - 1) / T) * ((img.height + T - 1) / T);
  const uint64_t table = w.pos();
  std::vector<uint64_t> offsets;
  offsets.reserve(ntiles);
  for (size_t k = 0; k < ntiles; ++k) w.le<uint64_t>(0);
  std::vector<uint16_t> buf;
  for (size_t l = 0; l < levels.size(); ++l) {
    const TextureImage& img = levels[l];
    for (int ty = 0; ty < (img.height + T - 1) / T; ++ty)
      for (int tx = 0; tx < (img.width + T - 1) / T; ++tx) {
        const int x0 = tx * T, y0 = ty * T, tw = std::min(T, img.width - x0), th = std::min(T, img.height - y0);
        buf.clear();
        for (int y = y0; y < y0 + th; ++y)
          for (int c : {3, 2, 1, 0})  // A, B, G, R
            for (int x = x0; x < x0 + tw; ++x) buf.push_back(float_to_half(img.texels[(size_t(y) * img.width + x) * 4 + c]));
        offsets.push_back(w.pos());
        w.le<int32_t>(tx);
        w.le<int32_t>(ty);
        w.le<int32_t>(int32_t(l));
        w.le<int32_t>(int32_t(l));
        w.le<int32_t>(int32_t(buf.size() * 2));
        w.bytes(buf.data(), buf.size() * 2);  // little-endian halves
      }
  }
  w.seek(table);
  for (uint64_t o : offsets) w.le<uint64_t>(o);
  w.close();
}

void write_texture_tiff(const std::string& path, const MeshColorTexture& t) {
  Writer w(path);
  w.bytes("II", 2);
  w.le<uint16_t>(42);
  w.le<uint32_t>(8);  // first IFD offset is patched below; data follows the header
  std::vector<uint64_t> next_fields;  // where each IFD's "next IFD" offset lies
  uint64_t first_ifd_field = 4;
  for (int l = 0; l < t.chain_level_count; ++l) {
    const TextureImage img = texture_image(t, TextureContainer::Chain, l);
    const uint64_t bytes = uint64_t(img.width) * img.height * 16;
    if (w.pos() + bytes + 4096 > 0xffffffffull) throw IOError("'" + path + "': too large for a TIFF file");
    const uint32_t data = uint32_t(w.pos());
    w.bytes(img.texels.data(), size_t(bytes));  // row 0 at top, RGBA float
    if (w.pos() & 1) w.bytes("", 1);
    const uint32_t shorts = uint32_t(w.pos());  // BitsPerSample then SampleFormat, 4 shorts each
    for (int k = 0; k < 4; ++k) w.le<uint16_t>(32);
    for (int k = 0; k < 4; ++k) w.le<uint16_t>(3);  // IEEE float
    const uint32_t ifd = uint32_t(w.pos());
    const uint64_t prev = l == 0 ? first_ifd_field : next_fields.back();
    struct E { uint16_t tag, type; uint32_t count, value; };
    const E entries[] = {{256, 4, 1, uint32_t(img.width)}, {257, 4, 1, uint32_t(img.height)},
                         {258, 3, 4, shorts}, {259, 3, 1, 1}, {262, 3, 1, 2}, {273, 4, 1, data},
                         {277, 3, 1, 4}, {278, 4, 1, uint32_t(img.height)}, {279, 4, 1, uint32_t(bytes)},
                         {284, 3, 1, 1}, {338, 3, 1, 1 /*associated alpha*/}, {339, 3, 4, shorts + 8}};
    w.le<uint16_t>(uint16_t(std::size(entries)));
    for (const E& e : entries) {
      w.le<uint16_t>(e.tag);
      w.le<uint16_t>(e.type);
      w.le<uint32_t>(e.count);
      if (e.type == 3 && e.count == 1) {  // a SHORT value sits left-justified in the field
        w.le<uint16_t>(uint16_t(e.value));
        w.le<uint16_t>(0);
      } else {
        w.le<uint32_t>(e.value);
      }
    }
    next_fields.push_back(w.pos());
    w.le<uint32_t>(0);
    const uint64_t end = w.pos();
    w.seek(prev);
    w.le<uint32_t>(ifd);
    w.seek(end);
  }
  w.close();
}

std::vector<TextureImage> read_texture(const std::string& path, int*, size_t) { no_oiio(path); }

#endif  // MESHCOLORS_HAVE_OIIO

}  // namespace meshcolors
