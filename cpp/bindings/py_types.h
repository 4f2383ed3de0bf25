// Python-side holders shared by the binding files. The bindings only convert: numpy in, numpy
// out, core errors to Python exceptions; every computation lives in the core.
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <memory>
#include <string>
#include <vector>

#include "meshcolors/meshcolors.h"
#include "meshcolors/texture.h"

namespace py = pybind11;

// A validated mesh plus the numpy arrays its views point into (kept alive here).
struct PyMesh {
  py::array positions;        // (V, 3) float32, C-contiguous
  py::array corner_vertices;  // (C,) uint32/int32
  py::array corner_uvs;       // (C, 2) float32
  meshcolors::Mesh mesh;
};

// Mesh colors with the mesh they belong to.
struct PyColors {
  std::shared_ptr<PyMesh> mesh;
  meshcolors::MeshColors colors;
  meshcolors::SampleStats stats;
};

// numpy view of a contiguous std::vector-owned block, kept alive by `owner`.
template <class T>
py::array_t<T> array_view(const T* data, std::vector<py::ssize_t> shape, py::handle owner) {
  std::vector<py::ssize_t> strides(shape.size());
  py::ssize_t s = sizeof(T);
  for (size_t k = shape.size(); k-- > 0;) {
    strides[k] = s;
    s *= shape[k];
  }
  return py::array_t<T>(shape, strides, data, owner);
}

// Per-face levels from any integer array: one per internal face, each in [0, kMaxLevel].
inline std::vector<uint8_t> parse_levels(py::handle face_r, size_t face_count) {
  auto wide = py::array_t<int64_t, py::array::c_style | py::array::forcecast>::ensure(face_r);
  if (!wide || wide.ndim() != 1 || size_t(wide.shape(0)) != face_count)
    throw meshcolors::Error("face_r must have one level per internal face");
  std::vector<uint8_t> r(face_count);
  for (size_t f = 0; f < face_count; ++f) {
    const int64_t v = wide.data()[f];
    if (v < 0 || v > meshcolors::kMaxLevel)
      throw meshcolors::Error("face_r values must be in [0, " + std::to_string(meshcolors::kMaxLevel) + "]");
    r[f] = uint8_t(v);
  }
  return r;
}

// Wraps a ProgressFn around a Python callable (or None): acquires the GIL for the call, turns a
// Python exception into cancellation (rethrown by the caller as the original exception).
meshcolors::ProgressFn python_progress(py::object callback);

// An integer argument: a Python int or numpy integer (not a bool or a float), else Error.
int64_t int_arg(py::handle h, const char* name);

void bind_options(py::module_& m);  // SampleOptions, TextureOptions, SampleStats, TextureStats, TextureError
void bind_mesh(py::module_& m);     // Mesh, Image, errors
void bind_colors(py::module_& m);   // sample, MeshColors, evaluate, mip, texture_error
void bind_texture(py::module_& m);  // pack, MCT, reference sampler, files (mesh color textures)
