// The fit sampler (SPEC 4): the L2-optimal mesh colors, M c = b with M the lattice's mass matrix
// (sparse SPD, applied matrix-free face by face) and b the hat integrals of the texture, solved by
// conjugate gradients preconditioned with the lumped mass D, then clamped to the source images'
// range. Yuksel et al. 2010 fit colors by least squares; CG is the standard solver for mass-matrix
// systems. CG starts from the point colors with area's correction as its first direction (so its
// first iterate is area's, optimally scaled), which makes b - M x free at the start.
//
// One pass over the samples per iteration (issue 13: fit at <= 2x area). CG's vectors (x, r, p,
// Ap: 42 MB each on spot at density) do not fit in cache, so its cost is the passes over them
// (15.5 GB/s on this machine: 2.7 ms per vector read or written). Textbook CG makes two per
// iteration (the product p -> Ap, then x += a p, r -= a Ap and the dots): 12 vector streams.
// Here each iteration's pointwise step (x += a p, r -= a Ap, p = D^-1 r + b p) runs in the same
// face-by-face pass as the next product, on the face's samples while they are in cache. That
// needs b = r'.D^-1 r' / r.D^-1 r before the pass that updates r, so it comes from expanding
// r' = r - a Ap:
//     r'.D^-1 r' = r.D^-1 r - 2a Ap.D^-1 r + a^2 Ap.D^-1 Ap   (likewise r'.r' for the stopping test)
// with the dots of Ap summed in the pass that produced it (all of an iteration's dot products in
// one pass, the aim of Chronopoulos and Gear 1989, "s-step iterative methods for symmetric linear
// systems"). The true r.D^-1 r and r.r of the updated r are summed in the same pass and replace
// the expansion's for a and the next step, so rounding does not accumulate. The last iteration,
// known converged from the expansion, only adds a p to x. Spot at density, 1 thread: a pass is
// ~40 ms (faces 32, the seam's gather 5), the first ~60 (p and Ap page-faulted); fit 0.614 ->
// 0.328 s CPU (area 0.115 s; blub 2.70 -> 1.43 s, area 0.456), same iterations, residuals and
// RMSE (bench/fit_multigrid.py). The rest: area's pass with the residual and mass (~113 ms),
// set-up (~15 ms), the clamp (~7 ms). Not storing the interior's Ap (recomputed from p in the next
// pass, in cache: 2 of the pass's 8 vector streams less) measured slower: 0.315 vs 0.293 s.
//
// Why one grid and no multilevel solver over the mip levels (issue 13 asked for one): the lumped
// mass is spectrally equivalent to M independently of the lattice spacing (D^-1 M has its spectrum
// in [1/4, 1] on flat triangles, so CG gains a factor <= 1/3 per step), and the slow end of that
// spectrum is the oscillating modes, which no coarser lattice represents; the smooth modes a coarse
// grid could correct sit at 1 and go in one step. Measured on spot at density (relative residual
// per iteration from the point colors): 1.8e-3, 3.3e-4, 1.0e-4, 3.0e-5, 9.9e-6, i.e. 0.18..0.33 per
// step, the tolerance 1e-5 in 4 iterations (blub: 5). A cycle costs at least one fine pass (the
// smoother's product) plus the transfers, so it would have to gain more than CG's ~0.3 per pass.
// Measured (bench/fit_multigrid.py, coarse_share): fit's remaining error (converged minus the
// colors after 0..3 iterations), restricted to the r-1 lattice by the mip and interpolated back,
// keeps |e - P R e| / |e| = 0.95, 0.95, 0.96, 0.95 on spot (blub 0.94, 0.92, 0.96, 0.92), where
// white noise gives 0.91 and the fit colors 0.006: with the mip's transfers the coarse lattice
// holds ~10% of the error's energy, so a coarse-grid correction gains little per cycle. Fewer
// iterations cost error on spot (RMSE after 1, 2, 3, 4 iterations: 1.0114, 1.0150, 1.0063,
// 1.0051; blub 0.7090, 0.7314, 0.7282 .. 0.7278 at 5: the 8-bit texture-space RMSE is not the
// L2 error the fit minimizes; bench/fit_multigrid.py prints both). A cheaper in-cache
// preconditioner was tried and measured worse: the Chebyshev degree-1 polynomial in D^-1 M_II on
// each triangle's interior block (SPD; t q(t) in [0.78, 1.22] there) beside plain D^-1 on the
// shared samples took 5 iterations on spot instead of 4 (the two blocks' spectra no longer line
// up). So the cost is the number of mass products (4 to 5) and the passes over the vectors,
// which are what this file keeps small.
#include <algorithm>
#include <array>
#include <cmath>
#include <memory>

#include "big_buffer.h"
#include "sampling.h"
#include "texel_fetch.h"

namespace meshcolors {

namespace {

using Vec4d = std::array<double, 4>;

// The sums one pass collects, per channel. Those of the pointwise step are of the updated r (and
// of the lumped right-hand side on the first pass); the others of the new direction p and Ap = M p.
enum Dot { kRZ, kRR, kBB, kPAP, kAZ, kAIA, kAR, kAA, kDots };
using Dots = std::array<Vec4d, kDots>;
constexpr size_t kBlock = 256;  // samples per float partial sum (then double)

// CG's pointwise step on samples [begin, end), before their product. First pass (first = true):
// `mass` holds the lumped mass, inverted in place, and p = D^-1 r; later: x += a p, r -= a Ap,
// p = D^-1 r + b p. Sums r.D^-1 r, r.r (and on the first pass |D x + r|^2, the lumped b).
// The sums are of sigma r and sigma Ap, sigma a power of two near 1 / (largest lumped mass): r and
// Ap scale with the mass (1e-18 with surface weighting on a mesh 1e-8 across), and their squares
// would underflow float (rr fell below 1e-38 there); scaled, every sum is sigma or sigma^2 times
// the true one, which the ratios CG takes (a, b, |r| / |b|) do not see.
struct Step {
  bool first = true;
  float sigma = 1;
  f4 alpha = {0, 0, 0, 0}, beta = {0, 0, 0, 0};
};
inline void step_samples(const Step& st, size_t begin, size_t end, float* x, float* r, float* inv_mass, float* p,
                         const float* Ap, Dots& d) {
  for (size_t b0 = begin; b0 < end; b0 += kBlock) {  // float sums per block, double across blocks
    f4 rz = {0, 0, 0, 0}, rr = rz, bb = rz;
    for (size_t s = b0, b1 = std::min(end, b0 + kBlock); s < b1; ++s) {
      f4 R = load4(r + 4 * s), P;
      float inv;
      if (st.first) {
        const float m = inv_mass[s];
        inv = m > 0 ? 1.0f / m : 0.0f;
        inv_mass[s] = inv;
        const f4 lumped = st.sigma * (m * load4(x + 4 * s) + R);
        bb += lumped * lumped;
        P = R * inv;
      } else {
        inv = inv_mass[s];
        const f4 Po = load4(p + 4 * s);
        store4(x + 4 * s, load4(x + 4 * s) + st.alpha * Po);
        R -= st.alpha * load4(Ap + 4 * s);
        store4(r + 4 * s, R);
        P = R * inv + st.beta * Po;
      }
      store4(p + 4 * s, P);
      const f4 Rs = st.sigma * R;
      rz += Rs * (R * inv), rr += Rs * Rs;
    }
    for (int c = 0; c < 4; ++c) d[kRZ][c] += rz[c], d[kRR][c] += rr[c], d[kBB][c] += bb[c];
  }
}

// The dots of the new direction on samples [begin, end), once their Ap is complete.
inline void direction_dots(float sigma, size_t begin, size_t end, const float* r, const float* inv_mass,
                           const float* p, const float* Ap, Dots& d) {
  for (size_t b0 = begin; b0 < end; b0 += kBlock) {
    f4 pap = {0, 0, 0, 0}, az = pap, aia = pap, ar = pap, aa = pap;
    for (size_t s = b0, b1 = std::min(end, b0 + kBlock); s < b1; ++s) {
      const f4 A0 = load4(Ap + 4 * s), A = sigma * A0, R = load4(r + 4 * s), AI = A * inv_mass[s];
      pap += load4(p + 4 * s) * A, az += AI * R, aia += AI * A0, ar += A * (sigma * R), aa += A * A;
    }
    for (int c = 0; c < 4; ++c)
      d[kPAP][c] += pap[c], d[kAZ][c] += az[c], d[kAIA][c] += aia[c], d[kAR][c] += ar[c], d[kAA][c] += aa[c];
  }
}

// Per-solve buffers of the product: the compact boundary slots (boundary_slots.cpp) that carry
// each face's boundary results to the shared vertex and edge samples.
struct Boundary {
  std::vector<uint64_t> first;   // boundary_offsets()
  std::vector<float> out, zero;  // 4 per boundary slot: the products; 1 per slot: zeros (no mass)
  std::vector<float> den;        // gather_boundary_slots' mass output, unused
  Boundary(const Mesh& mesh, const MeshColors& colors)
      : first(boundary_offsets(mesh, colors)), zero(first.back()), den(colors.face_base()) {
    out.reserve(4 * first.back());
    advise_huge_pages(out.data(), 16 * first.back());
    out.resize(4 * first.back());
  }
};

// Face f's part of Ap = M p: its interior samples' products into Ap (they belong to it alone), its
// boundary slots' into b.out; `in` and `out` are the thread's buffers. Triangles (flat: every cell
// has the mass A/12 [2 1 1; 1 2 1; 1 1 2]) as a stencil over the interior, the cells along the
// boundary one by one; quads cell by cell with the Gauss rule.
void face_product(SampleContext& ctx, size_t f, const float* p, float* Ap, Boundary& b, std::vector<float>& in,
                  std::vector<float>& out) {
  const Mesh& mesh = ctx.mesh;
  const MeshColors& colors = ctx.colors;
  const uint32_t size = mesh.face_size(f), S = level_segments(colors.face_r[f]);
  const uint64_t n_slots = slot_count(size, S), interior = colors.face_base() + colors.face_first[f];
  if (in.size() < 4 * n_slots) in.resize(4 * n_slots), out.resize(4 * n_slots);
  // The face's slot values: interior rows copied from p (each row contiguous there), boundary slots
  // as slot_value gives them (boundary_values: the edge lookups once per edge).
  for (uint32_t j = 1; j < S; ++j) {
    const uint32_t row = size == 3 ? S - j : S;
    if (row < 2) break;
    const float* src = p + 4 * (interior + interior_index(size, S, 1, j));
    std::copy(src, src + 4 * (row - 1), in.data() + 4 * slot_index(size, S, 1, j));
  }
  boundary_values(mesh, colors, f, p, [&](uint32_t k, uint32_t pos, const float* v) {
    uint32_t i, j;
    edge_point(size, S, k, pos, &i, &j);
    std::copy(v, v + 4, in.data() + 4 * slot_index(size, S, i, j));
  });
  const float* __restrict I = in.data();
  float* __restrict O = out.data();
  const Weighting weighting = ctx.options.weighting;
  const Image& image = ctx.images[mesh.face_image[f]];
  if (size == 3) {
    // An interior slot lies in six cells, which sum to A/6 (6 x + its six neighbours): written once
    // per slot as a stencil, straight into Ap; only the cells along the face boundary add to the
    // boundary slots one by one. (Spot at density: the cell-by-cell version took 41 ms per product.)
    const float A = float(
        std::max(ctx.weight_scale * area_element(mesh, f, 0, 0, weighting, image) / (2.0 * S * S), 1e-30) / 12.0);
    const float A2 = 2 * A;
    for (uint32_t j = 1; j + 1 < S; ++j) {
      const float* __restrict rm = I + 4 * slot_index(3, S, 0, j - 1);
      const float* __restrict r0 = I + 4 * slot_index(3, S, 0, j);
      const float* __restrict rp = I + 4 * slot_index(3, S, 0, j + 1);
      float* __restrict o = Ap + 4 * (interior + interior_index(3, S, 1, j)) - 4;  // o + 4 i: slot (i, j)
      // Four channels as one f4 (the scalar loop did not vectorize: 2x the time of the pass).
      f4 left = load4(r0), mid = load4(r0 + 4), up = load4(rm + 4);
      for (uint32_t i = 1; i + j < S; ++i) {
        const f4 right = load4(r0 + 4 * (i + 1)), up_right = load4(rm + 4 * (i + 1));
        const f4 down = load4(rp + 4 * i) + load4(rp + 4 * (i - 1));
        store4(o + 4 * i, A2 * (6 * mid + ((left + right) + (up + up_right) + down)));
        left = mid, mid = right, up = up_right;
      }
    }
    // The boundary slots, straight into the compact boundary buffer (edge k, position pos): a
    // slot inside an edge lies in three cells, which sum to A (6 x + its two neighbours along the
    // edge + 2 x its two neighbours inside); a corner in one, A (2 x + its two neighbours).
    // (Cell by cell these took ~60% of the product's instructions.)
    float* bo = b.out.data() + 4 * b.first[f];
    auto at = [&](uint32_t i, uint32_t j) { return load4(I + 4 * slot_index(3, S, i, j)); };
    const f4 a4 = {A, A, A, A};
    store4(bo, a4 * (2 * at(0, 0) + (at(1, 0) + at(0, 1))));
    store4(bo + 4 * S, a4 * (2 * at(S, 0) + (at(S - 1, 0) + at(S - 1, 1))));
    store4(bo + 8 * S, a4 * (2 * at(0, S) + (at(0, S - 1) + at(1, S - 1))));
    auto edge = [&](f4 x, f4 along0, f4 along1, f4 in0, f4 in1) {
      return a4 * (6 * x + ((along0 + along1) + 2 * (in0 + in1)));
    };
    const float* row1 = I + 4 * slot_index(3, S, 0, 1);
    for (uint32_t pos = 1; pos < S; ++pos)  // edge 0: (pos, 0)
      store4(bo + 4 * pos, edge(load4(I + 4 * pos), load4(I + 4 * (pos - 1)), load4(I + 4 * (pos + 1)),
                                load4(row1 + 4 * (pos - 1)), load4(row1 + 4 * pos)));
    for (uint32_t pos = 1; pos < S; ++pos) {  // edge 1: (S - pos, pos)
      const uint32_t i = S - pos, j = pos;
      store4(bo + 4 * (S + pos), edge(at(i, j), at(i - 1, j + 1), at(i + 1, j - 1), at(i - 1, j), at(i, j - 1)));
    }
    for (uint32_t pos = 1; pos < S; ++pos) {  // edge 2: (0, S - pos)
      const uint32_t j = S - pos;
      store4(bo + 4 * (2 * S + pos), edge(at(0, j), at(0, j - 1), at(0, j + 1), at(1, j), at(1, j - 1)));
    }
    return;
  } else {
    static const std::vector<QuadPoint> gauss = quad_gauss_rule();
    std::fill(O, O + 4 * n_slots, 0.0f);
    for (uint32_t j = 0; j < S; ++j)
      for (uint32_t i = 0; i < S; ++i) {
        const uint64_t s[4] = {slot_index(4, S, i, j), slot_index(4, S, i + 1, j), slot_index(4, S, i + 1, j + 1),
                               slot_index(4, S, i, j + 1)};
        double m[16] = {0};
        for (const QuadPoint& q : gauss) {
          const double x = (i + q.s) / double(S), yv = (j + q.t) / double(S);
          const double J =
              std::max(ctx.weight_scale * area_element(mesh, f, x, yv, weighting, image) / (double(S) * S), 1e-30) *
              q.w;
          const double phi[4] = {(1 - q.s) * (1 - q.t), q.s * (1 - q.t), q.s * q.t, (1 - q.s) * q.t};
          for (int a = 0; a < 4; ++a)
            for (int c = 0; c < 4; ++c) m[a * 4 + c] += J * phi[a] * phi[c];
        }
        for (int a = 0; a < 4; ++a)
          for (int c = 0; c < 4; ++c) {
            const float w = float(m[a * 4 + c]);
            for (int k = 0; k < 4; ++k) O[4 * s[a] + k] += w * I[4 * s[c] + k];
          }
      }
    for (uint32_t j = 1; j < S; ++j) {
      const float* src = O + 4 * slot_index(4, S, 1, j);
      std::copy(src, src + 4 * (S - 1), Ap + 4 * (interior + interior_index(4, S, 1, j)));
    }
  }
  float* bo = b.out.data() + 4 * b.first[f];
  for (uint32_t k = 0; k < size; ++k)
    for (uint32_t pos = 0; pos < S; ++pos) {
      uint32_t i, j;
      edge_point(size, S, k, pos, &i, &j);
      const float* o = O + 4 * slot_index(size, S, i, j);
      std::copy(o, o + 4, bo + 4 * (uint64_t(k) * S + pos));
    }
}

// Per-channel sums over fixed chunks of kChunk samples, each chunk's partial summed in chunk
// order, so every reduction is the same for any thread count.
constexpr size_t kChunk = 4096;
template <class Body>  // body(begin, end, Dots& sums): one chunk's partials
Dots reduce(size_t N, int threads, const Body& body) {
  const size_t chunks = (N + kChunk - 1) / kChunk;
  std::vector<Dots> partial(chunks);
  parallel_for(chunks, 1, threads, [&](size_t cb, size_t ce) {
    for (size_t c = cb; c < ce; ++c) {
      partial[c] = {};
      body(c * kChunk, std::min(N, (c + 1) * kChunk), partial[c]);
    }
  });
  Dots sum = {};
  for (const Dots& p : partial)
    for (int i = 0; i < kDots; ++i)
      for (int k = 0; k < 4; ++k) sum[i][k] += p[i][k];
  return sum;
}

// One pass of CG: the pointwise step, then Ap = M p and the new direction's dots. Vertex and edge
// samples (shared between faces) are stepped first in a pass of their own; each face steps its
// interior samples (contiguous in the storage) just before its product reads them. Sums per face
// in face order and per chunk in chunk order: the same for any thread count.
Dots cg_pass(SampleContext& ctx, const Step& st, float* x, float* r, float* inv_mass, float* p, float* Ap,
             Boundary& b, std::vector<Dots>& face_dots) {
  const Mesh& mesh = ctx.mesh;
  const MeshColors& colors = ctx.colors;
  const uint64_t NB = colors.face_base();
  Dots total = reduce(NB, ctx.threads, [&](size_t begin, size_t end, Dots& d) {
    step_samples(st, begin, end, x, r, inv_mass, p, Ap, d);
  });
  parallel_for(mesh.face_count(), 64, ctx.threads, [&](size_t begin, size_t end) {
    std::vector<float> in, out;
    for (size_t f = begin; f < end; ++f) {
      const uint32_t size = mesh.face_size(f), S = level_segments(colors.face_r[f]);
      const size_t i0 = NB + colors.face_first[f], i1 = i0 + interior_count(size, S);
      Dots& d = face_dots[f];
      d = {};
      step_samples(st, i0, i1, x, r, inv_mass, p, Ap, d);
      face_product(ctx, f, p, Ap, b, in, out);
      direction_dots(st.sigma, i0, i1, r, inv_mass, p, Ap, d);
    }
  });
  // Vertex and edge samples: the sum of their boundary slots' results (P^T), then their dots.
  gather_boundary_slots(mesh, colors, b.first, b.out.data(), b.zero.data(), Ap, b.den.data(), ctx.threads);
  const Dots seam = reduce(NB, ctx.threads, [&](size_t begin, size_t end, Dots& d) {
    direction_dots(st.sigma, begin, end, r, inv_mass, p, Ap, d);
  });
  for (const Dots& d : face_dots)
    for (int i = 0; i < kDots; ++i)
      for (int c = 0; c < 4; ++c) total[i][c] += d[i][c];
  for (int i = 0; i < kDots; ++i)
    for (int c = 0; c < 4; ++c) total[i][c] += seam[i][c];
  return total;
}

}  // namespace

void apply_mass(SampleContext& ctx, const std::vector<float>& x, std::vector<float>& y) {
  Boundary b(ctx.mesh, ctx.colors);
  y.resize(x.size());
  parallel_for(ctx.mesh.face_count(), 64, ctx.threads, [&](size_t begin, size_t end) {
    std::vector<float> in, out;
    for (size_t f = begin; f < end; ++f) face_product(ctx, f, x.data(), y.data(), b, in, out);
  });
  gather_boundary_slots(ctx.mesh, ctx.colors, b.first, b.out.data(), b.zero.data(), y.data(), b.den.data(),
                        ctx.threads);
}

void sample_fit(SampleContext& ctx, std::vector<float>& residual, std::vector<float>& mass, SampleStats& stats) {
  if (ctx.options.fit_iterations <= 0) {  // no iteration: the area colors
    float* c = ctx.colors.colors.data();
    for (size_t s = 0; s < mass.size(); ++s)
      if (mass[s] > 0) store4(c + 4 * s, load4(c + 4 * s) + load4(residual.data() + 4 * s) / mass[s]);
    stats.fit_iterations = 0;
    stats.fit_residual = 0;
    return;
  }
  const size_t N = mass.size();
  float* x = ctx.colors.colors.data();  // the point colors on entry
  float* r = residual.data();           // b - M point: becomes b - M x
  float* inv_mass = mass.data();        // inverted in place by the first pass
  // Not zero-filled: the first pass writes p and Ap before anything reads them.
  std::unique_ptr<float[]> p(new float[4 * N]), Ap(new float[4 * N]);
  advise_huge_pages(p.get(), 16 * N);
  advise_huge_pages(Ap.get(), 16 * N);
  std::vector<Dots> face_dots(ctx.mesh.face_count());
  Boundary boundary(ctx.mesh, ctx.colors);
  // CG starts from the point colors, where the residual is area's own residual (no mass product),
  // and its first direction D^-1 residual is area's correction: the first iterate is the best
  // point on the line through the point and area colors, so it is never worse than area (in the
  // L2 error). |b| for the stopping rule: its lumped form D area = D point + residual (M and its
  // lumping D are spectrally equivalent, so the relative residual keeps its scale).
  Step st;
  {
    float largest = 0;  // max is exact and order-free: the same for any thread count
    for (size_t s = 0; s < N; ++s) largest = std::max(largest, mass[s]);
    int e = 0;
    if (largest > 0 && std::isfinite(largest)) std::frexp(largest, &e);
    st.sigma = std::ldexp(1.0f, -e);
  }
  ctx.progress.phase(0.0, 1.0);
  Dots d = cg_pass(ctx, st, x, r, inv_mass, p.get(), Ap.get(), boundary, face_dots);
  const Vec4d bb = d[kBB];
  Vec4d rz = d[kRZ], rr = d[kRR];
  bool active[4];
  double residual_norm = 0;
  auto converged = [&](const Vec4d& rr_now) {
    bool all = true;
    residual_norm = 0;
    for (int c = 0; c < 4; ++c) {
      const double rel = bb[c] > 0 ? std::sqrt(std::max(rr_now[c], 0.0) / bb[c]) : 0.0;
      residual_norm = std::max(residual_norm, rel);
      active[c] = rel > ctx.options.fit_tolerance;
      all = all && !active[c];
    }
    return all;
  };
  const int max_iter = ctx.options.fit_iterations;
  int it = 0;
  while (!converged(rr)) {
    // x, r are iterate `it`; p, Ap its direction with their dots in d.
    Vec4d rz_next, rr_next;
    for (int c = 0; c < 4; ++c) {
      const double a = (active[c] && d[kPAP][c] > 0) ? rz[c] / d[kPAP][c] : 0.0;
      st.alpha[c] = float(a);
      rz_next[c] = rz[c] - 2 * a * d[kAZ][c] + a * a * d[kAIA][c];
      rr_next[c] = rr[c] - 2 * a * d[kAR][c] + a * a * d[kAA][c];
    }
    ++it;
    const bool last = converged(rr_next) || it >= max_iter;
    if (last) {  // x += a p; r is not needed any more
      const f4 alpha = st.alpha;
      float* P = p.get();
      parallel_for(N, 4096, ctx.threads, [&](size_t begin, size_t end) {
        for (size_t s = begin; s < end; ++s) store4(x + 4 * s, load4(x + 4 * s) + alpha * load4(P + 4 * s));
      });
      rr = rr_next;
      ctx.progress.report(size_t(it), size_t(max_iter));
      break;
    }
    for (int c = 0; c < 4; ++c) st.beta[c] = (active[c] && rz[c] > 0) ? float(std::max(rz_next[c], 0.0) / rz[c]) : 0.0f;
    st.first = false;
    d = cg_pass(ctx, st, x, r, inv_mass, p.get(), Ap.get(), boundary, face_dots);
    rz = d[kRZ], rr = d[kRR];  // the true sums of the updated r
    if (!ctx.progress.report(size_t(it), size_t(max_iter))) break;
  }
  converged(rr);
  ctx.progress.check();
  stats.fit_iterations = it;
  stats.fit_residual = residual_norm;
}

}  // namespace meshcolors
