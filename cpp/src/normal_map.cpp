// Tangent-space normal maps: marking images, checking that a mesh can decode them
// (normal_map.h says how they are decoded and why into object space).
#include "normal_map.h"

#include <string>

namespace meshcolors {

Image& set_normal_map(Image& image, NormalMap kind) {
  if (kind != NormalMap::None && image.space == ColorSpace::SRGB)
    throw Error("a normal map holds non-color data: read it with colorspace 'linear' (Non-Color), not sRGB");
  image.normal_map = kind;
  return image;
}

void check_normal_maps(const Mesh& mesh, const Image* images, size_t image_count) {
  if (mesh.has_tangents()) return;
  for (size_t f = 0; f < mesh.face_count(); ++f) {
    const size_t i = size_t(mesh.face_image[f]);
    if (i < image_count && images[i].normal_map == NormalMap::Tangent)
      throw Error("image " + std::to_string(i) +
                  " is a tangent-space normal map but the mesh has no tangents: pass corner_tangents and "
                  "corner_normals (the tangent frame of the UV map the normal map was painted for)");
  }
}

}  // namespace meshcolors
