// The area sampler (SPEC 4) and the hat-function integrals that fit shares.
//
// SPEC 4 first describes area as the plain average of the texture over each sample's hat
// function, c_k = (integral hat_k T dA) / (integral hat_k dA). That average smooths the texture
// once more on top of the linear reconstruction, and on spot it comes out worse than point
// sampling at every r (texture-space RMSE 25.3 vs 22.8 at r = 0, 3.11 vs 2.38 at r = 4). So the
// area sampler starts from the point samples c and adds the hat average of what they miss:
//     c_k += (integral hat_k (T - I c) dA) / (integral hat_k dA),
// with I c the linear interpolation of c: one Jacobi step of the L2 projection M c = b, the
// residual integrated by the same quadrature as the mass, so a texture that the lattice
// represents exactly (affine over each face) gives a zero residual and stays exact with any
// quadrature rule. It keeps the average's anti-aliasing (detail between the samples enters
// through the residual) and beats point at every r on spot.
#include <algorithm>
#include <memory>
#include <type_traits>

#include "big_buffer.h"
#include "normal_map.h"
#include "sampling.h"
#include "texel_fetch.h"

namespace meshcolors {

namespace {

// A float buffer that grows and is never zero-filled (std::vector's resize fills).
struct Scratch {
  std::unique_ptr<float[]> data;
  size_t size = 0;
  float* get(size_t n) {
    if (n > size) data.reset(new float[n]), size = n;
    return data.get();
  }
  // Frees a buffer past `keep` floats: a per-thread scratch outlives the call on the calling
  // thread, and one face at the top level (r = 10: 525 k slots, 36 bytes each over the three: 19 MB)
  // should not stay held by the host process after it.
  void trim(size_t keep) {
    if (size > keep) data.reset(), size = 0;
  }
};

// integrate_face's residual integrals on a triangle whose footprint lies inside the image
// (face_inside): the same points, weights and sums as for_each_quadrature_point's triangle walk
// with fetch_bilinear, in a straight loop per cell (the three slots' values and sums held in
// locals, each cell's sums added to its slots once). num and den are overwritten (no zero fill
// needed before). Returns false, doing nothing, for a face that is not inside. Encoded: the taps
// of an image that filters_encoded (InsideTaps4<true>: its encoded copy, each tap decoded).
template <bool Encoded>
bool residual_triangle_inside(const Mesh& mesh, size_t f, uint32_t S, const Image& image, const SampleOptions& options,
                              const TexelFrame& frame, const std::vector<QuadPoint>& rule, const float* base,
                              float* num, float* den, double weight_scale) {
  glm::vec2 c[3];
  for (uint32_t k = 0; k < 3; ++k) {
    const float* t = mesh.uv(mesh.corner(f, k));
    frame.local(image, t[0], t[1], &c[k].x, &c[k].y);
  }
  if (!corners_inside(image, frame, c, 3)) return false;
  const int64_t origin = frame.y0 * image.width + frame.x0;
  const glm::vec2 t0 = c[0], t1 = c[1] - c[0], t2 = c[2] - c[0];
  const float invS = 1.0f / float(S);
  const double cell_area =
      std::max(weight_scale * area_element(mesh, f, 0, 0, options.weighting, image) / (2.0 * S * S), 1e-30);
  const size_t Q = rule.size();
  if (Q == 1) {
    // The centroid rule (every cell at most a texel across: the density policy's case): the
    // hat values and the weight are the same for every cell, so only the tap and the slot
    // values change per cell (230 -> ~80 instructions per cell on spot).
    const QuadPoint q = rule[0];
    const float phi0 = 1 - q.s - q.t, phi1 = q.s, phi2 = q.t;
    const float wf = float(cell_area * q.w), w0 = wf * phi0, w1 = wf * phi1, w2 = wf * phi2;
    // Row j of cells: up-cell i has slots (B_i, B_i+1, T_i), the inverted cell i (T_i+1, T_i,
    // B_i+1), with B the slots of row j and T those of row j + 1. Walking i, each slot's sums
    // stay in registers until its last cell in the row (B_i after up-cell i, T_i after down-cell
    // i) and each slot value is loaded once. At the centroid every hat is 1/3 (the third one
    // 1 - 2/3 in float, 3e-8 off, far below the exactness tests' 2e-6), so the three slots share
    // one weight, applied at the flush: ~100 -> ~60 instructions per cell on spot.
    const float third = q.s;
    const f4 W = {w1, w1, w1, w1};
    const glm::vec2 dx = invS * t1, dy = invS * t2;
    const glm::vec2 up_offset = q.s * dx + q.t * dy, down_offset = dx + dy - up_offset;
    const f4 zero = {0, 0, 0, 0};
    (void)phi0, (void)phi2, (void)w0, (void)w2;
    // The sums of the hat weights are the same w1 terms in the same order for every row, so
    // they are taken once: d1 = w1, d2 = w1 + w1, d3 = d2 + w1 (a slot's first cell in a row
    // adds d1, later ones d3, ...; what the per-cell adds gave, bit for bit).
    const float d1 = w1, d2 = d1 + w1, d3 = d2 + w1;
    // The taps four cells at a time (fetch_inside_x4 at the same points, corner + offset; with
    // the indices in lanes this now beats the scalar taps), then consumed cell by cell as before:
    // with d1..d3, the branch-free full groups and row 0 apart, the area call on spot at density,
    // 1 thread, went 868.3 M -> 682.0 M instructions (bench/kernels.py; with the point changes).
    const InsideTaps4<Encoded> x4(image, origin);
    const f4 lane = {0, 1, 2, 3};
    // Row j of cells; row 0 (its B slots written, not added to) as its own instance, so the
    // per-cell stores carry no branch on it.
    auto cell_row = [&](uint32_t j, auto first_row) __attribute__((always_inline)) {
      const uint32_t cells = S - j;  // up-cells in the row; cells - 1 down-cells
      float* nb = num + 4 * slot_index(3, S, 0, j);
      float* nt = num + 4 * slot_index(3, S, 0, j + 1);
      float* db = den + slot_index(3, S, 0, j);
      float* dt = den + slot_index(3, S, 0, j + 1);
      const float* bb = base + 4 * slot_index(3, S, 0, j);
      const float* bt = base + 4 * slot_index(3, S, 0, j + 1);
      const glm::vec2 row = t0 + float(j) * dy;
      f4 Bi = load4(bb), Ti = load4(bt);
      f4 accB = zero, accT = zero;  // unweighted sums for B_i and T_i so far
      // Row j's B slots were written by row j - 1 (its T slots) and are added to; its T slots
      // (and row 0's B slots) are written here first, as 0 + sum (what the zero fill and the add
      // gave): no fill.
      const f4 last = zero + float(cells - 1);
      for (uint32_t i0 = 0; i0 < cells; i0 += 4) {
        // Up-cell i's point corner_i + up_offset, down-cell i's corner_i + down_offset (lanes
        // past the row's last cell repeat its up point, inside the face; not used).
        f4 I = float(i0) + lane;
        const i4 down = I < last;
        I = I < last ? I : last;
        const f4 cx = row.x + I * dx.x, cy = row.y + I * dx.y;
        const f4 ux = cx + up_offset.x, uy = cy + up_offset.y;
        f4 U[4], D[4];
        x4(ux, uy, U);
        x4(down ? cx + down_offset.x : ux, down ? cy + down_offset.y : uy, D);
        // Cell i: has_down and first (i == 0) are constants in the full groups' calls, so the
        // hat-weight sums and the branches fold away there.
        auto cell = [&](uint32_t i, f4 u, f4 d, bool has_down, bool first) __attribute__((always_inline)) {
          const f4 Bn = load4(bb + 4 * (i + 1));
          const f4 vu = u - third * ((Bi + Bn) + Ti);
          accB += vu;
          f4 accBn = vu, accTn = zero, Tn = zero;
          accT += vu;
          if (has_down) {
            Tn = load4(bt + 4 * (i + 1));
            const f4 vd = d - third * ((Tn + Ti) + Bn);
            accTn = vd;
            accT += vd;
            accBn += vd;
          }
          const float dB = first ? d1 : d3, dT = first ? (has_down ? d2 : d1) : (has_down ? d3 : d2);
          if (first_row) store4(nb + 4 * i, zero + W * accB), db[i] = 0.0f + dB;
          else store4(nb + 4 * i, load4(nb + 4 * i) + W * accB), db[i] += dB;
          store4(nt + 4 * i, zero + W * accT), dt[i] = 0.0f + dT;
          Bi = Bn, Ti = Tn, accB = accBn, accT = accTn;
        };
        if (i0 > 0 && i0 + 4 < cells) {  // four cells, each with its down-cell
          cell(i0, U[0], D[0], true, false), cell(i0 + 1, U[1], D[1], true, false);
          cell(i0 + 2, U[2], D[2], true, false), cell(i0 + 3, U[3], D[3], true, false);
          continue;
        }
        const uint32_t n = std::min<uint32_t>(4, cells - i0);
        for (uint32_t k = 0; k < n; ++k) cell(i0 + k, U[k], D[k], i0 + k + 1 < cells, i0 + k == 0);
      }
      if (first_row) store4(nb + 4 * cells, zero + W * accB), db[cells] = 0.0f + d1;  // the row's last B slot
      else store4(nb + 4 * cells, load4(nb + 4 * cells) + W * accB), db[cells] += d1;
    };
    cell_row(0, std::true_type{});
    for (uint32_t j = 1; j < S; ++j) cell_row(j, std::false_type{});
    return true;
  }
  // More points per cell (a cell wider than a texel: the auto policy's coarse faces; on spot
  // 2.16 M points in 37.7 k cells of 4,926 faces, ~5 per stored sample). What every cell shares is taken out of the cell loop: the
  // points' hat values and weights (one list, broadcast to vectors), and the weights' sums per
  // slot (the same sums in the same order for every cell); the points are tapped four at a time
  // (fetch_inside_x4). Each point's residual and its sums are the same operations in the same
  // order as before, so the same values (spot at auto levels, 1 thread, the whole area call:
  // 448.8 M -> 387.2 M instructions with the tables' growth below, bench/kernels.py --policy auto).
  // Kept out of line: inlined here, it changed GCC's inlining of the centroid loop above
  // (+33 M instructions on spot at density).
  auto multi = [&]() __attribute__((noinline)) {
    std::fill(num, num + 4 * slot_count(3, S), 0.0f);
    const InsideTaps4<Encoded> x4(image, origin);
    std::fill(den, den + slot_count(3, S), 0.0f);
    const size_t Q4 = (Q + 3) / 4 * 4;
    // What depends on the rule alone (hat values, positions) is kept per thread and rule (cell_rule
    // keeps its rules for the thread's life, so their addresses name them). A rule of equal weights (cell_rule's centroid rules)
    // gives every point the weight wf = float(cell_area * w), so w_k = wf * phi_k is one multiply in
    // the point loop and the sums d one vector add a point, instead of a table of six broadcasts
    // per point rebuilt for every face (on spot at auto levels that rebuild was ~77 M of the area
    // call's 344 M instructions). Same products and sums in the same order, so the same values.
    struct RuleCache {
      const QuadPoint* key = nullptr;
      size_t size = 0;
      bool uniform = false;
      std::vector<f4> phi;  // per point: phi0, phi1, phi2 (broadcast), {phi0, phi1, phi2, 0}
      std::vector<float> ps, pt;
    };
    thread_local std::vector<std::unique_ptr<RuleCache>> caches;  // one per rule (a few subdivisions)
    RuleCache* found = nullptr;
    for (auto& c : caches)
      if (c->key == rule.data() && c->size == Q) found = c.get();
    if (!found) caches.push_back(std::make_unique<RuleCache>()), found = caches.back().get();
    RuleCache& cache = *found;
    if (cache.key != rule.data() || cache.size != Q) {
      cache.key = rule.data(), cache.size = Q, cache.uniform = true;
      cache.phi.resize(4 * Q), cache.ps.resize(Q4), cache.pt.resize(Q4);
      for (size_t q = 0; q < Q; ++q) {
        const QuadPoint& p = rule[q];
        const float phi0 = 1 - p.s - p.t, phi1 = p.s, phi2 = p.t;
        cache.phi[4 * q] = f4{phi0, phi0, phi0, phi0}, cache.phi[4 * q + 1] = f4{phi1, phi1, phi1, phi1};
        cache.phi[4 * q + 2] = f4{phi2, phi2, phi2, phi2}, cache.phi[4 * q + 3] = f4{phi0, phi1, phi2, 0};
        cache.ps[q] = p.s, cache.pt[q] = p.t;
        cache.uniform = cache.uniform && p.w == rule[0].w;
      }
      for (size_t q = Q; q < Q4; ++q) cache.ps[q] = rule[0].s, cache.pt[q] = rule[0].t;  // taps not used: a point of the cell
    }
    const float* ps = cache.ps.data();
    const float* pt = cache.pt.data();
    float d[3] = {0, 0, 0};
    // The cell walk; weight(e, q, k) is point q's w_k (e: its hat values in the cache).
    auto walk = [&](const auto& weight) {
      for (uint32_t j = 0; j < S; ++j) {
        const uint64_t row = slot_index(3, S, 0, j), next = slot_index(3, S, 0, j + 1);
        for (uint32_t i = 0; i + j < S; ++i) {
          for (int inverted = 0; inverted < 2; ++inverted) {
            if (inverted && i + j + 2 > S) continue;
            uint64_t sl[3];
            if (!inverted) sl[0] = row + i, sl[1] = row + i + 1, sl[2] = next + i;
            else sl[0] = next + i + 1, sl[1] = next + i, sl[2] = row + i + 1;
            const float ci = inverted ? float(i + 1) : float(i), cj = inverted ? float(j + 1) : float(j);
            const float sign = inverted ? -invS : invS;
            const glm::vec2 o = t0 + (ci * invS) * t1 + (cj * invS) * t2;
            const glm::vec2 a = sign * t1, b = sign * t2;
            const f4 B0 = load4(base + 4 * sl[0]), B1 = load4(base + 4 * sl[1]), B2 = load4(base + 4 * sl[2]);
            f4 acc0 = {0, 0, 0, 0}, acc1 = acc0, acc2 = acc0;
            for (size_t q0 = 0; q0 < Q; q0 += 4) {
              const f4 S4 = load4(ps + q0), T4 = load4(pt + q0);
              f4 tap[4];
              const f4 X = (o.x + S4 * a.x) + T4 * b.x, Y = (o.y + S4 * a.y) + T4 * b.y;
              x4(X, Y, tap);
              const size_t n = std::min<size_t>(4, Q - q0);
              for (size_t k = 0; k < n; ++k) {
                const size_t q = q0 + k;
                const f4* e = cache.phi.data() + 4 * q;
                const f4 v = ((tap[k] - e[0] * B0) - e[1] * B1) - e[2] * B2;
                acc0 += weight(e, q, 0) * v, acc1 += weight(e, q, 1) * v, acc2 += weight(e, q, 2) * v;
              }
            }
            store4(num + 4 * sl[0], load4(num + 4 * sl[0]) + acc0);
            store4(num + 4 * sl[1], load4(num + 4 * sl[1]) + acc1);
            store4(num + 4 * sl[2], load4(num + 4 * sl[2]) + acc2);
            den[sl[0]] += d[0], den[sl[1]] += d[1], den[sl[2]] += d[2];
          }
        }
      }
    };
    if (cache.uniform) {
      const float wf = float(cell_area * rule[0].w);
      f4 D = {0, 0, 0, 0};
      for (size_t q = 0; q < Q; ++q) D += wf * cache.phi[4 * q + 3];  // lane k: d[k] += wf * phi_k
      d[0] = D[0], d[1] = D[1], d[2] = D[2];
      walk([wf](const f4* e, size_t, int k) { return wf * e[k]; });
    } else {
      thread_local std::vector<f4> table;  // per point: w0, w1, w2 (broadcast)
      if (table.size() < 3 * Q) table.resize(3 * Q);  // grown only: a resize up zero-fills
      for (size_t q = 0; q < Q; ++q) {
        const QuadPoint& p = rule[q];
        const float phi0 = 1 - p.s - p.t, phi1 = p.s, phi2 = p.t;
        const float wf = float(cell_area * p.w);
        const float w0 = wf * phi0, w1 = wf * phi1, w2 = wf * phi2;
        table[3 * q] = f4{w0, w0, w0, w0}, table[3 * q + 1] = f4{w1, w1, w1, w1}, table[3 * q + 2] = f4{w2, w2, w2, w2};
        d[0] += w0, d[1] += w1, d[2] += w2;
      }
      const f4* w = table.data();
      walk([w](const f4*, size_t q, int k) { return w[3 * q + k]; });
    }
  };
  multi();
  return true;
}

// The slot index of each of a face's boundary slots k * S + pos (edge_point, then slot_index),
// for `size` corners at S segments: built once per thread and level, so the area pass's two walks
// over the boundary slots (their values in, their sums out) index a table instead of redoing the
// lattice arithmetic per slot (~30 instructions a slot on spot).
const uint32_t* boundary_slot_table(uint32_t size, uint32_t S) {
  thread_local std::vector<uint32_t> tables[2][32];
  std::vector<uint32_t>& t = tables[size == 3 ? 0 : 1][__builtin_ctz(S)];
  if (t.empty()) {
    t.resize(size_t(size) * S);
    for (uint32_t k = 0; k < size; ++k)
      for (uint32_t pos = 0; pos < S; ++pos) {
        uint32_t i, j;
        edge_lattice(size, S, k, pos, &i, &j);
        t[size_t(k) * S + pos] = uint32_t(slot_index(size, S, i, j));
      }
  }
  return t.data();
}

}  // namespace

void integrate_face(const Mesh& mesh, size_t f, uint32_t S, const Image& image, const SampleOptions& options,
                    const float* base, float* num, float* den, double weight_scale) {
  const uint32_t size = mesh.face_size(f);
  const uint64_t n_slots = slot_count(size, S);
  // Plain averages need the hat's shape resolved; residuals vanish on the lattice, centroids do.
  const QuadratureRule rule = face_rule(mesh, f, S, image, options, base == nullptr);
  const float* t0 = mesh.uv(mesh.corner(f, 0));
  const TexelFrame frame = texel_frame(image, t0[0], t0[1]);
  // (The triangle fast path taps ordinary and encoded images: a normal map's taps are decoded
  // below. Its per-cell sums round otherwise than the walk's: encoded colors within 1.4e-6 (area)
  // and 2.2e-6 (fit) of 05e01a9's on spot, blub and blub-quad, the texture RMSE the same to 6
  // digits and the sample counts unchanged, for spot's encoded area at density 2,721.7M ->
  // 1,137.6M instructions, 1 thread, bench/kernels.py --filter-space encoded.)
  if (size == 3 && base && image.normal_map == NormalMap::None &&
      (filters_encoded(image)
           ? residual_triangle_inside<true>(mesh, f, S, image, options, frame, *rule.points, base, num, den, weight_scale)
           : residual_triangle_inside<false>(mesh, f, S, image, options, frame, *rule.points, base, num, den,
                                             weight_scale)))
    return;
  std::fill(num, num + 4 * n_slots, 0.0f);
  std::fill(den, den + n_slots, 0.0f);
  float c[4];
  // A point's residual (tap c minus the base's interpolation) and its sums into the slots.
  auto add = [&](const uint64_t* slots, const float* phi, int count, double w, float* c) {
    if (base)
      for (int k = 0; k < count; ++k)
        for (int ch = 0; ch < 4; ++ch) c[ch] -= phi[k] * base[4 * slots[k] + ch];
    const float wf = float(w);
    for (int k = 0; k < count; ++k) {
      const float wk = wf * phi[k];
      float* out = num + 4 * slots[k];
      for (int ch = 0; ch < 4; ++ch) out[ch] += wk * c[ch];
      den[slots[k]] += wk;
    }
  };
  if (image.normal_map == NormalMap::None && filters_encoded(image)) {
    glm::vec2 corners[4];
    face_texel_corners(mesh, f, image, corners);  // the same frame as `frame`
    if (corners_inside(image, frame, corners, size)) {
      // An encoded quad (or a triangle without a base) inside the image: the walk's points and
      // sums, in its order, with the taps four points at a time (InsideTaps4: the inside
      // kernels and decode_encoded_x4, the same tap values), each point's sums added once its
      // four are tapped: the same values.
      const InsideTaps4<true> x4(image, frame.y0 * image.width + frame.x0);
      struct Pending {
        uint64_t slots[4];
        float phi[4];
        double w;
        int count;
      } pending[4];
      f4 X = {0, 0, 0, 0}, Y = X;
      int n = 0;
      auto flush = [&]() {
        for (int k = n; k < 4; ++k) X[k] = X[0], Y[k] = Y[0];  // unused lanes: the first point
        f4 taps[4];
        x4(X, Y, taps);
        for (int k = 0; k < n; ++k) {
          store4(c, taps[k]);
          add(pending[k].slots, pending[k].phi, pending[k].count, pending[k].w, c);
        }
        n = 0;
      };
      for_each_quadrature_point(mesh, f, S, *rule.points, options.weighting, image, frame,
                                [&](const uint64_t* slots, const float* phi, int count, double w, float lx, float ly,
                                    float, float) {
        Pending& p = pending[n];
        for (int k = 0; k < count; ++k) p.slots[k] = slots[k], p.phi[k] = phi[k];
        p.w = w, p.count = count;
        X[n] = lx, Y[n] = ly;
        if (++n == 4) flush();
      }, weight_scale);
      if (n) flush();
      return;
    }
  }
  // A normal map decodes each tap in the face's tangent frame (before the base is subtracted:
  // the base is already decoded); the branch is per face, ordinary images decode nothing.
  auto integrate = [&](const auto& decode) {
    for_each_quadrature_point(mesh, f, S, *rule.points, options.weighting, image, frame,
                              [&](const uint64_t* slots, const float* phi, int count, double w, float lx, float ly,
                                  float x, float y) {
      fetch_bilinear(image, frame, lx, ly, c);
      decode(x, y, c);
      add(slots, phi, count, w, c);
    }, weight_scale);
  };
  if (image.normal_map == NormalMap::Tangent) integrate(TangentDecode{face_tangent_frame(mesh, f)});
  else integrate(NoDecode{});
}

void hat_integrals(SampleContext& ctx, const float* base_slots, std::vector<float>& b, std::vector<float>& mass) {
  const size_t F = ctx.mesh.face_count();
  std::vector<float> num(4 * ctx.slot_total()), den(ctx.slot_total());
  ctx.progress.phase(0.0, 1.0);
  parallel_for(F, 16, ctx.threads, [&](size_t begin, size_t end) {
    for (size_t f = begin; f < end; ++f)
      integrate_face(ctx.mesh, f, level_segments(ctx.colors.face_r[f]), ctx.images[ctx.mesh.face_image[f]], ctx.options,
                     base_slots ? base_slots + 4 * ctx.offsets[f] : nullptr, num.data() + 4 * ctx.offsets[f],
                     den.data() + ctx.offsets[f], ctx.weight_scale);
  }, &ctx.progress);
  ctx.progress.check();
  const size_t N = ctx.colors.sample_count();
  b.assign(4 * N, 0.0f);
  mass.assign(N, 0.0f);
  gather_from_slots(ctx.mesh, ctx.colors, ctx.offsets, ctx.gather, num.data(), b.data(), ctx.threads, 4);
  gather_from_slots(ctx.mesh, ctx.colors, ctx.offsets, ctx.gather, den.data(), mass.data(), ctx.threads, 1);
}

std::vector<float> sample_area(SampleContext& ctx, std::vector<float>* residual, std::vector<float>* mass_out) {
  // The seam's point colors first; then one pass over the faces: each face taps its interior
  // point colors (into a local buffer, fused with the integration: the storage's interior is
  // written once, not written by a point pass and read back), takes the seam's, integrates the
  // residual and writes its interior samples (they belong to it alone; fit gets the point colors
  // and the residual and mass instead); the boundary slots' integrals go to the compact boundary
  // buffer and are gathered per seam sample after.
  point_seam(ctx);
  const Mesh& mesh = ctx.mesh;
  MeshColors& colors = ctx.colors;
  const size_t F = mesh.face_count(), N = colors.sample_count();
  const uint64_t NB = colors.face_base();
  std::vector<float> point;
  const bool fit = residual || mass_out;
  std::vector<float> r, mass;
  if (fit) {  // fit's working vectors, advised for huge pages before the assign touches them
    r.reserve(4 * N), mass.reserve(N);
    advise_huge_pages(r.data(), 16 * N), advise_huge_pages(mass.data(), 4 * N);
    r.assign(4 * N, 0.0f), mass.assign(N, 0.0f);
  }
  const std::vector<uint64_t> first = boundary_offsets(mesh, colors);
  std::unique_ptr<float[]> bnum(new float[4 * first.back() + 4]), bden(new float[first.back() + 1]);
  float* c = colors.colors.data();
  // The clamp (ctx.clamp): per channel, NaN to lo; changed channels counted per chunk and summed
  // in chunk order, so the count does not depend on the thread count.
  const bool clamp = ctx.clamp && !fit;
  const f4 L = load4(ctx.clamp_lo), H = load4(ctx.clamp_hi);
  typedef int i4 __attribute__((vector_size(16)));
  // With lo < hi in every channel, v > lo ? (v < hi ? v : hi) : lo is min(max(v, lo), hi) as
  // max4 and min4 (simd4.h) give them, bit for bit (NaN included): 2 instructions a sample, not 6.
  const bool ordered = L[0] < H[0] && L[1] < H[1] && L[2] < H[2] && L[3] < H[3];
  auto put = [&](float* dst, f4 v, i4& changed, auto fast) {
    if (clamp) {
      const f4 w = fast ? min4(max4(v, L), H) : v > L ? (v < H ? v : H) : L;
      changed -= w != v;
      v = w;
    }
    store4(dst, v);
  };
  auto total = [](i4 n) { return size_t(n[0]) + size_t(n[1]) + size_t(n[2]) + size_t(n[3]); };
  const size_t grain = 16;
  std::vector<size_t> counts((F + grain - 1) / grain + 1, 0);
  ctx.progress.phase(0.0, 1.0);
  parallel_for(F, grain, ctx.threads, [&](size_t begin, size_t end) {
    // Per-thread scratch, reused across chunks and calls and never zeroed (each face writes
    // every slot it reads): the vectors per chunk were grown (and zero-filled) 366 times per call
    // on spot at density, ~40 M instructions.
    thread_local Scratch base, num, den;
    i4 changed = {0, 0, 0, 0};
    for (size_t f = begin; f < end; ++f) {
      const uint32_t size = mesh.face_size(f), S = level_segments(colors.face_r[f]);
      const uint64_t n_slots = slot_count(size, S), interior = NB + colors.face_first[f];
      float* bs = base.get(4 * n_slots);
      float* ns = num.get(4 * n_slots);
      float* ds = den.get(n_slots);
      // The face's slot values: the interior point taps straight into their slots, the
      // boundary ones as slot_value gives them.
      point_taps(mesh, colors, ctx.images, f, bs, nullptr, true);
      const uint32_t* bslot = boundary_slot_table(size, S);
      boundary_values(mesh, colors, f, c, [&](uint32_t k, uint32_t pos, const float* v) {
        store4(bs + 4 * bslot[k * S + pos], load4(v));
      });
      integrate_face(mesh, f, S, ctx.images[mesh.face_image[f]], ctx.options, bs, ns, ds, ctx.weight_scale);
      float* bn = bnum.get() + 4 * first[f];
      float* bd = bden.get() + first[f];
      float* dst = c + 4 * interior;
      for (uint32_t j = 1; j + 1 <= S; ++j) {
        const uint32_t row = size == 3 ? S - j : S;
        const uint64_t slot0 = slot_index(size, S, 1, j);
        const float* p0 = bs + 4 * slot0;
        const float* n0 = ns + 4 * slot0;
        const float* d0 = ds + slot0;
        if (fit) {
          for (uint32_t i = 0; i + 1 < row; ++i, dst += 4) {
            const size_t s = size_t(dst - c) / 4;
            store4(r.data() + 4 * s, load4(n0 + 4 * i));
            mass[s] = d0[i];
            store4(dst, load4(p0 + 4 * i));
          }
          continue;
        }
        auto write = [&](auto fast) {
          for (uint32_t i = 0; i + 1 < row; ++i, dst += 4) {
            const float d = d0[i];
            const f4 p = load4(p0 + 4 * i);
            put(dst, d > 0 ? p + load4(n0 + 4 * i) / d : p, changed, fast);
          }
        };
        if (ordered) write(std::true_type{});
        else write(std::false_type{});
      }
      for (uint32_t b = 0; b < size * S; ++b) {
        const uint32_t slot = bslot[b];
        store4(bn + 4 * b, load4(ns + 4 * slot));
        bd[b] = ds[slot];
      }
    }
    counts[begin / grain] = total(changed);
    // Kept for the next chunk up to a face at r = 9 (131 k slots, ~4.7 MB over the three).
    constexpr size_t kKeepSlots = size_t(1) << 17;
    base.trim(4 * kKeepSlots), num.trim(4 * kKeepSlots), den.trim(kKeepSlots);
  }, &ctx.progress);
  ctx.progress.check();
  // The seam samples: r and mass over [0, NB), then the same Jacobi step as the interior's.
  std::vector<float> seam_r(fit ? 0 : 4 * NB), seam_mass(fit ? 0 : NB);
  float* rn = fit ? r.data() : seam_r.data();
  float* rm = fit ? mass.data() : seam_mass.data();
  gather_boundary_slots(mesh, colors, first, bnum.get(), bden.get(), rn, rm, ctx.threads);
  if (!fit) {
    i4 changed = {0, 0, 0, 0};
    for (uint64_t s = 0; s < NB; ++s) {
      f4 v = load4(c + 4 * s);
      if (rm[s] > 0) v += load4(rn + 4 * s) / rm[s];
      put(c + 4 * s, v, changed, std::false_type{});
    }
    counts.back() = total(changed);
    ctx.clamped = 0;
    for (size_t n : counts) ctx.clamped += n;
  } else {  // fit: the point colors stay in the storage (sample_fit starts from them)
    if (residual) *residual = std::move(r);
    if (mass_out) *mass_out = std::move(mass);
  }
  return point;
}

}  // namespace meshcolors
