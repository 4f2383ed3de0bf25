// Layout of a mesh color texture (C. Yuksel, "Mesh Color Textures", HPG 2017, sections 3-4):
// faces into blocks, blocks into rows with 4D coordinates, the two containers, and the
// maximum texture size.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <string>
#include <utility>

#include "big_buffer.h"
#include "texture_internal.h"

namespace meshcolors {

namespace {

enum class Kind : uint8_t { Shared, Unshared, Lone, Quad };

struct Block {
  Kind kind;
  uint8_t r;            // block resolution log2
  uint32_t face[2];     // second is UINT32_MAX for one-face blocks
  uint32_t shared_k[2]; // Shared: the shared edge's index in each face
  int64_t xs = 0, ys = 0;  // scalable origin (level-0 texels, multiple of 2^r)
  int64_t xd = 0, yd = 0;  // constant origin (texels)
  int cw() const { return kind == Kind::Unshared ? 4 : 1; }
};

struct Placed {
  int64_t w0 = 0, h0 = 0;  // base size
  std::vector<int64_t> w, h;
  int chain_levels = 1;    // levels the chain holds: as many as fit max_size (at least level 0)
  int64_t chain_w = 0, chain_h = 0, atlas_w = 0, atlas_h = 0;
  std::vector<int64_t> atlas_x, atlas_y;
};

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Shelf packing of blocks[begin, end) (sorted largest first) relative to the origin (0, 0): a
// row is as tall as its first block; the next row starts S_row + 1 texels higher, split into its
// scalable and constant parts so that every level is the same packing scaled. Sums of larger
// powers of two keep each u_s a multiple of the block's S.
void shelf(std::vector<Block>& blocks, size_t begin, size_t end, int64_t row_width) {
  int64_t xs = 0, xd = 0, ys = 0, yd = 0, row_S = -1;
  for (size_t k = begin; k < end; ++k) {
    Block& b = blocks[k];
    const int64_t S = int64_t(1) << b.r;
    if (row_S >= 0 && xs + xd + S + b.cw() > row_width && xs + xd > 0) {
      ys += row_S;
      yd += 1;
      xs = xd = 0;
      row_S = -1;
    }
    if (row_S < 0) row_S = S;
    b.xs = xs, b.xd = xd, b.ys = ys, b.yd = yd;
    xs += S;
    xd += b.cw();
  }
}

// Extent of a set of blocks at every level 0..L (texels of that level).
struct Extents {
  std::vector<int64_t> w, h;
  explicit Extents(int L) : w(L + 1, 0), h(L + 1, 0) {}
  void add(const Block& b, int64_t ox_s, int64_t ox_d, int64_t oy_s, int64_t oy_d) {
    for (size_t l = 0; l < w.size(); ++l) {
      const int lb = std::min<int>(int(l), b.r);
      const int64_t S = (int64_t(1) << b.r) >> lb;
      w[l] = std::max(w[l], ((ox_s + b.xs) >> lb) + ox_d + b.xd + S + b.cw());
      h[l] = std::max(h[l], ((oy_s + b.ys) >> lb) + oy_d + b.yd + S + 1);
    }
  }
  double cost() const {
    double c = 0;
    for (size_t l = 0; l < w.size(); ++l) c += double(w[l]) * double(h[l]);
    return c;
  }
};

// Origin O(l) = O_s / 2^min(l, r) + O_d (O_s a multiple of 2^r) for a group of blocks of
// resolution r placed past the far edge E(l) of what is placed already: O(l) >= E(l) at every
// level, so nothing overlaps at any level. Candidates are tight at level 0 and one other level j
// (O_s (1 - 2^-min(j, r)) = E(0) - E(j)); O_d is then the least that clears every level.
std::vector<std::pair<int64_t, int64_t>> origins(const std::vector<int64_t>& E, int r) {
  const int L = int(E.size()) - 1;
  const int64_t unit = int64_t(1) << r;
  std::vector<int64_t> scal{0};
  for (int j = 1; j <= L; ++j) {
    const int lj = std::min(j, r);
    if (lj == 0) continue;
    const double os = double(E[0] - E[j]) / (1.0 - std::ldexp(1.0, -lj));
    scal.push_back(int64_t(std::floor(os / unit)) * unit);
    scal.push_back(int64_t(std::ceil(os / unit)) * unit);
  }
  std::sort(scal.begin(), scal.end());
  scal.erase(std::unique(scal.begin(), scal.end()), scal.end());
  std::vector<std::pair<int64_t, int64_t>> out;
  for (int64_t os : scal) {
    if (os < 0) continue;
    int64_t od = std::numeric_limits<int64_t>::min();
    for (int l = 0; l <= L; ++l) od = std::max(od, E[l] - (os >> std::min(l, r)));
    out.push_back({os, od});
  }
  return out;
}

// The blocks of one resolution r, blocks[begin, end): runs of equal width (a group is its
// quads and shared pairs, then its unshared pairs, then its lone triangles), and the summed
// block area (in block order, as it always was).
struct Group {
  size_t begin = 0, end = 0;
  int r = 0;
  double area = 0;
  std::vector<std::pair<size_t, int>> runs;  // (block count, cw)
};

std::vector<Group> make_groups(const std::vector<Block>& blocks) {
  std::vector<Group> groups;
  for (size_t begin = 0; begin < blocks.size();) {
    Group g;
    g.begin = begin;
    g.r = blocks[begin].r;
    const int64_t S = int64_t(1) << g.r;
    size_t end = begin;
    for (; end < blocks.size() && blocks[end].r == g.r; ++end) {
      const int cw = blocks[end].cw();
      g.area += double(S + cw) * double(S + 1);
      if (g.runs.empty() || g.runs.back().second != cw) g.runs.push_back({0, cw});
      ++g.runs.back().first;
    }
    g.end = end;
    groups.push_back(std::move(g));
    begin = end;
  }
  return groups;
}

// The extents at every level of a group shelf-packed at `row_width` at the origin, exactly as
// shelf() would place it (a row's blocks share their height, and its last block reaches
// furthest right at every level: each one before it ends at least S >> l + 1 texels earlier, so
// the row ends alone give the extents), counted run by run and row by row: no block is touched.
// place() measures 10 packings of about 7 shapes each; shelving every block of each was 0.93G
// instructions (about 0.4 s) on the 1M-triangle grid (issue 13 goal 6: 500k blocks at r = 0).
Extents shelf_extents(const Group& g, int L, int64_t row_width) {
  Extents local(L);
  const int r = g.r;
  const int64_t S = int64_t(1) << r;
  int64_t xs = 0, xd = 0, ys = 0, yd = 0;  // the current row's next block, as in shelf()
  bool empty = true;
  int64_t last_xs = 0, last_xd = 0;  // the last block placed
  int last_cw = 1;
  auto end_row = [&]() {
    for (size_t l = 0; l < local.w.size(); ++l) {
      const int lb = std::min<int>(int(l), r);
      const int64_t Sl = S >> lb;
      local.w[l] = std::max(local.w[l], (last_xs >> lb) + last_xd + Sl + last_cw);
      local.h[l] = std::max(local.h[l], (ys >> lb) + yd + Sl + 1);
    }
  };
  for (const auto& [count, cw] : g.runs) {
    const int64_t wb = S + cw;
    int64_t n = int64_t(count);
    while (n > 0) {
      if (!empty && xs + xd + wb > row_width) {
        end_row();
        ys += S, yd += 1, xs = xd = 0, empty = true;
      }
      // A row takes its first block whatever its width, then blocks while they fit.
      const int64_t room = row_width - (xs + xd);
      int64_t m = room >= wb ? room / wb : 0;
      if (empty) m = std::max<int64_t>(m, 1);
      m = std::min(m, n);
      last_xs = xs + S * (m - 1), last_xd = xd + cw * (m - 1), last_cw = cw;
      xs += S * m, xd += cw * m, n -= m, empty = false;
    }
  }
  if (!empty) end_row();
  return local;
}

// Level-aware packing (SPEC 5: faces at their coarsest lattice keep their block while the others
// shrink). Blocks of one resolution r form a group, shelf-packed on its own (every block in it
// shrinks alike, so it stays a shelf at every level). Groups are placed one after the other, in
// decreasing r or in increasing r (`coarse_first`), each to the right of or above the bounding
// boxes of all levels of what is placed, at an origin from origins(): no two blocks overlap at
// any level, and u_s stays a multiple of the block's S. Each group's side, row width and origin
// are the candidates' cheapest by the summed bounding-box areas of all levels; `first` scales the
// first group's row width (the caller tries several). The blocks get their positions only with
// `place_blocks` (the choice depends on the extents alone).
// Returns the extents of every level of the blocks as placed (exactly what measuring each block
// gives: every group's far edges move by its origin exactly).
Extents pack_groups(std::vector<Block>& blocks, std::vector<Group> groups, int L, double first, bool coarse_first,
                    bool place_blocks) {
  if (coarse_first) std::reverse(groups.begin(), groups.end());
  Extents q(L);
  bool placed_any = false;
  for (const Group& g : groups) {
    const size_t begin = g.begin, end = g.end;
    const int r = g.r;
    const int64_t S = int64_t(1) << r;
    const double area = g.area;
    const int64_t widest = S + 4;
    struct Option {
      bool top;
      int64_t row_width, os, od;
    };
    // (side, row width) candidates; each is measured once, then tried at every origin.
    std::vector<std::pair<bool, int64_t>> shapes;
    if (!placed_any) {
      shapes.push_back({true, std::max<int64_t>(widest, int64_t(std::ceil(std::sqrt(area) * first)))});
    } else {
      for (double m : {0.5, 1.0, 2.0}) shapes.push_back({true, std::max<int64_t>(widest, int64_t(std::ceil(q.w[0] * m)))});
      shapes.push_back({true, std::max<int64_t>(widest, int64_t(std::ceil(std::sqrt(area))))});
      for (double m : {0.5, 1.0, 2.0}) {
        // To the right, about m times as tall as what is placed: rows of (S + 1) texels.
        const double rows = std::max(1.0, std::floor(q.h[0] * m / double(S + 1)));
        shapes.push_back({false, std::max<int64_t>(widest, int64_t(std::ceil(area / (S + 1) / rows)) + widest)});
      }
    }
    const std::vector<std::pair<int64_t, int64_t>> top = placed_any ? origins(q.h, r) : std::vector<std::pair<int64_t, int64_t>>{{0, 0}};
    const std::vector<std::pair<int64_t, int64_t>> right = placed_any ? origins(q.w, r) : top;
    double best_cost = -1;
    Option best{};
    Extents best_q(L);
    for (size_t shape = 0; shape < shapes.size(); ++shape) {
      const auto& [is_top, row_width] = shapes[shape];
      // The group's extents at its own origin: at an origin (O_s, O_d) every far edge moves by
      // O_s >> min(l, r) + O_d exactly (O_s and u_s are multiples of 2^r).
      const Extents local = shelf_extents(g, L, row_width);
      for (const auto& [os, od] : is_top ? top : right) {
        Extents e = q;
        for (int l = 0; l <= L; ++l) {
          const int64_t shift = (os >> std::min(l, r)) + od;
          e.w[l] = std::max(e.w[l], local.w[l] + (is_top ? 0 : shift));
          e.h[l] = std::max(e.h[l], local.h[l] + (is_top ? shift : 0));
        }
        const double c = e.cost();
        if (best_cost < 0 || c < best_cost) best_cost = c, best = {is_top, row_width, os, od}, best_q = e;
      }
    }
    if (place_blocks) {
      shelf(blocks, begin, end, best.row_width);
      for (size_t k = begin; k < end; ++k) {
        Block& b = blocks[k];
        if (best.top) b.ys += best.os, b.yd += best.od;
        else b.xs += best.os, b.xd += best.od;
      }
    }
    q = best_q;
    placed_any = true;
  }
  return q;
}

// The atlas: level 0 at the bottom-left, levels 1..L packed around it bottom-left first on a
// skyline, within a width of w0 + w_l (l = 0..L: the candidates); the smallest area wins (ties:
// the first candidate). Levels never overlap: each sits on the skyline of those before it.
void atlas(Placed& p, int L) {
  double best = -1;
  for (int c = 0; c <= L; ++c) {
    const int64_t limit = p.w0 + (c == 0 ? 0 : p.w[c]);
    std::vector<std::pair<int64_t, int64_t>> sky{{0, 0}};  // (x from, height) steps, x ascending
    std::vector<int64_t> ax(L + 1, 0), ay(L + 1, 0);
    int64_t W = 0, H = 0;
    for (int l = 0; l <= L; ++l) {
      int64_t bx = 0, by = -1;
      for (size_t k = 0; k < sky.size(); ++k) {
        const int64_t x = sky[k].first;
        if (x + p.w[l] > limit && x > 0) break;
        int64_t y = 0;
        for (size_t m = k; m < sky.size() && sky[m].first < x + p.w[l]; ++m) y = std::max(y, sky[m].second);
        if (by < 0 || y < by) bx = x, by = y;
      }
      ax[l] = bx, ay[l] = by;
      W = std::max(W, bx + p.w[l]), H = std::max(H, by + p.h[l]);
      // Raise the skyline over [bx, bx + w) to by + h.
      const int64_t x1 = bx + p.w[l];
      int64_t after = 0;  // height at x1 before the change
      for (const auto& st : sky)
        if (st.first <= x1) after = st.second;
      std::vector<std::pair<int64_t, int64_t>> next;
      for (const auto& st : sky)
        if (st.first < bx) next.push_back(st);
      next.push_back({bx, by + p.h[l]});
      next.push_back({x1, after});
      for (const auto& st : sky)
        if (st.first > x1) next.push_back(st);
      sky = std::move(next);
    }
    const double area = double(W) * double(H);
    if (best < 0 || area < best) {
      best = area;
      p.atlas_x = ax, p.atlas_y = ay, p.atlas_w = W, p.atlas_h = H;
    }
  }
}

// From the extents of every level 0..L of the blocks as placed (pack_groups()): the chain (level
// 0 as large as every level it holds needs: W >> l must hold level l) and the atlas (atlas()).
Placed measure(const Extents& e, int L, int64_t max_size) {
  Placed p;
  p.w = e.w;
  p.h = e.h;
  p.w0 = p.w[0], p.h0 = p.h[0];
  // A chain level is W >> l: level 0 must hold 2^l times every coarser level's blocks. The chain
  // keeps the levels that fit max_size (level 0 always: the atlas is at least as large).
  p.chain_w = p.w0, p.chain_h = p.h0, p.chain_levels = 1;
  for (int l = 1; l <= L; ++l) {
    const int64_t cw = std::max(p.chain_w, p.w[l] << l), ch = std::max(p.chain_h, p.h[l] << l);
    if (std::max(cw, ch) > max_size) break;
    p.chain_w = cw, p.chain_h = ch, p.chain_levels = l + 1;
  }
  atlas(p, L);
  return p;
}

struct Layout {
  std::vector<Block> blocks;
  Placed placed;
  size_t paired = 0, triangles = 0, quads = 0;
  bool matching_maximum = true;
  int L = 0;
};

// Blocks for the given colors: maximum matching of equal-resolution triangles that share an
// edge, the rest two by two (or alone), quads alone.
Layout make_blocks(const Mesh& mesh, const std::vector<uint8_t>& layout_r, const TextureOptions& o) {
  const size_t F = mesh.face_count();
  Layout lay;
  // Dual graph over triangles in CSR: row f holds, sorted and without repeats, the faces that
  // share a manifold edge with f and can pair with it. Manifold edges only: a shared diagonal
  // filters bilinearly (not linearly) between the two faces' inner corners, so a third face on a
  // non-manifold edge would see a seam. A row depends on its face alone, so the rows are counted
  // and then written by parallel loops over fixed chunks (the same CSR as the serial pass over
  // the edges it replaces: on a quarter of bench/scale.py's 1M-triangle grid that pass and its
  // per-row sorts were ~60 M of make_blocks' 172 M instructions, all on one thread).
  auto pairable = [&](uint32_t f, uint32_t g) {
    return f != g && mesh.face_size(f) == 3 && mesh.face_size(g) == 3 && layout_r[f] == layout_r[g];
  };
  // Row f into out[0..n) (n returned): at most one neighbour per corner of a triangle.
  auto row = [&](uint32_t f, uint32_t out[4]) {
    uint32_t n = 0;
    if (mesh.face_size(f) != 3) return n;
    for (uint32_t c = mesh.face_first[f]; c < mesh.face_first[f + 1]; ++c) {
      const uint32_t e = mesh.face_edges[c], b = mesh.edge_side_first[e];
      if (mesh.edge_side_first[e + 1] - b != 2) continue;
      const uint32_t g0 = mesh.edge_sides[b] / 4, g1 = mesh.edge_sides[b + 1] / 4;
      if (g0 == g1) continue;  // both sides on f
      const uint32_t g = g0 == f ? g1 : g0;
      if (!pairable(f, g)) continue;
      uint32_t k = n++;  // insertion: the row stays sorted
      for (; k > 0 && out[k - 1] > g; --k) out[k] = out[k - 1];
      out[k] = g;
    }
    return uint32_t(std::unique(out, out + n) - out);
  };
  constexpr size_t kRowGrain = 4096;
  std::vector<uint32_t> first(F + 1, 0), adj;
  std::unique_ptr<uint32_t[]> rows(new uint32_t[3 * F]);  // row f at 3 f (no fill: only n are read)
  parallel_for(F, kRowGrain, o.threads, [&](size_t begin, size_t end) {
    uint32_t out[4];
    for (size_t f = begin; f < end; ++f) {
      const uint32_t n = row(uint32_t(f), out);
      std::copy(out, out + n, &rows[3 * f]);
      first[f + 1] = n;
    }
  });
  for (size_t f = 0; f < F; ++f) first[f + 1] += first[f];
  adj.resize(first[F]);
  parallel_for(F, kRowGrain, o.threads, [&](size_t begin, size_t end) {
    for (size_t f = begin; f < end; ++f) std::copy(&rows[3 * f], &rows[3 * f] + (first[f + 1] - first[f]), adj.begin() + first[f]);
  });
  rows.reset();
  std::vector<int32_t> mate;
  const uint64_t budget = uint64_t(std::max(o.matching_effort, 1)) * (uint64_t(adj.size()) + F + 1);
  lay.matching_maximum = maximum_matching(first, adj, mate, budget);

  std::vector<std::vector<uint32_t>> loose(kMaxLevel + 1);
  for (size_t f = 0; f < F; ++f) {
    if (mesh.face_size(f) == 4) {
      ++lay.quads;
      lay.blocks.push_back({Kind::Quad, layout_r[f], {uint32_t(f), UINT32_MAX}, {0, 0}});
      continue;
    }
    ++lay.triangles;
    if (mate[f] < 0) {
      loose[layout_r[f]].push_back(uint32_t(f));
      continue;
    }
    const uint32_t g = uint32_t(mate[f]);
    if (g < f) continue;
    Block b{Kind::Shared, layout_r[f], {uint32_t(f), g}, {0, 0}};
    bool found = false;
    for (uint32_t k = 0; k < 3 && !found; ++k)
      for (uint32_t m = 0; m < 3 && !found; ++m)
        if (mesh.face_edges[mesh.face_first[f] + k] == mesh.face_edges[mesh.face_first[g] + m]) {
          const uint32_t e = mesh.face_edges[mesh.face_first[f] + k];
          if (mesh.edge_side_first[e + 1] - mesh.edge_side_first[e] == 2)
            b.shared_k[0] = k, b.shared_k[1] = m, found = true;
        }
    if (!found) throw Error("internal: matched faces share no edge");
    lay.blocks.push_back(b);
    lay.paired += 2;
  }
  for (int r = 0; r <= kMaxLevel; ++r) {
    const std::vector<uint32_t>& v = loose[r];
    size_t k = 0;
    // An unshared pair is S + 4 wide, two lone blocks 2S + 2: pairs pay off from S = 4.
    if (r >= 2)
      for (; k + 1 < v.size(); k += 2) lay.blocks.push_back({Kind::Unshared, uint8_t(r), {v[k], v[k + 1]}, {0, 0}});
    for (; k < v.size(); ++k) lay.blocks.push_back({Kind::Lone, uint8_t(r), {v[k], UINT32_MAX}, {0, 0}});
  }
  // Largest first; ties in creation order (stable), so the layout is deterministic. A counting
  // sort over the few values of r (the same order as std::stable_sort, in one pass).
  std::vector<size_t> at(kMaxLevel + 2, 0);
  for (const Block& b : lay.blocks) ++at[kMaxLevel - b.r + 1];
  for (int k = 0; k <= kMaxLevel; ++k) at[k + 1] += at[k];
  std::vector<Block> sorted(lay.blocks.size());
  for (const Block& b : lay.blocks) sorted[at[kMaxLevel - b.r]++] = b;
  lay.blocks = std::move(sorted);
  return lay;
}

// Tries several row widths for the finest group (pack_groups): among the packings whose atlas
// (the largest image: all levels) fits max_size, the smallest atlas, and within 1% of it the
// smallest base image (level 0, the plain UV atlas).
bool place(Layout& lay, const TextureOptions& o) {
  struct Candidate {
    double first;
    bool coarse_first;
    bool fits;
    double atlas, base;
  };
  std::vector<Candidate> tried;
  // One resolution (one group): the group order does not matter, so the coarse-first half would
  // repeat the first half exactly (and a repeat never wins the strict comparisons below).
  const bool one_group = lay.blocks.empty() || lay.blocks.front().r == lay.blocks.back().r;
  const std::vector<Group> groups = make_groups(lay.blocks);
  for (int k = 0; k <= (one_group ? 4 : 9); ++k) {
    const double first = 0.6 + 0.2 * (k % 5);
    const bool coarse_first = k >= 5;
    const Placed p = measure(pack_groups(lay.blocks, groups, lay.L, first, coarse_first, false), lay.L, o.max_size);
    tried.push_back({first, coarse_first, std::max(p.atlas_w, p.atlas_h) <= o.max_size, double(p.atlas_w) * double(p.atlas_h),
                     double(p.w0) * double(p.h0)});
  }
  const bool any_fits = std::any_of(tried.begin(), tried.end(), [](const Candidate& c) { return c.fits; });
  double best_area = 0;
  for (const Candidate& c : tried)
    if (c.fits == any_fits && (best_area == 0 || c.atlas < best_area)) best_area = c.atlas;
  const Candidate* best = nullptr;
  for (const Candidate& c : tried)
    if (c.fits == any_fits && c.atlas <= best_area * 1.01 && (!best || c.base < best->base)) best = &c;
  lay.placed = measure(pack_groups(lay.blocks, groups, lay.L, best->first, best->coarse_first, true), lay.L, o.max_size);
  return any_fits;
}

void validate(const Mesh& mesh, const MeshColors& colors, const TextureOptions& o) {
  const size_t F = mesh.face_count();
  if (F == 0) throw Error("pack: the mesh has no faces");
  check_colors(mesh, colors);
  validate(o);
}

}  // namespace

void validate(const TextureOptions& o) {
  if (o.max_level < -1 || o.max_level > kMaxLevel)
    throw Error("pack: max_level = " + std::to_string(o.max_level) + " is out of range [-1, " + std::to_string(kMaxLevel) + "]");
  if (o.max_size < 2 || o.max_size > (1 << 20)) throw Error("pack: max_size must be in [2, 1048576]");
  if (o.adjust_iterations < 0 || o.adjust_iterations > 100000) throw Error("pack: adjust_iterations out of range");
  if (!(o.adjust_margin >= 0 && o.adjust_margin < 0.25)) throw Error("pack: adjust_margin must be in [0, 0.25)");
  if (o.matching_effort < 0 || o.matching_effort > (1 << 20)) throw Error("pack: matching_effort must be in [0, 1048576]");
  if (o.threads < 0 || o.threads > 65536) throw Error("pack: threads must be in [0, 65536]");
}

namespace {

// Lowers the faces at the largest r by one level: their interiors and the edges whose minimum
// drops come from mip level 1 (the same full weighting as the texture's own levels).
// layout_only (sample_texels): the lowered levels and offsets alone, no storage.
MeshColors lower_largest(const Mesh& mesh, const MeshColors& colors, const TextureOptions& o, size_t* lowered,
                         bool layout_only) {
  const size_t F = mesh.face_count();
  const uint8_t top = *std::max_element(colors.face_r.begin(), colors.face_r.end());
  std::vector<uint8_t> r = colors.face_r;
  *lowered = 0;
  for (size_t f = 0; f < F; ++f)
    if (r[f] == top) --r[f], ++*lowered;
  if (layout_only) return color_structure(mesh, r.data());
  MeshColors next = allocate_colors(mesh, r.data(), o.max_bytes, o.threads);
  const MeshColors half = mip_level(mesh, colors, 1, o.threads);
  auto copy = [](const MeshColors& from, uint64_t a, MeshColors& to, uint64_t b, uint64_t n) {
    std::copy(from.colors.begin() + 4 * a, from.colors.begin() + 4 * (a + n), to.colors.begin() + 4 * b);
  };
  copy(colors, 0, next, 0, colors.vertex_count);
  for (size_t e = 0; e < mesh.edge_count(); ++e) {
    const MeshColors& src = next.edge_r[e] == colors.edge_r[e] ? colors : half;
    copy(src, src.edge_base() + src.edge_first[e], next, next.edge_base() + next.edge_first[e],
         next.edge_first[e + 1] - next.edge_first[e]);
  }
  for (size_t f = 0; f < F; ++f) {
    const MeshColors& src = next.face_r[f] == colors.face_r[f] ? colors : half;
    copy(src, src.face_base() + src.face_first[f], next, next.face_base() + next.face_first[f],
         next.face_first[f + 1] - next.face_first[f]);
  }
  return next;
}

// Per-face placement from the blocks: the corners' unit positions in the block (multiples of S)
// and the face's constant offset.
void assign(const Mesh& mesh, const Layout& lay, MeshColorTexture& t, int threads) {
  const size_t F = mesh.face_count();
  t.faces.assign(F, FacePlacement{});
  t.corner_us.assign(2 * mesh.face_corners.size(), 0.0f);
  t.face_ud.assign(2 * F, 0.0f);
  // Every face is in one block, so the blocks write disjoint entries: in parallel (this was a
  // serial 0.15G instructions on the 1M-triangle grid, issue 13 goal 6).
  parallel_for(lay.blocks.size(), 4096, threads, [&](size_t block_begin, size_t block_end) {
    for (size_t bi = block_begin; bi < block_end; ++bi) {
      const Block& b = lay.blocks[bi];
      const int64_t S = int64_t(1) << b.r;
      auto put = [&](uint32_t f, const int unit[4][2], int cx, int cy, bool extras) {
        const uint32_t n = mesh.face_size(f);
        for (uint32_t k = 0; k < n; ++k) {
          float* us = &t.corner_us[2 * size_t(mesh.face_first[f] + k)];
          us[0] = float(b.xs + S * unit[k][0]);
          us[1] = float(b.ys + S * unit[k][1]);
        }
        t.face_ud[2 * f] = float(b.xd + cx) + 0.5f;
        t.face_ud[2 * f + 1] = float(b.yd + cy) + 0.5f;
        FacePlacement& p = t.faces[f];
        p.block = int32_t(bi);
        const int last = n == 3 ? 2 : 3;
        for (int c = 0; c < 2; ++c) {
          p.d1[c] = int8_t(unit[1][c] - unit[0][c]);
          p.d2[c] = int8_t(unit[last][c] - unit[0][c]);
        }
        p.extras = extras;
      };
      static const int lower[4][2] = {{0, 0}, {1, 0}, {0, 1}, {0, 0}};
      static const int upper[4][2] = {{1, 1}, {0, 1}, {1, 0}, {0, 0}};
      static const int quad[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
      switch (b.kind) {
        case Kind::Quad:
          put(b.face[0], quad, 0, 0, false);
          break;
        case Kind::Lone:
          put(b.face[0], lower, 0, 0, true);
          break;
        case Kind::Unshared:
          put(b.face[0], lower, 0, 0, true);
          put(b.face[1], upper, 3, 0, true);
          break;
        case Kind::Shared: {
          // Face A: the corner opposite the shared edge at (0,0), the edge's ends at (1,0) and
          // (0,1); face B: its opposite corner at (1,1), each end where A put the same vertex.
          const uint32_t A = b.face[0], B = b.face[1], ka = b.shared_k[0], kb = b.shared_k[1];
          int ua[4][2] = {}, ub[4][2] = {};
          ua[(ka + 2) % 3][0] = 0, ua[(ka + 2) % 3][1] = 0;
          ua[ka][0] = 1, ua[ka][1] = 0;
          ua[(ka + 1) % 3][0] = 0, ua[(ka + 1) % 3][1] = 1;
          const uint32_t v_right = mesh.vertex(A, ka);
          ub[(kb + 2) % 3][0] = 1, ub[(kb + 2) % 3][1] = 1;
          const uint32_t p = kb, q = (kb + 1) % 3;
          const uint32_t right = mesh.vertex(B, p) == v_right ? p : q, top = right == p ? q : p;
          ub[right][0] = 1, ub[right][1] = 0;
          ub[top][0] = 0, ub[top][1] = 1;
          put(A, ua, 0, 0, false);
          put(B, ub, 0, 0, false);
          t.faces[B].shared_edge = int8_t(kb);
          break;
        }
      }
    }
  });
  t.block_count = lay.blocks.size();
}

}  // namespace

MeshColorTexture pack_texture(const Mesh& mesh, const MeshColors& input, const TextureOptions& o) {
  return pack_or_lay_out(mesh, input, o, nullptr);
}

MeshColorTexture pack_texture(const Mesh& mesh, const uint8_t* face_r, const float* samples, size_t sample_count,
                              const TextureOptions& o) {
  if (mesh.face_count() == 0) throw Error("pack: the mesh has no faces");
  const MeshColors structure = color_structure(mesh, face_r);
  const uint64_t count = structure.face_base() + structure.face_first.back();  // no storage: sample_count() is 0
  if (count != sample_count)
    throw Error("colors must be an (" + std::to_string(count) + ", 4) array for these levels");
  if (double(sample_count) * 16.0 > double(o.max_bytes))
    throw ResourceError("mesh colors would need " + std::to_string(sample_count) + " samples, over max_bytes");
  return pack_or_lay_out(mesh, structure, o, nullptr, samples);
}

MeshColorTexture pack_or_lay_out(const Mesh& mesh, const MeshColors& input, const TextureOptions& o,
                                 const LayoutHook* layout_hook, const float* samples) {
  const auto t0 = std::chrono::steady_clock::now();
  const bool layout_only = layout_hook != nullptr;  // sample_texels(): input has no storage
  if (layout_only || samples) validate(o);
  else validate(mesh, input, o);
  Progress progress(&o.progress);
  MeshColorTexture t;
  MeshColors colors;  // = input, the big storage faulted in by all threads (big_buffer.h)
  colors.vertex_count = input.vertex_count;
  colors.face_r = input.face_r;
  colors.edge_r = input.edge_r;
  colors.edge_first = input.edge_first;
  colors.face_first = input.face_first;
  if (samples) {  // copied in fixed chunks by every thread, checked as they go
    const size_t n = 4 * size_t(input.face_base() + input.face_first.back());
    reserve_faulted(colors.colors, n, o.threads);
    colors.colors.resize(n);
    std::vector<uint8_t> bad((n + (size_t(1) << 20) - 1) >> 20, 0);
    parallel_for(n, size_t(1) << 20, o.threads, [&](size_t k0, size_t k1) {
      float* dst = colors.colors.data();
      std::memcpy(dst + k0, samples + k0, (k1 - k0) * sizeof(float));
      // finite: exponent bits not all ones; an OR over the chunk vectorizes (isfinite per value
      // with the copy was 0.4G more instructions than colors_from_array's copies on the scan)
      uint32_t inf_or_nan = 0;
      for (size_t k = k0; k < k1; ++k) {
        uint32_t bits;
        std::memcpy(&bits, dst + k, 4);
        inf_or_nan |= uint32_t((bits & 0x7f800000u) == 0x7f800000u);
      }
      bad[k0 >> 20] = uint8_t(inf_or_nan);
    });
    if (std::find(bad.begin(), bad.end(), 1) != bad.end()) throw Error("colors must be finite");
  } else if (!layout_only) {
    reserve_faulted(colors.colors, input.colors.size(), o.threads);
    colors.colors.assign(input.colors.begin(), input.colors.end());
  }
  TextureStats st;
  Layout lay;
  // Blocks at the faces' own resolution (SPEC 5: a face that reaches vertex colors early keeps its
  // block while the others shrink); L decides how many levels are stored (and which levels the
  // packing weighs). Automatic L (max_level = -1) is max r_f, lowered while the atlas does not
  // fit max_size before any face loses resolution.
  int auto_cap = kMaxLevel;
  bool need_blocks = true;
  for (int step = 0;; ++step) {
    const auto tp = std::chrono::steady_clock::now();
    const int max_r = *std::max_element(colors.face_r.begin(), colors.face_r.end());
    const int L = o.max_level < 0 ? std::min(max_r, auto_cap) : o.max_level;
    t.layout_r = colors.face_r;
    if (need_blocks) {
      lay = make_blocks(mesh, t.layout_r, o);
      st.pairing_seconds += seconds_since(tp);
      need_blocks = false;
    }
    lay.L = L;
    const auto tl = std::chrono::steady_clock::now();
    const bool fits = place(lay, o);
    st.layout_seconds += seconds_since(tl);
    if (fits) break;
    if (o.max_level < 0 && L > 0) {  // fewer levels first: the same blocks, a smaller atlas
      auto_cap = L - 1;
      continue;
    }
    const Placed& p = lay.placed;
    const std::string need = std::to_string(p.atlas_w) + " x " + std::to_string(p.atlas_h);
    const int top = max_r;
    if (o.exact)
      throw ResourceError("pack: the texture needs " + need + " texels, above max_size = " +
                          std::to_string(o.max_size) + " (exact resolution was asked; lower r or raise max_size)");
    if (top == 0 || step > (kMaxLevel + 2) * (kMaxLevel + 2))
      throw ResourceError("pack: the texture needs " + need + " texels even with vertex colors only, above max_size = " +
                          std::to_string(o.max_size));
    size_t lowered = 0;
    colors = lower_largest(mesh, colors, o, &lowered, layout_only);
    st.lowered_faces += lowered;
    ++st.lowered_steps;
    auto_cap = kMaxLevel;
    need_blocks = true;
    if (!progress.report(0, 1)) progress.check();
  }
  const Placed& p = lay.placed;
  const int L = lay.L;
  // Memory: the levels' images (their blocks' extent), float RGBA.
  double texels = 0;
  for (int l = 0; l <= L; ++l) texels += double(p.w[l]) * double(p.h[l]);
  if (texels * 16.0 > double(o.max_bytes))
    throw ResourceError("pack: the texture images would need " + std::to_string(uint64_t(texels * 16.0)) +
                        " bytes, above max_bytes = " + std::to_string(o.max_bytes));
  t.level_count = L + 1;
  t.level_width.resize(L + 1);
  t.level_height.resize(L + 1);
  t.atlas_offset.resize(2 * (L + 1));
  for (int l = 0; l <= L; ++l) {
    t.level_width[l] = int32_t(p.w[l]);
    t.level_height[l] = int32_t(p.h[l]);
    t.atlas_offset[2 * l] = int32_t(p.atlas_x[l]);
    t.atlas_offset[2 * l + 1] = int32_t(p.atlas_y[l]);
  }
  t.chain_width = int(p.chain_w), t.chain_height = int(p.chain_h);
  t.chain_level_count = p.chain_levels;
  t.atlas_width = int(p.atlas_w), t.atlas_height = int(p.atlas_h);
  assign(mesh, lay, t, o.threads);
  for (const Block& b : lay.blocks) {
    switch (b.kind) {
      case Kind::Shared: ++st.shared_pairs; break;
      case Kind::Unshared: ++st.unshared_pairs; break;
      case Kind::Lone: ++st.lone_triangles; break;
      case Kind::Quad: ++st.quad_blocks; break;
    }
  }
  st.triangles = lay.triangles;
  st.quads = lay.quads;
  st.paired_triangles = lay.paired;
  st.paired_fraction = lay.triangles ? double(lay.paired) / double(lay.triangles) : 1.0;
  st.matching_maximum = lay.matching_maximum;
  t.stats = st;

  if (layout_only) {  // the layout and the level-0 colors (after any lowering), no images
    (*layout_hook)(colors, t);
    return t;
  }
  const auto tf = std::chrono::steady_clock::now();
  fill_texture(mesh, o, std::move(colors), t, progress);
  t.stats.fill_seconds = seconds_since(tf);

  double unique = 0, chain_unique = 0, chain_texels = 0;
  for (int l = 0; l <= L; ++l) {
    unique += double(t.level_samples[l]);
    if (l >= t.chain_level_count) continue;
    chain_unique += double(t.level_samples[l]);
    chain_texels += double(t.chain_level_width(l)) * double(t.chain_level_height(l));
  }
  const double s0 = double(t.level_samples[0]);
  t.stats.texel_efficiency = s0 / (double(p.w0) * double(p.h0));
  t.stats.texel_efficiency_level0_chain = s0 / (double(p.chain_w) * double(p.chain_h));
  t.stats.texel_efficiency_chain = chain_unique / chain_texels;
  t.stats.texel_efficiency_atlas = unique / (double(p.atlas_w) * double(p.atlas_h));
  t.stats.seconds = seconds_since(t0);
  progress.finish();  // the last call, at 1.0: its answer counts too
  return t;
}

}  // namespace meshcolors
