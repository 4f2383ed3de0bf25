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
// known converged from the expansion, only adds a p to x, in the clamp's pass (finish). Spot at density, 1 thread: a pass was
// ~40 ms (faces 32, the seam's gather 5), the first ~60 (p and Ap page-faulted); fit 0.614 ->
// 0.328 s CPU (area 0.115 s; blub 2.70 -> 1.43 s, area 0.456), same iterations, residuals and
// RMSE (bench/fit_multigrid.py). The rest: area's pass with the residual and mass (~113 ms),
// set-up (~15 ms), the clamp (~7 ms). Not storing the interior's Ap (recomputed from p in the next
// pass, in cache: 2 of the pass's 8 vector streams less) measured slower: 0.315 vs 0.293 s.
// Then (issue 13 goal 4, second wave) the kernels take two samples per f8, 8-wide under AVX2,
// and the last step shares the clamp's pass: spot 1 thread, least CPU of 3, fit 0.301 -> 0.272 s
// (a pass 36.7 -> 31.3 ms = 11.9 ns per sample; the f8 code without AVX2, as two f4: 0.302 s).
//
// Why fit stays above 2x area at density (goal 4: not met). Its floor is area's pass in fit mode
// (the residual and mass written out for all samples, sample_area.cpp) plus the clamp: spot
// 0.130-0.137 s against area's 0.102 (1.3x), blub 0.51 vs 0.40. That leaves 2x - 1.3x = 0.7x
// area (~70 ms on spot) for the solve, about two passes, and the RMSE needs four on spot (after
// 2, 3, 4 iterations: 1.0150, 1.0063, 1.0051) and five on blub (4: 0.72779, 5: 0.72764; the 1e-5
// tolerance stops there). Nor would an exact solve help the error: fully converged (tolerance
// 1e-9) spot's RMSE is 1.00533, blub's 0.72759, so on spot the 4th iterate is 2e-4 *below* the
// L2 optimum in the 8-bit texture metric. Tried and not kept: p and Ap with 3 floats per
// interior sample where every source's alpha is one constant (the clamp fixes alpha then, so CG
// need not carry it: a quarter of p's and Ap's bytes): the same colors bit for bit, but the f8
// built from 6 floats and stored back as two overlapping f4 cost more than the bytes saved: spot
// fit 0.272 -> 0.360 s CPU, 2,043M -> 2,363M instructions for sample().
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

// Two samples' four channels as one value: 8-wide where the CPU has AVX2 (the kernels below are
// compiled twice, see use_avx2), two 4-wide halves otherwise. Element-wise the same IEEE float
// operations either way (no FMA target, so no contraction): both builds give the same bits.
// always_inline: an f8 passed between the two builds out of line would change the ABI (-Wpsabi).
#define MC_HOT inline __attribute__((always_inline))
// GCC warns about the f8 type at the end of the file whatever pragma scope; nothing here crosses the ABI.
#pragma GCC diagnostic ignored "-Wpsabi"
typedef float f8 __attribute__((vector_size(32)));
MC_HOT f8 load8(const float* p) {
  f8 v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
MC_HOT void store8(float* p, f8 v) { std::memcpy(p, &v, sizeof v); }
MC_HOT f8 pair(float a, float b) { return f8{a, a, a, a, b, b, b, b}; }
MC_HOT f8 twice(f4 v) { return f8{v[0], v[1], v[2], v[3], v[0], v[1], v[2], v[3]}; }
MC_HOT f4 halves(f8 v) { return f4{v[0], v[1], v[2], v[3]} + f4{v[4], v[5], v[6], v[7]}; }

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
// Two samples at a time (f8), an odd last one alone (f4).
template <bool First>
MC_HOT void step_range(const Step& st, size_t begin, size_t end, float* x, float* r, float* inv_mass, float* p,
                       const float* Ap, Dots& d) {
  const f8 alpha = twice(st.alpha), beta = twice(st.beta);
  const float sigma = st.sigma;
  for (size_t b0 = begin; b0 < end; b0 += kBlock) {  // float sums per block, double across blocks
    f8 rz = {0, 0, 0, 0, 0, 0, 0, 0}, rr = rz, bb = rz;
    const size_t b1 = std::min(end, b0 + kBlock);
    size_t s = b0;
    for (; s + 2 <= b1; s += 2) {
      f8 R = load8(r + 4 * s), P, inv;
      if (First) {
        const float m0 = inv_mass[s], m1 = inv_mass[s + 1];
        const float i0 = m0 > 0 ? 1.0f / m0 : 0.0f, i1 = m1 > 0 ? 1.0f / m1 : 0.0f;
        inv_mass[s] = i0, inv_mass[s + 1] = i1;
        inv = pair(i0, i1);
        const f8 lumped = sigma * (pair(m0, m1) * load8(x + 4 * s) + R);
        bb += lumped * lumped;
        P = R * inv;
      } else {
        inv = pair(inv_mass[s], inv_mass[s + 1]);
        const f8 Po = load8(p + 4 * s);
        store8(x + 4 * s, load8(x + 4 * s) + alpha * Po);
        R -= alpha * load8(Ap + 4 * s);
        store8(r + 4 * s, R);
        P = R * inv + beta * Po;
      }
      store8(p + 4 * s, P);
      const f8 Rs = sigma * R;
      rz += Rs * (R * inv), rr += Rs * Rs;
    }
    f4 rz4 = halves(rz), rr4 = halves(rr), bb4 = halves(bb);
    if (s < b1) {  // the odd last sample
      f4 R = load4(r + 4 * s), P;
      float inv;
      if (First) {
        const float m = inv_mass[s];
        inv = m > 0 ? 1.0f / m : 0.0f;
        inv_mass[s] = inv;
        const f4 lumped = sigma * (m * load4(x + 4 * s) + R);
        bb4 += lumped * lumped;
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
      const f4 Rs = sigma * R;
      rz4 += Rs * (R * inv), rr4 += Rs * Rs;
    }
    for (int c = 0; c < 4; ++c) d[kRZ][c] += rz4[c], d[kRR][c] += rr4[c], d[kBB][c] += bb4[c];
  }
}
MC_HOT void step_samples(const Step& st, size_t begin, size_t end, float* x, float* r, float* inv_mass, float* p,
                         const float* Ap, Dots& d) {
  if (st.first)
    step_range<true>(st, begin, end, x, r, inv_mass, p, Ap, d);
  else
    step_range<false>(st, begin, end, x, r, inv_mass, p, Ap, d);
}

// The dots of the new direction on samples [begin, end), once their Ap is complete.
MC_HOT void direction_dots(float sigma, size_t begin, size_t end, const float* r, const float* inv_mass,
                           const float* p, const float* Ap, Dots& d) {
  for (size_t b0 = begin; b0 < end; b0 += kBlock) {
    f8 pap = {0, 0, 0, 0, 0, 0, 0, 0}, az = pap, aia = pap, ar = pap, aa = pap;
    const size_t b1 = std::min(end, b0 + kBlock);
    size_t s = b0;
    for (; s + 2 <= b1; s += 2) {
      const f8 A0 = load8(Ap + 4 * s), A = sigma * A0, R = load8(r + 4 * s);
      const f8 AI = A * pair(inv_mass[s], inv_mass[s + 1]);
      pap += load8(p + 4 * s) * A, az += AI * R, aia += AI * A0, ar += A * (sigma * R), aa += A * A;
    }
    f4 pap4 = halves(pap), az4 = halves(az), aia4 = halves(aia), ar4 = halves(ar), aa4 = halves(aa);
    if (s < b1) {
      const f4 A0 = load4(Ap + 4 * s), A = sigma * A0, R = load4(r + 4 * s), AI = A * inv_mass[s];
      pap4 += load4(p + 4 * s) * A, az4 += AI * R, aia4 += AI * A0, ar4 += A * (sigma * R), aa4 += A * A;
    }
    for (int c = 0; c < 4; ++c)
      d[kPAP][c] += pap4[c], d[kAZ][c] += az4[c], d[kAIA][c] += aia4[c], d[kAR][c] += ar4[c], d[kAA][c] += aa4[c];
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
MC_HOT void face_product(SampleContext& ctx, size_t f, const float* p, float* Ap, Boundary& b, std::vector<float>& in,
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
    edge_lattice(size, S, k, pos, &i, &j);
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
      // Four channels as one f4 (the scalar loop did not vectorize: 2x the time of the pass), two
      // slots as one f8 (the same sums per lane).
      uint32_t i = 1;
      for (; i + 1 + j < S; i += 2) {
        const f8 down = load8(rp + 4 * i) + load8(rp + 4 * (i - 1));
        const f8 left = load8(r0 + 4 * (i - 1)), mid = load8(r0 + 4 * i), right = load8(r0 + 4 * (i + 1));
        const f8 up = load8(rm + 4 * i), up_right = load8(rm + 4 * (i + 1));
        store8(o + 4 * i, A2 * (6 * mid + ((left + right) + (up + up_right) + down)));
      }
      if (i + j < S) {
        const f4 down = load4(rp + 4 * i) + load4(rp + 4 * (i - 1));
        const f4 left = load4(r0 + 4 * (i - 1)), mid = load4(r0 + 4 * i), right = load4(r0 + 4 * (i + 1));
        const f4 up = load4(rm + 4 * i), up_right = load4(rm + 4 * (i + 1));
        store4(o + 4 * i, A2 * (6 * mid + ((left + right) + (up + up_right) + down)));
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
      edge_lattice(size, S, k, pos, &i, &j);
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

// Faces [begin, end) of one pass: each steps its interior samples (contiguous in the storage) just
// before its product reads them, then sums its new direction's dots.
MC_HOT void faces_body(SampleContext& ctx, const Step& st, size_t begin, size_t end, float* x, float* r,
                       float* inv_mass, float* p, float* Ap, Boundary& b, std::vector<Dots>& face_dots) {
  const Mesh& mesh = ctx.mesh;
  const MeshColors& colors = ctx.colors;
  const uint64_t NB = colors.face_base();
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
}

// The kernels twice: for AVX2 (an f8 in one register: spot's pass 36.7 -> 31.3 ms) and for the
// baseline ISA (f8 as two f4). The same operations per lane, so the same results; no FMA.
#if defined(__x86_64__) || defined(__i386__)
#define MC_AVX2 __attribute__((target("avx2")))
bool use_avx2() {
  static const bool yes = __builtin_cpu_supports("avx2");
  return yes;
}
#else
#define MC_AVX2
bool use_avx2() { return false; }
#endif
#define MC_KERNELS(SUFFIX, ATTR)                                                                                   \
  ATTR void faces_##SUFFIX(SampleContext& ctx, const Step& st, size_t begin, size_t end, float* x, float* r,       \
                           float* inv_mass, float* p, float* Ap, Boundary& b, std::vector<Dots>& face_dots) {    \
    faces_body(ctx, st, begin, end, x, r, inv_mass, p, Ap, b, face_dots);                                        \
  }                                                                                                              \
  ATTR void seam_step_##SUFFIX(const Step& st, size_t begin, size_t end, float* x, float* r, float* inv_mass,     \
                               float* p, const float* Ap, Dots& d) {                                             \
    step_samples(st, begin, end, x, r, inv_mass, p, Ap, d);                                                      \
  }                                                                                                              \
  ATTR void seam_dots_##SUFFIX(float sigma, size_t begin, size_t end, const float* r, const float* inv_mass,      \
                               const float* p, const float* Ap, Dots& d) {                                       \
    direction_dots(sigma, begin, end, r, inv_mass, p, Ap, d);                                                    \
  }
MC_KERNELS(avx2, MC_AVX2)
MC_KERNELS(base, )
#undef MC_KERNELS

// One pass of CG: the pointwise step, then Ap = M p and the new direction's dots. Vertex and edge
// samples (shared between faces) are stepped first in a pass of their own; each face steps its
// interior samples (contiguous in the storage) just before its product reads them. Sums per face
// in face order and per chunk in chunk order: the same for any thread count.
Dots cg_pass(SampleContext& ctx, const Step& st, float* x, float* r, float* inv_mass, float* p, float* Ap,
             Boundary& b, std::vector<Dots>& face_dots) {
  const Mesh& mesh = ctx.mesh;
  const MeshColors& colors = ctx.colors;
  const uint64_t NB = colors.face_base();
  const bool wide = use_avx2();
  Dots total = reduce(NB, ctx.threads, [&](size_t begin, size_t end, Dots& d) {
    wide ? seam_step_avx2(st, begin, end, x, r, inv_mass, p, Ap, d)
         : seam_step_base(st, begin, end, x, r, inv_mass, p, Ap, d);
  });
  parallel_for(mesh.face_count(), 64, ctx.threads, [&](size_t begin, size_t end) {
    wide ? faces_avx2(ctx, st, begin, end, x, r, inv_mass, p, Ap, b, face_dots)
         : faces_base(ctx, st, begin, end, x, r, inv_mass, p, Ap, b, face_dots);
  });
  // Vertex and edge samples: the sum of their boundary slots' results (P^T), then their dots.
  gather_boundary_slots(mesh, colors, b.first, b.out.data(), b.zero.data(), Ap, b.den.data(), ctx.threads);
  const Dots seam = reduce(NB, ctx.threads, [&](size_t begin, size_t end, Dots& d) {
    wide ? seam_dots_avx2(st.sigma, begin, end, r, inv_mass, p, Ap, d)
         : seam_dots_base(st.sigma, begin, end, r, inv_mass, p, Ap, d);
  });
  for (const Dots& d : face_dots)
    for (int i = 0; i < kDots; ++i)
      for (int c = 0; c < 4; ++c) total[i][c] += d[i][c];
  for (int i = 0; i < kDots; ++i)
    for (int c = 0; c < 4; ++c) total[i][c] += seam[i][c];
  return total;
}

// The last step x += a p (p null: none) and the clamp into [ctx.clamp_lo, ctx.clamp_hi] per
// channel (NaN to lo) in one pass over the colors; stats.clamped = the channels it changed, per
// chunk and summed in chunk order, the same for any thread count. (Two passes before: the step,
// then sample.cpp's clamp, ~2.6 ns per sample each on spot.)
void finish(SampleContext& ctx, const float* p, f4 alpha, SampleStats& stats) {
  const size_t N = ctx.colors.sample_count(), grain = 16384;
  std::vector<size_t> counts((N + grain - 1) / grain, 0);
  float* colors = ctx.colors.colors.data();
  const f4 L = load4(ctx.clamp_lo), H = load4(ctx.clamp_hi);
  parallel_for(N, grain, ctx.threads, [&](size_t begin, size_t end) {
    typedef int i4 __attribute__((vector_size(16)));
    i4 changed = {0, 0, 0, 0};
    for (size_t s = begin; s < end; ++s) {
      f4 v = load4(colors + 4 * s);
      if (p) v = v + alpha * load4(p + 4 * s);
      const f4 w = v > L ? (v < H ? v : H) : L;  // NaN -> lo
      changed -= w != v;  // -1 where it changed (NaN included)
      store4(colors + 4 * s, w);
    }
    counts[begin / grain] = size_t(changed[0]) + size_t(changed[1]) + size_t(changed[2]) + size_t(changed[3]);
  });
  stats.clamped = 0;
  for (size_t n : counts) stats.clamped += n;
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
    finish(ctx, nullptr, f4{0, 0, 0, 0}, stats);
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
  f4 last_alpha = {0, 0, 0, 0};  // the last iteration's step, added in finish()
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
    if (last) {  // x += a p, in the clamp's pass; r is not needed any more
      last_alpha = st.alpha;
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
  finish(ctx, p.get(), last_alpha, stats);
  stats.fit_iterations = it;
  stats.fit_residual = residual_norm;
}

}  // namespace meshcolors
