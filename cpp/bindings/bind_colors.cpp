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

Method parse_method(const std::string& s) {
  if (s == "point") return Method::Point;
  if (s == "area") return Method::Area;
  if (s == "fit") return Method::Fit;
  if (s == "average") return Method::Average;
  throw Error("method must be 'point', 'area', 'fit' or 'average', not '" + s + "'");
}
Policy parse_policy(const std::string& s) {
  if (s == "fixed") return Policy::Fixed;
  if (s == "density") return Policy::Density;
  if (s == "error") return Policy::ErrorTarget;
  throw Error("policy must be 'fixed', 'density' or 'error', not '" + s + "'");
}
Filter parse_filter(const std::string& s) {
  if (s == "nearest") return Filter::Nearest;
  if (s == "linear") return Filter::Linear;
  throw Error("filter must be 'nearest' or 'linear', not '" + s + "'");
}

py::dict stats_dict(const PyColors& c) {
  py::dict d;
  d["samples"] = c.colors.sample_count();
  d["seconds"] = c.stats.seconds;
  d["fit_iterations"] = c.stats.fit_iterations;
  d["fit_residual"] = c.stats.fit_residual;
  d["clamped"] = c.stats.clamped;
  return d;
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
      .def_property_readonly("stats", &stats_dict)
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

  m.def("_sample", [](std::shared_ptr<PyMesh> mesh, py::object images, const std::string& method,
                      const std::string& policy, int r, int max_r, double density_scale, double target_rmse,
                      double supersample, int max_quadrature, int fit_iterations, double fit_tolerance, int threads,
                      size_t max_bytes, py::object progress, py::object face_r, const std::string& weighting) {
    SampleOptions o;
    if (weighting == "texture") o.weighting = Weighting::Texture;
    else if (weighting == "surface") o.weighting = Weighting::Surface;
    else throw Error("weighting must be 'texture' or 'surface', not '" + weighting + "'");
    o.method = parse_method(method);
    o.policy = parse_policy(policy);
    o.fixed_r = r;
    o.max_r = max_r;
    o.density_scale = density_scale;
    o.target_rmse = target_rmse;
    o.supersample = supersample;
    o.max_quadrature = max_quadrature;
    o.fit_iterations = fit_iterations;
    o.fit_tolerance = fit_tolerance;
    o.threads = threads;
    o.max_bytes = max_bytes;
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
  }, py::arg("mesh"), py::arg("images"), py::arg("method"), py::arg("policy"), py::arg("r"), py::arg("max_r"),
     py::arg("density_scale"), py::arg("target_rmse"), py::arg("supersample"), py::arg("max_quadrature"),
     py::arg("fit_iterations"), py::arg("fit_tolerance"), py::arg("threads"), py::arg("max_bytes"),
     py::arg("progress"), py::arg("face_r"), py::arg("weighting") = "texture");

  m.def("texture_error", [](std::shared_ptr<PyMesh> mesh, py::object images, const PyColors& colors, int threads) {
    require_same_mesh(*mesh, colors);
    std::vector<Image> set = collect(images);
    TextureError e;
    {
      py::gil_scoped_release release;
      e = texture_error(mesh->mesh, set.data(), set.size(), colors.colors, threads);
    }
    py::dict d;
    d["rmse"] = e.rmse;
    d["psnr"] = e.psnr;
    d["max"] = e.max_abs;
    d["rmse_linear"] = e.rmse_linear;
    d["texels"] = e.texels;
    d["faces_skipped"] = e.faces_skipped;
    d["faces_subsampled"] = e.faces_subsampled;
    return d;
  }, py::arg("mesh"), py::arg("images"), py::arg("colors"), py::arg("threads") = 0,
     "Texture-space error (SPEC 6) on the 8-bit sRGB scale: dict(rmse, psnr, max, rmse_linear, texels, faces_skipped, "
     "faces_subsampled). Faces over 2^22 texels are measured on a regular subsample; rmse is NaN (never 0) when "
     "nothing could be measured.");
}
