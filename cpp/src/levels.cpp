// Resolution policies (SPEC 4): fixed, density (from the source texel density of each face),
// error target ("rmse:X": the fewest samples whose estimated texture-space RMSE of the mesh is at
// most X) and auto (the default: the error target under a budget of samples per covered source
// texel, faces of few texels at their density level; issue 13 measured density at 4.3-5.1
// samples per texel, auto at 1.25 (spot) and 0.98 (blub) with RMSE within 2% of density's,
// bench/allocation.py, and >= 40 dB in Cycles on every case of tests/blender/test_real_models.py).
//
// The error target estimates each face at every r from one read of its texels (face_curve: the
// area sampler imitated on them, coarser shared edges and seams included) instead of sampling the
// face at every r, and allocates levels mesh-wide (Allocation: Lagrangian price per sample,
// Shoham & Gersho 1988; coordinate descent over neighbours, Besag 1986).
#include <algorithm>
#include <cmath>
#include <string>

#include "error_measure.h"
#include "normal_map.h"
#include "raster.h"
#include "sampling.h"
#include "texel_fetch.h"

namespace meshcolors {

namespace {

int density_level(const Mesh& mesh, size_t f, const Image& image, const SampleOptions& o) {
  const double texels = face_texel_extent(mesh, f, image) * o.density_scale;
  if (!(texels > 1)) return 0;
  const int r = int(std::ceil(std::log2(std::min(texels, 1e9)) - 1e-9));
  return std::clamp(r, 0, o.max_r);
}

// Texel centres the error-target estimate reads per face at most: larger footprints are measured
// on a regular subsample (for_each_covered_texel), so the cost per face is bounded.
constexpr uint64_t kEstimateTexels = uint64_t(1) << 18;

// Coarser edges measured per level of a face (FaceCurve::extra).
constexpr int kEdgeLevels = 2;

// Measured squared error over estimated, on the area result: texture_error / target at targets
// 1.25, 1.5, 2, 3, 5 came out 0.93, 1.07, 1.10, 1.14, 1.16 on spot and (1, 1.25, 1.5, 2, 3)
// 1.00, 1.04, 1.19, 1.12, 1.12 on blub with 1.0 here (bench/allocation.py): the estimate is
// about 7% optimistic in RMSE, 1.15 in squared error. Fitted on the two models the bench reports.
constexpr double kCalibration = 1.15;

// A face covering fewer texel centres than this is judged on a regular grid of points between
// them instead (kJudgedGrid), and its budget under Auto counts this many texels. At the texel
// centres alone, what the render shows between them (the interpolated texture, a step at a Clip
// border) goes unseen: clip_cubic (tests/blender/test_real_models.py, faces of 2-32 texels)
// rendered 40.5 / 33.8 dB in Cycles under that estimate (texel-centre PSNR 30.5) against 50.5 /
// 51.0 at density (texel-centre PSNR 31.7); mapping_texture 51.3 / 38.3 against 67.1 / 43.6.
// Holding such faces at their density level instead passed every case from 24 texels up, but
// stored density's 7.7 samples per texel on a mesh of small faces (1M triangles on 4096^2); it
// is kept where density_scale > 1 asks for it (choose_levels_with_progress).
constexpr double kJudgedTexels = 32;
// Points per side of the grid a small face is judged on (kJudgedGrid^2 points, area-uniform).
constexpr int kJudgedGrid = 6;

// Texels per lattice cell the estimate reads at most on coarse levels (face_curve).
constexpr size_t kTexelsPerCell = 16;

// Bisection steps on log2 lambda: 18 over [-30, 40] without the sweeps, then 8 over +-4 with them
// (a final step of 8 / 2^8 = 0.03 in log2, a 2% step in price).
constexpr int kBisections = 18;
constexpr int kRefinements = 8;

// What the allocation knows of one face: its estimated squared error (sum over the face's texels
// and RGB channels, 8-bit sRGB scale, each texel weighted by the texels it stands for) at every
// level r <= hi with every edge at r, plus what coarsening one edge k to level e < r adds, measured
// for e = r - 1 and r - 2 (edge_extra[(r * kEdgeLevels + r - e - 1) * size + k]) on the levels
// r <= measured, and the covered texels. Levels above `measured` were not measured: the face was
// already represented there (face_curve's early stop), so they repeat level `measured`.
struct FaceCurve {
  int hi = 0;
  int measured = 0;
  bool unknown = false;  // texels covered but none visited: kept at the density level
  double texels = 0;
  std::vector<double> error;       // hi + 1
  std::vector<double> edge_extra;  // (measured + 1) x kEdgeLevels x size
  // Edges more than kEdgeLevels below the face are not measured (each costs a pass over the
  // texels along the edge): their cost is extrapolated, doubling per level (a blend over twice
  // the span; pessimistic for steps, about right for smooth content).
  double extra(int r, int e, uint32_t k, uint32_t size) const {
    r = std::min(r, measured);
    if (e >= r) return 0.0;
    const int m = std::max(e, r - kEdgeLevels);
    // x 2^(m - e) as a product (exact, as ldexp; ldexp is a libm call: 4% of auto on a 100k-face grid).
    return edge_extra[(size_t(r) * kEdgeLevels + (r - m - 1)) * size + k] * double(uint32_t(1) << (m - e));
  }
};

// The linear interpolation weights of face coordinates (x, y) on the lattice at S segments: the
// cell's corner slots and their weights (evaluate_lattice's cells). Returns the count (3 or 4).
int cell_weights(uint32_t size, uint32_t S, double x, double y, uint32_t ci[4], uint32_t cj[4], float w[4]) {
  x = std::clamp(x, 0.0, 1.0), y = std::clamp(y, 0.0, 1.0);
  if (size == 3) {
    if (x + y > 1) {
      const double s = x + y;
      x /= s, y /= s;
    }
    const double X = x * S, Y = y * S;
    const int64_t i = std::clamp<int64_t>(int64_t(X), 0, int64_t(S) - 1);
    const int64_t j = std::clamp<int64_t>(int64_t(Y), 0, int64_t(S) - 1 - i);
    const double fx = X - double(i), fy = Y - double(j);
    if (i + j == int64_t(S) - 1 || fx + fy <= 1) {
      ci[0] = uint32_t(i), cj[0] = uint32_t(j), w[0] = float(std::max(0.0, 1 - fx - fy));
      ci[1] = uint32_t(i + 1), cj[1] = uint32_t(j), w[1] = float(std::max(0.0, fx));
      ci[2] = uint32_t(i), cj[2] = uint32_t(j + 1), w[2] = float(std::max(0.0, fy));
    } else {
      ci[0] = uint32_t(i + 1), cj[0] = uint32_t(j + 1), w[0] = float(std::max(0.0, fx + fy - 1));
      ci[1] = uint32_t(i), cj[1] = uint32_t(j + 1), w[1] = float(std::max(0.0, 1 - fx));
      ci[2] = uint32_t(i + 1), cj[2] = uint32_t(j), w[2] = float(std::max(0.0, 1 - fy));
    }
    return 3;
  }
  const double X = x * S, Y = y * S;
  const int64_t i = std::clamp<int64_t>(int64_t(X), 0, int64_t(S) - 1);
  const int64_t j = std::clamp<int64_t>(int64_t(Y), 0, int64_t(S) - 1);
  const float fx = float(X - double(i)), fy = float(Y - double(j));
  ci[0] = uint32_t(i), cj[0] = uint32_t(j), w[0] = (1 - fx) * (1 - fy);
  ci[1] = uint32_t(i + 1), cj[1] = uint32_t(j), w[1] = fx * (1 - fy);
  ci[2] = uint32_t(i + 1), cj[2] = uint32_t(j + 1), w[2] = fx * fy;
  ci[3] = uint32_t(i), cj[3] = uint32_t(j + 1), w[3] = (1 - fx) * fy;
  return 4;
}

// Lattice coordinates of position `pos` along face edge k (boundary_position's inverse).
void edge_lattice_ij(uint32_t size, uint32_t S, uint32_t k, uint32_t pos, uint32_t* i, uint32_t* j) {
  if (size == 3) {
    const uint32_t c[3][2] = {{pos, 0}, {S - pos, pos}, {0, S - pos}};
    *i = c[k][0], *j = c[k][1];
  } else {
    const uint32_t c[4][2] = {{pos, 0}, {S, pos}, {S - pos, S}, {0, S - pos}};
    *i = c[k][0], *j = c[k][1];
  }
}

// Face coordinates of the point at fraction t from corner k to corner k + 1 (edge_lattice_ij at S = 1).
void edge_face_point(uint32_t size, uint32_t k, float t, float* x, float* y) {
  if (size == 3) {
    const float c[3][2] = {{t, 0}, {1 - t, t}, {0, 1 - t}};
    *x = c[k][0], *y = c[k][1];
  } else {
    const float c[4][2] = {{t, 0}, {1, t}, {1 - t, 1}, {0, 1 - t}};
    *x = c[k][0], *y = c[k][1];
  }
}

uint64_t edge_slot(uint32_t size, uint32_t S, uint32_t k, uint32_t pos) {
  uint32_t i, j;
  edge_lattice_ij(size, S, k, pos, &i, &j);
  return slot_index(size, S, i, j);
}

// Working memory of face_curve, reused from face to face by one worker (a fresh vector per face
// and level cost about a tenth of the estimate on spot).
struct CurveScratch {
  // A texel's cell at the current level: slots, weights, the interpolated value and its error.
  struct Cell {
    uint32_t t;
    int m;
    uint32_t s[4];
    float w[4];
    float value[4];
    float error;
  };
  // A slot strictly inside face edge k (255: none) and its position along the edge.
  struct SlotEdge {
    uint8_t edge;
    uint32_t pos;
  };
  // The face's seam edges: the other face and its edge, and whether it runs the same way.
  struct SeamSide {
    uint32_t k, g, kg;
    bool same;
  };
  std::vector<float> pos, lin, srgb;
  std::vector<Cell> cells;
  std::vector<float> val, num, den, share;
  std::vector<uint8_t> used;
  std::vector<SlotEdge> slot_edge;
  std::vector<SeamSide> seams;
  std::vector<uint32_t> edge_cells[4];  // cells with a weighted corner strictly inside edge k
};

// Squared error per covered texel (8-bit scale, summed over RGB) below which a level always
// represents its face: the levels above it are not measured but repeat it (FaceCurve::measured).
// 0.03 is an RMSE of 0.1 code values. Flat faces (spot: 64% of its faces, estimated at exactly 0
// from r = 0) stop after one level.
constexpr double kRepresented = 0.03;

// Fraction of the target's squared error per texel below which a level represents its face
// under an error target (represented_error).
constexpr double kRepresentedShare = 0.25;

// The squared error per covered texel (the estimate's scale) at which face_curve stops measuring
// higher levels for options `o`: kRepresentedShare of what the target allows per texel, at least
// kRepresented. Stopping there repeats an error no finer level would lower by more than that
// (the curve stays an over-estimate, so the target still holds; what it costs is samples a finer
// level would have saved elsewhere).
double represented_error(const SampleOptions& o) {
  return std::max(kRepresented, kRepresentedShare * o.target_rmse * o.target_rmse * 3.0 / kCalibration);
}

// The estimate of one face (goal: the area sampler's texture-space error without sampling the
// face at every r). The face's covered texels are read once (value, sRGB value, face
// coordinates); then for each r the area sampler is imitated on them: point taps at the lattice
// points, plus the hat average over the texels of what the taps' interpolation misses (area's one
// Jacobi step, with the texel centres as quadrature), and the error of the interpolation of those
// values at every texel. A coarser shared edge at level e (the layout gives an edge the lowest
// level of its faces) replaces the edge's slots by the linear blend of the slots at the coarse
// positions; what that adds is measured per edge, on the texels of the cells touching it. Levels
// are measured upwards and stop at the first whose error is below `represented` per texel.
FaceCurve face_curve(const Mesh& mesh, size_t f, const Image* images, int hi, double represented, CurveScratch& sc) {
  const Image& image = images[mesh.face_image[f]];
  FaceCurve out;
  out.hi = hi;
  const uint32_t size = mesh.face_size(f);
  // A tangent normal map is estimated on what the samplers store and texture_error measures: every
  // texel and tap decoded with the face's tangent frame at its position, errors on the code scale.
  const bool normal_map = image.normal_map == NormalMap::Tangent;
  const FaceTangentFrame tangents = normal_map ? face_tangent_frame(mesh, f) : FaceTangentFrame{};
  std::vector<float>& pos = sc.pos;
  std::vector<float>& lin = sc.lin;
  std::vector<float>& srgb = sc.srgb;
  pos.clear(), lin.clear(), srgb.clear();
  // One point of the estimate: its face coordinates, its value (decoded for a normal map) and the
  // value on the error's scale.
  auto add_point = [&](float x, float y, float* t) {
    if (normal_map) decode_tangent_normal(tangents, x, y, t);
    pos.push_back(x), pos.push_back(y);
    for (int c = 0; c < 4; ++c) lin.push_back(t[c]);
    // The same table as the estimate's values, so flat content estimates exactly 0.
    const float a = t[3];
    if (normal_map) {
      float code[3];
      to_code8(t, code);
      for (int c = 0; c < 3; ++c) srgb.push_back(code[c]);
    } else {
      for (int c = 0; c < 3; ++c) srgb.push_back(srgb8_fast(std::clamp(a > 1e-6f ? t[c] / a : 0.0f, 0.0f, 1.0f)));
    }
  };
  const uint64_t stride = for_each_covered_texel(mesh, f, image, [&](int tx, int ty, double x, double y) {
    const float* p = &image.texels[(size_t(ty) * image.width + tx) * 4];
    float t[4] = {p[0], p[1], p[2], p[3]};
    add_point(float(x), float(y), t);
  }, kEstimateTexels, kEstimateTexels);
  auto texel_error = [normal_map](const float* source, const float* rgba) {
    return normal_map ? code_error(source, rgba) : srgb_error(source, rgba);
  };
  size_t n = pos.size() / 2;
  double w = double(stride) * double(stride);
  out.texels = w * double(n);
  glm::vec2 c[4];
  const TexelFrame frame = face_texel_corners(mesh, f, image, c);
  // A face of few texel centres is judged between them (kJudgedTexels): the filtered texture
  // (wrap, clip, interpolation as the samplers read it) at an area-uniform grid of points, each
  // standing for an equal share of the face's texels. `quadrature` counts the points that stand
  // for the area integral below.
  double quadrature = out.texels;
  if (n > 0 && out.texels < kJudgedTexels) {
    pos.clear(), lin.clear(), srgb.clear();
    auto judge = [&](float x, float y) {
      float t[4];
      const glm::vec2 q = face_point(c, size, x, y);
      fetch_bilinear(image, frame, q.x, q.y, t);
      add_point(x, y, t);
    };
    constexpr float N = float(kJudgedGrid);
    for (int j = 0; j < kJudgedGrid; ++j)
      for (int i = 0; i < kJudgedGrid; ++i) {
        if (size == 4) {
          judge((float(i) + 0.5f) / N, (float(j) + 0.5f) / N);
          continue;
        }
        // The centroids of the triangle's N^2 sub-triangles (N(N+1)/2 up, N(N-1)/2 down).
        if (i + j < kJudgedGrid) judge((float(i) + 1.0f / 3) / N, (float(j) + 1.0f / 3) / N);
        if (i + j < kJudgedGrid - 1) judge((float(i) + 2.0f / 3) / N, (float(j) + 2.0f / 3) / N);
      }
    n = pos.size() / 2;
    w = out.texels / double(n);
    quadrature = double(n);
  }
  // Past about two lattice cells per covered texel (or judged point) the reconstruction gains
  // nothing the estimate could see, and each level costs 4x the previous one.
  if (out.texels > 0) hi = std::min(hi, int(std::ceil(0.5 * std::log2(2.0 * std::max(out.texels, quadrature)))) + 1);
  out.hi = hi;
  out.error.assign(hi + 1, 0.0);
  if (n == 0) {
    // No texel centre inside (a sliver, e.g. Solidify's rims): nothing says it is flat, and at
    // r = 0 it would hold its neighbours' shared edges down (array_solidify under auto rendered
    // 36.2 / 30.8 dB, with this 52.3 / 54.7), so it keeps its density level.
    out.unknown = true;
    out.measured = 0;
    out.edge_extra.assign(size_t(kEdgeLevels) * size, 0.0);
    return out;
  }
  auto tap = [&](uint32_t i, uint32_t j, uint32_t S, float* dst) {
    const float x = float(i) / float(S), y = float(j) / float(S);
    const glm::vec2 q = face_point(c, size, x, y);
    fetch_bilinear(image, frame, q.x, q.y, dst);
    if (normal_map) decode_tangent_normal(tangents, x, y, dst);
  };
  std::vector<CurveScratch::Cell>& cells = sc.cells;
  std::vector<float>& val = sc.val;
  std::vector<float>& num = sc.num;
  std::vector<float>& den = sc.den;
  std::vector<float>& share = sc.share;
  std::vector<uint8_t>& used = sc.used;
  std::vector<CurveScratch::SlotEdge>& slot_edge = sc.slot_edge;
  std::vector<CurveScratch::SeamSide>& seams = sc.seams;
  seams.clear();
  for (uint32_t k = 0; k < size; ++k) {
    const uint32_t e = mesh.face_edges[mesh.face_first[f] + k];
    for (uint32_t s = mesh.edge_side_first[e]; s < mesh.edge_side_first[e + 1]; ++s) {
      const uint32_t g = mesh.edge_sides[s] / 4, kg = mesh.edge_sides[s] % 4;
      if (g == f) continue;
      const uint32_t sg = mesh.face_size(g);
      const bool same = mesh.vertex(g, kg) == mesh.vertex(f, k);
      const float* f0 = mesh.uv(mesh.corner(f, k));
      const float* f1 = mesh.uv(mesh.corner(f, (k + 1) % size));
      const float* g0 = mesh.uv(mesh.corner(g, same ? kg : (kg + 1) % sg));
      const float* g1 = mesh.uv(mesh.corner(g, same ? (kg + 1) % sg : kg));
      const bool seam = mesh.face_image[g] != mesh.face_image[f] || f0[0] != g0[0] || f0[1] != g0[1] ||
                        f1[0] != g1[0] || f1[1] != g1[1];
      if (seam) seams.push_back({k, g, kg, same});
    }
  }
  std::vector<double> edge_extra(size_t(hi + 1) * kEdgeLevels * size, 0.0);
  int r = 0;
  for (; r <= hi; ++r) {
    const uint32_t S = level_segments(r);
    const uint64_t slots = slot_count(size, S);
    // Coarse levels read every step-th texel (raster order, so a regular subsample) to keep about
    // kTexelsPerCell per lattice cell: averages over a cell need no more, and the cost per level
    // stays near min(texels, 16 x cells) instead of texels x levels.
    const size_t step = std::max<size_t>(1, n / (kTexelsPerCell * size_t(S) * S));
    const double wr = w * double(step);
    val.assign(4 * slots, 0.0f);
    share.assign(slots, 1.0f);  // this face's share of the residual average at each slot
    num.assign(4 * slots, 0.0f);
    den.assign(slots, 0.0f);
    used.assign(slots, 0);
    slot_edge.resize(slots);
    // Pass 1: each texel's cell (kept for the passes below), then point taps at the slots used.
    cells.clear();
    for (size_t t = 0; t < n; t += step) {
      CurveScratch::Cell cell;
      uint32_t ci[4], cj[4];
      cell.t = uint32_t(t);
      cell.m = cell_weights(size, S, pos[2 * t], pos[2 * t + 1], ci, cj, cell.w);
      for (int k = 0; k < cell.m; ++k) {
        const uint32_t s = uint32_t(slot_index(size, S, ci[k], cj[k]));
        cell.s[k] = s;
        if (!used[s]) {
          used[s] = 1;
          // Edge k of a slot strictly inside a face edge (corners never move with an edge's level).
          uint32_t edge, p = 0;
          slot_edge[s].edge = uint8_t(boundary_position(size, S, ci[k], cj[k], &edge, &p) && p != 0 ? edge : 255);
          slot_edge[s].pos = p;
          tap(ci[k], cj[k], S, &val[4 * s]);
        }
      }
      cells.push_back(cell);
    }
    // Edge slots no texel's cell uses are still needed as the ends of coarse-edge blends.
    for (uint32_t k = 0; k < size && r > 0; ++k)
      for (uint32_t p = 0; p <= S; ++p) {
        uint32_t i, j;
        edge_lattice_ij(size, S, k, p, &i, &j);
        const uint64_t slot = slot_index(size, S, i, j);
        if (used[slot]) continue;
        used[slot] = 1;
        tap(i, j, S, &val[4 * slot]);
      }
    // Seams: a sample on an edge whose other face maps it elsewhere in UV holds the average of
    // the taps there and here (sample_point), so the estimate averages in the other side's tap.
    for (const CurveScratch::SeamSide& side : seams) {
      const Image& other = images[mesh.face_image[side.g]];
      const uint32_t sg = mesh.face_size(side.g);
      const float* a = mesh.uv(mesh.corner(side.g, side.kg));
      const float* b = mesh.uv(mesh.corner(side.g, (side.kg + 1) % sg));
      const bool decode = other.normal_map == NormalMap::Tangent;
      const FaceTangentFrame other_frame = decode ? face_tangent_frame(mesh, side.g) : FaceTangentFrame{};
      for (uint32_t p = 0; p <= S; ++p) {
        const double t = double(side.same ? p : S - p) / double(S);
        const double u = a[0] + t * (b[0] - a[0]), vv = a[1] + t * (b[1] - a[1]);
        const TexelFrame fr = texel_frame(other, u, vv);
        float lx, ly, v[4];
        fr.local(other, u, vv, &lx, &ly);
        fetch_bilinear(other, fr, lx, ly, v);
        if (decode) {  // decoded in the other face's frame
          float gx, gy;
          edge_face_point(sg, side.kg, float(t), &gx, &gy);
          decode_tangent_normal(other_frame, gx, gy, v);
        }
        const uint64_t slot = edge_slot(size, S, side.k, p);
        float* dst = &val[4 * slot];
        for (int ch = 0; ch < 4; ++ch) dst[ch] = 0.5f * (dst[ch] + v[ch]);
        share[slot] = 0.5f;
      }
    }
    // Pass 2: area's residual (what the taps' interpolation misses) averaged into the slots.
    for (const CurveScratch::Cell& cell : cells) {
      float interp[4] = {0, 0, 0, 0};
      for (int k = 0; k < cell.m; ++k)
        for (int ch = 0; ch < 4; ++ch) interp[ch] += cell.w[k] * val[4 * cell.s[k] + ch];
      for (int k = 0; k < cell.m; ++k) {
        for (int ch = 0; ch < 4; ++ch) num[4 * cell.s[k] + ch] += cell.w[k] * (lin[4 * cell.t + ch] - interp[ch]);
        den[cell.s[k]] += cell.w[k];
      }
    }
    // Texel centres stand for the area integral only while a hat holds several of them: on a
    // lattice finer than the texels they would pull each slot onto the nearest texel, which the
    // area sampler (integrating the bilinear texture) does not. Measured on spot at uniform
    // r = 5 (about 6 cells per texel): 0.67 estimated without this, 1.09 measured.
    const float coverage = float(std::min(1.0, quadrature / (double(S) * S)));
    for (uint64_t s = 0; s < slots; ++s)
      if (den[s] > 0)
        for (int ch = 0; ch < 4; ++ch)
          val[4 * s + ch] = std::clamp(val[4 * s + ch] + coverage * share[s] * num[4 * s + ch] / den[s], 0.0f, 1.0f);
    // Pass 3: the error at every texel; the cells with a weighted corner inside edge k are listed
    // for what follows.
    double sum = 0;
    for (uint32_t k = 0; k < size; ++k) sc.edge_cells[k].clear();
    for (size_t ic = 0; ic < cells.size(); ++ic) {
      CurveScratch::Cell& cell = cells[ic];
      float e[4] = {0, 0, 0, 0};
      unsigned touch = 0;
      for (int k = 0; k < cell.m; ++k) {
        for (int ch = 0; ch < 4; ++ch) e[ch] += cell.w[k] * val[4 * cell.s[k] + ch];
        const uint8_t edge = slot_edge[cell.s[k]].edge;
        if (edge != 255 && cell.w[k] > 0) touch |= 1u << edge;
      }
      for (int ch = 0; ch < 4; ++ch) cell.value[ch] = e[ch];
      cell.error = float(texel_error(&srgb[3 * cell.t], e));
      sum += cell.error;
      for (uint32_t k = 0; touch && k < size; ++k)
        if (touch >> k & 1) sc.edge_cells[k].push_back(uint32_t(ic));
    }
    out.error[r] = wr * sum;
    // Edge k at level e < r: its slots strictly between the coarse positions (multiples of
    // q = 2^(r - e)) become blends of the slots at them. Only texels of cells touching k change
    // (a corner of zero weight changes nothing, so only weighted corners are visited).
    for (uint32_t k = 0; k < size && r > 0; ++k)
      for (int el = std::max(0, r - kEdgeLevels); el < r; ++el) {
        const uint32_t q = 1u << (r - el);
        double extra = 0;
        for (const uint32_t ic : sc.edge_cells[k]) {
          const CurveScratch::Cell& cell = cells[ic];
          float a[4] = {cell.value[0], cell.value[1], cell.value[2], cell.value[3]};
          bool moved = false;
          for (int kk = 0; kk < cell.m; ++kk) {
            const CurveScratch::SlotEdge se = slot_edge[cell.s[kk]];
            if (se.edge != k || se.pos % q == 0 || !(cell.w[kk] > 0)) continue;
            const uint32_t p = se.pos, lo = p / q * q;
            const float tt = float(p - lo) / float(q);
            const float* v0 = &val[4 * edge_slot(size, S, k, lo)];
            const float* v1 = &val[4 * edge_slot(size, S, k, lo + q)];
            const float* v = &val[4 * cell.s[kk]];
            for (int ch = 0; ch < 4; ++ch) a[ch] += cell.w[kk] * ((1 - tt) * v0[ch] + tt * v1[ch] - v[ch]);
            moved = true;
          }
          if (moved) extra += texel_error(&srgb[3 * cell.t], a) - cell.error;
        }
        edge_extra[(size_t(r) * kEdgeLevels + (r - el - 1)) * size + k] = std::max(0.0, wr * extra);
      }
    if (out.error[r] <= represented * out.texels) break;
  }
  out.measured = std::min(r, hi);
  for (int l = out.measured + 1; l <= hi; ++l) out.error[l] = out.error[out.measured];
  edge_extra.resize(size_t(out.measured + 1) * kEdgeLevels * size);
  out.edge_extra = std::move(edge_extra);
  return out;
}

// The allocation (a Lagrangian one: Shoham & Gersho 1988, "Efficient bit allocation for an
// arbitrary set of quantizers"): for a price lambda per sample, every face takes the level that
// minimises its estimated squared error plus lambda x its samples; lambda is then bisected so the
// mesh's estimated error (texel-weighted, as texture_error aggregates it) meets the target with
// the fewest samples. Edges couple neighbours (an edge takes its faces' lowest level), so after
// the per-face choice a few sweeps of coordinate descent (ICM, Besag 1986) move each face to its
// best level given its neighbours, counting what its level does to their shared edges.
class Allocation {
 public:
  static constexpr int kSweeps = 2;
  // held[f] >= 0: face f sits at that level whatever the price (the faces the estimate cannot
  // judge: no texel centre inside).
  Allocation(const Mesh& mesh, const std::vector<FaceCurve>& curves, const std::vector<int>& held)
      : mesh_(mesh), curves_(curves), held_(held) {
    r_.assign(mesh.face_count(), 0);
    for (const FaceCurve& c : curves) texels_ += c.texels;
  }
  double texels() const { return texels_; }
  const std::vector<uint8_t>& levels() const { return r_; }

  // Levels for price lambda; returns the estimated squared error and writes the sample count.
  double solve(double lambda, double* samples, int sweeps = kSweeps) {
    const size_t F = mesh_.face_count();
    for (size_t f = 0; f < F; ++f) {
      const FaceCurve& c = curves_[f];
      const uint32_t size = mesh_.face_size(f);
      int best = held_[f];
      if (best < 0) {
        double best_cost = INFINITY;
        for (int r = 0; r <= c.hi; ++r) {
          const uint32_t S = level_segments(r);
          const double cost = c.error[r] + lambda * (double(interior_count(size, S)) + 0.5 * size * (S - 1));
          if (cost < best_cost) best_cost = cost, best = r;
        }
      }
      r_[f] = uint8_t(best);
    }
    for (int sweep = 0; sweep < sweeps; ++sweep)
      for (size_t f = 0; f < F; ++f) {
        if (held_[f] >= 0) continue;
        int best = r_[f];
        double best_cost = INFINITY;
        // One level up or down per sweep: the per-face choice is already near, and each
        // candidate costs a walk over the neighbours' edges.
        for (int r = std::max(0, r_[f] - 1); r <= std::min(curves_[f].hi, r_[f] + 1); ++r) {
          const double cost = local_cost(f, r, lambda);
          if (cost < best_cost) best_cost = cost, best = r;
        }
        r_[f] = uint8_t(best);
      }
    *samples = double(count_samples(mesh_, r_.data()));
    double error = 0;
    for (size_t f = 0; f < F; ++f) error += face_total(f, r_[f], size_t(-1), 0);
    return error;
  }

 private:

  // Level of face f's edge k when f sits at r, with face `skip` (if any) at `skip_r`.
  int edge_level(size_t f, uint32_t k, int r, size_t skip, int skip_r) const {
    const uint32_t e = mesh_.face_edges[mesh_.face_first[f] + k];
    int level = r;
    for (uint32_t s = mesh_.edge_side_first[e]; s < mesh_.edge_side_first[e + 1]; ++s) {
      const size_t g = mesh_.edge_sides[s] / 4;
      if (g == f) continue;
      level = std::min(level, g == skip ? skip_r : int(r_[g]));
    }
    return level;
  }
  // Face f's estimated error at level r, its edges at the levels the neighbours give them.
  double face_total(size_t f, int r, size_t skip, int skip_r) const {
    const FaceCurve& c = curves_[f];
    const uint32_t size = mesh_.face_size(f);
    double e = c.error[std::min(r, c.hi)];
    if (r <= c.hi)
      for (uint32_t k = 0; k < size; ++k) e += c.extra(r, edge_level(f, k, r, skip, skip_r), k, size);
    return e;
  }
  // What depends on face f's level: its own error, its neighbours' errors and the samples of its
  // interior and edges, at price lambda.
  double local_cost(size_t f, int r, double lambda) const {
    const uint32_t size = mesh_.face_size(f);
    double cost = face_total(f, r, size_t(-1), 0) + lambda * double(interior_count(size, level_segments(r)));
    for (uint32_t k = 0; k < size; ++k) {
      const uint32_t e = mesh_.face_edges[mesh_.face_first[f] + k];
      const int level = edge_level(f, k, r, size_t(-1), 0);
      cost += lambda * double(level_segments(level) - 1);
      for (uint32_t s = mesh_.edge_side_first[e]; s < mesh_.edge_side_first[e + 1]; ++s) {
        const size_t g = mesh_.edge_sides[s] / 4;
        if (g != f) cost += face_total(g, r_[g], f, r);
      }
    }
    return cost;
  }

  const Mesh& mesh_;
  const std::vector<FaceCurve>& curves_;
  const std::vector<int>& held_;
  std::vector<uint8_t> r_;
  double texels_ = 0;
};

}  // namespace

void validate(const SampleOptions& o) {
  auto range = [](const char* name, int v, int lo, int hi) {
    if (v < lo || v > hi)
      throw Error(std::string(name) + " = " + std::to_string(v) + " is out of range [" + std::to_string(lo) + ", " +
                  std::to_string(hi) + "]");
  };
  range("r", o.fixed_r, 0, kMaxLevel);
  range("max_r", o.max_r, 0, kMaxLevel);
  range("max_quadrature", o.max_quadrature, 1, 1024);
  range("fit_iterations", o.fit_iterations, 0, 100000);
  range("threads", o.threads, 0, 65536);
  if (!(o.density_scale > 0) || !std::isfinite(o.density_scale)) throw Error("density_scale must be finite and > 0");
  if (!(o.target_rmse >= 0) || !std::isfinite(o.target_rmse)) throw Error("the error target must be finite and >= 0");
  if (!(o.sample_budget > 0) || !std::isfinite(o.sample_budget)) throw Error("sample_budget must be finite and > 0");
  if (!(o.supersample > 0) || !std::isfinite(o.supersample) || o.supersample > 64)
    throw Error("supersample must be in (0, 64]");
  if (!(o.fit_tolerance >= 0) || !std::isfinite(o.fit_tolerance)) throw Error("fit_tolerance must be finite and >= 0");
}

void validate_images(const Mesh& mesh, const Image* images, size_t image_count) {
  if (image_count == 0 || !images) throw Error("at least one image is needed");
  for (size_t f = 0; f < mesh.face_count(); ++f)
    if (size_t(mesh.face_image[f]) >= image_count)
      throw Error("face " + std::to_string(mesh.face_source[f]) + " uses image " + std::to_string(mesh.face_image[f]) +
                  " but only " + std::to_string(image_count) + " images were given");
  check_normal_maps(mesh, images, image_count);
}

void choose_levels_with_progress(const Mesh& mesh, const Image* images, size_t image_count, const SampleOptions& o,
                                 uint8_t* out, Progress& progress) {
  validate(o);
  validate_images(mesh, images, image_count);
  const size_t F = mesh.face_count();
  if (o.policy == Policy::Fixed) {
    std::fill(out, out + F, uint8_t(o.fixed_r));
    return;
  }
  if (o.policy == Policy::Density) {
    for (size_t f = 0; f < F; ++f) out[f] = uint8_t(density_level(mesh, f, images[mesh.face_image[f]], o));
    return;
  }
  progress.phase(0, 1);
  progress.report(0, 1);  // a first call (and a chance to cancel) before any face is measured
  progress.check();
  // Each face's curve depends on that face only, so the chunking does not change the result.
  std::vector<FaceCurve> curves(F);
  parallel_for(F, 8, o.threads, [&](size_t begin, size_t end) {
    CurveScratch scratch;
    const double represented = represented_error(o);
    for (size_t f = begin; f < end && !progress.cancelled(); ++f) {
      const Image& image = images[mesh.face_image[f]];
      curves[f] = face_curve(mesh, f, images, density_level(mesh, f, image, o), represented, scratch);
    }
  }, &progress);
  progress.check();
  // Faces the estimate cannot judge keep their density level: no texel centre inside (unknown),
  // or, under Auto with density_scale above 1, fewer than kJudgedTexels of them: that scale says
  // the render magnifies the texture past its texels (pixel art: its 16^2 texture on a hull
  // rendered 39.7 dB (Linear, scale 8) and 32.5 (Closest, scale 32) judged on kJudgedGrid points,
  // 45.1 / 43.1 held). Auto's budget counts at least kJudgedTexels per judged face (what a
  // small face is judged on).
  std::vector<int> held(F, -1);
  std::vector<uint8_t> top(F, 0);  // each face's highest level: its cap, or the level it is held at
  double judged_texels = 0;
  for (size_t f = 0; f < F; ++f) {
    const FaceCurve& c = curves[f];
    if (c.unknown || (o.policy == Policy::Auto && o.density_scale > 1 && c.texels < kJudgedTexels))
      held[f] = density_level(mesh, f, images[mesh.face_image[f]], o), top[f] = uint8_t(held[f]);
    else
      judged_texels += std::max(c.texels, kJudgedTexels), top[f] = uint8_t(c.hi);
  }
  Allocation alloc(mesh, curves, held);
  // The estimate's squared error against texture_error's on the area result, measured on spot
  // and blub (bench/allocation.py prints both): kCalibration x estimate = measured.
  const double budget = o.target_rmse * o.target_rmse * 3.0 * alloc.texels() / kCalibration;
  // Auto's budget counts the judged faces' texels; the held faces' samples come on top.
  double max_samples = INFINITY;
  if (o.policy == Policy::Auto) {
    std::vector<uint8_t> only_held(F, 0);
    for (size_t f = 0; f < F; ++f) only_held[f] = uint8_t(std::max(held[f], 0));
    max_samples = o.sample_budget * judged_texels + double(count_samples(mesh, only_held.data()));
  }
  // Bisection on log lambda: the largest price (fewest samples) whose estimate meets the target
  // and, for Auto, the smallest whose samples fit the budget; the larger of the two wins.
  auto meets = [&](double log2_lambda, int sweeps) {
    double samples;
    const double error = alloc.solve(std::exp2(log2_lambda), &samples, sweeps);
    return error <= budget && samples <= max_samples;
  };
  // Bisection on log2 lambda over [-30, 40] (at 2^-30 every face sits at its cap, at 2^40 at
  // r = 0): first without the sweeps (each face alone, the error still counted with its edges),
  // then with them inside the bracket that found, +-4 around it.
  std::vector<uint8_t> best;
  double samples = 0;
  const bool reachable = alloc.solve(std::exp2(-30.0), &samples, 0) <= budget;
  if (meets(40, Allocation::kSweeps)) {
    best = alloc.levels();
  } else if (reachable) {
    double lo = -30, hi = 40;
    for (int it = 0; it < kBisections; ++it) {
      const double mid = 0.5 * (lo + hi);
      (meets(mid, 0) ? lo : hi) = mid;
    }
    lo = std::max(-30.0, lo - 4), hi = std::min(40.0, hi + 4);
    for (int it = 0; it < kRefinements; ++it) {
      const double mid = 0.5 * (lo + hi);
      if (meets(mid, Allocation::kSweeps)) lo = mid, best = alloc.levels();
      else hi = mid;
    }
    if (best.empty() && meets(lo, Allocation::kSweeps)) best = alloc.levels();
  }
  if (best.empty()) {
    // Out of reach under the caps: every face at the highest level its estimate covers (the
    // lowest error the estimate knows; choosing among levels it finds about equal would follow
    // its noise: on spot that cost RMSE 1.19 against 1.09 at the same samples), or, where that
    // passes Auto's sample budget, the cheapest price that fits it.
    best = top;
    if (double(count_samples(mesh, best.data())) > max_samples) {
      double lo = -30, hi = 40;
      for (int it = 0; it < kBisections; ++it) {
        const double mid = 0.5 * (lo + hi);
        alloc.solve(std::exp2(mid), &samples, 0);
        (samples <= max_samples ? hi : lo) = mid;
      }
      // The sweeps move samples between neighbours: refine with them above the bracket found.
      lo = hi, hi = std::min(40.0, hi + 4);
      alloc.solve(std::exp2(lo), &samples);
      if (samples <= max_samples) {
        best = alloc.levels();
      } else {
        for (int it = 0; it < kRefinements; ++it) {
          const double mid = 0.5 * (lo + hi);
          alloc.solve(std::exp2(mid), &samples);
          if (samples <= max_samples) hi = mid, best = alloc.levels();
          else lo = mid;
        }
        if (double(count_samples(mesh, best.data())) > max_samples) alloc.solve(std::exp2(hi), &samples), best = alloc.levels();
      }
    }
  }
  // A triangle at r = 1 (a quad at r = 0) stores no samples of its own: all it holds are its
  // edges, at most its neighbours' levels. Such a face at a level above all its edges is the same
  // representation one level down, so it is reported there (flat content: r = 0 everywhere).
  for (size_t f = 0; f < F; ++f) {
    const uint32_t size = mesh.face_size(f);
    if (best[f] == 0 || interior_count(size, level_segments(best[f])) > 0) continue;
    int edges = 0;
    for (uint32_t k = 0; k < size; ++k) {
      const uint32_t e = mesh.face_edges[mesh.face_first[f] + k];
      int level = best[f];
      for (uint32_t sd = mesh.edge_side_first[e]; sd < mesh.edge_side_first[e + 1]; ++sd)
        level = std::min<int>(level, best[mesh.edge_sides[sd] / 4]);
      edges = std::max(edges, level);
    }
    if (edges < best[f]) best[f] = uint8_t(edges);
  }
  std::copy(best.begin(), best.end(), out);
}

void choose_levels(const Mesh& mesh, const Image* images, size_t image_count, const SampleOptions& options,
                   uint8_t* face_r_out) {
  Progress progress(&options.progress);
  choose_levels_with_progress(mesh, images, image_count, options, face_r_out, progress);
}

}  // namespace meshcolors
