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
#include <cstring>
#include <string>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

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

// Covered texels from which a face's estimate is long enough (about a millisecond) to be
// followed by a progress report (choose_levels_with_progress).
constexpr double kPollTexels = 4096;

// Texels per lattice cell the estimate reads at most on coarse levels (face_curve).
constexpr size_t kTexelsPerCell = 16;

// Bisection steps on log2 lambda: 18 over [-30, 40] without the sweeps, then 8 over +-4 with them
// (a final step of 8 / 2^8 = 0.03 in log2, a 2% step in price).
constexpr int kBisections = 18;
constexpr int kRefinements = 8;

// What the allocation knows of one face: its estimated squared error (sum over the face's texels
// and RGB channels, 8-bit sRGB scale, each texel weighted by the texels it stands for) at every
// level r <= hi with every edge at r, plus what coarsening one edge k to level e < r adds, measured
// for e = r - 1 and r - 2 on the levels 1 <= r <= measured, and the covered texels. Levels above
// `measured` were not measured: the face was already represented there (face_curve's early stop),
// so they repeat level `measured`.
//
// Stored flat (Curves): per face a FaceCurve head; a face measured above r = 0 keeps
// error[0..measured] and then its edge table (row r - 1 of kEdgeLevels x size for r = 1..measured)
// in its chunk's array. A face measured only at r = 0 (88% of bench/scale.py's 1M-triangle grid)
// keeps its one error in the head: the 2M small vectors the curves were before cost 0.1-0.4 s
// only to free on that grid (one thread).
struct FaceCurve {
  double texels = 0;
  double error0 = 0;   // error at r = 0 (measured == 0: at every level)
  uint32_t first = 0;  // measured > 0: where its values start in its chunk's array
  uint8_t hi = 0;
  uint8_t measured = 0;
  bool unknown = false;  // texels covered but none visited: kept at the density level
};

// The curves of a mesh's faces: heads per face, values per chunk of kChunk faces (each chunk
// filled by one worker, in face order).
struct Curves {
  static constexpr size_t kChunk = 64;
  std::vector<FaceCurve> head;
  std::vector<std::vector<double>> values;  // per chunk
  explicit Curves(size_t faces) : head(faces), values((faces + kChunk - 1) / kChunk) {}
  // Face f's error at level r <= hi.
  double error(size_t f, int r) const {
    const FaceCurve& c = head[f];
    if (c.measured == 0) return c.error0;
    return values[f / kChunk][c.first + size_t(std::min<int>(r, c.measured))];
  }
  // Edges more than kEdgeLevels below the face are not measured (each costs a pass over the
  // texels along the edge): their cost is extrapolated, doubling per level (a blend over twice
  // the span; pessimistic for steps, about right for smooth content).
  double extra(size_t f, int r, int e, uint32_t k, uint32_t size) const {
    const FaceCurve& c = head[f];
    r = std::min<int>(r, c.measured);
    if (e >= r) return 0.0;
    const int m = std::max(e, r - kEdgeLevels);
    const double* table = values[f / kChunk].data() + c.first + c.measured + 1;
    // x 2^(m - e) as a product (exact, as ldexp; ldexp is a libm call: 4% of auto on a 100k-face grid).
    return table[(size_t(r - 1) * kEdgeLevels + (r - m - 1)) * size + k] * double(uint32_t(1) << (m - e));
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

// What one level of face_curve visits on a face, whatever its texture: each read point's cell
// (its slots and weights), the slots the level taps (the cells' corners in first-use order, then
// the rest of each edge's slots), each edge's slots, and per edge k and coarser level e the
// cells a coarse edge changes with what changes in each (Move). Judged faces of one size share
// theirs (the same points on every face: JudgedPlans, built once per choose_levels); a face of
// texels builds its own per level (build_plan).
struct LevelPlan {
  struct Cell {
    uint32_t t;
    int m;
    uint32_t s[4];
    float w[4];
  };
  // A weighted corner strictly inside edge k off the coarse positions: its slot blends into the
  // coarse slots s0 and s1 around it at fraction tt.
  struct Move {
    uint32_t corner, s0, s1;
    float tt;
  };
  // A cell with moves [first, first + count) of `moves`.
  struct Moved {
    uint32_t cell, first, count;
  };
  std::vector<Cell> cells;  // the first cell_count (the vector only grows: no re-initialising)
  size_t cell_count = 0;
  struct Slot {
    uint32_t s, i, j;
  };
  std::vector<Slot> slots;
  std::vector<uint32_t> edge_slots[4];  // slot at position p along edge k
  std::vector<Moved> moved[4][kEdgeLevels];  // [k][r - e - 1]
  std::vector<Move> moves[4][kEdgeLevels];
};

// Slot marks that need no clearing: slot s is marked where stamp[s] == generation (a counter
// that only increases; a wrap clears them).
struct SlotMarks {
  std::vector<uint32_t> stamp;
  uint32_t generation = 0;
  void start(uint64_t slots) {
    if (generation == UINT32_MAX) std::fill(stamp.begin(), stamp.end(), 0u), generation = 0;
    ++generation;
    if (stamp.size() < slots) stamp.resize(slots, 0);
  }
  bool test_and_mark(uint32_t s) {
    if (stamp[s] == generation) return true;
    stamp[s] = generation;
    return false;
  }
};

// Fills `plan` for level r of a face of `size` corners read at the n points pos (face
// coordinates, x y interleaved), visiting every step-th point. `marks` is working memory
// (lattice-sized).
//
// One pass over the cells: the slots, and (on cells with a corner on the boundary, O(S) of the
// S^2 lattice cells) each coarse edge's moves, noted while the cell is built. A pass per edge and
// coarse level over the cells touching it, each slot's edge and position kept in a lattice-sized
// table, cost 213 M instructions of spot's 650 M under auto (threads = 1, Release); this, 175 M
// (the plans are the same but for the order of `slots`, which no result depends on).
void build_plan(uint32_t size, int r, const float* pos, size_t n, size_t step, LevelPlan& plan, SlotMarks& marks) {
  const uint32_t S = level_segments(r);
  const uint64_t slots = slot_count(size, S);
  marks.start(slots);
  const size_t cells = (n + step - 1) / step;
  if (plan.cells.size() < cells) plan.cells.resize(cells);
  plan.cell_count = cells;
  plan.slots.clear();
  plan.slots.reserve(std::min<uint64_t>(slots, 4 * cells + size * (S + 1)));
  // Edge slots first: the ends of the coarse-edge blends.
  for (uint32_t k = 0; k < size; ++k) {
    std::vector<uint32_t>& along = plan.edge_slots[k];
    along.resize(S + 1);
    for (uint32_t p = 0; p <= S; ++p) {
      uint32_t i, j;
      edge_lattice(size, S, k, p, &i, &j);
      along[p] = uint32_t(slot_index(size, S, i, j));
    }
    for (int d = 0; d < kEdgeLevels; ++d) plan.moved[k][d].clear(), plan.moves[k][d].clear();
  }
  // Edge k at level e < r: its slots strictly between the coarse positions (multiples of
  // q = 2^(r - e)) become blends of the slots at them. Only cells with a weighted corner there
  // change (a corner of zero weight changes nothing). d = r - e - 1 runs over [0, levels).
  const int levels = std::min(r, kEdgeLevels);
  uint32_t* stamp = marks.stamp.data();
  const uint32_t generation = marks.generation;
  for (size_t ic = 0; ic < cells; ++ic) {
    LevelPlan::Cell& cell = plan.cells[ic];
    const size_t t = ic * step;
    uint32_t ci[4], cj[4];
    cell.t = uint32_t(t);
    const int m = cell_weights(size, S, pos[2 * t], pos[2 * t + 1], ci, cj, cell.w);
    cell.m = m;
    for (int k = 0; k < m; ++k) {
      const uint32_t s = uint32_t(slot_index(size, S, ci[k], cj[k]));
      cell.s[k] = s;
      if (stamp[s] != generation) stamp[s] = generation, plan.slots.push_back({s, ci[k], cj[k]});
    }
    if (levels == 0) continue;
    // Can a corner lie on the boundary? (a cell's corners span one lattice step from i0, j0)
    const uint32_t i0 = std::min({ci[0], ci[1], ci[2]}), j0 = std::min({cj[0], cj[1], cj[2]});
    if (i0 != 0 && j0 != 0 && (size == 3 ? i0 + j0 + 2 < S : i0 + 1 < S && j0 + 1 < S)) continue;
    for (int kk = 0; kk < m; ++kk) {
      if (!(cell.w[kk] > 0)) continue;
      // boundary_position inline (a call per corner was 10 M instructions on spot)
      const uint32_t i = ci[kk], j = cj[kk];
      uint32_t edge, p;
      if (j == 0) edge = 0, p = i;
      else if (size == 3 ? i + j == S : i == S) edge = 1, p = j;
      else if (size == 4 && j == S) edge = 2, p = S - i;
      else if (i == 0) edge = size - 1, p = S - j;
      else continue;
      for (int d = 0; d < levels; ++d) {
        const uint32_t q = 2u << d;
        if (p % q == 0) continue;  // corners (p = 0, S) and coarse positions stay
        const uint32_t lo = p / q * q;
        std::vector<LevelPlan::Move>& moves = plan.moves[edge][d];
        std::vector<LevelPlan::Moved>& moved = plan.moved[edge][d];
        // A cell's moves on one edge and level are consecutive (the cell is built whole).
        if (!moved.empty() && moved.back().cell == ic) ++moved.back().count;
        else moved.push_back({uint32_t(ic), uint32_t(moves.size()), 1});
        moves.push_back({uint32_t(kk), plan.edge_slots[edge][lo], plan.edge_slots[edge][lo + q], float(p - lo) / float(q)});
      }
    }
  }
  // Edge slots no cell uses are still tapped, as the ends of coarse-edge blends (at r = 0 there
  // are only corners, all used).
  for (uint32_t k = 0; k < size && r > 0; ++k)
    for (uint32_t p = 0; p <= S; ++p)
      if (const uint32_t s = plan.edge_slots[k][p]; stamp[s] != generation) {
        uint32_t i, j;
        edge_lattice(size, S, k, p, &i, &j);
        stamp[s] = generation, plan.slots.push_back({s, i, j});
      }
}

// The face coordinates (x y interleaved) of the kJudgedGrid^2 points a face of few texel
// centres is judged on: an area-uniform grid (quads: cell centres; triangles: the centroids of
// the N^2 sub-triangles, N(N+1)/2 up and N(N-1)/2 down).
void judged_points(uint32_t size, std::vector<float>& pos) {
  pos.clear();
  constexpr float N = float(kJudgedGrid);
  auto add = [&](float x, float y) { pos.push_back(x), pos.push_back(y); };
  for (int j = 0; j < kJudgedGrid; ++j)
    for (int i = 0; i < kJudgedGrid; ++i) {
      if (size == 4) {
        add((float(i) + 0.5f) / N, (float(j) + 0.5f) / N);
        continue;
      }
      if (i + j < kJudgedGrid) add((float(i) + 1.0f / 3) / N, (float(j) + 1.0f / 3) / N);
      if (i + j < kJudgedGrid - 1) add((float(i) + 2.0f / 3) / N, (float(j) + 2.0f / 3) / N);
    }
}

// The plans of judged faces (triangles and quads, every level up to their cap), built once
// per choose_levels and shared by its workers (read only).
struct JudgedPlans {
  std::vector<float> pos[2];  // judged_points, triangles then quads
  std::vector<LevelPlan> levels[2];
  JudgedPlans() {
    SlotMarks marks;
    for (uint32_t size = 3; size <= 4; ++size) {
      std::vector<float>& p = pos[size - 3];
      judged_points(size, p);
      const size_t n = p.size() / 2;
      // face_curve's cap for a face judged on n points (fewer covered texels than n).
      const int top = std::min(kMaxLevel, int(std::ceil(0.5 * std::log2(2.0 * double(n)))) + 1);
      levels[size - 3].resize(size_t(top) + 1);
      for (int r = 0; r <= top; ++r) {
        const uint32_t S = level_segments(r);
        const size_t step = std::max<size_t>(1, n / (kTexelsPerCell * size_t(S) * S));
        build_plan(size, r, p.data(), n, step, levels[size - 3][size_t(r)], marks);
      }
    }
  }
  // Level r's plan for faces of `size`, or null where none was built.
  const LevelPlan* plan(uint32_t size, int r) const {
    const std::vector<LevelPlan>& l = levels[size - 3];
    return size_t(r) < l.size() ? &l[size_t(r)] : nullptr;
  }
};

// std::clamp(v, 0, 1) lane by lane (NaN and -0 pass through, as there).
inline f4 clamp01(f4 v) {
  typedef int32_t i4 __attribute__((vector_size(16)));
  const f4 zero = {0, 0, 0, 0}, one = {1, 1, 1, 1};
  const i4 below = v < zero, above = one < v;
  // (Vector casts reinterpret the bits.)
  const i4 bits = (((i4)v & ~above) | ((i4)one & above)) & ~below;  // zero's bits are 0
  return (f4)bits;
}

// srgb8_table() as pairs {table[i], table[i + 1] - table[i]} for i = 0..4096 (float, the
// difference srgb8_lookup computes): one 8-byte load per lane gives both values it reads.
inline const float* srgb8_pairs() {
  struct Pairs {
    alignas(16) float p[2 * 4097];
    Pairs() {
      const float* t = srgb8_table();
      for (int i = 0; i <= 4096; ++i) p[2 * i] = t[i], p[2 * i + 1] = t[i + 1] - t[i];
    }
  };
  static const Pairs pairs;
  return pairs.p;
}

// srgb8_lookup(table, std::clamp(v[c], 0, 1)) of lanes c = 0..2 (lane 3: 0), the arithmetic
// in 4 lanes and only the table reads one by one (the lookups were a fifth of the estimate on a
// quarter of bench/scale.py's 1M-triangle grid, callgrind; the same operations per lane, so the
// same values). `pairs` is srgb8_pairs(): three 8-byte loads and two shuffles instead of six
// scalar loads inserted lane by lane (those were 1.5 G of the estimate's 15.3 G instructions on
// bench/scale.py's 1M-triangle grid, 1 thread; the same values: the difference is the same
// float subtraction, made once).
inline f4 srgb8_lookup3(const float* pairs, f4 v) {
  typedef int32_t i4 __attribute__((vector_size(16)));
  // No clamp first: the masks give 0 where !(v > 0) (NaN and -0 included) and 255 where v >= 1,
  // what the clamp would have led to (b14est measured the scalar clamp at 18 M instructions of
  // spot's 607 M under auto).
  const i4 positive = v > 0, saturated = v >= 1;  // NaN: neither
  const f4 x = v * 4096.0f;
  // Lanes the table does not serve read entry 0 (the conversion of NaN would be out of range).
  const i4 i = __builtin_convertvector(x, i4) & positive & ~saturated;
  // {lo, delta} of each lane; lane 3 gets 0 in both (as the lane-by-lane version).
#if defined(__SSE2__)
  const __m128 p0 = _mm_castpd_ps(_mm_load_sd(reinterpret_cast<const double*>(pairs + 2 * i[0])));
  const __m128 p1 = _mm_castpd_ps(_mm_load_sd(reinterpret_cast<const double*>(pairs + 2 * i[1])));
  const __m128 p2 = _mm_castpd_ps(_mm_load_sd(reinterpret_cast<const double*>(pairs + 2 * i[2])));
  const __m128 t01 = _mm_unpacklo_ps(p0, p1);                              // lo0 lo1 d0 d1
  const f4 lo = (f4)_mm_shuffle_ps(t01, p2, _MM_SHUFFLE(2, 0, 1, 0));      // lo0 lo1 lo2 0
  const f4 delta = (f4)_mm_shuffle_ps(t01, p2, _MM_SHUFFLE(3, 1, 3, 2));   // d0 d1 d2 0
#else
  const f4 lo = {pairs[2 * i[0]], pairs[2 * i[1]], pairs[2 * i[2]], 0};
  const f4 delta = {pairs[2 * i[0] + 1], pairs[2 * i[1] + 1], pairs[2 * i[2] + 1], 0};
#endif
  const f4 looked = lo + (x - __builtin_convertvector(i, f4)) * delta;
  const f4 full = {255.0f, 255.0f, 255.0f, 255.0f};
  const i4 bits = (((i4)looked & ~saturated) | ((i4)full & saturated)) & positive & i4{-1, -1, -1, 0};
  return (f4)bits;
}

// Squared difference summed over RGB between a source texel already on the 8-bit sRGB scale and
// a linear premultiplied RGBA value (the estimate's version of ErrorSum::add), `table` being
// srgb8_pairs(); the three divisions by alpha as one vector division (an opaque value, x / 1 = x
// exactly, skips it).
inline double srgb_error4(const float* table, const float* source_srgb8, f4 rgba) {
  const float a = rgba[3];
  const f4 straight = a == 1.0f ? rgba : a > 1e-6f ? rgba / a : f4{0, 0, 0, 0};
  const f4 looked = srgb8_lookup3(table, straight);
  // The serial sum ((0 + d0^2) + d1^2) + d2^2 in double, d0 and d1 in two lanes (0 + d0^2 is
  // d0^2: a square is never -0).
  typedef double d2 __attribute__((vector_size(16)));
  typedef float f2 __attribute__((vector_size(8)));
  const f2 s01 = {source_srgb8[0], source_srgb8[1]}, l01 = {looked[0], looked[1]};
  const d2 d01 = __builtin_convertvector(s01, d2) - __builtin_convertvector(l01, d2);
  const d2 q = d01 * d01;
  const double d = double(source_srgb8[2]) - double(looked[2]);
  return (q[0] + q[1]) + d * d;
}

// Working memory of face_curve, reused from face to face by one worker (a fresh vector per face
// and level cost about a tenth of the estimate on spot). The per-slot arrays only grow, and a
// level touches only the slots its plan uses (a full reset was O(slots), up to 8 slots per
// texel on a face's top level).
struct CurveScratch {
  // The face's seam edges: the other face and its edge, and whether it runs the same way.
  struct SeamSide {
    uint32_t k, g, kg;
    bool same;
  };
  // One level's point taps (tap[4 s ..] of slot s, where marked). A level's lattice points at
  // even (i, j) are the previous level's (i / 2, j / 2) at the same float face coordinates
  // (i / S is exact as 2i / 2S), so their taps are copied from it.
  struct Taps {
    SlotMarks marks;
    std::vector<float> tap;
  };
  std::vector<float> pos, lin, srgb;
  std::vector<size_t> at;  // per covered texel centre: its texel's offset in the image
  std::vector<uint8_t> encoded;  // srgb[4 t ..] computed (on first use: a face that stops at
                                 // r = 0 reads one point in n / 16 there)
  LevelPlan plan;                // a face of texels' plan of the current level
  SlotMarks plan_marks;
  Taps taps[2];                  // levels r (taps[r & 1]) and r - 1
  std::vector<float> val, num, den, share;
  std::vector<float> value, error;  // per plan cell: the interpolated value and its error
  std::vector<SeamSide> seams;
  std::vector<double> curve, edge_extra;  // the face's error per level and its edge table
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
// Returns the face's head; a face measured above r = 0 appends its values to `values` (Curves).
FaceCurve face_curve(const Mesh& mesh, size_t f, const Image* images, int hi, double represented,
                     const JudgedPlans& judged_plans, CurveScratch& sc, std::vector<double>& values) {
  const Image& image = images[mesh.face_image[f]];
  FaceCurve out;
  out.hi = uint8_t(hi);
  const uint32_t size = mesh.face_size(f);
  // A tangent normal map is estimated on what the samplers store and texture_error measures: every
  // texel and tap decoded with the face's tangent frame at its position, errors on the code scale.
  const bool normal_map = image.normal_map == NormalMap::Tangent;
  const FaceTangentFrame tangents = normal_map ? face_tangent_frame(mesh, f) : FaceTangentFrame{};
  std::vector<float>& pos = sc.pos;
  std::vector<float>& lin = sc.lin;
  std::vector<float>& srgb = sc.srgb;
  std::vector<size_t>& at = sc.at;
  pos.clear(), lin.clear(), at.clear();
  // The covered texel centres: their face coordinates and where their texels lie (read below
  // only where the face is not judged: on bench/scale.py's 1M-triangle grid nearly every face
  // is, and its ~17 texels' values were read for nothing).
  const uint64_t stride = for_each_covered_texel(mesh, f, image, [&](int tx, int ty, double x, double y) {
    pos.push_back(float(x)), pos.push_back(float(y));
    at.push_back((size_t(ty) * image.width + tx) * 4);
  }, kEstimateTexels, kEstimateTexels);
  const float* table = srgb8_pairs();
  auto texel_error = [normal_map, table](const float* source, f4 rgba) {
    if (!normal_map) return srgb_error4(table, source, rgba);
    float v[4];
    store4(v, rgba);
    return code_error(source, v);
  };
  size_t n = pos.size() / 2;
  double w = double(stride) * double(stride);
  out.texels = w * double(n);
  glm::vec2 c[4];
  const TexelFrame frame = face_texel_corners(mesh, f, image, c);
  // Every point the estimate taps lies in the corners' bounding box: inside the image, the taps
  // take fetch_inside (the same values as fetch_bilinear, without its wrap and clip tests; an
  // encoded image's decoded, fetch_inside_decoded).
  const bool inside = corners_inside(image, frame, c, size);
  const int64_t origin = frame.y0 * image.width + frame.x0;
  auto fetch = [&](glm::vec2 q, float* dst) {
    if (inside) fetch_inside_decoded(image, origin, q.x, q.y, dst);
    else fetch_bilinear(image, frame, q.x, q.y, dst);
  };
  // A face of few texel centres is judged between them (kJudgedTexels): the filtered texture
  // (wrap, clip, interpolation as the samplers read it) at an area-uniform grid of points, each
  // standing for an equal share of the face's texels. `quadrature` counts the points that stand
  // for the area integral below.
  double quadrature = out.texels;
  const bool judged = n > 0 && out.texels < kJudgedTexels;
  if (judged) {
    const std::vector<float>& points = judged_plans.pos[size - 3];
    n = points.size() / 2;
    pos.assign(points.begin(), points.end());
    lin.resize(4 * n);  // fetched where a level first reads them (fetch_point)
    w = out.texels / double(n);
    quadrature = double(n);
  } else {
    // One point of the estimate per texel centre: its value (decoded for a normal map). Its
    // value on the error's scale is computed where a level first reads it (encode).
    lin.resize(4 * n);
    for (size_t t = 0; t < n; ++t) {
      float* v = &lin[4 * t];
      std::memcpy(v, &image.texels[at[t]], 4 * sizeof(float));
      if (normal_map) decode_tangent_normal(tangents, pos[2 * t], pos[2 * t + 1], v);
    }
  }
  // Four floats a point (the fourth unused): each written as one vector store.
  if (srgb.size() < 4 * n) srgb.resize(4 * n);
  sc.encoded.assign(n, 0);
  // Point t's value on the error's scale (the same table as the estimate's values, so flat
  // content estimates exactly 0).
  auto encode = [&](size_t t) {
    const float* v = &lin[4 * t];
    float* d = &srgb[4 * t];
    if (normal_map) {
      to_code8(v, d);
    } else {
      const float a = v[3];
      const f4 looked = srgb8_lookup3(table, a > 1e-6f ? load4(v) / a : f4{0, 0, 0, 0});
      store4(d, looked);
    }
    sc.encoded[t] = 1;
  };
  // A judged point's filtered value (decoded for a normal map).
  auto fetch_point = [&](size_t t) {
    float* v = &lin[4 * t];
    fetch(face_point(c, size, pos[2 * t], pos[2 * t + 1]), v);
    if (normal_map) decode_tangent_normal(tangents, pos[2 * t], pos[2 * t + 1], v);
  };
  // Past about two lattice cells per covered texel (or judged point) the reconstruction gains
  // nothing the estimate could see, and each level costs 4x the previous one.
  if (out.texels > 0) hi = std::min(hi, int(std::ceil(0.5 * std::log2(2.0 * std::max(out.texels, quadrature)))) + 1);
  out.hi = uint8_t(hi);
  if (n == 0) {
    // No texel centre inside (a sliver, e.g. Solidify's rims): nothing says it is flat, and at
    // r = 0 it would hold its neighbours' shared edges down (array_solidify under auto rendered
    // 36.2 / 30.8 dB, with this 52.3 / 54.7), so it keeps its density level.
    out.unknown = true;
    return out;
  }
  auto tap = [&](uint32_t i, uint32_t j, uint32_t S, float* dst) {
    const float x = float(i) / float(S), y = float(j) / float(S);
    fetch(face_point(c, size, x, y), dst);
    if (normal_map) decode_tangent_normal(tangents, x, y, dst);
  };
  std::vector<float>& val = sc.val;
  std::vector<float>& num = sc.num;
  std::vector<float>& den = sc.den;
  std::vector<float>& share = sc.share;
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
  std::vector<double>& curve = sc.curve;  // error per level
  curve.assign(size_t(hi) + 1, 0.0);
  std::vector<double>& edge_extra = sc.edge_extra;  // (r * kEdgeLevels + r - e - 1) * size + k
  edge_extra.assign(size_t(hi + 1) * kEdgeLevels * size, 0.0);
  int r = 0;
  for (; r <= hi; ++r) {
    const uint32_t S = level_segments(r);
    const uint64_t slots = slot_count(size, S);
    // Coarse levels read every step-th texel (raster order, so a regular subsample) to keep about
    // kTexelsPerCell per lattice cell: averages over a cell need no more, and the cost per level
    // stays near min(texels, 16 x cells) instead of texels x levels.
    const size_t step = std::max<size_t>(1, n / (kTexelsPerCell * size_t(S) * S));
    const double wr = w * double(step);
    const LevelPlan* plan = judged ? judged_plans.plan(size, r) : nullptr;
    if (!plan) {
      build_plan(size, r, pos.data(), n, step, sc.plan, sc.plan_marks);
      plan = &sc.plan;
    }
    const LevelPlan::Cell* cells = plan->cells.data();
    const size_t cell_count = plan->cell_count;
    // A judged face's points are fetched (and encoded) where a level first reads them: its
    // r = 0 reads every second one (step 2 of 36), and 88% of bench/scale.py's 1M-triangle
    // grid stops there.
    if (judged)
      for (size_t ic = 0; ic < cell_count; ++ic)
        if (const uint32_t t = cells[ic].t; !sc.encoded[t]) fetch_point(t), encode(t);
    CurveScratch::Taps& now = sc.taps[r & 1];
    const CurveScratch::Taps& before = sc.taps[(r + 1) & 1];
    now.marks.start(slots);
    if (now.tap.size() < 4 * slots) now.tap.resize(4 * slots);
    if (den.size() < slots) val.resize(4 * slots), num.resize(4 * slots), den.resize(slots), share.resize(slots);
    // Point taps at the slots the level uses (the previous level's where it has them), and empty
    // residual sums (share 1: this face's share of the residual average).
    for (const LevelPlan::Slot& slot : plan->slots) {
      const uint32_t s = slot.s, i = slot.i, j = slot.j;
      now.marks.stamp[s] = now.marks.generation;
      float* t = &now.tap[4 * s];
      bool copied = false;
      if (r > 0 && ((i | j) & 1) == 0) {
        const uint64_t ps = slot_index(size, S / 2, i / 2, j / 2);
        if (before.marks.stamp[ps] == before.marks.generation) {
          std::memcpy(t, &before.tap[4 * ps], 4 * sizeof(float));
          copied = true;
        }
      }
      if (!copied) tap(i, j, S, t);
      std::memcpy(&val[4 * s], t, 4 * sizeof(float));
      for (int ch = 0; ch < 4; ++ch) num[4 * s + ch] = 0.0f;
      den[s] = 0.0f;
      share[s] = 1.0f;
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
        const uint32_t slot = plan->edge_slots[side.k][p];
        float* dst = &val[4 * slot];
        for (int ch = 0; ch < 4; ++ch) dst[ch] = 0.5f * (dst[ch] + v[ch]);
        share[slot] = 0.5f;
      }
    }
    // The interpolation of the slots' values at a cell's point (cells have 3 or 4 corners).
    auto interpolate = [&val](const LevelPlan::Cell& cell) {
      f4 e = {0, 0, 0, 0};
      e += cell.w[0] * load4(&val[4 * cell.s[0]]);
      e += cell.w[1] * load4(&val[4 * cell.s[1]]);
      e += cell.w[2] * load4(&val[4 * cell.s[2]]);
      if (cell.m == 4) e += cell.w[3] * load4(&val[4 * cell.s[3]]);
      return e;
    };
    // Pass 2: area's residual (what the taps' interpolation misses) averaged into the slots.
    for (size_t ic = 0; ic < cell_count; ++ic) {
      const LevelPlan::Cell& cell = cells[ic];
      const f4 miss = load4(&lin[4 * cell.t]) - interpolate(cell);
      for (int k = 0; k < cell.m; ++k) {
        float* acc = &num[4 * cell.s[k]];
        store4(acc, load4(acc) + cell.w[k] * miss);
        den[cell.s[k]] += cell.w[k];
      }
    }
    // Texel centres stand for the area integral only while a hat holds several of them: on a
    // lattice finer than the texels they would pull each slot onto the nearest texel, which the
    // area sampler (integrating the bilinear texture) does not. Measured on spot at uniform
    // r = 5 (about 6 cells per texel): 0.67 estimated without this, 1.09 measured.
    const float coverage = float(std::min(1.0, quadrature / (double(S) * S)));
    for (const LevelPlan::Slot& slot : plan->slots)
      if (const uint32_t s = slot.s; den[s] > 0)
        store4(&val[4 * s], clamp01(load4(&val[4 * s]) + coverage * share[s] * load4(&num[4 * s]) / den[s]));
    // Pass 3: the error at every texel.
    if (sc.error.size() < cell_count) sc.value.resize(4 * cell_count), sc.error.resize(cell_count);
    double sum = 0;
    for (size_t ic = 0; ic < cell_count; ++ic) {
      const LevelPlan::Cell& cell = cells[ic];
      const f4 e = interpolate(cell);
      store4(&sc.value[4 * ic], e);
      if (!sc.encoded[cell.t]) encode(cell.t);
      const float error = float(texel_error(&srgb[4 * cell.t], e));
      sc.error[ic] = error;
      sum += error;
    }
    curve[r] = wr * sum;
    // Edge k at level e < r (LevelPlan::moves): what the blends add at the cells they change.
    for (uint32_t k = 0; k < size && r > 0; ++k)
      for (int el = std::max(0, r - kEdgeLevels); el < r; ++el) {
        const int d = r - el - 1;
        const LevelPlan::Move* moves = plan->moves[k][d].data();
        double extra = 0;
        for (const LevelPlan::Moved& m : plan->moved[k][d]) {
          const LevelPlan::Cell& cell = cells[m.cell];
          f4 a = load4(&sc.value[4 * m.cell]);
          for (uint32_t i = m.first; i < m.first + m.count; ++i) {
            const LevelPlan::Move& mv = moves[i];
            const f4 v0 = load4(&val[4 * mv.s0]), v1 = load4(&val[4 * mv.s1]);
            const f4 v = load4(&val[4 * cell.s[mv.corner]]);
            a += cell.w[mv.corner] * ((1 - mv.tt) * v0 + mv.tt * v1 - v);
          }
          extra += texel_error(&srgb[4 * cell.t], a) - sc.error[m.cell];
        }
        edge_extra[(size_t(r) * kEdgeLevels + d) * size + k] = std::max(0.0, wr * extra);
      }
    if (curve[r] <= represented * out.texels) break;
  }
  out.measured = uint8_t(std::min(r, hi));
  out.error0 = curve[0];
  if (out.measured > 0) {
    // error[0..measured], then the edge rows of r = 1..measured (row 0 is never read).
    out.first = uint32_t(values.size());
    values.insert(values.end(), curve.begin(), curve.begin() + out.measured + 1);
    values.insert(values.end(), edge_extra.begin() + kEdgeLevels * size,
                  edge_extra.begin() + ptrdiff_t(out.measured + 1) * kEdgeLevels * size);
  }
  return out;
}

// The allocation (a Lagrangian one: Shoham & Gersho 1988, "Efficient bit allocation for an
// arbitrary set of quantizers"): for a price lambda per sample, every face takes the level that
// minimises its estimated squared error plus lambda x its samples; lambda is then bisected so the
// mesh's estimated error (texel-weighted, as texture_error aggregates it) meets the target with
// the fewest samples. Edges couple neighbours (an edge takes its faces' lowest level), so after
// the per-face choice a few sweeps of coordinate descent (ICM, Besag 1986) move each face to its
// best level given its neighbours, counting what its level does to their shared edges.
//
// Speed (issue 13 goal 6, bench/scale.py's 1M triangles on 4096^2: this took about 5 of the 9 s
// of sampling, on one thread; now 0.15 s on 2 threads, 0.23 s on 1, in the quietest run; that
// grid with noise on every face, none inert, 10 s against 41 s). Every pass is a parallel_for
// over fixed chunks, its sums made per chunk and added in chunk order, so the levels do not
// depend on the thread count. The sweeps go colour by colour (a greedy colouring in face order,
// faces sharing an edge in different colours): a face's best level depends only on the faces
// sharing its edges, so the faces of one colour move independently. Faces whose error is the
// same at every level, with neighbours alike (inert: 88% of that grid), sit at r = 0 at every
// price: they are counted once and left out. The others are kept in compact arrays, colour by
// colour, each with its error curve and its FaceCurve::extra table (reading the FaceCurves
// themselves in the sweeps was most of their time: perf).
class Allocation {
 public:
  static constexpr int kSweeps = 2;
  // held[f] >= 0: face f sits at that level whatever the price (the faces the estimate cannot
  // judge: no texel centre inside). `threads` as SampleOptions::threads. Until the first solve
  // the free faces sit at r = 0 and the held ones at their levels.
  Allocation(const Mesh& mesh, const Curves& curves, const std::vector<int>& held, int threads)
      : mesh_(mesh), threads_(threads) {
    const size_t F = mesh.face_count(), E = mesh.edge_count(), chunks = (F + kGrain - 1) / kGrain;
    std::vector<double> sums(chunks, 0.0), flat_error(F, 0.0);
    r_.assign(F, 0);
    moved_.assign(F, 0);
    info_.resize(F);
    parallel_for(F, kGrain, threads, [&](size_t begin, size_t end) {
      double texels = 0;
      for (size_t f = begin; f < end; ++f) {
        const FaceCurve& c = curves.head[f];
        texels += c.texels;
        info_[f] = Info{0, uint8_t(c.hi), uint8_t(std::min(c.measured, c.hi)), uint8_t(mesh.face_size(f)),
                        held[f] >= 0 ? kHeld : kFree};
        if (held[f] >= 0) r_[f] = uint8_t(held[f]);
        else if (c.measured == 0) flat_error[f] = c.error0;
      }
      sums[begin / kGrain] = texels;
    });
    for (const double t : sums) texels_ += t;
    // Inert faces: free, measured = 0, and no face with a measured curve on any of their edges.
    std::vector<uint8_t> marked(E, 0);
    parallel_for(E, kGrain, threads, [&](size_t begin, size_t end) {
      for (size_t e = begin; e < end; ++e)
        for (uint32_t s = mesh.edge_side_first[e]; s < mesh.edge_side_first[e + 1]; ++s)
          marked[e] |= info_[mesh.edge_sides[s] / 4].measured > 0;
    });
    parallel_for(F, kGrain, threads, [&](size_t begin, size_t end) {
      double sum = 0;
      for (size_t f = begin; f < end; ++f) {
        bool inert = info_[f].kind == kFree && info_[f].measured == 0;
        for (uint32_t c = mesh.face_first[f]; c < mesh.face_first[f + 1] && inert; ++c) inert = !marked[mesh.face_edges[c]];
        if (inert) info_[f].kind = kInert, sum += flat_error[f];
      }
      sums[begin / kGrain] = sum;
    });
    for (const double e : sums) inert_error_ += e;
    // Greedy colouring of the free faces in face order.
    std::vector<uint32_t> colour(F, 0), seen;
    uint32_t colours = 0;
    size_t held_count = 0;
    for (size_t f = 0; f < F; ++f) {
      held_count += info_[f].kind == kHeld;
      if (info_[f].kind != kFree) continue;
      for (uint32_t c = mesh.face_first[f]; c < mesh.face_first[f + 1]; ++c) {
        const uint32_t e = mesh.face_edges[c];
        for (uint32_t s = mesh.edge_side_first[e]; s < mesh.edge_side_first[e + 1]; ++s) {
          const size_t g = mesh.edge_sides[s] / 4;
          if (g >= f || info_[g].kind != kFree) continue;
          if (colour[g] >= seen.size()) seen.resize(colour[g] + 1, uint32_t(-1));
          seen[colour[g]] = uint32_t(f);
        }
      }
      uint32_t k = 0;
      while (k < seen.size() && seen[k] == uint32_t(f)) ++k;
      colour[f] = k;
      colours = std::max(colours, k + 1);
    }
    // Positions: the free faces colour by colour (in face order inside each), then the held ones.
    colour_first_.assign(colours + 1, 0);
    for (size_t f = 0; f < F; ++f)
      if (info_[f].kind == kFree) ++colour_first_[colour[f] + 1];
    for (uint32_t k = 0; k < colours; ++k) colour_first_[k + 1] += colour_first_[k];
    const size_t P = colour_first_[colours] + held_count;
    face_.resize(P);
    std::vector<uint32_t> fill(colour_first_.begin(), colour_first_.end());
    for (size_t f = 0; f < F; ++f)
      if (info_[f].kind == kFree) face_[fill[colour[f]]++] = uint32_t(f);
      else if (info_[f].kind == kHeld) face_[fill[colours]++] = uint32_t(f);
    // Per position: its corners (each with the other side of its edge, and whether it is the
    // edge's first side, the one that counts the edge's samples), its error curve and its extras.
    corner_first_.assign(P + 1, 0);
    error_first_.assign(P + 1, 0);
    extra_first_.assign(P + 1, 0);
    for (size_t i = 0; i < P; ++i) {
      Info& info = info_[face_[i]];
      info.position = uint32_t(i);
      corner_first_[i + 1] = corner_first_[i] + info.size;
      error_first_[i + 1] = error_first_[i] + uint32_t(info.hi + 1);
      extra_first_[i + 1] = extra_first_[i] + size_t(info.measured) * (info.measured + 1) / 2 * info.size;
    }
    const size_t C = corner_first_[P];
    other_.resize(C);
    owner_.resize(C);
    error_.resize(error_first_[P]);
    extras_.resize(extra_first_[P]);
    // In face order, as the curves lie in memory (in position order this took twice as long).
    parallel_for(F, kGrain, threads, [&](size_t begin, size_t end) {
      for (size_t f = begin; f < end; ++f) {
        if (info_[f].kind == kInert) continue;
        const size_t i = info_[f].position;
        const uint32_t size = info_[f].size;
        for (int r = 0; r <= info_[f].hi; ++r) error_[error_first_[i] + r] = curves.error(f, r);
        double* extra = extras_.data() + extra_first_[i];  // data(): the position may be one past the end (no extras)
        for (int r = 1; r <= info_[f].measured; ++r)
          for (int e = 0; e < r; ++e)
            for (uint32_t k = 0; k < size; ++k) *extra++ = curves.extra(f, r, e, k, size);
        for (uint32_t k = 0; k < size; ++k) {
          const uint32_t e = mesh.face_edges[mesh.face_first[f] + k], c = corner_first_[i] + k;
          uint32_t n = 0, other = kNone;
          for (uint32_t s = mesh.edge_side_first[e]; s < mesh.edge_side_first[e + 1]; ++s)
            if (mesh.edge_sides[s] / 4 != f) ++n, other = mesh.edge_sides[s];
          other_[c] = n > 1 ? kMany : other;
          owner_[c] = mesh.edge_sides[mesh.edge_side_first[e]] == f * 4 + k;
        }
      }
    });
    // Samples a level adds to the per-face choice: its interior and half of each edge.
    for (uint32_t size = 3; size <= 4; ++size)
      for (int r = 0; r <= kMaxLevel; ++r) {
        const uint32_t S = level_segments(r);
        own_samples_[size - 3][r] = double(interior_count(size, S)) + 0.5 * size * (S - 1);
      }
  }
  double texels() const { return texels_; }
  const std::vector<uint8_t>& levels() const { return r_; }

  // Levels for price lambda; returns the estimated squared error and writes the sample count.
  double solve(double lambda, double* samples, int sweeps = kSweeps) {
    parallel_for(colour_first_.back(), kGrain, threads_, [&](size_t begin, size_t end) {
      for (size_t i = begin; i < end; ++i) r_[face_[i]] = uint8_t(own_choice(i, lambda)), moved_[face_[i]] = 0;
    });
    const uint32_t colours = uint32_t(colour_first_.size() - 1);
    for (int sweep = 0; sweep < sweeps; ++sweep)
      for (uint32_t k = 0; k < colours; ++k) {
        const uint32_t first = colour_first_[k], step = uint32_t(sweep) * colours + k + 1;
        parallel_for(colour_first_[k + 1] - first, kGrain, threads_, [&](size_t begin, size_t end) {
          std::vector<Side> scratch;
          for (size_t i = first + begin; i < first + end; ++i) sweep_face(i, lambda, step, sweep > 0 ? step - colours : 0, scratch);
        });
      }
    return tally(samples);
  }
  // The estimated squared error of the current levels; writes their sample count (count_samples).
  double tally(double* samples) const {
    const size_t P = face_.size(), chunks = (P + kGrain - 1) / kGrain;
    std::vector<double> errors(chunks, 0.0);
    std::vector<uint64_t> counts(chunks, 0);
    parallel_for(P, kGrain, threads_, [&](size_t begin, size_t end) {
      double error = 0;
      uint64_t count = 0;
      for (size_t i = begin; i < end; ++i) error += face_tally(i, &count);
      errors[begin / kGrain] = error, counts[begin / kGrain] = count;
    });
    // Inert faces add their flat error and no samples (their edges sit at r = 0).
    double error = inert_error_;
    uint64_t count = mesh_.vertex_count;
    for (size_t c = 0; c < chunks; ++c) error += errors[c], count += counts[c];
    *samples = double(count);
    return error;
  }

 private:
  // Positions per chunk of every pass (fixed: the sums do not depend on the thread count).
  static constexpr size_t kGrain = 4096;
  enum Kind : uint8_t { kInert, kFree, kHeld };
  // What a face's neighbours read of it.
  struct Info {
    uint32_t position;  // in the compact arrays (inert faces: none)
    uint8_t hi, measured, size;
    Kind kind;
  };
  // A neighbour on one of the edges of the face a sweep moves, with the error its edge adds.
  struct Side {
    uint32_t position, size, k;
    int r, measured;
  };

  // Calls fn(g * 4 + kg) for each other side of edge k of the face at position i.
  static constexpr uint32_t kNone = ~0u, kMany = ~0u - 1;  // other_: no other side, several
  template <class Fn>
  void for_each_other(size_t i, uint32_t k, Fn&& fn) const {
    const uint32_t o = other_[corner_first_[i] + k];
    if (o == kNone) return;
    if (o != kMany) return fn(o);
    const uint32_t f = face_[i], e = mesh_.face_edges[mesh_.face_first[f] + k];
    for (uint32_t s = mesh_.edge_side_first[e]; s < mesh_.edge_side_first[e + 1]; ++s)
      if (mesh_.edge_sides[s] / 4 != f) fn(mesh_.edge_sides[s]);
  }
  // FaceCurve::extra of the face at position i (of `size` corners) at level r with edge k at e.
  double extra(size_t i, uint32_t size, int measured, int r, int e, uint32_t k) const {
    r = std::min(r, measured);
    if (e >= r) return 0.0;
    return extras_[extra_first_[i] + (size_t(r) * (r - 1) / 2 + size_t(e)) * size + k];
  }
  // The per-face choice at position i: the level minimising the face's error plus lambda x its
  // own samples.
  int own_choice(size_t i, double lambda) const {
    const double* e = &error_[error_first_[i]];
    const double* w = own_samples_[corner_first_[i + 1] - corner_first_[i] - 3];
    const int hi = int(error_first_[i + 1] - error_first_[i]) - 1;
    int best = 0;
    double best_cost = INFINITY;
    for (int r = 0; r <= hi; ++r) {
      const double cost = e[r] + lambda * w[r];
      if (cost < best_cost) best_cost = cost, best = r;
    }
    return best;
  }
  // The estimated error of the face at position i with its edges at the levels of their faces;
  // adds its interior's samples and those of the edges it is the first side of to *count.
  double face_tally(size_t i, uint64_t* count) const {
    const uint32_t f = face_[i], first = corner_first_[i], size = corner_first_[i + 1] - first;
    const int r = r_[f], hi = info_[f].hi;
    double e = error_[error_first_[i] + std::min(r, hi)];
    uint64_t n = interior_count(size, level_segments(r));
    for (uint32_t k = 0; k < size; ++k) {
      int level = r;
      for_each_other(i, k, [&](uint32_t side) { level = std::min<int>(level, r_[side / 4]); });
      if (r <= hi) e += extra(i, size, info_[f].measured, r, level, k);
      if (owner_[first + k]) n += level_segments(level) - 1;
    }
    *count += n;
    return e;
  }
  // One step of coordinate descent on the face at position i: of its level and the two beside
  // it, the one with the lowest error of the face and its edge neighbours plus lambda x the
  // samples of its interior and edges (what does not depend on its level is left out). One level
  // up or down per sweep: the per-face choice is already near. `step` counts the colours swept in
  // this solve; `previous` (0: none) is the step this face was last visited at: where neither it
  // nor a neighbour moved since, it would choose as then, to stay.
  void sweep_face(size_t i, double lambda, uint32_t step, uint32_t previous, std::vector<Side>& sides) {
    const uint32_t f = face_[i], first = corner_first_[i], size = corner_first_[i + 1] - first;
    const double* error = &error_[error_first_[i]];
    // Per edge: the lowest level of the other faces on it, and those of them whose error depends
    // on the edge's level (measured below their level, at most their cap).
    int lowest[4];
    size_t side_end[4];
    sides.clear();
    bool changed = previous == 0 || moved_[f] == previous;
    for (uint32_t k = 0; k < size; ++k) {
      int level = kMaxLevel;
      for_each_other(i, k, [&](uint32_t side) {
        changed |= moved_[side / 4] > previous;
        const Info& info = info_[side / 4];
        const int rg = r_[side / 4], mg = std::min<int>(rg, info.measured);
        level = std::min(level, rg);
        if (mg > 0 && rg <= info.hi) sides.push_back(Side{info.position, info.size, side % 4, rg, mg});
      });
      lowest[k] = level, side_end[k] = sides.size();
    }
    if (!changed) return;
    const int r0 = r_[f], hi = info_[f].hi, measured = info_[f].measured;
    int best = r0;
    double best_cost = INFINITY;
    for (int r = std::max(0, r0 - 1); r <= std::min(hi, r0 + 1); ++r) {
      double cost = error[r] + lambda * double(interior_count(size, level_segments(r)));
      size_t s = 0;
      for (uint32_t k = 0; k < size; ++k) {
        const int level = std::min(r, lowest[k]);
        cost += extra(i, size, measured, r, level, k) + lambda * double(level_segments(level) - 1);
        for (; s < side_end[k]; ++s)
          if (level < sides[s].measured) cost += extra(sides[s].position, sides[s].size, sides[s].measured, sides[s].r, level, sides[s].k);
      }
      if (cost < best_cost) best_cost = cost, best = r;
    }
    if (best != r0) r_[f] = uint8_t(best), moved_[f] = step;
  }

  const Mesh& mesh_;
  int threads_;
  std::vector<uint8_t> r_;                 // per face: its level
  std::vector<uint32_t> moved_;            // per face: the sweep step it last moved at (0: none)
  std::vector<Info> info_;                 // per face
  std::vector<uint32_t> face_;             // per position: the face
  std::vector<uint32_t> colour_first_;     // the free faces' positions, colour by colour
  std::vector<uint32_t> corner_first_;     // per position, into other_ and owner_
  std::vector<uint32_t> error_first_;      // per position, into error_ (hi + 1 levels)
  std::vector<double> error_;
  std::vector<size_t> extra_first_;        // per position, into extras_
  std::vector<double> extras_;             // FaceCurve::extra(r, e, k) for 1 <= r <= measured, e < r
  std::vector<uint32_t> other_;            // per position corner: the other side g * 4 + k of its edge
  std::vector<uint8_t> owner_;             // per position corner: its edge's first side
  double own_samples_[2][kMaxLevel + 1];
  double texels_ = 0, inert_error_ = 0;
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
  Curves curves(F);
  const JudgedPlans judged_plans;
  // Chunks of Curves::kChunk faces: the scratch (and its lattice-sized arrays) is made once per
  // chunk, and the chunk's values go to its own array.
  parallel_for(F, Curves::kChunk, o.threads, [&](size_t begin, size_t end) {
    CurveScratch scratch;
    const double represented = represented_error(o);
    std::vector<double>& values = curves.values[begin / Curves::kChunk];
    for (size_t f = begin; f < end && !progress.cancelled(); ++f) {
      const Image& image = images[mesh.face_image[f]];
      curves.head[f] = face_curve(mesh, f, images, density_level(mesh, f, image, o), represented, judged_plans, scratch, values);
      // parallel_for reports once per chunk, and a chunk of faces of many texels takes seconds
      // (tests/python/test_robustness.py's Ctrl-C case: 2.6 s for its first 64 faces, 5.5-6.6 s
      // under load): after such a face the callback gets its chance (a cancel, Python's Ctrl-C)
      // mid-chunk. report() throttles itself; the fraction is the chunk's start.
      if (curves.head[f].texels >= kPollTexels) progress.report(begin, F);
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
  constexpr size_t kChunk = 4096;   // fixed chunks: the sum below does not depend on the threads
  std::vector<double> judged((F + kChunk - 1) / kChunk, 0.0);
  parallel_for(F, kChunk, o.threads, [&](size_t begin, size_t end) {
    double sum = 0;
    for (size_t f = begin; f < end; ++f) {
      const FaceCurve& c = curves.head[f];
      if (c.unknown || (o.policy == Policy::Auto && o.density_scale > 1 && c.texels < kJudgedTexels))
        held[f] = density_level(mesh, f, images[mesh.face_image[f]], o), top[f] = uint8_t(held[f]);
      else
        sum += std::max(c.texels, kJudgedTexels), top[f] = uint8_t(c.hi);
    }
    judged[begin / kChunk] = sum;
  });
  double judged_texels = 0;
  for (const double t : judged) judged_texels += t;
  Allocation alloc(mesh, curves, held, o.threads);
  // The estimate's squared error against texture_error's on the area result, measured on spot
  // and blub (bench/allocation.py prints both): kCalibration x estimate = measured.
  const double budget = o.target_rmse * o.target_rmse * 3.0 * alloc.texels() / kCalibration;
  // Auto's budget counts the judged faces' texels; the held faces' samples come on top.
  double max_samples = INFINITY;
  if (o.policy == Policy::Auto) {
    double held_samples;  // the held faces at their levels, the others at r = 0 (before any solve)
    alloc.tally(&held_samples);
    max_samples = o.sample_budget * judged_texels + held_samples;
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
