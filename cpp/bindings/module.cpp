// meshcolors._core: the compiled half of the meshcolors Python package.
#include "py_types.h"

PYBIND11_MODULE(_core, m) {
  m.doc() = "Mesh colors (Yuksel 2010) and mesh color textures (Yuksel 2017): compiled core";
  // False in the build for Blender: no image file reading (the writers are the core's own).
  m.attr("HAS_OPENIMAGEIO") = bool(MESHCOLORS_HAVE_OIIO);
  bind_mesh(m);
  bind_options(m);
  bind_colors(m);
  bind_texture(m);
}
