// The point sampler (SPEC 4): one bilinear tap of the source at each sample's UV in each face
// that holds it; a sample with several UV images (on a seam, at a vertex) averages its taps.
#include "normal_map.h"
#include "sampling.h"
#include "texel_fetch.h"

namespace meshcolors {

void sample_point(SampleContext& ctx) {
  const Mesh& mesh = ctx.mesh;
  const size_t F = mesh.face_count();
  std::vector<float> taps(4 * ctx.slot_total()), ones(ctx.slot_total(), 1.0f);
  ctx.progress.phase(0.0, 1.0);
  parallel_for(F, 64, ctx.threads, [&](size_t begin, size_t end) {
    for (size_t f = begin; f < end; ++f) {
      const uint32_t size = mesh.face_size(f), S = level_segments(ctx.colors.face_r[f]);
      const Image& image = ctx.images[mesh.face_image[f]];
      float* out = taps.data() + 4 * ctx.offsets[f];
      const float* t0 = mesh.uv(mesh.corner(f, 0));
      const TexelFrame frame = texel_frame(image, t0[0], t0[1]);
      glm::vec2 c[4];
      for (uint32_t k = 0; k < size; ++k) {
        const float* t = mesh.uv(mesh.corner(f, k));
        frame.local(image, t[0], t[1], &c[k].x, &c[k].y);
      }
      const float invS = 1.0f / float(S);
      // A normal map decodes each tap in the face's tangent frame; the branch is per face, and
      // ordinary images run the loop with a decode that compiles to nothing.
      auto lattice = [&](const auto& decode) {
        for (uint32_t j = 0; j <= S; ++j)
          for (uint32_t i = 0; i <= (size == 3 ? S - j : S); ++i, out += 4) {
            const float x = float(i) * invS, y = float(j) * invS;
            const glm::vec2 p = size == 3 ? c[0] + x * (c[1] - c[0]) + y * (c[2] - c[0])
                                          : (1 - x) * (1 - y) * c[0] + x * (1 - y) * c[1] + x * y * c[2] + (1 - x) * y * c[3];
            fetch_bilinear(image, frame, p.x, p.y, out);
            decode(x, y, out);
          }
      };
      if (image.normal_map == NormalMap::Tangent) lattice(TangentDecode{face_tangent_frame(mesh, f)});
      else lattice(NoDecode{});
    }
  }, &ctx.progress);
  ctx.progress.check();
  const size_t N = ctx.colors.sample_count();
  std::vector<float> count(N);
  // Only slots that sit exactly on a stored sample count as its taps.
  gather_from_slots(mesh, ctx.colors, ctx.offsets, ctx.gather, taps.data(), ctx.colors.colors.data(), ctx.threads, 4, true);
  gather_from_slots(mesh, ctx.colors, ctx.offsets, ctx.gather, ones.data(), count.data(), ctx.threads, 1, true);
  for (size_t s = 0; s < N; ++s)
    if (count[s] > 0)
      for (int c = 0; c < 4; ++c) ctx.colors.colors[4 * s + c] /= count[s];
}

}  // namespace meshcolors
