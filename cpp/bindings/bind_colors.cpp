// Bindings: sampling, MeshColors (arrays, evaluation, mip levels), the texture-space error.
#include <pybind11/stl.h>

#include <string>
#include <thread>

#include "py_types.h"

using namespace meshcolors;

meshcolors::ProgressFn python_progress(py::object callback) {
  if (callback.is_none()) {
    // No callback: still let Ctrl-C through. Python handles signals on its main thread only, so
    // only reports made there look (the calling thread works too); a pending KeyboardInterrupt
    // then cancels the call and is raised from it.
    const std::thread::id caller = std::this_thread::get_id();
    return [caller](double) -> bool {
      if (std::this_thread::get_id() != caller) return true;
      py::gil_scoped_acquire gil;
      if (PyErr_CheckSignals() != 0) throw py::error_already_set();
      return true;
    };
  }
  if (!PyCallable_Check(callback.ptr())) throw Error("progress must be a callable or None");
  auto holder = std::make_shared<py::object>(std::move(callback));
  return [holder](double fraction) -> bool {
    py::gil_scoped_acquire gil;
    py::object r = (*holder)(fraction);
    if (r.is_none()) return true;
    if (PyBool_Check(r.ptr())) return r.ptr() == Py_True;
    // numpy.bool_ and other bool-like scalars, but not numbers or strings standing for one.
    if (py::hasattr(r, "dtype") && std::string(py::str(r.attr("dtype"))) == "bool") return PyObject_IsTrue(r.ptr()) == 1;
    throw Error("the progress callback must return None, True or False, not " +
                std::string(py::str(py::type::handle_of(r).attr("__name__"))));
  };
}

namespace {

// Images as the contiguous array the core takes; copies share texel storage.
std::vector<Image> collect(py::handle images) {
  std::vector<Image> set;
  if (py::isinstance<Image>(images)) {
    set.push_back(images.cast<const Image&>());
  } else {
    for (py::handle h : images) {
      if (!py::isinstance<Image>(h)) throw Error("images must be meshcolors.Image objects");
      set.push_back(h.cast<const Image&>());
    }
  }
  if (set.empty()) throw Error("at least one image is needed");
  return set;
}

Filter parse_filter(const std::string& s) {
  if (s == "nearest") return Filter::Nearest;
  if (s == "linear") return Filter::Linear;
  throw Error("filter must be 'nearest' or 'linear', not '" + s + "'");
}

}  // namespace

void bind_colors(py::module_& m) {
  py::class_<PyColors, std::shared_ptr<PyColors>>(m, "MeshColors", R"doc(
Mesh colors: linear-light premultiplied RGBA float32 samples on vertices, edges and faces.

`colors` (N,4) holds them all: `vertex_colors` (V,4), then `edge_colors` (S_e-1 per edge, from
the lower vertex to the higher, edges in `mesh.edges` order, offsets `edge_first`), then
`face_colors` (interior samples per face, rows j=1.., i=1.., offsets `face_first`). Per-face
level `face_r` (S_f = 2**r), per-edge `edge_r` = min over its faces.)doc")
      .def_property_readonly("mesh", [](const PyColors& c) { return c.mesh; })
      .def_property_readonly("colors", [](py::object self) {
        const PyColors& c = self.cast<const PyColors&>();
        return array_view<float>(c.colors.colors.data(), {py::ssize_t(c.colors.sample_count()), 4}, self, true);
      })
      .def_property_readonly("vertex_colors", [](py::object self) {
        const PyColors& c = self.cast<const PyColors&>();
        return array_view<float>(c.colors.colors.data(), {py::ssize_t(c.colors.vertex_count), 4}, self, true);
      })
      .def_property_readonly("edge_colors", [](py::object self) {
        const PyColors& c = self.cast<const PyColors&>();
        return array_view<float>(c.colors.colors.data() + 4 * c.colors.edge_base(),
                                 {py::ssize_t(c.colors.edge_first.back()), 4}, self, true);
      })
      .def_property_readonly("face_colors", [](py::object self) {
        const PyColors& c = self.cast<const PyColors&>();
        return array_view<float>(c.colors.colors.data() + 4 * c.colors.face_base(),
                                 {py::ssize_t(c.colors.face_first.back()), 4}, self, true);
      })
      .def_property_readonly("face_r", [](py::object self) {
        const PyColors& c = self.cast<const PyColors&>();
        return array_view<uint8_t>(c.colors.face_r.data(), {py::ssize_t(c.colors.face_r.size())}, self);
      })
      .def_property_readonly("edge_r", [](py::object self) {
        const PyColors& c = self.cast<const PyColors&>();
        return array_view<uint8_t>(c.colors.edge_r.data(), {py::ssize_t(c.colors.edge_r.size())}, self);
      })
      .def_property_readonly("edge_first", [](py::object self) {
        const PyColors& c = self.cast<const PyColors&>();
        return array_view<uint64_t>(c.colors.edge_first.data(), {py::ssize_t(c.colors.edge_first.size())}, self);
      })
      .def_property_readonly("face_first", [](py::object self) {
        const PyColors& c = self.cast<const PyColors&>();
        return array_view<uint64_t>(c.colors.face_first.data(), {py::ssize_t(c.colors.face_first.size())}, self);
      })
      .def_property_readonly("sample_count", [](const PyColors& c) { return c.colors.sample_count(); })
      .def_property_readonly("stats", [](const PyColors& c) { return c.stats; }, "SampleStats of the call that made them.")
      .def("evaluate", [](const PyColors& c, py::object face_list,
                          py::array_t<float, py::array::c_style | py::array::forcecast> coords, const std::string& filter,
                          int threads) {
        const py::array_t<uint32_t> faces = face_indices(face_list, c.mesh->mesh.face_count());
        if (coords.ndim() != 2 || coords.shape(1) != 2 || coords.shape(0) != faces.shape(0))
          throw Error("coords must have shape (n, 2) with n = len(faces)");
        const Filter fl = parse_filter(filter);
        py::array_t<float> out({faces.shape(0), py::ssize_t(4)});
        const uint32_t* fp = faces.data();
        const float* cp = coords.data();
        float* op = out.mutable_data();
        const size_t n = size_t(faces.shape(0));
        py::gil_scoped_release release;
        evaluate(c.mesh->mesh, c.colors, fp, cp, n, fl, op, threads);
        return out;
      }, py::arg("faces"), py::arg("coords"), py::arg("filter") = "linear", py::arg("threads") = 0,
         "Colors at (face, coords) queries: triangles (b1, b2), quads (u, v); filter 'linear' or 'nearest'. (n,4).")
      .def("mip", [](const PyColors& c, int level, int threads) {
        auto out = std::make_shared<PyColors>();
        out->mesh = c.mesh;
        {
          py::gil_scoped_release release;
          out->colors = mip_level(c.mesh->mesh, c.colors, level, threads);
        }
        return out;
      }, py::arg("level"), py::arg("threads") = 0,
         "Mip level `level` (SPEC 3): S halves per level down to 1, full weighting; levels past vertex colors keep smoothing.");

  m.def("_sample", [](std::shared_ptr<PyMesh> mesh, py::object images, const SampleOptions& options,
                      py::object face_r, py::object progress) {
    SampleOptions o = options;
    o.progress = python_progress(progress);
    std::vector<Image> set = collect(images);
    auto out = std::make_shared<PyColors>();
    out->mesh = mesh;
    const std::vector<uint8_t> levels =
        face_r.is_none() ? std::vector<uint8_t>() : parse_levels(face_r, mesh->mesh.face_count());
    {
      py::gil_scoped_release release;
      out->colors = face_r.is_none()
                        ? sample(mesh->mesh, set.data(), set.size(), o, &out->stats)
                        : sample_with_levels(mesh->mesh, set.data(), set.size(), levels.data(), o, &out->stats);
    }
    return out;
  }, py::arg("mesh"), py::arg("images"), py::arg("options"), py::arg("face_r") = py::none(),
     py::arg("progress") = py::none());

  m.def("_choose_levels", [](std::shared_ptr<PyMesh> mesh, py::object images, const SampleOptions& options) {
    std::vector<Image> set = collect(images);
    py::array_t<uint8_t> out({py::ssize_t(mesh->mesh.face_count())});
    uint8_t* op = out.mutable_data();
    {
      py::gil_scoped_release release;
      choose_levels(mesh->mesh, set.data(), set.size(), options, op);
    }
    return out;
  }, py::arg("mesh"), py::arg("images"), py::arg("options"),
     "Per-internal-face levels the options' resolution policy chooses (what sample() would use), (F,) uint8.");

  m.def("texture_error", [](std::shared_ptr<PyMesh> mesh, py::object images, const PyColors& colors, int threads) {
    require_same_mesh(*mesh, colors);
    std::vector<Image> set = collect(images);
    TextureError e;
    {
      py::gil_scoped_release release;
      e = texture_error(mesh->mesh, set.data(), set.size(), colors.colors, threads);
    }
    return e;
  }, py::arg("mesh"), py::arg("images"), py::arg("colors"), py::arg("threads") = 0,
     "Texture-space error (SPEC 6) on the 8-bit sRGB scale, a TextureError. Faces over 2^22 texels are "
     "measured on a regular subsample (faces_subsampled); rmse is NaN (never 0) when nothing could be measured.");
}
