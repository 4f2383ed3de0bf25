// Filling a mesh color texture (C. Yuksel, "Mesh Color Textures", HPG 2017, sections 3-4):
// level-l mesh colors into their blocks, the extra texels c3 = c1 + c2 - c0 of unshared
// diagonals, and the 8-bit adjustment (the paper's delta iteration) done on the shared sample
// data, so that every copy of an edge stays identical.
#include <algorithm>
#include <array>
#include <chrono>
#include <utility>
#include <cmath>

#include "big_buffer.h"
#include "mip.h"
#include "texture_internal.h"

namespace meshcolors {

TexelRef texel_ref(const Mesh& mesh, const MeshColors& colors, size_t f, uint32_t S_l, uint32_t i, uint32_t j) {
  TexelRef out;
  const uint32_t size = mesh.face_size(f);
  const uint32_t S = level_segments(colors.face_r[f]);
  auto add = [&](uint32_t a, uint32_t b, double w) {
    if (w <= 0) return;
    const SampleRef r = sample_ref(mesh, colors, f, a, b);
    for (int k = 0; k < r.count; ++k) {
      out.index[out.count] = r.index[k];
      out.weight[out.count] = float(w * r.weight[k]);
      ++out.count;
    }
  };
  if (S == S_l) {
    add(i, j, 1.0);
    return out;
  }
  // The face's lattice is coarser than its block (r_f below the texture's levels): linear
  // interpolation as in evaluate_lattice, exact at these dyadic positions.
  const uint32_t ratio = S_l / S;
  const double X = double(i) / ratio, Y = double(j) / ratio;
  const int64_t Si = S;
  if (size == 3) {
    const int64_t a = std::clamp<int64_t>(int64_t(std::floor(X)), 0, Si - 1);
    const int64_t b = std::clamp<int64_t>(int64_t(std::floor(Y)), 0, Si - 1 - a);
    const double fx = X - double(a), fy = Y - double(b);
    if (a + b == Si - 1 || fx + fy <= 1) {
      add(uint32_t(a), uint32_t(b), 1 - fx - fy);
      add(uint32_t(a + 1), uint32_t(b), fx);
      add(uint32_t(a), uint32_t(b + 1), fy);
    } else {
      add(uint32_t(a + 1), uint32_t(b + 1), fx + fy - 1);
      add(uint32_t(a), uint32_t(b + 1), 1 - fx);
      add(uint32_t(a + 1), uint32_t(b), 1 - fy);
    }
  } else {
    const int64_t a = std::clamp<int64_t>(int64_t(std::floor(X)), 0, Si - 1);
    const int64_t b = std::clamp<int64_t>(int64_t(std::floor(Y)), 0, Si - 1);
    const double fx = X - double(a), fy = Y - double(b);
    add(uint32_t(a), uint32_t(b), (1 - fx) * (1 - fy));
    add(uint32_t(a + 1), uint32_t(b), fx * (1 - fy));
    add(uint32_t(a + 1), uint32_t(b + 1), fx * fy);
    add(uint32_t(a), uint32_t(b + 1), (1 - fx) * fy);
  }
  return out;
}

namespace {

struct Cell {
  TexelRef c0, c1, c2;
};

// Cells of the unshared diagonals of one level: lower-left lattice (i-1, S-i), the extra texel
// at (i, S+1-i), for i = 1..S.
std::vector<Cell> level_cells(const Mesh& mesh, const MeshColors& colors, const MeshColorTexture& t, int level) {
  std::vector<Cell> cells;
  for (size_t f = 0; f < mesh.face_count(); ++f) {
    if (!t.faces[f].extras) continue;
    const uint32_t S = layout_segments(t, f, level);
    for (uint32_t i = 1; i <= S; ++i)
      cells.push_back({texel_ref(mesh, colors, f, S, i - 1, S - i), texel_ref(mesh, colors, f, S, i, S - i),
                       texel_ref(mesh, colors, f, S, i - 1, S + 1 - i)});
  }
  return cells;
}

// The paper's iteration: where c3 = c1 + c2 - c0 leaves [0, 1], move c1 and c2 by delta and c0
// by -delta, delta = (target - c3) / 3, so c3 lands on the target; stored samples stay in [0, 1].
// Adding delta to every sample behind a texel moves the texel by delta (its weights sum to 1).
void adjust(MeshColors& colors, const std::vector<Cell>& cells, const TextureOptions& o, TextureStats& st) {
  if (cells.empty()) return;
  float* s = colors.colors.data();
  const float lo = float(o.adjust_margin), hi = float(1.0 - o.adjust_margin);
  // The first value of every sample the iteration moves (for the stats), kept as it is first
  // touched: a full copy of the colors was 192 MB on spot at r = 6 for a few thousand samples.
  std::vector<uint64_t> seen;  // bit per stored sample, allocated at the first move
  std::vector<std::pair<uint64_t, std::array<float, 4>>> before;
  int it = 0;
  size_t remaining = 0;
  for (;; ++it) {
    remaining = 0;
    bool final_pass = it >= o.adjust_iterations;
    for (const Cell& c : cells) {
      float v0[4], v1[4], v2[4];
      texel_value(c.c0, s, v0);
      texel_value(c.c1, s, v1);
      texel_value(c.c2, s, v2);
      for (int ch = 0; ch < 4; ++ch) {
        const float v3 = v1[ch] + v2[ch] - v0[ch];
        if (v3 >= 0.0f && v3 <= 1.0f) continue;
        ++remaining;
        if (final_pass) continue;
        if (seen.empty()) seen.assign(colors.sample_count() / 64 + 1, 0);
        const float delta = ((v3 > 1.0f ? hi : lo) - v3) / 3.0f;
        auto move = [&](const TexelRef& r, float d) {
          for (int k = 0; k < r.count; ++k) {
            const uint64_t i = r.index[k];
            if (!(seen[i / 64] >> (i % 64) & 1)) {
              seen[i / 64] |= uint64_t(1) << (i % 64);
              before.push_back({i, {s[4 * i], s[4 * i + 1], s[4 * i + 2], s[4 * i + 3]}});
            }
            float& x = s[4 * i + ch];
            x = std::clamp(x + d, 0.0f, 1.0f);
          }
        };
        move(c.c1, delta);
        move(c.c2, delta);
        move(c.c0, -delta);
        texel_value(c.c0, s, v0);
        texel_value(c.c1, s, v1);
        texel_value(c.c2, s, v2);
      }
    }
    if (remaining == 0 || final_pass) break;
  }
  st.adjust_iterations = std::max(st.adjust_iterations, it);
  st.unresolved_extras += remaining;
  for (const auto& [i, v] : before) {
    float m = 0;
    for (int c = 0; c < 4; ++c) m = std::max(m, std::fabs(v[c] - s[4 * i + c]));
    if (m > 0) ++st.adjusted_samples;
    st.max_adjustment = std::max(st.max_adjustment, double(m));
  }
}

// out = the parts one after the other (each part freed once copied).
template <class T>
void join_parts(std::vector<std::vector<T>>& parts, std::vector<T>& out) {
  size_t n = 0;
  for (const std::vector<T>& v : parts) n += v.size();
  out.clear();
  out.reserve(n);
  for (std::vector<T>& v : parts) {
    out.insert(out.end(), v.begin(), v.end());
    std::vector<T>().swap(v);
  }
}

void write_level(const Mesh& mesh, const MeshColors& colors, MeshColorTexture& t, TextureTexelRules& rules, int level,
                 int threads) {
  TextureImage& img = t.levels[level];
  img.width = t.level_width[level];
  img.height = t.level_height[level];
  
  reserve_faulted(img.texels, size_t(img.width) * img.height * 4, threads);
  img.texels.assign(size_t(img.width) * img.height * 4, 0.0f);
  const int W = img.width, H = img.height;
  auto at = [&](int64_t x, int64_t y) -> float* { return &img.texels[(size_t(H - 1 - y) * W + size_t(x)) * 4]; };
  // Faces write disjoint texels, so the parallel loop is deterministic.
  parallel_for(mesh.face_count(), 256, threads, [&](size_t begin, size_t end) {
    for (size_t f = begin; f < end; ++f) {
      const uint32_t size = mesh.face_size(f), S = layout_segments(t, f, level);
      const bool direct = level_segments(colors.face_r[f]) == S;
      const float* interior = colors.colors.data() + 4 * (colors.face_base() + colors.face_first[f]);
      int64_t x0, y0;
      lattice_texel(mesh, t, f, level, 0, 0, &x0, &y0);
      const FacePlacement& p = t.faces[f];
      auto skip = [&](uint32_t i, uint32_t j) {
        // The shared diagonal is written once, by the pair's first face (same values).
        return p.shared_edge >= 0 && (p.shared_edge == 0 ? j == 0 : p.shared_edge == 1 ? i + j == S : i == 0);
      };
      auto texel = [&](uint32_t i, uint32_t j) {
        return at(x0 + int64_t(i) * p.d1[0] + int64_t(j) * p.d2[0], y0 + int64_t(i) * p.d1[1] + int64_t(j) * p.d2[1]);
      };
      if (direct && S == 1) {
        // A block at vertex colors (r_f = 0, or a level at or past r_f): its corners alone, the
        // sums the edge loop below makes at position 0 (0 + 1 * s, which keeps -0 as +0). Nearly
        // every face of the 1M-triangle grid (issue 13 goal 6) is here at every level: the general
        // path below cost about 410 instructions per such face and level.
        static const uint8_t corner_tri[3][2] = {{0, 0}, {1, 0}, {0, 1}};
        static const uint8_t corner_quad[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
        const float* samples = colors.colors.data();
        for (uint32_t k = 0; k < size; ++k) {
          const uint32_t i = size == 3 ? corner_tri[k][0] : corner_quad[k][0];
          const uint32_t j = size == 3 ? corner_tri[k][1] : corner_quad[k][1];
          if (skip(i, j)) continue;
          float* out = texel(i, j);
          const float* v = samples + 4 * size_t(mesh.vertex(f, k));
          for (int c = 0; c < 4; ++c) out[c] = 0.0f + 1.0f * v[c];
        }
        continue;
      }
      if (!direct) {  // a coarser face lattice: every texel interpolated
        for (uint32_t j = 0; j <= S; ++j)
          for (uint32_t i = 0; i <= (size == 3 ? S - j : S); ++i)
            if (!skip(i, j)) texel_value(texel_ref(mesh, colors, f, S, i, j), colors.colors.data(), texel(i, j));
        continue;
      }
      // Boundary texels, edge by edge ((edge k, position 0 .. S - 1) visits each once, corners
      // at position 0 of the edge leaving them): what sample_ref() gives for each, with the
      // edge looked up once per edge, not per texel (sample_ref was 21% of the pack's
      // instructions on spot at r = 5); the sums are texel_value()'s (0 + w0 s0 + w1 s1).
      const float* samples = colors.colors.data();
      for (uint32_t k = 0; k < size; ++k) {
        const uint32_t pv = mesh.vertex(f, k), e = mesh.face_edges[mesh.face_first[f] + k];
        const uint32_t a = mesh.edge_vertices[2 * e], b = mesh.edge_vertices[2 * e + 1];
        const uint32_t Se = level_segments(colors.edge_r[e]), ratio = S / Se;
        const uint64_t edge0 = colors.edge_base() + colors.edge_first[e];
        auto edge_sample = [&](uint32_t t) -> uint64_t { return t == 0 ? a : t == Se ? b : edge0 + (t - 1); };
        for (uint32_t pos = 0; pos < S; ++pos) {
          uint32_t i, j;
          edge_lattice(size, S, k, pos, &i, &j);
          if (skip(i, j)) continue;
          float* out = texel(i, j);
          for (int c = 0; c < 4; ++c) out[c] = 0;
          if (pos == 0) {
            for (int c = 0; c < 4; ++c) out[c] += 1.0f * samples[4 * size_t(pv) + c];
            continue;
          }
          const uint32_t x = pv == a ? pos : S - pos, t = x / ratio, rem = x % ratio;
          const uint64_t s0 = edge_sample(t);
          if (rem == 0) {
            for (int c = 0; c < 4; ++c) out[c] += 1.0f * samples[4 * s0 + c];
            continue;
          }
          const float w = float(rem) / float(ratio), w0 = 1 - w;
          const uint64_t s1 = edge_sample(t + 1);
          for (int c = 0; c < 4; ++c) out[c] += w0 * samples[4 * s0 + c];
          for (int c = 0; c < 4; ++c) out[c] += w * samples[4 * s1 + c];
        }
      }
      // ...then the interior, whose samples map one to one in the face's own order: a row of
      // the lattice is a run of texels a fixed stride apart (d1 in texels; y up, rows top-down).
      const ptrdiff_t step = 4 * (ptrdiff_t(p.d1[0]) - ptrdiff_t(p.d1[1]) * W);
      for (uint32_t j = 1; j + 1 <= S; ++j) {
        const uint32_t last = size == 3 ? S - j - 1 : S - 1;  // interior i = 1 .. last
        if (last < 1) continue;
        float* out = at(x0 + p.d1[0] + int64_t(j) * p.d2[0], y0 + p.d1[1] + int64_t(j) * p.d2[1]);
        const float* v = interior + 4 * interior_index(size, S, 1, j);
        for (uint32_t i = 1; i <= last; ++i, out += step, v += 4)
          for (int c = 0; c < 4; ++c) out[c] = v[c];
      }
    }
  });
  // Boundary texels between two samples of a coarser edge (for the 8-bit re-rounding), and the
  // extra texels (c3 = c1 + c2 - c0 of the texels written above), face by face in fixed chunks,
  // each chunk into its own lists, joined in chunk order: the lists are in face order whatever
  // the thread count. An extra texel is its own face's and c0, c1, c2 are lattice texels of that
  // face, so the chunks write disjoint texels. On one thread these loops were about 0.1 s of the
  // pack of the 1M-triangle grid (issue 13 goal 6; 240M instructions over its 4 levels).
  const size_t F = mesh.face_count();
  constexpr size_t kGrain = 4096;
  const size_t chunks = (F + kGrain - 1) / kGrain;
  std::vector<std::vector<InterpTexel>> interp_parts(chunks);
  std::vector<std::vector<ExtraTexel>> extra_parts(chunks);
  parallel_for(F, kGrain, threads, [&](size_t begin, size_t end) {
    std::vector<InterpTexel>& interps = interp_parts[begin / kGrain];
    std::vector<ExtraTexel>& extras = extra_parts[begin / kGrain];
    for (size_t f = begin; f < end; ++f) {
      const uint32_t size = mesh.face_size(f), S = layout_segments(t, f, level);
      // No edge is coarser than one segment: interpolated texels need S >= 2.
      for (uint32_t k = 0; S > 1 && k < size; ++k) {
        const uint32_t Se = level_segments(colors.edge_r[mesh.face_edges[mesh.face_first[f] + k]]);
        if (Se >= S) continue;
        const uint32_t ratio = S / Se;
        auto edge_texel = [&](uint32_t pos, int64_t* x, int64_t* y) {
          uint32_t i, j;
          edge_lattice(size, S, k, pos, &i, &j);
          lattice_texel(mesh, t, f, level, i, j, x, y);
        };
        for (uint32_t pos = 1; pos < S; ++pos) {
          if (pos % ratio == 0) continue;
          int64_t x, y, xa, ya, xb, yb;
          edge_texel(pos, &x, &y);
          edge_texel(pos - pos % ratio, &xa, &ya);
          edge_texel(pos - pos % ratio + ratio, &xb, &yb);
          interps.push_back({uint32_t(x), uint32_t(y), uint32_t(xa), uint32_t(ya), uint32_t(xb), uint32_t(yb),
                             float(pos % ratio) / float(ratio)});
        }
      }
      if (!t.faces[f].extras) continue;
      for (uint32_t i = 1; i <= S; ++i) {
        int64_t p[4][2];
        const int64_t lat[4][2] = {{i, S + 1 - i}, {i - 1, S - i}, {i, S - i}, {i - 1, S + 1 - i}};
        for (int k = 0; k < 4; ++k) lattice_texel(mesh, t, f, level, lat[k][0], lat[k][1], &p[k][0], &p[k][1]);
        ExtraTexel e{uint32_t(p[0][0]), uint32_t(p[0][1]), uint32_t(p[1][0]), uint32_t(p[1][1]),
                     uint32_t(p[2][0]), uint32_t(p[2][1]), uint32_t(p[3][0]), uint32_t(p[3][1])};
        float* c3 = at(e.x, e.y);
        const float *c0 = at(e.x0, e.y0), *c1 = at(e.x1, e.y1), *c2 = at(e.x2, e.y2);
        for (int c = 0; c < 4; ++c) c3[c] = c1[c] + c2[c] - c0[c];
        extras.push_back(e);
      }
    }
  });
  join_parts(interp_parts, rules.interps[level]);
  join_parts(extra_parts, rules.extras[level]);
}

}  // namespace

void fill_texture(const Mesh& mesh, const TextureOptions& o, MeshColors colors, MeshColorTexture& t,
                  Progress& progress) {
  const int L = t.level_count - 1;
  t.levels.assign(L + 1, TextureImage{});
  auto rules = std::make_shared<TextureTexelRules>();
  rules->extras.assign(L + 1, {});
  rules->interps.assign(L + 1, {});
  t.level_samples.assign(L + 1, 0);
  t.level_colors.clear();
  t.level_colors.reserve(L + 1);
  const VertexEdges ve = L > 0 ? vertex_edges(mesh, o.threads) : VertexEdges{};  // once for every level
  for (int l = 0; l <= L; ++l) {
    progress.phase(double(l) / (L + 1), double(l + 1) / (L + 1));
    if (!progress.report(0, 1)) progress.check();
    // Level l holds one full-weighting step of level l - 1 as stored (that is, mip_level() of
    // the adjusted colors), adjusted again: filtering can move a level's extra texels out of
    // range on its own. One step from the level above costs a quarter of the one before.
    const auto tm = std::chrono::steady_clock::now();
    MeshColors c = l == 0 ? std::move(colors) : mip_step(mesh, t.level_colors[l - 1], ve, o.threads);
    t.stats.mip_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - tm).count();
    if (o.adjust_8bit) adjust(c, level_cells(mesh, c, t, l), o, t.stats);
    write_level(mesh, c, t, *rules, l, o.threads);
    t.level_samples[l] = c.sample_count();
    t.level_colors.push_back(std::move(c));
  }
  t.texel_rules = std::move(rules);
  progress.check();
}

}  // namespace meshcolors
