// Bindings: mesh color textures (Yuksel 2017) -- pack, the MCT's arrays and images, the
// reference sampler, seam error, footprints, files. python/meshcolors/texture.py wraps these.
#include <pybind11/stl.h>

#include <cstring>
#include <string>

#include "py_types.h"

using namespace meshcolors;

namespace {

struct PyTexture {
  std::shared_ptr<PyMesh> mesh;
  MeshColorTexture tex;
};

TextureContainer parse_container(const std::string& s) {
  if (s == "chain") return TextureContainer::Chain;
  if (s == "atlas") return TextureContainer::Atlas;
  if (s == "base") return TextureContainer::Base;
  throw Error("container must be 'chain', 'atlas' or 'base', not '" + s + "'");
}
TextureFilter parse_texture_filter(const std::string& s) {
  if (s == "nearest") return TextureFilter::Nearest;
  if (s == "bilinear") return TextureFilter::Bilinear;
  if (s == "trilinear") return TextureFilter::Trilinear;
  throw Error("filter must be 'nearest', 'bilinear' or 'trilinear', not '" + s + "'");
}

template <class T>
py::array_t<T> copy_array(const T* data, std::vector<py::ssize_t> shape) {
  py::array_t<T> a(shape);
  size_t n = 1;
  for (auto s : shape) n *= size_t(s);
  if (n) std::memcpy(a.mutable_data(), data, n * sizeof(T));
  return a;
}

py::array_t<float> image_array(const TextureImage& img) {
  return copy_array(img.texels.data(), {img.height, img.width, 4});
}

// (H, W, 4) float arrays (or a single one) as texture images.
std::vector<TextureImage> images_from(py::handle obj) {
  std::vector<TextureImage> out;
  auto one = [&](py::handle h) {
    auto a = py::array_t<float, py::array::c_style | py::array::forcecast>::ensure(h);
    if (!a || a.ndim() != 3 || a.shape(2) != 4 || a.shape(0) < 1 || a.shape(1) < 1)
      throw Error("texture images must be (H, W, 4) float arrays");
    TextureImage img;
    img.height = int(a.shape(0));
    img.width = int(a.shape(1));
    img.texels.assign(a.data(), a.data() + size_t(a.size()));
    out.push_back(std::move(img));
  };
  if (py::isinstance<py::array>(obj)) one(obj);
  else
    for (py::handle h : obj) one(h);
  if (out.empty()) throw Error("at least one texture image is needed");
  return out;
}

// The 8-bit images of a texture's levels (texture_u8_levels), with the texture they belong to.
struct PyTextureU8 {
  std::shared_ptr<PyTexture> texture;
  std::vector<ImageU8> levels;
};

// The levels an 8-bit image of the container holds (Base: level 0; Chain: the chain's).
int u8_levels_needed(const PyTexture& p, TextureContainer c) {
  return c == TextureContainer::Base ? 1 : c == TextureContainer::Chain ? p.tex.chain_level_count : p.tex.level_count;
}

std::vector<TextureImage> container_images(const PyTexture& p, TextureContainer c, bool u8) {
  if (u8) return texture_images_u8(p.tex, c);
  return c == TextureContainer::Chain ? p.tex.levels : texture_images(p.tex, c);
}

}  // namespace

void bind_texture(py::module_& m) {
  py::class_<PyTexture, std::shared_ptr<PyTexture>>(m, "_MCT", "Compiled mesh color texture; see meshcolors.MCT.")
      .def_property_readonly("mesh", [](const PyTexture& p) { return p.mesh; })
      .def_property_readonly("level_count", [](const PyTexture& p) { return p.tex.level_count; })
      .def_property_readonly("chain_level_count", [](const PyTexture& p) { return p.tex.chain_level_count; })
      .def_property_readonly("block_count", [](const PyTexture& p) { return p.tex.block_count; })
      .def_property_readonly("corner_us", [](py::object self) {
        const PyTexture& p = self.cast<const PyTexture&>();
        return array_view<float>(p.tex.corner_us.data(), {py::ssize_t(p.tex.corner_us.size() / 2), 2}, self);  // read-only
      })
      .def_property_readonly("face_ud", [](py::object self) {
        const PyTexture& p = self.cast<const PyTexture&>();
        return array_view<float>(p.tex.face_ud.data(), {py::ssize_t(p.tex.face_ud.size() / 2), 2}, self);
      })
      .def_property_readonly("layout_r", [](const PyTexture& p) {
        return copy_array(p.tex.layout_r.data(), {py::ssize_t(p.tex.layout_r.size())});
      })
      .def_property_readonly("face_r", [](const PyTexture& p) {
        const auto& r = p.tex.colors().face_r;
        return copy_array(r.data(), {py::ssize_t(r.size())});
      })
      .def_property_readonly("face_block", [](const PyTexture& p) {
        std::vector<int32_t> b(p.tex.faces.size());
        for (size_t f = 0; f < b.size(); ++f) b[f] = p.tex.faces[f].block;
        return copy_array(b.data(), {py::ssize_t(b.size())});
      })
      .def_property_readonly("level_sizes", [](const PyTexture& p) {
        std::vector<int32_t> s;
        for (int l = 0; l < p.tex.level_count; ++l) s.push_back(p.tex.level_width[l]), s.push_back(p.tex.level_height[l]);
        return copy_array(s.data(), {py::ssize_t(p.tex.level_count), 2});
      })
      .def_property_readonly("chain_size", [](const PyTexture& p) { return py::make_tuple(p.tex.chain_width, p.tex.chain_height); })
      .def_property_readonly("atlas_size", [](const PyTexture& p) { return py::make_tuple(p.tex.atlas_width, p.tex.atlas_height); })
      .def_property_readonly("atlas_offsets", [](const PyTexture& p) {
        return copy_array(p.tex.atlas_offset.data(), {py::ssize_t(p.tex.level_count), 2});
      })
      .def_property_readonly("stats", [](const PyTexture& p) { return p.tex.stats; })
      .def("level_colors", [](const PyTexture& p, int level) {
        if (level < 0 || level >= p.tex.level_count) throw Error("level out of range");
        auto c = std::make_shared<PyColors>();
        c->mesh = p.mesh;
        c->colors = p.tex.level_colors[level];
        return c;
      }, py::arg("level"))
      .def("level_image", [](const PyTexture& p, int level) {
        if (level < 0 || level >= p.tex.level_count) throw Error("level out of range");
        return image_array(p.tex.levels[level]);
      }, py::arg("level"))
      .def("image", [](const PyTexture& p, const std::string& container, int level) {
        TextureImage img;
        {
          py::gil_scoped_release release;
          img = texture_image(p.tex, parse_container(container), level);
        }
        return image_array(img);
      }, py::arg("container"), py::arg("level") = 0)
      .def("u8", [](const PyTexture& p, const std::string& container, int level) {
        int w = 0, h = 0;
        std::vector<uint8_t> px;
        {
          py::gil_scoped_release release;
          px = texture_u8(p.tex, parse_container(container), level, &w, &h);
        }
        return copy_array(px.data(), {h, w, 4});
      }, py::arg("container"), py::arg("level") = 0)
      .def("sample", [](const PyTexture& p, py::object face_list,
                        py::array_t<float, py::array::c_style | py::array::forcecast> coords, py::object lods,
                        const std::string& filter, const std::string& container, py::object images, bool u8,
                        int threads) {
        const TextureContainer c = parse_container(container);
        const TextureFilter fl = parse_texture_filter(filter);
        const py::array_t<uint32_t> faces = face_indices(face_list, p.mesh->mesh.face_count());
        const size_t n = size_t(faces.shape(0));
        if (coords.ndim() != 2 || size_t(coords.shape(0)) != n || coords.shape(1) != 2)
          throw Error("coords must be an (n, 2) array matching faces");
        py::array_t<float, py::array::c_style | py::array::forcecast> lod_array;
        if (!lods.is_none()) {
          lod_array = py::array_t<float, py::array::c_style | py::array::forcecast>::ensure(lods);
          if (!lod_array || lod_array.ndim() != 1 || size_t(lod_array.shape(0)) != n)
            throw Error("lod must be None or an (n,) array matching faces");
        }
        std::vector<TextureImage> set = images.is_none() ? container_images(p, c, u8) : images_from(images);
        py::array_t<float> out({py::ssize_t(n), py::ssize_t(4)});
        const uint32_t* fp = faces.data();
        const float* cp = coords.data();
        const float* lp = lods.is_none() ? nullptr : lod_array.data();
        float* op = out.mutable_data();
        {
          py::gil_scoped_release release;
          sample_texture(p.mesh->mesh, p.tex, set.data(), set.size(), c, fp, cp, lp, n, fl, op, threads);
        }
        return out;
      }, py::arg("faces"), py::arg("coords"), py::arg("lod") = py::none(), py::arg("filter") = "bilinear",
         py::arg("container") = "chain", py::arg("images") = py::none(), py::arg("u8") = false, py::arg("threads") = 0)
      .def("seam_error", [](const PyTexture& p, int level, const std::string& container, py::object images, bool u8,
                            int points, bool srgb, int threads) {
        const TextureContainer c = parse_container(container);
        if (images.is_none() && u8 && srgb) {  // the 8-bit images' texels decoded where the filter reads them
          py::gil_scoped_release release;
          const std::vector<ImageU8> levels = texture_u8_levels(p.tex, threads, u8_levels_needed(p, c));
          return texture_seam_error_u8(p.mesh->mesh, p.tex, levels, c, level, points, threads);
        }
        std::vector<TextureImage> set = images.is_none() ? container_images(p, c, u8) : images_from(images);
        py::gil_scoped_release release;
        return texture_seam_error(p.mesh->mesh, p.tex, set.data(), set.size(), c, level, points, threads, srgb);
      }, py::arg("level"), py::arg("container") = "chain", py::arg("images") = py::none(), py::arg("u8") = false,
         py::arg("points_per_segment") = 4, py::arg("srgb") = false, py::arg("threads") = 0)
      .def("write_png", [](const PyTexture& p, const std::string& path, const std::string& container) {
        py::gil_scoped_release release;
        write_texture_png(path, p.tex, parse_container(container));
      }, py::arg("path"), py::arg("container") = "base")
      .def("eight_bit", [](std::shared_ptr<PyTexture> p, int threads) {
        auto out = std::make_shared<PyTextureU8>();
        out->texture = p;
        {
          py::gil_scoped_release release;
          out->levels = texture_u8_levels(p->tex, threads);
        }
        return out;
      }, py::arg("threads") = 0)
      .def("write_exr", [](const PyTexture& p, const std::string& path) {
        py::gil_scoped_release release;
        write_texture_exr(path, p.tex);
      }, py::arg("path"))
      .def("write_tiff", [](const PyTexture& p, const std::string& path) {
        py::gil_scoped_release release;
        write_texture_tiff(path, p.tex);
      }, py::arg("path"));

  py::class_<PyTextureU8, std::shared_ptr<PyTextureU8>>(m, "_MCT8", "8-bit images of a compiled mesh color texture; see meshcolors.MCT8.")
      .def("u8", [](const PyTextureU8& p, const std::string& container, int level) {
        int w = 0, h = 0;
        std::vector<uint8_t> px;
        {
          py::gil_scoped_release release;
          px = texture_u8(p.texture->tex, p.levels, parse_container(container), level, &w, &h);
        }
        return copy_array(px.data(), {h, w, 4});
      }, py::arg("container"), py::arg("level") = 0)
      .def("seam_error", [](const PyTextureU8& p, int level, const std::string& container, int points, int threads) {
        const TextureContainer c = parse_container(container);
        py::gil_scoped_release release;
        return texture_seam_error_u8(p.texture->mesh->mesh, p.texture->tex, p.levels, c, level, points, threads);
      }, py::arg("level"), py::arg("container") = "chain", py::arg("points_per_segment") = 4, py::arg("threads") = 0)
      .def("write_png", [](const PyTextureU8& p, const std::string& path, const std::string& container) {
        py::gil_scoped_release release;
        write_texture_png(path, p.texture->tex, p.levels, parse_container(container));
      }, py::arg("path"), py::arg("container") = "base");

  m.def("_pack", [](std::shared_ptr<PyMesh> mesh, std::shared_ptr<PyColors> colors, const TextureOptions& options,
                    py::object progress) {
    if (!mesh || !colors) throw Error("pack needs a mesh and its colors");
    require_same_mesh(*mesh, *colors);
    TextureOptions o = options;
    o.progress = python_progress(progress);
    auto out = std::make_shared<PyTexture>();
    out->mesh = mesh;
    {
      py::gil_scoped_release release;
      out->tex = pack_texture(mesh->mesh, colors->colors, o);
    }
    return out;
  }, py::arg("mesh"), py::arg("colors"), py::arg("options"), py::arg("progress") = py::none());

  m.def("_pack_samples", [](std::shared_ptr<PyMesh> mesh, py::array_t<int64_t, py::array::c_style | py::array::forcecast> face_r,
                            py::array_t<float, py::array::c_style | py::array::forcecast> values, const TextureOptions& options,
                            py::object progress) {
    if (!mesh) throw Error("pack needs a mesh");
    const std::vector<uint8_t> r = parse_levels(face_r, mesh->mesh.face_count());
    if (values.ndim() != 2 || values.shape(1) != 4) throw Error("colors must be an (n, 4) array");
    TextureOptions o = options;
    o.progress = python_progress(progress);
    auto out = std::make_shared<PyTexture>();
    out->mesh = mesh;
    {
      py::gil_scoped_release release;
      out->tex = pack_texture(mesh->mesh, r.data(), values.data(), size_t(values.shape(0)), o);
    }
    return out;
  }, py::arg("mesh"), py::arg("face_r"), py::arg("colors"), py::arg("options"), py::arg("progress") = py::none());

  m.def("_read_texture", [](const std::string& path, size_t max_bytes) {
    int real = 0;
    std::vector<TextureImage> images;
    {
      py::gil_scoped_release release;
      images = read_texture(path, &real, max_bytes);
    }
    py::list out;
    for (const TextureImage& img : images) out.append(image_array(img));
    return py::make_tuple(out, real);
  }, py::arg("path"), py::arg("max_bytes") = size_t(8) << 30);

  // Mesh colors with given levels and values, e.g. to pack colors made elsewhere.
  m.def("_colors_from_array", [](std::shared_ptr<PyMesh> mesh,
                                 py::array_t<int64_t, py::array::c_style | py::array::forcecast> face_r,
                                 py::array_t<float, py::array::c_style | py::array::forcecast> values, size_t max_bytes) {
    const std::vector<uint8_t> r = parse_levels(face_r, mesh->mesh.face_count());
    auto out = std::make_shared<PyColors>();
    out->mesh = mesh;
    out->colors = allocate_colors(mesh->mesh, r.data(), max_bytes);
    const size_t n = out->colors.sample_count();
    if (values.ndim() != 2 || size_t(values.shape(0)) != n || values.shape(1) != 4)
      throw Error("colors must be an (" + std::to_string(n) + ", 4) array for these levels");
    for (py::ssize_t k = 0; k < values.size(); ++k)
      if (!std::isfinite(values.data()[k])) throw Error("colors must be finite");
    std::memcpy(out->colors.colors.data(), values.data(), n * 4 * sizeof(float));
    return out;
  }, py::arg("mesh"), py::arg("face_r"), py::arg("colors"), py::arg("max_bytes") = size_t(8) << 30);

  m.def("_sample_count", [](std::shared_ptr<PyMesh> mesh, py::array_t<int64_t, py::array::c_style | py::array::forcecast> face_r) {
    const std::vector<uint8_t> r = parse_levels(face_r, mesh->mesh.face_count());
    return count_samples(mesh->mesh, r.data());
  }, py::arg("mesh"), py::arg("face_r"));

  // Level-0 texel of every stored sample (the layout alone, no images): see sample_texels().
  m.def("_sample_texels", [](std::shared_ptr<PyMesh> mesh, py::array_t<int64_t, py::array::c_style | py::array::forcecast> face_r,
                             const TextureOptions& options) {
    if (!mesh) throw Error("sample_texels needs a mesh");
    const std::vector<uint8_t> r = parse_levels(face_r, mesh->mesh.face_count());
    py::array_t<int64_t> out(py::ssize_t(count_samples(mesh->mesh, r.data())));
    int64_t* data = out.mutable_data();
    {
      py::gil_scoped_release release;
      sample_texels(mesh->mesh, r.data(), options, data);
    }
    return out;
  }, py::arg("mesh"), py::arg("face_r"), py::arg("options"));
}
