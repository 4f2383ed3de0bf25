// Bindings: errors, Mesh, Image.
#include <string>

#include "py_types.h"

using namespace meshcolors;

namespace {

Wrap parse_wrap(const std::string& s) {
  if (s == "repeat") return Wrap::Repeat;
  if (s == "mirror") return Wrap::Mirror;
  if (s == "clamp") return Wrap::Clamp;
  if (s == "clip") return Wrap::Clip;
  throw Error("wrap must be 'repeat', 'mirror', 'clamp' or 'clip', not '" + s + "'");
}
const char* wrap_name(Wrap w) {
  return w == Wrap::Repeat ? "repeat" : w == Wrap::Mirror ? "mirror" : w == Wrap::Clamp ? "clamp" : "clip";
}
// wrap: one name for both axes or a pair (u, v).
void parse_wraps(py::handle obj, Wrap* u, Wrap* v) {
  if (py::isinstance<py::str>(obj)) {
    *u = *v = parse_wrap(obj.cast<std::string>());
    return;
  }
  if (py::isinstance<py::sequence>(obj)) {
    auto seq = obj.cast<py::sequence>();
    if (seq.size() == 2 && py::isinstance<py::str>(seq[0]) && py::isinstance<py::str>(seq[1])) {
      *u = parse_wrap(seq[0].cast<std::string>());
      *v = parse_wrap(seq[1].cast<std::string>());
      return;
    }
  }
  throw Error("wrap must be a name ('repeat', 'mirror', 'clamp', 'clip') or a pair of names (u, v)");
}
py::object wrap_value(const Image& im) {
  if (im.wrap_u == im.wrap_v) return py::str(wrap_name(im.wrap_u));
  return py::make_tuple(wrap_name(im.wrap_u), wrap_name(im.wrap_v));
}
Interpolation parse_interpolation(const std::string& s) {
  if (s == "linear") return Interpolation::Linear;
  if (s == "closest") return Interpolation::Closest;
  if (s == "cubic") return Interpolation::Cubic;
  throw Error("interpolation must be 'linear', 'closest' or 'cubic', not '" + s + "'");
}
const char* interpolation_name(Interpolation i) {
  return i == Interpolation::Linear ? "linear" : i == Interpolation::Closest ? "closest" : "cubic";
}
FilterSpace parse_filter_space(const std::string& s) {
  if (s == "linear") return FilterSpace::Linear;
  if (s == "encoded") return FilterSpace::Encoded;
  throw Error("filter_space must be 'linear' or 'encoded', not '" + s + "'");
}
ColorSpace parse_space(const std::string& s) {
  if (s == "srgb" || s == "sRGB") return ColorSpace::SRGB;
  if (s == "linear") return ColorSpace::Linear;
  throw Error("colorspace must be 'srgb' or 'linear', not '" + s + "'");
}

// A C-contiguous float32 array of shape (n, width); copies only when dtype or layout differ.
py::array float_rows(py::handle obj, py::ssize_t width, const char* name) {
  auto a = py::array_t<float, py::array::c_style | py::array::forcecast>::ensure(obj);
  if (!a) throw Error(std::string(name) + " must be a float array");
  if (a.ndim() != 2 || a.shape(1) != width)
    throw Error(std::string(name) + " must have shape (n, " + std::to_string(width) + ")");
  return std::move(a);
}

// Indices as a C-contiguous uint32 array; int32/uint32 input is viewed without a copy.
py::array index_array(py::handle obj, const char* name) {
  py::array a = py::array::ensure(obj);
  if (!a) throw Error(std::string(name) + " must be an integer array");
  if (a.ndim() != 1) throw Error(std::string(name) + " must be one-dimensional");
  const char kind = a.dtype().kind();
  if (a.size() > 0 && kind != 'i' && kind != 'u') throw Error(std::string(name) + " must hold integers");
  if ((a.dtype().is(py::dtype::of<int32_t>()) || a.dtype().is(py::dtype::of<uint32_t>())) &&
      (a.flags() & py::array::c_style)) {
    if (a.dtype().is(py::dtype::of<int32_t>())) {
      auto v = a.unchecked<int32_t, 1>();
      for (py::ssize_t k = 0; k < v.shape(0); ++k)
        if (v(k) < 0) throw Error(std::string(name) + ": negative index at position " + std::to_string(k));
      return a.attr("view")(py::dtype::of<uint32_t>());
    }
    return a;
  }
  auto wide = py::array_t<int64_t, py::array::c_style | py::array::forcecast>::ensure(a);
  auto v = wide.unchecked<1>();
  py::array_t<uint32_t> out(v.shape(0));
  auto o = out.mutable_unchecked<1>();
  for (py::ssize_t k = 0; k < v.shape(0); ++k) {
    if (v(k) < 0 || v(k) > int64_t(UINT32_MAX))
      throw Error(std::string(name) + ": index out of range at position " + std::to_string(k));
    o(k) = uint32_t(v(k));
  }
  return std::move(out);
}

// A byte limit: a non-negative integer (numpy integers too), never a float or a bool.
size_t byte_limit(py::handle obj) {
  if (PyBool_Check(obj.ptr()) || !PyIndex_Check(obj.ptr())) throw Error("max_bytes must be a non-negative integer");
  py::int_ v = py::reinterpret_steal<py::int_>(PyNumber_Index(obj.ptr()));
  if (!v) throw py::error_already_set();
  if (v < py::int_(0)) throw Error("max_bytes must be a non-negative integer");
  const unsigned long long n = PyLong_AsUnsignedLongLong(v.ptr());
  if (PyErr_Occurred()) {
    PyErr_Clear();
    return SIZE_MAX;
  }
  return size_t(n);
}

std::shared_ptr<PyMesh> make_mesh(py::handle positions, py::handle face_sizes, py::handle corner_vertices,
                                  py::handle corner_uvs, py::object face_image, bool allow_degenerate,
                                  py::object corner_tangents, py::object corner_normals) {
  // build_mesh copies what it keeps (the views below live only for this call), so the caller's
  // arrays may change afterwards without touching the mesh.
  auto pm = std::make_shared<PyMesh>();
  const py::array pos = float_rows(positions, 3, "positions");
  const py::array uvs = float_rows(corner_uvs, 2, "corner_uvs");
  const py::array corners = index_array(corner_vertices, "corner_vertices");
  py::array sizes = index_array(face_sizes, "face_sizes");
  py::array images;
  MeshInput in;
  in.positions = static_cast<const float*>(pos.data());
  in.vertex_count = size_t(pos.shape(0));
  in.face_sizes = static_cast<const uint32_t*>(sizes.data());
  in.face_count = size_t(sizes.size());
  in.corner_vertices = static_cast<const uint32_t*>(corners.data());
  in.corner_count = size_t(corners.size());
  in.corner_uvs = static_cast<const float*>(uvs.data());
  if (size_t(uvs.shape(0)) != in.corner_count)
    throw Error("corner_uvs has " + std::to_string(uvs.shape(0)) + " rows but there are " +
                std::to_string(in.corner_count) + " corners");
  std::vector<int32_t> image_index;
  if (!face_image.is_none()) {
    // Integers only (0.7 is not an image index), each in [0, 2^31): nothing truncated or wrapped.
    images = index_array(face_image, "face_image");
    if (size_t(images.size()) != in.face_count)
      throw Error("face_image must have one entry per face (" + std::to_string(in.face_count) + "), not " +
                  std::to_string(images.size()));
    const uint32_t* v = static_cast<const uint32_t*>(images.data());
    image_index.resize(in.face_count);
    for (size_t f = 0; f < in.face_count; ++f) {
      if (v[f] > uint32_t(INT32_MAX)) throw Error("face_image: index out of range at position " + std::to_string(f));
      image_index[f] = int32_t(v[f]);
    }
    in.face_image = image_index.data();
  }
  py::array tangents, normals;
  if (corner_tangents.is_none() != corner_normals.is_none())
    throw Error("corner_tangents and corner_normals go together: give both (the tangent frame) or neither");
  if (!corner_tangents.is_none()) {
    tangents = float_rows(corner_tangents, 4, "corner_tangents");
    normals = float_rows(corner_normals, 3, "corner_normals");
    for (auto [a, name] : {std::pair<const py::array*, const char*>{&tangents, "corner_tangents"}, {&normals, "corner_normals"}})
      if (size_t(a->shape(0)) != in.corner_count)
        throw Error(std::string(name) + " has " + std::to_string(a->shape(0)) + " rows but there are " +
                    std::to_string(in.corner_count) + " corners");
    in.corner_tangents = static_cast<const float*>(tangents.data());
    in.corner_normals = static_cast<const float*>(normals.data());
  }
  in.allow_degenerate = allow_degenerate;
  {
    py::gil_scoped_release release;
    pm->mesh = build_mesh(in);
  }
  return pm;
}

template <class T>
py::array_t<T> copy_of(const std::vector<T>& v, std::vector<py::ssize_t> shape) {
  py::array_t<T> a(shape);
  std::copy(v.begin(), v.end(), a.mutable_data());
  return a;
}

NormalMap parse_normal_map(py::handle obj) {
  if (obj.is_none()) return NormalMap::None;
  if (py::isinstance<py::str>(obj) && obj.cast<std::string>() == "tangent") return NormalMap::Tangent;
  throw Error("normal_map must be None or 'tangent', not " + std::string(py::repr(obj)));
}
// colorspace None: sRGB for colors, linear for a normal map (non-color data; an explicit 'srgb'
// with a normal map is an error, raised by set_normal_map).
ColorSpace space_for(py::handle colorspace, NormalMap normal_map) {
  if (colorspace.is_none()) return normal_map == NormalMap::None ? ColorSpace::SRGB : ColorSpace::Linear;
  return parse_space(colorspace.cast<std::string>());
}

// What Image() and Image.read() take besides the pixels, parsed (and refused) before any decoding.
struct ImageSettings {
  NormalMap kind = NormalMap::None;
  bool space_given = false;  // false: Image.read takes the file's own colour space
  ColorSpace space = ColorSpace::SRGB;
  Wrap wu = Wrap::Repeat, wv = Wrap::Repeat;
  Interpolation interp = Interpolation::Linear;
  FilterSpace fs = FilterSpace::Linear;
};

ImageSettings image_settings(py::handle colorspace, py::object wrap, const std::string& interpolation,
                             const std::string& filter_space, py::handle normal_map) {
  ImageSettings s;
  s.kind = parse_normal_map(normal_map);
  s.space_given = !colorspace.is_none() || s.kind != NormalMap::None;
  s.space = space_for(colorspace, s.kind);
  if (s.kind != NormalMap::None && s.space == ColorSpace::SRGB) {  // the core's error, raised here
    Image probe;
    probe.space = s.space;
    set_normal_map(probe, s.kind);
  }
  parse_wraps(wrap, &s.wu, &s.wv);
  s.interp = parse_interpolation(interpolation);
  s.fs = parse_filter_space(filter_space);
  return s;
}

// The settings an image takes after its texels (wrap_u and the space went into the decoding).
void apply_settings(Image& im, const ImageSettings& s) {
  im.wrap_v = s.wv;
  set_normal_map(im, s.kind);
  set_filtering(im, s.interp, s.fs);
}

Image image_from_array(py::array a, py::object colorspace, py::object wrap,
                       const std::string& interpolation, const std::string& filter_space, py::object normal_map) {
  if (a.ndim() != 2 && a.ndim() != 3) throw Error("an image array must have shape (H, W) or (H, W, C)");
  const int h = int(a.shape(0)), w = int(a.shape(1)), c = a.ndim() == 3 ? int(a.shape(2)) : 1;
  const ImageSettings s = image_settings(colorspace, wrap, interpolation, filter_space, normal_map);
  const ColorSpace space = s.space;
  const Wrap wu = s.wu;
  Image im;
  if (a.dtype().is(py::dtype::of<uint8_t>())) {
    auto u = py::array_t<uint8_t, py::array::c_style | py::array::forcecast>::ensure(a);
    py::gil_scoped_release release;
    im = make_image_u8(u.data(), w, h, c, 0, space, wu);
  } else if (a.dtype().is(py::dtype::of<uint16_t>())) {
    auto u = py::array_t<uint16_t, py::array::c_style | py::array::forcecast>::ensure(a);
    py::gil_scoped_release release;
    im = make_image_u16(u.data(), w, h, c, 0, space, wu);
  } else {
    auto f = py::array_t<float, py::array::c_style | py::array::forcecast>::ensure(a);
    if (!f) throw Error("image arrays must be uint8, uint16 or float");
    py::gil_scoped_release release;
    im = make_image(f.data(), w, h, c, 0, space, wu);
  }
  py::gil_scoped_release release;
  apply_settings(im, s);
  return im;
}

}  // namespace

void bind_mesh(py::module_& m) {
  static py::exception<Cancelled> cancelled(m, "Cancelled", PyExc_RuntimeError);
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const Cancelled& e) {
      PyErr_SetString(cancelled.ptr(), e.what());
    } catch (const ResourceError& e) {
      PyErr_SetString(PyExc_MemoryError, e.what());
    } catch (const IOError& e) {
      PyErr_SetString(PyExc_OSError, e.what());
    } catch (const Error& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    } catch (const std::bad_alloc&) {
      PyErr_SetString(PyExc_MemoryError, "out of memory");
    }
  });
  m.attr("MAX_LEVEL") = kMaxLevel;

  py::class_<PyMesh, std::shared_ptr<PyMesh>>(m, "Mesh", R"doc(
A validated triangle/quad mesh with UVs and its topology.

positions (V,3) float32, face_sizes (F,) int, corner_vertices (C,) int, corner_uvs (C,2) float32
(origin bottom-left), face_image (F,) int or None (image index per face, default 0).
The mesh keeps its own copies of positions, UVs and corner indices (read-only views of them are
`positions`, `corner_uvs`, `corner_vertices`): changing the arrays passed in afterwards does not
change the mesh.
Faces with more than 4 corners are triangulated (a fan from the first corner when the polygon is
convex and that fan has no zero-area triangle, else ear clipping in the polygon's plane);
`face_source` maps internal faces to input faces. Raises ValueError on bad input (NaN/inf, indices out of
range, a vertex used twice in a face, zero-area faces unless allow_degenerate=True).
corner_tangents (C,4) float32 (tangent xyz + bitangent sign: Blender's MikkTSpace loop.tangent and
loop.bitangent_sign of the UV map the normal maps were painted for) and corner_normals (C,3)
(the shading normal per corner), keyword-only, both or neither: the tangent frame that images
with normal_map="tangent" are decoded with. ValueError on a wrong shape, NaN/inf, or only one.)doc")
      .def(py::init(&make_mesh), py::arg("positions"), py::arg("face_sizes"), py::arg("corner_vertices"),
           py::arg("corner_uvs"), py::arg("face_image") = py::none(), py::arg("allow_degenerate") = false,
           py::kw_only(), py::arg("corner_tangents") = py::none(), py::arg("corner_normals") = py::none())
      .def_property_readonly("has_tangents", [](const PyMesh& p) { return p.mesh.has_tangents(); })
      .def_property_readonly("corner_tangents", [](py::object self) -> py::object {
        const Mesh& m = self.cast<const PyMesh&>().mesh;
        if (!m.has_tangents()) return py::none();
        return array_view<float>(m.corner_tangents, {py::ssize_t(m.corner_count), 4}, self);
      }, "(C,4) float32 tangent xyz + bitangent sign, the mesh's own copy (read-only), or None.")
      .def_property_readonly("corner_normals", [](py::object self) -> py::object {
        const Mesh& m = self.cast<const PyMesh&>().mesh;
        if (!m.has_tangents()) return py::none();
        return array_view<float>(m.corner_normals, {py::ssize_t(m.corner_count), 3}, self);
      }, "(C,3) float32 shading normals, the mesh's own copy (read-only), or None.")
      .def_property_readonly("vertex_count", [](const PyMesh& p) { return p.mesh.vertex_count; })
      .def_property_readonly("face_count", [](const PyMesh& p) { return p.mesh.face_count(); },
                             "Internal faces (triangles and quads, after n-gon triangulation).")
      .def_property_readonly("input_face_count", [](const PyMesh& p) { return p.mesh.input_face_count; })
      .def_property_readonly("corner_count", [](const PyMesh& p) { return p.mesh.corner_count; })
      .def_property_readonly("edge_count", [](const PyMesh& p) { return p.mesh.edge_count(); })
      .def_property_readonly("edges", [](const PyMesh& p) {
        return copy_of(p.mesh.edge_vertices, {py::ssize_t(p.mesh.edge_count()), 2});
      }, "(E,2) vertex pairs, lower index first, in storage order.")
      .def_property_readonly("face_sizes", [](const PyMesh& p) {
        std::vector<uint32_t> s(p.mesh.face_count());
        for (size_t f = 0; f < s.size(); ++f) s[f] = p.mesh.face_size(f);
        return copy_of(s, {py::ssize_t(s.size())});
      }, "Corner count (3 or 4) of each internal face.")
      .def_property_readonly("face_first", [](const PyMesh& p) { return copy_of(p.mesh.face_first, {py::ssize_t(p.mesh.face_first.size())}); })
      .def_property_readonly("face_corners", [](const PyMesh& p) {
        return copy_of(p.mesh.face_corners, {py::ssize_t(p.mesh.face_corners.size())});
      }, "Input corner index of each internal face corner (faces start at face_first).")
      .def_property_readonly("face_edges", [](const PyMesh& p) { return copy_of(p.mesh.face_edges, {py::ssize_t(p.mesh.face_edges.size())}); })
      .def_property_readonly("face_source", [](const PyMesh& p) { return copy_of(p.mesh.face_source, {py::ssize_t(p.mesh.face_source.size())}); })
      .def_property_readonly("face_image", [](const PyMesh& p) { return copy_of(p.mesh.face_image, {py::ssize_t(p.mesh.face_image.size())}); })
      .def_property_readonly("degenerate_faces", [](const PyMesh& p) { return p.mesh.degenerate_faces; })
      .def_property_readonly("boundary_edges", [](const PyMesh& p) { return p.mesh.boundary_edges; })
      .def_property_readonly("nonmanifold_edges", [](const PyMesh& p) { return p.mesh.nonmanifold_edges; })
      .def_property_readonly("ngons_triangulated", [](const PyMesh& p) { return p.mesh.ngons_triangulated; })
      .def_property_readonly("positions", [](py::object self) {
        const Mesh& m = self.cast<const PyMesh&>().mesh;
        return array_view<float>(m.positions, {py::ssize_t(m.vertex_count), 3}, self);
      }, "(V,3) float32, the mesh's own copy (read-only).")
      .def_property_readonly("corner_vertices", [](py::object self) {
        const Mesh& m = self.cast<const PyMesh&>().mesh;
        return array_view<uint32_t>(m.corner_vertices, {py::ssize_t(m.corner_count)}, self);
      }, "(C,) uint32, the mesh's own copy (read-only).")
      .def_property_readonly("corner_uvs", [](py::object self) {
        const Mesh& m = self.cast<const PyMesh&>().mesh;
        return array_view<float>(m.corner_uvs, {py::ssize_t(m.corner_count), 2}, self);
      }, "(C,2) float32, the mesh's own copy (read-only).");

  py::class_<Image, std::shared_ptr<Image>>(m, "Image", R"doc(
A source texture, held as linear-light premultiplied RGBA float32, row 0 at the top.

Image(array, colorspace="srgb", wrap="repeat", interpolation="linear", filter_space="linear"):
array (H,W) or (H,W,C) with C in 1..4, uint8, uint16 or float (floats in [0,1] for sRGB).
wrap: "repeat", "mirror", "clamp" (Blender's Extend) or "clip" (black outside: transparent with
an alpha channel, opaque without, as Cycles shows it), or a pair (u, v) of them (glTF samplers wrap S and T apart). interpolation: "linear" (bilinear),
"closest" (the texel under the point) or "cubic" (cubic B-spline, Cycles' Cubic/Smart).
filter_space: "linear" (taps interpolate linear light) or "encoded" (an sRGB image's taps
interpolate its sRGB codes and decode after, as Cycles filters 8-bit sRGB images; linear images
ignore it). Texel centres are the same either way. Image.read(path) reads any OpenImageIO format.
normal_map: None (colors or data) or "tangent": the texels are tangent-space normals encoded
0.5 n + 0.5 (linear, Non-Color). Sampling decodes every tap in the mesh's tangent frame
(Mesh(corner_tangents=..., corner_normals=...)) as Cycles' Normal Map node does and stores
object-space normals encoded 0.5 n + 0.5 (a Normal Map node in Object Space reads them).
colorspace None means "srgb", or "linear" for a normal map; "srgb" with a normal map is a ValueError.)doc")
      .def(py::init(&image_from_array), py::arg("array"), py::arg("colorspace") = py::none(),
           py::arg("wrap") = "repeat", py::arg("interpolation") = "linear", py::arg("filter_space") = "linear",
           py::arg("normal_map") = py::none())
      .def_property_readonly("normal_map", [](const Image& im) -> py::object {
        if (im.normal_map == NormalMap::Tangent) return py::str("tangent");
        return py::none();
      }, "None or 'tangent'.")
      .def_static("read", [](const std::string& path, py::object colorspace, py::object wrap,
                             const std::string& interpolation, const std::string& filter_space, py::object max_bytes,
                             py::object normal_map) {
        const ImageSettings s = image_settings(colorspace, wrap, interpolation, filter_space, normal_map);
        const size_t limit = byte_limit(max_bytes);
        py::gil_scoped_release release;
        Image im = read_image(path, s.space_given ? &s.space : nullptr, s.wu, limit);
        apply_settings(im, s);
        return im;
      }, py::arg("path"), py::arg("colorspace") = py::none(), py::arg("wrap") = "repeat",
         py::arg("interpolation") = "linear", py::arg("filter_space") = "linear", py::arg("max_bytes") = size_t(8) << 30,
         py::arg("normal_map") = py::none(),
         "Reads an image file; colorspace None takes it from the file (8/16-bit: sRGB, float: linear; a normal map: "
         "linear). normal_map as for Image(). Raises "
         "OSError (missing, unreadable, damaged or truncated), MemoryError when its header's size needs more than "
         "max_bytes (checked before anything is allocated).")
      .def_readonly("width", &Image::width)
      .def_readonly("height", &Image::height)
      .def_property_readonly("wrap", &wrap_value, "One name when both axes wrap alike, else (u, v).")
      .def_property_readonly("interpolation", [](const Image& im) { return interpolation_name(im.interpolation); })
      .def_property_readonly("filter_space", [](const Image& im) {
        return im.encoded != nullptr ? "encoded" : "linear";
      }, "'encoded' only for an sRGB image asked to filter its codes.")
      .def_property_readonly("pixels", [](py::object self) {
        const Image& im = self.cast<const Image&>();
        return array_view<float>(im.texels, {im.height, im.width, 4}, self);
      }, "(H,W,4) float32 read-only view: linear-light premultiplied RGBA, row 0 at the top.")
      .def("sample", [](const Image& im, py::array_t<double, py::array::c_style | py::array::forcecast> uv) {
        if (uv.ndim() != 2 || uv.shape(1) != 2) throw Error("uv must have shape (n, 2)");
        py::array_t<float> out({uv.shape(0), py::ssize_t(4)});
        const double* u = uv.data();
        float* o = out.mutable_data();
        for (py::ssize_t k = 0; k < uv.shape(0); ++k) sample_bilinear(im, u[2 * k], u[2 * k + 1], o + 4 * k);
        return out;
      }, py::arg("uv"), "Taps at (n,2) UVs (origin bottom-left), honouring the wrap modes, interpolation and filter space "
                        "(a normal map's raw codes: decoding needs a mesh's tangent frame, which sample() has).");
}
