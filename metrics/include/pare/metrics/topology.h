// Topological and geometric sanity counts of a triangle mesh: the invariants
// decimation must keep (Euler characteristic, boundary loops, manifoldness) and
// the defects it must never create (degenerate or duplicate triangles).
#pragma once

#include <cstdint>

#include "pare/core/mesh.h"

namespace pare::metrics {

struct TopologyStats {
  std::uint64_t vertices = 0;  // vertices referenced by a triangle
  std::uint64_t unreferenced_vertices = 0;
  std::uint64_t triangles = 0;
  std::uint64_t edges = 0;                          // undirected, distinct
  std::uint64_t boundary_edges = 0;                 // used by one triangle
  std::uint64_t non_manifold_edges = 0;             // used by three or more triangles
  std::uint64_t non_manifold_vertices = 0;          // whose triangles form more than one fan
  std::uint64_t inconsistently_oriented_edges = 0;  // two triangles traverse it the same way
  std::uint64_t boundary_loops = 0;
  std::uint64_t components = 0;            // connected through shared vertices
  std::int64_t euler = 0;                  // V - E + F over referenced vertices
  std::uint64_t degenerate_triangles = 0;  // repeated index or zero area
  std::uint64_t duplicate_triangles = 0;   // same three vertices as another triangle

  bool is_manifold() const { return non_manifold_edges == 0 && non_manifold_vertices == 0; }
  bool is_closed() const { return boundary_edges == 0; }
};

TopologyStats analyze_topology(const Mesh& mesh);

}  // namespace pare::metrics
