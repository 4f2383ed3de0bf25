// sample(): levels, storage, then the chosen sampler, with the memory check up front.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>

#include "sampling.h"
#include "texel_fetch.h"

namespace meshcolors {

void validate_images(const Mesh& mesh, const Image* images, size_t image_count);
void choose_levels_with_progress(const Mesh& mesh, const Image* images, size_t image_count, const SampleOptions& o,
                                 uint8_t* out, Progress& progress);

namespace {

// Area and fit can overshoot next to sharp edges; clamp into the range the images hold (over
// all images the mesh uses), per channel.
void source_range(const SampleContext& ctx, float lo[4], float hi[4]) {
  for (int c = 0; c < 4; ++c) lo[c] = INFINITY, hi[c] = -INFINITY;
  for (size_t f = 0; f < ctx.mesh.face_count(); ++f) {
    const Image& im = ctx.images[ctx.mesh.face_image[f]];
    for (int c = 0; c < 4; ++c) lo[c] = std::min(lo[c], im.min_value[c]), hi[c] = std::max(hi[c], im.max_value[c]);
    if (im.wrap_u == Wrap::Clip || im.wrap_v == Wrap::Clip)  // black outside (alpha 0 or 1)
      for (int c = 0; c < (im.has_alpha ? 4 : 3); ++c) lo[c] = std::min(lo[c], 0.0f);
    if (im.normal_map != NormalMap::None)  // samples are object-space codes, not the texels' range
      for (int c = 0; c < 3; ++c) lo[c] = std::min(lo[c], 0.0f), hi[c] = std::max(hi[c], 1.0f);
  }
}

MeshColors run(const Mesh& mesh, const Image* images, size_t image_count, const uint8_t* face_r,
               const SampleOptions& options, SampleStats* stats_out, Progress& progress,
               std::chrono::steady_clock::time_point start) {
  validate(options);
  validate_images(mesh, images, image_count);
  const size_t F = mesh.face_count();
  for (size_t f = 0; f < F; ++f)
    if (face_r[f] > kMaxLevel) throw Error("face " + std::to_string(f) + " has a level above " + std::to_string(kMaxLevel));
  // Working memory before anything large is allocated: samples, slots and the gather map.
  double samples = double(mesh.vertex_count), slots = 0;
  for (size_t f = 0; f < F; ++f) {
    const uint32_t S = level_segments(face_r[f]);
    slots += double(slot_count(mesh.face_size(f), S));
    samples += double(interior_count(mesh.face_size(f), S)) + double(mesh.face_size(f)) * (S - 1) * 0.5;
  }
  const double per_sample = options.method == Method::Fit ? 16.0 * 7 + 8 : 16.0 * 2 + 8;
  const double per_slot = options.method == Method::Fit ? 16.0 * 3 + 4 : 16.0 + 4 + 12;
  const double bytes = samples * per_sample + slots * per_slot;
  if (bytes > double(options.max_bytes))
    throw ResourceError("sampling would need about " + std::to_string(bytes / double(1 << 30)) +
                        " GiB of working memory, over the limit of " +
                        std::to_string(double(options.max_bytes) / double(1 << 30)) + " GiB; lower the resolution");
  // Set-up (storage, slot maps) can take seconds at high r: give the callback a chance first.
  progress.phase(0, 0);
  progress.report(0, 1);
  progress.check();
  MeshColors colors = allocate_colors(mesh, face_r, options.max_bytes, options.threads);
  SampleContext ctx{mesh, images, options, colors, slot_offsets(mesh, colors), {}, progress, options.threads};
  ctx.weight_scale = weight_scale(mesh, images, options.weighting, options.threads);
  // Point, area and fit work on compact boundary slots (boundary_slots.cpp); the full slot
  // arrays' gather map is built for the method that still uses it.
  if (options.method == Method::Average)
    ctx.gather = build_boundary_gather(mesh, colors, ctx.offsets, options.threads);
  progress.report(0, 1);
  progress.check();
  SampleStats stats;
  // Progress: each step reports into its own share of this call's scope.
  const double scope_begin = progress.scope_begin(), scope_end = progress.scope_end();
  auto step = [&](double begin, double end) {
    progress.scope(scope_begin + (scope_end - scope_begin) * begin, scope_begin + (scope_end - scope_begin) * end);
  };
  if (options.method == Method::Point) {
    step(0, 0.95);
    sample_point(ctx);
  } else if (options.method == Method::Area) {
    step(0, 0.9);
    // The clamp inside the area pass (where each sample is written): one pass over the storage
    // less (~3 ns per sample on spot).
    source_range(ctx, ctx.clamp_lo, ctx.clamp_hi);
    ctx.clamp = true;
    sample_area(ctx, nullptr, nullptr);
    stats.clamped = ctx.clamped;
  } else if (options.method == Method::Average) {
    step(0, 0.9);
    std::vector<float> b, mass;
    hat_integrals(ctx, nullptr, b, mass);
    float* c = colors.colors.data();
    for (size_t s = 0; s < mass.size(); ++s)
      for (int ch = 0; ch < 4; ++ch) c[4 * s + ch] = mass[s] > 0 ? b[4 * s + ch] / mass[s] : 0.0f;
  } else {  // fit: M c = b with b = M c_point + residual, solved from the point colors
    step(0, 0.5);
    std::vector<float> residual, mass;
    sample_area(ctx, &residual, &mass);
    step(0.5, 0.95);
    source_range(ctx, ctx.clamp_lo, ctx.clamp_hi);  // sample_fit clamps in its last pass
    sample_fit(ctx, residual, mass, stats);
  }
  progress.check();
  stats.samples = ctx.colors.sample_count();
  stats.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (stats_out) *stats_out = stats;
  progress.scope(0, 1);
  progress.phase(1, 1);
  progress.finish();  // the last call, at 1.0: its answer counts too
  return colors;
}

}  // namespace

MeshColors sample_with_levels(const Mesh& mesh, const Image* images, size_t image_count, const uint8_t* face_r,
                              const SampleOptions& options, SampleStats* stats) {
  Progress progress(&options.progress);
  return run(mesh, images, image_count, face_r, options, stats, progress, std::chrono::steady_clock::now());
}

MeshColors sample(const Mesh& mesh, const Image* images, size_t image_count, const SampleOptions& options,
                  SampleStats* stats) {
  const auto start = std::chrono::steady_clock::now();
  Progress progress(&options.progress);
  std::vector<uint8_t> levels(mesh.face_count());
  const bool slow_levels = options.policy == Policy::ErrorTarget || options.policy == Policy::Auto;
  progress.scope(0, slow_levels ? 0.4 : 0.0);
  choose_levels_with_progress(mesh, images, image_count, options, levels.data(), progress);
  progress.scope(slow_levels ? 0.4 : 0.0, 1.0);
  return run(mesh, images, image_count, levels.data(), options, stats, progress, start);
}

}  // namespace meshcolors
