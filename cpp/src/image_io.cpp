// Reading source images with OpenImageIO (MESHCOLORS_OIIO=OFF, the build for Blender: IOError).
#ifndef MESHCOLORS_HAVE_OIIO
#define MESHCOLORS_HAVE_OIIO 1
#endif
#if MESHCOLORS_HAVE_OIIO
#include <OpenImageIO/imageio.h>
#endif

#include <algorithm>
#include <cctype>
#include <memory>
#include <string>
#include <vector>

#include "exr_header_check.h"
#include "meshcolors/meshcolors.h"

namespace meshcolors {

#if !MESHCOLORS_HAVE_OIIO
Image read_image(const std::string& path, const ColorSpace*, Wrap, size_t) {
  throw IOError("cannot read image '" + path + "': this meshcolors was built without OpenImageIO (the build "
                "for Blender), so it reads no image files; pass the pixels as an array (mc.Image(array, ...)), "
                "or install the standalone package (pip install . with OpenImageIO)");
}
#else
Image read_image(const std::string& path, const ColorSpace* space_override, Wrap wrap, size_t max_bytes) {
  // Straight (unassociated) alpha, so sRGB decoding happens before premultiplying.
  OIIO::ImageSpec config;
  config.attribute("oiio:UnassociatedAlpha", 1);
  check_exr_header(path);
  auto in = OIIO::ImageInput::open(path, &config);
  if (!in) {
    std::string why = OIIO::geterror();
    throw IOError("cannot read image '" + path + "': " + (why.empty() ? "unknown error" : why));
  }
  const OIIO::ImageSpec& spec = in->spec();
  const int w = spec.width, h = spec.height, nc = std::min(spec.nchannels, 4);
  if (w <= 0 || h <= 0 || w > 65536 || h > 65536 || nc < 1)
    throw IOError("image '" + path + "' has an unsupported size or channel count");
  const bool eight_bit = spec.format == OIIO::TypeDesc::UINT8;
  // Memory from the header alone, before any allocation: the decode buffer and the float texels.
  const double need = double(w) * double(h) * (double(nc) * (eight_bit ? 1 : 4) + 16.0);
  if (need > double(max_bytes))
    throw ResourceError("image '" + path + "' is " + std::to_string(w) + " x " + std::to_string(h) +
                        " and would need " + std::to_string(need / double(1 << 30)) + " GiB, over max_bytes = " +
                        std::to_string(double(max_bytes) / double(1 << 30)) + " GiB");
  const bool is_float = spec.format.basetype == OIIO::TypeDesc::FLOAT || spec.format.basetype == OIIO::TypeDesc::HALF ||
                        spec.format.basetype == OIIO::TypeDesc::DOUBLE;
  ColorSpace space = is_float ? ColorSpace::Linear : ColorSpace::SRGB;
  std::string cs = spec.get_string_attribute("oiio:ColorSpace");
  std::transform(cs.begin(), cs.end(), cs.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  if (cs.find("srgb") != std::string::npos) space = ColorSpace::SRGB;
  else if (cs.find("linear") != std::string::npos || cs == "raw" || cs == "scene_linear") space = ColorSpace::Linear;
  if (space_override) space = *space_override;

  // A decoder may finish read_image "successfully" on a damaged file (libjpeg fills a truncated
  // JPEG with grey and only warns): anything it reported makes the read fail.
  auto damaged = [&](bool ok) {
    std::string why = in->geterror();
    if (ok && why.empty()) return;
    if (why.empty()) why = OIIO::geterror();
    throw IOError("cannot read image '" + path + "': " + (why.empty() ? "the decoder failed" : why));
  };
  Image image;
  if (eight_bit) {
    std::vector<uint8_t> pixels(size_t(w) * h * nc);
    damaged(in->read_image(0, 0, 0, nc, OIIO::TypeDesc::UINT8, pixels.data()));
    image = make_image_u8(pixels.data(), w, h, nc, 0, space, wrap);
  } else {
    std::vector<float> pixels(size_t(w) * h * nc);
    damaged(in->read_image(0, 0, 0, nc, OIIO::TypeDesc::FLOAT, pixels.data()));
    for (float& v : pixels)
      if (!std::isfinite(v)) v = 0;  // NaN and infinite texels of float files read as 0 (documented)
    image = make_image(pixels.data(), w, h, nc, 0, space, wrap);
  }
  damaged(in->close());
  return image;
}
#endif

}  // namespace meshcolors
