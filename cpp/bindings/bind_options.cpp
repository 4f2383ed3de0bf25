// Bindings: the option structs (SampleOptions, TextureOptions) and the result structs
// (SampleStats, TextureStats, TextureError) as Python classes. Each is bound once, from one
// table of fields; every default is the C++ one (a default-constructed struct), so Python, the
// command lines and the add-on all read them from here. Values are converted strictly (an int
// field takes an int or a numpy integer, not 0.7 or True) and the whole struct is validated by
// the core's validate() on every assignment: a bad value raises ValueError at once.
#include <pybind11/stl.h>

#include <cmath>
#include <functional>
#include <string>
#include <vector>

#include "py_types.h"

using namespace meshcolors;

namespace {

std::string type_name(py::handle h) { return py::str(py::type::handle_of(h).attr("__name__")); }

bool is_numpy_bool(py::handle h) {
  const std::string t = type_name(h);
  return (t == "bool_" || t == "bool") && !PyBool_Check(h.ptr());
}

}  // namespace

int64_t int_arg(py::handle h, const char* name) {
  if (PyBool_Check(h.ptr()) || is_numpy_bool(h) || PyFloat_Check(h.ptr()) || !PyIndex_Check(h.ptr()))
    throw Error(std::string(name) + " must be an integer, not " + std::string(py::repr(h)));
  py::object index = py::reinterpret_steal<py::object>(PyNumber_Index(h.ptr()));
  if (!index) {
    PyErr_Clear();
    throw Error(std::string(name) + " must be an integer, not " + std::string(py::repr(h)));
  }
  const long long v = PyLong_AsLongLong(index.ptr());
  if (v == -1 && PyErr_Occurred()) {
    PyErr_Clear();
    throw Error(std::string(name) + " = " + std::string(py::repr(h)) + " is out of range");
  }
  return int64_t(v);
}

namespace {

int int_in_range(py::handle h, const char* name) {
  const int64_t v = int_arg(h, name);
  if (v < INT32_MIN || v > INT32_MAX) throw Error(std::string(name) + " = " + std::to_string(v) + " is out of range");
  return int(v);
}

double float_arg(py::handle h, const char* name) {
  if (PyBool_Check(h.ptr()) || is_numpy_bool(h) || PyUnicode_Check(h.ptr()) || PyBytes_Check(h.ptr()))
    throw Error(std::string(name) + " must be a number, not " + std::string(py::repr(h)));
  const double v = PyFloat_AsDouble(h.ptr());
  if (v == -1.0 && PyErr_Occurred()) {
    PyErr_Clear();
    throw Error(std::string(name) + " must be a number, not " + std::string(py::repr(h)));
  }
  return v;
}

bool bool_arg(py::handle h, const char* name) {
  if (PyBool_Check(h.ptr()) || is_numpy_bool(h)) return PyObject_IsTrue(h.ptr()) == 1;
  throw Error(std::string(name) + " must be True or False, not " + std::string(py::repr(h)));
}

size_t bytes_arg(py::handle h, const char* name) {
  const int64_t v = int_arg(h, name);
  if (v <= 0) throw Error(std::string(name) + " must be > 0");
  return size_t(v);
}

// A string option with a fixed set of spellings.
template <class E>
struct Spelling {
  E value;
  const char* name;
};

template <class E, size_t N>
E parse_spelling(py::handle h, const char* option, const Spelling<E> (&table)[N]) {
  std::string all;
  if (PyUnicode_Check(h.ptr())) {
    const std::string s = h.cast<std::string>();
    for (const auto& t : table)
      if (s == t.name) return t.value;
  }
  for (const auto& t : table) all += std::string(all.empty() ? "'" : ", '") + t.name + "'";
  throw Error(std::string(option) + " must be one of " + all + ", not " + std::string(py::repr(h)));
}

template <class E, size_t N>
const char* spelling_of(E v, const Spelling<E> (&table)[N]) {
  for (const auto& t : table)
    if (t.value == v) return t.name;
  return "?";
}

const Spelling<Method> kMethods[] = {
    {Method::Area, "area"}, {Method::Point, "point"}, {Method::Fit, "fit"}, {Method::Average, "average"}};
const Spelling<Weighting> kWeightings[] = {{Weighting::Texture, "texture"}, {Weighting::Surface, "surface"}};

// The one spelling of a resolution policy: an int r (every face S = 2^r), "density", or
// "rmse:X" (the error target X on the 8-bit sRGB scale); also any object with an `rmse`
// attribute (meshcolors.ErrorTarget) and digit strings ("4"), as command lines pass them.
void set_resolution(SampleOptions& o, py::handle h) {
  const char* help = "resolution must be an int r, 'density', 'auto' or 'rmse:X' (an error target), not ";
  if (PyUnicode_Check(h.ptr())) {
    const std::string s = h.cast<std::string>();
    if (s == "density") {
      o.policy = Policy::Density;
      return;
    }
    if (s == "auto") {
      o.policy = Policy::Auto;
      return;
    }
    if (s.rfind("rmse:", 0) == 0) {
      char* end = nullptr;
      const double v = std::strtod(s.c_str() + 5, &end);
      if (end == s.c_str() + 5 || *end != '\0') throw Error(help + std::string(py::repr(h)));
      o.policy = Policy::ErrorTarget;
      o.target_rmse = v;
      return;
    }
    if (!s.empty() && s.size() < 4 && s.find_first_not_of("0123456789") == std::string::npos) {
      o.policy = Policy::Fixed;
      o.fixed_r = std::stoi(s);
      return;
    }
    throw Error(help + std::string(py::repr(h)));
  }
  if (py::hasattr(h, "rmse") && !PyIndex_Check(h.ptr())) {
    o.policy = Policy::ErrorTarget;
    o.target_rmse = float_arg(h.attr("rmse"), "ErrorTarget.rmse");
    return;
  }
  if (PyBool_Check(h.ptr()) || PyFloat_Check(h.ptr()) || !PyIndex_Check(h.ptr()))
    throw Error(help + std::string(py::repr(h)));
  o.policy = Policy::Fixed;
  o.fixed_r = int_in_range(h, "resolution");
}

py::object get_resolution(const SampleOptions& o) {
  switch (o.policy) {
    case Policy::Fixed: return py::int_(o.fixed_r);
    case Policy::Density: return py::str("density");
    case Policy::Auto: return py::str("auto");
    case Policy::ErrorTarget:
    default: return py::str("rmse:" + std::string(py::repr(py::float_(o.target_rmse))));
  }
}

template <class T>
struct Field {
  const char* name;
  const char* doc;
  std::function<py::object(const T&)> get;
  std::function<void(T&, py::handle)> set;
};

#define MC_INT(T, f, doc) Field<T>{#f, doc, [](const T& o) { return py::object(py::int_(o.f)); }, \
                                   [](T& o, py::handle h) { o.f = int_in_range(h, #f); }}
#define MC_FLOAT(T, f, doc) Field<T>{#f, doc, [](const T& o) { return py::object(py::float_(o.f)); }, \
                                     [](T& o, py::handle h) { o.f = float_arg(h, #f); }}
#define MC_BOOL(T, f, doc) Field<T>{#f, doc, [](const T& o) { return py::object(py::bool_(o.f)); }, \
                                    [](T& o, py::handle h) { o.f = bool_arg(h, #f); }}
#define MC_BYTES(T, f, doc) Field<T>{#f, doc, [](const T& o) { return py::object(py::int_(o.f)); }, \
                                     [](T& o, py::handle h) { o.f = bytes_arg(h, #f); }}

const std::vector<Field<SampleOptions>>& sample_fields() {
  using O = SampleOptions;
  static const std::vector<Field<O>> f = {
      {"method", "'area' (point samples plus the hat average of what they miss), 'point' (one bilinear tap), "
                 "'fit' (L2-optimal, conjugate gradients from area) or 'average' (plain hat average, for comparison)",
       [](const O& o) { return py::object(py::str(spelling_of(o.method, kMethods))); },
       [](O& o, py::handle h) { o.method = parse_spelling(h, "method", kMethods); }},
      {"resolution", "an int r (every face S = 2**r), 'density' (S_f from the source's texel density), "
                     "'rmse:X' (the fewest samples whose estimated texture-space RMSE, 8-bit sRGB scale, is at "
                     "most X) or 'auto' (the default: the same for target_rmse, with at most sample_budget samples "
                     "per covered source texel; faces of fewer than 32 texel centres judged on points between them)",
       get_resolution, set_resolution},
      MC_INT(O, fixed_r, "the r of an int resolution (setting resolution = r sets it); kept under other policies"),
      MC_FLOAT(O, target_rmse, "the X of resolution = 'rmse:X' (which sets it) and the target of 'auto'"),
      MC_FLOAT(O, sample_budget, "'auto': at most this many samples per covered source texel"),
      MC_INT(O, max_r, "cap on r for 'density', 'rmse:X' and 'auto'"),
      MC_FLOAT(O, density_scale, "'density': S_f >= scale x the face's longest UV edge in source texels"),
      MC_FLOAT(O, supersample, "area/fit quadrature cells per source texel along a lattice cell"),
      MC_INT(O, max_quadrature, "cap on quadrature subdivisions per lattice cell edge"),
      {"weighting", "the measure area and fit integrate with: 'texture' (source texels) or 'surface' (3D area)",
       [](const O& o) { return py::object(py::str(spelling_of(o.weighting, kWeightings))); },
       [](O& o, py::handle h) { o.weighting = parse_spelling(h, "weighting", kWeightings); }},
      MC_INT(O, fit_iterations, "fit: conjugate-gradient iteration cap"),
      MC_FLOAT(O, fit_tolerance, "fit: stop when |residual| / |rhs| is below this in every channel"),
      MC_INT(O, threads, "0: every core; results do not depend on it"),
      MC_BYTES(O, max_bytes, "MemoryError above this much working memory"),
  };
  return f;
}

const std::vector<Field<TextureOptions>>& texture_fields() {
  using O = TextureOptions;
  static const std::vector<Field<O>> f = {
      {"max_level", "the coarsest level L stored (None: the smallest face level r_f)",
       [](const O& o) { return o.max_level < 0 ? py::object(py::none()) : py::object(py::int_(o.max_level)); },
       [](O& o, py::handle h) { o.max_level = h.is_none() ? -1 : int_in_range(h, "max_level"); }},
      MC_INT(O, max_size, "largest width and height of any image made"),
      MC_BOOL(O, exact, "when the layout does not fit max_size: True raises MemoryError, False lowers the "
                        "largest faces' resolution"),
      MC_BOOL(O, adjust_8bit, "adjust the mesh colors so every extra texel fits 8 bits"),
      MC_INT(O, adjust_iterations, "bound on the delta iteration of the 8-bit adjustment"),
      MC_FLOAT(O, adjust_margin, "extra texels are kept in [margin, 1 - margin]"),
      MC_INT(O, matching_effort, "augmenting-path search budget, in visits per dual-graph edge"),
      MC_INT(O, threads, "0: every core; results do not depend on it"),
      MC_BYTES(O, max_bytes, "MemoryError when the images would need more"),
  };
  return f;
}

template <class T>
void set_field(T& o, const std::vector<Field<T>>& fields, const std::string& name, py::handle value,
               const char* cls) {
  for (const Field<T>& f : fields)
    if (name == f.name) {
      T copy = o;
      f.set(copy, value);
      validate(copy);
      o = copy;
      return;
    }
  std::string all;
  for (const Field<T>& f : fields) all += std::string(all.empty() ? "" : ", ") + f.name;
  throw Error(std::string(cls) + " has no option '" + name + "' (options: " + all + ")");
}

template <class T>
py::dict fields_dict(const T& o, const std::vector<Field<T>>& fields) {
  py::dict d;
  for (const Field<T>& f : fields) d[f.name] = f.get(o);
  return d;
}

// "Name(a=1, b='x')" of a struct from its field table (Field or Readout: both have name, get).
template <class T, class Fields>
std::string repr_of(const char* cls, const T& o, const Fields& fields) {
  std::string s = std::string(cls) + "(";
  for (size_t k = 0; k < fields.size(); ++k)
    s += std::string(k ? ", " : "") + fields[k].name + "=" + std::string(py::repr(fields[k].get(o)));
  return s + ")";
}

template <class T>
void bind_option_struct(py::module_& m, const char* cls, const char* doc, const std::vector<Field<T>>& fields) {
  py::class_<T> c(m, cls, doc);
  c.def(py::init([&fields, cls](py::kwargs kw) {
         T o;
         for (auto item : kw) set_field(o, fields, item.first.cast<std::string>(), item.second, cls);
         return o;
       }),
       "Keyword construction; every option not given keeps its default.")
      .def("replace", [&fields, cls](const T& self, py::kwargs kw) {
         T o = self;
         for (auto item : kw) set_field(o, fields, item.first.cast<std::string>(), item.second, cls);
         return o;
       }, "A copy with the given options changed.")
      .def("as_dict", [&fields](const T& o) { return fields_dict(o, fields); }, "{name: value} of every option.")
      .def("__copy__", [](const T& o) { return T(o); })
      .def("__deepcopy__", [](const T& o, py::dict) { return T(o); }, py::arg("memo"))
      .def("__eq__", [&fields](const T& a, py::object b) {
         if (!py::isinstance<T>(b)) return false;
         return bool(fields_dict(a, fields).equal(fields_dict(b.cast<const T&>(), fields)));
       })
      .def("__repr__", [&fields, cls](const T& o) { return repr_of(cls, o, fields); })
      .def_property_readonly_static("fields", [&fields](py::object) {
         py::list names;
         for (const Field<T>& f : fields) names.append(f.name);
         return py::tuple(names);
       }, "Names of the options, in order.");
  c.attr("__hash__") = py::none();
  for (const Field<T>& f : fields) {
    const Field<T>* fp = &f;
    c.def_property(f.name, [fp](const T& o) { return fp->get(o); },
                   [fp, &fields, cls](T& o, py::handle v) { set_field(o, fields, fp->name, v, cls); }, f.doc);
  }
}

// Read-only result structs: attributes, repr, as_dict() (for JSON figures).
template <class T>
struct Readout {
  const char* name;
  std::function<py::object(const T&)> get;
};
#define MC_OUT(T, f) Readout<T>{#f, [](const T& s) { return py::cast(s.f); }}

template <class T>
void bind_result_struct(py::module_& m, const char* cls, const char* doc, const std::vector<Readout<T>>& fields) {
  py::class_<T> c(m, cls, doc);
  c.def("as_dict", [&fields](const T& s) {
     py::dict d;
     for (const Readout<T>& f : fields) d[f.name] = f.get(s);
     return d;
   }, "{name: value} of every figure.")
      .def("__repr__", [&fields, cls](const T& s) { return repr_of(cls, s, fields); });
  for (const Readout<T>& f : fields) {
    const Readout<T>* fp = &f;
    c.def_property_readonly(f.name, [fp](const T& s) { return fp->get(s); });
  }
}

const std::vector<Readout<SampleStats>>& sample_stats_fields() {
  using S = SampleStats;
  static const std::vector<Readout<S>> f = {MC_OUT(S, samples), MC_OUT(S, seconds), MC_OUT(S, fit_iterations),
                                            MC_OUT(S, fit_residual), MC_OUT(S, clamped)};
  return f;
}

const std::vector<Readout<TextureStats>>& texture_stats_fields() {
  using S = TextureStats;
  static const std::vector<Readout<S>> f = {
      MC_OUT(S, triangles), MC_OUT(S, quads), MC_OUT(S, paired_triangles), MC_OUT(S, paired_fraction),
      MC_OUT(S, matching_maximum), MC_OUT(S, shared_pairs), MC_OUT(S, unshared_pairs), MC_OUT(S, lone_triangles),
      MC_OUT(S, quad_blocks), MC_OUT(S, lowered_faces), MC_OUT(S, lowered_steps), MC_OUT(S, texel_efficiency),
      MC_OUT(S, texel_efficiency_level0_chain), MC_OUT(S, texel_efficiency_chain), MC_OUT(S, texel_efficiency_atlas),
      MC_OUT(S, max_adjustment), MC_OUT(S, adjust_iterations), MC_OUT(S, unresolved_extras),
      MC_OUT(S, adjusted_samples), MC_OUT(S, seconds), MC_OUT(S, pairing_seconds), MC_OUT(S, layout_seconds),
      MC_OUT(S, fill_seconds), MC_OUT(S, mip_seconds)};
  return f;
}

const std::vector<Readout<TextureError>>& texture_error_fields() {
  using S = TextureError;
  static const std::vector<Readout<S>> f = {MC_OUT(S, rmse),          MC_OUT(S, psnr),
                                            MC_OUT(S, max_abs),       MC_OUT(S, rmse_linear),
                                            MC_OUT(S, texels),        MC_OUT(S, faces_skipped),
                                            MC_OUT(S, faces_subsampled)};
  return f;
}

}  // namespace

void bind_options(py::module_& m) {
  bind_option_struct<SampleOptions>(m, "SampleOptions", R"doc(
Options of meshcolors.sample() (SPEC 4), with the C++ defaults (meshcolors::SampleOptions).
SampleOptions(method='fit', resolution='rmse:1.5'); assignment validates (ValueError).)doc",
                                    sample_fields());
  bind_option_struct<TextureOptions>(m, "TextureOptions", R"doc(
Options of meshcolors.pack() (SPEC 5), with the C++ defaults (meshcolors::TextureOptions).
TextureOptions(max_size=8192, adjust_8bit=False); assignment validates (ValueError).)doc",
                                     texture_fields());
  bind_result_struct<SampleStats>(m, "SampleStats", "Figures of one sample() call.", sample_stats_fields());
  bind_result_struct<TextureStats>(m, "TextureStats",
                                   "Figures of one pack() call: pairing, blocks, texel efficiency (unique samples / "
                                   "texels: level 0 against the base image and the chain's level 0, all levels "
                                   "against the chain and the atlas), the 8-bit adjustment, seconds.",
                                   texture_stats_fields());
  bind_result_struct<TextureError>(m, "TextureError",
                                   "Texture-space error (SPEC 6) on the 8-bit sRGB scale: rmse, psnr, max_abs, "
                                   "rmse_linear (linear light x 255), texels compared, faces skipped and faces measured on a subsample.",
                                   texture_error_fields());
}
