// meshcolors._core: the compiled half of the meshcolors Python package.
#include <string>

#include "py_types.h"

PYBIND11_MODULE(_core, m) {
#if PYBIND11_VERSION_MAJOR == 2 && PYBIND11_VERSION_MINOR < 12
  // pybind11 before 2.12 (Debian 12's 2.10) reads NumPy 1's dtype layout: under NumPy 2 the arrays
  // it makes get wrong strides (every entry of _choose_levels' result read face 0's level, with
  // pyenv's NumPy 2.4), so silently wrong output. Refuse instead.
  {
    const std::string numpy_version = py::str(py::module_::import("numpy").attr("__version__"));
    if (!numpy_version.empty() && numpy_version[0] >= '2' && numpy_version[0] <= '9' && numpy_version[1] == '.')
      throw py::import_error("meshcolors._core was built with pybind11 " + std::to_string(PYBIND11_VERSION_MAJOR) +
                             "." + std::to_string(PYBIND11_VERSION_MINOR) + ", which does not support NumPy " +
                             numpy_version + " (NumPy 2 needs pybind11 >= 2.12): use NumPy 1.x with this build, "
                             "or build against pybind11 >= 2.12 (pip install pybind11; the wheel does)");
  }
#endif
  m.doc() = "Mesh colors (Yuksel 2010) and mesh color textures (Yuksel 2017): compiled core";
  // False in the build for Blender: no image file reading (the writers are the core's own).
  m.attr("HAS_OPENIMAGEIO") = bool(MESHCOLORS_HAVE_OIIO);
  bind_mesh(m);
  bind_options(m);
  bind_colors(m);
  bind_texture(m);
}
