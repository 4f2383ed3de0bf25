// Internal: 8-bit RGBA PNG encoding with zlib, in parallel over fixed bands of rows (the build
// with OpenImageIO, where zlib is there already).
#pragma once

#include <cstdint>
#include <vector>

namespace meshcolors {

// The bytes of a PNG (RGBA, 8 bits, straight alpha, an sRGB chunk) of width x height texels,
// row 0 at the top. Every row has filter Up; the rows are deflated (zlib, level 1, Z_RLE) in
// bands of a fixed size that depends on the width only, each band on its own (no shared
// history), concatenated with sync flushes: the bytes do not depend on `threads` (0: all cores).
// Throws IOError when zlib fails. Why these choices, measured on the generated 4096^2 scan of
// bench/output_size.py (loaded 2-core machine): its level 0 (6063 x 9546) is 131.3 MB against
// 133.2 MB from libpng's defaults (adaptive filters, level 6), and on a band of it one thread
// deflates Up + Z_RLE at 29 MB/s, level 6 at 3-6 MB/s, level 1 at 8-12 MB/s.
std::vector<unsigned char> encode_png_rgba8(const uint8_t* rgba, int width, int height, int threads);

}  // namespace meshcolors
