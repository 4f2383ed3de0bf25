// Nothing crashes, hangs or lies (issue 12): the core's side of the break-it run. The Python side
// (read-only views, integer inputs, truncated and oversized images, polygons, option types) is in
// tests/python/test_robustness.py.
#include <gtest/gtest.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <chrono>
#include <filesystem>
#include <random>
#include <thread>

#include "meshcolors/meshcolors.h"
#include "parallel.h"
#include "raster.h"
#include "test_helpers.h"
#include "texture_internal.h"

using namespace meshcolors;
using namespace meshcolors::testing;

namespace {

std::filesystem::path fresh_dir(const char* name) {
  const auto dir = std::filesystem::temp_directory_path() / (std::string(name) + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

MeshColors level_colors(const Mesh& mesh, int r) {
  std::vector<uint8_t> levels(mesh.face_count(), uint8_t(r));
  MeshColors c = allocate_colors(mesh, levels.data(), size_t(1) << 30);
  for (size_t k = 0; k < c.colors.size(); ++k) c.colors[k] = (k % 4 == 3) ? 1.0f : float(k % 7) / 7.0f;
  return c;
}

}  // namespace

// Item 4: a full disk (simulated: writes fail with ENOSPC after N bytes) is an IOError, with no
// file at the target and no temporary left behind; never a hang or a truncated "success".
TEST(WriteFile, FullDiskIsAnIOError) {
  MeshData d = grid(8, false);
  Mesh mesh = build_mesh(d.input());
  const MeshColorTexture t = pack_texture(mesh, level_colors(mesh, 4), TextureOptions{});
  const auto dir = fresh_dir("mct_full_disk");
  for (long long limit : {0LL, 100LL, 5000LL}) {
    set_write_fault_for_testing(limit);
    for (const char* name : {"t.exr", "t.png"}) {
      const std::string path = (dir / name).string();
      const auto start = std::chrono::steady_clock::now();
      try {
        if (std::string(name) == "t.exr") write_texture_exr(path, t);
        else write_texture_png(path, t, TextureContainer::Atlas);
        ADD_FAILURE() << name << " written despite a full disk at " << limit << " bytes";
      } catch (const IOError& e) {
        EXPECT_NE(std::string(e.what()).find("No space left"), std::string::npos) << e.what();
      }
      EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 10.0);
      EXPECT_FALSE(std::filesystem::exists(path));
    }
  }
  set_write_fault_for_testing(-1);
  EXPECT_TRUE(std::filesystem::is_empty(dir));  // no temporaries
  // With room, the same writes succeed and replace what was there.
  const std::string exr = (dir / "t.exr").string();
  write_texture_exr(exr, t);
  write_texture_exr(exr, t);
  EXPECT_EQ(read_texture(exr).size() >= size_t(t.level_count), true);
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir), std::filesystem::directory_iterator()), 1);
  std::filesystem::remove_all(dir);
}

TEST(WriteFile, UnwritableDirectoryIsAnIOError) {
  const std::vector<unsigned char> bytes(10, 1);
  EXPECT_THROW(write_file("/nonexistent-dir/x.bin", bytes.data(), bytes.size()), IOError);
}

// Item 5: the callback runs outside any lock the workers need, never two at once, and the next
// call waits at least as long as the last one took: a slow callback costs about its share.
TEST(ProgressReporting, SlowCallbackDoesNotStallTheWorkers) {
  std::atomic<int> inside{0}, overlap{0}, calls{0};
  std::vector<double> seen;
  ProgressFn fn = [&](double f) {
    if (inside.fetch_add(1) != 0) overlap.store(1);
    seen.push_back(f);
    ++calls;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    inside.fetch_sub(1);
    return true;
  };
  Progress progress(&fn);
  const auto start = std::chrono::steady_clock::now();
  // 400 chunks of 2 ms of work on 2 threads: 0.4 s of work.
  parallel_for(400, 1, 2, [](size_t, size_t) { std::this_thread::sleep_for(std::chrono::milliseconds(2)); },
               &progress);
  progress.finish();
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_EQ(overlap.load(), 0);
  EXPECT_LT(seconds, 1.5);  // before: every worker waited on the lock for each 50 ms call (~10 s)
  EXPECT_LE(calls.load(), 20);
  ASSERT_FALSE(seen.empty());
  EXPECT_EQ(seen.back(), 1.0);
  EXPECT_TRUE(std::is_sorted(seen.begin(), seen.end()));
}

// Item 9: the answer of the final call (1.0) counts.
TEST(ProgressReporting, FinalCallCanCancel) {
  ProgressFn no = [](double f) { return f < 1.0; };
  Progress p(&no);
  parallel_for(10, 1, 1, [](size_t, size_t) {}, &p);
  EXPECT_THROW(p.finish(), Cancelled);
  ProgressFn raise = [](double f) -> bool {
    if (f == 1.0) throw std::out_of_range("at the end");
    return true;
  };
  Progress q(&raise);
  EXPECT_THROW(q.finish(), std::out_of_range);
  MeshData d = grid(2, false);
  Mesh mesh = build_mesh(d.input());
  const Image image = affine_image(8, 8);
  SampleOptions o;
  o.policy = Policy::Fixed;
  o.fixed_r = 2;
  o.progress = no;
  EXPECT_THROW(sample(mesh, &image, 1, o), Cancelled);
  TextureOptions to;
  to.progress = no;
  EXPECT_THROW(pack_texture(mesh, level_colors(mesh, 2), to), Cancelled);
}

// Item 3: colors that do not fit the mesh are refused by every function taking both.
TEST(CheckColors, ColorsOfAnotherTopologyAreRefused) {
  // Same vertex, face and edge counts; the other diagonal in every square.
  MeshData a = grid(2, false), b = grid(2, false);
  // Build b explicitly: for a 2x2 grid, squares (x, y) with vertices a..d; grid() alternates the
  // diagonal by parity, so flipping the parity flips every diagonal.
  b.corners.clear();
  b.uvs.clear();
  for (int y = 0; y < 2; ++y)
    for (int x = 0; x < 2; ++x) {
      const uint32_t va = y * 3 + x, vb = va + 1, vc = va + 4, vd = va + 3;
      const bool odd = (x + y) % 2;  // grid(): odd squares split a-c, even b-d; here the other way
      const std::vector<uint32_t> tri = odd ? std::vector<uint32_t>{va, vb, vd, vb, vc, vd}
                                            : std::vector<uint32_t>{va, vb, vc, va, vc, vd};
      for (uint32_t v : tri) {
        b.corners.push_back(v);
        b.uvs.push_back(b.positions[3 * v]);
        b.uvs.push_back(b.positions[3 * v + 1]);
      }
    }
  Mesh ma = build_mesh(a.input()), mb = build_mesh(b.input());
  ASSERT_EQ(ma.face_count(), mb.face_count());
  ASSERT_EQ(ma.edge_count(), mb.edge_count());
  ASSERT_NE(ma.edge_vertices, mb.edge_vertices);
  EXPECT_FALSE(same_topology(ma, mb));
  EXPECT_TRUE(same_topology(ma, build_mesh(a.input())));

  // Levels that differ per face make the edge levels differ between the two meshes.
  std::vector<uint8_t> levels(mb.face_count());
  for (size_t f = 0; f < levels.size(); ++f) levels[f] = uint8_t(f % 4);
  MeshColors cb = allocate_colors(mb, levels.data(), size_t(1) << 30);
  EXPECT_NO_THROW(check_colors(mb, cb));
  EXPECT_THROW(check_colors(ma, cb), Error);
  const Image image = affine_image(8, 8);
  EXPECT_THROW(texture_error(ma, &image, 1, cb), Error);
  EXPECT_THROW(mip_level(ma, cb, 1), Error);
  EXPECT_THROW(pack_texture(ma, cb, TextureOptions{}), Error);
  const uint32_t face = 0;
  const float xy[2] = {0.25f, 0.25f};
  float out[4];
  EXPECT_THROW(evaluate(ma, cb, &face, xy, 1, Filter::Linear, out), Error);

  // Tampered structure of the right mesh: refused too.
  MeshColors bad = cb;
  bad.face_r[0] = 9;
  EXPECT_THROW(check_colors(mb, bad), Error);
  bad = cb;
  bad.edge_first.back() += 1;
  EXPECT_THROW(check_colors(mb, bad), Error);
  bad = cb;
  bad.colors.pop_back();
  EXPECT_THROW(check_colors(mb, bad), Error);
}

// Item 8: weights of faces past float range are scaled by a power of two (ratios unchanged).
TEST(Quadrature, HugeSurfaceAreasGiveTheSameColors) {
  MeshData d = grid(2, false);
  const Image image = affine_image(16, 16);
  SampleOptions o;
  o.policy = Policy::Fixed;
  o.fixed_r = 2;
  o.weighting = Weighting::Surface;
  for (Method m : {Method::Area, Method::Fit}) {
    o.method = m;
    const MeshColors want = sample(build_mesh(d.input()), &image, 1, o);
    MeshData big = d;
    for (float& p : big.positions) p *= 1e25f;
    const MeshColors got = sample(build_mesh(big.input()), &image, 1, o);
    ASSERT_EQ(got.colors.size(), want.colors.size());
    for (size_t k = 0; k < got.colors.size(); ++k) EXPECT_NEAR(got.colors[k], want.colors[k], 2e-5) << k;
  }
}

// Item 14: a convex polygon whose fan from corner 0 would make a zero-area triangle.
TEST(Triangulation, CollinearCornersMakeNoZeroAreaTriangle) {
  MeshData d;
  const float pts[5][2] = {{0, 0}, {1, 0}, {2, 0}, {2, 1}, {0, 1}};
  for (auto& p : pts) {
    d.positions.insert(d.positions.end(), {p[0], p[1], 0.0f});
  }
  d.sizes = {5};
  for (uint32_t k = 0; k < 5; ++k) {
    d.corners.push_back(k);
    d.uvs.push_back(pts[k][0] * 0.25f);
    d.uvs.push_back(pts[k][1] * 0.25f);
  }
  const Mesh m = build_mesh(d.input());  // used to throw "zero area"
  EXPECT_EQ(m.face_count(), 3u);
  EXPECT_EQ(m.degenerate_faces, 0u);
  double total = 0;
  for (size_t f = 0; f < m.face_count(); ++f) {
    const float *a = m.position(m.vertex(f, 0)), *b = m.position(m.vertex(f, 1)), *c = m.position(m.vertex(f, 2));
    const double area = 0.5 * ((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]));
    EXPECT_GT(area, 0.1);
    total += area;
  }
  EXPECT_NEAR(total, 2.0, 1e-9);
}

// Item 1 (core side): build_mesh keeps copies, so the caller's arrays may change afterwards.
TEST(MeshInputCopy, LaterChangesToTheInputDoNotReachTheMesh) {
  MeshData d = grid(3, false);
  const Mesh m = build_mesh(d.input());
  const Image image = affine_image(8, 8);
  SampleOptions o;
  o.policy = Policy::Fixed;
  o.fixed_r = 2;
  const MeshColors want = sample(m, &image, 1, o);
  std::fill(d.corners.begin(), d.corners.end(), 1000000000u);
  std::fill(d.positions.begin(), d.positions.end(), NAN);
  const MeshColors got = sample(m, &image, 1, o);
  EXPECT_EQ(got.colors, want.colors);
  const Mesh copy = m;  // copies share the storage
  EXPECT_EQ(copy.positions, m.positions);
}

// Items 6, 7 (cost): the texel walk visits per row only the span the face crosses, so slivers
// along a diagonal cost their rows and texels, not their bounding box; it visits exactly the
// centres a walk over the whole box with the same test visits, in the same order.
TEST(TexelWalk, SpanWalkVisitsWhatTheBoxWalkVisits) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(-0.3f, 1.3f);
  const Image image = affine_image(37, 23);
  for (int trial = 0; trial < 300; ++trial) {
    const bool quad = trial % 3 == 0;
    MeshData d;
    const int n = quad ? 4 : 3;
    for (int k = 0; k < n; ++k) d.positions.insert(d.positions.end(), {float(k == 1 || k == 2), float(k >= 2), 0.0f});
    if (!quad) d.positions[7] = 1.0f;
    d.sizes = {uint32_t(n)};
    for (int k = 0; k < n; ++k) {
      d.corners.push_back(uint32_t(k));
      d.uvs.push_back(u(rng));
      d.uvs.push_back(trial % 7 == 0 ? d.uvs.back() * 0.999f + 0.0005f : u(rng));  // some slivers
    }
    MeshInput in = d.input();
    in.allow_degenerate = true;
    Mesh mesh;
    try {
      mesh = build_mesh(in);
    } catch (const Error&) {
      continue;
    }
    std::vector<std::array<double, 4>> walked, boxed;
    for_each_covered_texel(mesh, 0, image, [&](int tx, int ty, double x, double y) { walked.push_back({double(tx), double(ty), x, y}); });
    // The box walk with the same test (triangles (0,1,2) and, for quads, (0,2,3) minus its first edge).
    glm::dvec2 c[4];
    for (int k = 0; k < n; ++k) {
      const float* t = mesh.uv(mesh.corner(0, k));
      c[k] = glm::dvec2(double(t[0]) * image.width, (1.0 - double(t[1])) * image.height);
    }
    auto cross = [](glm::dvec2 a, glm::dvec2 b) { return a.x * b.y - a.y * b.x; };
    auto box = [&](glm::dvec2 a, glm::dvec2 b, glm::dvec2 e, bool skip) {
      const double den = cross(b - a, e - a);
      if (den == 0) return;
      for (double py = std::ceil(std::min({a.y, b.y, e.y}) - 0.5); py <= std::floor(std::max({a.y, b.y, e.y}) - 0.5); ++py)
        for (double px = std::ceil(std::min({a.x, b.x, e.x}) - 0.5); px <= std::floor(std::max({a.x, b.x, e.x}) - 0.5); ++px) {
          const glm::dvec2 p(px + 0.5, py + 0.5);
          const double b1 = cross(p - a, e - a) / den, b2 = cross(b - a, p - a) / den;
          if (b1 < 0 || b2 < 0 || b1 + b2 > 1 || (skip && b2 == 0)) continue;
          boxed.push_back({double(wrap_texel(int64_t(px), image.width, image.wrap_u)),
                           double(wrap_texel(int64_t(py), image.height, image.wrap_v)), 0, 0});
        }
    };
    box(c[0], c[1], c[2], false);
    if (quad) box(c[0], c[2], c[3], true);
    ASSERT_EQ(walked.size(), boxed.size()) << trial;
    for (size_t k = 0; k < walked.size(); ++k) {
      EXPECT_EQ(walked[k][0], boxed[k][0]);
      EXPECT_EQ(walked[k][1], boxed[k][1]);
    }
  }
  // A sliver along the diagonal of a 6144^2 texel box covers a few thousand centres.
  MeshData d;
  d.positions = {0, 0, 0, 1, 1, 0, 1, 1.001f, 0};
  d.sizes = {3};
  d.corners = {0, 1, 2};
  d.uvs = {0, 0, 1, 1, 1, 1.0001f};
  std::vector<float> px(8192 * 8192 / 64 * 4, 0.5f);
  const Image big = make_image(px.data(), 1024, 1024, 4, 0, ColorSpace::Linear, Wrap::Repeat);
  MeshInput in = d.input();
  in.allow_degenerate = true;
  for (float& t : d.uvs) t *= 6.0f;  // 6 repeats of 1024: a box of 6144^2, walked exactly
  in = d.input();
  in.allow_degenerate = true;
  const Mesh sliver = build_mesh(in);
  size_t visited = 0;
  const auto start = std::chrono::steady_clock::now();
  EXPECT_EQ(for_each_covered_texel(sliver, 0, big, [&](int, int, double, double) { ++visited; }, uint64_t(1) << 26), 1u);
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 0.2);
  EXPECT_LT(visited, 20000u);
}
