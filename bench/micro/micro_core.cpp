// Google Benchmark microbenchmarks of the hot kernels (issue 5): evaluation, area integration
// (and point / fit beside it), mip levels, texture-space error, packing, the reference sampler
// and the seam error. Built with -DMESHCOLORS_BENCHMARKS=ON (needs libbenchmark-dev), not run
// by the tests:
//
//   cmake -S . -B build-bench -DMESHCOLORS_BENCHMARKS=ON -DMESHCOLORS_TESTS=OFF -DMESHCOLORS_PYTHON=OFF
//   cmake --build build-bench -j2 --target meshcolors_micro && build-bench/meshcolors_micro
//
// Items per second are samples (sampling), queries (evaluate, reference sampler), texels
// (texture_error) or stored samples (packing). Single-threaded unless the name says /threads:2.
#include <benchmark/benchmark.h>

#include <cmath>
#include <memory>
#include <random>
#include <vector>

#include "meshcolors/meshcolors.h"
#include "meshcolors/texture.h"

using namespace meshcolors;

namespace {

struct Model {
  std::vector<float> positions, uvs;
  std::vector<uint32_t> sizes, corners;
  Mesh mesh;
  Image image;
};

// n x n grid of triangle pairs on [0,1]^2 (UV = xy, slightly warped so cells differ), and a
// random-ish smooth texture of size x size.
Model& model(int n, int size) {
  static std::vector<std::unique_ptr<Model>> cache;
  for (auto& m : cache)
    if (m->sizes.size() == size_t(2 * n * n) && m->image.width == size) return *m;
  auto m = std::make_unique<Model>();
  for (int y = 0; y <= n; ++y)
    for (int x = 0; x <= n; ++x) m->positions.insert(m->positions.end(), {float(x) / n, float(y) / n, 0.1f * float((x * y) % 3)});
  auto id = [n](int x, int y) { return uint32_t(y * (n + 1) + x); };
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) {
      const uint32_t a = id(x, y), b = id(x + 1, y), c = id(x + 1, y + 1), d = id(x, y + 1);
      m->sizes.insert(m->sizes.end(), {3, 3});
      for (uint32_t v : {a, b, c, a, c, d}) {
        m->corners.push_back(v);
        const float u = m->positions[3 * v], w = m->positions[3 * v + 1];
        m->uvs.insert(m->uvs.end(), {u + 0.01f * std::sin(7 * w), w + 0.01f * std::sin(5 * u)});
      }
    }
  MeshInput in;
  in.positions = m->positions.data();
  in.vertex_count = m->positions.size() / 3;
  in.face_sizes = m->sizes.data();
  in.face_count = m->sizes.size();
  in.corner_vertices = m->corners.data();
  in.corner_count = m->corners.size();
  in.corner_uvs = m->uvs.data();
  m->mesh = build_mesh(in);
  std::vector<float> px(size_t(size) * size * 4);
  for (int y = 0; y < size; ++y)
    for (int x = 0; x < size; ++x) {
      float* p = &px[(size_t(y) * size + x) * 4];
      const float u = (x + 0.5f) / size, v = (y + 0.5f) / size;
      p[0] = 0.5f + 0.4f * std::sin(40 * u) * std::cos(30 * v);
      p[1] = 0.5f + 0.4f * std::cos(25 * (u + v));
      p[2] = ((x / 8 + y / 8) % 2) ? 0.9f : 0.1f;
      p[3] = 1.0f;
    }
  m->image = make_image(px.data(), size, size, 4, 0, ColorSpace::Linear, Wrap::Repeat);
  cache.push_back(std::move(m));
  return *cache.back();
}

SampleOptions fixed(Method method, int r, int threads = 1) {
  SampleOptions o;
  o.method = method;
  o.policy = Policy::Fixed;
  o.fixed_r = r;
  o.threads = threads;
  return o;
}

void queries(const Mesh& mesh, size_t n, std::vector<uint32_t>& faces, std::vector<float>& coords) {
  std::mt19937 rng(1);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  faces.resize(n);
  coords.resize(2 * n);
  for (size_t k = 0; k < n; ++k) {
    faces[k] = uint32_t(rng() % mesh.face_count());
    float a = u(rng), b = u(rng);
    if (a + b > 1) a = 1 - a, b = 1 - b;
    coords[2 * k] = a, coords[2 * k + 1] = b;
  }
}

// Sampling: args (r, threads). Area is the integration kernel; point and fit for scale.
void BM_Sample(benchmark::State& state, Method method) {
  Model& m = model(32, 512);
  const SampleOptions o = fixed(method, int(state.range(0)), int(state.range(1)));
  size_t samples = 0;
  for (auto _ : state) {
    MeshColors c = sample(m.mesh, &m.image, 1, o);
    samples = c.sample_count();
    benchmark::DoNotOptimize(c.colors.data());
  }
  state.SetItemsProcessed(int64_t(state.iterations()) * int64_t(samples));
  state.counters["samples"] = double(samples);
}
BENCHMARK_CAPTURE(BM_Sample, point, Method::Point)->Args({4, 1})->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Sample, area, Method::Area)->Args({2, 1})->Args({4, 1})->Args({4, 2})->Args({6, 1})
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Sample, average, Method::Average)->Args({4, 1})->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Sample, fit, Method::Fit)->Args({4, 1})->Unit(benchmark::kMillisecond);

// Evaluation of mesh colors at random queries: arg (r), linear and nearest.
void BM_Evaluate(benchmark::State& state, Filter filter) {
  Model& m = model(32, 512);
  const MeshColors c = sample(m.mesh, &m.image, 1, fixed(Method::Point, int(state.range(0)), 2));
  std::vector<uint32_t> faces;
  std::vector<float> coords;
  queries(m.mesh, 1 << 16, faces, coords);
  std::vector<float> out(4 * faces.size());
  for (auto _ : state) {
    evaluate(m.mesh, c, faces.data(), coords.data(), faces.size(), filter, out.data(), 1);
    benchmark::DoNotOptimize(out.data());
  }
  state.SetItemsProcessed(int64_t(state.iterations()) * int64_t(faces.size()));
}
BENCHMARK_CAPTURE(BM_Evaluate, linear, Filter::Linear)->Arg(0)->Arg(4)->Arg(8);
BENCHMARK_CAPTURE(BM_Evaluate, nearest, Filter::Nearest)->Arg(4);

void BM_Mip(benchmark::State& state) {
  Model& m = model(32, 512);
  const MeshColors c = sample(m.mesh, &m.image, 1, fixed(Method::Point, 6, 2));
  for (auto _ : state) {
    MeshColors l = mip_level(m.mesh, c, int(state.range(0)), 1);
    benchmark::DoNotOptimize(l.colors.data());
  }
  state.SetItemsProcessed(int64_t(state.iterations()) * int64_t(c.sample_count()));
}
BENCHMARK(BM_Mip)->Arg(1)->Arg(3)->Unit(benchmark::kMillisecond);

void BM_TextureError(benchmark::State& state) {
  Model& m = model(32, int(state.range(0)));
  const MeshColors c = sample(m.mesh, &m.image, 1, fixed(Method::Point, 4, 2));
  size_t texels = 0;
  for (auto _ : state) {
    const TextureError e = texture_error(m.mesh, &m.image, 1, c, 1);
    texels = e.texels;
    benchmark::DoNotOptimize(e.rmse);
  }
  state.SetItemsProcessed(int64_t(state.iterations()) * int64_t(texels));
}
BENCHMARK(BM_TextureError)->Arg(256)->Arg(1024)->Unit(benchmark::kMillisecond);

// Packing: arg (r): matching, layout, fill (with the 8-bit adjustment) of all levels.
void BM_Pack(benchmark::State& state) {
  Model& m = model(32, 512);
  const MeshColors c = sample(m.mesh, &m.image, 1, fixed(Method::Point, int(state.range(0)), 2));
  TextureOptions o;
  o.threads = 1;
  for (auto _ : state) {
    MeshColorTexture t = pack_texture(m.mesh, c, o);
    benchmark::DoNotOptimize(t.levels.data());
  }
  state.SetItemsProcessed(int64_t(state.iterations()) * int64_t(c.sample_count()));
}
BENCHMARK(BM_Pack)->Arg(2)->Arg(5)->Unit(benchmark::kMillisecond);

// Reference sampler (what the GPU does) at random queries: bilinear at level 0, trilinear at
// random levels of detail.
// The 32 x 32 grid's point colors at r = 4, packed, with its chain images.
struct Packed {
  Model& m;
  MeshColorTexture t;
  std::vector<TextureImage> images;
};
Packed packed_model() {
  Model& m = model(32, 512);
  const MeshColors c = sample(m.mesh, &m.image, 1, fixed(Method::Point, 4, 2));
  TextureOptions o;
  o.threads = 2;
  MeshColorTexture t = pack_texture(m.mesh, c, o);
  std::vector<TextureImage> images = texture_images(t, TextureContainer::Chain);
  return {m, std::move(t), std::move(images)};
}

void BM_ReferenceSampler(benchmark::State& state, TextureFilter filter) {
  const Packed p = packed_model();
  Model& m = p.m;
  const MeshColorTexture& t = p.t;
  const std::vector<TextureImage>& images = p.images;
  std::vector<uint32_t> faces;
  std::vector<float> coords;
  queries(m.mesh, 1 << 16, faces, coords);
  std::vector<float> lods(faces.size()), out(4 * faces.size());
  std::mt19937 rng(2);
  for (float& l : lods) l = float(rng() % 1000) / 1000.0f * float(t.level_count - 1);
  for (auto _ : state) {
    sample_texture(m.mesh, t, images.data(), images.size(), TextureContainer::Chain, faces.data(), coords.data(),
                   filter == TextureFilter::Trilinear ? lods.data() : nullptr, faces.size(), filter, out.data(), 1);
    benchmark::DoNotOptimize(out.data());
  }
  state.SetItemsProcessed(int64_t(state.iterations()) * int64_t(faces.size()));
}
BENCHMARK_CAPTURE(BM_ReferenceSampler, bilinear, TextureFilter::Bilinear);
BENCHMARK_CAPTURE(BM_ReferenceSampler, trilinear, TextureFilter::Trilinear);

void BM_SeamError(benchmark::State& state) {
  const Packed p = packed_model();
  Model& m = p.m;
  const MeshColorTexture& t = p.t;
  const std::vector<TextureImage>& images = p.images;
  for (auto _ : state) benchmark::DoNotOptimize(
      texture_seam_error(m.mesh, t, images.data(), images.size(), TextureContainer::Chain, 0, 4, 1));
  state.SetItemsProcessed(int64_t(state.iterations()) * int64_t(m.mesh.edge_count()));
}
BENCHMARK(BM_SeamError)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
