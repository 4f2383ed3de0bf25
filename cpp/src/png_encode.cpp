// 8-bit RGBA PNG (W3C PNG Specification, 2nd ed.) with zlib (RFC 1950/1951), deflated in
// independent bands in parallel as pigz does (a sync flush ends each band on a byte boundary, so
// the raw deflate streams concatenate; Adler-32 combined over the bands).
#include "png_encode.h"

#if MESHCOLORS_HAVE_OIIO
#include <zlib.h>

#include <algorithm>
#include <cstring>
#include <string>

#include "meshcolors/meshcolors.h"
#include "parallel.h"

namespace meshcolors {

namespace {

void put_be32(std::vector<unsigned char>& out, uint32_t v) {
  const unsigned char b[4] = {uint8_t(v >> 24), uint8_t(v >> 16), uint8_t(v >> 8), uint8_t(v)};
  out.insert(out.end(), b, b + 4);
}

void chunk(std::vector<unsigned char>& out, const char* type, const unsigned char* data, size_t n) {
  put_be32(out, uint32_t(n));
  const size_t start = out.size();
  out.insert(out.end(), type, type + 4);
  out.insert(out.end(), data, data + n);
  uLong crc = crc32(0L, Z_NULL, 0);
  // crc32 takes uInt lengths: in pieces
  for (size_t k = start; k < out.size();) {
    const size_t m = std::min<size_t>(out.size() - k, size_t(1) << 30);
    crc = crc32(crc, out.data() + k, uInt(m));
    k += m;
  }
  put_be32(out, uint32_t(crc));
}

}  // namespace

std::vector<unsigned char> encode_png_rgba8(const uint8_t* rgba, int W, int H, int threads) {
  if (W <= 0 || H <= 0) throw Error("encode_png_rgba8: empty image");
  const size_t stride = size_t(W) * 4, row = stride + 1;
  // About 1 MiB of raw rows per band: enough for zlib's window, many bands for the threads.
  const size_t band_rows = std::max<size_t>(1, (size_t(1) << 20) / row);
  const size_t bands = (size_t(H) + band_rows - 1) / band_rows;
  std::vector<std::vector<unsigned char>> z(bands);
  std::vector<uLong> adler(bands), length(bands);
  parallel_for(bands, 1, threads, [&](size_t b0, size_t b1) {
    std::vector<unsigned char> raw;
    for (size_t b = b0; b < b1; ++b) {
      const size_t y0 = b * band_rows, y1 = std::min<size_t>(H, y0 + band_rows);
      raw.resize((y1 - y0) * row);
      for (size_t y = y0; y < y1; ++y) {  // filter Up (2): the byte minus the one above
        unsigned char* d = &raw[(y - y0) * row];
        const uint8_t* s = rgba + y * stride;
        d[0] = 2;
        if (y == 0) {
          std::memcpy(d + 1, s, stride);
        } else {
          const uint8_t* p = s - stride;
          for (size_t x = 0; x < stride; ++x) d[1 + x] = uint8_t(s[x] - p[x]);
        }
      }
      z_stream zs;
      std::memset(&zs, 0, sizeof zs);
      if (deflateInit2(&zs, 1, Z_DEFLATED, -15, 8, Z_RLE) != Z_OK) throw IOError("cannot encode a PNG: zlib deflateInit2 failed");
      std::vector<unsigned char>& out = z[b];
      out.resize(deflateBound(&zs, uLong(raw.size())) + 16);
      zs.next_in = raw.data();
      zs.avail_in = uInt(raw.size());
      zs.next_out = out.data();
      zs.avail_out = uInt(out.size());
      const int flush = b + 1 == bands ? Z_FINISH : Z_SYNC_FLUSH;
      const int rc = deflate(&zs, flush);
      const bool ok = flush == Z_FINISH ? rc == Z_STREAM_END : rc == Z_OK && zs.avail_in == 0;
      out.resize(zs.total_out);
      deflateEnd(&zs);
      if (!ok) throw IOError("cannot encode a PNG: zlib deflate failed");
      adler[b] = adler32(adler32(0L, Z_NULL, 0), raw.data(), uInt(raw.size()));
      length[b] = uLong(raw.size());
    }
  });
  std::vector<unsigned char> idat = {0x78, 0x01};  // zlib header: deflate, 32K window, fastest
  uLong a = adler32(0L, Z_NULL, 0);
  for (size_t b = 0; b < bands; ++b) {
    idat.insert(idat.end(), z[b].begin(), z[b].end());
    a = adler32_combine(a, adler[b], z_off_t(length[b]));
    std::vector<unsigned char>().swap(z[b]);
  }
  put_be32(idat, uint32_t(a));
  std::vector<unsigned char> out = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  out.reserve(idat.size() + 128 + idat.size() / (size_t(1) << 30) * 12);
  const unsigned char ihdr[13] = {uint8_t(W >> 24), uint8_t(W >> 16), uint8_t(W >> 8), uint8_t(W),
                                  uint8_t(H >> 24), uint8_t(H >> 16), uint8_t(H >> 8), uint8_t(H),
                                  8, 6, 0, 0, 0};
  chunk(out, "IHDR", ihdr, 13);
  const unsigned char perceptual = 0;
  chunk(out, "sRGB", &perceptual, 1);
  for (size_t k = 0; k < idat.size(); k += size_t(1) << 30)  // chunk lengths are 31-bit
    chunk(out, "IDAT", idat.data() + k, std::min<size_t>(idat.size() - k, size_t(1) << 30));
  chunk(out, "IEND", nullptr, 0);
  return out;
}

}  // namespace meshcolors
#endif  // MESHCOLORS_HAVE_OIIO
