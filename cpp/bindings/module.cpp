// meshcolors._core: the compiled half of the meshcolors Python package.
#include "py_types.h"

PYBIND11_MODULE(_core, m) {
  m.doc() = "Mesh colors (Yuksel 2010) and mesh color textures (Yuksel 2017): compiled core";
#ifdef MESHCOLORS_NO_OIIO
  m.attr("HAS_OPENIMAGEIO") = false;  // the Blender build: no file reading or writing in the core
#else
  m.attr("HAS_OPENIMAGEIO") = true;
#endif
  bind_mesh(m);
  bind_options(m);
  bind_colors(m);
  bind_texture(m);
}
