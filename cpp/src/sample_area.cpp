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

#include "normal_map.h"
#include "sampling.h"
#include "texel_fetch.h"

namespace meshcolors {

void integrate_face(const Mesh& mesh, size_t f, uint32_t S, const Image& image, const SampleOptions& options,
                    const float* base, float* num, float* den, double weight_scale) {
  const uint32_t size = mesh.face_size(f);
  const uint64_t n_slots = slot_count(size, S);
  std::fill(num, num + 4 * n_slots, 0.0f);
  std::fill(den, den + n_slots, 0.0f);
  // Plain averages need the hat's shape resolved; residuals vanish on the lattice, centroids do.
  const QuadratureRule rule = face_rule(mesh, f, S, image, options, base == nullptr);
  const float* t0 = mesh.uv(mesh.corner(f, 0));
  const TexelFrame frame = texel_frame(image, t0[0], t0[1]);
  float c[4];
  // A normal map decodes each tap in the face's tangent frame (before the base is subtracted:
  // the base is already decoded); the branch is per face, ordinary images decode nothing.
  auto integrate = [&](const auto& decode) {
    for_each_quadrature_point(mesh, f, S, *rule.points, options.weighting, image, frame,
                              [&](const uint64_t* slots, const float* phi, int count, double w, float lx, float ly,
                                  float x, float y) {
      fetch_bilinear(image, frame, lx, ly, c);
      decode(x, y, c);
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
  sample_point(ctx);
  std::vector<float> point_slots(4 * ctx.slot_total());
  scatter_to_slots(ctx.mesh, ctx.colors, ctx.offsets, ctx.colors.colors.data(), point_slots.data(), ctx.threads);
  std::vector<float> r, mass;
  hat_integrals(ctx, point_slots.data(), r, mass);
  std::vector<float> point = ctx.colors.colors;
  float* c = ctx.colors.colors.data();
  for (size_t s = 0; s < mass.size(); ++s)
    if (mass[s] > 0)
      for (int ch = 0; ch < 4; ++ch) c[4 * s + ch] += r[4 * s + ch] / mass[s];
  if (residual) *residual = std::move(r);
  if (mass_out) *mass_out = std::move(mass);
  return point;
}

}  // namespace meshcolors
