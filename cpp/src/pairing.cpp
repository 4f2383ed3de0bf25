// Maximum matching on a general graph, for pairing triangles that share an edge into one
// (S+1)x(S+1) block (C. Yuksel, "Mesh Color Textures", HPG 2017, section 3: the more shared-edge
// pairs, the fewer extra texels). The dual graph of a triangle mesh is not bipartite, so the
// augmenting search has to contract odd cycles (Edmonds' blossoms).
#include <algorithm>
#include <cstdint>
#include <vector>

#include "texture_internal.h"

namespace meshcolors {

namespace {

// Karp-Sipser greedy: a vertex of degree 1 can always be matched to its only free neighbour
// without losing optimality; otherwise take the next free vertex in index order and its free
// neighbour of smallest degree. On meshes this leaves very few vertices for the exact search.
void greedy(const std::vector<uint32_t>& first, const std::vector<uint32_t>& adj, std::vector<int32_t>& mate) {
  const size_t n = first.size() - 1;
  std::vector<uint32_t> degree(n);
  std::vector<uint32_t> queue;
  for (size_t v = 0; v < n; ++v) {
    degree[v] = first[v + 1] - first[v];
    if (degree[v] == 1) queue.push_back(uint32_t(v));
  }
  auto take = [&](uint32_t a, uint32_t b) {
    mate[a] = int32_t(b);
    mate[b] = int32_t(a);
    for (uint32_t x : {a, b})
      for (uint32_t e = first[x]; e < first[x + 1]; ++e) {
        const uint32_t w = adj[e];
        if (mate[w] >= 0 || degree[w] == 0) continue;
        if (--degree[w] == 1) queue.push_back(w);
      }
  };
  size_t head = 0;
  for (size_t s = 0; s <= n; ++s) {
    while (head < queue.size()) {
      const uint32_t v = queue[head++];
      if (mate[v] >= 0) continue;
      for (uint32_t e = first[v]; e < first[v + 1]; ++e)
        if (mate[adj[e]] < 0 && adj[e] != v) {
          take(v, adj[e]);
          break;
        }
    }
    if (s == n) break;
    if (mate[s] >= 0) continue;
    uint32_t best = UINT32_MAX, best_degree = UINT32_MAX;
    for (uint32_t e = first[s]; e < first[s + 1]; ++e) {
      const uint32_t w = adj[e];
      if (mate[w] < 0 && w != s && degree[w] < best_degree) best = w, best_degree = degree[w];
    }
    if (best != UINT32_MAX) take(uint32_t(s), best);
  }
}

// Edmonds' augmenting-path search from one root, with every per-search array reset only where
// it was touched, so a search costs the size of the tree it grows, not of the graph.
class Blossom {
 public:
  Blossom(const std::vector<uint32_t>& first, const std::vector<uint32_t>& adj, std::vector<int32_t>& mate)
      : first_(first), adj_(adj), mate_(mate) {
    const size_t n = first.size() - 1;
    parent_.assign(n, -1);
    base_.resize(n);
    for (size_t v = 0; v < n; ++v) base_[v] = int32_t(v);
    used_.assign(n, 0);
    in_blossom_.assign(n, 0);
    on_path_.assign(n, 0);
    dead_.assign(n, 0);
    next_.assign(n, -1);
    tail_.resize(n);
    for (size_t v = 0; v < n; ++v) tail_[v] = int32_t(v);
    order_.assign(n, 0);
  }

  // Returns true when it augmented; `visits` counts edge visits against the budget.
  bool augment(uint32_t root, uint64_t& visits, uint64_t budget, bool* out_of_budget) {
    const int32_t end = search(root, visits, budget, out_of_budget);
    // A search that ran out of edges grew a Hungarian tree: no augmenting path of this or any
    // later matching passes through it (Edmonds 1965), so its vertices leave the graph. Without
    // this, every free vertex of a large region with no augmenting path re-explored the whole
    // region: 8781 failed searches touched 49M vertices on a 320k-face grid at auto levels.
    const bool hungarian = end < 0 && !*out_of_budget;
    for (uint32_t v : touched_) {
      parent_[v] = -1, base_[v] = int32_t(v), used_[v] = 0;
      next_[v] = -1, tail_[v] = int32_t(v);
      if (hungarian) dead_[v] = 1;
    }
    touched_.clear();
    if (end < 0) return false;
    return true;
  }

 private:
  void touch(uint32_t v) {
    if (!used_[v] && parent_[v] < 0 && base_[v] == int32_t(v)) {
      order_[v] = uint32_t(touched_.size());
      touched_.push_back(v);
    }
  }

  void flag(int32_t b) {
    if (!in_blossom_[b]) in_blossom_[b] = 1, flagged_.push_back(uint32_t(b));
  }

  int32_t lca(int32_t a, int32_t b) {
    path_.clear();
    for (;;) {
      a = base_[a];
      on_path_[a] = 1;
      path_.push_back(uint32_t(a));
      if (mate_[a] < 0) break;
      a = parent_[mate_[a]];
    }
    int32_t result;
    for (;;) {
      b = base_[b];
      if (on_path_[b]) {
        result = b;
        break;
      }
      b = parent_[mate_[b]];
    }
    for (uint32_t v : path_) on_path_[v] = 0;
    return result;
  }

  void mark_path(int32_t v, int32_t b, int32_t child) {
    while (base_[v] != b) {
      flag(base_[v]);
      flag(base_[mate_[v]]);
      touch(uint32_t(v));
      parent_[v] = child;
      child = mate_[v];
      v = parent_[mate_[v]];
    }
  }

  int32_t search(uint32_t root, uint64_t& visits, uint64_t budget, bool* out_of_budget) {
    std::vector<uint32_t>& queue = queue_;
    queue.clear();
    touch(root);
    used_[root] = 1;
    queue.push_back(root);
    for (size_t head = 0; head < queue.size(); ++head) {
      const uint32_t v = queue[head];
      for (uint32_t e = first_[v]; e < first_[v + 1]; ++e) {
        if (++visits > budget) {
          *out_of_budget = true;
          return -1;
        }
        const uint32_t to = adj_[e];
        if (dead_[to] || base_[v] == base_[to] || mate_[v] == int32_t(to)) continue;
        if (to == root || (mate_[to] >= 0 && parent_[mate_[to]] >= 0)) {
          const int32_t cur = lca(int32_t(v), int32_t(to));
          flagged_.clear();
          mark_path(int32_t(v), cur, int32_t(to));
          mark_path(int32_t(to), cur, int32_t(v));
          // The flagged blossoms' members (each base keeps a list of its own) join cur's: a
          // scan of the whole tree per blossom was quadratic in the tree (spot at auto: 566k
          // vertex visits for 701 blossoms in trees of 8k vertices in all). The newly even ones
          // are queued in tree order, as that scan did, so the matching is unchanged.
          fresh_.clear();
          for (uint32_t b : flagged_) {
            in_blossom_[b] = 0;
            if (int32_t(b) == cur) continue;
            for (int32_t i = int32_t(b); i >= 0; i = next_[i]) {
              base_[i] = cur;
              if (!used_[i]) used_[i] = 1, fresh_.push_back(uint32_t(i));
            }
            next_[tail_[cur]] = int32_t(b);
            tail_[cur] = tail_[b];
          }
          std::sort(fresh_.begin(), fresh_.end(), [&](uint32_t a, uint32_t b) { return order_[a] < order_[b]; });
          queue.insert(queue.end(), fresh_.begin(), fresh_.end());
        } else if (parent_[to] < 0) {
          touch(to);
          parent_[to] = int32_t(v);
          if (mate_[to] < 0) {
            // Flip the path root .. to.
            int32_t x = int32_t(to);
            while (x >= 0) {
              const int32_t px = parent_[x], next = mate_[px];
              mate_[x] = px;
              mate_[px] = x;
              x = next;
            }
            return int32_t(to);
          }
          const uint32_t m = uint32_t(mate_[to]);
          touch(m);
          used_[m] = 1;
          queue.push_back(m);
        }
      }
    }
    return -1;
  }

  const std::vector<uint32_t>& first_;
  const std::vector<uint32_t>& adj_;
  std::vector<int32_t>& mate_;
  std::vector<int32_t> parent_, base_;
  std::vector<uint8_t> used_, in_blossom_, on_path_, dead_;
  std::vector<int32_t> next_, tail_;  // each base's members: a list from the base to tail_
  std::vector<uint32_t> touched_, queue_, path_, flagged_, fresh_, order_;
};

}  // namespace

bool maximum_matching(const std::vector<uint32_t>& first, const std::vector<uint32_t>& adjacency,
                      std::vector<int32_t>& mate, uint64_t budget) {
  if (first.empty()) {
    mate.clear();
    return true;
  }
  const size_t n = first.size() - 1;
  if (first.back() != adjacency.size()) throw Error("maximum_matching: bad adjacency");
  for (uint32_t w : adjacency)
    if (w >= n) throw Error("maximum_matching: neighbour out of range");
  mate.assign(n, -1);
  greedy(first, adjacency, mate);
  Blossom blossom(first, adjacency, mate);
  uint64_t visits = 0;
  bool out = false;
  // One search per free vertex suffices: a vertex with no augmenting path now never gets one.
  for (size_t v = 0; v < n && !out; ++v)
    if (mate[v] < 0 && first[v + 1] > first[v]) blossom.augment(uint32_t(v), visits, budget, &out);
  return !out;
}

}  // namespace meshcolors
