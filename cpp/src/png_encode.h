// Internal: 8-bit RGBA PNG encoding with an own deflate (zlib gives the checksums), in parallel over
// fixed bands of rows (the build with OpenImageIO, where zlib is there already).
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <utility>
#include <vector>

namespace meshcolors {

// The bytes of a PNG (RGBA, 8 bits, straight alpha, an sRGB chunk) of width x height texels,
// row 0 at the top. Every row has filter Up; the rows are deflated in bands of a fixed size that
// depends on the width only, each band on its own (no shared history) as one dynamic-Huffman
// block of literals and runs of >= 8 equal bytes (matches at distance 1, the runs zlib's Z_RLE
// finds, so the empty texels between blocks cost next to nothing), joined with sync flushes: the
// bytes do not depend on `threads` (0: all cores). Why: on the generated 4096^2 scan of
// bench/output_size.py at density, level 0 (6063 x 9546) was 131.3 MB with zlib level 1 Z_RLE
// against 133.2 MB from libpng's defaults; on noise a match search finds nothing, so zlib's cost
// (119 MB/s per thread for Z_RLE on a band of the scan at auto) was the per-byte bookkeeping.
// Measured on a noisy blub atlas (3439 x 5058, 69.6 MB raw), CPU seconds of the PNG write less
// the 8-bit conversion, both threads: 0.80 s with zlib, 0.47 s now (of which the deflate is a
// small part: copies, page faults, the checksums), 40.89 -> 40.74 MB.
std::vector<unsigned char> encode_png_rgba8(const uint8_t* rgba, int width, int height, int threads);

// A file's bytes as pieces in order (`bytes` holds what they point into).
struct FileBytes {
  std::vector<std::vector<unsigned char>> bytes;
  std::vector<std::pair<const unsigned char*, size_t>> pieces;
  size_t size() const;
};
// Row y (from the top) of an image, width * 4 bytes: a pointer to it, or `scratch` (width * 4
// bytes) filled with it and returned. Called from several threads at once.
using PngRows = std::function<const uint8_t*(int y, uint8_t* scratch)>;
// encode_png_rgba8's bytes, the rows read from `rows` as each band is deflated, as pieces: the
// bands' deflate streams are not joined into one buffer (they were copied twice, and the whole
// file a third time, on the 4096^2 scan's 135 MB of PNGs: fresh pages, issue 13 goal 7).
FileBytes encode_png_rows(int width, int height, int threads, const PngRows& rows);

}  // namespace meshcolors
