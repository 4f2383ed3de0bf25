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

// A validated mesh (it owns copies of its arrays; Python sees them read-only).
struct PyMesh {
  meshcolors::Mesh mesh;
};

// Mesh colors with the mesh they belong to.
struct PyColors {
  std::shared_ptr<PyMesh> mesh;
  meshcolors::MeshColors colors;
  meshcolors::SampleStats stats;
};

// numpy view of a contiguous std::vector-owned block, kept alive by `owner`; read-only unless
// `writable` (sizes, levels and offsets must never change under the core: they address memory).
template <class T>
py::array_t<T> array_view(const T* data, std::vector<py::ssize_t> shape, py::handle owner, bool writable = false) {
  std::vector<py::ssize_t> strides(shape.size());
  py::ssize_t s = sizeof(T);
  for (size_t k = shape.size(); k-- > 0;) {
    strides[k] = s;
    s *= shape[k];
  }
  py::array_t<T> a(shape, strides, data, owner);
  if (!writable) py::detail::array_proxy(a.ptr())->flags &= ~py::detail::npy_api::NPY_ARRAY_WRITEABLE_;
  return a;
}

// Face indices for queries: an integer array (no floats, nothing wrapped), each in [0, face_count).
inline py::array_t<uint32_t> face_indices(py::handle obj, size_t face_count, const char* name = "faces") {
  py::array a = py::array::ensure(obj);
  if (!a) throw meshcolors::Error(std::string(name) + " must be an integer array");
  if (a.ndim() != 1) throw meshcolors::Error(std::string(name) + " must be one-dimensional");
  const char kind = a.dtype().kind();
  if (a.size() > 0 && kind != 'i' && kind != 'u')
    throw meshcolors::Error(std::string(name) + " must hold integers, not " + std::string(py::str(a.dtype())));
  auto wide = py::array_t<int64_t, py::array::c_style | py::array::forcecast>::ensure(a);
  if (kind == 'u' && a.dtype().itemsize() == 8)  // uint64 past 2^63 would wrap to a negative int64
    for (py::ssize_t k = 0; k < a.size(); ++k)
      if (static_cast<const uint64_t*>(py::array_t<uint64_t, py::array::c_style | py::array::forcecast>::ensure(a).data())[k] >
          uint64_t(INT64_MAX))
        throw meshcolors::Error(std::string(name) + ": face index out of range at position " + std::to_string(k));
  py::array_t<uint32_t> out(wide.size());
  uint32_t* o = out.mutable_data();
  for (py::ssize_t k = 0; k < wide.size(); ++k) {
    const int64_t v = wide.data()[k];
    if (v < 0 || uint64_t(v) >= face_count)
      throw meshcolors::Error(std::string(name) + ": face index out of range at position " + std::to_string(k) + " (" +
                              std::to_string(v) + ", " + std::to_string(face_count) + " faces)");
    o[k] = uint32_t(v);
  }
  return out;
}

// Colors given with a mesh must be made for it: the same object, or a mesh of the same topology
// (the core's check_colors then guards the arrays themselves).
inline void require_same_mesh(const PyMesh& mesh, const PyColors& colors) {
  if (colors.mesh.get() != &mesh && !meshcolors::same_topology(colors.mesh->mesh, mesh.mesh))
    throw meshcolors::Error("these mesh colors belong to another mesh (a different topology)");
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
