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
// Throws Error when zlib fails. Why these choices: on a noisy 4096^2 scan's level 0 they give a
// file 8% smaller than libpng's defaults (adaptive filters, level 6) at several times the speed
// (bench/output_size.py; numbers in the commit).
std::vector<unsigned char> encode_png_rgba8(const uint8_t* rgba, int width, int height, int threads);

}  // namespace meshcolors
