// The fit sampler (SPEC 4): the L2-optimal mesh colors, M c = b with M the lattice's mass matrix
// (sparse SPD, applied matrix-free face by face) and b the hat integrals of the texture, solved by
// conjugate gradients preconditioned with the lumped mass D, then clamped to the source images'
// range. Yuksel et al. 2010 fit colors by least squares; CG is the standard solver for mass-matrix
// systems. CG starts from the point colors with area's correction as its first direction (so its
// first iterate is area's, optimally scaled), which makes b - M x free at the start.
// Why one grid and no multilevel solver over the mip levels (issue 13 asked for one): the lumped
// mass is spectrally equivalent to M independently of the lattice spacing (D^-1 M has its spectrum
// in [1/4, 1] on flat triangles, so CG gains a factor <= 1/3 per step), and the slow end of that
// spectrum is the oscillating modes, which no coarser lattice represents; the smooth modes a coarse
// grid could correct sit at 1 and go in one step. Measured on spot at density (relative residual
// per iteration from the point colors): 1.8e-3, 3.3e-4, 1.0e-4, 3.0e-5, 9.9e-6, i.e. 0.18..0.33 per
// step, the tolerance 1e-5 in 4 iterations (blub: 5). So the cost is the number of mass products
// (4 to 5) and the passes over the vectors, which are what this file keeps small.
#include <algorithm>
#include <array>
#include <cmath>

#include "sampling.h"

namespace meshcolors {

namespace {

using Vec4d = std::array<double, 4>;

// y = M x for all samples. Face by face: the face's slot values (interior samples straight from x,
// boundary slots through the edges, as scatter_to_slots) into a small buffer of the thread's,
// the local product, the interior results straight into y; only the boundary slots' results go
// to the global slot buffer ys, which the boundary gather (gather_from_slots' first half) sums
// onto the shared vertex and edge samples. No global copy of the slot values and no copy of the
// interior back from slots: on spot at density, scatter + gather cost 35 ms of a 76 ms product.
// With `face_dot` (one per face), also each face's share of x.(M x): x^T M x = (P x)^T M_faces
// (P x), the face-local slot values against their products, so CG's p.Ap needs no pass of its own.
// With `update`, x is first replaced by CG's next direction, x = D^-1 r + beta x (vertex and edge
// samples in a pass of their own, each face's interior while it is read), which saves CG a pass
// over all samples per iteration.
struct DirectionUpdate {
  const float* r;
  const float* inv_mass;
  float beta[4];
};
void apply_mass(SampleContext& ctx, std::vector<float>& x, std::vector<float>& y, std::vector<float>& ys,
                Vec4d* face_dot = nullptr, const DirectionUpdate* update = nullptr) {
  const Mesh& mesh = ctx.mesh;
  const MeshColors& colors = ctx.colors;
  auto next_direction = [&](size_t s) {
    for (int c = 0; c < 4; ++c)
      x[4 * s + c] = update->r[4 * s + c] * update->inv_mass[s] + update->beta[c] * x[4 * s + c];
  };
  if (update)
    parallel_for(colors.face_base(), 4096, ctx.threads, [&](size_t begin, size_t end) {
      for (size_t s = begin; s < end; ++s) next_direction(s);
    });
  parallel_for(mesh.face_count(), 64, ctx.threads, [&](size_t begin, size_t end) {
    std::vector<float> local_in, local_out;
    for (size_t f = begin; f < end; ++f) {
      const uint32_t size = mesh.face_size(f), S = level_segments(colors.face_r[f]);
      const uint64_t n_slots = slot_count(size, S);
      local_in.resize(4 * n_slots);
      local_out.assign(4 * n_slots, 0.0f);
      size_t interior_sample = colors.face_base() + colors.face_first[f];
      const float* interior_in = x.data() + 4 * interior_sample;
      float* interior_out = y.data() + 4 * (colors.face_base() + colors.face_first[f]);
      {
        float* o = local_in.data();
        for (uint32_t j = 0; j <= S; ++j) {
          const uint32_t row = size == 3 ? S - j : S;
          for (uint32_t i = 0; i <= row; ++i, o += 4) {
            uint32_t k, pos;
            if (boundary_position(size, S, i, j, &k, &pos)) {
              slot_value(mesh, colors, x.data(), f, i, j, o);
            } else {
              if (update) next_direction(interior_sample++);
              for (int c = 0; c < 4; ++c) o[c] = interior_in[c];
              interior_in += 4;
            }
          }
        }
      }
      const float* __restrict in = local_in.data();
      float* __restrict out = local_out.data();
      auto cell = [&](const uint64_t* s, int n, const double* m) {  // m: n x n local mass
        for (int a = 0; a < n; ++a)
          for (int b = 0; b < n; ++b) {
            const float w = float(m[a * n + b]);
            for (int c = 0; c < 4; ++c) out[4 * s[a] + c] += w * in[4 * s[b] + c];
          }
      };
      uint64_t s[4];
      const Weighting weighting = ctx.options.weighting;
      const Image& image = ctx.images[mesh.face_image[f]];
      if (size == 3) {
        // Flat triangle: every cell has the mass A/12 [2 1 1; 1 2 1; 1 1 2], so a cell adds
        // A/12 (2 x_a + x_b + x_c) to each corner a. An interior slot lies in six cells, which sum
        // to A/6 (6 x + its six neighbours): written once per slot as a stencil; only the cells
        // along the face boundary add to the boundary slots one by one. (Spot at density: the
        // cell-by-cell version took 41 ms per product, 1 thread.)
        const float A = float(
            std::max(ctx.weight_scale * area_element(mesh, f, 0, 0, weighting, image) / (2.0 * S * S), 1e-30) / 12.0);
        const float A2 = 2 * A;
        for (uint32_t j = 1; j + 1 < S; ++j) {
          const float* __restrict rm = in + 4 * slot_index(3, S, 0, j - 1);
          const float* __restrict r0 = in + 4 * slot_index(3, S, 0, j);
          const float* __restrict rp = in + 4 * slot_index(3, S, 0, j + 1);
          float* __restrict o = out + 4 * slot_index(3, S, 0, j);
          for (uint32_t i = 1; i + j < S; ++i)
            for (int k = 0; k < 4; ++k) {
              const uint32_t c = 4 * i + k;
              o[c] = A2 * (6 * r0[c] + ((r0[c - 4] + r0[c + 4]) + (rm[c] + rm[c + 4]) + (rp[c] + rp[c - 4])));
            }
        }
        auto on_boundary = [S](uint32_t i, uint32_t j) { return i == 0 || j == 0 || i + j == S; };
        auto cell3 = [&](const uint32_t (&ij)[3][2]) {
          uint64_t sl[3];
          float sum[4] = {0, 0, 0, 0};
          for (int a = 0; a < 3; ++a) {
            sl[a] = slot_index(3, S, ij[a][0], ij[a][1]);
            for (int k = 0; k < 4; ++k) sum[k] += in[4 * sl[a] + k];
          }
          for (int a = 0; a < 3; ++a)
            if (on_boundary(ij[a][0], ij[a][1]))
              for (int k = 0; k < 4; ++k) out[4 * sl[a] + k] += A * (sum[k] + in[4 * sl[a] + k]);
        };
        auto upright = [&](uint32_t i, uint32_t j) { cell3({{i, j}, {i + 1, j}, {i, j + 1}}); };
        auto inverted = [&](uint32_t i, uint32_t j) { cell3({{i + 1, j + 1}, {i, j + 1}, {i + 1, j}}); };
        // The cells with a boundary corner: all of row 0, then the first and last of each row.
        for (uint32_t i = 0; i < S; ++i) upright(i, 0);
        for (uint32_t i = 0; i + 1 < S; ++i) inverted(i, 0);
        for (uint32_t j = 1; j < S; ++j) {
          const uint32_t n = S - j;  // upright cells i < n, inverted i < n - 1
          upright(0, j);
          if (n > 1) upright(n - 1, j);
          if (n > 1) inverted(0, j);
          if (n > 2) inverted(n - 2, j);
        }
      } else {
        static const std::vector<QuadPoint> gauss = quad_gauss_rule();
        for (uint32_t j = 0; j < S; ++j)
          for (uint32_t i = 0; i < S; ++i) {
            s[0] = slot_index(4, S, i, j), s[1] = slot_index(4, S, i + 1, j);
            s[2] = slot_index(4, S, i + 1, j + 1), s[3] = slot_index(4, S, i, j + 1);
            double m[16] = {0};
            for (const QuadPoint& q : gauss) {
              const double x = (i + q.s) / double(S), yv = (j + q.t) / double(S);
              const double J =
                  std::max(ctx.weight_scale * area_element(mesh, f, x, yv, weighting, image) / (double(S) * S), 1e-30) *
                  q.w;
              const double phi[4] = {(1 - q.s) * (1 - q.t), q.s * (1 - q.t), q.s * q.t, (1 - q.s) * q.t};
              for (int a = 0; a < 4; ++a)
                for (int b = 0; b < 4; ++b) m[a * 4 + b] += J * phi[a] * phi[b];
            }
            cell(s, 4, m);
          }
      }
      if (face_dot) {
        Vec4d d{0, 0, 0, 0};
        for (uint64_t k = 0; k < n_slots; ++k)
          for (int c = 0; c < 4; ++c) d[c] += double(in[4 * k + c]) * out[4 * k + c];
        face_dot[f] = d;
      }
      float* slots_out = ys.data() + 4 * ctx.offsets[f];
      const float* o = out;
      for (uint32_t j = 0; j <= S; ++j) {
        const uint32_t row = size == 3 ? S - j : S;
        for (uint32_t i = 0; i <= row; ++i, o += 4, slots_out += 4) {
          uint32_t k, pos;
          float* dst = interior_out;
          if (boundary_position(size, S, i, j, &k, &pos))
            dst = slots_out;
          else
            interior_out += 4;
          for (int c = 0; c < 4; ++c) dst[c] = o[c];
        }
      }
    }
  });
  // Vertex and edge samples: the sum of their boundary slots' results, in the gather's fixed order.
  const BoundaryGather& g = ctx.gather;
  parallel_for(colors.face_base(), 4096, ctx.threads, [&](size_t begin, size_t end) {
    for (size_t s = begin; s < end; ++s) {
      double acc[4] = {0, 0, 0, 0};
      for (uint64_t e = g.first[s]; e < g.first[s + 1]; ++e) {
        const float* in = ys.data() + 4 * g.slot[e];
        for (int c = 0; c < 4; ++c) acc[c] += double(g.weight[e]) * in[c];
      }
      for (int c = 0; c < 4; ++c) y[4 * s + c] = float(acc[c]);
    }
  });
}

// Per-channel sums over fixed chunks of kChunk samples, each chunk's partial summed in chunk
// order, so every reduction is the same for any thread count.
constexpr size_t kChunk = 4096;

template <int K, class Body>  // body(begin, end, std::array<Vec4d, K>& sums): one chunk's partials
std::array<Vec4d, K> reduce(size_t N, int threads, const Body& body) {
  const size_t chunks = (N + kChunk - 1) / kChunk;
  std::vector<std::array<Vec4d, K>> partial(chunks);
  parallel_for(chunks, 1, threads, [&](size_t cb, size_t ce) {
    for (size_t c = cb; c < ce; ++c) {
      partial[c] = {};
      body(c * kChunk, std::min(N, (c + 1) * kChunk), partial[c]);
    }
  });
  std::array<Vec4d, K> sum = {};
  for (const auto& p : partial)
    for (int i = 0; i < K; ++i)
      for (int k = 0; k < 4; ++k) sum[i][k] += p[i][k];
  return sum;
}

}  // namespace

void apply_mass(SampleContext& ctx, const std::vector<float>& x, std::vector<float>& y) {
  std::vector<float> ys(4 * ctx.slot_total()), xc = x;
  y.resize(x.size());
  apply_mass(ctx, xc, y, ys);
}

void sample_fit(SampleContext& ctx, std::vector<float>& point, std::vector<float>& residual,
                std::vector<float>& mass, SampleStats& stats) {
  if (ctx.options.fit_iterations <= 0) {  // no iteration: the area colors as they are
    stats.fit_iterations = 0;
    stats.fit_residual = 0;
    return;
  }
  const size_t N = mass.size();
  const int threads = ctx.threads;
  std::vector<float>& x = ctx.colors.colors;  // the area colors point + D^-1 residual on entry
  std::vector<float>& r = residual;          // b - M point = residual: becomes b - M x
  std::vector<float>& Ap = point;            // after the swap below (reused: fewer fresh pages)
  std::vector<float> p(4 * N), ys(4 * ctx.slot_total());
  std::vector<float>& inv_mass = mass;  // inverted in place below (blub: 42 MB not allocated)
  std::vector<Vec4d> face_dot(ctx.mesh.face_count());
  // CG starts from the point colors, where the residual is area's own residual (no mass product),
  // and its first direction D^-1 residual is area's correction: the first iterate is the best
  // point on the line through the point and area colors, so it is never worse than area (in the
  // L2 error), and one mass product cheaper than starting at area (r0 = residual - M D^-1 residual).
  // |b| for the stopping rule: its lumped form D area = D point + residual (M and its lumping D
  // are spectrally equivalent, so the relative residual keeps its scale; spot at density stops
  // at the same iteration as with the exact |b|).
  const std::array<Vec4d, 3> init = reduce<3>(N, threads, [&](size_t begin, size_t end, std::array<Vec4d, 3>& sum) {
    Vec4d &bb = sum[0], &rz = sum[1], &rr = sum[2];
    for (size_t s = begin; s < end; ++s) {
      const float m = mass[s];
      inv_mass[s] = m > 0 ? 1.0f / m : 0.0f;
      for (int c = 0; c < 4; ++c) {
        const double lumped = double(m) * x[4 * s + c];
        bb[c] += lumped * lumped;
        const float z = r[4 * s + c] * inv_mass[s];
        p[4 * s + c] = z;
        rz[c] += double(r[4 * s + c]) * z;
        rr[c] += double(r[4 * s + c]) * r[4 * s + c];
      }
    }
  });
  const Vec4d bb = init[0];
  Vec4d rz = init[1], rr = init[2];
  x.swap(point);  // x = the point colors; the area colors' buffer becomes Ap
  bool active[4];
  double residual_norm = 0;
  auto converged = [&]() {
    bool all = true;
    residual_norm = 0;
    for (int c = 0; c < 4; ++c) {
      const double rel = bb[c] > 0 ? std::sqrt(rr[c] / bb[c]) : 0.0;
      residual_norm = std::max(residual_norm, rel);
      active[c] = rel > ctx.options.fit_tolerance;
      all = all && !active[c];
    }
    return all;
  };
  const int max_iter = std::max(ctx.options.fit_iterations, 0);
  int it = 0;
  DirectionUpdate update{r.data(), inv_mass.data(), {0, 0, 0, 0}};
  ctx.progress.phase(0.0, 1.0);
  while (!converged() && it < max_iter) {
    apply_mass(ctx, p, Ap, ys, face_dot.data(), it > 0 ? &update : nullptr);
    Vec4d pAp{0, 0, 0, 0};
    for (const Vec4d& d : face_dot)  // in face order: the same for any thread count
      for (int c = 0; c < 4; ++c) pAp[c] += d[c];
    float alpha[4];
    for (int c = 0; c < 4; ++c) alpha[c] = (active[c] && pAp[c] > 0) ? float(rz[c] / pAp[c]) : 0.0f;
    // One pass: x += alpha p, r -= alpha Ap, and the sums r.z (z = D^-1 r) and r.r.
    const auto sums = reduce<2>(N, threads, [&](size_t begin, size_t end, std::array<Vec4d, 2>& sum) {
      Vec4d &rz_new = sum[0], &rr_new = sum[1];
      for (size_t s = begin; s < end; ++s)
        for (int c = 0; c < 4; ++c) {
          const size_t k = 4 * s + c;
          x[k] += alpha[c] * p[k];
          const float rv = r[k] -= alpha[c] * Ap[k];
          rz_new[c] += double(rv) * (rv * inv_mass[s]);
          rr_new[c] += double(rv) * rv;
        }
    });
    // p = D^-1 r + beta p happens in the next mass product (if there is one).
    for (int c = 0; c < 4; ++c) update.beta[c] = (active[c] && rz[c] > 0) ? float(sums[0][c] / rz[c]) : 0.0f;
    rz = sums[0], rr = sums[1];
    ++it;
    if (!ctx.progress.report(size_t(it), size_t(max_iter))) break;
  }
  ctx.progress.check();
  stats.fit_iterations = it;
  stats.fit_residual = residual_norm;
}

}  // namespace meshcolors
