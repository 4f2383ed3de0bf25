// The fit sampler (SPEC 4): the L2-optimal mesh colors, M c = b with M the lattice's mass matrix
// (sparse SPD, applied matrix-free face by face) and b the hat integrals of the texture, solved by
// Jacobi-preconditioned conjugate gradients warm-started from the area colors, then clamped to the
// source images' range. Yuksel et al. 2010 fit colors by least squares; CG is the standard solver
// for mass-matrix systems (the lumped mass is a spectrally equivalent preconditioner).
#include <algorithm>
#include <array>
#include <cmath>

#include "sampling.h"

namespace meshcolors {

namespace {

using Vec4d = std::array<double, 4>;

// y = M x for all samples, with slot buffers xs, ys.
void apply_mass(SampleContext& ctx, const std::vector<float>& x, std::vector<float>& y, std::vector<float>& xs,
                std::vector<float>& ys) {
  const Mesh& mesh = ctx.mesh;
  scatter_to_slots(mesh, ctx.colors, ctx.offsets, x.data(), xs.data(), ctx.threads);
  parallel_for(mesh.face_count(), 64, ctx.threads, [&](size_t begin, size_t end) {
    for (size_t f = begin; f < end; ++f) {
      const uint32_t size = mesh.face_size(f), S = level_segments(ctx.colors.face_r[f]);
      const float* in = xs.data() + 4 * ctx.offsets[f];
      float* out = ys.data() + 4 * ctx.offsets[f];
      std::fill(out, out + 4 * slot_count(size, S), 0.0f);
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
        const double A =
            std::max(ctx.weight_scale * area_element(mesh, f, 0, 0, weighting, image) / (2.0 * S * S), 1e-30) / 12.0;
        const double m[9] = {2 * A, A, A, A, 2 * A, A, A, A, 2 * A};
        for (uint32_t j = 0; j < S; ++j)
          for (uint32_t i = 0; i + j < S; ++i) {
            s[0] = slot_index(3, S, i, j), s[1] = slot_index(3, S, i + 1, j), s[2] = slot_index(3, S, i, j + 1);
            cell(s, 3, m);
            if (i + j + 2 <= S) {
              s[0] = slot_index(3, S, i + 1, j + 1), s[1] = slot_index(3, S, i, j + 1), s[2] = slot_index(3, S, i + 1, j);
              cell(s, 3, m);
            }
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
    }
  });
  gather_from_slots(mesh, ctx.colors, ctx.offsets, ctx.gather, ys.data(), y.data(), ctx.threads, 4);
}

// Per-channel dot product, deterministic (chunked in a fixed order).
Vec4d dot4(const std::vector<float>& a, const std::vector<float>& b, int threads) {
  const size_t N = a.size() / 4, grain = 4096, chunks = (N + grain - 1) / grain;
  std::vector<Vec4d> partial(chunks, Vec4d{0, 0, 0, 0});
  parallel_for(chunks, 1, threads, [&](size_t cb, size_t ce) {
    for (size_t c = cb; c < ce; ++c)
      for (size_t s = c * grain; s < std::min(N, (c + 1) * grain); ++s)
        for (int k = 0; k < 4; ++k) partial[c][k] += double(a[4 * s + k]) * b[4 * s + k];
  });
  Vec4d sum{0, 0, 0, 0};
  for (const Vec4d& p : partial)
    for (int k = 0; k < 4; ++k) sum[k] += p[k];
  return sum;
}

}  // namespace

void apply_mass(SampleContext& ctx, const std::vector<float>& x, std::vector<float>& y) {
  std::vector<float> xs(4 * ctx.slot_total()), ys(4 * ctx.slot_total());
  y.resize(x.size());
  apply_mass(ctx, x, y, xs, ys);
}

void sample_fit(SampleContext& ctx, const std::vector<float>& b, const std::vector<float>& mass, SampleStats& stats) {
  const size_t N = mass.size();
  std::vector<float>& x = ctx.colors.colors;  // the area colors on entry
  std::vector<float> r(4 * N), z(4 * N), p(4 * N), Ap(4 * N), xs(4 * ctx.slot_total()), ys(4 * ctx.slot_total());
  std::vector<float> inv_mass(N);
  for (size_t s = 0; s < N; ++s) inv_mass[s] = mass[s] > 0 ? 1.0f / mass[s] : 0.0f;
  auto precondition = [&]() {
    for (size_t s = 0; s < N; ++s)
      for (int c = 0; c < 4; ++c) z[4 * s + c] = r[4 * s + c] * inv_mass[s];
  };
  apply_mass(ctx, x, Ap, xs, ys);
  for (size_t k = 0; k < 4 * N; ++k) r[k] = b[k] - Ap[k];
  const Vec4d bb = dot4(b, b, ctx.threads);
  precondition();
  p = z;
  Vec4d rz = dot4(r, z, ctx.threads);
  bool active[4];
  double residual = 0;
  auto converged = [&]() {
    const Vec4d rr = dot4(r, r, ctx.threads);
    bool all = true;
    residual = 0;
    for (int c = 0; c < 4; ++c) {
      const double rel = bb[c] > 0 ? std::sqrt(rr[c] / bb[c]) : 0.0;
      residual = std::max(residual, rel);
      active[c] = rel > ctx.options.fit_tolerance;
      all = all && !active[c];
    }
    return all;
  };
  const int max_iter = std::max(ctx.options.fit_iterations, 0);
  int it = 0;
  ctx.progress.phase(0.0, 1.0);
  while (!converged() && it < max_iter) {
    apply_mass(ctx, p, Ap, xs, ys);
    const Vec4d pAp = dot4(p, Ap, ctx.threads);
    double alpha[4];
    for (int c = 0; c < 4; ++c) alpha[c] = (active[c] && pAp[c] > 0) ? rz[c] / pAp[c] : 0.0;
    for (size_t s = 0; s < N; ++s)
      for (int c = 0; c < 4; ++c) {
        x[4 * s + c] += float(alpha[c]) * p[4 * s + c];
        r[4 * s + c] -= float(alpha[c]) * Ap[4 * s + c];
      }
    precondition();
    const Vec4d rz_new = dot4(r, z, ctx.threads);
    for (int c = 0; c < 4; ++c) {
      const double beta = (active[c] && rz[c] > 0) ? rz_new[c] / rz[c] : 0.0;
      for (size_t s = 0; s < N; ++s) p[4 * s + c] = z[4 * s + c] + float(beta) * p[4 * s + c];
    }
    rz = rz_new;
    ++it;
    if (!ctx.progress.report(size_t(it), size_t(max_iter))) break;
  }
  ctx.progress.check();
  stats.fit_iterations = it;
  stats.fit_residual = residual;
}

}  // namespace meshcolors
