// Internal: one mip step of mesh colors (mip.cpp), for callers that step through every level
// (the texture fill) and should build the vertex -> edge map once, not once per level.
#pragma once

#include <cstdint>
#include <vector>

#include "meshcolors/meshcolors.h"

namespace meshcolors {

// Vertex -> its distinct edges (CSR), shared by every level.
struct VertexEdges {
  std::vector<uint32_t> first, edges;
};
VertexEdges vertex_edges(const Mesh& mesh, int threads);

// mip_level(mesh, fine, 1, threads) with the map given (`fine` is not checked again).
MeshColors mip_step(const Mesh& mesh, const MeshColors& fine, const VertexEdges& ve, int threads);

}  // namespace meshcolors
